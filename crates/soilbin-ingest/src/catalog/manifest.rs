//! The catalog manifest (`manifest.json`): the source of truth of what a catalog holds.

use crate::RawFile;
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};
use soilbin_model::SoilParams;
use std::collections::BTreeMap;

/// Layout version this soilbin writes and reads.
pub const CATALOG_VERSION: u32 = 1;

/// `manifest.json` at the root of a catalog.
///
/// Readers take the batches and Parquet files listed here as the catalog's content; files under
/// the table folders that the manifest does not list are leftovers of an interrupted ingest.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
#[schemars(title = "soilbin catalog manifest")]
pub struct Manifest {
    /// Layout version of the catalog (this soilbin writes 1).
    pub catalog_version: u32,
    /// The committed batches, sorted by name.
    pub batches: Vec<BatchEntry>,
}

impl Default for Manifest {
    fn default() -> Self {
        Manifest {
            catalog_version: CATALOG_VERSION,
            batches: Vec::new(),
        }
    }
}

impl Manifest {
    /// The entry of the batch named `name`.
    pub fn batch(&self, name: &str) -> Option<&BatchEntry> {
        self.batches.iter().find(|b| b.name == name)
    }
}

/// One committed batch: provenance, its Parquet files and what it holds.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct BatchEntry {
    /// `batch` of batch.toml; the hive partition value `batch=<name>` (percent-encoded in paths).
    pub name: String,
    /// `soil` of batch.toml (simulant name).
    pub soil: String,
    /// Gravity of the test, m/s².
    pub gravity_m_s2: f64,
    /// Version of soilbin that ingested the batch.
    pub soilbin_version: String,
    /// Time of ingest, RFC 3339 UTC (`YYYY-MM-DDTHH:MM:SSZ`).
    pub ingested_at: String,
    /// Folder the batch was read from, as given on the command line.
    pub source_dir: String,
    /// batch.toml and every file it lists, as delivered, in manifest order.
    pub files: Vec<ManifestFile>,
    /// The batch's Parquet file in each table.
    pub tables: BatchTables,
    /// Totals over the batch.
    pub counts: BatchCounts,
    /// `[soil_parameters.<state>]` of batch.toml, by soil state (`natural`, `loose`).
    pub soil_parameters: BTreeMap<String, SoilParams>,
    /// `[soil_state.<state>] density_kg_m3` of batch.toml: bulk density, kg/m³, by soil state
    /// (absent in catalogs written before it existed, and when no state gives one).
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub density_kg_m3: BTreeMap<String, f64>,
}

/// One raw file of a batch (provenance).
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct ManifestFile {
    /// Path relative to the batch folder, `/` separators.
    pub path: String,
    /// Size in bytes.
    pub size_bytes: u64,
    /// SHA-256 of the content, lowercase hex.
    pub sha256: String,
}

impl From<&RawFile> for ManifestFile {
    fn from(f: &RawFile) -> Self {
        ManifestFile {
            path: f.path.clone(),
            size_bytes: f.size_bytes,
            sha256: f.sha256.clone(),
        }
    }
}

/// The Parquet file of each table for one batch.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct BatchTables {
    /// One row per run.
    pub trials: TablePart,
    /// Normalized samples of every logged run.
    pub samples: TablePart,
    /// Plate (pressure-sinkage) test points.
    pub plate: TablePart,
    /// Shear test points.
    pub shear: TablePart,
}

impl BatchTables {
    /// The four parts, with their table names.
    pub fn parts(&self) -> [(&'static str, &TablePart); 4] {
        [
            ("trials", &self.trials),
            ("samples", &self.samples),
            ("plate", &self.plate),
            ("shear", &self.shear),
        ]
    }
}

/// One Parquet file.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct TablePart {
    /// Path relative to the catalog root, `/` separators
    /// (`<table>/batch=<name>/part-<id>.parquet`).
    pub path: String,
    /// Number of rows.
    pub rows: u64,
    /// File size in bytes.
    pub size_bytes: u64,
}

/// Totals over one batch.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct BatchCounts {
    /// Runs (rows of the trials table), logged and summary.
    pub runs: u64,
    /// Normalized samples (rows of the samples table).
    pub samples: u64,
    /// Rows with an empty cell, left out.
    pub dropped_rows: u64,
    /// Spikes removed by the robust filter.
    pub spikes_removed: u64,
    /// Plate tests.
    pub plate_tests: u64,
    /// Shear tests.
    pub shear_tests: u64,
}

/// The JSON Schema of `manifest.json`.
pub fn manifest_schema() -> schemars::Schema {
    schemars::schema_for!(Manifest)
}
