//! What `soilbin ingest --check` shows of a batch: the per-file quality table and, with a
//! catalog, how the batch stands against it (new, unchanged, line endings only, conflicting).

use crate::table::{Align, Table, sig};
use crate::{Result, WorkflowError};
use soilbin_ingest::catalog::BatchStatus;
use soilbin_ingest::{IngestedBatch, TrialSummary};
use std::path::Path;

/// The per-file quality table of a batch, under a line naming it: per run file its trial id,
/// wheel and load (`-` where a summary table's runs differ), runs, samples kept, rows dropped
/// (empty cells), spikes removed, the steady window and the commanded against the measured
/// slip (a file of several runs shows no window or slip).
pub fn quality_table(batch: &IngestedBatch) -> String {
    let fmt =
        |v: Option<f64>, d: usize| v.map_or_else(|| String::from("-"), |v| format!("{v:.d$}"));
    let mut files: Vec<&str> = Vec::new();
    for t in &batch.trials {
        if !files.contains(&t.file.as_str()) {
            files.push(&t.file);
        }
    }
    let mut table = Table::new(&[
        ("file", Align::Left),
        ("trial_id", Align::Left),
        ("wheel", Align::Left),
        ("load_N", Align::Right),
        ("runs", Align::Right),
        ("samples", Align::Right),
        ("dropped_rows", Align::Right),
        ("spikes_removed", Align::Right),
        ("steady_window_s", Align::Right),
        ("slip_set", Align::Right),
        ("slip", Align::Right),
    ]);
    for f in files {
        let runs: Vec<&TrialSummary> = batch.trials.iter().filter(|t| t.file == f).collect();
        let Some(t) = runs.first() else { continue };
        let sum = |g: fn(&TrialSummary) -> u64| runs.iter().map(|t| g(t)).sum::<u64>();
        let one = runs.len() == 1;
        let window = match (t.steady_start_s, t.steady_end_s) {
            (Some(a), Some(b)) if one => format!("{a:.2}-{b:.2}"),
            _ => String::from("-"),
        };
        let slip = |v: Option<f64>| if one { fmt(v, 3) } else { String::from("-") };
        let mut wheels: Vec<&str> = Vec::new();
        for r in &runs {
            if !wheels.contains(&r.wheel.as_str()) {
                wheels.push(&r.wheel);
            }
        }
        let load = if runs.iter().all(|r| r.load_n == t.load_n) {
            sig(t.load_n, 3)
        } else {
            String::from("-")
        };
        table.row(vec![
            f.to_string(),
            if one {
                t.trial_id.clone()
            } else {
                String::from("-")
            },
            wheels.join(","),
            load,
            runs.len().to_string(),
            sum(|t| t.samples).to_string(),
            sum(|t| t.dropped_rows).to_string(),
            sum(|t| t.spikes_removed).to_string(),
            window,
            slip(t.slip_set),
            slip(t.slip),
        ]);
    }
    format!(
        "batch {:?} ({}):\n{}",
        batch.name,
        batch.source_dir.display(),
        table.render()
    )
}

/// How `batch` stands against the catalog at `catalog`, read without writing (a folder that
/// is not there yet holds no batch); the folder mix-ups an ingest refuses are refused here too.
pub fn catalog_status(catalog: &Path, batch: &IngestedBatch) -> Result<BatchStatus> {
    soilbin_ingest::catalog::status_in(catalog, batch).map_err(|source| WorkflowError::Catalog {
        action: "read",
        path: catalog.to_path_buf(),
        source: Box::new(source),
    })
}

/// The line `ingest --check --catalog` prints for a batch: `catalog C: batch "B" is new: not
/// in the catalog; ingest adds it`.
pub fn status_line(catalog: &Path, name: &str, status: &BatchStatus) -> String {
    format!(
        "catalog {}: batch {name:?} {status}; {}",
        catalog.display(),
        status.ingest_does()
    )
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;

    fn dataset(name: &str) -> IngestedBatch {
        let dir = Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../../datasets")
            .join(name);
        soilbin_ingest::read_batch(&dir).unwrap()
    }

    fn cells(table: &str) -> Vec<Vec<String>> {
        (table.lines().skip(1))
            .map(|l| l.split_whitespace().map(String::from).collect())
            .collect()
    }

    #[test]
    fn the_check_table_shows_each_log_s_trial_id_wheel_and_load() {
        let b = dataset("2011-06-loose");
        let rows = cells(&quality_table(&b));
        assert_eq!(
            rows[0][..4],
            ["file", "trial_id", "wheel", "load_N"].map(String::from)
        );
        assert_eq!(rows.len(), 1 + b.trials.len());
        for t in &b.trials {
            let row = rows.iter().find(|r| r[0] == t.file).unwrap();
            assert_eq!(row[1], t.trial_id);
            assert_eq!(row[2], t.wheel);
            assert_eq!(row[3], sig(t.load_n, 3));
        }
        // A summary table of runs on two wheels at scattered loads: its wheels, no single id
        // or load.
        let rows = cells(&quality_table(&dataset("published-like")));
        assert_eq!(
            rows[1][..5],
            ["steady-values.csv", "-", "SC,GC", "-", "24"].map(String::from)
        );
    }
}
