//! The report's numbers: the error table and `summary.json`.

use std::collections::BTreeMap;

use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

use crate::figures::Figure;
use crate::input::{
    ClassicalInfo, CoefficientRow, DiscoveryStep, ErrorRow, FitSummary, MarginMinimumRow,
    ReportInput, ThetaVRun,
};

/// One batch in the summary.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct BatchCounts {
    pub name: String,
    pub files: usize,
    pub trials: u64,
    pub dropped_rows: u64,
    pub spikes_removed: u64,
}

/// One figure in the summary.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct FigureEntry {
    pub id: String,
    pub title: String,
    /// Relative to the report folder, e.g. "figures/parity-sinkage.svg".
    pub file: String,
    /// PDF page (1-based) the figure is on.
    pub page: usize,
}

/// `summary.json`: the report's numbers, for scripts and for the staleness test. No timestamps.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Summary {
    pub title: String,
    pub soilbin_version: String,
    pub notes: Vec<String>,
    pub batches: Vec<BatchCounts>,
    /// Runs per wheel.
    pub runs_per_wheel: BTreeMap<String, usize>,
    pub runs: usize,
    /// What "classical" means in the error table.
    pub classical: ClassicalInfo,
    pub error_table: Vec<ErrorRow>,
    /// Tractive efficiency: absolute errors per wheel × soil state.
    #[serde(default)]
    pub efficiency_table: Vec<crate::input::EfficiencyError>,
    pub fit: Vec<FitSummary>,
    pub coefficients: Vec<CoefficientRow>,
    /// The θv analysis's numbers (the figures' curves left out); None without it.
    #[serde(default)]
    pub theta_v: Option<ThetaVSummary>,
    /// The curves at another gravity (`soilbin report --gravity`), absent without it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub gravity: Option<crate::input::GravityStudy>,
    /// Empty when no discovery was given.
    pub discovery_steps: Vec<DiscoveryStep>,
    pub discovery_included: bool,
    pub figures: Vec<FigureEntry>,
    /// Pages of report.pdf.
    pub pages: usize,
}

/// The θv analysis in the summary: every run at its measured sinkage and the smallest contact
/// margin per wheel × soil state × load × speed.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct ThetaVSummary {
    pub model: String,
    pub method: String,
    pub runs: Vec<ThetaVRun>,
    pub minima: Vec<MarginMinimumRow>,
}

pub(crate) fn summary(
    input: &ReportInput,
    figures: &[Figure],
    pages_of_figures: &[usize],
    pages: usize,
) -> Summary {
    let mut runs_per_wheel = BTreeMap::new();
    for r in &input.runs {
        *runs_per_wheel.entry(r.wheel.clone()).or_insert(0) += 1;
    }
    Summary {
        title: input.title.clone(),
        soilbin_version: input.soilbin_version.clone(),
        notes: input.notes.clone(),
        batches: input
            .batches
            .iter()
            .map(|b| BatchCounts {
                name: b.name.clone(),
                files: b.files.len(),
                trials: b.trials,
                dropped_rows: b.dropped_rows,
                spikes_removed: b.spikes_removed,
            })
            .collect(),
        runs_per_wheel,
        runs: input.runs.len(),
        classical: input.classical.clone(),
        error_table: input.error_table.clone(),
        efficiency_table: input.efficiency_table.clone(),
        fit: input.fits.clone(),
        coefficients: input.coefficients.clone(),
        theta_v: input.theta_v.as_ref().map(|t| ThetaVSummary {
            model: t.model.clone(),
            method: t.method.clone(),
            runs: t.runs.clone(),
            minima: t.minima.clone(),
        }),
        gravity: input.gravity.clone(),
        discovery_steps: input
            .discovery
            .as_ref()
            .map(|d| d.steps.clone())
            .unwrap_or_default(),
        discovery_included: input.discovery.is_some(),
        figures: figures
            .iter()
            .zip(pages_of_figures)
            .map(|(f, &page)| FigureEntry {
                id: f.id.clone(),
                title: f.title.clone(),
                file: format!("figures/{}.svg", f.id),
                page,
            })
            .collect(),
        pages,
    }
}

/// A fraction as a percentage for the tables ("12.3 %"), "–" when absent.
pub fn percent(v: Option<f64>) -> String {
    match v {
        Some(v) if v.is_finite() => format!("{:.1} %", v * 100.0),
        _ => "–".to_string(),
    }
}
