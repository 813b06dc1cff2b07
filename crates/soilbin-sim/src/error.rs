//! Errors of the simulator: each names the key, the trial or the path it is about.

use soilbin_model::{ModelError, SoilState, Solve, StaticSinkage};
use std::path::{Path, PathBuf};

/// A refusal of a campaign, a failed run, or a failed write.
#[derive(Debug, thiserror::Error)]
pub enum SimError {
    /// The campaign file is not valid TOML or does not have the campaign's shape.
    #[error("campaign: {}{source}", path.as_ref().map(|p| format!("{}: ", p.display())).unwrap_or_default())]
    Parse {
        /// The campaign file, when it was read from one.
        path: Option<PathBuf>,
        /// 1-based line and column (in characters) of the offending text, where TOML names it.
        line: Option<usize>,
        column: Option<usize>,
        /// The TOML reader's refusal (its text shows the line and column too).
        source: Box<toml::de::Error>,
    },
    /// A campaign value outside its range, or an inconsistent design.
    #[error("campaign: {key} = {value} is out of range: expected {expected}")]
    OutOfRange {
        /// Dotted key of the value, e.g. `design.slips[2]`.
        key: String,
        /// The value given, as written.
        value: String,
        /// What is admissible, in words.
        expected: String,
    },
    /// A campaign that is well formed but cannot be run as given.
    #[error("campaign: {key}: {message}")]
    Invalid {
        /// Dotted key the problem is about.
        key: String,
        /// What is wrong.
        message: String,
    },
    /// The model refused a part of the campaign (soil, stress, effects, wheel).
    #[error("campaign: {key}: {source}")]
    Model {
        /// Dotted key of the part.
        key: String,
        /// The model's refusal.
        source: soilbin_model::ModelError,
    },
    /// A run whose steady state the model cannot give.
    #[error("trial {trial_id}: {failure}")]
    Run {
        /// The trial id.
        trial_id: String,
        /// What went wrong.
        #[source]
        failure: Box<RunFailure>,
    },
    /// A model file given as the truth ([`crate::Campaign::with_model`]) that is refused.
    #[error("model file: {0}")]
    TruthModel(#[source] TruthModelError),
    /// The output folder exists and is not empty.
    #[error("{}: the output folder exists and is not empty; give a new folder", .0.display())]
    OutputNotEmpty(PathBuf),
    /// A file-system error.
    #[error("{}: {source}", path.display())]
    Io {
        /// The path being read or written.
        path: PathBuf,
        /// The error.
        source: std::io::Error,
    },
}

/// Why a model file cannot be a campaign's truth.
#[derive(Debug, thiserror::Error)]
pub enum TruthModelError {
    /// `ModelFile::build` refused it.
    #[error("{0}")]
    Spec(#[source] soilbin_model::spec::SpecError),
    /// A soil state of the campaign has no soil parameters in the model file.
    #[error(
        "soil state {state}: the campaign simulates it but the model file has no soils.{state} (it has: {has})"
    )]
    MissingSoil {
        /// The campaign's soil state.
        state: String,
        /// The model file's soil states, comma separated.
        has: String,
    },
    /// A soil in Reece's form: the simulator writes plate tests from Bekker moduli.
    #[error(
        "soils.{state}: a soil in Reece's form; the simulator's truth takes Bekker soils (kc, kphi) only"
    )]
    ReeceSoil {
        /// The soil state.
        state: String,
    },
}

/// Why one run cannot be simulated, with the values that say so.
#[derive(Debug, thiserror::Error)]
pub enum RunFailure {
    /// The plan has no soil for the run's state.
    #[error("no soil state {0}")]
    NoSoilState(SoilState),
    /// The campaign's truth forms give no model for this run.
    #[error("truth forms: {0}")]
    TruthForms(#[source] FormError),
    /// The run's varied soil parameters are refused by the model.
    #[error("the run's soil: {0}")]
    Soil(#[source] ModelError),
    /// The run's soil, stress and effects do not make a model.
    #[error("the run's model: {0}")]
    Model(#[source] ModelError),
    /// The run's load, actual slip or speed is refused.
    #[error("operating point: {0}")]
    OperatingPoint(#[source] ModelError),
    /// The solver's outcome for the run, when it is not converged.
    #[error("the model gives no steady state: {0}")]
    NoSteadyState(Solve),
    /// The model of the wheel standing still (truth forms at zero slip) is refused.
    #[error("the run's model at rest: {0}")]
    ModelAtRest(#[source] ModelError),
    /// The static-sinkage outcome, when it is not converged.
    #[error("the model gives no static sinkage: {0:?}")]
    NoStaticSinkage(StaticSinkage),
}

/// Why the truth forms give no model for one run.
#[derive(Debug, thiserror::Error)]
pub enum FormError {
    /// A coefficient the forms generate (lug or speed effect) that the model refuses.
    #[error("{0}")]
    Effect(#[source] ModelError),
    /// The effective cylinder of a drum (its width scaled) that the model refuses.
    #[error("the drum's effective cylinder: {0}")]
    EffectiveCylinder(#[source] ModelError),
    /// The speed law needs a rate factor beyond what the model's speed effect can give.
    #[error(
        "speed law (v/v_ref)^{exponent} at {speed_mm_s:.1} mm/s is beyond the model's rate factor"
    )]
    SpeedLaw {
        /// The law's exponent.
        exponent: f64,
        /// The run's carriage speed, mm/s.
        speed_mm_s: f64,
    },
}

impl SimError {
    /// A TOML refusal of the campaign `text`, with its position.
    pub(crate) fn parse(text: &str, source: toml::de::Error) -> Self {
        let (line, column) = match source.span() {
            Some(span) => {
                let before = text.get(..span.start).unwrap_or(text);
                let line_start = before.rfind('\n').map_or(0, |i| i + 1);
                let col = before.get(line_start..).map_or(0, |l| l.chars().count());
                (Some(before.matches('\n').count() + 1), Some(col + 1))
            }
            None => (None, None),
        };
        SimError::Parse {
            path: None,
            line,
            column,
            source: Box::new(source),
        }
    }
    /// The error, naming `path` as the campaign file if it is a TOML refusal.
    pub(crate) fn in_file(self, file: &Path) -> Self {
        match self {
            SimError::Parse {
                path: None,
                line,
                column,
                source,
            } => SimError::Parse {
                path: Some(file.to_path_buf()),
                line,
                column,
                source,
            },
            other => other,
        }
    }
    pub(crate) fn range(key: impl Into<String>, value: impl ToString, expected: &str) -> Self {
        SimError::OutOfRange {
            key: key.into(),
            value: value.to_string(),
            expected: expected.to_string(),
        }
    }
    pub(crate) fn invalid(key: impl Into<String>, message: impl Into<String>) -> Self {
        SimError::Invalid {
            key: key.into(),
            message: message.into(),
        }
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;

    /// The position a TOML refusal carries is the one the TOML reader's own text names
    /// (columns in characters, here after Chinese text).
    #[test]
    fn a_toml_refusal_carries_its_line_and_column() {
        for text in [
            "campaign = \"x\"\nsoil = \n",
            "campaign = \"x\"\n\nsoil = \"月壤\" x\n",
            "campaign = \"x\"\nsoilz = 1\n",
        ] {
            let e = crate::Campaign::from_toml_str(text).unwrap_err();
            let SimError::Parse {
                path: None,
                line: Some(line),
                column: Some(column),
                ..
            } = &e
            else {
                panic!("{e:?}");
            };
            let shown = e.to_string();
            assert!(
                shown.starts_with(&format!(
                    "campaign: TOML parse error at line {line}, column {column}"
                )),
                "{shown}"
            );
            let in_file = e.in_file(Path::new("c.toml")).to_string();
            assert_eq!(
                in_file,
                shown.replacen("campaign: ", "campaign: c.toml: ", 1)
            );
        }
    }
}
