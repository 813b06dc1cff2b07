//! Benchmark: the discovery on the 168-run campaign (datasets/campaigns/full-168.toml: 4 wheels ×
//! 2 soil states × 3 loads × 7 slips, every effect on in the truth), from the simulator's steady
//! values in memory. Prints the wall time of each of three repetitions and what was named.
//!
//!   cargo run --release -p soilbin-discover --example bench_168
//!
//! (The end-to-end figure through the catalog, `soilbin discover` on the ingested batch, is in
//! the README.)
#![allow(clippy::unwrap_used)]

use soilbin_discover::{Options, RunData, StateModels, discover};
use soilbin_model::{Model, OperatingPoint, Soil, SoilState, Stress};
use soilbin_sim::{Campaign, simulate};
use std::path::PathBuf;
use std::time::Instant;

fn main() {
    let path =
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../datasets/campaigns/full-168.toml");
    let c = Campaign::from_path(&path).unwrap();
    let b = simulate(&c, 20110514).unwrap();
    let runs: Vec<RunData> = b
        .truth()
        .runs
        .iter()
        .map(|r| {
            let spec = c.wheels.iter().find(|w| w.id == r.wheel).unwrap();
            RunData {
                trial_id: r.trial_id.clone(),
                condition: r.trial_id.clone(),
                wheel_id: r.wheel.clone(),
                wheel: spec.wheel().unwrap(),
                state: r.soil_state.parse().unwrap(),
                point: OperatingPoint::new(r.load_n, r.slip, r.speed_mm_s / 1000.0).unwrap(),
                sinkage_m: Some(r.sinkage_m),
                drawbar_n: Some(r.drawbar_n),
                torque_nm: Some(r.torque_nm),
            }
        })
        .collect();
    let start = StateModels(
        c.soil_states
            .iter()
            .map(|(k, s)| {
                (
                    k.parse::<SoilState>().unwrap(),
                    Model::classical(Soil::new(s.parameters).unwrap(), Stress::classical()),
                )
            })
            .collect(),
    );
    for rep in 1..=3 {
        let t = Instant::now();
        let o = discover(&runs, &start, &Options::default(), &|_| {}).unwrap();
        println!(
            "run {rep}: {} runs in {:.2} s, named {:?}, held-out gap {:.3} -> {:.3}",
            runs.len(),
            t.elapsed().as_secs_f64(),
            o.report.named_effects,
            o.report.baseline.gap.combined,
            o.report.final_stage.gap.combined
        );
    }
}
