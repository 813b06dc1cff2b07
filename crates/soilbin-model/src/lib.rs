//! soilbin-model: the physics of a rigid wheel in lunar soil simulant.
//!
//! - [`Soil`] (Bekker pressure-sinkage, Mohr-Coulomb and Janosi-Hanamoto shear) and [`Stress`]
//!   (Wong-Reece stress distribution), validated once from [`SoilParams`] / [`StressParams`].
//! - [`Wheel`] and [`OperatingPoint`], validated once.
//! - [`Effect`]s: named, composable modifiers (`slip_sinkage`, `lug`, `wheel_shape`, `speed`).
//! - [`Model`]: soil + stress + effects; [`Model::solve`] balances the vertical load and returns a
//!   [`Solve`] status with a [`Prediction`].
//! - [`bekker`]: closed forms; [`spec`]: the model file.
//!
//! Conventions: SI units throughout; θ is measured from the bottom dead centre toward the front;
//! drawbar pull is positive forward; slip s = 1 − v/(rω). This crate does no I/O.

pub mod bekker;
pub mod corrections;
mod design;
pub mod effects;
mod error;
pub mod fit_record;
mod params;
pub mod quad;
pub mod sensitivity;
mod soil;
mod solver;
pub mod spec;
mod wheel;

pub use corrections::{
    Corrected, CorrectionFactor, Corrections, Quantity, lug_terms, shape_terms, slip_terms,
};
pub use design::Design;
pub use effects::{
    Bulldozing, Coefficient, Effect, EffectId, Effects, LoadSinkage, LugEffect, SlipSinkage,
    SpeedEffect, WheelShape,
};
pub use error::ModelError;
pub use params::{Bounds, LinearConstraint, Param};
pub use sensitivity::{Sensitivity, SensitivityError};
pub use soil::{Soil, SoilParams, SoilState, Stress, StressParams};
pub use solver::{
    ARC_NODES, Forces, Job, LOAD_TOLERANCE, MAX_ITERATIONS, Model, Prediction, Profile, Solve,
    StaticSinkage, WIDTH_NODES, rolling_resistance_n, solve_batch, tractive_efficiency,
};
pub use spec::{ModelFile, ModelSet, PointError, PointSpec, SpecError, StateSpec, WheelSpec};
pub use wheel::{Lugs, OperatingPoint, ShapeKind, Wheel};

#[cfg(test)]
mod tests;

/// JSON Schemas of the files this crate defines: (file name in schemas/, schema).
pub fn json_schemas() -> Vec<(&'static str, schemars::Schema)> {
    vec![("model.schema.json", schemars::schema_for!(spec::ModelFile))]
}
