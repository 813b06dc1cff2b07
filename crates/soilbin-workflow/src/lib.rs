//! soilbin-workflow: the workflows the `soilbin` commands run, one library function each, so
//! that a fix lands in one place and the binary stays glue (flags → settings → run → print).
//!
//! - [`runs`]: catalog → the fit's runs, the one conversion; runs left out come back with their
//!   reason ([`runs::Skipped`]).
//! - [`fit`], [`discover`], [`report`], [`predict`], [`demo`]: each command's work on resolved
//!   settings; they return values (the outcome, the lines to print) and write files only through
//!   [`output::write_atomic`].
//! - "Classical" and the soil of a state have one definition each, in soilbin-fit
//!   (`soilbin_fit::classical`, `soilbin_fit::soil`), used here by fit, discover and report.
//! - [`ingest`]: what `ingest --check` shows: the quality table of a batch and how it stands
//!   against a catalog.
//! - [`table`]: the printer for every table a command prints (columns, units, significant
//!   digits), so `fit` and `report` show the same statistics under the same names.
//!
//! Nothing here prints; the binary does.

mod csv_record;
mod decimal;
pub mod demo;
pub mod discover;
pub mod figures;
pub mod fit;
mod gravity;
pub mod ingest;
pub mod model_file;
pub mod output;
pub mod plan;
pub mod predict;
pub mod report;
pub mod runs;
pub mod table;
mod theta_v;

pub use output::{OutputError, write_atomic};
pub use runs::{CatalogRuns, Skipped, from_catalog};

use std::path::PathBuf;

/// Why a workflow stopped: each variant carries the file, the catalog or the value at fault.
#[derive(Debug, thiserror::Error)]
pub enum WorkflowError {
    /// An output path was refused or could not be written.
    #[error(transparent)]
    Output(#[from] OutputError),
    /// The catalog could not be opened or read.
    #[error("cannot {action} catalog {}: {source}", path.display())]
    Catalog {
        /// `open` or `read`.
        action: &'static str,
        /// The catalog folder.
        path: PathBuf,
        /// Why.
        source: Box<soilbin_ingest::catalog::CatalogError>,
    },
    /// The selected batches hold no run the command can use.
    #[error("catalog {}: {what} in {}", catalog.display(), selection(batches))]
    NoRuns {
        /// The catalog folder.
        catalog: PathBuf,
        /// What is missing, e.g. "no trial with a measured slip and speed".
        what: String,
        /// The batches asked for (empty: all).
        batches: Vec<String>,
    },
    /// `soilbin schema NAME` with a name no schema has.
    #[error("no schema named {name:?}; the schemas are: {}", known.join(", "))]
    UnknownSchema {
        /// The name asked for.
        name: String,
        /// The names there are.
        known: Vec<String>,
    },
    /// The catalog holds no batch at all.
    #[error("catalog {} is empty: no batch has been ingested into it yet (soilbin ingest BATCH --catalog {})", path.display(), path.display())]
    EmptyCatalog {
        /// The catalog folder.
        path: PathBuf,
    },
    /// A file could not be read.
    #[error("cannot read {}: {source}", path.display())]
    Read {
        /// The file.
        path: PathBuf,
        /// The I/O error.
        source: std::io::Error,
    },
    /// A file's content is refused at a place in it.
    #[error("{}:{line}:{column}: {what}", path.display())]
    Content {
        /// The file.
        path: PathBuf,
        /// 1-based line.
        line: usize,
        /// 1-based column.
        column: usize,
        /// What is wrong and what was expected.
        what: String,
    },
    /// A cell of a table file is refused.
    #[error("{}:{line}:{column} (column {name}): {what}", path.display())]
    Cell {
        /// The file.
        path: PathBuf,
        /// 1-based line.
        line: usize,
        /// 1-based column.
        column: usize,
        /// The column's name.
        name: String,
        /// What is wrong and what was expected.
        what: String,
    },
    /// A line of a table file is refused.
    #[error("{}:{line}: {what}", path.display())]
    Line {
        /// The file.
        path: PathBuf,
        /// 1-based line.
        line: usize,
        /// What is wrong and what was expected.
        what: String,
    },
    /// A file is refused as a whole (e.g. a model file whose values do not validate).
    #[error("{}: {what}", path.display())]
    Invalid {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        what: String,
    },
    /// A batch folder was refused.
    #[error("batch {} refused: {source}", dir.display())]
    Batch {
        /// The batch folder.
        dir: PathBuf,
        /// Why.
        source: Box<soilbin_ingest::IngestError>,
    },
    /// The simulator refused the campaign.
    #[error(transparent)]
    Sim(#[from] Box<soilbin_sim::SimError>),
    /// The fit failed.
    #[error("the fit failed: {0}")]
    Fit(#[from] Box<soilbin_fit::FitError>),
    /// The discovery failed.
    #[error("discovery failed: {0}")]
    Discover(#[from] Box<soilbin_discover::DiscoverError>),
    /// The report could not be rendered.
    #[error("cannot render the report: {0}")]
    Report(#[from] soilbin_report::ReportError),
    /// A model refused values the workflow built (a fitted or discovered soil).
    #[error("{what}: {source}")]
    Model {
        /// Which model.
        what: String,
        /// The model's refusal.
        source: soilbin_model::ModelError,
    },
    /// A model file the workflow built does not validate.
    #[error("{what}: {source}")]
    Spec {
        /// Which model file.
        what: String,
        /// The model file's refusal.
        source: soilbin_model::SpecError,
    },
    /// A JSON output could not be serialized.
    #[error("cannot serialize {what}: {source}")]
    Serialize {
        /// Which output.
        what: String,
        /// The serializer's error.
        source: serde_json::Error,
    },
}

impl From<soilbin_sim::SimError> for WorkflowError {
    fn from(e: soilbin_sim::SimError) -> Self {
        WorkflowError::Sim(Box::new(e))
    }
}

impl From<soilbin_fit::FitError> for WorkflowError {
    fn from(e: soilbin_fit::FitError) -> Self {
        WorkflowError::Fit(Box::new(e))
    }
}

impl From<soilbin_discover::DiscoverError> for WorkflowError {
    fn from(e: soilbin_discover::DiscoverError) -> Self {
        WorkflowError::Discover(Box::new(e))
    }
}

fn selection(batches: &[String]) -> String {
    if batches.is_empty() {
        "any batch".to_string()
    } else {
        format!("batches {}", batches.join(", "))
    }
}

/// A workflow's result.
pub type Result<T, E = WorkflowError> = std::result::Result<T, E>;

/// soilbin's version, for records and reports.
pub const VERSION: &str = env!("CARGO_PKG_VERSION");

/// Every JSON Schema of a file soilbin reads or writes, as (file name, schema), generated
/// from the Rust types: the one list that `soilbin schema` prints and schemas/ holds (a test
/// fails when they drift).
pub fn json_schemas() -> Vec<(&'static str, schemars::Schema)> {
    let mut v = soilbin_model::json_schemas();
    v.extend(soilbin_ingest::json_schemas());
    v.extend(soilbin_sim::json_schemas());
    v.extend(soilbin_discover::json_schemas());
    v.extend(soilbin_report::json_schemas());
    v.sort_by_key(|(name, _)| *name);
    v
}

/// The short names of the schemas (`model` for model.schema.json), in name order.
pub fn schema_names() -> Vec<String> {
    json_schemas()
        .iter()
        .map(|(n, _)| n.trim_end_matches(".schema.json").to_string())
        .collect()
}

/// One schema as the pretty JSON text schemas/ holds (trailing newline), by its short name
/// (`model`) or its file name (`model.schema.json`).
pub fn schema_text(name: &str) -> Result<String> {
    let short = name.trim_end_matches(".schema.json");
    let (_, schema) = json_schemas()
        .into_iter()
        .find(|(n, _)| n.trim_end_matches(".schema.json") == short)
        .ok_or_else(|| WorkflowError::UnknownSchema {
            name: name.to_string(),
            known: schema_names(),
        })?;
    serde_json::to_string_pretty(&schema)
        .map(|t| t + "\n")
        .map_err(|e| WorkflowError::UnknownSchema {
            name: format!("{name} ({e})"),
            known: schema_names(),
        })
}

/// Open a catalog read-only and load the selected batches (all when `batches` is empty).
pub fn load_catalog(
    catalog: &std::path::Path,
    batches: &[String],
) -> Result<(
    soilbin_ingest::catalog::CatalogReader,
    soilbin_ingest::catalog::CatalogData,
)> {
    let reader = soilbin_ingest::catalog::CatalogReader::open(catalog).map_err(|source| {
        WorkflowError::Catalog {
            action: "open",
            path: catalog.to_path_buf(),
            source: Box::new(source),
        }
    })?;
    let data = reader
        .load(batches)
        .map_err(|source| WorkflowError::Catalog {
            action: "read",
            path: catalog.to_path_buf(),
            source: Box::new(source),
        })?;
    if data.batches.is_empty() {
        return Err(WorkflowError::EmptyCatalog {
            path: catalog.to_path_buf(),
        });
    }
    Ok((reader, data))
}

/// JSON text of a value, pretty, with a final newline.
pub fn to_json<T: serde::Serialize>(what: &str, value: &T) -> Result<String> {
    serde_json::to_string_pretty(value)
        .map(|s| s + "\n")
        .map_err(|source| WorkflowError::Serialize {
            what: what.to_string(),
            source,
        })
}
