//! soilbin-discover: where the classical model and the measurements disagree, which physical
//! effect is missing, and how much adding it closes the gap on runs the fit never saw.
//!
//! The workflow ([`discover`]), on plain data (the fit crate's [`RunData`]):
//! 1. **Baseline**: the classical model (no effects) with the soil parameters given per state,
//!    a0 and a1 calibrated by [`soilbin_fit::fit_wheel`].
//! 2. **Where**: residuals of every measured quantity (sinkage, drawbar pull, torque), each
//!    divided by the RMS of the measured quantity, tested against every covariate
//!    ([`structure`]): plain-words statements with numbers. A quantity no run measures is left
//!    out of residuals, scales, cross-validation and statements.
//! 3. **Candidates**: the model crate's effects ([`EffectId::ALL`]), each a candidate only when
//!    the design varies the covariate it acts through (the effect's own rule,
//!    [`EffectId::identifiable`]) and a run measures a quantity it acts on; beside them the
//!    nuisance candidate `soil` ([`Candidate::Soil`]): per soil state n and kphi refitted from
//!    the wheel runs, held to the soil tests' estimate (or the given values) by a prior. It
//!    stands for parameter error, the largest misfit of many real batches, and is reported as
//!    what the wheel runs imply, never as a physical effect.
//!    Beside them, once an effect is named and two or more soil states each identify it on their
//!    own runs, the candidate "its coefficients differ between soil states"
//!    ([`Candidate::Split`]): the same effect with every coefficient fitted per state, judged
//!    by the same held-out tests against the model with one coefficient for all states.
//! 4. **Select**: forward selection; every candidate not yet in the model is refitted (a0, a1,
//!    the model's coefficients and the candidate's free) and scored on held-out test conditions
//!    (leave-one-condition-out when the conditions are few, grouped K-fold otherwise). The best
//!    candidate that passes every test of [`Thresholds`] is added; a physical effect is named
//!    only when it beats the nuisance, keeps its sign and interval in most folds and ends off its
//!    bounds; pairs whose sensitivities the design cannot separate are reported, not guessed.
//! 5. **Verdicts**: every candidate ends with an [`Outcome`] and a one-line reason (named,
//!    adopted, not supported, insufficient data with what would decide, confounded with whom,
//!    not identifiable, at a bound).
//! 6. **An honest gain**: the final held-out gap from an outer cross-validation loop in which
//!    the whole selection is redone without the held-out conditions ([`NestedOut`]), beside the
//!    inner figure that selected the effects; with two or more wheels, a leave-one-wheel-out
//!    gap ([`WheelOut`]).
//!
//! The gap: the root-mean-square, over held-out runs and over the measured quantities, of
//! (prediction − measurement)/scale, with scale the RMS of the measured quantity over all runs;
//! cross-validation is grouped by [`RunData::condition`] ([`cv`]).

mod cv;
mod nested;
mod result;
mod select;
pub mod stats;
pub mod structure;

pub use cv::{FAILED_PREDICTION_RESIDUAL, Gap, folds};
pub use result::*;
pub use soilbin_fit::{LmOptions, RunData, Scales, StateModels, WheelFit};
pub use structure::{Covariate, Quantity, RunResidual, Statement, StructureThresholds};

use soilbin_fit::FitError;
use soilbin_model::{EffectId, SoilState};

/// The thresholds of the selection and of the where-statements.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Thresholds {
    /// A candidate must lower the held-out combined gap by at least this fraction (5 %).
    ///
    /// Why: with the rig's run-to-run scatter (soil preparation, slip control) the best
    /// spurious candidate fitted on four fifths of the runs lowered the held-out gap by at most
    /// about 4 % on simulated batches without hidden effects (typically under 2 %); an effect
    /// worth naming removes structure, not noise. With the other two tests no candidate was
    /// named on 84 such batches (24 of them in the test suite).
    pub min_relative_drop: f64,
    /// ... and by at least this many standard errors of the drop of the squared gap, paired over
    /// held-out conditions (2: the one-standard-error rule, prefer the simpler model unless the
    /// richer one is better by more than the uncertainty of the comparison, made twice as strict
    /// because after the first effect the comparison is made at the noise floor, where a
    /// wheel-specific candidate such as `lug` fits one wheel's random offset: on simulated
    /// batches such spurious second steps reached 1.7 standard errors, true effects 3 or more).
    pub min_drop_in_se: f64,
    /// ... and the full-data fit must lower AICc by more than this (ΔAICc ≤ −10).
    ///
    /// Why AICc: the runs are few for the parameters (n/k < 40 on most catalogs), where AIC
    /// under-penalizes and AICc does not. Why 10: Burnham & Anderson's "essentially no support"
    /// for the model that is worse by more than 10; residuals of one run's three quantities are
    /// correlated (one soil preparation), so the nominal likelihood overstates the evidence and
    /// a weaker level (2 or 4) would pass noise.
    pub max_delta_aicc: f64,
    /// Two candidates are confounded when the cosine of the smallest principal angle between
    /// their scaled sensitivity columns, after projecting out the parameters already free,
    /// exceeds this (0.95: what distinguishes one from the other is under √(1 − 0.95²) ≈ 31 % of
    /// its signature, below what the run-to-run scatter of these designs lets a fit resolve).
    pub confounded_cos: f64,
    /// A named effect's coefficients keep the sign of the all-runs fit and stay inside its 95 %
    /// interval in at least this share of the cross-validation folds (0.8).
    ///
    /// Why: an effect whose coefficient flips or leaves its interval when a fifth of the
    /// conditions is held out is carried by a few conditions, not by the design; 0.8 tolerates one
    /// deviant fold in five (sampling alone moves a fold's estimate by about half a standard
    /// error).
    pub min_stable_share: f64,
    /// Where-statements: smallest |t| (3).
    pub structure_t: f64,
    /// Where-statements: smallest relative error, % (2).
    pub structure_min_error_pct: f64,
}

impl Default for Thresholds {
    fn default() -> Self {
        Thresholds {
            min_relative_drop: 0.05,
            min_drop_in_se: 2.0,
            max_delta_aicc: -10.0,
            confounded_cos: 0.95,
            min_stable_share: 0.8,
            structure_t: 3.0,
            structure_min_error_pct: 2.0,
        }
    }
}

impl Thresholds {
    /// Whether a candidate's numbers pass the three acceptance tests.
    pub fn pass(&self, relative_drop: f64, drop_in_se: f64, delta_aicc: f64) -> bool {
        relative_drop >= self.min_relative_drop
            && drop_in_se >= self.min_drop_in_se
            && delta_aicc <= self.max_delta_aicc
    }

    pub(crate) fn out(&self) -> ThresholdsOut {
        ThresholdsOut {
            min_relative_drop: self.min_relative_drop,
            min_drop_in_se: self.min_drop_in_se,
            max_delta_aicc: self.max_delta_aicc,
            confounded_cos: self.confounded_cos,
            min_stable_share: self.min_stable_share,
            structure_t: self.structure_t,
            structure_min_error_pct: self.structure_min_error_pct,
            why: vec![
                format!(
                    "min_relative_drop {}: on simulated batches without hidden effects the best spurious candidate lowered the held-out gap by at most about 4 % (typically under 2 %); with the other two tests nothing was named on 84 such batches",
                    self.min_relative_drop
                ),
                format!(
                    "min_drop_in_se {}: the one-standard-error rule made twice as strict (standard error of the drop paired over held-out test conditions): after the first effect the comparison is at the noise floor, where spurious wheel-specific steps reached 1.7 standard errors on simulated batches and true effects 3 or more",
                    self.min_drop_in_se
                ),
                format!(
                    "max_delta_aicc {}: AICc because runs are few for the parameters (n/k < 40); 10 is 'essentially no support' for the worse model (Burnham & Anderson), needed because one run's three residuals share a soil preparation",
                    self.max_delta_aicc
                ),
                format!(
                    "confounded_cos {}: the part of one candidate's signature the other cannot mimic is below 31 %, less than these designs resolve",
                    self.confounded_cos
                ),
                format!(
                    "min_stable_share {}: a named effect keeps its sign and stays inside its all-runs interval in at least this share of the folds; an effect carried by a few conditions flips when they are held out",
                    self.min_stable_share
                ),
                format!(
                    "structure_t {} and structure_min_error_pct {}: p of about 0.003 per test, family-wise below about 10 % over the 27 tests; errors under 2 % are not worth a statement",
                    self.structure_t, self.structure_min_error_pct
                ),
            ],
        }
    }
}

/// A candidate of the selection: a physical effect of the model crate, an effect already in
/// the model with its coefficients per soil state, or the soil nuisance.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Candidate {
    /// A physical effect.
    Effect(EffectId),
    /// "This effect's coefficients differ between soil states": the effect, once named, with
    /// every coefficient fitted per soil state instead of once for all. A candidate only where
    /// two or more soil states each identify the effect on their own runs.
    Split(EffectId),
    /// Parameter error: per soil state n, kphi and φ refitted from the wheel runs.
    Soil,
}

/// How a per-state candidate is written: `<effect id> per soil state`.
pub const PER_STATE: &str = " per soil state";

impl Candidate {
    /// The id as written in discovery.json (`soil` for the nuisance, `<effect> per soil state`
    /// for a split).
    pub fn as_str(self) -> std::borrow::Cow<'static, str> {
        match self {
            Candidate::Effect(id) => id.as_str().into(),
            Candidate::Split(id) => format!("{}{PER_STATE}", id.as_str()).into(),
            Candidate::Soil => "soil".into(),
        }
    }
}

impl std::fmt::Display for Candidate {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.as_str())
    }
}

/// Where a soil state's n and kphi come from, and how firmly the nuisance is held to them.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SoilPrior {
    pub state: SoilState,
    /// The soil tests' (or the given) n.
    pub n: f64,
    /// Prior standard deviation of n.
    pub n_sd: f64,
    /// The soil tests' (or the given) kphi.
    pub kphi: f64,
    /// Prior standard deviation of ln kphi.
    pub kphi_log_sd: f64,
    /// The shear tests' (or the given) friction angle, degrees.
    pub phi_deg: f64,
    /// Prior standard deviation of φ, degrees.
    pub phi_sd_deg: f64,
    /// Whether the values come from soil tests of this batch (else they are given values).
    pub from_tests: bool,
    /// The model parameter `kphi` stands for: `kphi` of a Bekker soil, `kphi_prime` (k′φ) of a
    /// Reece soil (the prior on its logarithm is the same: a factor is a factor).
    pub kphi_name: &'static str,
}

impl SoilPrior {
    /// Prior of given values (no soil tests): weak, n ± 0.2 and kphi within a factor of 2 (1 sd),
    /// held within n ± 0.4 and kphi × [1/4, 4] by bounds (published parameters are often off by
    /// that much).
    pub const GIVEN_N_SD: f64 = 0.2;
    /// See [`SoilPrior::GIVEN_N_SD`].
    pub const GIVEN_KPHI_LOG_SD: f64 = std::f64::consts::LN_2;
    /// Smallest prior sd of n from soil tests: the plate fit's standard error measures the
    /// curve fit, not the test-to-test scatter of a soil preparation (about 0.05 in n, 15 % in
    /// kphi on the rig's replicate plates), so the prior is never tighter than that.
    pub const TESTS_N_SD_FLOOR: f64 = 0.05;
    /// See [`SoilPrior::TESTS_N_SD_FLOOR`].
    pub const TESTS_KPHI_LOG_SD_FLOOR: f64 = 0.15;
    /// How far the nuisance may move n from the prior's value.
    pub const N_RANGE: f64 = 0.4;
    /// How far (as a factor) the nuisance may move kphi.
    pub const KPHI_FACTOR: f64 = 4.0;
    /// Prior sd of a given friction angle, degrees (published shear parameters of a simulant
    /// differ by a few degrees between preparations).
    pub const GIVEN_PHI_SD_DEG: f64 = 3.0;
    /// Smallest prior sd of φ from shear tests, degrees: the test-to-test scatter of a
    /// preparation (the curve fit's own error is smaller).
    pub const TESTS_PHI_SD_FLOOR_DEG: f64 = 1.5;
    /// How far the nuisance may move φ, degrees.
    pub const PHI_RANGE_DEG: f64 = 8.0;

    /// A prior on given values.
    pub fn given(state: SoilState, n: f64, kphi: f64, phi_deg: f64) -> SoilPrior {
        SoilPrior {
            state,
            n,
            n_sd: Self::GIVEN_N_SD,
            kphi,
            kphi_log_sd: Self::GIVEN_KPHI_LOG_SD,
            phi_deg,
            phi_sd_deg: Self::GIVEN_PHI_SD_DEG,
            from_tests: false,
            kphi_name: "kphi",
        }
    }

    /// A prior on soil-test estimates (value, standard error) of n, kphi and φ, the errors
    /// floored (see [`SoilPrior::TESTS_N_SD_FLOOR`]).
    pub fn tests(
        state: SoilState,
        n: (f64, f64),
        kphi: (f64, f64),
        phi_deg: (f64, f64),
    ) -> SoilPrior {
        let rel = if kphi.0 > 0.0 { kphi.1 / kphi.0 } else { 0.0 };
        SoilPrior {
            state,
            n: n.0,
            n_sd: n.1.max(Self::TESTS_N_SD_FLOOR),
            kphi: kphi.0,
            kphi_log_sd: rel.max(Self::TESTS_KPHI_LOG_SD_FLOOR),
            phi_deg: phi_deg.0,
            phi_sd_deg: phi_deg.1.max(Self::TESTS_PHI_SD_FLOOR_DEG),
            from_tests: true,
            kphi_name: "kphi",
        }
    }

    /// The prior on a Reece soil: `kphi` is k′φ (`kphi_prime`).
    pub fn in_reece_form(self) -> SoilPrior {
        SoilPrior {
            kphi_name: "kphi_prime",
            ..self
        }
    }

    /// A prior on the given values of a model's soil, in its form.
    pub fn given_soil(state: SoilState, soil: &soilbin_model::Soil) -> SoilPrior {
        match soil.reece_moduli() {
            Some((_, kphi_prime, _)) => {
                SoilPrior::given(state, soil.n(), kphi_prime, soil.phi_deg()).in_reece_form()
            }
            None => SoilPrior::given(state, soil.n(), soil.kphi(), soil.phi_deg()),
        }
    }
}

/// Settings of a discovery.
#[derive(Debug, Clone, PartialEq)]
pub struct Options {
    /// Folds of the grouped cross-validation when the conditions are many.
    pub folds: usize,
    /// At or below this many test conditions, leave-one-condition-out instead of `folds` folds.
    pub loco_max_conditions: usize,
    /// Seed of the fold assignment.
    pub seed: u64,
    /// Acceptance and reporting thresholds.
    pub thresholds: Thresholds,
    /// Physical candidates to consider (default: every effect of the model crate).
    pub candidates: Vec<EffectId>,
    /// Whether the soil nuisance is a candidate.
    pub nuisance: bool,
    /// Whether the nuisance also refits the friction angle φ (off by default: with φ free, a
    /// three-parameter soil mimics a slip-dependent sinkage exponent on designs without torque,
    /// cos > 0.95 on a published-like set, and would take the physical effect's place).
    pub nuisance_phi: bool,
    /// Priors of the soil nuisance per state (a state without one gets
    /// [`SoilPrior::given`] of its start model's values).
    pub soil: Vec<SoilPrior>,
    /// Outer folds of the nested cross-validation (0: none).
    pub outer_folds: usize,
    /// Whether to measure the leave-one-wheel-out gap (with two or more wheels).
    pub leave_one_wheel_out: bool,
    /// Settings of every fit.
    pub lm: LmOptions,
}

impl Default for Options {
    fn default() -> Self {
        Options {
            folds: 5,
            loco_max_conditions: 12,
            seed: 0,
            thresholds: Thresholds::default(),
            candidates: EffectId::ALL.to_vec(),
            nuisance: true,
            nuisance_phi: false,
            soil: Vec::new(),
            outer_folds: 5,
            leave_one_wheel_out: true,
            lm: LmOptions::default(),
        }
    }
}

/// Fewest test conditions for a cross-validation that can decide anything.
pub const MIN_CONDITIONS: usize = 4;

/// Why a discovery could not run.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum DiscoverError {
    /// No runs.
    #[error("no wheel runs to discover from")]
    NoRuns,
    /// A run's soil state has no start model.
    #[error("run {trial_id}: no soil parameters for soil state '{state}'")]
    NoModelForState {
        /// The run.
        trial_id: String,
        /// Its state.
        state: SoilState,
    },
    /// The baseline fit failed.
    #[error("the baseline fit (classical model, a0 and a1 free) failed: {0}")]
    Baseline(FitError),
    /// A fit of the final structure failed.
    #[error("the fit with effects [{effects}] failed: {source}")]
    Fit {
        /// The effects of the structure.
        effects: String,
        /// The fit's error.
        source: FitError,
    },
}

/// Progress of the slow part: one call per finished fit.
#[derive(Debug, Clone, PartialEq)]
pub enum Tick {
    /// A round (or the baseline) starts with this many fits.
    Round {
        /// What runs.
        what: String,
        /// Fits in it.
        fits: usize,
    },
    /// One fit finished.
    Fit,
}

/// What [`discover`] returns: the report and the models.
#[derive(Debug, Clone)]
pub struct Discovered {
    /// discovery.json.
    pub report: Discovery,
    /// The baseline models (classical, a0 and a1 calibrated).
    pub baseline: StateModels,
    /// The final models (baseline plus the named effects and the adopted soil, refitted on all
    /// runs).
    pub final_models: StateModels,
}

/// Run the discovery on `runs`, starting from `start` (one model per soil state with the soil
/// parameters to use; its stress parameters are the starting values of a0 and a1; any effects
/// in it are dropped: the baseline is classical).
pub fn discover(
    runs: &[RunData],
    start: &StateModels,
    opts: &Options,
    progress: &(dyn Fn(Tick) + Sync),
) -> Result<Discovered, DiscoverError> {
    if runs.is_empty() {
        return Err(DiscoverError::NoRuns);
    }
    for r in runs {
        if start.get(r.state).is_none() {
            return Err(DiscoverError::NoModelForState {
                trial_id: r.trial_id.clone(),
                state: r.state,
            });
        }
    }
    let mut out = select::select(runs, start, opts, progress)?;
    if out.report.cv.folds > 0 {
        if opts.outer_folds > 0 {
            out.report.nested = nested::nested(runs, start, opts, &out, progress);
        }
        if opts.leave_one_wheel_out {
            out.report.leave_one_wheel_out = nested::leave_one_wheel_out(runs, start, opts, &out);
        }
    }
    Ok(out)
}

/// JSON Schemas of the files this crate defines: (file name in schemas/, schema).
pub fn json_schemas() -> Vec<(&'static str, schemars::Schema)> {
    vec![("discovery.schema.json", schemars::schema_for!(Discovery))]
}
