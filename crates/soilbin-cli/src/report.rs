//! `soilbin report --catalog DIR [--batch NAME...] [--fit FIT.json] [--discovery DIR] [--gravity G] --out DIR`:
//! flags → `soilbin_workflow::report::ReportSettings` → `soilbin_workflow::report::run` → print.

use anyhow::Result;
use soilbin_workflow::report::{ReportSettings, run as run_report, summary};
use std::path::PathBuf;
use std::process::ExitCode;

/// Flags of `soilbin report`.
#[derive(Debug, clap::Args)]
#[command(
    after_help = "Inputs: the catalog's trials (load in N, measured slip, carriage speed in mm/s, \
steady sinkage in m, drawbar pull in N, torque in N·m, logged samples of one lugged run), plate \
tests (sinkage in m, pressure in Pa) and shear tests (stresses in Pa, displacement in m); FIT.json \
from `soilbin fit` (without it the report fits first, as `soilbin fit` with its defaults); \
DIR/discovery.json from `soilbin discover`.\n\n\
Writes into --out: report.pdf, report.html (figures inline, no network), summary.json \
(`soilbin schema report-summary`) and figures/*.svg.\n\n\
Example, from a soilbin checkout (its datasets/ holds the example batches and campaigns):\n  soilbin ingest datasets/2011-05-natural datasets/2011-06-loose --catalog cat\n  \
soilbin discover --catalog cat --out disc\n  \
soilbin report --catalog cat --discovery disc --out reports/cat"
)]
pub struct Args {
    /// Catalog folder (from `soilbin ingest`).
    #[arg(long)]
    pub catalog: PathBuf,
    /// Only these batches (repeatable; default: every batch of the catalog).
    #[arg(long = "batch")]
    pub batches: Vec<String>,
    /// Fitted model file (JSON, `soilbin schema model`) for the corrected predictions.
    #[arg(long)]
    pub fit: Option<PathBuf>,
    /// Discovery folder holding discovery.json (from `soilbin discover`).
    #[arg(long)]
    pub discovery: Option<PathBuf>,
    /// Also draw the fitted model's curves at this gravity (m/s², e.g. 1.62 for the Moon)
    /// beside those at the gravity the runs were taken at, for the same mass; the soils are
    /// converted as `soilbin predict --gravity` converts them.
    #[arg(long, value_name = "G")]
    pub gravity: Option<f64>,
    /// Output folder: report.pdf, report.html, summary.json, figures/*.svg.
    #[arg(long)]
    pub out: PathBuf,
    /// Print nothing but errors.
    #[arg(long)]
    pub quiet: bool,
}

pub fn run(args: Args) -> Result<ExitCode> {
    let t0 = std::time::Instant::now();
    let settings = ReportSettings {
        catalog: args.catalog,
        batches: args.batches,
        fit: args.fit,
        discovery: args.discovery,
        out: args.out,
        gravity_m_s2: args.gravity,
    };
    soilbin_workflow::report::check(&settings)?;
    if settings.fit.is_none() && !args.quiet {
        println!("fitting (no --fit given; as `soilbin fit` with its defaults) ...");
    }
    let report = run_report(&settings)?;
    if !args.quiet {
        print!("{}", summary(&settings.out, &report, t0.elapsed()));
    }
    Ok(ExitCode::SUCCESS)
}
