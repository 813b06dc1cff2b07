//! The report's numbers: the error table and `summary.json`.

use std::collections::BTreeMap;

use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

use crate::figures::{Figure, Q, wheel_states};
use crate::input::{CoefficientRow, DiscoveryStep, FitSummary, ModelKind, ReportInput};

/// Relative errors of one quantity at one wheel × soil state, in the laboratory's form: mean
/// and worst |predicted − measured| / |measured| over the runs, for both models.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct ErrorRow {
    pub wheel: String,
    pub soil_state: String,
    /// "sinkage", "drawbar pull", "driving torque" or "rolling resistance".
    pub quantity: String,
    /// Runs with a measured value.
    pub runs: usize,
    /// Mean relative error of the classical model (fraction, 0.1 = 10 %); None without predictions.
    pub classical_mean: Option<f64>,
    pub classical_worst: Option<f64>,
    pub corrected_mean: Option<f64>,
    pub corrected_worst: Option<f64>,
}

/// The error table. Relative error = |predicted − measured| / |measured|; for drawbar pull
/// and rolling resistance, where |measured| is below 5 % of the load (near the self-propelled
/// point), relative to the load instead (the rule of the fit record's error table).
pub fn error_table(input: &ReportInput) -> Vec<ErrorRow> {
    let mut out = Vec::new();
    for (wheel, state) in wheel_states(input) {
        let runs: Vec<_> = input
            .runs
            .iter()
            .filter(|r| r.wheel == wheel && r.soil_state == state)
            .collect();
        for q in Q::PARITY {
            let measured: Vec<f64> = runs.iter().filter_map(|r| q.get(&r.measured)).collect();
            if measured.is_empty() {
                continue;
            }
            let by_load = matches!(q, Q::Drawbar | Q::RollingResistance);
            let stats = |kind: ModelKind| -> (Option<f64>, Option<f64>) {
                let errs: Vec<f64> = runs
                    .iter()
                    .filter_map(|r| {
                        let m = q.get(&r.measured)?;
                        let p = match kind {
                            ModelKind::Classical => r.classical.as_ref(),
                            ModelKind::Corrected => r.corrected.as_ref(),
                        }
                        .and_then(|p| q.get(p))?;
                        let d = if by_load && m.abs() < 0.05 * r.load_n {
                            r.load_n
                        } else {
                            m.abs()
                        };
                        (d > 0.0).then(|| (p - m).abs() / d)
                    })
                    .collect();
                if errs.is_empty() {
                    (None, None)
                } else {
                    let mean = errs.iter().sum::<f64>() / errs.len() as f64;
                    let worst = errs.iter().copied().fold(0.0, f64::max);
                    (Some(mean), Some(worst))
                }
            };
            let (cm, cw) = stats(ModelKind::Classical);
            let (km, kw) = stats(ModelKind::Corrected);
            out.push(ErrorRow {
                wheel: wheel.clone(),
                soil_state: state.clone(),
                quantity: q.name().to_string(),
                runs: measured.len(),
                classical_mean: cm,
                classical_worst: cw,
                corrected_mean: km,
                corrected_worst: kw,
            });
        }
    }
    out
}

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
    pub error_table: Vec<ErrorRow>,
    pub fit: Vec<FitSummary>,
    pub coefficients: Vec<CoefficientRow>,
    /// Empty when no discovery was given.
    pub discovery_steps: Vec<DiscoveryStep>,
    pub discovery_included: bool,
    pub figures: Vec<FigureEntry>,
    /// Pages of report.pdf.
    pub pages: usize,
}

pub(crate) fn summary(
    input: &ReportInput,
    errors: &[ErrorRow],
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
        error_table: errors.to_vec(),
        fit: input.fits.clone(),
        coefficients: input.coefficients.clone(),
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
