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
    /// The named effects whose coefficients the selection fitted per soil state (the
    /// candidate `<effect> per soil state` passed); their per-state values are in the final
    /// stage's coefficients (`<effect>.<coefficient>[<state>]`) and in model.json's `states`.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub per_state_effects: Vec<String>,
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
    /// The quantities some run measures (the others are left out of everything).
    pub measured: Vec<Quantity>,
    /// How the held-out gaps were measured.
    pub cv: CvOut,
    /// What the wheel runs imply for the soil parameters, when the selection adopted the soil
    /// nuisance.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub soil: Option<SoilAdjustment>,
    /// The final gap from an outer loop that redoes the whole selection without the held-out
    /// conditions (`null` when not run).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub nested: Option<NestedOut>,
    /// Whether the final model transfers to a wheel it has not seen (`null` with one wheel).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub leave_one_wheel_out: Option<WheelOut>,
    /// What the coefficients' standard errors and 95 % intervals rest on, in words: they are
    /// conditional on the soil parameters held fixed (those the soil nuisance frees carry
    /// their prior's uncertainty); `soilbin fit` propagates the soil tests' covariance.
    #[serde(default)]
    pub intervals: String,
    /// Every file of the batches the discovery read, with its SHA-256 as the catalog recorded
    /// it (filled in by the workflow that read the catalog): `soilbin report` refuses a
    /// discovery whose files are not the selection's.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub inputs: Vec<soilbin_model::fit_record::InputFile>,
}

/// The words of [`Discovery::intervals`]: with the soil nuisance adopted, n and kphi are free
/// (held by their prior) and the rest of the soil is fixed; without, all of it is fixed.
pub fn intervals_basis(soil_adopted: bool) -> String {
    if soil_adopted {
        "conditional on kc, c, phi and K held at their soil-test (or given) values; n and kphi are free, held by their prior, so their uncertainty is in the intervals. soilbin fit propagates the soil tests' covariance".into()
    } else {
        "conditional on the soil parameters held at their soil-test (or given) values: the soil tests' own uncertainty is not in them; soilbin fit propagates it".into()
    }
}

/// How a candidate ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum Outcome {
    /// Added to the model as a physical effect.
    Named,
    /// The soil nuisance, added: the wheel runs' n and kphi are used.
    Adopted,
    /// Enough data to decide, and no gain.
    NotSupported,
    /// Too few runs or conditions to decide; `decide` says what would.
    InsufficientData,
    /// The design cannot tell it from another candidate (`confounded_with`).
    Confounded,
    /// The design does not vary the covariate it acts through, or no run measures what it acts on.
    NotIdentifiable,
    /// Its fit gains, but a coefficient ends at a bound: not named.
    AtBound,
}

impl Outcome {
    /// As written in discovery.json.
    pub fn as_str(self) -> &'static str {
        match self {
            Outcome::Named => "named",
            Outcome::Adopted => "adopted",
            Outcome::NotSupported => "not_supported",
            Outcome::InsufficientData => "insufficient_data",
            Outcome::Confounded => "confounded",
            Outcome::NotIdentifiable => "not_identifiable",
            Outcome::AtBound => "at_bound",
        }
    }
}

impl std::fmt::Display for Outcome {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

/// The cross-validation used for every held-out gap.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct CvOut {
    /// `leave_one_condition_out`, `grouped_k_fold`, or `none` (too few conditions: the gaps are
    /// the fits' in-sample gaps).
    pub method: String,
    /// Folds (0 with `none`).
    pub folds: usize,
    /// Test conditions.
    pub conditions: usize,
    /// Why this method.
    pub why: String,
}

/// One soil state's parameters as the wheel runs imply them.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct SoilStateAdjustment {
    pub soil_state: String,
    /// `soil tests` or `given values`.
    pub prior_source: String,
    /// n of the soil tests (or given), and the prior's sd.
    pub n_prior: f64,
    pub n_prior_sd: f64,
    /// n the wheel runs imply, with its 95 % interval (the prior included).
    pub n: f64,
    pub n_ci95: Option<[f64; 2]>,
    /// kphi of the soil tests (or given), N/m^(n+2), and the prior's sd of ln kphi.
    pub kphi_prior: f64,
    pub kphi_prior_log_sd: f64,
    /// kphi the wheel runs imply.
    pub kphi: f64,
    pub kphi_ci95: Option<[f64; 2]>,
    /// The parameter the `kphi` fields are: `kphi` (absent), or `kphi_prime` (k′φ,
    /// dimensionless) for a soil in Reece's form.
    #[serde(default = "kphi_name", skip_serializing_if = "is_kphi")]
    pub kphi_parameter: String,
    /// φ the wheel runs imply, degrees (with [`crate::Options::nuisance_phi`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub phi_deg: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub phi_ci95_deg: Option<[f64; 2]>,
    /// In words.
    pub text: String,
}

fn kphi_name() -> String {
    "kphi".into()
}

fn is_kphi(s: &str) -> bool {
    s == "kphi"
}

/// The soil nuisance, adopted.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct SoilAdjustment {
    pub states: Vec<SoilStateAdjustment>,
}

/// The nested cross-validation: each outer fold's conditions held out of the whole selection.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct NestedOut {
    /// Outer folds (grouped by condition).
    pub outer_folds: usize,
    /// Held-out gap of the classical model calibrated on the other folds.
    pub baseline_gap: Gap,
    /// Held-out gap of the model each outer fold's selection chose, fitted on the other folds.
    pub final_gap: Gap,
    /// 1 − final/baseline: the honest gain.
    pub relative_drop: f64,
    /// The inner figure that selected the effects (the final stage's cross-validated gap), for
    /// comparison: optimistic, since the selection saw those folds.
    pub inner_gap: f64,
    /// The inner figure's relative drop against the baseline's inner gap.
    pub inner_relative_drop: f64,
    /// What each outer fold's selection added.
    pub selections: Vec<Vec<String>>,
}

/// One wheel left out.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct WheelGap {
    pub wheel: String,
    /// Gap on that wheel of the classical model calibrated on the other wheels.
    pub baseline_gap: Gap,
    /// Gap on that wheel of the final structure fitted on the other wheels.
    pub final_gap: Gap,
}

/// Leave-one-wheel-out: does the corrected model transfer to a wheel it has not seen?
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct WheelOut {
    pub wheels: Vec<WheelGap>,
    /// Over every wheel's held-out runs.
    pub baseline_gap: Gap,
    pub final_gap: Gap,
    /// 1 − final/baseline.
    pub relative_drop: f64,
}

/// A coefficient's value in each cross-validation fold.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct FoldCoefficients {
    /// Parameter name.
    pub name: String,
    /// One per fold (`null` where the fold's fit failed).
    pub values: Vec<Option<f64>>,
    /// Share of folds with the all-runs fit's sign and inside its 95 % interval.
    pub stable_share: f64,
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
    /// A named effect's coefficients keep their sign and interval in this share of the folds.
    pub min_stable_share: f64,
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
    /// How it ended.
    pub outcome: Outcome,
    /// Why, in one line.
    pub reason: String,
    /// The candidate it is confounded with (outcome `confounded`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub confounded_with: Option<String>,
    /// What would decide (outcomes `insufficient_data`, `not_identifiable`, `confounded`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub decide: Option<String>,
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
    /// Set when `ci95` is one-sided (the value on a bound or an active constraint).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub one_sided: Option<soilbin_model::fit_record::OneSided>,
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
    /// Significant efficiency statements of the same fit, strongest first (absolute error in
    /// efficiency points; see `structure::efficiency_statements`).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub efficiency_where: Vec<crate::structure::EfficiencyStatement>,
    /// Scaled residuals of every run (fit on all runs).
    pub residuals: Vec<RunResidual>,
    /// Each coefficient's value in every cross-validation fold.
    pub fold_coefficients: Vec<FoldCoefficients>,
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
    /// Smallest share of folds in which one of its coefficients kept the all-runs sign and
    /// interval (`null` for the soil nuisance or a failed fit).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub stable_share: Option<f64>,
    /// Whether one of its coefficients ended at a bound.
    #[serde(default)]
    pub at_bound: bool,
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
