//! The fit's typed errors: each carries the state, quantity, parameter or constraint at fault.

use crate::lm::LmError;
use crate::qp::QpError;
use soilbin_model::{ModelError, SoilState};
use thiserror::Error;

#[derive(Debug, Error, Clone, PartialEq)]
pub enum FitError {
    #[error("no wheel runs to fit")]
    NoRuns,
    #[error("no model for soil state '{0}' among the start models")]
    NoModelForState(SoilState),
    #[error("'{0}' is not a parameter of the model")]
    UnknownParameter(String),
    #[error("the model does not converge at the start for run {trial_id}: {status}")]
    StartNotConverged { trial_id: String, status: String },
    #[error("run {trial_id}: {reason}")]
    BadRun { trial_id: String, reason: String },
    #[error("the constraints contradict each other: {0}")]
    Infeasible(String),
    #[error(
        "soil state '{state}': the plate tests have one plate width only ({width_m} m); kc and kphi need plates of at least two widths"
    )]
    OnePlateWidth { state: SoilState, width_m: f64 },
    #[error(
        "soil state '{state}': no plate tests and no given [soil_parameters.{state}]: kc, kphi and n are unknown"
    )]
    NoPlateData { state: SoilState },
    #[error(
        "soil state '{state}': no shear tests and no given [soil_parameters.{state}]: c, phi and K are unknown"
    )]
    NoShearData { state: SoilState },
    #[error(
        "soil state '{state}': Reece's pressure-sinkage form needs the soil's bulk density: add [soil_state.{state}] density_kg_m3 = ... (kg/m^3) to batch.toml and ingest the batch again, or fit in Bekker's form (--soil-form bekker)"
    )]
    NoDensity { state: SoilState },
    #[error(
        "soil state '{state}': the batches give different densities ({first} and {other} kg/m^3 in [soil_state.{state}]); Reece's form takes one per state: fit the batches apart"
    )]
    DensitiesDiffer {
        state: SoilState,
        first: f64,
        other: f64,
    },
    #[error(
        "soil state '{state}': Reece's form is fitted to plate tests and there are none; the given [soil_parameters.{state}] are in Bekker's form (kc, kphi), which is Reece's only at n = 1: add plate tests or fit in Bekker's form (--soil-form bekker)"
    )]
    ReeceNeedsPlates { state: SoilState },
    #[error(
        "Reece's form needs the gravity the plate tests were made at, and the batches give different gravity_m_s2: fit batches of one gravity together"
    )]
    ReeceGravity,
    #[error("soil state '{state}': {what}")]
    SoilTest { state: SoilState, what: String },
    #[error(
        "soil state '{state}': the shear tests have one normal stress only ({normal_stress_pa} Pa); c and phi need at least two"
    )]
    OneNormalStress {
        state: SoilState,
        normal_stress_pa: f64,
    },
    #[error("{problem}: the solver stopped with status {status}")]
    Solver { problem: String, status: String },
    #[error("{problem}: {what}")]
    Design { problem: String, what: String },
    #[error(
        "effect '{0}' is not an effect id (expected one of {ids})",
        ids = soilbin_model::EffectId::all_ids()
    )]
    UnknownEffect(String),
    #[error("effect '{id}' cannot be identified from this data: {why}")]
    EffectNotIdentifiable { id: String, why: String },
    #[error(transparent)]
    Model(#[from] ModelError),
    #[error(transparent)]
    Qp(#[from] QpError),
    #[error(transparent)]
    Lm(#[from] LmError),
}
