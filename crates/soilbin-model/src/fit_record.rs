//! The `fit` section of a model file, as `soilbin fit` writes it: provenance and lmfit-style
//! statistics of every least-squares problem that produced the model's values, the error
//! tables, the sensitivity to soil-test error and the warnings. Plain data (file form); the
//! fitting itself lives in soilbin-fit. `soilbin predict` reads and ignores it.
//!
//! Numbers that can be undefined (a reduced χ² with no degrees of freedom, a standard error of
//! a parameter at a bound) are `null`, never NaN.

use crate::corrections::Quantity;
use crate::soil::{SoilParams, SoilState};
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// Provenance and statistics of a fit (filled in by soilbin-fit).
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct FitRecord {
    /// soilbin version that wrote the fit.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub soilbin_version: Option<String>,
    /// Batches of the catalog the fit used.
    #[serde(default)]
    pub batches: Vec<String>,
    /// Effects fitted (ids).
    #[serde(default)]
    pub effects: Vec<String>,
    /// Seed of the Monte Carlo sensitivity and of the bootstrap.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub seed: Option<u64>,
    /// Bootstrap resamples (whole test conditions resampled); 0 or absent: no bootstrap.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub bootstrap_samples: Option<u32>,
    /// Where each soil state's parameters come from.
    #[serde(default)]
    pub soils: Vec<SoilSource>,
    /// What "classical" means in this file's tables: the Wong-Reece stress distribution with
    /// a0, a1 calibrated on the runs, the soil of `soils`, no effects.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub classical: Option<ClassicalRecord>,
    /// One entry per least-squares problem, in the order solved: `plate.<state>`,
    /// `shear.<state>`, `calibration` (a0, a1), `effects` (a0, a1 and the effect
    /// coefficients), `corrections.<quantity>`.
    #[serde(default)]
    pub problems: Vec<ProblemRecord>,
    /// Error of the classical and the corrected model per wheel × soil state × quantity.
    #[serde(default)]
    pub error_tables: Vec<ErrorRow>,
    /// How soil-test uncertainty (kc, kphi, n) moves the predictions.
    #[serde(default)]
    pub sensitivity: Vec<SensitivityRecord>,
    /// Things the user should know (a parameter at a bound, points left out, ...).
    #[serde(default)]
    pub warnings: Vec<String>,
    /// Quantities no run measures: left out of residuals, scales, correction factors and error
    /// tables (rolling resistance needs torque and drawbar pull).
    #[serde(default)]
    pub not_measured: Vec<Quantity>,
    /// Correction factors not fitted, with why (their factor is 1).
    #[serde(default)]
    pub corrections_not_fitted: Vec<NotFitted>,
    /// Pairs of fitted effects whose sensitivities these runs cannot separate: their values
    /// trade off against each other.
    #[serde(default)]
    pub confounded: Vec<ConfoundedRecord>,
    /// Run-to-run scatter of the measured values around this file's predictions, per measured
    /// quantity: the model-discrepancy term of `soilbin predict`'s intervals.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub scatter: Vec<ScatterRecord>,
    /// The range of the operating points the wheel runs covered, per soil state: `soilbin
    /// predict` warns of points outside it (extrapolation).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub ranges: Vec<RangeRecord>,
    /// Tractive efficiency per wheel × soil state: mean and worst absolute error in efficiency
    /// (a fraction; ×100 for efficiency points), classical, model and corrected. Absolute,
    /// because efficiency is near zero at low slip, where a relative error means nothing.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub efficiency_errors: Vec<EfficiencyRow>,
    /// With two or more soil states: for the stress distribution (a0, a1) and each fitted
    /// effect, whether the `effects` problem fits it per soil state (its estimates then named
    /// `<parameter>[<state>]`, the model file's `states` carrying the values) or once for all,
    /// and why (the rule is in [`PerStateGroup::reason`]).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub per_state: Vec<PerStateGroup>,
    /// Every file of the batches the fit read, with its SHA-256 as the catalog recorded it:
    /// `soilbin report` refuses a fit whose files are not the selection's.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub inputs: Vec<InputFile>,
}

/// One parameter group of the wheel-run fit and whether it is fitted per soil state.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct PerStateGroup {
    /// `stress` (a0 and a1) or an effect id.
    pub group: String,
    /// The model's parameter names of the group.
    pub parameters: Vec<String>,
    /// Whether it is fitted per soil state.
    pub per_state: bool,
    /// Wald's χ² of "the same value in every state" from the fit with the group per state
    /// (absent when the group could not be fitted per state).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub chi2: Option<f64>,
    /// Its degrees of freedom: the rank of the differences' covariance, at most the group's
    /// coefficients × (states − 1).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub dof: Option<usize>,
    /// P(χ² ≥ the value) were the values the same in every state.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub p_value: Option<f64>,
    /// Why, in words, with the numbers.
    pub reason: String,
}

/// The tractive-efficiency errors of one wheel × soil state: |η_predicted − η_measured| with
/// η = DP·r·(1 − s)/T over the runs with a measured drawbar pull and a positive measured torque
/// (and, per model, a positive predicted torque).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct EfficiencyRow {
    pub wheel: String,
    pub soil_state: SoilState,
    /// Runs with a measured efficiency.
    pub runs: usize,
    pub classical_mean: Option<f64>,
    pub classical_worst: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub model_mean: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub model_worst: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub corrected_mean: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub corrected_worst: Option<f64>,
}

/// One raw file a fit or a discovery was made from.
#[derive(Debug, Clone, PartialEq, Eq, PartialOrd, Ord, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct InputFile {
    pub batch: String,
    /// Path in the batch folder, `/`-separated.
    pub path: String,
    /// SHA-256 of the content, lowercase hex.
    pub sha256: String,
}

/// The operating points the wheel runs of one soil state covered: [min, max] of each.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
#[allow(non_snake_case)]
pub struct RangeRecord {
    pub soil_state: SoilState,
    pub runs: usize,
    pub load_N: [f64; 2],
    pub slip: [f64; 2],
    pub speed_m_s: [f64; 2],
}

impl RangeRecord {
    /// The covariates of a point outside this range, as (name, value, [min, max]) in SI
    /// (`load_N`, `slip`, `speed_m_s`); empty inside. Load and slip are allowed a margin of a
    /// tenth of their span (at least 5 % of the largest load, 0.02 in slip): a neighbour of
    /// the data is not an extrapolation worth a warning. Speed is allowed 5 % of the largest
    /// speed only: the speed effect is a rate law that says nothing outside its data.
    pub fn outside(
        &self,
        load_n: f64,
        slip: f64,
        speed_m_s: f64,
    ) -> Vec<(&'static str, f64, [f64; 2])> {
        let span = |r: [f64; 2]| r[1] - r[0];
        [
            (
                "load_N",
                load_n,
                self.load_N,
                (0.1 * span(self.load_N)).max(0.05 * self.load_N[1].abs()),
            ),
            ("slip", slip, self.slip, (0.1 * span(self.slip)).max(0.02)),
            (
                "speed_m_s",
                speed_m_s,
                self.speed_m_s,
                0.05 * self.speed_m_s[1].abs(),
            ),
        ]
        .into_iter()
        .filter(|&(_, v, r, margin)| v < r[0] - margin || v > r[1] + margin)
        .map(|(name, v, r, _)| (name, v, r))
        .collect()
    }

    /// The range of (state, load N, slip, speed m/s) points, one record per state in state
    /// order; points with a non-finite covariate are left out.
    pub fn of(points: impl IntoIterator<Item = (SoilState, f64, f64, f64)>) -> Vec<RangeRecord> {
        let mut by: BTreeMap<SoilState, RangeRecord> = BTreeMap::new();
        let widen = |r: &mut [f64; 2], v: f64| {
            r[0] = r[0].min(v);
            r[1] = r[1].max(v);
        };
        for (state, load, slip, speed) in points {
            if !(load.is_finite() && slip.is_finite() && speed.is_finite()) {
                continue;
            }
            let r = by.entry(state).or_insert(RangeRecord {
                soil_state: state,
                runs: 0,
                load_N: [load; 2],
                slip: [slip; 2],
                speed_m_s: [speed; 2],
            });
            r.runs += 1;
            widen(&mut r.load_N, load);
            widen(&mut r.slip, slip);
            widen(&mut r.speed_m_s, speed);
        }
        by.into_values().collect()
    }
}

/// The scatter of one quantity's measured values around the predictions of the runs the file
/// was fitted on: √(Σ (measured − predicted)² / dof), dof = runs less the quantity's share of
/// the free parameters. In the quantity's SI unit (`unit`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct ScatterRecord {
    pub quantity: Quantity,
    /// `m`, `N` or `N·m`.
    pub unit: String,
    /// Runs with a measured value and a converged prediction.
    pub runs: usize,
    /// Degrees of freedom of the standard deviations.
    pub dof: f64,
    /// Around the model's predictions (classical with the fitted effects).
    pub model_sd: f64,
    /// Around the corrected predictions (the model times the correction factors), when the
    /// file has corrections.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub corrected_sd: Option<f64>,
}

/// A correction factor that was not fitted.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct NotFitted {
    pub quantity: Quantity,
    /// Why (e.g. "torque is not measured").
    pub reason: String,
}

/// Two fitted effects the design cannot tell apart.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct ConfoundedRecord {
    pub a: String,
    pub b: String,
    /// Cosine of the smallest principal angle between their scaled sensitivity columns, after
    /// removing a0 and a1's.
    pub cos: f64,
}

/// The classical model of a fit: calibrated a0, a1 (shared by the soil states).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct ClassicalRecord {
    /// Calibrated a0 (θm = (a0 + a1·s)·θ1).
    pub a0: f64,
    /// Calibrated a1.
    pub a1: f64,
    /// Runs the calibration used.
    pub runs: usize,
    /// In words: the stress distribution, a0, a1 and the soil of each state.
    pub description: String,
}

/// Where a soil state's parameters come from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum SoilOrigin {
    /// Fitted to the soil tests; the batches give no `[soil_parameters]`.
    Fitted,
    /// `[soil_parameters]` of the batches, not fitted (no soil tests).
    Given,
    /// Both exist: the model uses the fitted values (a part without tests uses the given one).
    FittedBesideGiven,
}

impl SoilOrigin {
    /// The name as written in files.
    pub fn as_str(self) -> &'static str {
        match self {
            SoilOrigin::Fitted => "fitted",
            SoilOrigin::Given => "given",
            SoilOrigin::FittedBesideGiven => "fitted_beside_given",
        }
    }
}

impl std::fmt::Display for SoilOrigin {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

/// How a least-squares problem ended: a Levenberg-Marquardt sequence (`converged`,
/// `iteration_limit`, `step_failed`, `primal_infeasible`) or one QP (`solved`, `almost_solved`,
/// `primal_infeasible`, `dual_infeasible`, `max_iterations`, `numerical_error`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum SolverStatus {
    /// A stopping test of the iteration was met.
    Converged,
    /// The iteration stopped at its limit; the values are the best point found.
    IterationLimit,
    /// A step's QP did not solve.
    StepFailed,
    /// The QP solved to the requested accuracy.
    Solved,
    /// The QP solved to reduced accuracy.
    AlmostSolved,
    /// The bounds and constraints have no common point.
    PrimalInfeasible,
    /// The objective is unbounded below.
    DualInfeasible,
    /// The QP stopped at its iteration limit.
    MaxIterations,
    /// Numerical trouble.
    NumericalError,
}

impl SolverStatus {
    /// Whether the values are usable (converged or solved, possibly to reduced accuracy, or
    /// the best point at the iteration limit).
    pub fn usable(self) -> bool {
        matches!(
            self,
            SolverStatus::Converged
                | SolverStatus::Solved
                | SolverStatus::AlmostSolved
                | SolverStatus::IterationLimit
        )
    }
    /// The name as written in files.
    pub fn as_str(self) -> &'static str {
        match self {
            SolverStatus::Converged => "converged",
            SolverStatus::IterationLimit => "iteration_limit",
            SolverStatus::StepFailed => "step_failed",
            SolverStatus::Solved => "solved",
            SolverStatus::AlmostSolved => "almost_solved",
            SolverStatus::PrimalInfeasible => "primal_infeasible",
            SolverStatus::DualInfeasible => "dual_infeasible",
            SolverStatus::MaxIterations => "max_iterations",
            SolverStatus::NumericalError => "numerical_error",
        }
    }
}

impl std::fmt::Display for SolverStatus {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

/// Where the soil parameters of one state come from.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct SoilSource {
    /// Soil state.
    pub soil_state: SoilState,
    /// `fitted` (soil tests only), `given` (`[soil_parameters]` only, not fitted) or
    /// `fitted_beside_given` (both: the model uses the fitted values).
    pub source: SoilOrigin,
    /// In words: which parameters come from which tests or from batch.toml.
    #[serde(default)]
    pub description: String,
    /// The values used by the model, in the form fitted (Bekker's without a `form` key, or
    /// Reece's with `"form": "reece"`).
    pub used: crate::SoilSpec,
    /// The given values, when the batch has them.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub given: Option<SoilParams>,
}

/// Statistics and estimates of one least-squares problem.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct ProblemRecord {
    /// Problem name, e.g. `plate.natural`, `effects`, `corrections.sinkage`.
    pub problem: String,
    /// What the residuals are (e.g. `ln p_model - ln p_measured`).
    pub residual: String,
    pub stats: StatsRecord,
    /// Points left out of the problem (e.g. not positive in a log-space fit).
    #[serde(default)]
    pub left_out: usize,
    /// Linear constraints active at the solution (flagged like a parameter at a bound).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub active_constraints: Vec<String>,
    /// How the standard errors and intervals of `estimates` were obtained.
    #[serde(default)]
    pub interval_method: IntervalMethod,
    pub estimates: Vec<EstimateRecord>,
    /// Correlation matrix in `estimates` order (`null` where a parameter has no standard error).
    pub correlation: Vec<Vec<Option<f64>>>,
    /// Covariance matrix in `estimates` order, in the parameters' units (0 where a parameter
    /// has no standard error).
    pub covariance: Vec<Vec<f64>>,
}

/// How a problem's standard errors and 95 % intervals were obtained.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "snake_case", tag = "method", deny_unknown_fields)]
pub enum IntervalMethod {
    /// s²(JᵀJ)⁻¹ of this problem's own residuals, Student t. For a soil test every reading
    /// counts as an independent point, so the interval is the curve fit's precision alone:
    /// the error from one test to the next (each test sees a slightly different soil) is not
    /// in it.
    #[default]
    CurveFit,
    /// The curve fit's covariance plus the soil tests' covariance propagated through the fit
    /// (the wheel-run problems, with the soil held at its soil-test values).
    CurveFitWithSoil,
    /// The soil test is the unit of error (Bekker's two-stage procedure): each test is fitted
    /// alone (a plate test gives n and k = kc/b + kphi, a shear test its strength c + σ·tan φ
    /// and K), and the covariance of the state's values comes from the spread of the tests'
    /// values around the line k(1/b), resp. strength(σ), and around their mean (n, K). The
    /// values are the pooled fit's. Student t with `dof` degrees of freedom for the line's
    /// two coefficients (kc, kphi; c, φ) and `dof + 1` for the mean (n; K).
    BetweenTests {
        /// Tests of the state.
        tests: usize,
        /// Degrees of freedom of the line's coefficients: tests − 2 (tests − 1 when one of
        /// them sits on its bound).
        dof: usize,
    },
}

impl IntervalMethod {
    /// The method in words, for printed output.
    pub fn describe(&self) -> String {
        match self {
            IntervalMethod::CurveFit => "this problem's residuals alone".to_string(),
            IntervalMethod::CurveFitWithSoil => {
                "curve fit plus the soil tests' covariance propagated".to_string()
            }
            IntervalMethod::BetweenTests { tests, dof } => {
                format!("between {tests} tests (two-stage, t with {dof} degrees of freedom)")
            }
        }
    }
}

/// Fit statistics of one problem (lmfit's report).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct StatsRecord {
    /// Residuals (data points).
    pub points: usize,
    /// Free parameters (off their bounds).
    pub parameters: usize,
    /// √(Σ r²).
    pub residual_norm: f64,
    /// Σ r² / (points − parameters); null without degrees of freedom.
    pub reduced_chi2: Option<f64>,
    pub aic: Option<f64>,
    pub aicc: Option<f64>,
    pub bic: Option<f64>,
    /// 1 − Σ r² / Σ (y − ȳ)².
    pub r2: Option<f64>,
    /// How the solver ended.
    pub status: SolverStatus,
    /// Iterations (Levenberg-Marquardt steps or interior-point iterations).
    pub iterations: u32,
}

/// One fitted coefficient.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct EstimateRecord {
    /// Parameter name (`kc`, `a0`, `slip_sinkage.n1`, `level.natural`, `slip[1]`, ...).
    pub name: String,
    pub value: f64,
    /// Standard error from the Jacobian at the solution.
    pub std_err: Option<f64>,
    /// 95 % interval from the Jacobian (Student t).
    pub ci95: Option<[f64; 2]>,
    /// 95 % percentile interval from the bootstrap over test conditions.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub bootstrap_ci95: Option<[f64; 2]>,
    /// The value sits on a bound of the fit.
    pub at_bound: bool,
    /// The design determines the value (not in a near-null direction of JᵀJ).
    pub identifiable: bool,
    /// Lower bound used by the fit (absent: none).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub lower: Option<f64>,
    /// Upper bound used by the fit (absent: none).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub upper: Option<f64>,
    /// The given value (`[soil_parameters]`) beside a fitted soil parameter.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub given: Option<f64>,
    /// A one-sided `ci95`: the value sits on a bound or on an active linear constraint, and the
    /// interval runs from it to one side only (absent: two-sided, value ± t·se).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub one_sided: Option<OneSided>,
}

/// Why and how a 95 % interval is not symmetric. A value pinned by a bound has no symmetric
/// interval: the estimate cannot move past the bound, so its sampling distribution is piled on
/// it; the open side is value ± t₀.₉₅·se (the one-sided 95 % quantile of Student's t), se from
/// the Jacobian with the bound released. A value on an active linear constraint can still move
/// along it: the side toward the constraint is shortened to its spread along the constraint
/// surface (see `soilbin_fit::stats::constrain_intervals`).
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum OneSided {
    /// At its lower bound: [bound, value + t₀.₉₅·se].
    AtLowerBound,
    /// At its upper bound: [value − t₀.₉₅·se, bound].
    AtUpperBound,
    /// On an active linear constraint (named) that an increase moves toward: the upper end is
    /// value + t₀.₉₅·(sd along the constraint surface), the lower end two-sided.
    BlockedAbove(String),
    /// On an active linear constraint that a decrease moves toward: the lower end shortened.
    BlockedBelow(String),
}

impl OneSided {
    /// In words, for printed tables.
    pub fn describe(&self) -> String {
        match self {
            OneSided::AtLowerBound => "one-sided: at its lower bound".into(),
            OneSided::AtUpperBound => "one-sided: at its upper bound".into(),
            OneSided::BlockedAbove(c) => format!("upper end shortened: on {c}"),
            OneSided::BlockedBelow(c) => format!("lower end shortened: on {c}"),
        }
    }
}

/// One row of the error table: a wheel in a soil state, one quantity. `classical` is the
/// Wong-Reece model with the soil-test parameters and the calibrated a0, a1; `model` adds the
/// fitted effects (the model of this file); `corrected` is this file's model times its
/// correction factors.
///
/// Relative error = |predicted − measured| / |measured|; for drawbar pull and rolling
/// resistance, where |measured| is below 5 % of the load (near zero, e.g. drawbar pull near
/// the self-propelled point), the error is relative to the load instead (counted in
/// `relative_to_load`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct ErrorRow {
    /// Wheel id.
    pub wheel: String,
    pub soil_state: SoilState,
    /// `sinkage`, `rolling_resistance`, `drawbar`, `torque`.
    pub quantity: Quantity,
    /// Runs compared.
    pub runs: usize,
    /// Runs whose error is relative to the load.
    pub relative_to_load: usize,
    /// Mean relative error of the classical model (fraction).
    pub classical_mean: f64,
    /// Worst relative error of the classical model (fraction).
    pub classical_worst: f64,
    /// Mean relative error of the fitted model (calibration and effects; absent when no
    /// effect was fitted, then it is the classical model).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub model_mean: Option<f64>,
    /// Worst relative error of the fitted model.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub model_worst: Option<f64>,
    /// Mean relative error of the corrected model (absent without corrections).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub corrected_mean: Option<f64>,
    /// Worst relative error of the corrected model.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub corrected_worst: Option<f64>,
}

/// Monte Carlo sensitivity of one predicted quantity to the soil-test error of one state.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct SensitivityRecord {
    pub soil_state: SoilState,
    /// `sinkage` or `rolling_resistance`.
    pub quantity: Quantity,
    /// Monte Carlo draws of (kc, kphi, n) from their fitted covariance.
    pub samples: usize,
    /// Operating points of the data the predictions were made at.
    pub points: usize,
    /// Mean over the points of the 90 % quantile of |relative change| (fraction).
    pub rel_error_90: f64,
    /// Largest over the points of that quantile.
    pub worst_rel_error_90: f64,
    /// One-at-a-time share of the variance per parameter (`kc`, `kphi`, `n`; sums to 1).
    pub shares: BTreeMap<String, f64>,
    /// The parameter with the largest share.
    pub dominant: String,
    /// What the draws' covariance is: the plate fit's (and by which method), or the error the
    /// laboratory stated (`soilbin fit --soil-test-error FILE`), parameter by parameter.
    #[serde(default)]
    pub error_source: String,
}

/// The laboratory's own statement of its soil-test measurement error, read by `soilbin fit
/// --soil-test-error FILE` (schemas/soil-test-error.schema.json): e.g. n within ± 0.05 and
/// kphi within ± 16 % at 90 % confidence. The sensitivity to soil-test error draws the stated
/// parameters from it (independently, normal, sd = half-width / z of the level) instead of
/// from the plate fit's covariance.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct SoilTestError {
    /// Confidence level of the stated half-widths, in (0, 1), e.g. 0.9.
    pub level: f64,
    /// One entry per parameter (and soil state).
    pub errors: Vec<StatedError>,
}

/// One stated error: a half-width, relative to the value or in the parameter's unit.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct StatedError {
    /// `kc` (N/m^(n+1)), `kphi` (N/m^(n+2)) or `n`; `kc_prime`, `kphi_prime` (dimensionless)
    /// for a soil fitted in Reece's form.
    pub parameter: String,
    /// The soil state it applies to (absent: every state).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub soil_state: Option<SoilState>,
    /// Half-width relative to the value (0.16 for ± 16 %); exactly one of `relative` and
    /// `absolute`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub relative: Option<f64>,
    /// Half-width in the parameter's unit.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub absolute: Option<f64>,
}

/// The stated parameters of the sensitivity's soil-test error.
pub const STATED_PARAMETERS: [&str; 5] = ["kc", "kphi", "n", "kc_prime", "kphi_prime"];

impl SoilTestError {
    /// Check the statement: a level in (0, 1), known parameters, exactly one positive finite
    /// half-width each, no parameter stated twice for a state. `Err` names the entry
    /// (`errors[2].relative`) and what was expected.
    pub fn check(&self) -> Result<(), String> {
        if !(self.level > 0.0 && self.level < 1.0) {
            return Err(format!(
                "level = {}: expected a confidence level between 0 and 1 (e.g. 0.9)",
                self.level
            ));
        }
        for (i, e) in self.errors.iter().enumerate() {
            if !STATED_PARAMETERS.contains(&e.parameter.as_str()) {
                return Err(format!(
                    "errors[{i}].parameter = {:?}: expected one of kc, kphi, n (Bekker's form) or kc_prime, kphi_prime (Reece's)",
                    e.parameter
                ));
            }
            if let Some(r) = e.relative.filter(|r| *r >= 1.0) {
                return Err(format!(
                    "errors[{i}].relative = {r}: expected a fraction below 1 (0.16 for ± 16 %)"
                ));
            }
            match (e.relative, e.absolute) {
                (Some(v), None) | (None, Some(v)) if v.is_finite() && v > 0.0 => {}
                (Some(_), Some(_)) | (None, None) => {
                    return Err(format!(
                        "errors[{i}] ({}): expected exactly one of `relative` and `absolute`",
                        e.parameter
                    ));
                }
                (r, a) => {
                    let (key, v) = if let Some(v) = r {
                        ("relative", v)
                    } else {
                        ("absolute", a.unwrap_or(f64::NAN))
                    };
                    return Err(format!(
                        "errors[{i}].{key} = {v}: expected a half-width above 0"
                    ));
                }
            }
            if self.errors[..i].iter().any(|o| {
                o.parameter == e.parameter
                    && (o.soil_state.is_none()
                        || e.soil_state.is_none()
                        || o.soil_state == e.soil_state)
            }) {
                return Err(format!(
                    "errors[{i}]: {} is stated twice for the same soil state",
                    e.parameter
                ));
            }
        }
        Ok(())
    }

    /// The stated half-width of `parameter` at `value` in `state` (at [`SoilTestError::level`]),
    /// if stated.
    pub fn half_width(&self, state: SoilState, parameter: &str, value: f64) -> Option<f64> {
        self.errors
            .iter()
            .find(|e| e.parameter == parameter && e.soil_state.is_none_or(|s| s == state))
            .and_then(|e| match (e.relative, e.absolute) {
                (Some(r), _) => Some(r * value.abs()),
                (None, Some(a)) => Some(a),
                _ => None,
            })
    }
}

#[cfg(test)]
mod range_tests {
    use super::*;

    #[test]
    fn a_range_spans_its_points_per_state_and_names_what_lies_outside() {
        let r = RangeRecord::of([
            (SoilState::Loose, 30.0, 0.1, 0.01),
            (SoilState::Natural, 60.0, 0.2, 0.02),
            (SoilState::Loose, 90.0, 0.5, 0.03),
            (SoilState::Loose, f64::NAN, 0.9, 0.03),
        ]);
        assert_eq!(r.len(), 2);
        assert_eq!(r[0].soil_state, SoilState::Natural, "in state order");
        let loose = &r[1];
        assert_eq!(loose.soil_state, SoilState::Loose);
        assert_eq!(loose.runs, 2, "the NaN load is left out");
        assert_eq!(loose.load_N, [30.0, 90.0]);
        assert_eq!(loose.slip, [0.1, 0.5]);
        assert_eq!(loose.speed_m_s, [0.01, 0.03]);
        // Inside, and within the margins (slip 0.04 = a tenth of 0.4 below 0.1; load 6 N).
        assert!(loose.outside(60.0, 0.3, 0.02).is_empty());
        assert!(loose.outside(24.5, 0.061, 0.0315).is_empty());
        // Just beyond each margin.
        let names =
            |v: Vec<(&'static str, f64, [f64; 2])>| v.into_iter().map(|o| o.0).collect::<Vec<_>>();
        assert_eq!(names(loose.outside(23.5, 0.3, 0.02)), ["load_N"]);
        assert_eq!(names(loose.outside(60.0, 0.55, 0.02)), ["slip"]);
        assert_eq!(names(loose.outside(60.0, 0.3, 0.032)), ["speed_m_s"]);
        assert_eq!(
            loose.outside(100.0, 0.0, 0.05),
            [
                ("load_N", 100.0, [30.0, 90.0]),
                ("slip", 0.0, [0.1, 0.5]),
                ("speed_m_s", 0.05, [0.01, 0.03])
            ]
        );
    }
}
