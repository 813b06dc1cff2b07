//! Errors of the catalog.

use std::fmt;
use std::path::PathBuf;

/// How a batch's raw files differ from the copy already in the catalog.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum FileChange {
    /// In both, with a different size or SHA-256.
    Changed(String),
    /// Only in the new batch.
    Added(String),
    /// Only in the catalog's copy.
    Removed(String),
}

impl fmt::Display for FileChange {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            FileChange::Changed(p) => write!(f, "{p} changed"),
            FileChange::Added(p) => write!(f, "{p} added"),
            FileChange::Removed(p) => write!(f, "{p} removed"),
        }
    }
}

/// Everything that can go wrong reading or writing a catalog.
#[derive(Debug, thiserror::Error)]
pub enum CatalogError {
    /// The batch is committed (the new manifest is in place) but a later step failed, e.g. the
    /// folder sync that makes the rename durable: the catalog is whole and lists the batch, but
    /// it may not survive a power loss until the next successful write.
    #[error("batch {batch:?} is committed, but it may not survive a power loss: {source}")]
    CommittedNotDurable {
        batch: String,
        #[source]
        source: Box<CatalogError>,
    },
    /// A file-system operation failed.
    #[error("cannot {op} {}", path.display())]
    Io {
        op: &'static str,
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    /// Polars could not write or read a table file.
    #[error("cannot {op} table {}", path.display())]
    Table {
        op: &'static str,
        path: PathBuf,
        #[source]
        source: polars_core::error::PolarsError,
    },
    /// The catalog path (or a folder on the way to it) is a file.
    #[error("catalog {}: {} is a file, not a folder: expected a catalog folder (or a path where one can be created)", path.display(), file.display())]
    NotAFolder { path: PathBuf, file: PathBuf },
    /// The folder has no manifest.json.
    #[error("{} is not a soilbin catalog (no manifest.json)", path.display())]
    NotACatalog { path: PathBuf },
    /// manifest.json is not valid.
    #[error("{} is not a valid catalog manifest", path.display())]
    ManifestSyntax {
        path: PathBuf,
        #[source]
        source: serde_json::Error,
    },
    /// manifest.json parses but breaks an invariant.
    #[error("{}: {reason}", path.display())]
    ManifestInvalid { path: PathBuf, reason: String },
    /// The catalog was written with a layout this soilbin does not know.
    #[error("{}: catalog_version {found} is not supported (this soilbin reads {supported})", path.display())]
    UnsupportedVersion {
        path: PathBuf,
        found: u32,
        supported: u32,
    },
    /// A batch name that cannot be a partition value.
    #[error("batch name {name:?} cannot be stored: {reason}")]
    InvalidBatchName { name: String, reason: &'static str },
    /// The batch is in the catalog with different raw files, and replacing was not asked for.
    #[error(
        "batch {name:?} is already in the catalog with different content ({})",
        super::status::describe_changes(changes, line_endings)
    )]
    BatchChanged {
        name: String,
        /// The files whose content differs.
        changes: Vec<FileChange>,
        /// The files that differ only in line endings besides.
        line_endings: Vec<super::LineEndingChange>,
    },
    /// The batch holds data (a file's SHA-256) already in the catalog or twice in itself, and
    /// duplicates were not allowed.
    #[error(transparent)]
    Duplicate(#[from] crate::duplicates::DuplicateData),
    /// The catalog folder is, or would be, inside a batch folder (one holding batch.toml).
    #[error(
        "catalog {} is inside the batch folder {} (it holds batch.toml): the catalog would be written among the raw data; put the catalog outside every batch folder",
        catalog.display(),
        batch_dir.display()
    )]
    CatalogInsideBatch {
        catalog: PathBuf,
        batch_dir: PathBuf,
    },
    /// The batch folder is inside a catalog folder.
    #[error(
        "batch folder {} is inside the catalog {}: keep raw batches outside the catalog",
        batch_dir.display(),
        catalog.display()
    )]
    BatchInsideCatalog {
        batch_dir: PathBuf,
        catalog: PathBuf,
    },
    /// An output file whose extension names no known format.
    #[error(
        "{}: unknown output format {ext:?} (expected a .csv, .json or .parquet extension)",
        path.display()
    )]
    UnknownOutputFormat { path: PathBuf, ext: String },
    /// A column whose type the CSV and JSON writers do not know (the catalog's tables hold
    /// text, floats, integers and booleans only).
    #[error("cannot write table {}: column {column} has type {dtype}, which CSV and JSON output does not support", path.display())]
    UnsupportedColumn {
        path: PathBuf,
        column: String,
        dtype: String,
    },
    /// A cell of a catalog table that no soilbin writes (a table edited or written by hand).
    #[error("{}: row {} (column {column}): expected {expected}, found {found}", path.display(), row + 1)]
    BadCell {
        path: PathBuf,
        column: String,
        /// 0-based row.
        row: usize,
        found: String,
        expected: String,
    },
    /// A trial id no batch of the catalog holds.
    #[error("no trial {id:?} in the catalog")]
    UnknownTrial { id: String },
    /// A trial id that several batches hold.
    #[error("trial id {id:?} is in several batches ({}): select one batch", batches.join(", "))]
    AmbiguousTrial { id: String, batches: Vec<String> },
    /// A run of a summary table: steady values only, no samples.
    #[error("trial {id:?} of batch {batch:?} comes from a summary table and has no samples")]
    NoSamples { id: String, batch: String },
    /// A filter that matches no trial of the selection.
    #[error(
        "no trial has {column} {value:?} (the selected trials have: {})",
        if present.is_empty() { String::from("no trials at all") } else { present.join(", ") }
    )]
    NoMatch {
        column: &'static str,
        value: String,
        /// The values the column has in the selection.
        present: Vec<String>,
    },
    /// A filter names a batch the catalog does not hold.
    #[error("no batch {name:?} in the catalog (it holds: {})", known.join(", "))]
    UnknownBatch { name: String, known: Vec<String> },
}

impl CatalogError {
    pub(crate) fn io(
        op: &'static str,
        path: impl Into<PathBuf>,
    ) -> impl FnOnce(std::io::Error) -> Self {
        let path = path.into();
        move |source| CatalogError::Io { op, path, source }
    }

    pub(crate) fn table(
        op: &'static str,
        path: impl Into<PathBuf>,
    ) -> impl FnOnce(polars_core::error::PolarsError) -> Self {
        let path = path.into();
        move |source| CatalogError::Table { op, path, source }
    }
}
