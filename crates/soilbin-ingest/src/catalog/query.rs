//! Reading a catalog: the trials table, filtered.

use super::error::CatalogError;
use super::manifest::{BatchEntry, Manifest};
use super::tables::{trial_columns, trials_frame};
use super::{LOCK_FILE, read_manifest};
use polars_core::prelude::{ChunkCompareEq, Column, DataFrame, PolarsResult};
use soilbin_model::SoilState;
use std::fs::File;
use std::path::{Path, PathBuf};

/// A catalog open for reading: holds a shared lock (when the catalog has a lock file), so no
/// writer commits while it reads; the manifest is read once, at open.
#[derive(Debug)]
pub struct CatalogReader {
    root: PathBuf,
    _lock: Option<File>,
    manifest: Manifest,
}

/// Which trials to keep (all when every field is `None`).
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct TrialsFilter {
    /// Only these batches (each must be in the catalog; empty: every batch).
    pub batches: Vec<String>,
    /// Only this wheel id.
    pub wheel: Option<String>,
    /// Only this soil state.
    pub soil_state: Option<SoilState>,
}

impl CatalogReader {
    /// Opens the catalog at `root`: waits for a writer to finish its commit, then reads the
    /// manifest. A catalog without a lock file (e.g. on read-only media) is read unlocked.
    pub fn open(root: &Path) -> Result<Self, CatalogError> {
        super::check_folder_path(root)?;
        let lock_path = root.join(LOCK_FILE);
        let lock = match File::open(&lock_path) {
            Ok(f) => {
                f.lock_shared()
                    .map_err(CatalogError::io("lock (shared)", &lock_path))?;
                Some(f)
            }
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => None,
            Err(e) => return Err(CatalogError::io("open lock file", lock_path)(e)),
        };
        let manifest = read_manifest(root)?;
        Ok(CatalogReader {
            root: root.to_path_buf(),
            _lock: lock,
            manifest,
        })
    }

    /// The catalog's root folder.
    pub fn root(&self) -> &Path {
        &self.root
    }

    /// The manifest as read at open.
    pub fn manifest(&self) -> &Manifest {
        &self.manifest
    }

    /// The trials table of the selected batches (column order of
    /// [`super::tables::trial_columns`]: `trial_id, batch, wheel, …`), batches in name order,
    /// runs in file order. Only the trials files are read. A wheel or soil state no run has
    /// gives an empty table (see [`CatalogReader::trials_matching`] for a refusal instead).
    pub fn trials(&self, filter: &TrialsFilter) -> Result<DataFrame, CatalogError> {
        self.select_trials(filter, false)
    }

    /// As [`CatalogReader::trials`], but a wheel or soil-state filter that matches no run of
    /// the selected batches is [`CatalogError::NoMatch`], listing the values present (a typo in
    /// `--wheel` is then an error, not an empty table).
    pub fn trials_matching(&self, filter: &TrialsFilter) -> Result<DataFrame, CatalogError> {
        self.select_trials(filter, true)
    }

    fn select_trials(
        &self,
        filter: &TrialsFilter,
        must_match: bool,
    ) -> Result<DataFrame, CatalogError> {
        for name in &filter.batches {
            if self.manifest.batch(name).is_none() {
                return Err(CatalogError::UnknownBatch {
                    name: name.clone(),
                    known: self
                        .manifest
                        .batches
                        .iter()
                        .map(|b| b.name.clone())
                        .collect(),
                });
            }
        }
        let batches: Vec<&BatchEntry> = self
            .manifest
            .batches
            .iter()
            .filter(|b| filter.batches.is_empty() || filter.batches.contains(&b.name))
            .collect();
        // Each batch's trials part, read whole with the eager reader, gets its hive key back as
        // the `batch` column (second), then the parts are stacked in name order.
        let mut df = trials_frame(&[])
            .and_then(|empty| with_batch_column(empty, ""))
            .map_err(CatalogError::table("build", &self.root))?;
        for b in &batches {
            let (part, path) = self.read_part(&b.tables.trials.path)?;
            let part =
                with_batch_column(part, &b.name).map_err(CatalogError::table("read", &path))?;
            df.vstack_mut(&part)
                .map_err(CatalogError::table("read", &path))?;
        }
        // A filter that matches nothing is an error listing what there is, as for batches.
        let filters = [
            ("wheel", filter.wheel.clone()),
            (
                "soil_state",
                filter.soil_state.map(|s| s.as_str().to_string()),
            ),
        ];
        for (column, value) in filters {
            let Some(value) = value else { continue };
            let err = CatalogError::table("read", self.root.join("trials"));
            let ca = df
                .column(column)
                .and_then(|c| c.str().cloned())
                .map_err(err)?;
            let mask = ca.equal(value.as_str());
            if must_match && !mask.any() {
                let present: std::collections::BTreeSet<String> =
                    ca.iter().flatten().map(String::from).collect();
                return Err(CatalogError::NoMatch {
                    column,
                    value,
                    present: present.into_iter().collect(),
                });
            }
            df = df
                .filter(&mask)
                .map_err(CatalogError::table("read", self.root.join("trials")))?;
        }
        Ok(df)
    }
}

/// `df` (a trials part, as stored) with the `batch` column holding `name`, in the column order
/// of [`trial_columns`].
fn with_batch_column(mut df: DataFrame, name: &str) -> PolarsResult<DataFrame> {
    let batch = Column::new("batch".into(), vec![name; df.height()]);
    df.with_column(batch)?;
    df.select(trial_columns())
}
