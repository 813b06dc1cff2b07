//! The result of a discovery, as written to discovery.json (schema: schemas/discovery.schema.json).

use crate::cv::Gap;
use crate::structure::{Covariate, Quantity, RunResidual, Statement};
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

/// discovery.json.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Discovery {
    /// Version of soilbin that ran the discovery.
    pub soilbin_version: String,
    /// Runs used.
    pub runs: usize,
    /// Distinct test conditions (the units of cross-validation).
    pub conditions: usize,
    /// Folds of the grouped cross-validation.
    pub folds: usize,
    /// Seed of the fold assignment.
    pub seed: u64,
    /// Scales of the residuals: RMS of each measured quantity over the runs.
    pub scales: ScalesOut,
    /// The acceptance and reporting thresholds, with why.
    pub thresholds: ThresholdsOut,
    /// What the runs vary.
    pub design: DesignOut,
    /// The candidate library as applied to these runs.
    pub candidates: Vec<CandidateInfo>,
    /// The classical model (no effects), a0 and a1 calibrated on the runs.
    pub baseline: Stage,
    /// The effect ids added, in the order added (`[]` when nothing is missing).
    pub named_effects: Vec<String>,
    /// One entry per added effect.
    pub steps: Vec<Step>,
    /// Every round of the forward selection, including the last one that added nothing.
    pub rounds: Vec<Round>,
    /// Candidate pairs the design could not separate (near-collinear sensitivities).
    pub confounded: Vec<ConfoundedPair>,
    /// The final model: baseline plus the named effects, refitted on all runs.
    #[serde(rename = "final")]
    pub final_stage: Stage,
    /// Structure that remains in the final model's residuals.
    pub unexplained: Vec<Statement>,
}

/// Residual scales.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct ScalesOut {
    /// RMS of the measured sinkage, m.
    pub sinkage_m: f64,
    /// RMS of the measured drawbar pull, N.
    #[serde(rename = "drawbar_N")]
    pub drawbar_n: f64,
    /// RMS of the measured torque, N·m.
    #[serde(rename = "torque_Nm")]
    pub torque_nm: f64,
}

/// Thresholds used, each with its justification.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct ThresholdsOut {
    /// A candidate must lower the held-out combined gap by at least this fraction.
    pub min_relative_drop: f64,
    /// ... and by at least this many standard errors of the paired per-condition drop.
    pub min_drop_in_se: f64,
    /// ... and its full-data fit must change AICc by at most this (negative: lower is better).
    pub max_delta_aicc: f64,
    /// Two candidates are confounded when the cosine of the smallest principal angle between
    /// their scaled sensitivity columns (after removing the parameters already free) exceeds
    /// this.
    pub confounded_cos: f64,
    /// A where-statement is significant at |t| of at least this ...
    pub structure_t: f64,
    /// ... and a relative error of at least this, %.
    pub structure_min_error_pct: f64,
    /// Why these values.
    pub why: Vec<String>,
}

/// The design of the runs.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct DesignOut {
    /// Some wheel has lugs.
    pub lugged: bool,
    /// Some wheel is a drum.
    pub drums: bool,
    /// Some wheel is smooth or a cylinder.
    pub smooth_or_cylinder_reference: bool,
    /// Load levels.
    pub loads: usize,
    /// Slip levels.
    pub slips: usize,
    /// Speed levels.
    pub speeds: usize,
    /// Lug heights.
    pub lug_heights: usize,
    /// Lug counts.
    pub lug_counts: usize,
}

/// One coefficient of a candidate: bounds and the fit's starting value.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct CoefficientBounds {
    /// Parameter name, e.g. `slip_sinkage.n1`.
    pub name: String,
    /// Lower bound.
    pub min: f64,
    /// Upper bound.
    pub max: f64,
    /// Starting value of the fits.
    pub start: f64,
}

/// How a candidate's effect varies along a covariate: mean scaled sensitivity (per unit of the
/// coefficient) of one quantity per level. Kept for choosing the next trials (which runs would
/// tell candidates apart).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Signature {
    /// Coefficient.
    pub coefficient: String,
    /// Quantity.
    pub quantity: Quantity,
    /// Covariate.
    pub covariate: Covariate,
    /// (level, mean of ∂(quantity)/∂(coefficient) / scale) per level.
    pub levels: Vec<(String, f64)>,
}

/// A candidate of the library.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct CandidateInfo {
    /// Effect id.
    pub effect: String,
    /// The physical mechanism in one sentence.
    pub explanation: String,
    /// Quantities it acts on.
    pub acts_on: Vec<Quantity>,
    /// Its coefficients with bounds.
    pub coefficients: Vec<CoefficientBounds>,
    /// Whether the runs can identify it.
    pub applicable: bool,
    /// Why not, when not applicable.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub why_not: Option<String>,
    /// Its sensitivity to each covariate at the baseline (empty when not applicable).
    pub signature: Vec<Signature>,
}

/// A fitted coefficient.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct CoefficientOut {
    /// Parameter name.
    pub name: String,
    /// Fitted value.
    pub value: f64,
    /// Standard error (`null` at a bound or when not identifiable).
    pub std_err: Option<f64>,
    /// 95 % interval.
    pub ci95: Option<[f64; 2]>,
    /// Whether the value is at a bound.
    pub at_bound: bool,
    /// Whether the data identify it.
    pub identifiable: bool,
}

/// Statistics of a full-data fit.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct FitSummary {
    /// Residuals fitted.
    pub points: usize,
    /// Free parameters.
    pub parameters: usize,
    /// AICc.
    pub aicc: f64,
    /// BIC.
    pub bic: f64,
    /// R² of the scaled observations.
    pub r2: f64,
    /// Reduced χ².
    pub reduced_chi2: f64,
    /// Solver status.
    pub status: soilbin_model::fit_record::SolverStatus,
    /// Iterations.
    pub iterations: u32,
}

/// A model structure, evaluated.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Stage {
    /// Effects in the model.
    pub effects: Vec<String>,
    /// Held-out gap (grouped cross-validation).
    pub gap: Gap,
    /// In-sample gap of the fit on all runs.
    pub fit_gap: Gap,
    /// Free coefficients of the fit on all runs, with intervals.
    pub coefficients: Vec<CoefficientOut>,
    /// Statistics of the fit on all runs.
    pub fit: FitSummary,
    /// Significant where-statements of its residuals, strongest first.
    #[serde(rename = "where")]
    pub where_statements: Vec<Statement>,
    /// Scaled residuals of every run (fit on all runs).
    pub residuals: Vec<RunResidual>,
}

/// A candidate's score in a round.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct CandidateScore {
    /// Effect id.
    pub effect: String,
    /// Held-out gap with the candidate added (`null` when a fit failed).
    pub gap: Option<Gap>,
    /// 1 − gap/gap_before.
    pub relative_drop: Option<f64>,
    /// Drop of the squared gap over its standard error (paired over conditions).
    pub drop_in_se: Option<f64>,
    /// AICc with the candidate minus AICc without it (full-data fits).
    pub delta_aicc: Option<f64>,
    /// Whether it passes every acceptance test.
    pub passes: bool,
    /// Why it passes or not, in words.
    pub verdict: String,
}

/// A candidate that was not tried, and why.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct NotTried {
    /// Effect id.
    pub effect: String,
    /// Why.
    pub why: String,
}

/// One round of forward selection.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Round {
    /// 1-based.
    pub index: usize,
    /// Effects in the model at the start of the round.
    pub model: Vec<String>,
    /// Held-out gap at the start of the round.
    pub gap_before: Gap,
    /// Every candidate tried.
    pub candidates: Vec<CandidateScore>,
    /// Candidates not tried.
    pub not_tried: Vec<NotTried>,
    /// Pairs flagged before the round.
    pub confounded: Vec<ConfoundedPair>,
    /// The effect added, if any.
    pub added: Option<String>,
}

/// Two candidates the design cannot tell apart.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct ConfoundedPair {
    /// One effect id.
    pub a: String,
    /// The other.
    pub b: String,
    /// Cosine of the smallest principal angle between their scaled sensitivities on these runs
    /// (after removing the parameters already free).
    pub cos: f64,
    /// Round in which it was flagged.
    pub round: usize,
    /// What the selection did about it.
    pub decision: String,
}

/// Where an effect showed: the where-statement it removed most.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Exposure {
    /// Quantity.
    pub quantity: Quantity,
    /// The covariate that exposed it.
    pub covariate: Covariate,
    /// |t| of the statement before the step.
    pub t_before: f64,
    /// |t| of the same test after the step.
    pub t_after: f64,
}

/// Evidence for an added effect.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Evidence {
    /// Held-out gap before the step.
    pub gap_before: Gap,
    /// Held-out gap after.
    pub gap_after: Gap,
    /// 1 − after/before of the combined gap.
    pub relative_drop: f64,
    /// Drop of the squared combined gap in standard errors.
    pub drop_in_se: f64,
    /// The information criterion (`AICc`).
    pub criterion: String,
    /// AICc before.
    pub aicc_before: f64,
    /// AICc after.
    pub aicc_after: f64,
    /// After − before.
    pub delta_aicc: f64,
}

/// An added effect.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Step {
    /// Effect id.
    pub effect: String,
    /// The physical mechanism.
    pub explanation: String,
    /// Quantities it acts on.
    pub acts_on: Vec<Quantity>,
    /// The where-statement (before the step) it explained best.
    #[serde(rename = "where")]
    pub where_statement: Option<Statement>,
    /// The covariate that exposed it.
    pub exposed_by: Option<Exposure>,
    /// Held-out gap before and after, and the criterion.
    pub evidence: Evidence,
    /// Coefficients of the model after the step (fit on all runs), with intervals.
    pub coefficients: Vec<CoefficientOut>,
    /// Candidates tried in this round and their scores.
    pub candidates: Vec<CandidateScore>,
    /// Scaled residuals after the step (fit on all runs).
    pub residuals: Vec<RunResidual>,
}
