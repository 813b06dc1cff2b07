//! Reading a catalog: the trials table, filtered, and writing it out.

use super::error::CatalogError;
use super::manifest::{BatchEntry, Manifest};
use super::tables::{trial_columns, trials_frame};
use super::{LOCK_FILE, read_manifest};
use polars::prelude::*;
use soilbin_model::SoilState;
use std::fs::File;
use std::io::Write;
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
    /// Only this batch (must be in the catalog).
    pub batch: Option<String>,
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
        let batches: Vec<&BatchEntry> = match &filter.batch {
            None => self.manifest.batches.iter().collect(),
            Some(name) => match self.manifest.batch(name) {
                Some(b) => vec![b],
                None => {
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
            },
        };
        let columns: Vec<Expr> = trial_columns().into_iter().map(col).collect();
        let mut frames = Vec::with_capacity(batches.len().max(1));
        if batches.is_empty() {
            let empty = trials_frame(&[])
                .map_err(CatalogError::table("build", &self.root))?
                .lazy()
                .with_column(lit("").alias("batch"));
            frames.push(empty);
        }
        for b in &batches {
            let path = self.root.join(&b.tables.trials.path);
            let args = ScanArgsParquet {
                hive_options: HiveOptions::new_disabled(),
                glob: false,
                cache: false,
                ..Default::default()
            };
            let lf = PlRefPath::try_from_path(&path)
                .and_then(|p| LazyFrame::scan_parquet(p, args))
                .map_err(CatalogError::table("read", &path))?
                .with_column(lit(b.name.as_str()).alias("batch"));
            frames.push(lf);
        }
        let all = concat(frames, UnionArgs::default())
            .and_then(|lf| lf.select(columns).collect())
            .map_err(CatalogError::table("read", self.root.join("trials")))?;
        // A filter that matches nothing is an error listing what there is, as for batches.
        let mut df = all;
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

/// Output format of a table, chosen by file extension.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TableFormat {
    /// Comma-separated, one header row, empty cells for nulls.
    Csv,
    /// One JSON array of row objects, `null` for nulls.
    Json,
    /// Parquet (Snappy).
    Parquet,
}

impl TableFormat {
    /// The format named by `path`'s extension (`.csv`, `.json`, `.parquet`, any case).
    pub fn from_path(path: &Path) -> Result<Self, CatalogError> {
        let ext = path
            .extension()
            .map(|e| e.to_string_lossy().to_ascii_lowercase())
            .unwrap_or_default();
        match ext.as_str() {
            "csv" => Ok(TableFormat::Csv),
            "json" => Ok(TableFormat::Json),
            "parquet" => Ok(TableFormat::Parquet),
            _ => Err(CatalogError::UnknownOutputFormat {
                path: path.to_path_buf(),
                ext: if ext.is_empty() {
                    String::from("(none)")
                } else {
                    format!(".{ext}")
                },
            }),
        }
    }
}

/// Writes `df` to `out` in `format` (`what` names the destination in errors). The library
/// writes to any `Write`; replacing a file atomically is the CLI's one helper.
pub fn write_table(
    df: &mut DataFrame,
    format: TableFormat,
    out: &mut dyn Write,
    what: &Path,
) -> Result<(), CatalogError> {
    let err = CatalogError::table("write", what);
    match format {
        TableFormat::Csv => CsvWriter::new(out).include_header(true).finish(df),
        TableFormat::Json => JsonWriter::new(out)
            .with_json_format(JsonFormat::Json)
            .finish(df),
        TableFormat::Parquet => ParquetWriter::new(out)
            .with_compression(ParquetCompression::Snappy)
            .finish(df)
            .map(|_| ()),
    }
    .map_err(err)
}
