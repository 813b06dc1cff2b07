//! Simulated batches as plain run data for the discovery: campaigns built in code, the
//! simulator's truth (every steady value from `Model::solve` of the truth, with run-to-run soil
//! scatter and slip control error), and measurement noise on the steady values.
#![allow(dead_code, clippy::unwrap_used)]

use soilbin_discover::{RunData, StateModels};
use soilbin_model::spec::EffectsSpec;
use soilbin_model::{
    Model, OperatingPoint, ShapeKind, Soil, SoilParams, SoilState, Stress, StressParams, WheelSpec,
};
use soilbin_sim::{Campaign, SimulatedBatch, simulate};
use std::path::PathBuf;

pub fn campaign_path(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join(format!("../../datasets/campaigns/{name}"))
}

fn wheel(id: &str, lugged: bool, drum: bool) -> WheelSpec {
    WheelSpec {
        id: id.into(),
        name: None,
        shape: if drum {
            ShapeKind::Drum
        } else {
            ShapeKind::Cylinder
        },
        radius_m: 0.15,
        width_m: 0.11,
        edge_radius_m: drum.then_some(0.135),
        lug_count: if lugged { 16 } else { 0 },
        lug_height_m: if lugged { 0.01 } else { 0.0 },
        lug_thickness_m: if lugged { 0.003 } else { 0.0 },
    }
}

/// A small campaign: the given wheels (ids SC, LC, SD, LD), both soil states, 2 loads, 4 slips,
/// speeds cycled through `speeds`, no effects.
pub fn small(wheels: &[&str], speeds: &[f64]) -> Campaign {
    let mut c = Campaign::from_path(&campaign_path("smoke.toml")).unwrap();
    c.campaign = "discover-test".into();
    c.effects = EffectsSpec::default();
    c.wheels = wheels
        .iter()
        .map(|id| wheel(id, id.starts_with('L'), id.ends_with('D')))
        .collect();
    c.design.wheels = None;
    c.design.soil_states = None;
    c.design.loads_n = vec![40.0, 80.0];
    c.design.slips = vec![0.1, 0.25, 0.4, 0.55];
    c.design.speeds_mm_s = speeds.to_vec();
    c.design.speed_plan = soilbin_sim::SpeedPlan::Cycled;
    c.design.travel_m = 0.1;
    c.variability.kphi_log_sd = 0.03;
    c.variability.slip_sd = 0.01;
    c
}

/// splitmix64 + Box-Muller normals.
struct Noise(u64);
impl Noise {
    fn next(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
    }
    fn normal(&mut self) -> f64 {
        let u = self.next().max(1e-300);
        let v = self.next();
        (-2.0 * u.ln()).sqrt() * (std::f64::consts::TAU * v).cos()
    }
}

/// Standard deviations of the measured steady values: sinkage 0.2 mm, drawbar pull 0.3 N,
/// torque 0.03 N·m (the steady-window means of the rig's channels with lug oscillation).
pub const NOISE: [f64; 3] = [2e-4, 0.3, 0.03];

/// The runs of a simulated batch as the discovery sees them: measured slip and speed, the
/// truth's steady values plus measurement noise.
pub fn runs_of(c: &Campaign, b: &SimulatedBatch, seed: u64) -> Vec<RunData> {
    let mut noise = Noise(seed.wrapping_mul(0x2545_F491_4F6C_DD1D) ^ 0xD15C);
    b.truth()
        .runs
        .iter()
        .map(|r| {
            let spec = c.wheels.iter().find(|w| w.id == r.wheel).unwrap();
            let state: SoilState = r.soil_state.parse().unwrap();
            RunData {
                trial_id: r.trial_id.clone(),
                // Replicates share the design load (a dead weight scatters around it).
                condition: format!(
                    "{}/{}/{}/{}/{}",
                    r.soil_state, r.wheel, r.load_set_n, r.slip_set, r.speed_set_mm_s
                ),
                wheel_id: r.wheel.clone(),
                wheel: spec.wheel().unwrap(),
                state,
                point: OperatingPoint::new(r.load_n, r.slip, r.speed_mm_s / 1000.0).unwrap(),
                sinkage_m: Some(r.sinkage_m + NOISE[0] * noise.normal()),
                drawbar_n: Some(r.drawbar_n + NOISE[1] * noise.normal()),
                torque_nm: Some(r.torque_nm + NOISE[2] * noise.normal()),
            }
        })
        .collect()
}

/// Start models: the campaign's nominal soils (as the soil tests would give them), classical,
/// a0 and a1 away from the truth.
pub fn start_models(c: &Campaign) -> StateModels {
    let stress = Stress::new(StressParams {
        a0: 0.3,
        a1: 0.2,
        b0: None,
        b1: None,
    })
    .unwrap();
    StateModels(
        c.soil_states
            .iter()
            .map(|(k, s)| {
                let p: SoilParams = s.parameters;
                (
                    k.parse::<SoilState>().unwrap(),
                    Model::classical(Soil::new(p).unwrap(), stress),
                )
            })
            .collect(),
    )
}

/// Simulate and convert.
pub fn data(c: &Campaign, seed: u64) -> Vec<RunData> {
    let b = simulate(c, seed).unwrap();
    runs_of(c, &b, seed)
}
