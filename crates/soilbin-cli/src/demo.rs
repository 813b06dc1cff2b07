//! `soilbin demo [--out DIR] [--config CAMPAIGN.toml]`: the whole pipeline on a simulated
//! campaign, printing each stage: simulate (soilbin-sim) → ingest (soilbin-ingest) → report
//! (soilbin-report, predictions from soilbin-model).

use anyhow::{Context, Result};
use soilbin_ingest::catalog::{CatalogReader, CatalogWriter, IngestSettings};
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Instant;

/// Flags of `soilbin demo`.
#[derive(Debug, clap::Args)]
#[command(after_help = "Example:\n  cargo run --release -- demo\n\
    simulates datasets/campaigns/demo.toml into reports/demo/batch, ingests it into\n\
    reports/demo/catalog and writes reports/demo/report.pdf")]
pub struct Args {
    /// Output folder: batch/, truth.json, catalog/, report.pdf, report.html, summary.json, figures/.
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
    let say = |s: String| {
        if !args.quiet {
            println!("{s}");
        }
    };
    let campaign = soilbin_sim::Campaign::from_path(&args.config)
        .with_context(|| format!("cannot read campaign {}", args.config.display()))?;
    let seed = campaign.seed.unwrap_or(0);
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("cannot create {}", args.out.display()))?;

    // 1. Simulate: a fresh batch folder each time (simulate refuses a non-empty one).
    let t = Instant::now();
    let batch_dir = args.out.join("batch");
    if batch_dir.exists() {
        std::fs::remove_dir_all(&batch_dir).with_context(|| {
            format!(
                "cannot clear the previous demo batch {}",
                batch_dir.display()
            )
        })?;
    }
    let sim = soilbin_sim::simulate(&campaign, seed)?;
    sim.write(&batch_dir)
        .with_context(|| format!("writing the batch to {}", batch_dir.display()))?;
    sim.write_truth(&args.out.join("truth.json"))?;
    let truth = sim.truth();
    say(format!(
        "1/3 simulate: {} runs, {} plate and {} shear tests ({:.1} MB) from {} with seed {seed} -> {} ({:.1} s)",
        truth.runs.len(),
        truth.plate_tests.len(),
        truth.shear_tests.len(),
        sim.size_bytes() as f64 / 1e6,
        args.config.display(),
        batch_dir.display(),
        t.elapsed().as_secs_f64()
    ));

    // 2. Ingest into the demo's catalog (replacing the previous demo batch).
    let t = Instant::now();
    let catalog = args.out.join("catalog");
    let batch = soilbin_ingest::read_batch(&batch_dir)
        .with_context(|| format!("cannot read batch {}", batch_dir.display()))?;
    let runs = batch.trials.len();
    let dropped: u64 = batch.trials.iter().map(|t| t.dropped_rows).sum();
    let spikes: u64 = batch.trials.iter().map(|t| t.spikes_removed).sum();
    CatalogWriter::open(&catalog)
        .and_then(|mut w| w.ingest(&batch, &IngestSettings { replace: true }))
        .with_context(|| format!("cannot ingest into {}", catalog.display()))?;
    say(format!(
        "2/3 ingest: {runs} runs, {dropped} dropped rows, {spikes} spikes removed -> {} ({:.1} s)",
        catalog.display(),
        t.elapsed().as_secs_f64()
    ));

    // 3. Report.
    let t = Instant::now();
    let reader = CatalogReader::open(&catalog)?;
    let data = reader.load(&[])?;
    let sources = crate::report::Sources {
        reader,
        data,
        fit: None,
        discovery: None,
        notes: vec![format!(
            "Demo: a campaign simulated from {} (seed {seed}); the hidden effects are in {}.",
            args.config.display(),
            args.out.join("truth.json").display()
        )],
    };
    let title = format!("soilbin demo: {}", campaign.campaign);
    let input = crate::report::build_input(&sources, &title)?;
    let report = soilbin_report::render(&input).context("cannot render the report")?;
    crate::report::write_report(&args.out, &report)?;
    say(format!(
        "3/3 report: {} figures, {} pages -> {} ({:.1} s)",
        report.figures.len(),
        report.summary.pages,
        args.out.join("report.pdf").display(),
        t.elapsed().as_secs_f64()
    ));
    for n in &report.summary.notes {
        say(format!("  note: {n}"));
    }
    say(format!("demo done in {:.1} s", t0.elapsed().as_secs_f64()));
    Ok(ExitCode::SUCCESS)
}
