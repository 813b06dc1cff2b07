//! `soilbin demo [--out DIR] [--config CAMPAIGN.toml]`: the whole pipeline on a simulated
//! campaign, printing each stage: simulate (soilbin-sim) → ingest (soilbin-ingest) → fit
//! (soilbin-fit) → discover (soilbin-discover) → report (soilbin-report, predictions from
//! soilbin-model).

use anyhow::{Context, Result};
use indicatif::ProgressBar;
use soilbin_ingest::catalog::{CatalogReader, CatalogWriter, IngestSettings};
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
    let campaign = soilbin_sim::Campaign::from_path(&args.config)
        .with_context(|| format!("cannot read campaign {}", args.config.display()))?;
    let seed = campaign.seed.unwrap_or(0);
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("cannot create {}", args.out.display()))?;

    bar.set_message("simulating ...");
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
    let truth_json = sim.truth_json();
    crate::output::write_atomic(&args.out.join("truth.json"), |w| {
        Ok(w.write_all(truth_json.as_bytes())?)
    })?;
    let truth = sim.truth();
    say(format!(
        "1/5 simulate: {} runs, {} plate and {} shear tests ({:.1} MB) from {} with seed {seed} -> {} ({:.1} s)",
        truth.runs.len(),
        truth.plate_tests.len(),
        truth.shear_tests.len(),
        sim.size_bytes() as f64 / 1e6,
        args.config.display(),
        batch_dir.display(),
        t.elapsed().as_secs_f64()
    ));

    bar.set_message("ingesting ...");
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
        "2/5 ingest: {runs} runs, {dropped} dropped rows, {spikes} spikes removed -> {} ({:.1} s)",
        catalog.display(),
        t.elapsed().as_secs_f64()
    ));

    bar.set_message("fitting ...");
    // 3. Fit (as `soilbin fit` with its defaults).
    let t = Instant::now();
    let reader = CatalogReader::open(&catalog)?;
    let data = reader.load(&[])?;
    let (fit, _) = crate::report::fit_catalog(&data)?;
    let fit_path = args.out.join("fit.json");
    let text = serde_json::to_string_pretty(&fit).context("cannot serialize the fit")? + "\n";
    crate::output::write_atomic(&fit_path, |w| Ok(w.write_all(text.as_bytes())?))?;
    let effects = fit
        .fit
        .as_ref()
        .map(|r| r.effects.join(", "))
        .unwrap_or_default();
    say(format!(
        "3/5 fit: effects [{effects}], correction factors {} -> {} ({:.1} s)",
        if fit.corrections.is_some() {
            "fitted"
        } else {
            "none"
        },
        fit_path.display(),
        t.elapsed().as_secs_f64()
    ));

    bar.set_message("discovering ...");
    // 4. Discover (as `soilbin discover`; it prints what it found).
    let t = Instant::now();
    let discovery_dir = args.out.join("discovery");
    say("4/5 discover:".to_string());
    // The discover command itself, as a child process, so that --quiet silences it too.
    let exe = std::env::current_exe().context("cannot find the soilbin executable")?;
    let out = std::process::Command::new(exe)
        .arg("discover")
        .arg("--catalog")
        .arg(&catalog)
        .arg("--out")
        .arg(&discovery_dir)
        .output()
        .context("cannot run soilbin discover")?;
    for line in String::from_utf8_lossy(&out.stdout).lines() {
        say(line.to_string());
    }
    if !out.status.success() {
        anyhow::bail!(
            "soilbin discover failed: {}",
            String::from_utf8_lossy(&out.stderr).trim()
        );
    }
    let discovery = crate::report::read_discovery(&discovery_dir.join("discovery.json"), &data)?;
    say(format!(
        "4/5 discover: done ({:.1} s)",
        t.elapsed().as_secs_f64()
    ));

    bar.set_message("reporting ...");
    // 5. Report.
    let t = Instant::now();
    let sources = crate::report::Sources {
        reader,
        data,
        fit: Some((fit, format!("the demo's fit {}", fit_path.display()))),
        discovery: Some(discovery),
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
        "5/5 report: {} figures, {} pages -> {} ({:.1} s)",
        report.figures.len(),
        report.summary.pages,
        args.out.join("report.pdf").display(),
        t.elapsed().as_secs_f64()
    ));
    for n in &report.summary.notes {
        say(format!("  note: {n}"));
    }
    bar.finish_and_clear();
    say(format!("demo done in {:.1} s", t0.elapsed().as_secs_f64()));
    Ok(ExitCode::SUCCESS)
}
