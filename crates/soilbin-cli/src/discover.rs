//! `soilbin discover --catalog DIR [--batch NAME...] [--seed N] [--soil-form bekker|reece]
//! [--outer-folds N] --out DIR`: flags →
//! `soilbin_workflow::discover::DiscoverSettings` → `soilbin_workflow::discover::run` (a
//! progress bar on a terminal) → print its summary.

use anyhow::Result;
use indicatif::{ProgressBar, ProgressStyle};
use soilbin_discover::Tick;
use soilbin_workflow::discover::{DiscoverSettings, run as run_discover, summary};
use std::io::IsTerminal;
use std::path::PathBuf;
use std::process::ExitCode;

/// Flags of `soilbin discover`.
#[derive(Debug, clap::Args)]
#[command(
    after_help = "Inputs: the catalog's trials (load in N, measured slip, carriage speed in mm/s, \
steady sinkage in m, drawbar pull in N, torque in N·m), plate tests (sinkage in m, pressure in Pa) \
and shear tests (normal stress and shear stress in Pa, displacement in m).\n\n\
Writes into --out: discovery.json (`soilbin schema discovery`), model.json (a model file \
for predict and simulate), discovery-gap.svg and discovery-residuals-<n>-<effect>.svg.\n\n\
Example, from a soilbin checkout (its datasets/ holds the example batches and campaigns):\n  soilbin ingest datasets/2011-05-natural datasets/2011-06-loose --catalog CAT\n  \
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
    /// Pressure–sinkage form of the plate fit, as `soilbin fit --soil-form`.
    #[arg(long, value_enum, default_value_t = crate::fit::SoilFormArg::Bekker)]
    pub soil_form: crate::fit::SoilFormArg,
    /// Outer folds of the nested cross-validation, the honest gain: the whole selection
    /// redone without each fold's conditions (0: none, the inner figure only: about a sixth of
    /// the time, for a quick look).
    #[arg(long, default_value_t = soilbin_discover::Options::default().outer_folds)]
    pub outer_folds: usize,
    /// Output folder (created if missing).
    #[arg(long)]
    pub out: PathBuf,
}

pub fn run(args: Args) -> Result<ExitCode> {
    let settings = DiscoverSettings {
        catalog: args.catalog,
        batches: args.batches,
        seed: args.seed,
        out: args.out,
        soil_form: args.soil_form.into(),
        outer_folds: args.outer_folds,
    };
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
    let run = run_discover(&settings, &tick);
    bar.finish_and_clear();
    print!("{}", summary(&run?));
    Ok(ExitCode::SUCCESS)
}
