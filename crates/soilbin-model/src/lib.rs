//! soilbin-model: the physics of a rigid wheel in lunar soil simulant.
//!
//! - [`Soil`] (Bekker pressure-sinkage, Mohr-Coulomb and Janosi-Hanamoto shear) and [`Stress`]
//!   (Wong-Reece stress distribution, with the optional exit angle θ2 = (b0 + b1·s)·θ1),
//!   validated once from [`SoilParams`] / [`StressParams`]; φ is kept in degrees as given, so
//!   a model file round-trips exactly.
//! - [`Wheel`] and [`OperatingPoint`], validated once; [`WheelSpec`] (a batch's wheel table)
//!   and [`PointSpec`] (one table row: wheel, soil state, load, slip, speed) resolve through
//!   the same rule, refusals naming the field ([`PointError`]).
//! - [`Effect`]s: named, composable modifiers applied inside the one solver: `slip_sinkage`,
//!   `lug`, `wheel_shape`, `speed`, `bulldozing` (passive earth pressure on the soil wedge ahead
//!   of the rim, drawbar pull only) and `load_sinkage` (n + β·ln(W/W_ref)), one module each in
//!   [`effects`], each a struct implementing [`EffectLaw`] and listed once in its registry.
//!   Each [`EffectId`] has an explanation, the quantities it acts on ([`EffectId::acts_on`]),
//!   whether a [`Design`] of runs can identify it ([`EffectId::identifiable`], from the
//!   [`DesignCovariate`]s it needs), and where the fit and the discovery start it on those runs
//!   ([`EffectId::start_effect`]: `speed`'s v_ref at their median speed).
//! - [`Model`]: soil + stress + effects; [`Model::solve`] (or [`Model::solve_from`], warm
//!   started) balances the vertical load and returns a [`Solve`] status with a [`Prediction`].
//! - The θv analysis ([`theta_v`]): [`Model::drawbar_split`] splits the drawbar pull at
//!   θv = acos(1 − s) into the part from the contact above θv (bulldozing) and below it
//!   (traction), [`DrawbarSplit`]; [`Model::min_contact_margin`] finds the slip at which the
//!   contact margin θ1 − θv of a model curve is smallest, [`MarginMinimum`].
//! - The parameter-vector view for fits: [`Model::parameters`] (names, values and the bounds
//!   the constructors enforce, [`Param`]), [`Model::constraints`] (linear rows such as
//!   `0 <= a0 + a1 <= 1`, [`LinearConstraint`]), [`Model::with_parameters`] (values in →
//!   validated model out), and [`Model::sensitivities`]: ∂(sinkage, drawbar pull, torque)/∂param
//!   by implicit differentiation through the load balance ([`sensitivity`]).
//! - [`corrections`]: the laboratory's multiplicative correction factors (file form and
//!   evaluation; corrected drawbar pull = T_c/r − RR_c).
//! - [`rng`]: the project's one seeded generator (xoshiro256**), shared by the simulator and
//!   the fit.
//! - [`bekker`]: closed forms; [`spec`]: the model file (shared stress and effects, per-state
//!   overrides in `states`, optional `corrections`, the `fit` record).
//!
//! Conventions: SI units throughout; θ is measured from the bottom dead centre toward the front;
//! drawbar pull is positive forward; slip s = 1 − v/(rω). This crate does no I/O.

pub mod bekker;
pub mod corrections;
pub mod design;
pub mod effects;
mod error;
pub mod fit_record;
mod params;
pub mod quad;
pub mod rng;
pub mod sensitivity;
mod soil;
mod solver;
pub mod spec;
pub mod theta_v;
mod wheel;

pub use corrections::{
    Corrected, CorrectionFactor, Corrections, Quantity, lug_terms, shape_terms, slip_terms,
};
pub use design::{Design, DesignCovariate};
pub use effects::{
    Bulldozing, Coefficient, Effect, EffectId, EffectLaw, Effects, LoadSinkage, LugEffect,
    SlipSinkage, SpeedEffect, WheelShape,
};
pub use error::ModelError;
pub use params::{Bounds, LinearConstraint, Param, unit_of};
pub use sensitivity::{Sensitivity, SensitivityError};
pub use soil::{
    EARTH_GRAVITY_M_S2, ReeceParams, Soil, SoilForm, SoilParams, SoilSpec, SoilState, Stress,
    StressParams,
};
pub use solver::{
    ARC_NODES, DrawbarSplit, FINAL_STEP_BELOW, Forces, Job, LOAD_TOLERANCE, MAX_ITERATIONS, Model,
    Prediction, Profile, Solve, StaticSinkage, WIDTH_NODES, rolling_resistance_n, solve_batch,
    tractive_efficiency,
};
pub use spec::{ModelFile, ModelSet, PointError, PointSpec, SpecError, StateSpec, WheelSpec};
pub use theta_v::{MARGIN_SLIP_TOLERANCE, MarginError, MarginMinimum};
pub use wheel::{Lugs, OperatingPoint, ShapeKind, Wheel};

#[cfg(test)]
mod tests;

/// JSON Schemas of the files this crate defines: (file name in schemas/, schema).
pub fn json_schemas() -> Vec<(&'static str, schemars::Schema)> {
    vec![
        ("model.schema.json", schemars::schema_for!(spec::ModelFile)),
        (
            "soil-test-error.schema.json",
            schemars::schema_for!(fit_record::SoilTestError),
        ),
    ]
}
