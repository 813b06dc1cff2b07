//! `soilbin ingest` and `soilbin trials`: flags → settings → soilbin_ingest.

use anyhow::Context;
use indicatif::{ProgressBar, ProgressStyle};
use soilbin_ingest::catalog::{
    BatchEntry, BatchStatus, CatalogError, CatalogReader, CatalogWriter, IngestOutcome,
    IngestSettings, TableFormat, TrialsFilter, write_table,
};
use soilbin_model::SoilState;
use std::io::{IsTerminal, Write};
use std::path::{Path, PathBuf};
use std::process::ExitCode;

/// Flags of `soilbin ingest`.
#[derive(Debug, clap::Args)]
#[command(
    after_help = "Examples, from a soilbin checkout (its datasets/ holds the example batches):\n  soilbin ingest --catalog catalog/ datasets/2011-05-natural datasets/2011-06-loose\n  soilbin ingest --check datasets/2011-05-natural"
)]
pub struct IngestArgs {
    /// Batch folders (each with a batch.toml).
    #[arg(required = true)]
    pub batches: Vec<PathBuf>,
    /// Catalog folder (created if missing); with --check, optional: each batch is then
    /// reported as new, unchanged, line-endings-only or conflicting against it.
    #[arg(long, required_unless_present = "check")]
    pub catalog: Option<PathBuf>,
    /// Replace a batch of the same name with different content.
    #[arg(long, conflicts_with = "check")]
    pub replace: bool,
    /// Accept a batch whose data files repeat (same SHA-256) a file of another batch of the
    /// catalog, or another file of the same batch; the output names them.
    #[arg(long)]
    pub allow_duplicate: bool,
    /// Read and validate each batch whole and extract the steady state, write nothing, and
    /// print the per-file quality table.
    #[arg(long)]
    pub check: bool,
    /// After ingesting, print the per-file quality table too.
    #[arg(long)]
    pub verbose: bool,
}

/// Flags of `soilbin trials`.
#[derive(Debug, clap::Args)]
#[command(
    after_help = "Columns in SI units, named with their unit (sinkage_m, torque_Nm, load_N; speeds in mm/s).\n\nExamples:\n  soilbin trials --catalog catalog/ --wheel LC --out lc.parquet\n  soilbin trials --catalog catalog/ --batch 2011-06-loose"
)]
pub struct TrialsArgs {
    /// Catalog folder.
    #[arg(long)]
    pub catalog: PathBuf,
    /// Output file (.csv, .json or .parquet); CSV to stdout without it.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Only the trials of these batches (repeatable; default every batch).
    #[arg(long = "batch")]
    pub batches: Vec<String>,
    /// Only the trials of this wheel id.
    #[arg(long)]
    pub wheel: Option<String>,
    /// Only the trials on this soil state.
    #[arg(long, value_parser = ["natural", "loose"])]
    pub soil_state: Option<String>,
}

/// `soilbin ingest`, resolved.
#[derive(Debug)]
struct IngestPlan {
    batches: Vec<PathBuf>,
    /// `None`: `--check`, nothing is written.
    catalog: Option<PathBuf>,
    /// `--check --catalog`: the catalog each batch is compared with (read only).
    check_against: Option<PathBuf>,
    settings: IngestSettings,
    progress: bool,
    /// Print the quality table of each batch.
    table: bool,
}

/// `soilbin trials`, resolved.
#[derive(Debug)]
struct TrialsPlan {
    catalog: PathBuf,
    out: Option<(PathBuf, TableFormat)>,
    filter: TrialsFilter,
}

pub fn run_ingest(args: IngestArgs) -> anyhow::Result<ExitCode> {
    let plan = IngestPlan {
        batches: args.batches,
        check_against: if args.check {
            args.catalog.clone()
        } else {
            None
        },
        catalog: if args.check { None } else { args.catalog },
        settings: IngestSettings {
            replace: args.replace,
            allow_duplicate: args.allow_duplicate,
        },
        progress: std::io::stderr().is_terminal(),
        table: args.check || args.verbose,
    };
    let bar = if plan.progress {
        let bar = ProgressBar::new(plan.batches.len() as u64);
        bar.set_style(
            ProgressStyle::with_template("{spinner} [{bar:30}] {pos}/{len} batches  {wide_msg}")
                .unwrap_or_else(|_| ProgressStyle::default_bar()),
        );
        bar.enable_steady_tick(std::time::Duration::from_millis(100));
        bar
    } else {
        ProgressBar::hidden()
    };
    // A catalog inside a batch folder is refused before anything, for every batch.
    if let Some(catalog) = &plan.catalog {
        soilbin_ingest::catalog::check_catalog_outside_batches(catalog)
            .context("ingest refused, nothing written")?;
    }
    let mut refused = Vec::new();
    for dir in &plan.batches {
        bar.set_message(dir.display().to_string());
        match ingest_one(dir, &plan) {
            Ok((line, warnings)) => bar.suspend(|| {
                for w in &warnings {
                    eprintln!("{w}");
                }
                println!("{line}");
            }),
            Err(e) => {
                bar.suspend(|| eprintln!("error: {}", crate::render(&e)));
                refused.push(dir.display().to_string());
            }
        }
        bar.inc(1);
    }
    bar.finish_and_clear();
    if refused.is_empty() {
        return Ok(ExitCode::SUCCESS);
    }
    if plan.batches.len() > 1 {
        eprintln!(
            "error: {} of {} batches refused ({}); the others were {}",
            refused.len(),
            plan.batches.len(),
            refused.join(", "),
            if plan.catalog.is_some() {
                "ingested"
            } else {
                "valid"
            }
        );
    }
    Ok(ExitCode::FAILURE)
}

/// Reads and validates one batch whole, then commits it (unless `--check`): an invalid file
/// refuses the batch before the catalog is opened.
/// Returns what to print on stdout and the warnings (for stderr).
fn ingest_one(dir: &Path, plan: &IngestPlan) -> anyhow::Result<(String, Vec<String>)> {
    let batch = soilbin_ingest::read_batch(dir)
        .with_context(|| format!("batch {} refused", dir.display()))?;
    let mut out = String::new();
    let mut warnings: Vec<String> = (batch.warnings().iter())
        .map(|w| format!("warning: batch {}: {w}", dir.display()))
        .collect();
    let unlisted = soilbin_ingest::duplicates::unlisted_logs(dir, &batch.files);
    if !unlisted.is_empty() {
        warnings.push(format!(
            "warning: batch {}: {} log-like file{} in the folder not listed in batch.toml (not ingested): {}",
            dir.display(),
            unlisted.len(),
            if unlisted.len() == 1 { "" } else { "s" },
            unlisted.join(", ")
        ));
    }
    if plan.table {
        out.push_str(&soilbin_workflow::ingest::quality_table(&batch));
    }
    let within = soilbin_ingest::duplicates::within_batch(&batch.files);
    let Some(catalog) = &plan.catalog else {
        if !within.is_empty() {
            let e = soilbin_ingest::duplicates::DuplicateData {
                batch: batch.name.clone(),
                duplicates: within,
            };
            if !plan.settings.allow_duplicate {
                anyhow::bail!(
                    "batch {} refused: {e}; pass --allow-duplicate to accept it",
                    dir.display()
                );
            }
            warnings.push(format!(
                "warning: batch {}: accepted with --allow-duplicate: {}",
                dir.display(),
                soilbin_ingest::duplicates::describe(&e.duplicates)
            ));
        }
        out.push_str(&format!(
            "checked {}: batch {:?} is valid: {} runs, {} plate tests, {} shear tests; nothing written",
            dir.display(),
            batch.name,
            batch.trials.len(),
            batch.plate_tests.len(),
            batch.shear_tests.len()
        ));
        if let Some(against) = &plan.check_against {
            let status = soilbin_workflow::ingest::catalog_status(against, &batch)
                .with_context(|| format!("batch {} not compared", dir.display()))?;
            out.push('\n');
            out.push_str(&soilbin_workflow::ingest::status_line(
                against,
                &batch.name,
                &status,
            ));
        }
        return Ok((out, warnings));
    };
    soilbin_ingest::catalog::check_batch_outside_catalogs(dir, catalog)
        .with_context(|| format!("batch {} refused (nothing written)", dir.display()))?;
    let mut writer =
        CatalogWriter::open(catalog).with_context(|| format!("catalog {}", catalog.display()))?;
    // Before the commit: afterwards the batch itself is in the catalog.
    let duplicates = writer.duplicates(&batch);
    let elsewhere = writer
        .trial_ids_elsewhere(&batch)
        .with_context(|| format!("catalog {}", catalog.display()))?;
    let outcome = match writer.ingest(&batch, &plan.settings) {
        Ok(o) => o,
        Err(e @ CatalogError::BatchChanged { .. }) => {
            anyhow::bail!(
                "batch {} refused: {e}; pass --replace to replace it",
                dir.display()
            )
        }
        Err(e @ CatalogError::Duplicate(_)) => {
            anyhow::bail!(
                "batch {} refused: {e}; pass --allow-duplicate to accept it",
                dir.display()
            )
        }
        Err(e) => {
            return Err(e).with_context(|| {
                format!(
                    "batch {}: cannot commit to catalog {}",
                    dir.display(),
                    catalog.display()
                )
            });
        }
    };
    let nothing_written = matches!(
        outcome,
        IngestOutcome::Unchanged(_) | IngestOutcome::LineEndingsOnly { .. }
    );
    if !nothing_written {
        warnings.extend(elsewhere.iter().map(|t| {
            format!(
                "warning: batch {}: {t} (both are kept; select one batch where it matters)",
                dir.display()
            )
        }));
    }
    out.push_str(&match &outcome {
        IngestOutcome::Added(e) => format!("ingested {}: {}", e.name, counts(e)),
        IngestOutcome::Replaced { entry, changes } => format!(
            "replaced {} ({}): {}",
            entry.name,
            changes
                .iter()
                .map(ToString::to_string)
                .collect::<Vec<_>>()
                .join(", "),
            counts(entry)
        ),
        IngestOutcome::Unchanged(e) => format!(
            "unchanged {}: already in the catalog with identical content ({} files), nothing written",
            e.name,
            e.files.len()
        ),
        IngestOutcome::LineEndingsOnly { entry, files } => format!(
            "batch {:?} {}: the same data, nothing written (--replace records this copy's hashes)",
            entry.name,
            BatchStatus::LineEndingsOnly(files.clone())
        ),
    });
    if !duplicates.is_empty() && !nothing_written {
        out.push_str(&format!(
            "\n  accepted {} duplicate file{} (--allow-duplicate): {}",
            duplicates.len(),
            if duplicates.len() == 1 { "" } else { "s" },
            soilbin_ingest::duplicates::describe(&duplicates)
        ));
    }
    Ok((out, warnings))
}

fn counts(e: &BatchEntry) -> String {
    let c = &e.counts;
    format!(
        "{} runs, {} samples, {} dropped rows, {} spikes removed, {} plate tests, {} shear tests",
        c.runs, c.samples, c.dropped_rows, c.spikes_removed, c.plate_tests, c.shear_tests
    )
}

pub fn run_trials(args: TrialsArgs) -> anyhow::Result<ExitCode> {
    let out = match args.out {
        None => None,
        Some(path) => {
            soilbin_workflow::output::refuse_inside("--out", &path, "--catalog", &args.catalog)?;
            let format = TableFormat::from_path(&path)?;
            Some((path, format))
        }
    };
    let soil_state = match args.soil_state {
        None => None,
        Some(s) => Some(
            s.parse::<SoilState>()
                .with_context(|| format!("--soil-state {s}"))?,
        ),
    };
    let plan = TrialsPlan {
        catalog: args.catalog,
        out,
        filter: TrialsFilter {
            batches: args.batches,
            wheel: args.wheel,
            soil_state,
        },
    };
    let reader = CatalogReader::open(&plan.catalog)
        .with_context(|| format!("catalog {}", plan.catalog.display()))?;
    let mut df = reader
        .trials_matching(&plan.filter)
        .with_context(|| format!("catalog {}", plan.catalog.display()))?;
    drop(reader);
    match &plan.out {
        Some((path, format)) => {
            soilbin_workflow::output::write_atomic(path, |w| {
                write_table(&mut df, *format, w, path)?;
                Ok(())
            })?;
            eprintln!("wrote {} trials to {}", df.height(), path.display());
        }
        None => {
            let mut buf = Vec::new();
            write_table(&mut df, TableFormat::Csv, &mut buf, Path::new("<stdout>"))?;
            let mut stdout = std::io::stdout().lock();
            match stdout.write_all(&buf).and_then(|()| stdout.flush()) {
                Ok(()) => {}
                Err(e) if e.kind() == std::io::ErrorKind::BrokenPipe => {}
                Err(e) => return Err(e).context("cannot write to stdout"),
            }
        }
    }
    Ok(ExitCode::SUCCESS)
}
