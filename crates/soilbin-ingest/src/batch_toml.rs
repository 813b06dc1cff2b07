//! batch.toml as written: its types (every checked value with its byte span, so refusals name
//! line and column) and its parser. What the values must be is `batch::read_batch`'s.

use crate::error::{IngestError, line_col};
use serde::Deserialize;
use soilbin_model::{SoilParams, WheelSpec};
use std::collections::BTreeMap;
use toml::Spanned;

/// The manifest file name.
pub const MANIFEST: &str = "batch.toml";

fn default_gravity() -> Spanned<f64> {
    Spanned::new(0..0, 9.81)
}

/// batch.toml as written, with the byte span of every value that is checked after parsing
/// (see [`Spanned::span`]; [`read_batch`] turns spans into line:column for its messages).
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Manifest {
    pub batch: Spanned<String>,
    pub soil: Spanned<String>,
    #[serde(default = "default_gravity")]
    pub gravity_m_s2: Spanned<f64>,
    /// Spans of tables are their headers (`[[wheel]]`).
    #[serde(default)]
    pub wheel: Vec<Spanned<WheelSpec>>,
    #[serde(default)]
    pub plate_test: Vec<Spanned<PlateEntry>>,
    #[serde(default)]
    pub shear_test: Vec<Spanned<ShearEntry>>,
    #[serde(default)]
    pub trial: Vec<Spanned<TrialEntry>>,
    #[serde(default)]
    pub summary: Vec<Spanned<SummaryEntry>>,
    #[serde(default)]
    pub soil_parameters: BTreeMap<String, Spanned<SoilParams>>,
    /// `[soil_state.<state>]`: measured properties of a prepared soil state.
    #[serde(default)]
    pub soil_state: BTreeMap<String, Spanned<SoilStateEntry>>,
}

/// `[soil_state.<state>]`: what was measured of one prepared soil state (optional).
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SoilStateEntry {
    /// Bulk density ρ of the prepared soil, kg/m³ (Reece's pressure–sinkage form needs it).
    #[serde(default)]
    pub density_kg_m3: Option<Spanned<f64>>,
}

/// `[[plate_test]]`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PlateEntry {
    pub file: Spanned<String>,
    pub soil_state: Spanned<String>,
    pub plate_width_m: Spanned<f64>,
}

/// `[[shear_test]]`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ShearEntry {
    pub file: Spanned<String>,
    pub soil_state: Spanned<String>,
    #[serde(rename = "normal_stress_Pa")]
    pub normal_stress_pa: Spanned<f64>,
}

/// `[[trial]]`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TrialEntry {
    pub file: Spanned<String>,
    pub format: Spanned<String>,
    #[serde(default)]
    pub id: Option<Spanned<String>>,
    #[serde(default)]
    pub wheel: Option<Spanned<String>>,
    #[serde(default)]
    pub soil_state: Option<Spanned<String>>,
    #[serde(default, rename = "load_N")]
    pub load_n: Option<Spanned<f64>>,
    #[serde(default)]
    pub slip_set: Option<Spanned<f64>>,
    #[serde(default)]
    pub speed_set_mm_s: Option<Spanned<f64>>,
    #[serde(default, rename = "sample_rate_Hz")]
    pub sample_rate_hz: Option<Spanned<f64>>,
    #[serde(default)]
    pub date: Option<Spanned<String>>,
}

/// `[[summary]]`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SummaryEntry {
    pub file: Spanned<String>,
    pub format: Spanned<String>,
}

/// Parse batch.toml text; `file` names it in errors.
pub fn parse_manifest(file: &str, text: &str) -> Result<Manifest, IngestError> {
    toml::from_str::<Manifest>(text).map_err(|e| {
        let (line, column) = e.span().map_or((1, 1), |s| line_col(text, s.start));
        IngestError::Toml {
            file: file.to_string(),
            line,
            column,
            message: e.message().trim().to_string(),
        }
    })
}
