//! `soilbin`: the command-line front of the soilbin toolkit.
//!
//! Glue only: each command parses its flags (clap), resolves them into a settings struct, and
//! calls the library crates. This is the only crate that prints or uses anyhow.

use clap::{Parser, Subcommand};
use std::process::ExitCode;

mod batches;
mod demo;
mod discover;
mod fit;
mod ingest;
mod plan;
mod predict;
mod report;
mod schema;
mod simulate;

/// Single-wheel soil-bin experiments on lunar-rover wheels.
#[derive(Debug, Parser)]
#[command(
    name = "soilbin",
    version,
    about = "soilbin turns single-wheel soil-bin trials of lunar-rover wheels into a catalog, fits the terramechanics model and its corrections, names what the model misses, and reports.",
    long_about = None
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Predict sinkage, drawbar pull, torque and efficiency at operating points.
    Predict(predict::Args),
    /// Ingest trial batches into a catalog.
    Ingest(ingest::IngestArgs),
    /// List the trials of a catalog.
    Trials(ingest::TrialsArgs),
    /// List the batches of a catalog.
    Batches(batches::BatchesArgs),
    /// Remove batches from a catalog.
    Remove(batches::RemoveArgs),
    /// Fit soil parameters, stress calibration, effects and correction factors to a catalog.
    Fit(fit::Args),
    /// Write a synthetic batch in the laboratory's formats.
    Simulate(simulate::Args),
    /// Find what the classical model misses: name the missing effects, add them, show the gap shrink.
    Discover(discover::Args),
    /// Write the report (PDF, HTML, SVG figures, summary.json) of a catalog's runs.
    Report(report::Args),
    /// Simulate a campaign, ingest it and report on it, printing each stage.
    Demo(demo::Args),
    /// Propose the next trials: those that best pin the fitted coefficients and separate what
    /// the runs cannot decide.
    Plan(plan::Args),
    /// Print the JSON Schema of a file soilbin reads or writes (without a name: list them).
    Schema(schema::Args),
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Predict(a) => predict::run(a),
        Command::Ingest(a) => ingest::run_ingest(a),
        Command::Trials(a) => ingest::run_trials(a),
        Command::Batches(a) => batches::run_batches(a),
        Command::Remove(a) => batches::run_remove(a),
        Command::Fit(a) => fit::run(a),
        Command::Simulate(a) => simulate::run(a),
        Command::Discover(a) => discover::run(a),
        Command::Report(a) => report::run(a),
        Command::Demo(a) => demo::run(a),
        Command::Plan(a) => plan::run(a),
        Command::Schema(a) => schema::run(a),
    };
    match result {
        Ok(code) => code,
        Err(e) => {
            eprintln!("error: {}", render(&e));
            ExitCode::FAILURE
        }
    }
}

/// Run `work` under a spinner saying `what` on a terminal (none with `quiet` or when stderr is
/// not a terminal).
pub(crate) fn spinner<T>(quiet: bool, what: &str, work: impl FnOnce() -> T) -> T {
    use std::io::IsTerminal;
    let bar = (!quiet && std::io::stderr().is_terminal()).then(|| {
        let b = indicatif::ProgressBar::new_spinner();
        b.set_message(what.to_string());
        b.enable_steady_tick(std::time::Duration::from_millis(120));
        b
    });
    let out = work();
    if let Some(b) = bar {
        b.finish_and_clear();
    }
    out
}

/// The error and its causes on one line, like anyhow's `{:#}`, but without repeating a cause
/// that an outer message already quotes (library errors often show their source in their text).
pub(crate) fn render(e: &anyhow::Error) -> String {
    let mut out = String::new();
    for cause in e.chain() {
        let text = cause.to_string();
        if out.contains(&text) {
            continue;
        }
        if !out.is_empty() {
            out.push_str(": ");
        }
        out.push_str(&text);
    }
    out
}
