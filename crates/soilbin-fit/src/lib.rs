//! soilbin-fit: identification of soil parameters, stress calibration, effect coefficients and
//! correction factors by constrained least squares, every QP solved by Clarabel ([`qp`]).

// Dense numerical kernels index several arrays by the same loop variable.
#![allow(clippy::needless_range_loop)]
pub mod classical;
pub mod corrections;
mod error;
pub mod linalg;
pub mod lm;
pub mod per_state;
pub mod pipeline;
pub mod plan;
pub mod qp;
/// The seeded generator of the bootstrap and the Monte Carlo sensitivity: the model crate's one
/// ([`soilbin_model::rng`]), shared with the simulator.
pub use soilbin_model::rng;
pub mod sensitivity;
pub mod soil;
pub mod soiltests;
pub mod stats;
pub mod tables;
pub mod wheel;

pub use classical::{Classical, classical};
pub use corrections::{CorrectionFit, CorrectionOptions, fit_correction, fit_corrections};
pub use error::FitError;
pub use lm::{LmOptions, LmStatus, VarBound};
pub use pipeline::{EffectsChoice, FitInput, FitOptions, FitOutcome, fit_all};
pub use qp::{Qp, QpError, QpSolution, QpStatus, Row};
pub use soil::{PartSource, StateSoil, soils_of, state_soil};
pub use soiltests::{PlateData, ProblemFit, ShearData, fit_plate, fit_shear};
pub use stats::{Estimate, FitStats};
pub use wheel::{
    FreeParam, Prior, RunData, Scales, StateModels, WheelFit, WheelProblem, condition_count,
    fit_wheel, fit_wheel_runs, labels_for_state, predict_runs, split_label,
};
