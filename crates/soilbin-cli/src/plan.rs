//! `soilbin plan --catalog DIR --fit FIT.json [--discovery DIR] --budget N [--wheels …]
//! [--loads MIN..MAX] [--slips MIN..MAX] [--speeds MIN..MAX] --out PLAN.csv`: flags →
//! `soilbin_workflow::plan::PlanSettings` → `soilbin_workflow::plan::run` → print the plan.

use anyhow::{Context, Result};
use soilbin_workflow::plan::{
    PlanSettings, RIG_LOADS_N, RIG_SLIPS, RIG_SPEEDS_MM_S, parse_range, run as run_plan, summary,
};
use std::path::PathBuf;
use std::process::ExitCode;

/// Flags of `soilbin plan`.
#[derive(Debug, clap::Args)]
#[command(after_help = "Examples:\n  \
    soilbin plan --catalog catalog/ --fit fit.json --budget 4 --out plan.csv\n  \
    soilbin plan --catalog catalog/ --fit fit.json --discovery disc/ --budget 6 --slips 0..0.6 --loads 20..100 --out plan.csv")]
pub struct Args {
    /// Catalog folder: its runs are the trials already made.
    #[arg(long)]
    pub catalog: PathBuf,
    /// Only the runs of these batches (default all).
    #[arg(long)]
    pub batch: Vec<String>,
    /// Fit file from `soilbin fit` (its fitted parameters and run-to-run scatter).
    #[arg(long)]
    pub fit: PathBuf,
    /// Discovery folder (or its discovery.json): plan for the effects it left undecided
    /// (insufficient data, confounded, not identifiable) and separate its confounded pairs.
    #[arg(long)]
    pub discovery: Option<PathBuf>,
    /// At most this many trials.
    #[arg(long)]
    pub budget: usize,
    /// Wheel ids to plan on (default every wheel of the catalog's runs).
    #[arg(long, value_delimiter = ',')]
    pub wheels: Vec<String>,
    /// Vertical loads, N, MIN..MAX (default the rig's 0..100).
    #[arg(long)]
    pub loads: Option<String>,
    /// Slips, MIN..MAX (default the rig's 0..0.6).
    #[arg(long)]
    pub slips: Option<String>,
    /// Carriage speeds, mm/s, MIN..MAX (default the rig's 0..50).
    #[arg(long)]
    pub speeds: Option<String>,
    /// Parameters to pin (comma-separated, e.g. slip_sinkage.n1): the plan shrinks their
    /// intervals, the other parameters fitted beside them (Ds-optimal); default every fitted
    /// parameter and undecided effect (D-optimal).
    #[arg(long = "for", value_delimiter = ',')]
    pub focus: Vec<String>,
    /// The plan (CSV): wheel, soil_state, load_N, slip, speed_mm_s, purpose, expected_gain,
    /// gain_unit, why.
    #[arg(long)]
    pub out: PathBuf,
}

fn range(flag: &str, text: Option<&str>, default: (f64, f64)) -> Result<(f64, f64)> {
    match text {
        None => Ok(default),
        Some(t) => parse_range(t)
            .map_err(anyhow::Error::msg)
            .with_context(|| format!("{flag} {t}")),
    }
}

pub fn run(args: Args) -> Result<ExitCode> {
    let settings = PlanSettings {
        catalog: args.catalog,
        batches: args.batch,
        fit: args.fit,
        discovery: args.discovery,
        budget: args.budget,
        wheels: args.wheels,
        loads_n: range("--loads", args.loads.as_deref(), RIG_LOADS_N)?,
        slips: range("--slips", args.slips.as_deref(), RIG_SLIPS)?,
        speeds_mm_s: range("--speeds", args.speeds.as_deref(), RIG_SPEEDS_MM_S)?,
        focus: args.focus,
        out: args.out,
    };
    let run = crate::spinner(false, "planning", || run_plan(&settings))?;
    for s in &run.skipped {
        eprintln!("warning: {s}");
    }
    print!("{}", summary(&run));
    eprintln!(
        "planned {} trials from {} candidates into {}",
        run.rows.len(),
        run.candidates,
        settings.out.display()
    );
    Ok(ExitCode::SUCCESS)
}
