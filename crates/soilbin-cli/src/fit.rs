//! `soilbin fit --catalog DIR [--batch NAME...] [--effects none|all|ID,...] [--no-corrections]
//! [--bootstrap N] [--seed N] [--soil-test-error FILE] [--soil-form bekker|reece]
//! [--per-state auto|shared] --out FIT.json`: flags → `soilbin_workflow::fit::FitSettings` →
//! `soilbin_workflow::fit::run` → print its summary.

use anyhow::{Context, Result};
use soilbin_fit::pipeline::{EffectsChoice, FitOptions};
use soilbin_workflow::fit::{FitSettings, default_options, run as run_fit, summary};
use std::path::PathBuf;
use std::process::ExitCode;

/// The help of `--effects`, naming the ids of the model's registry.
fn effects_help() -> String {
    format!(
        "Effects to fit: `none`, `all` (every effect the design can identify) or a comma list of ids ({})",
        soilbin_model::EffectId::all_ids()
    )
}

/// `--soil-form`: which pressure–sinkage law the plate tests are fitted in.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum SoilFormArg {
    Bekker,
    Reece,
}

impl From<SoilFormArg> for soilbin_model::SoilForm {
    fn from(a: SoilFormArg) -> Self {
        match a {
            SoilFormArg::Bekker => soilbin_model::SoilForm::Bekker,
            SoilFormArg::Reece => soilbin_model::SoilForm::Reece,
        }
    }
}

/// `--per-state`: whether a0, a1 and the effects may be fitted per soil state.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum PerStateArg {
    Auto,
    Shared,
}

impl From<PerStateArg> for soilbin_fit::per_state::PerStateChoice {
    fn from(a: PerStateArg) -> Self {
        match a {
            PerStateArg::Auto => soilbin_fit::per_state::PerStateChoice::Auto,
            PerStateArg::Shared => soilbin_fit::per_state::PerStateChoice::Shared,
        }
    }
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
    /// The laboratory's own soil-test error (JSON, `soilbin schema soil-test-error`), e.g.
    /// {"level": 0.9, "errors": [{"parameter": "kphi", "relative": 0.16}, {"parameter": "n",
    /// "absolute": 0.05}]}: the sensitivity to soil-test error draws those parameters from it
    /// instead of from the plate fit's covariance.
    #[arg(long)]
    pub soil_test_error: Option<PathBuf>,
    /// Pressure–sinkage form of the plate fit: `bekker` p = (kc/b + kphi)·zⁿ, or `reece`
    /// p = (c·k′c + ρ·g·b·k′φ)·(z/b)ⁿ with c from the shear tests and ρ from batch.toml's
    /// `[soil_state.<state>] density_kg_m3`.
    #[arg(long, value_enum, default_value_t = SoilFormArg::Bekker)]
    pub soil_form: SoilFormArg,
    /// Per soil state: `auto` fits a0, a1 and each effect's coefficients per soil state where
    /// every state has at least 6 test conditions and 3 per coefficient, identifies the effect
    /// on its own runs, and the states' values differ (Wald's test, p < 0.001); `shared`
    /// fits everything once for all states.
    #[arg(long, value_enum, default_value_t = PerStateArg::Auto)]
    pub per_state: PerStateArg,
    /// Fit file to write (JSON, a model file: `soilbin schema model`).
    #[arg(long)]
    pub out: PathBuf,
    /// No progress spinner (there is none anyway when stderr is not a terminal).
    #[arg(long)]
    pub quiet: bool,
}

pub fn run(args: Args) -> Result<ExitCode> {
    let t0 = std::time::Instant::now();
    let effects: EffectsChoice = args
        .effects
        .parse()
        .with_context(|| format!("--effects {}", args.effects))?;
    let settings = FitSettings {
        catalog: args.catalog.clone(),
        batches: args.batches.clone(),
        options: FitOptions {
            effects,
            corrections: !args.no_corrections,
            bootstrap: args.bootstrap,
            seed: args.seed,
            soil_form: args.soil_form.into(),
            per_state: args.per_state.into(),
            ..default_options()
        },
        soil_test_error: args.soil_test_error.clone(),
        out: args.out.clone(),
    };
    soilbin_workflow::fit::check(&settings)?;
    let what = if args.bootstrap > 0 {
        format!("fitting, then {} bootstrap resamples", args.bootstrap)
    } else {
        "fitting".to_string()
    };
    let run = crate::spinner(args.quiet, &what, || run_fit(&settings))?;
    print!("{}", summary(&run));
    println!(
        "wrote {} in {:.2} s",
        settings.out.display(),
        t0.elapsed().as_secs_f64()
    );
    Ok(ExitCode::SUCCESS)
}
