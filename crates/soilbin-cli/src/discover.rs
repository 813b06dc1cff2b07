//! `soilbin discover --catalog DIR [--batch NAME...] [--seed N] --out DIR`.
//!
//! Parse the flags; resolve them into settings: the catalog's runs as fit data (measured slip and
//! speed, test-condition keys), the soil parameters per state (fitted from the plate and shear
//! tests where the batches have them, else the batches' given `[soil_parameters]`); run the
//! discovery (soilbin-discover); write discovery.json, model.json and the SVG figures into the
//! output folder, each through a temporary file renamed into place; print a short summary.

use anyhow::{Context, Result, bail};
use indicatif::{ProgressBar, ProgressStyle};
use soilbin_discover::{
    Covariate, Discovery, Options, Outcome, Quantity, RunData, StateModels, Tick,
};
use soilbin_fit::{FitInput, LmOptions, fit_plate, fit_shear};
use soilbin_ingest::catalog::CatalogReader;
use soilbin_model::{Model, ModelFile, Soil, SoilParams, SoilState, Stress};
use std::collections::BTreeMap;
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

/// Flags of `soilbin discover`.
#[derive(Debug, clap::Args)]
#[command(
    after_help = "Inputs: the catalog's trials (load in N, measured slip, carriage speed in mm/s, \
steady sinkage in m, drawbar pull in N, torque in N·m), plate tests (sinkage in m, pressure in Pa) \
and shear tests (normal stress and shear stress in Pa, displacement in m).\n\n\
Writes into --out: discovery.json (schemas/discovery.schema.json), model.json (a model file \
for predict and simulate), discovery-gap.svg and discovery-residuals-<n>-<effect>.svg.\n\n\
Example:\n  soilbin ingest datasets/2011-05-natural datasets/2011-06-loose --catalog CAT\n  \
soilbin discover --catalog CAT --seed 1 --out DISCOVERY"
)]
pub struct Args {
    /// Catalog folder (written by `soilbin ingest`).
    #[arg(long)]
    pub catalog: PathBuf,
    /// Batches to use (repeatable; default: every batch of the catalog).
    #[arg(long = "batch", value_name = "NAME")]
    pub batches: Vec<String>,
    /// Seed of the cross-validation folds.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Output folder (created if missing).
    #[arg(long)]
    pub out: PathBuf,
}

/// Resolved settings: the runs, the start models and where to write.
struct Settings {
    runs: Vec<RunData>,
    start: StateModels,
    /// (state, "fitted from the plate and shear tests" / "given in batch.toml" ...).
    soil_sources: Vec<(SoilState, String)>,
    skipped: Vec<String>,
    batches: Vec<String>,
    seed: u64,
    out: PathBuf,
}

pub fn run(args: Args) -> Result<ExitCode> {
    let s = resolve(&args)?;
    let bar = if std::io::stderr().is_terminal() {
        let bar = ProgressBar::new(0);
        bar.set_style(
            ProgressStyle::with_template("{spinner} [{bar:30}] {pos}/{len} fits  {wide_msg}")
                .unwrap_or_else(|_| ProgressStyle::default_bar()),
        );
        bar
    } else {
        ProgressBar::hidden()
    };
    let tick = |t: Tick| match t {
        Tick::Round { what, fits } => {
            bar.inc_length(fits as u64);
            bar.set_message(what);
        }
        Tick::Fit => bar.inc(1),
    };
    let opts = Options {
        seed: s.seed,
        ..Options::default()
    };
    let outcome =
        soilbin_discover::discover(&s.runs, &s.start, &opts, &tick).context("discovery failed")?;
    bar.finish_and_clear();
    let written = write_outputs(&s, &outcome)?;
    print_summary(&s, &outcome.report, &written);
    Ok(ExitCode::SUCCESS)
}

fn resolve(args: &Args) -> Result<Settings> {
    let reader = CatalogReader::open(&args.catalog)
        .with_context(|| format!("{}: cannot open the catalog", args.catalog.display()))?;
    let data = reader
        .load(&args.batches)
        .with_context(|| format!("{}: cannot read the catalog", args.catalog.display()))?;
    if data.trials.is_empty() {
        bail!(
            "{}: the selected batches have no trials",
            args.catalog.display()
        );
    }
    // Before the slow part: a bad --out must not cost the user the discovery's time.
    crate::output::refuse_inside("--out", &args.out, "--catalog", &args.catalog)?;
    let crate::runs::CatalogRuns { input, skipped } = crate::runs::from_catalog(&data);
    let FitInput {
        runs,
        plate_tests: plates,
        shear_tests: shears,
        ..
    } = input;
    // Soil parameters per state: the soil tests where there are any, else the given values.
    let lm = LmOptions::default();
    let mut states: Vec<SoilState> = runs.iter().map(|r| r.state).collect();
    states.sort();
    states.dedup();
    let mut models = BTreeMap::new();
    let mut soil_sources = Vec::new();
    for state in states {
        let given = data
            .soil_parameters
            .iter()
            .find(|(_, s, _)| *s == state)
            .map(|(b, _, p)| (b.clone(), *p));
        let value = |f: &soilbin_fit::ProblemFit, name: &str| f.value(name).unwrap_or(f64::NAN);
        let (kc, kphi, n, plate_src) = if plates.iter().any(|p| p.state == state) {
            let f = fit_plate(state, &plates, &lm)
                .with_context(|| format!("soil state '{state}': the plate-test fit"))?;
            (
                value(&f, "kc"),
                value(&f, "kphi"),
                value(&f, "n"),
                "plate tests",
            )
        } else if let Some((_, g)) = &given {
            (g.kc, g.kphi, g.n, "given in batch.toml")
        } else {
            bail!(
                "soil state '{state}': no plate tests and no [soil_parameters.{state}] in the batches: kc, kphi and n are unknown"
            );
        };
        let (c, phi_deg, k, shear_src) = if shears.iter().any(|p| p.state == state) {
            let f = fit_shear(state, &shears, &lm)
                .with_context(|| format!("soil state '{state}': the shear-test fit"))?;
            (
                value(&f, "c"),
                value(&f, "phi_deg"),
                value(&f, "K"),
                "shear tests",
            )
        } else if let Some((_, g)) = &given {
            (g.c, g.phi_deg, g.k, "given in batch.toml")
        } else {
            bail!(
                "soil state '{state}': no shear tests and no [soil_parameters.{state}] in the batches: c, phi and K are unknown"
            );
        };
        let params = SoilParams {
            kc,
            kphi,
            n,
            c,
            phi_deg,
            k,
        };
        let soil = Soil::new(params)
            .with_context(|| format!("soil state '{state}': soil parameters {params:?}"))?;
        models.insert(state, Model::classical(soil, Stress::classical()));
        soil_sources.push((
            state,
            format!("kc, kphi, n from {plate_src}; c, phi, K from {shear_src}"),
        ));
    }
    let out = args.out.clone();
    check_out(&out)?;
    Ok(Settings {
        runs,
        start: StateModels(models),
        soil_sources,
        skipped,
        batches: data.batches.iter().map(|b| b.name.clone()).collect(),
        seed: args.seed,
        out,
    })
}

fn covariate_axis(c: Covariate) -> &'static str {
    match c {
        Covariate::Slip => "slip (-)",
        Covariate::Load => "load (N)",
        Covariate::Speed => "carriage speed (mm/s)",
        Covariate::SoilState => "soil state (0 natural, 1 loose)",
        Covariate::Wheel => "wheel (index)",
        Covariate::Shape => "shape (0 cylinder, 1 drum)",
        Covariate::Crown => "edge radius / radius (-)",
        Covariate::LugCount => "lug count (-)",
        Covariate::LugHeight => "lug height (mm)",
    }
}

/// (axis label, factor from the scaled residual) of a quantity.
fn residual_axis(q: Quantity, d: &Discovery) -> (&'static str, f64) {
    match q {
        Quantity::Sinkage => ("sinkage residual (mm)", d.scales.sinkage_m * 1e3),
        Quantity::Drawbar => ("drawbar-pull residual (N)", d.scales.drawbar_n),
        Quantity::Torque => ("torque residual (N·m)", d.scales.torque_nm),
    }
}

/// The number a covariate has on a run, for the residual figures.
fn covariate_number(c: Covariate, r: &RunData, wheels: &[String]) -> f64 {
    match c {
        Covariate::SoilState => f64::from(u8::from(r.state == SoilState::Loose)),
        Covariate::Wheel => wheels.iter().position(|w| *w == r.wheel_id).unwrap_or(0) as f64,
        Covariate::Shape => f64::from(u8::from(r.wheel.shape() == soilbin_model::ShapeKind::Drum)),
        _ => c.number(r).unwrap_or(f64::NAN),
    }
}

/// The figures' input for the report crate: the gap per step and, per step, the residuals
/// against the covariate that exposed the effect, before and after.
fn figure_input(s: &Settings, d: &Discovery) -> soilbin_report::Discovery {
    let mut steps = vec![soilbin_report::DiscoveryStep {
        label: "classical".into(),
        gap: d.baseline.gap.combined,
        accepted: true,
    }];
    for st in &d.steps {
        steps.push(soilbin_report::DiscoveryStep {
            label: format!("+ {}", st.effect),
            gap: st.evidence.gap_after.combined,
            accepted: true,
        });
    }
    let mut wheels: Vec<String> = s.runs.iter().map(|r| r.wheel_id.clone()).collect();
    wheels.sort();
    wheels.dedup();
    let mut residuals = Vec::new();
    let mut before = &d.baseline.residuals;
    for st in &d.steps {
        if let Some(e) = &st.exposed_by {
            let (label, factor) = residual_axis(e.quantity, d);
            let (mut x, mut b, mut a) = (Vec::new(), Vec::new(), Vec::new());
            for (i, r) in s.runs.iter().enumerate() {
                if let (Some(rb), Some(ra)) = (
                    before.get(i).and_then(|v| v.get(e.quantity)),
                    st.residuals.get(i).and_then(|v| v.get(e.quantity)),
                ) {
                    x.push(covariate_number(e.covariate, r, &wheels));
                    b.push(rb * factor);
                    a.push(ra * factor);
                }
            }
            residuals.push(soilbin_report::EffectResiduals {
                effect: st.effect.clone(),
                covariate: covariate_axis(e.covariate).into(),
                quantity: label.into(),
                x,
                before: b,
                after: a,
            });
        }
        before = &st.residuals;
    }
    soilbin_report::Discovery { steps, residuals }
}

/// The outputs whose names do not depend on the discovery.
const FIXED_OUTPUTS: [&str; 3] = ["discovery.json", "model.json", "discovery-gap.svg"];

/// Checks `--out` before the slow part: an existing folder whose fixed outputs can be written,
/// or a path that can be created (its deepest existing ancestor a folder).
fn check_out(out: &Path) -> Result<()> {
    if out.is_dir() {
        for name in FIXED_OUTPUTS {
            crate::output::check_output("--out", &out.join(name))?;
        }
        return Ok(());
    }
    if out.exists() {
        bail!(
            "--out {}: it is a file: expected a folder (created if missing)",
            out.display()
        );
    }
    let existing = out
        .ancestors()
        .skip(1)
        .map(|a| {
            if a.as_os_str().is_empty() {
                Path::new(".")
            } else {
                a
            }
        })
        .find(|a| a.exists())
        .unwrap_or(Path::new("."));
    if !existing.is_dir() {
        bail!(
            "--out {}: {} is a file, not a folder",
            out.display(),
            existing.display()
        );
    }
    Ok(())
}

/// Renders every output, checks every path (the per-step figures' names are known only now),
/// then writes each through the CLI's one atomic write: a bad path is refused before anything
/// is written.
fn write_outputs(s: &Settings, o: &Outcome) -> Result<Vec<PathBuf>> {
    let d = &o.report;
    let mut outputs: Vec<(PathBuf, String)> = Vec::new();
    let json = serde_json::to_string_pretty(d).context("discovery.json")? + "\n";
    outputs.push((s.out.join("discovery.json"), json));

    let mut file = ModelFile::from_models(o.final_models.0.iter().map(|(s, m)| (*s, m)))
        .context("the final model has no soil state")?;
    file.description = Some(format!(
        "soilbin discover on {}: classical model{} refitted on all {} runs (seed {})",
        s.batches.join(", "),
        if d.named_effects.is_empty() {
            String::new()
        } else {
            format!(" + {}", d.named_effects.join(" + "))
        },
        d.runs,
        s.seed
    ));
    let model = serde_json::to_string_pretty(&file).context("model.json")? + "\n";
    outputs.push((s.out.join("model.json"), model));

    let input = soilbin_report::ReportInput {
        discovery: Some(figure_input(s, d)),
        ..Default::default()
    };
    let figures = soilbin_report::figures(&input).context("discovery figures")?;
    for f in figures
        .iter()
        .filter(|f| f.section == soilbin_report::Section::Discovery)
    {
        outputs.push((s.out.join(format!("{}.svg", f.id)), f.svg.clone()));
    }
    std::fs::create_dir_all(&s.out)
        .with_context(|| format!("--out {}: cannot create the folder", s.out.display()))?;
    for (path, _) in &outputs {
        crate::output::check_output("--out", path)?;
    }
    let mut written = Vec::new();
    for (path, text) in outputs {
        crate::output::write_atomic(&path, |w| Ok(w.write_all(text.as_bytes())?))?;
        written.push(path);
    }
    Ok(written)
}

fn gap_text(g: &soilbin_discover::Gap) -> String {
    let q = |v: Option<f64>| v.map_or_else(|| "-".to_string(), |v| format!("{v:.3}"));
    format!(
        "{:.3} (sinkage {}, drawbar {}, torque {})",
        g.combined,
        q(g.sinkage),
        q(g.drawbar),
        q(g.torque)
    )
}

fn print_summary(s: &Settings, d: &Discovery, written: &[PathBuf]) {
    println!(
        "discover: {} runs of {} ({} conditions, {} folds, seed {})",
        d.runs,
        s.batches.join(", "),
        d.conditions,
        d.folds,
        s.seed
    );
    for (state, src) in &s.soil_sources {
        println!("  soil {state}: {src}");
    }
    if !s.skipped.is_empty() {
        println!(
            "  skipped {} runs: {}",
            s.skipped.len(),
            s.skipped.join("; ")
        );
    }
    println!(
        "baseline (classical, a0 and a1 calibrated): held-out gap {}",
        gap_text(&d.baseline.gap)
    );
    for w in d.baseline.where_statements.iter().take(5) {
        println!("  where: {}", w.text);
    }
    for st in &d.steps {
        let e = &st.evidence;
        println!(
            "+ {}: held-out gap {:.3} -> {:.3} (-{:.0} %, {:.1} standard errors, dAICc {:.1})",
            st.effect,
            e.gap_before.combined,
            e.gap_after.combined,
            100.0 * e.relative_drop,
            e.drop_in_se,
            e.delta_aicc
        );
        if let Some(w) = &st.where_statement {
            println!("  exposed by {}: {}", w.covariate.label(), w.text);
        }
        for c in st
            .coefficients
            .iter()
            .filter(|c| c.name.starts_with(&format!("{}.", st.effect)))
        {
            match c.ci95 {
                Some([lo, hi]) => println!("  {} = {:.4} [{lo:.4}, {hi:.4}]", c.name, c.value),
                None => println!("  {} = {:.4} (no interval)", c.name, c.value),
            }
        }
    }
    for p in &d.confounded {
        println!(
            "confounded: {} and {} (|cos| = {:.3}): {}",
            p.a, p.b, p.cos, p.decision
        );
    }
    println!(
        "final [{}]: held-out gap {}",
        d.named_effects.join(", "),
        gap_text(&d.final_stage.gap)
    );
    if d.unexplained.is_empty() {
        println!("unexplained: no structure left above the thresholds");
    }
    for u in &d.unexplained {
        println!("unexplained: {}", u.text);
    }
    for p in written {
        println!("wrote {}", p.display());
    }
}
