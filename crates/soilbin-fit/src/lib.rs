//! soilbin-fit: identification of soil parameters, stress calibration, effect coefficients and
//! correction factors by constrained least squares, every QP solved by Clarabel ([`qp`]).

// Dense numerical kernels index several arrays by the same loop variable.
#![allow(clippy::needless_range_loop)]
mod error;
pub mod linalg;
pub mod lm;
pub mod qp;
pub mod rng;
pub mod soiltests;
pub mod stats;
pub mod wheel;

pub use error::FitError;
pub use lm::{LmOptions, LmStatus, VarBound};
pub use qp::{Qp, QpError, QpSolution, QpStatus, Row};
pub use soiltests::{PlateData, ProblemFit, ShearData, fit_plate, fit_shear};
pub use stats::{Estimate, FitStats};
pub use wheel::{RunData, Scales, StateModels, WheelFit, fit_wheel_runs, predict_runs};
