//! soilbin-fit: identification of soil parameters, stress calibration, effect coefficients and
//! correction factors by constrained least squares, every QP solved by Clarabel ([`qp`]).

// Dense numerical kernels index several arrays by the same loop variable.
#![allow(clippy::needless_range_loop)]
pub mod linalg;
pub mod lm;
pub mod qp;
pub mod stats;

pub use lm::{LmOptions, LmStatus, VarBound};
pub use qp::{Qp, QpError, QpSolution, QpStatus, Row};
pub use stats::{Estimate, FitStats};
