//! `soilbin simulate`: parse the flags, resolve the seed and check every output path, call
//! soilbin-sim, write.

use anyhow::Context;
use soilbin_workflow::output;
use std::path::PathBuf;
use std::process::ExitCode;

/// Flags of `soilbin simulate`.
#[derive(Debug, clap::Args)]
#[command(
    after_help = "With --model MODEL.json (a model file: soilbin discover's model.json, soilbin fit's FIT.json, \
or one written by hand, `soilbin schema model`), the campaign's truth is the model file's: every \
soil state's parameters (kc in N/m^(n+1), kphi in N/m^(n+2), n, c in Pa, phi in degrees, K in m), the stress distribution \
(a0, a1) and the effects with their coefficients; the campaign's truth forms are dropped. Wheels, \
design (loads in N, slips, speeds in mm/s), soil tests, variability and signal stay the campaign's. \
Correction factors and the fit record in the file are not simulated.\n\n\
Example, from a soilbin checkout (its datasets/ holds the example batches and campaigns):\n  soilbin simulate --config datasets/campaigns/smoke.toml --out sim-batch --truth sim-truth.json --seed 7\n  \
soilbin simulate --config datasets/campaigns/demo.toml --model DISCOVERY/model.json --out sim-batch --truth sim-truth.json"
)]
pub struct Args {
    /// Campaign file (TOML).
    #[arg(long)]
    pub config: PathBuf,
    /// Batch folder to write (must not exist or be empty).
    #[arg(long)]
    pub out: PathBuf,
    /// Where to write the hidden truth (JSON).
    #[arg(long)]
    pub truth: Option<PathBuf>,
    /// Random seed (default: the campaign's `seed`, else 0).
    #[arg(long)]
    pub seed: Option<u64>,
    /// Model file (JSON) whose soils, stress and effects replace the campaign's truth.
    #[arg(long, value_name = "MODEL.json")]
    pub model: Option<PathBuf>,
}

/// Resolved settings of one simulation.
#[derive(Debug)]
struct Settings {
    campaign: soilbin_sim::Campaign,
    seed: u64,
    out: PathBuf,
    truth: Option<PathBuf>,
}

fn resolve(args: Args) -> anyhow::Result<Settings> {
    let mut campaign = soilbin_sim::Campaign::from_path(&args.config)?;
    if let Some(path) = &args.model {
        let file = soilbin_workflow::model_file::read_model_file(path)?;
        campaign = campaign
            .with_model(&file)
            .with_context(|| format!("--model {}", path.display()))?;
    }
    let seed = args.seed.or(campaign.seed).unwrap_or(0);
    // Every output is checked before anything is written: a truth that cannot be written must
    // not leave a written batch behind.
    if let Some(truth) = &args.truth {
        // The truth must never be delivered with the batch it describes.
        let (t, o) = (output::resolved(truth)?, output::resolved(&args.out)?);
        if t.starts_with(&o) {
            anyhow::bail!(
                "--truth {} is inside the batch folder {}: expected a path outside it (the truth is kept out of the batch)",
                truth.display(),
                args.out.display()
            );
        }
    }
    if let Some(truth) = &args.truth {
        output::check_output("--truth", truth)?;
    }
    Ok(Settings {
        campaign,
        seed,
        out: args.out,
        truth: args.truth,
    })
}

pub fn run(args: Args) -> anyhow::Result<ExitCode> {
    let s = resolve(args)?;
    let batch = soilbin_sim::simulate(&s.campaign, s.seed)?;
    batch
        .write(&s.out)
        .with_context(|| format!("writing the batch to {}", s.out.display()))?;
    if let Some(path) = &s.truth {
        let json = soilbin_workflow::to_json("the truth", batch.truth())?;
        output::write_bytes(path, json.as_bytes()).context("writing the truth (--truth)")?;
    }
    let t = batch.truth();
    eprintln!(
        "simulated {} runs, {} plate and {} shear tests ({:.1} MB) into {} with seed {}",
        t.runs.len(),
        t.plate_tests.len(),
        t.shear_tests.len(),
        batch.size_bytes() as f64 / 1e6,
        s.out.display(),
        s.seed
    );
    Ok(ExitCode::SUCCESS)
}
