//! "Classical", defined once for the fit, the discovery and the report: the Wong-Reece stress
//! distribution with a0 and a1 calibrated on the runs (Levenberg-Marquardt from the classical
//! start 0.4, 0.15; the one set of defaults is [`LmOptions::default`]), the soil of each state by the one rule
//! ([`crate::soil`]), no effects. Every table and caption that says "classical" carries
//! [`Classical::describe`] (or the record's copy of it).

use crate::error::FitError;
use crate::lm::LmOptions;
use crate::pipeline::FitInput;
use crate::soil::{StateSoil, soils_of};
use crate::wheel::{Scales, StateModels, WheelFit, fit_wheel_runs};
use soilbin_model::fit_record::{ClassicalRecord, SolverStatus};
use soilbin_model::{Effects, Model, SoilForm, Stress};
use std::collections::BTreeMap;

/// The classical model of a set of runs.
#[derive(Debug, Clone, PartialEq)]
pub struct Classical {
    /// The soil of each state, in state order, with where it came from.
    pub soils: Vec<StateSoil>,
    /// The soil with the classical stress distribution's start values and no effects: where
    /// every wheel-run fit starts.
    pub base: StateModels,
    /// a0 and a1 fitted on the runs (`calibration.models` is the classical model).
    pub calibration: WheelFit,
    /// Runs it was calibrated on.
    pub runs: usize,
}

impl Classical {
    /// The classical model of each state (a0, a1 calibrated).
    pub fn models(&self) -> &StateModels {
        &self.calibration.models
    }

    fn estimate(&self, name: &str) -> f64 {
        self.calibration
            .estimates
            .iter()
            .find(|e| e.name == name)
            .map_or(f64::NAN, |e| e.value)
    }

    /// Calibrated a0.
    pub fn a0(&self) -> f64 {
        self.estimate("a0")
    }

    /// Calibrated a1.
    pub fn a1(&self) -> f64 {
        self.estimate("a1")
    }

    /// In words, for every table and caption that says "classical".
    pub fn describe(&self) -> String {
        describe(self.a0(), self.a1(), self.runs, &self.soils)
    }

    /// The fit record's copy.
    pub fn record(&self) -> ClassicalRecord {
        ClassicalRecord {
            a0: self.a0(),
            a1: self.a1(),
            runs: self.runs,
            description: self.describe(),
        }
    }
}

/// The words of [`Classical::describe`].
pub fn describe(a0: f64, a1: f64, runs: usize, soils: &[StateSoil]) -> String {
    let mut out = format!(
        "classical: the Wong-Reece stress distribution with a0 = {a0:.4}, a1 = {a1:.4} calibrated on {runs} runs, no effects"
    );
    for s in soils {
        out.push_str(&format!(
            "; {} soil: {} ({})",
            s.state,
            s.describe(),
            s.values()
        ));
    }
    out
}

/// The soil by the one rule, then a0 and a1 calibrated on `input.runs`. Warnings of the soil
/// rule and of the calibration (an iteration limit) are pushed onto `warnings`.
pub fn classical(
    input: &FitInput,
    form: SoilForm,
    lm: &LmOptions,
    warnings: &mut Vec<String>,
) -> Result<Classical, FitError> {
    if input.runs.is_empty() {
        return Err(FitError::NoRuns);
    }
    let soils = soils_of(input, form, lm, warnings)?;
    let mut base = BTreeMap::new();
    for s in &soils {
        base.insert(
            s.state,
            Model::new(s.soil()?, Stress::classical(), Effects::none())?,
        );
    }
    let base = StateModels(base);
    let scales = Scales::of(&input.runs);
    let calibration = fit_wheel_runs(&input.runs, &base, &["a0", "a1"], &scales, lm)?;
    check_wheel_status("calibration", &calibration, warnings)?;
    Ok(Classical {
        soils,
        base,
        calibration,
        runs: input.runs.len(),
    })
}

/// A wheel-run fit whose step QP failed is an error; one stopped at the iteration limit is kept
/// with a warning (its values are the best point found).
pub fn check_wheel_status(
    problem: &str,
    fit: &WheelFit,
    warnings: &mut Vec<String>,
) -> Result<(), FitError> {
    match fit.stats.status {
        SolverStatus::Converged => Ok(()),
        SolverStatus::IterationLimit => {
            warnings.push(format!(
                "{problem}: the Levenberg-Marquardt iteration stopped at its limit ({} steps); the values are the best point found",
                fit.stats.iterations
            ));
            Ok(())
        }
        other => Err(FitError::Solver {
            problem: problem.to_string(),
            status: other.to_string(),
        }),
    }
}
