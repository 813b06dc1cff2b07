//! The campaign file (CAMPAIGN.toml): the truth, the rig and the design of a simulated batch.
//!
//! Its JSON Schema (schemas/campaign.schema.json) is generated from these types. Soil, stress and
//! effect parameters are the model crate's own file types, so effect ids are the same strings as
//! in a model file (`slip_sinkage`, `lug`, `wheel_shape`, `speed`).

use crate::error::SimError;
use crate::forms::TruthForms;
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};
use soilbin_formats::number_text;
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
    /// Vertical loads, N (whole newtons are used in trial ids).
    #[serde(rename = "loads_N")]
    pub loads_n: Vec<f64>,
    /// Commanded slips, 0 ≤ s < 1.
    pub slips: Vec<f64>,
    /// Commanded carriage speeds, mm/s.
    pub speeds_mm_s: Vec<f64>,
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

/// Output format of one run.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
pub enum LogFormat {
    /// The laboratory's DAQ text files (Chinese header, mm/°/ms).
    #[serde(rename = "jlu-daq-v1")]
    JluDaqV1,
    /// Plain SI CSV with metadata in batch.toml.
    #[serde(rename = "generic-v1")]
    GenericV1,
}

impl LogFormat {
    /// The exact string used in batch.toml.
    pub fn as_str(self) -> &'static str {
        self.source().as_str()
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
    pub format: LogFormat,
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
    pub stress: Stress,
    pub effects: soilbin_model::Effects,
    pub runs: Vec<PlannedRun>,
    /// The truth model file (nominal soils of the states in the campaign).
    pub model_file: ModelFile,
}

fn finite_in(key: &str, v: f64, ok: impl Fn(f64) -> bool, expected: &str) -> Result<f64, SimError> {
    if v.is_finite() && ok(v) {
        Ok(v)
    } else {
        Err(SimError::range(key, v, expected))
    }
}

fn non_negative(key: &str, v: f64) -> Result<f64, SimError> {
    finite_in(key, v, |x| x >= 0.0, ">= 0")
}

fn probability(key: &str, v: f64) -> Result<f64, SimError> {
    finite_in(key, v, |x| (0.0..=1.0).contains(&x), "0 <= value <= 1")
}

fn valid_date(s: &str) -> bool {
    let b = s.as_bytes();
    b.len() == 10
        && b[4] == b'-'
        && b[7] == b'-'
        && b.iter()
            .enumerate()
            .all(|(i, c)| i == 4 || i == 7 || c.is_ascii_digit())
        && matches!(s[5..7].parse::<u32>(), Ok(1..=12))
        && matches!(s[8..10].parse::<u32>(), Ok(1..=31))
}

/// A name that is safe on one line of a header and in a TOML basic string.
fn one_line(key: &str, s: &str) -> Result<(), SimError> {
    if s.trim().is_empty() || s.chars().any(char::is_control) {
        return Err(SimError::invalid(
            key,
            format!("{s:?} must be non-empty text on one line"),
        ));
    }
    Ok(())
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

    pub(crate) fn plan(&self) -> Result<Plan, SimError> {
        one_line("campaign", &self.campaign)?;
        one_line("soil", &self.soil)?;
        finite_in("gravity_m_s2", self.gravity_m_s2, |g| g > 0.0, "> 0")?;
        if !valid_date(&self.date) {
            return Err(SimError::range(
                "date",
                format!("{:?}", self.date),
                "a date YYYY-MM-DD",
            ));
        }
        let stress = Stress::new(self.stress).map_err(|source| SimError::Model {
            key: "stress".into(),
            source,
        })?;
        let effects = self.effects.build().map_err(|source| SimError::Model {
            key: "effects".into(),
            source,
        })?;

        // Wheels.
        if self.wheels.is_empty() {
            return Err(SimError::invalid(
                "wheel",
                "at least one [[wheel]] is needed",
            ));
        }
        let mut wheels = Vec::new();
        for (i, w) in self.wheels.iter().enumerate() {
            let key = format!("wheel[{i}]");
            if w.id.is_empty() || !w.id.chars().all(|c| c.is_ascii_alphanumeric()) {
                return Err(SimError::invalid(
                    format!("{key}.id"),
                    format!(
                        "{:?} must be letters and digits only (it goes into trial ids)",
                        w.id
                    ),
                ));
            }
            if let Some(name) = &w.name {
                one_line(&format!("{key}.name"), name)?;
            }
            if wheels.iter().any(|p: &PlannedWheel| p.spec.id == w.id) {
                return Err(SimError::invalid(
                    format!("{key}.id"),
                    format!("wheel id {:?} is given twice", w.id),
                ));
            }
            let wheel = w.wheel().map_err(|source| SimError::Model {
                key: key.clone(),
                source,
            })?;
            wheels.push(PlannedWheel {
                spec: w.clone(),
                wheel,
            });
        }

        // Soil states.
        let mut soils = BTreeMap::new();
        for (name, spec) in &self.soil_states {
            let key = format!("soil_states.{name}");
            let state: SoilState = name.parse().map_err(|source| SimError::Model {
                key: key.clone(),
                source,
            })?;
            let soil = Soil::new(spec.parameters).map_err(|source| SimError::Model {
                key: format!("{key}.parameters"),
                source,
            })?;
            soilbin_model::Model::new(soil, stress, effects).map_err(|source| SimError::Model {
                key: format!("{key}.parameters"),
                source,
            })?;
            if let Some(p) = &spec.plate_tests {
                let k = format!("{key}.plate_tests");
                for (i, b) in p.widths_m.iter().enumerate() {
                    finite_in(
                        &format!("{k}.widths_m[{i}]"),
                        *b,
                        |x| x > 0.0 && x <= 1.0,
                        "0 < width <= 1 m",
                    )?;
                }
                finite_in(
                    &format!("{k}.sinkage_min_m"),
                    p.sinkage_min_m,
                    |x| x >= 0.0,
                    ">= 0",
                )?;
                finite_in(
                    &format!("{k}.sinkage_max_m"),
                    p.sinkage_max_m,
                    |x| x > p.sinkage_min_m && x <= 0.5,
                    "sinkage_min_m < sinkage_max_m <= 0.5",
                )?;
                if p.points < 2 {
                    return Err(SimError::range(format!("{k}.points"), p.points, ">= 2"));
                }
                finite_in(
                    &format!("{k}.noise_rel"),
                    p.noise_rel,
                    |x| (0.0..=0.5).contains(&x),
                    "0 <= noise_rel <= 0.5",
                )?;
                unique_names(&k, p.widths_m.iter().map(|b| plate_file(state, *b)))?;
            }
            if let Some(s) = &spec.shear_tests {
                let k = format!("{key}.shear_tests");
                for (i, sigma) in s.normal_stresses_pa.iter().enumerate() {
                    finite_in(
                        &format!("{k}.normal_stresses_Pa[{i}]"),
                        *sigma,
                        |x| x > 0.0,
                        "> 0 Pa",
                    )?;
                }
                finite_in(
                    &format!("{k}.disp_max_m"),
                    s.disp_max_m,
                    |x| x > 0.0 && x <= 1.0,
                    "0 < disp_max_m <= 1",
                )?;
                if s.points < 2 {
                    return Err(SimError::range(format!("{k}.points"), s.points, ">= 2"));
                }
                finite_in(
                    &format!("{k}.noise_rel"),
                    s.noise_rel,
                    |x| (0.0..=0.5).contains(&x),
                    "0 <= noise_rel <= 0.5",
                )?;
                unique_names(
                    &k,
                    s.normal_stresses_pa.iter().map(|x| shear_file(state, *x)),
                )?;
            }
            soils.insert(state, soil);
        }
        if soils.is_empty() {
            return Err(SimError::invalid(
                "soil_states",
                "at least one soil state is needed",
            ));
        }

        // Design.
        let d = &self.design;
        let states: Vec<SoilState> = match &d.soil_states {
            None => soils.keys().copied().collect(),
            Some(list) => {
                let mut out = Vec::new();
                for (i, s) in list.iter().enumerate() {
                    let key = format!("design.soil_states[{i}]");
                    let st: SoilState = s.parse().map_err(|source| SimError::Model {
                        key: key.clone(),
                        source,
                    })?;
                    if !soils.contains_key(&st) {
                        return Err(SimError::invalid(
                            key,
                            format!("soil state {s:?} has no [soil_states.{s}]"),
                        ));
                    }
                    if out.contains(&st) {
                        return Err(SimError::invalid(
                            key,
                            format!("soil state {s:?} is given twice"),
                        ));
                    }
                    out.push(st);
                }
                out
            }
        };
        let wheel_order: Vec<usize> = match &d.wheels {
            None => (0..wheels.len()).collect(),
            Some(list) => {
                let mut out = Vec::new();
                for (i, id) in list.iter().enumerate() {
                    let key = format!("design.wheels[{i}]");
                    let w = wheels
                        .iter()
                        .position(|w| &w.spec.id == id)
                        .ok_or_else(|| {
                            SimError::invalid(&key, format!("no [[wheel]] has id {id:?}"))
                        })?;
                    if out.contains(&w) {
                        return Err(SimError::invalid(
                            key,
                            format!("wheel {id:?} is given twice"),
                        ));
                    }
                    out.push(w);
                }
                out
            }
        };
        for (key, list) in [
            ("design.loads_N", &d.loads_n),
            ("design.slips", &d.slips),
            ("design.speeds_mm_s", &d.speeds_mm_s),
        ] {
            if list.is_empty() {
                return Err(SimError::invalid(key, "needs at least one value"));
            }
        }
        for (i, w) in d.loads_n.iter().enumerate() {
            finite_in(
                &format!("design.loads_N[{i}]"),
                *w,
                |x| (0.5..=999.5).contains(&x),
                "0.5 <= load_N < 999.5 (three digits in trial ids)",
            )?;
        }
        for (i, s) in d.slips.iter().enumerate() {
            finite_in(
                &format!("design.slips[{i}]"),
                *s,
                |x| (0.0..0.995).contains(&x),
                "0 <= slip < 0.995",
            )?;
        }
        for (i, v) in d.speeds_mm_s.iter().enumerate() {
            finite_in(
                &format!("design.speeds_mm_s[{i}]"),
                *v,
                |x| (0.5..=1000.0).contains(&x),
                "0.5 <= speed <= 1000 mm/s",
            )?;
        }
        if !(1..=99).contains(&d.replicates) {
            return Err(SimError::range(
                "design.replicates",
                d.replicates,
                "1 <= replicates <= 99",
            ));
        }
        finite_in(
            "design.travel_m",
            d.travel_m,
            |x| x > 0.0 && x <= 20.0,
            "0 < travel_m <= 20",
        )?;
        finite_in(
            "design.pre_roll_s",
            d.pre_roll_s,
            |x| (0.5..=60.0).contains(&x),
            "0.5 <= pre_roll_s <= 60",
        )?;
        if d.sample_rate_hz == 0 || 1000 % d.sample_rate_hz != 0 {
            return Err(SimError::range(
                "design.sample_rate_Hz",
                d.sample_rate_hz,
                "a divisor of 1000 (the logs have 1 ms resolution), e.g. 100, 200, 500, 1000",
            ));
        }
        probability("design.generic_fraction", d.generic_fraction)?;
        probability("design.bom_fraction", d.bom_fraction)?;
        let longest_s = d.pre_roll_s
            + d.travel_m / (d.speeds_mm_s.iter().fold(f64::INFINITY, |a, b| a.min(*b)) / 1000.0);
        if longest_s * f64::from(d.sample_rate_hz) > 5e6 {
            return Err(SimError::invalid(
                "design",
                format!(
                    "the slowest run would last {longest_s:.0} s: more than 5 million samples per log"
                ),
            ));
        }

        // Variability and signal.
        let v = &self.variability;
        for (k, x) in [
            ("variability.kphi_log_sd", v.kphi_log_sd),
            ("variability.kc_log_sd", v.kc_log_sd),
            ("variability.n_sd", v.n_sd),
            ("variability.c_log_sd", v.c_log_sd),
            ("variability.phi_sd_deg", v.phi_sd_deg),
            ("variability.K_log_sd", v.k_log_sd),
            ("variability.slip_sd", v.slip_sd),
            ("variability.speed_rel_sd", v.speed_rel_sd),
        ] {
            finite_in(k, x, |x| (0.0..=1.0).contains(&x), "0 <= sd <= 1")?;
        }
        let s = &self.signal;
        finite_in("signal.transient_m", s.transient_m, |x| x > 0.0, "> 0")?;
        for (k, x) in [
            ("signal.noise.carriage_x_m", s.noise.carriage_x_m),
            ("signal.noise.sinkage_m", s.noise.sinkage_m),
            ("signal.noise.wheel_angle_rad", s.noise.wheel_angle_rad),
            ("signal.noise.torque_Nm", s.noise.torque_nm),
            ("signal.noise.drawbar_N", s.noise.drawbar_n),
            ("signal.spikes.floor.sinkage_m", s.spikes.floor.sinkage_m),
            ("signal.spikes.floor.torque_Nm", s.spikes.floor.torque_nm),
            ("signal.spikes.floor.drawbar_N", s.spikes.floor.drawbar_n),
            (
                "signal.lug_oscillation.sinkage_per_lug_height",
                s.lug_oscillation.sinkage_per_lug_height,
            ),
            (
                "signal.lug_oscillation.torque_rel",
                s.lug_oscillation.torque_rel,
            ),
            (
                "signal.lug_oscillation.drawbar_rel",
                s.lug_oscillation.drawbar_rel,
            ),
            (
                "signal.lug_oscillation.drawbar_abs_N",
                s.lug_oscillation.drawbar_abs_n,
            ),
        ] {
            non_negative(k, x)?;
        }
        for (k, x) in [
            (
                "signal.lug_oscillation.sinkage_phase_rad",
                s.lug_oscillation.sinkage_phase_rad,
            ),
            (
                "signal.lug_oscillation.torque_phase_rad",
                s.lug_oscillation.torque_phase_rad,
            ),
            (
                "signal.lug_oscillation.drawbar_phase_rad",
                s.lug_oscillation.drawbar_phase_rad,
            ),
        ] {
            finite_in(k, x, |_| true, "a finite angle")?;
        }
        probability("signal.spikes.rate_per_sample", s.spikes.rate_per_sample)?;
        probability("signal.dropouts.rate_per_row", s.dropouts.rate_per_row)?;
        let [lo, hi] = s.spikes.relative;
        non_negative("signal.spikes.relative[0]", lo)?;
        finite_in(
            "signal.spikes.relative[1]",
            hi,
            |x| x >= lo,
            ">= relative[0]",
        )?;

        // Runs.
        let mut runs = Vec::new();
        let n_speeds = d.speeds_mm_s.len();
        let mut index = 0u64;
        let mut generic_so_far = 0u64;
        let mut ids = std::collections::HashSet::new();
        for &state in &states {
            for &w in &wheel_order {
                for (li, &load) in d.loads_n.iter().enumerate() {
                    for (si, &slip) in d.slips.iter().enumerate() {
                        let speeds: Vec<f64> = match d.speed_plan {
                            SpeedPlan::Crossed => d.speeds_mm_s.clone(),
                            SpeedPlan::Cycled => vec![d.speeds_mm_s[(li + si) % n_speeds]],
                        };
                        for speed in speeds {
                            for rep in 1..=d.replicates {
                                index += 1;
                                let letter = match state {
                                    SoilState::Natural => 'N',
                                    SoilState::Loose => 'L',
                                };
                                let trial_id = format!(
                                    "{letter}-{}-{:03}-{:02}-{:02}-r{rep}",
                                    wheels[w].spec.id,
                                    load.round() as u32,
                                    (slip * 100.0).round() as u32,
                                    speed.round() as u32,
                                );
                                if !ids.insert(trial_id.clone()) {
                                    return Err(SimError::invalid(
                                        "design",
                                        format!(
                                            "two runs get the trial id {trial_id}: loads, slips (in %) and speeds must differ after rounding to whole N, % and mm/s"
                                        ),
                                    ));
                                }
                                // Spread generic runs evenly: run k is generic when
                                // floor(k·f) grows at k.
                                let target =
                                    ((index as f64) * d.generic_fraction + 1e-9).floor() as u64;
                                let format = if target > generic_so_far {
                                    generic_so_far = target;
                                    LogFormat::GenericV1
                                } else {
                                    LogFormat::JluDaqV1
                                };
                                let file = match format {
                                    LogFormat::JluDaqV1 => format!("{trial_id}.txt"),
                                    LogFormat::GenericV1 => format!("run-{index:04}.csv"),
                                };
                                runs.push(PlannedRun {
                                    index,
                                    trial_id,
                                    file,
                                    format,
                                    wheel: w,
                                    state,
                                    load_n: load,
                                    slip_set: slip,
                                    speed_set_mm_s: speed,
                                });
                            }
                        }
                    }
                }
            }
        }
        let n0: Vec<f64> = soils.values().map(Soil::n).collect();
        let speeds_m_s: Vec<f64> = d.speeds_mm_s.iter().map(|v| v / 1000.0).collect();
        self.truth_forms
            .check(&self.effects, &n0, &speeds_m_s)
            .map_err(|(key, value, expected)| SimError::OutOfRange {
                key,
                value,
                expected,
            })?;
        if runs.len() > 100_000 {
            return Err(SimError::invalid(
                "design",
                format!("{} runs: at most 100000", runs.len()),
            ));
        }

        let model_file = ModelFile {
            description: self.description.clone(),
            soils: soils
                .iter()
                .map(|(st, soil)| (st.as_str().to_string(), soil.params()))
                .collect(),
            stress: self.stress,
            effects: self.effects,
            states: Default::default(),
            corrections: None,
            fit: None,
        };
        Ok(Plan {
            wheels,
            soils,
            stress,
            effects,
            runs,
            model_file,
        })
    }
}

fn unique_names(key: &str, names: impl Iterator<Item = String>) -> Result<(), SimError> {
    let mut seen = std::collections::HashSet::new();
    for n in names {
        if !seen.insert(n.clone()) {
            return Err(SimError::invalid(
                key,
                format!("two tests would both be written to {n}"),
            ));
        }
    }
    Ok(())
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
