//! `soilbin demo [--out DIR] [--config CAMPAIGN.toml]`: the whole pipeline on a simulated
//! campaign (`soilbin_workflow::demo::run`: simulate → ingest → fit → discover → report),
//! printing each stage.

use anyhow::Result;
use indicatif::ProgressBar;
use soilbin_workflow::demo::{DemoSettings, run as run_demo};
use std::io::IsTerminal;
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Instant;

/// Flags of `soilbin demo`.
#[derive(Debug, clap::Args)]
#[command(
    after_help = "Input: a simulator campaign (TOML, schemas/campaign.schema.json: wheels \
with radius and width in m, soil parameters in SI units, loads in N, slips, speeds in mm/s, the \
hidden effects).\n\n\
Example:\n  cargo run --release -- demo\n\
    simulates datasets/campaigns/demo.toml into reports/demo/batch, ingests it into\n\
    reports/demo/catalog, fits, discovers and writes reports/demo/report.pdf"
)]
pub struct Args {
    /// Output folder: batch/, truth.json, catalog/, fit.json, discovery/, report.pdf,
    /// report.html, summary.json, figures/.
    #[arg(long, default_value = "reports/demo")]
    pub out: PathBuf,
    /// Campaign to simulate (TOML, schemas/campaign.schema.json).
    #[arg(long, default_value = "datasets/campaigns/demo.toml")]
    pub config: PathBuf,
    /// Print nothing but errors.
    #[arg(long)]
    pub quiet: bool,
}

pub fn run(args: Args) -> Result<ExitCode> {
    let t0 = Instant::now();
    // A spinner naming the running stage, on a terminal only; stage lines print above it.
    let bar = if !args.quiet && std::io::stdout().is_terminal() {
        let b = ProgressBar::new_spinner();
        b.enable_steady_tick(std::time::Duration::from_millis(120));
        b
    } else {
        ProgressBar::hidden()
    };
    let say = |s: String| {
        if args.quiet {
        } else if bar.is_hidden() {
            println!("{s}");
        } else {
            bar.println(s);
        }
    };
    let settings = DemoSettings {
        out: args.out.clone(),
        config: args.config.clone(),
    };
    let result = run_demo(&settings, &|m| bar.set_message(m.to_string()), &say);
    bar.finish_and_clear();
    result?;
    say(format!("demo done in {:.1} s", t0.elapsed().as_secs_f64()));
    Ok(ExitCode::SUCCESS)
}
