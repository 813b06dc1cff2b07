//! The campaign file (CAMPAIGN.toml): the truth, the rig and the design of a simulated batch.
//!
//! Its JSON Schema (schemas/campaign.schema.json) is generated from these types. Soil, stress and
//! effect parameters are the model crate's own file types, so effect ids are the same strings as
//! in a model file ([`soilbin_model::EffectId::ALL`]).

use crate::error::SimError;
use crate::forms::TruthForms;
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};
use soilbin_formats::{MetaField, SourceFormat, number_text};
use soilbin_model::rng::Rng;
use soilbin_model::spec::EffectsSpec;
use soilbin_model::{
    ModelFile, Soil, SoilParams, SoilState, Stress, StressParams, Wheel, WheelSpec,
};

use std::collections::BTreeMap;

/// A simulation campaign.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Campaign {
    /// Campaign name; also the batch name written to batch.toml.
    pub campaign: String,
    /// Free text; copied into the truth's model description.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub description: Option<String>,
    /// Default seed when the command line gives none (default 0).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub seed: Option<u64>,
    /// Simulant name (batch.toml `soil`, jlu-daq-v1 header 月壤).
    pub soil: String,
    /// Gravity of the test, m/s² (written to batch.toml; default 9.81).
    #[serde(default = "default_gravity")]
    pub gravity_m_s2: f64,
    /// Test date written to jlu-daq-v1 headers, YYYY-MM-DD.
    pub date: String,
    /// True stress-distribution parameters.
    pub stress: StressParams,
    /// Effects switched on in the truth, by id, with their coefficients; `{}` for none.
    #[serde(default)]
    pub effects: EffectsSpec,
    /// Effects switched on in the truth through a law of the simulator that differs from the
    /// model's own (`[truth_forms.<effect>] law = "..."`); an effect is either here or in
    /// `effects`, not in both.
    #[serde(default, skip_serializing_if = "TruthForms::is_empty")]
    pub truth_forms: TruthForms,
    /// Wheels, with the geometry written to batch.toml.
    #[serde(rename = "wheel")]
    pub wheels: Vec<WheelSpec>,
    /// Soil states (`natural`, `loose`): true parameters and soil tests.
    pub soil_states: BTreeMap<String, SoilStateSpec>,
    /// Which runs to simulate.
    pub design: Design,
    /// Run-to-run variability of the soil and of the rig.
    #[serde(default)]
    pub variability: Variability,
    /// Test-to-test variability of the soil: each plate and shear test draws its own soil, as
    /// each preparation of a real soil bin differs a little (default none: every test sees
    /// the state's nominal soil).
    #[serde(default, skip_serializing_if = "SoilSpread::is_none")]
    pub test_variability: SoilSpread,
    /// What a log looks like beyond the steady values.
    #[serde(default)]
    pub signal: SignalSpec,
}

fn default_gravity() -> f64 {
    9.81
}

/// One soil state: its true parameters and the soil tests run on it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct SoilStateSpec {
    /// True soil parameters (the nominal values; runs vary around them, see `variability`).
    pub parameters: SoilParams,
    /// Pressure-sinkage plate tests (none when absent).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub plate_tests: Option<PlateTests>,
    /// Shear tests (none when absent).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub shear_tests: Option<ShearTests>,
    /// This state's own effects, in place of the campaign's `[effects]` for its runs: a truth
    /// whose effect coefficients differ between soil states (written to the truth model file's
    /// `states.<state>.effects`). Absent: the campaign's effects.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub effects: Option<EffectsSpec>,
    /// This state's own stress distribution, in place of the campaign's `[stress]` for its runs
    /// (the truth model file's `states.<state>.stress`). Absent: the campaign's.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub stress: Option<StressParams>,
}

/// Plate tests of one soil state: one loading run per plate width.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct PlateTests {
    /// Plate widths (short side), m; one file each.
    pub widths_m: Vec<f64>,
    /// First sinkage, m (default 0.0005).
    #[serde(default = "d_plate_min")]
    pub sinkage_min_m: f64,
    /// Last sinkage, m (default 0.03).
    #[serde(default = "d_plate_max")]
    pub sinkage_max_m: f64,
    /// Evenly spaced points from first to last sinkage (default 40).
    #[serde(default = "d_plate_points")]
    pub points: u32,
    /// Standard deviation of the pressure noise, relative to the pressure (default 0.02).
    #[serde(default = "d_plate_noise")]
    pub noise_rel: f64,
    /// Tests per width (default 1); the second and later are `plate/<state>-b<mm>-r<k>.csv`.
    /// Each test draws its own soil with `test_variability`.
    #[serde(default = "d_replicates", skip_serializing_if = "is_one")]
    pub replicates: u32,
}

fn d_replicates() -> u32 {
    1
}
fn is_one(x: &u32) -> bool {
    *x == 1
}

fn d_plate_min() -> f64 {
    0.0005
}
fn d_plate_max() -> f64 {
    0.03
}
fn d_plate_points() -> u32 {
    40
}
fn d_plate_noise() -> f64 {
    0.02
}

/// Shear tests of one soil state: one run per normal stress.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct ShearTests {
    /// Normal stresses, Pa; one file each.
    #[serde(rename = "normal_stresses_Pa")]
    pub normal_stresses_pa: Vec<f64>,
    /// Largest shear displacement, m (the first is 0; default 0.04).
    #[serde(default = "d_shear_max")]
    pub disp_max_m: f64,
    /// Evenly spaced points from 0 to the largest displacement (default 60).
    #[serde(default = "d_shear_points")]
    pub points: u32,
    /// Standard deviation of the stress noise, relative to the shear strength c + σ·tan φ
    /// (default 0.013).
    #[serde(default = "d_shear_noise")]
    pub noise_rel: f64,
    /// Tests per normal stress (default 1); the second and later are
    /// `shear/<state>-s<Pa>-r<k>.csv`. Each test draws its own soil with `test_variability`.
    #[serde(default = "d_replicates", skip_serializing_if = "is_one")]
    pub replicates: u32,
}

fn d_shear_max() -> f64 {
    0.04
}
fn d_shear_points() -> u32 {
    60
}
fn d_shear_noise() -> f64 {
    0.013
}

/// How carriage speeds are combined with the other factors.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "lowercase")]
pub enum SpeedPlan {
    /// Every speed at every (wheel, load, slip): the design multiplies by the number of speeds.
    #[default]
    Crossed,
    /// One speed per (wheel, load, slip), cycling through the list by load and slip index
    /// (speed index = (load index + slip index) mod number of speeds), so every slip and every
    /// load sees several speeds without multiplying the design.
    Cycled,
}

/// The design: which runs, how long, at what rate, in which format.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Design {
    /// Soil states to run, in order (default: every state of `soil_states`, natural first).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub soil_states: Option<Vec<String>>,
    /// Wheel ids to run, in order (default: every `[[wheel]]`, in file order).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub wheels: Option<Vec<String>>,
    /// Vertical loads, N (whole newtons are used in trial ids). The grid loads × slips ×
    /// speeds is run on every wheel and soil state; all three lists empty: no grid, only
    /// `trial`.
    #[serde(rename = "loads_N", default)]
    pub loads_n: Vec<f64>,
    /// Commanded slips, 0 ≤ s < 1.
    #[serde(default)]
    pub slips: Vec<f64>,
    /// Commanded carriage speeds, mm/s.
    #[serde(default)]
    pub speeds_mm_s: Vec<f64>,
    /// Trials listed one by one (`[[design.trial]]`), run after the grid: for example the rows
    /// of a `soilbin plan`.
    #[serde(rename = "trial", default, skip_serializing_if = "Vec::is_empty")]
    pub trials: Vec<DesignTrial>,
    /// How speeds combine with the other factors (default `crossed`).
    #[serde(default)]
    pub speed_plan: SpeedPlan,
    /// Replicates of every run (default 1).
    #[serde(default = "d_one")]
    pub replicates: u32,
    /// Carriage travel of a run after the pre-roll, m (default 0.4).
    #[serde(default = "d_travel")]
    pub travel_m: f64,
    /// Stationary pre-roll with the load on, s (≥ 0.5; default 1.0).
    #[serde(default = "d_pre_roll")]
    pub pre_roll_s: f64,
    /// Sample rate, Hz: a divisor of 1000 (logs have 1 ms resolution; default 100).
    #[serde(rename = "sample_rate_Hz", default = "d_rate")]
    pub sample_rate_hz: u32,
    /// Fraction of runs written as generic-v1 (the rest jlu-daq-v1), spread evenly through the
    /// run order: 0.5 alternates jlu, generic, jlu, … (default 0.5).
    #[serde(default = "d_half")]
    pub generic_fraction: f64,
    /// Probability that a jlu-daq-v1 file starts with a UTF-8 byte-order mark (default 0.5).
    #[serde(default = "d_half")]
    pub bom_fraction: f64,
}

/// One listed trial of a design.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct DesignTrial {
    /// A `[[wheel]]` id.
    pub wheel: String,
    /// A soil state of `soil_states`.
    pub soil_state: String,
    /// Vertical load, N.
    #[serde(rename = "load_N")]
    pub load_n: f64,
    /// Commanded slip.
    pub slip: f64,
    /// Commanded carriage speed, mm/s.
    pub speed_mm_s: f64,
}

fn d_one() -> u32 {
    1
}
fn d_travel() -> f64 {
    0.4
}
fn d_pre_roll() -> f64 {
    1.0
}
fn d_rate() -> u32 {
    100
}
fn d_half() -> f64 {
    0.5
}

/// Run-to-run variability: each run draws its own soil and its own rig error.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct Variability {
    /// Log-normal spread of kphi: ln kphi ~ N(ln kphi0, sd²) (default 0.03).
    pub kphi_log_sd: f64,
    /// Log-normal spread of kc (default 0).
    pub kc_log_sd: f64,
    /// Normal spread of n, kept inside (0, 2.5] (default 0).
    pub n_sd: f64,
    /// Log-normal spread of the cohesion c (default 0).
    pub c_log_sd: f64,
    /// Normal spread of φ, degrees, kept inside [0, 70) (default 0).
    pub phi_sd_deg: f64,
    /// Log-normal spread of K (default 0).
    #[serde(rename = "K_log_sd")]
    pub k_log_sd: f64,
    /// Actual slip = commanded slip + N(0, sd²), kept inside [0, 0.98] (default 0.01).
    pub slip_sd: f64,
    /// Actual speed = commanded × (1 + N(0, sd²)) (default 0: the carriage drive is exact).
    pub speed_rel_sd: f64,
    /// Actual load = design load × (1 + N(0, sd²)), kept at or above 5 % of it (default 0: the
    /// load is set). A dead weight (the wheel's carriage) scatters by about 0.1 from run to run;
    /// the log and the truth carry the actual load.
    pub load_rel_sd: f64,
}

impl Default for Variability {
    fn default() -> Self {
        Variability {
            kphi_log_sd: 0.03,
            kc_log_sd: 0.0,
            n_sd: 0.0,
            c_log_sd: 0.0,
            phi_sd_deg: 0.0,
            k_log_sd: 0.0,
            slip_sd: 0.01,
            speed_rel_sd: 0.0,
            load_rel_sd: 0.0,
        }
    }
}

/// A spread of the soil parameters around their nominal values (one draw per test).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct SoilSpread {
    /// Log-normal spread of kphi: ln kphi ~ N(ln kphi0, sd²).
    pub kphi_log_sd: f64,
    /// Log-normal spread of kc.
    pub kc_log_sd: f64,
    /// Normal spread of n, kept inside (0, 2.5].
    pub n_sd: f64,
    /// Log-normal spread of the cohesion c.
    pub c_log_sd: f64,
    /// Normal spread of φ, degrees, kept inside [0, 70).
    pub phi_sd_deg: f64,
    /// Log-normal spread of K.
    #[serde(rename = "K_log_sd")]
    pub k_log_sd: f64,
}

impl SoilSpread {
    /// No spread at all.
    pub fn is_none(&self) -> bool {
        *self == SoilSpread::default()
    }

    /// `nominal` with one draw of this spread. Always draws six normals, so the stream's
    /// position does not depend on which spreads are switched on.
    pub fn draw(&self, nominal: SoilParams, rng: &mut Rng) -> SoilParams {
        let g: [f64; 6] = std::array::from_fn(|_| rng.normal_unpaired());
        SoilParams {
            kc: nominal.kc * (self.kc_log_sd * g[0]).exp(),
            kphi: nominal.kphi * (self.kphi_log_sd * g[1]).exp(),
            n: (nominal.n + self.n_sd * g[2]).clamp(0.05, Soil::N_MAX),
            c: nominal.c * (self.c_log_sd * g[3]).exp(),
            phi_deg: (nominal.phi_deg + self.phi_sd_deg * g[4]).clamp(0.0, 69.9),
            k: (nominal.k * (self.k_log_sd * g[5]).exp()).min(1.0),
        }
    }
}

impl Variability {
    /// The run-to-run spread of the soil.
    pub fn soil(&self) -> SoilSpread {
        SoilSpread {
            kphi_log_sd: self.kphi_log_sd,
            kc_log_sd: self.kc_log_sd,
            n_sd: self.n_sd,
            c_log_sd: self.c_log_sd,
            phi_sd_deg: self.phi_sd_deg,
            k_log_sd: self.k_log_sd,
        }
    }
}

/// The signal of a run beyond its steady values.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct SignalSpec {
    /// Travel constant of the start transient, m: a quantity moves from its pre-roll value to
    /// its steady value as 1 − exp(−x/L) of the carriage travel x (default 0.048).
    pub transient_m: f64,
    /// Gaussian sensor noise, standard deviation per channel.
    pub noise: ChannelNoise,
    /// Isolated spikes.
    pub spikes: Spikes,
    /// Dropped cells (written empty).
    pub dropouts: Dropouts,
    /// Oscillation with the lug passing on lugged wheels.
    pub lug_oscillation: LugOscillation,
}

impl Default for SignalSpec {
    fn default() -> Self {
        SignalSpec {
            transient_m: 0.048,
            noise: ChannelNoise::default(),
            spikes: Spikes::default(),
            dropouts: Dropouts::default(),
            lug_oscillation: LugOscillation::default(),
        }
    }
}

/// Noise standard deviation per channel.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct ChannelNoise {
    /// Carriage travel, m (default 0: the encoder is exact to its resolution).
    pub carriage_x_m: f64,
    /// Sinkage, m (default 1e-4).
    pub sinkage_m: f64,
    /// Wheel angle, rad (default 0).
    pub wheel_angle_rad: f64,
    /// Torque, N·m (default 0.02).
    #[serde(rename = "torque_Nm")]
    pub torque_nm: f64,
    /// Drawbar pull, N (default 0.3).
    #[serde(rename = "drawbar_N")]
    pub drawbar_n: f64,
}

impl Default for ChannelNoise {
    fn default() -> Self {
        ChannelNoise {
            carriage_x_m: 0.0,
            sinkage_m: 1e-4,
            wheel_angle_rad: 0.0,
            torque_nm: 0.02,
            drawbar_n: 0.3,
        }
    }
}

/// A channel that can spike.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "lowercase")]
pub enum SpikeChannel {
    /// Sinkage.
    Sinkage,
    /// Torque.
    Torque,
    /// Drawbar pull.
    Drawbar,
}

/// Isolated spikes: a sample jumps by floor·u + r·|value| (u ~ U(0.7, 1.3), r ~ U(relative)),
/// in the direction of the run's steady value.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct Spikes {
    /// Probability per sample and spiking channel (default 0.001).
    pub rate_per_sample: f64,
    /// Channels that spike (default torque and drawbar).
    pub channels: Vec<SpikeChannel>,
    /// Absolute part of a spike, per channel.
    pub floor: SpikeFloor,
    /// Range [lo, hi] of the part proportional to the clean value (default [4, 6]).
    pub relative: [f64; 2],
}

impl Default for Spikes {
    fn default() -> Self {
        Spikes {
            rate_per_sample: 0.001,
            channels: vec![SpikeChannel::Torque, SpikeChannel::Drawbar],
            floor: SpikeFloor::default(),
            relative: [4.0, 6.0],
        }
    }
}

/// Absolute part of a spike per channel.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct SpikeFloor {
    /// Sinkage, m (default 0.002).
    pub sinkage_m: f64,
    /// Torque, N·m (default 3).
    #[serde(rename = "torque_Nm")]
    pub torque_nm: f64,
    /// Drawbar pull, N (default 6).
    #[serde(rename = "drawbar_N")]
    pub drawbar_n: f64,
}

impl Default for SpikeFloor {
    fn default() -> Self {
        SpikeFloor {
            sinkage_m: 0.002,
            torque_nm: 3.0,
            drawbar_n: 6.0,
        }
    }
}

/// Dropouts: a row loses one cell (not the time), chosen uniformly among the five channels.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct Dropouts {
    /// Probability per row (default 0.008).
    pub rate_per_row: f64,
}

impl Default for Dropouts {
    fn default() -> Self {
        Dropouts {
            rate_per_row: 0.008,
        }
    }
}

/// Lug oscillation: each channel adds A·f·cos(N·θ − φ), with N the lug count, θ the wheel angle
/// and f the transient fraction, so the period is 2π/N of wheel angle.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct LugOscillation {
    /// Sinkage amplitude as a fraction of the lug height (default 0.03).
    pub sinkage_per_lug_height: f64,
    /// Sinkage phase φ, rad (default 1.57).
    pub sinkage_phase_rad: f64,
    /// Torque amplitude relative to the steady torque (default 0.085).
    pub torque_rel: f64,
    /// Torque phase φ, rad (default 0.9).
    pub torque_phase_rad: f64,
    /// Drawbar amplitude relative to the steady |drawbar pull| (default 0.10).
    pub drawbar_rel: f64,
    /// Absolute part of the drawbar amplitude, N (default 0.1).
    #[serde(rename = "drawbar_abs_N")]
    pub drawbar_abs_n: f64,
    /// Drawbar phase φ, rad (default 1.1).
    pub drawbar_phase_rad: f64,
}

impl Default for LugOscillation {
    fn default() -> Self {
        LugOscillation {
            sinkage_per_lug_height: 0.03,
            sinkage_phase_rad: 1.57,
            torque_rel: 0.085,
            torque_phase_rad: 0.9,
            drawbar_rel: 0.10,
            drawbar_abs_n: 0.1,
            drawbar_phase_rad: 1.1,
        }
    }
}

/// A validated wheel of the campaign.
#[derive(Debug, Clone)]
pub(crate) struct PlannedWheel {
    pub spec: WheelSpec,
    pub wheel: Wheel,
}

/// One planned run (before any random draw).
#[derive(Debug, Clone)]
pub(crate) struct PlannedRun {
    /// 1-based position in the batch.
    pub index: u64,
    pub trial_id: String,
    pub file: String,
    /// A run-log format of the formats registry.
    pub format: SourceFormat,
    pub wheel: usize,
    pub state: SoilState,
    pub load_n: f64,
    pub slip_set: f64,
    pub speed_set_mm_s: f64,
}

/// A validated campaign: everything checked, every run named.
#[derive(Debug, Clone)]
pub(crate) struct Plan {
    pub wheels: Vec<PlannedWheel>,
    /// Nominal soils per state, validated.
    pub soils: BTreeMap<SoilState, Soil>,
    /// Each state's stress distribution (the campaign's, or the state's own `stress`).
    pub stress: BTreeMap<SoilState, Stress>,
    /// Each state's effects (the campaign's, or the state's own `effects`).
    pub effects: BTreeMap<SoilState, soilbin_model::Effects>,
    pub runs: Vec<PlannedRun>,
    /// The truth model file (nominal soils of the states in the campaign).
    pub model_file: ModelFile,
}

impl Campaign {
    /// Parse a campaign from TOML text: syntax errors and unknown keys come with their line and
    /// column; the values are then checked with [`Campaign::validate`].
    pub fn from_toml_str(text: &str) -> Result<Campaign, SimError> {
        let c: Campaign = toml::from_str(text).map_err(|e| SimError::parse(text, e))?;
        c.validate()?;
        Ok(c)
    }

    /// Read and parse a campaign file.
    pub fn from_path(path: &std::path::Path) -> Result<Campaign, SimError> {
        let text = std::fs::read_to_string(path).map_err(|source| SimError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        Campaign::from_toml_str(&text).map_err(|e| e.in_file(path))
    }

    /// Check every value; refusals name the key.
    pub fn validate(&self) -> Result<(), SimError> {
        self.plan().map(|_| ())
    }

    /// Number of runs the design asks for.
    pub fn run_count(&self) -> Result<usize, SimError> {
        Ok(self.plan()?.runs.len())
    }

    /// This campaign with its truth replaced by a model file's (`soilbin simulate --model`):
    /// every soil state's parameters, the stress distribution and the effects come from `file`
    /// (validated by `ModelFile::build`), its description too when it has one; the campaign's
    /// truth forms are dropped (the model file is the whole truth); wheels, design, soil tests,
    /// variability and signal stay the campaign's. Every soil state of the campaign must be in
    /// the file (states only the file has are not simulated); a state's own stress and effects
    /// (`states.<state>`) become that soil state's `stress` and `effects`.
    /// The file's correction factors and fit record are not part of the physics and are not
    /// used.
    pub fn with_model(&self, file: &ModelFile) -> Result<Campaign, SimError> {
        let refuse = |e| SimError::TruthModel(e);
        file.build()
            .map_err(|e| refuse(crate::error::TruthModelError::Spec(e)))?;
        let mut c = self.clone();
        for (state, spec) in &mut c.soil_states {
            spec.stress = file
                .states
                .get(state)
                .and_then(|own| own.stress)
                .filter(|s| *s != file.stress);
            spec.effects = file
                .states
                .get(state)
                .and_then(|own| own.effects)
                .filter(|e| *e != file.effects);
            let Some(p) = file.soils.get(state) else {
                return Err(refuse(crate::error::TruthModelError::MissingSoil {
                    state: state.clone(),
                    has: file.soils.keys().cloned().collect::<Vec<_>>().join(", "),
                }));
            };
            spec.parameters = match *p {
                soilbin_model::SoilSpec::Bekker(p) => p,
                soilbin_model::SoilSpec::Reece(_) => {
                    return Err(refuse(crate::error::TruthModelError::ReeceSoil {
                        state: state.clone(),
                    }));
                }
            };
        }
        c.stress = file.stress;
        c.effects = file.effects;
        c.truth_forms = TruthForms::default();
        if file.description.is_some() {
            c.description.clone_from(&file.description);
        }
        c.validate()?;
        Ok(c)
    }
}

/// File of a run's log, named as the laboratory names them: after the trial id when the
/// format's header carries it (`N-LC-060-20-15-r1.txt`), by position in the batch otherwise
/// (`run-0002.csv`); the extension is the format's.
pub(crate) fn log_file(format: SourceFormat, trial_id: &str, index: u64) -> String {
    let table = format.table();
    let named = (table.header_keys.iter()).any(|k| k.field == MetaField::TrialId);
    if named {
        format!("{trial_id}.{}", table.extension)
    } else {
        format!("run-{index:04}.{}", table.extension)
    }
}

/// File of a plate test: plate/<state>-b<width in mm>.csv (numbers as headers write them).
pub(crate) fn plate_file(state: SoilState, width_m: f64) -> String {
    format!(
        "plate/{}-b{}.csv",
        state.as_str(),
        number_text(width_m * 1000.0)
    )
}

/// File of a shear test: shear/<state>-s<normal stress in Pa>.csv.
pub(crate) fn shear_file(state: SoilState, sigma_pa: f64) -> String {
    format!("shear/{}-s{}.csv", state.as_str(), number_text(sigma_pa))
}

/// File of replicate `k` (1-based) of a soil test: the first keeps `file`, the k-th is
/// `<stem>-r<k>.csv`.
pub(crate) fn replicate_file(file: &str, k: u32) -> String {
    if k <= 1 {
        return file.to_string();
    }
    match file.strip_suffix(".csv") {
        Some(stem) => format!("{stem}-r{k}.csv"),
        None => format!("{file}-r{k}"),
    }
}
