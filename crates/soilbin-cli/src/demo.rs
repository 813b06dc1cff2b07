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
    after_help = "Five stages, each the library function its command runs: 1 simulate a \
campaign (the built-in demo campaign, or --config: TOML, wheels in m, soil parameters in SI \
units, loads in N, slips, speeds in mm/s, the hidden effects) into OUT/batch; 2 ingest it into \
OUT/catalog; 3 fit (OUT/fit.json); 4 discover what the classical model misses \
(OUT/discovery/); 5 write the report (OUT/report.pdf, report.html, summary.json, figures/).\n\n\
Example:\n  soilbin demo\n    \
writes into ./soilbin-demo (reports/demo inside a soilbin checkout)"
)]
pub struct Args {
    /// Output folder: batch/, truth.json, catalog/, fit.json, discovery/, report.pdf,
    /// report.html, summary.json, figures/ (default ./soilbin-demo; reports/demo inside a
    /// soilbin checkout).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Campaign to simulate (TOML, `soilbin schema campaign`; default the built-in demo
    /// campaign).
    #[arg(long)]
    pub config: Option<PathBuf>,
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
        out: args
            .out
            .clone()
            .unwrap_or_else(soilbin_workflow::demo::default_out),
        config: args.config.clone(),
    };
    let result = run_demo(&settings, &|m| bar.set_message(m.to_string()), &say);
    bar.finish_and_clear();
    result?;
    say(format!("demo done in {:.1} s", t0.elapsed().as_secs_f64()));
    Ok(ExitCode::SUCCESS)
}
