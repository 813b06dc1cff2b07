//! `soilbin batches` and `soilbin remove`: what a catalog holds, and taking batches out of it
//! through the catalog's commit (the manifest first, the files after).

use anyhow::{Context, Result};
use soilbin_ingest::catalog::{CatalogReader, CatalogWriter, read_manifest};
use std::collections::BTreeSet;
use std::path::PathBuf;
use std::process::ExitCode;

/// Flags of `soilbin batches`.
#[derive(Debug, clap::Args)]
#[command(after_help = "Example:\n  soilbin batches --catalog catalog/")]
pub struct BatchesArgs {
    /// Catalog folder (as written by `soilbin ingest`).
    #[arg(long)]
    pub catalog: PathBuf,
}

/// Flags of `soilbin remove`.
#[derive(Debug, clap::Args)]
#[command(
    after_help = "The new manifest, without the batches, is committed first; their Parquet files are deleted after.\n\nExample:\n  soilbin remove --catalog catalog/ 2011-06-loose"
)]
pub struct RemoveArgs {
    /// Catalog folder.
    #[arg(long)]
    pub catalog: PathBuf,
    /// Names of the batches to remove (as `soilbin batches` lists them).
    #[arg(required = true)]
    pub names: Vec<String>,
}

/// One line of `soilbin batches`.
struct BatchLine {
    name: String,
    runs: u64,
    states: String,
    wheels: String,
    ingested_at: String,
    version: String,
}

pub fn run_batches(args: BatchesArgs) -> Result<ExitCode> {
    let catalog = &args.catalog;
    let reader =
        CatalogReader::open(catalog).with_context(|| format!("catalog {}", catalog.display()))?;
    let data = reader
        .load(&[])
        .with_context(|| format!("catalog {}", catalog.display()))?;
    drop(reader);
    let lines: Vec<BatchLine> = data
        .batches
        .iter()
        .map(|b| {
            let runs = data.trials.iter().filter(|t| t.batch == b.name);
            let states: BTreeSet<&str> = runs.clone().map(|t| t.soil_state.as_str()).collect();
            let wheels: BTreeSet<&str> = runs.map(|t| t.wheel.as_str()).collect();
            let join = |s: BTreeSet<&str>| {
                if s.is_empty() {
                    String::from("-")
                } else {
                    s.into_iter().collect::<Vec<_>>().join(",")
                }
            };
            BatchLine {
                name: b.name.clone(),
                runs: b.counts.runs,
                states: join(states),
                wheels: join(wheels),
                ingested_at: b.ingested_at.clone(),
                version: b.soilbin_version.clone(),
            }
        })
        .collect();
    print!("{}", batch_table(&lines));
    if lines.is_empty() {
        eprintln!("the catalog {} holds no batches", catalog.display());
    }
    Ok(ExitCode::SUCCESS)
}

/// The aligned table of `soilbin batches` (names as written, with `{:?}` quoting only where
/// one holds a character that would break the columns).
fn batch_table(lines: &[BatchLine]) -> String {
    let show = |n: &str| {
        if n.chars().any(|c| c.is_whitespace() || c.is_control()) {
            format!("{n:?}")
        } else {
            n.to_string()
        }
    };
    let header = [
        "batch",
        "runs",
        "soil_states",
        "wheels",
        "ingested_at",
        "soilbin",
    ];
    let rows: Vec<[String; 6]> = lines
        .iter()
        .map(|l| {
            [
                show(&l.name),
                l.runs.to_string(),
                l.states.clone(),
                l.wheels.clone(),
                l.ingested_at.clone(),
                l.version.clone(),
            ]
        })
        .collect();
    let mut width = header.map(|h| h.chars().count());
    for r in &rows {
        for (w, c) in width.iter_mut().zip(r) {
            *w = (*w).max(c.chars().count());
        }
    }
    let mut out = String::new();
    let mut line = |cells: Vec<&str>| {
        let mut s = String::new();
        for (i, (c, w)) in cells.iter().zip(width).enumerate() {
            if i + 1 == cells.len() {
                s.push_str(c);
            } else {
                s.push_str(&format!("{c:<w$}  "));
            }
        }
        out.push_str(s.trim_end());
        out.push('\n');
    };
    line(header.to_vec());
    for r in &rows {
        line(r.iter().map(String::as_str).collect());
    }
    out
}

pub fn run_remove(args: RemoveArgs) -> Result<ExitCode> {
    let catalog = &args.catalog;
    // Only an existing catalog: opening a writer would create an empty one.
    read_manifest(catalog).with_context(|| format!("catalog {}", catalog.display()))?;
    let mut names: Vec<String> = Vec::new();
    for n in args.names {
        if !names.contains(&n) {
            names.push(n);
        }
    }
    let mut writer =
        CatalogWriter::open(catalog).with_context(|| format!("catalog {}", catalog.display()))?;
    let removed = writer
        .remove(&names)
        .with_context(|| format!("catalog {}", catalog.display()))?;
    for b in &removed {
        println!(
            "removed {}: {} runs, {} plate tests, {} shear tests",
            b.name, b.counts.runs, b.counts.plate_tests, b.counts.shear_tests
        );
    }
    Ok(ExitCode::SUCCESS)
}
