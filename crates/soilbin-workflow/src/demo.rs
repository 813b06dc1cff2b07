//! `soilbin demo`: the whole pipeline on a simulated campaign, as library calls: simulate
//! (soilbin-sim) → ingest (soilbin-ingest) → fit → discover → report, each stage the same
//! function its command runs. Stage lines go to `say`; nothing here prints.

use crate::discover::{DiscoverSettings, summary as discover_summary};
use crate::fit::{default_options, fit_data, write_fit};
use crate::report::{FitSource, Sources, build_input, write_report};
use crate::runs::from_catalog;
use crate::{Result, WorkflowError, load_catalog, output, to_json};
use soilbin_ingest::catalog::{CatalogWriter, IngestSettings};
use std::path::{Path, PathBuf};
use std::time::Instant;

/// What `soilbin demo` runs on.
#[derive(Debug, Clone)]
pub struct DemoSettings {
    /// Output folder: batch/, truth.json, catalog/, fit.json, discovery/, the report.
    pub out: PathBuf,
    /// Campaign to simulate (None: the demo campaign built into the binary, [`DEMO_CAMPAIGN`]).
    pub config: Option<PathBuf>,
}

/// The demo's campaign (`datasets/campaigns/demo.toml`), built into the binary so that the
/// demo runs from any folder, installed or not.
pub const DEMO_CAMPAIGN: &str = include_str!("../../../datasets/campaigns/demo.toml");

/// What the demo made.
#[derive(Debug, Clone)]
pub struct DemoRun {
    /// Effects the discovery named.
    pub named: Vec<String>,
    /// The report's figures and pages.
    pub figures: usize,
    pub pages: usize,
}

/// Run the demo. `stage` names the running stage (for a spinner), `say` receives each line the
/// demo reports.
pub fn run(s: &DemoSettings, stage: &dyn Fn(&str), say: &dyn Fn(String)) -> Result<DemoRun> {
    let (campaign, source) = match &s.config {
        Some(path) => (
            soilbin_sim::Campaign::from_path(path)?,
            path.display().to_string(),
        ),
        None => (
            soilbin_sim::Campaign::from_toml_str(DEMO_CAMPAIGN)?,
            "the built-in demo campaign (datasets/campaigns/demo.toml)".to_string(),
        ),
    };
    let seed = campaign.seed.unwrap_or(0);
    std::fs::create_dir_all(&s.out).map_err(|e| output::OutputError::Refused {
        flag: "--out".into(),
        path: s.out.clone(),
        why: format!(": cannot create the folder: {e}"),
    })?;

    // 1. Simulate: a fresh batch folder each time (the simulator refuses a non-empty one).
    stage("simulating ...");
    let t = Instant::now();
    let batch_dir = s.out.join("batch");
    if batch_dir.exists() {
        std::fs::remove_dir_all(&batch_dir).map_err(|e| output::OutputError::Refused {
            flag: "--out".into(),
            path: batch_dir.clone(),
            why: format!(": cannot clear the previous demo batch: {e}"),
        })?;
    }
    let sim = soilbin_sim::simulate(&campaign, seed)?;
    sim.write(&batch_dir)?;
    let truth = sim.truth();
    output::write_bytes(
        &s.out.join("truth.json"),
        to_json("truth.json", truth)?.as_bytes(),
    )?;
    say(format!(
        "1/5 simulate: {} runs, {} plate and {} shear tests ({:.1} MB) from {} with seed {seed} -> {} ({:.1} s)",
        truth.runs.len(),
        truth.plate_tests.len(),
        truth.shear_tests.len(),
        sim.size_bytes() as f64 / 1e6,
        source,
        batch_dir.display(),
        t.elapsed().as_secs_f64()
    ));

    // 2. Ingest into the demo's catalog (replacing the previous demo batch).
    stage("ingesting ...");
    let t = Instant::now();
    let catalog = s.out.join("catalog");
    let batch = soilbin_ingest::read_batch(&batch_dir).map_err(|source| WorkflowError::Batch {
        dir: batch_dir.clone(),
        source: Box::new(source),
    })?;
    let dropped: u64 = batch.trials.iter().map(|t| t.dropped_rows).sum();
    let spikes: u64 = batch.trials.iter().map(|t| t.spikes_removed).sum();
    CatalogWriter::open(&catalog)
        .and_then(|mut w| {
            w.ingest(
                &batch,
                &IngestSettings {
                    replace: true,
                    ..Default::default()
                },
            )
        })
        .map_err(|source| WorkflowError::Catalog {
            action: "ingest into",
            path: catalog.clone(),
            source: Box::new(source),
        })?;
    say(format!(
        "2/5 ingest: {} runs, {dropped} dropped rows, {spikes} spikes removed -> {} ({:.1} s)",
        batch.trials.len(),
        catalog.display(),
        t.elapsed().as_secs_f64()
    ));

    // 3. Fit, as `soilbin fit` with its defaults.
    stage("fitting ...");
    let t = Instant::now();
    let (reader, data) = load_catalog(&catalog, &[])?;
    let fit = fit_data(&catalog, &[], &data, &default_options())?;
    let fit_path = s.out.join("fit.json");
    write_fit(&fit_path, fit.model_file())?;
    let file = fit.outcome.model_file.clone();
    say(format!(
        "3/5 fit: effects [{}], correction factors {} -> {} ({:.1} s)",
        fit.outcome
            .effects
            .iter()
            .map(|e| e.as_str())
            .collect::<Vec<_>>()
            .join(", "),
        if file.corrections.is_some() {
            "fitted"
        } else {
            "none"
        },
        fit_path.display(),
        t.elapsed().as_secs_f64()
    ));

    // 4. Discover, as `soilbin discover`.
    stage("discovering ...");
    let t = Instant::now();
    let ds = DiscoverSettings {
        catalog: catalog.clone(),
        batches: Vec::new(),
        seed: 0,
        out: s.out.join("discovery"),
        soil_form: soilbin_model::SoilForm::Bekker,
        outer_folds: soilbin_discover::Options::default().outer_folds,
    };
    let disc = crate::discover::run(&ds, &|_| {})?;
    say("4/5 discover:".to_string());
    for line in discover_summary(&disc).lines() {
        say(line.to_string());
    }
    say(format!(
        "4/5 discover: done ({:.1} s)",
        t.elapsed().as_secs_f64()
    ));

    // 5. Report.
    stage("reporting ...");
    let t = Instant::now();
    let models = file.build().map_err(|source| WorkflowError::Spec {
        what: "the demo's fitted model".into(),
        source,
    })?;
    let sources = Sources {
        catalog: catalog.clone(),
        reader,
        runs: from_catalog(&data),
        data,
        fit: Some(FitSource {
            file,
            models,
            from: format!("the demo's fit {}", fit_path.display()),
        }),
        discovery: Some(disc.outcome.report.clone()),
        notes: vec![format!(
            "Demo: a campaign simulated from {} (seed {seed}); the hidden effects are in {}.",
            source,
            s.out.join("truth.json").display()
        )],
        gravity: None,
    };
    let input = build_input(&sources, &format!("soilbin demo: {}", campaign.campaign))?;
    let report = soilbin_report::render(&input)?;
    write_report(&s.out, &report)?;
    say(format!(
        "5/5 report: {} figures, {} pages -> {} ({:.1} s)",
        report.figures.len(),
        report.summary.pages,
        s.out.join("report.pdf").display(),
        t.elapsed().as_secs_f64()
    ));
    for n in &report.summary.notes {
        say(format!("  note: {n}"));
    }
    Ok(DemoRun {
        named: disc.outcome.report.named_effects.clone(),
        figures: report.figures.len(),
        pages: report.summary.pages,
    })
}

/// The default output folder of the demo, relative to the working directory: `reports/demo`
/// inside a soilbin checkout (a folder with `datasets/campaigns/demo.toml` and `reports/`),
/// `soilbin-demo` anywhere else.
pub fn default_out() -> PathBuf {
    default_out_in(Path::new("."))
}

/// [`default_out`] for a working directory `cwd`.
pub fn default_out_in(cwd: &Path) -> PathBuf {
    let checkout =
        cwd.join("datasets/campaigns/demo.toml").is_file() && cwd.join("reports").is_dir();
    if checkout {
        PathBuf::from("reports/demo")
    } else {
        PathBuf::from("soilbin-demo")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_demo_needs_no_checkout_and_writes_inside_one_to_reports() {
        // The built-in campaign is a valid campaign.
        let c = soilbin_sim::Campaign::from_toml_str(DEMO_CAMPAIGN).unwrap();
        assert_eq!(c.campaign, "sim-demo");
        // Outside a checkout: ./soilbin-demo; inside: reports/demo.
        let elsewhere = tempfile::tempdir().unwrap();
        assert_eq!(
            default_out_in(elsewhere.path()),
            PathBuf::from("soilbin-demo")
        );
        let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
        assert_eq!(default_out_in(&root), PathBuf::from("reports/demo"));
    }
}
