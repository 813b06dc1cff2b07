//! What a report is made of: plain data, filled in by the caller (the CLI fills it from ingest,
//! fit, model and discover). Nothing here computes physics; the report only draws and tabulates.
//!
//! Units are SI and carried in the field names (`sinkage_m`, `drawbar_n`, `torque_nm`, ...).

use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

/// Everything a report shows. Optional sections that are empty are left out of the documents,
/// and the documents say so (e.g. "no discovery given").
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize, JsonSchema)]
pub struct ReportInput {
    /// Document title, e.g. "soilbin report: 2011-05-natural, 2011-06-loose".
    pub title: String,
    /// Free lines shown under the title (what was fitted, what is missing and why).
    pub notes: Vec<String>,
    /// soilbin version that made the report.
    pub soilbin_version: String,
    /// What "classical" means in every table and caption of this report.
    pub classical: ClassicalInfo,
    /// The wheels, in the order their colours are assigned.
    pub wheels: Vec<WheelRow>,
    /// Provenance of every batch the runs came from.
    pub batches: Vec<BatchProvenance>,
    /// One row per run: measured values and the two predictions.
    pub runs: Vec<RunRow>,
    /// Mean and worst relative error per wheel × soil state × quantity (computed by the caller
    /// with the fit's one error-table rule).
    pub error_table: Vec<ErrorRow>,
    /// Tractive efficiency per wheel × soil state: mean and worst absolute error (computed by
    /// the caller with the fit's one rule, `soilbin_fit::tables::efficiency_table`).
    #[serde(default)]
    pub efficiency_table: Vec<EfficiencyError>,
    /// Predicted quantities against slip, per wheel × soil state × load.
    pub curves: Vec<SlipCurve>,
    /// What the prediction bands around the corrected curves against slip are, or why the
    /// curves have none.
    pub slip_band: BandInfo,
    /// The stress-distribution study under a smooth cylindrical wheel.
    pub stress: Option<StressStudy>,
    /// The θv analysis: θv against the contact, the drawbar pull split at θv, the slip of the
    /// smallest contact margin θ1 − θv.
    #[serde(default)]
    pub theta_v: Option<ThetaVStudy>,
    /// The fitted model's curves at the gravity the runs were taken at and at another
    /// (`soilbin report --gravity`), side by side per wheel.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub gravity: Option<GravityStudy>,
    /// Sensitivities of sinkage and rolling resistance to soil parameters.
    pub sensitivity: Vec<SensitivityRow>,
    /// Operating point the sensitivities were computed at, in words.
    pub sensitivity_point: String,
    /// A lugged run's time series with its steady window.
    pub time_series: Option<TimeSeries>,
    /// The fitted coefficients with their intervals.
    pub coefficients: Vec<CoefficientRow>,
    /// Statistics of each fit (one per wheel, or one global), if a fit was made.
    pub fits: Vec<FitSummary>,
    /// The discrepancy-discovery steps, if a discovery was given.
    pub discovery: Option<Discovery>,
}

/// The classical model of the report: the Wong-Reece stress distribution with a0, a1
/// calibrated on the runs, the soil of each state, no effects.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize, JsonSchema)]
pub struct ClassicalInfo {
    pub a0: f64,
    pub a1: f64,
    /// Runs a0 and a1 were calibrated on.
    pub runs: usize,
    /// In words, with the soil of each state.
    pub description: String,
}

impl ClassicalInfo {
    /// "classical (a0 = 0.4123, a1 = 0.1532 calibrated on 60 runs)".
    pub fn short(&self) -> String {
        format!(
            "classical (a0 = {:.4}, a1 = {:.4} calibrated on {} runs)",
            self.a0, self.a1, self.runs
        )
    }
}

/// Relative errors of one quantity at one wheel × soil state: mean and worst
/// |predicted − measured| / |measured| over the runs (relative to the load for forces near zero),
/// for the classical, the fitted and the corrected model.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize, JsonSchema)]
pub struct ErrorRow {
    pub wheel: String,
    pub soil_state: String,
    /// "sinkage", "drawbar pull", "torque" or "rolling resistance".
    pub quantity: String,
    /// Runs with a measured value.
    pub runs: usize,
    /// Runs whose error is relative to the load.
    pub relative_to_load: usize,
    /// Mean relative error of the classical model (fraction, 0.1 = 10 %).
    pub classical_mean: Option<f64>,
    pub classical_worst: Option<f64>,
    /// The fitted model (effects, no correction factors); None when no effect was fitted.
    pub model_mean: Option<f64>,
    pub model_worst: Option<f64>,
    /// The fitted model times its correction factors; None without corrections.
    pub corrected_mean: Option<f64>,
    pub corrected_worst: Option<f64>,
    /// Runs (of `runs`) whose classical prediction converged.
    #[serde(default)]
    pub classical_solved: usize,
    /// Runs whose fitted-model prediction converged; None when the column does not apply (no
    /// effect fitted). Some(0) with no mean: every prediction failed, and the table says so.
    #[serde(default)]
    pub model_solved: Option<usize>,
    /// Runs whose corrected prediction exists; None without corrections.
    #[serde(default)]
    pub corrected_solved: Option<usize>,
}

/// Absolute errors of tractive efficiency η = DP·r(1 − s)/T at one wheel × soil state: mean
/// and worst |η_predicted − η_measured| (fractions; ×100 for efficiency points) over the runs
/// with a measured drawbar pull and a positive measured torque.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize, JsonSchema)]
pub struct EfficiencyError {
    pub wheel: String,
    pub soil_state: String,
    pub runs: usize,
    pub classical_mean: Option<f64>,
    pub classical_worst: Option<f64>,
    pub model_mean: Option<f64>,
    pub model_worst: Option<f64>,
    pub corrected_mean: Option<f64>,
    pub corrected_worst: Option<f64>,
}

/// How a fit's solver ended (the fit record's statuses).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum FitStatus {
    #[default]
    Converged,
    IterationLimit,
    StepFailed,
    Solved,
    AlmostSolved,
    PrimalInfeasible,
    DualInfeasible,
    MaxIterations,
    NumericalError,
}

impl FitStatus {
    /// As written in files.
    pub fn as_str(self) -> &'static str {
        match self {
            FitStatus::Converged => "converged",
            FitStatus::IterationLimit => "iteration_limit",
            FitStatus::StepFailed => "step_failed",
            FitStatus::Solved => "solved",
            FitStatus::AlmostSolved => "almost_solved",
            FitStatus::PrimalInfeasible => "primal_infeasible",
            FitStatus::DualInfeasible => "dual_infeasible",
            FitStatus::MaxIterations => "max_iterations",
            FitStatus::NumericalError => "numerical_error",
        }
    }
}

/// A test wheel.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize, JsonSchema)]
pub struct WheelRow {
    /// Wheel id as in the batch files, e.g. "SC".
    pub id: String,
    /// "cylinder" or "drum".
    pub shape: String,
    pub radius_m: f64,
    pub width_m: f64,
    /// Number of lugs (0 for a smooth wheel).
    pub lug_count: u32,
    pub lug_height_m: f64,
    /// A drum's radius at the edge of its tread (None for a cylinder).
    #[serde(default)]
    pub edge_radius_m: Option<f64>,
}

/// Where a batch's numbers came from.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize, JsonSchema)]
pub struct BatchProvenance {
    pub name: String,
    /// Folder the batch was ingested from.
    pub source_dir: String,
    /// Soil description from batch.toml.
    pub soil: String,
    pub files: Vec<FileRow>,
    pub trials: u64,
    /// Rows with an empty cell, left out (summed over the runs).
    pub dropped_rows: u64,
    /// Isolated spikes removed by the filter (summed over the runs).
    pub spikes_removed: u64,
}

/// One raw file of a batch.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize, JsonSchema)]
pub struct FileRow {
    pub path: String,
    pub size_bytes: u64,
    /// SHA-256 of the file, 64 hex digits (shown whole).
    pub sha256: String,
    /// Runs read from the file; None for a file that holds no runs (batch.toml, plate and
    /// shear tests).
    #[serde(default)]
    pub runs: Option<u64>,
    /// Rows with an empty cell, left out, summed over the file's runs.
    #[serde(default)]
    pub dropped_rows: Option<u64>,
    /// Spikes removed by the filter, summed over the file's runs.
    #[serde(default)]
    pub spikes_removed: Option<u64>,
}

/// The quantities of one run (measured, or predicted). None where not available.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize, JsonSchema)]
pub struct Quantities {
    pub sinkage_m: Option<f64>,
    pub drawbar_n: Option<f64>,
    pub torque_nm: Option<f64>,
    pub rolling_resistance_n: Option<f64>,
    /// Tractive efficiency DP·r(1 − s)/T, dimensionless.
    pub efficiency: Option<f64>,
}

/// One run.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize, JsonSchema)]
pub struct RunRow {
    pub trial_id: String,
    pub batch: String,
    /// Replicates share it (same wheel, state, load, commanded slip and speed).
    pub condition: String,
    pub wheel: String,
    /// "natural" or "loose".
    pub soil_state: String,
    pub load_n: f64,
    /// Measured slip.
    pub slip: f64,
    pub speed_m_s: f64,
    pub measured: Quantities,
    /// Standard deviations over the steady window (efficiency and RR not given).
    pub measured_std: Quantities,
    /// Classical model (see [`ReportInput::classical`]).
    pub classical: Option<Quantities>,
    /// Fitted model with its corrections.
    pub corrected: Option<Quantities>,
}

/// Which model a curve or prediction comes from.
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Serialize, Deserialize, JsonSchema,
)]
#[serde(rename_all = "snake_case")]
pub enum ModelKind {
    Classical,
    Corrected,
}

/// Predicted quantities along slip at one wheel × soil state × load (× speed).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct SlipCurve {
    pub wheel: String,
    pub soil_state: String,
    pub load_n: f64,
    pub speed_m_s: f64,
    pub model: ModelKind,
    pub slip: Vec<f64>,
    /// Same length as `slip`; None where the solve did not converge.
    pub values: Vec<Quantities>,
    /// The prediction band around `values` (see [`ReportInput::slip_band`]); None for the
    /// classical curves and without the fit's intervals.
    pub band: Option<SlipBand>,
}

/// The lower and upper bounds of a curve's prediction band, computed by the caller.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize, JsonSchema)]
pub struct SlipBand {
    /// Same length as the curve's `slip`; a quantity None where it has no interval there
    /// (the solve did not converge, no scatter was measured for it); efficiency always None.
    pub lo: Vec<Quantities>,
    pub hi: Vec<Quantities>,
}

/// What the slip curves' prediction bands are.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize, JsonSchema)]
pub struct BandInfo {
    /// The bands' level (0.95 for 95 %); None: no curve has a band.
    pub level: Option<f64>,
    /// With bands, the covariance their parameter part comes from, in words (e.g. "the
    /// `effects` problem's covariance (...)"); without, why there are none.
    pub basis: String,
}

/// σ(θ) and τ(θ) along the contact of one solve.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize, JsonSchema)]
pub struct StressProfile {
    /// Legend label, e.g. "n = 0.8".
    pub label: String,
    /// θ from the bottom dead centre toward the front, rad, increasing.
    pub theta_rad: Vec<f64>,
    pub sigma_pa: Vec<f64>,
    pub tau_pa: Vec<f64>,
    /// Angle of the maximum normal stress, rad.
    pub theta_m_rad: f64,
    /// θv = acos(1 − s): the rim point whose absolute velocity points straight down, rad.
    pub theta_v_rad: f64,
    /// Whether θv lies inside the contact [θ2, θ1].
    pub theta_v_in_contact: bool,
    /// Entry and exit angles, rad.
    pub theta_1_rad: f64,
    pub theta_2_rad: f64,
}

/// How the stress distribution changes with one parameter.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize, JsonSchema)]
pub struct StressVariation {
    /// Parameter symbol with unit, e.g. "kphi (kPa/m^n)".
    pub parameter: String,
    pub profiles: Vec<StressProfile>,
}

/// The stress-distribution study.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize, JsonSchema)]
pub struct StressStudy {
    /// The base case, in words (wheel, soil, load, slip).
    pub description: String,
    pub base: StressProfile,
    pub variations: Vec<StressVariation>,
}

/// The θv analysis, computed by the caller with the model crate's one solver: θv = acos(1 − s),
/// the rim point whose absolute velocity points straight down, against the entry angle θ1 and
/// the exit angle θ2; the drawbar pull split into the part from the contact above θv
/// (bulldozing resistance, with the bulldozing wedge ahead of the rim where the model has one)
/// and below it (additional traction); the slip at which the contact margin θ1 − θv is
/// smallest per wheel × soil state × load × speed.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize, JsonSchema)]
pub struct ThetaVStudy {
    /// The model the numbers come from, in words.
    pub model: String,
    /// How the smallest margin was found, in words.
    pub method: String,
    /// One row per run with a measured sinkage, at that sinkage.
    pub runs: Vec<ThetaVRun>,
    /// Model curves against slip, per wheel × soil state × nominal load (at the median speed
    /// of its runs, over the measured slip range: the curves against slip' rule).
    pub curves: Vec<ThetaVCurve>,
    /// The smallest margin per wheel × soil state × nominal load × nominal speed.
    pub minima: Vec<MarginMinimumRow>,
}

/// One run at its measured sinkage, load and slip: θ1 = acos(1 − z/r) of the measured sinkage
/// (the centre plane's radius for a drum, as the solver takes it), and the model's drawbar
/// pull at that sinkage split at θv.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize, JsonSchema)]
pub struct ThetaVRun {
    pub trial_id: String,
    pub wheel: String,
    pub soil_state: String,
    pub load_n: f64,
    pub speed_m_s: f64,
    /// Measured slip.
    pub slip: f64,
    /// Measured sinkage, m.
    pub sinkage_m: f64,
    pub theta_v_rad: f64,
    pub entry_angle_rad: f64,
    pub exit_angle_rad: f64,
    /// Whether θv lies inside the contact [θ2, θ1].
    pub theta_v_in_contact: bool,
    /// The model's drawbar pull at the measured sinkage from the contact above θv (with the
    /// bulldozing wedge), N.
    pub drawbar_above_n: f64,
    /// ... and from below θv, N.
    pub drawbar_below_n: f64,
}

/// θv, θ1, θ2 and the drawbar pull split along one model curve; each Vec as long as `slip`,
/// None where the solve did not converge.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize, JsonSchema)]
pub struct ThetaVCurve {
    pub wheel: String,
    pub soil_state: String,
    pub load_n: f64,
    pub speed_m_s: f64,
    pub slip: Vec<f64>,
    pub theta_v_rad: Vec<f64>,
    pub entry_angle_rad: Vec<Option<f64>>,
    pub exit_angle_rad: Vec<Option<f64>>,
    pub drawbar_above_n: Vec<Option<f64>>,
    pub drawbar_below_n: Vec<Option<f64>>,
    /// Above plus below: the model's drawbar pull, N.
    pub drawbar_n: Vec<Option<f64>>,
}

/// The slip of the smallest contact margin θ1 − θv along the model curve of one wheel × soil
/// state × nominal load × nominal speed, searched over the measured slip range of the wheel ×
/// soil state.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize, JsonSchema)]
pub struct MarginMinimumRow {
    pub wheel: String,
    pub soil_state: String,
    /// Nominal load (median of the level's runs), N.
    pub load_n: f64,
    /// Nominal speed (median of the level's runs), m/s.
    pub speed_m_s: f64,
    /// Runs of this wheel, state, load and speed.
    pub runs: usize,
    /// The slip range searched.
    pub slip_lo: f64,
    pub slip_hi: f64,
    /// Slip at the smallest margin; None when no slip of the range solved.
    pub slip: Option<f64>,
    /// The smallest margin θ1 − θv, rad (negative: θv beyond the entry angle).
    pub margin_rad: Option<f64>,
    pub theta_v_rad: Option<f64>,
    pub entry_angle_rad: Option<f64>,
    /// The smallest margin is at an end of the range: the margin still falls toward it, and
    /// the curve's minimum may lie beyond the measured slips.
    pub at_range_end: bool,
    /// The slip at which θv leaves the contact over the entry angle (the margin crosses zero);
    /// None when θv stays on one side of θ1 over the range.
    pub exit_slip: Option<f64>,
}

/// Elasticities ∂ln y/∂ln p of sinkage and rolling resistance to one parameter.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize, JsonSchema)]
pub struct SensitivityRow {
    pub parameter: String,
    pub sinkage_elasticity: f64,
    pub rolling_resistance_elasticity: f64,
}

/// A run's samples.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize, JsonSchema)]
pub struct TimeSeries {
    pub trial_id: String,
    pub wheel: String,
    pub lug_count: u32,
    pub time_s: Vec<f64>,
    pub sinkage_m: Vec<f64>,
    pub torque_nm: Vec<f64>,
    pub drawbar_n: Vec<f64>,
    pub steady_start_s: Option<f64>,
    pub steady_end_s: Option<f64>,
}

/// A fitted coefficient.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize, JsonSchema)]
pub struct CoefficientRow {
    /// Wheel (or group) the fit belongs to; empty for a global fit.
    pub group: String,
    pub name: String,
    pub value: f64,
    pub std_err: Option<f64>,
    pub ci95: Option<(f64, f64)>,
    pub at_bound: bool,
    pub identifiable: bool,
    /// Set when `ci95` is one-sided or has a shortened end.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub one_sided: Option<OneSided>,
}

/// Why a 95 % interval is not symmetric (the fit record's `one_sided`).
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum OneSided {
    /// At its lower bound: the interval runs from the bound up.
    AtLowerBound,
    /// At its upper bound: the interval runs from the bound down.
    AtUpperBound,
    /// On an active linear constraint (named) that an increase moves toward: the upper end
    /// is shortened to the spread along the constraint.
    BlockedAbove(String),
    /// On an active linear constraint that a decrease moves toward: the lower end shortened.
    BlockedBelow(String),
}

impl OneSided {
    /// The footnote mark of the coefficient table.
    pub fn mark(&self) -> &'static str {
        match self {
            OneSided::AtLowerBound => "†",
            OneSided::AtUpperBound => "‡",
            OneSided::BlockedAbove(_) => "§",
            OneSided::BlockedBelow(_) => "¶",
        }
    }
    /// What the mark means, for the line under the table.
    pub fn meaning(&self) -> &'static str {
        match self {
            OneSided::AtLowerBound => {
                "one-sided: the value is at its lower bound, the interval runs from the bound up \
                 (value + t₀.₉₅·se)"
            }
            OneSided::AtUpperBound => {
                "one-sided: the value is at its upper bound, the interval runs from the bound down \
                 (value − t₀.₉₅·se)"
            }
            OneSided::BlockedAbove(_) => {
                "upper end shortened: the value sits on an active linear constraint (named in the \
                 Note column) that an increase moves toward; that end is its spread along the \
                 constraint"
            }
            OneSided::BlockedBelow(_) => {
                "lower end shortened: the value sits on an active linear constraint (named in the \
                 Note column) that a decrease moves toward; that end is its spread along the \
                 constraint"
            }
        }
    }
}

/// Statistics of a fit.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize, JsonSchema)]
pub struct FitSummary {
    pub group: String,
    pub points: usize,
    pub parameters: usize,
    pub reduced_chi2: f64,
    pub aicc: f64,
    pub bic: f64,
    pub r2: f64,
    pub status: FitStatus,
}

/// The discovery steps.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize, JsonSchema)]
pub struct Discovery {
    pub steps: Vec<DiscoveryStep>,
    pub residuals: Vec<EffectResiduals>,
}

/// One discovery step: the model after adding an effect and the gap that remains.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize, JsonSchema)]
pub struct DiscoveryStep {
    /// Label, e.g. "classical" or "+ slip_sinkage".
    pub label: String,
    /// Normalized gap to the data (e.g. RMS of scaled residuals), dimensionless.
    pub gap: f64,
    /// Whether the step was accepted.
    pub accepted: bool,
}

/// The residuals that named an effect: before and after adding it, against its covariate.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize, JsonSchema)]
pub struct EffectResiduals {
    pub effect: String,
    /// Covariate with unit, e.g. "slip (-)".
    pub covariate: String,
    /// Quantity with unit, e.g. "sinkage residual (mm)".
    pub quantity: String,
    pub x: Vec<f64>,
    pub before: Vec<f64>,
    pub after: Vec<f64>,
}

/// Predictions at the gravity the runs were taken at and at another, computed by the caller.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct GravityStudy {
    /// The gravity the runs and soil tests were taken at, m/s².
    pub measured_m_s2: f64,
    /// The gravity asked for, m/s².
    pub target_m_s2: f64,
    /// What the prediction at `target_m_s2` rests on, in words (the soil's form and the
    /// conversion, as `soilbin predict --gravity` says it).
    pub basis: String,
    /// Which model the curves are, in words.
    pub model: String,
    /// Per wheel × soil state × nominal load.
    pub curves: Vec<GravityCurve>,
}

/// One wheel × soil state × nominal load at both gravities: the same mass, so the load at
/// `target_m_s2` is `load_N` · target / measured.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct GravityCurve {
    pub wheel: String,
    pub soil_state: String,
    /// The nominal load at the measured gravity, N.
    #[serde(rename = "load_N")]
    pub load_n: f64,
    /// The same mass's load at the target gravity, N.
    #[serde(rename = "load_at_target_N")]
    pub load_at_target_n: f64,
    pub speed_m_s: f64,
    pub slip: Vec<f64>,
    /// At the measured gravity (same length as `slip`; a quantity None where the solve failed).
    pub measured: Vec<Quantities>,
    /// At the target gravity.
    pub target: Vec<Quantities>,
}
