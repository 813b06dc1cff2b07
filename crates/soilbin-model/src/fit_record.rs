//! The `fit` section of a model file, as `soilbin fit` writes it: provenance and statistics of
//! the fit that produced the model's values. Plain data (file form); the fitting itself lives in
//! soilbin-fit. `soilbin predict` reads and ignores it.

use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

/// Provenance and statistics of a fit (filled in by soilbin-fit).
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct FitRecord {
    /// soilbin version that wrote the fit.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub soilbin_version: Option<String>,
}
