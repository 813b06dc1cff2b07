//! `soilbin fit --catalog DIR [--batch NAME...] [--effects none|all|ID,...] [--no-corrections]
//! [--bootstrap N] [--seed N] --out FIT.json`.
//!
//! Resolve the flags (open the catalog read-only, load the trials, plate and shear tables,
//! convert every trial through `TrialSummary::point_spec` → `PointSpec::resolve`), run
//! `soilbin_fit::fit_all`, write FIT.json (a model file with corrections and a typed `fit`
//! section) through a temporary file renamed into place, and print the summary.

use anyhow::{Context, Result, bail};
use soilbin_fit::pipeline::{EffectsChoice, FitInput, FitOptions, fit_all};
use soilbin_ingest::catalog::CatalogReader;
use soilbin_model::ModelFile;
use soilbin_model::fit_record::{FitRecord, ProblemRecord};
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

/// The help of `--effects`, naming the ids of the model's registry.
fn effects_help() -> String {
    format!(
        "Effects to fit: `none`, `all` (every effect the design can identify) or a comma list of ids ({})",
        soilbin_model::EffectId::all_ids()
    )
}

/// Flags of `soilbin fit`.
#[derive(Debug, clap::Args)]
#[command(
    after_help = "Inputs come from the catalog: trials (load_N, slip, speed, sinkage_m, \
drawbar_N, torque_Nm), plate tests (plate_width_m, sinkage_m, pressure_Pa) and shear tests \
(normal_stress_Pa, shear_disp_m, shear_stress_Pa), SI units.\n\n\
Example:\n  soilbin fit --catalog cat --effects all --bootstrap 50 --seed 7 --out fit.json\n  \
soilbin predict --model fit.json --points points.csv --out pred.csv"
)]
pub struct Args {
    /// Catalog folder (from `soilbin ingest`); only read.
    #[arg(long)]
    pub catalog: PathBuf,
    /// Only these batches (repeatable; default: every batch of the catalog).
    #[arg(long = "batch")]
    pub batches: Vec<String>,
    // The help lists the ids from the model's registry (`effects_help`).
    #[arg(long, default_value = "all", help = effects_help())]
    pub effects: String,
    /// Do not fit correction factors.
    #[arg(long)]
    pub no_corrections: bool,
    /// Bootstrap resamples over whole test conditions (0: none).
    #[arg(long, default_value_t = 0)]
    pub bootstrap: u32,
    /// Seed of the bootstrap and of the Monte Carlo sensitivity.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Fit file to write (JSON, a model file: schemas/model.schema.json).
    #[arg(long)]
    pub out: PathBuf,
    /// No progress spinner (there is none anyway when stderr is not a terminal).
    #[arg(long)]
    pub quiet: bool,
}

/// Resolved settings: the fit's input and options.
struct Settings {
    input: FitInput,
    options: FitOptions,
    skipped: Vec<String>,
    out: PathBuf,
}

pub fn run(args: Args) -> Result<ExitCode> {
    let t0 = std::time::Instant::now();
    let s = resolve(&args)?;
    // The fit takes a second, a bootstrap of many resamples longer: a spinner on a terminal.
    let bar = (!args.quiet && std::io::stderr().is_terminal()).then(|| {
        let b = indicatif::ProgressBar::new_spinner();
        b.set_message(if s.options.bootstrap > 0 {
            format!(
                "fitting {} runs, then {} bootstrap resamples",
                s.input.runs.len(),
                s.options.bootstrap
            )
        } else {
            format!("fitting {} runs", s.input.runs.len())
        });
        b.enable_steady_tick(std::time::Duration::from_millis(120));
        b
    });
    let outcome = fit_all(&s.input, &s.options).context("the fit failed");
    if let Some(b) = bar {
        b.finish_and_clear();
    }
    let outcome = outcome?;
    outcome
        .model_file
        .build()
        .map_err(|e| anyhow::anyhow!("the fitted model file does not validate: {e}"))?;
    write_json(&s.out, &outcome.model_file)?;
    print_summary(&outcome.model_file, &s, t0.elapsed());
    Ok(ExitCode::SUCCESS)
}

fn resolve(args: &Args) -> Result<Settings> {
    // Before the fit: a bad --out must not cost the user the fit's time.
    crate::output::check_output("--out", &args.out)?;
    crate::output::refuse_inside("--out", &args.out, "--catalog", &args.catalog)?;
    let effects: EffectsChoice = args
        .effects
        .parse()
        .with_context(|| format!("--effects {}", args.effects))?;
    let reader = CatalogReader::open(&args.catalog)
        .with_context(|| format!("cannot open catalog {}", args.catalog.display()))?;
    let data = reader
        .load(&args.batches)
        .with_context(|| format!("cannot read catalog {}", args.catalog.display()))?;
    let crate::runs::CatalogRuns { input, skipped } = crate::runs::from_catalog(&data);
    if input.runs.is_empty() {
        bail!(
            "catalog {}: no trial with a measured slip and speed in {}",
            args.catalog.display(),
            if args.batches.is_empty() {
                "any batch".to_string()
            } else {
                format!("batches {}", args.batches.join(", "))
            }
        );
    }
    let options = FitOptions {
        effects,
        corrections: !args.no_corrections,
        bootstrap: args.bootstrap,
        seed: args.seed,
        version: Some(env!("CARGO_PKG_VERSION").to_string()),
        ..FitOptions::default()
    };
    Ok(Settings {
        input,
        options,
        skipped,
        out: args.out.clone(),
    })
}

fn write_json(out: &Path, file: &ModelFile) -> Result<()> {
    let text = serde_json::to_string_pretty(file).context("cannot serialize the fit")? + "\n";
    crate::output::write_atomic(out, |w| Ok(w.write_all(text.as_bytes())?))
}

fn fmt_opt(v: Option<f64>) -> String {
    v.map_or_else(|| "-".to_string(), |v| format!("{v:.4}"))
}

fn print_problem(p: &ProblemRecord) {
    let s = &p.stats;
    println!(
        "\n[{}] points {}, parameters {}, status {}, iterations {}, reduced chi2 {}, R2 {}, AIC {}, BIC {}{}",
        p.problem,
        s.points,
        s.parameters,
        s.status,
        s.iterations,
        fmt_opt(s.reduced_chi2),
        fmt_opt(s.r2),
        fmt_opt(s.aic),
        fmt_opt(s.bic),
        if p.left_out > 0 {
            format!(", {} points left out", p.left_out)
        } else {
            String::new()
        }
    );
    for e in &p.estimates {
        let err = match (e.std_err, e.ci95) {
            (Some(se), Some([lo, hi])) => format!("± {se:.4e}  95% [{lo:.6}, {hi:.6}]"),
            _ => "± -".to_string(),
        };
        let boot = e
            .bootstrap_ci95
            .map(|[lo, hi]| format!("  bootstrap [{lo:.6}, {hi:.6}]"))
            .unwrap_or_default();
        let given = e
            .given
            .map(|g| format!("  (given {g})"))
            .unwrap_or_default();
        let flags = match (e.at_bound, e.identifiable) {
            (true, _) => "  AT BOUND",
            (false, false) => "  NOT IDENTIFIABLE",
            _ => "",
        };
        println!(
            "  {:<28} {:>14.6} {err}{boot}{given}{flags}",
            e.name, e.value
        );
    }
}

fn print_summary(file: &ModelFile, s: &Settings, elapsed: std::time::Duration) {
    let Some(rec): Option<&FitRecord> = file.fit.as_ref() else {
        return;
    };
    println!(
        "fit of {} runs, {} plate and {} shear tests from {}; effects: {}",
        s.input.runs.len(),
        s.input.plate_tests.len(),
        s.input.shear_tests.len(),
        rec.batches.join(", "),
        if rec.effects.is_empty() {
            "none".to_string()
        } else {
            rec.effects.join(", ")
        }
    );
    for so in &rec.soils {
        println!("soil state {}: parameters {}", so.soil_state, so.source);
    }
    for p in &rec.problems {
        print_problem(p);
    }
    println!(
        "\nerror table: mean / worst relative error (|pred - meas| / |meas|; drawbar pull and rolling resistance relative to the load where |meas| < 5 % of the load)"
    );
    println!(
        "  {:<6} {:<8} {:<19} {:>5} {:>17} {:>17} {:>17}",
        "wheel", "state", "quantity", "runs", "classical", "model", "corrected"
    );
    let pct = |m: Option<f64>, w: Option<f64>| match (m, w) {
        (Some(m), Some(w)) => format!("{:.1}% / {:.1}%", 100.0 * m, 100.0 * w),
        _ => "-".to_string(),
    };
    for r in &rec.error_tables {
        println!(
            "  {:<6} {:<8} {:<19} {:>5} {:>17} {:>17} {:>17}",
            r.wheel,
            r.soil_state,
            r.quantity,
            r.runs,
            pct(Some(r.classical_mean), Some(r.classical_worst)),
            pct(r.model_mean, r.model_worst),
            pct(r.corrected_mean, r.corrected_worst)
        );
    }
    if !rec.sensitivity.is_empty() {
        println!("\nsensitivity to soil-test error (kc, kphi, n; 90 % relative change):");
        for x in &rec.sensitivity {
            println!(
                "  {:<8} {:<19} mean {:.2}%  worst {:.2}%  dominant {}",
                x.soil_state,
                x.quantity,
                100.0 * x.rel_error_90,
                100.0 * x.worst_rel_error_90,
                x.dominant
            );
        }
    }
    for w in s.skipped.iter().chain(&rec.warnings) {
        println!("warning: {w}");
    }
    println!(
        "wrote {} in {:.2} s",
        s.out.display(),
        elapsed.as_secs_f64()
    );
}
