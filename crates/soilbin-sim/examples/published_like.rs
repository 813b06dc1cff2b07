//! Write `datasets/published-like/`: the campaign `datasets/campaigns/published-like.toml`
//! simulated (seed 11) and delivered the way a published set often is: a summary-v1 table of
//! steady values without torque, the given soil parameters off (n + 0.2, kphi × 0.5), the lug
//! count a placeholder (12 instead of 16), and measurement noise on the steady values.
//!
//! `cargo run -p soilbin-sim --example published_like [OUT_DIR]`

use soilbin_model::rng::Rng;
use std::fmt::Write as _;
use std::path::PathBuf;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..");
    let out = std::env::args_os()
        .nth(1)
        .map(PathBuf::from)
        .unwrap_or_else(|| root.join("datasets/published-like"));
    let campaign =
        soilbin_sim::Campaign::from_path(&root.join("datasets/campaigns/published-like.toml"))?;
    let seed = 11;
    let batch = soilbin_sim::simulate(&campaign, seed)?;
    let mut noise = Rng::new(seed ^ 0x5EED);
    let mut table = String::from(
        "trial_id,wheel,soil_state,load_N,slip,speed_mm_s,sinkage_m,torque_Nm,drawbar_N\n",
    );
    for r in &batch.truth().runs {
        // Steady values as a table reports them: sinkage to 0.1 mm, forces to 0.01 N.
        let z = r.sinkage_m + 2e-4 * noise.normal();
        let dp = r.drawbar_n + 0.3 * noise.normal();
        writeln!(
            table,
            "{},{},{},{:.2},{:.3},{:.1},{:.4},,{:.2}",
            r.trial_id, r.wheel, r.soil_state, r.load_n, r.slip, r.speed_mm_s, z, dp
        )?;
    }
    let nominal = campaign.soil_states["natural"].parameters;
    let mut toml = String::new();
    writeln!(
        toml,
        "# Simulated (soilbin-sim, campaign datasets/campaigns/published-like.toml, seed {seed}),"
    )?;
    writeln!(
        toml,
        "# delivered like a published set: steady values only, no torque, given soil parameters"
    )?;
    writeln!(
        toml,
        "# off by n + 0.2 and kphi x 0.5, the grousered wheel's lug count a placeholder (12; 16 in"
    )?;
    writeln!(
        toml,
        "# the truth). Written by `cargo run -p soilbin-sim --example published_like`."
    )?;
    writeln!(toml, "batch = \"published-like\"")?;
    writeln!(toml, "soil = \"JLU-2a\"")?;
    writeln!(toml, "gravity_m_s2 = 9.81\n")?;
    for w in &campaign.wheels {
        writeln!(toml, "[[wheel]]")?;
        writeln!(toml, "id = \"{}\"", w.id)?;
        if let Some(n) = &w.name {
            writeln!(toml, "name = \"{n}\"")?;
        }
        writeln!(toml, "shape = \"{}\"", w.shape.as_str())?;
        writeln!(toml, "radius_m = {}", w.radius_m)?;
        writeln!(toml, "width_m = {}", w.width_m)?;
        let lugs = if w.lug_count > 0 { 12 } else { 0 };
        writeln!(toml, "lug_count = {lugs}")?;
        writeln!(toml, "lug_height_m = {}", w.lug_height_m)?;
        writeln!(toml, "lug_thickness_m = {}\n", w.lug_thickness_m)?;
    }
    writeln!(toml, "[[summary]]")?;
    writeln!(toml, "file = \"steady-values.csv\"")?;
    writeln!(toml, "format = \"summary-v1\"\n")?;
    writeln!(toml, "[soil_parameters.natural]")?;
    writeln!(toml, "kc = {}", nominal.kc)?;
    writeln!(toml, "kphi = {}", nominal.kphi * 0.5)?;
    writeln!(toml, "n = {}", nominal.n + 0.2)?;
    writeln!(toml, "c = {}", nominal.c)?;
    writeln!(toml, "phi_deg = {}", nominal.phi_deg)?;
    writeln!(toml, "K = {}", nominal.k)?;
    std::fs::create_dir_all(&out)?;
    std::fs::write(out.join("batch.toml"), toml)?;
    std::fs::write(out.join("steady-values.csv"), table)?;
    println!(
        "wrote {} runs to {}",
        batch.truth().runs.len(),
        out.display()
    );
    Ok(())
}
