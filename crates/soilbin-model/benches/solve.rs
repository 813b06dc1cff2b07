//! Single-core solves per second for a smooth cylinder on lunar soil (W 20–100 N, s 0.02–0.7),
//! and the same points as one parallel batch; solves and sensitivities (8 parameters) of a
//! lugged cylinder with slip_sinkage, lug and speed on every tenth point.
//!
//! `cargo bench -p soilbin-model --bench solve`; the figures go to the README with the machine.

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use soilbin_model::*;
use std::hint::black_box;

fn model() -> Model {
    let soil = Soil::new(SoilParams {
        kc: 1400.0,
        kphi: 820_000.0,
        n: 1.0,
        c: 170.0,
        phi_deg: 35.0,
        k: 0.018,
    })
    .expect("valid soil");
    let stress = Stress::new(StressParams {
        a0: 0.4,
        a1: 0.3,
        b0: None,
        b1: None,
    })
    .expect("valid stress");
    Model::classical(soil, stress)
}

/// 1000 points on a 40 × 25 grid of load × slip.
fn points() -> Vec<OperatingPoint> {
    let mut v = Vec::new();
    for i in 0..40 {
        for j in 0..25 {
            let w = 20.0 + 80.0 * i as f64 / 39.0;
            let s = 0.02 + 0.68 * j as f64 / 24.0;
            v.push(OperatingPoint::new(w, s, 0.015).expect("valid point"));
        }
    }
    v
}

fn bench(c: &mut Criterion) {
    let model = model();
    let wheel = Wheel::cylinder(0.15, 0.11).expect("valid wheel");
    let pts = points();
    let mut g = c.benchmark_group("smooth_cylinder_lunar");
    g.throughput(Throughput::Elements(pts.len() as u64));
    g.bench_function("single_core_1000_solves", |b| {
        b.iter(|| {
            let mut acc = 0.0;
            for p in &pts {
                if let Solve::Converged(pred) = model.solve(&wheel, black_box(p)) {
                    acc += pred.sinkage_m;
                }
            }
            black_box(acc)
        })
    });
    let jobs: Vec<Job> = pts
        .iter()
        .map(|&point| Job {
            model: &model,
            wheel,
            point,
        })
        .collect();
    g.bench_function("batch_1000_solves_all_cores", |b| {
        b.iter(|| black_box(solve_batch(black_box(&jobs))))
    });
    g.finish();

    // Sensitivities of sinkage, drawbar pull and torque to the parameters a fit varies
    // (a0, a1, n, kphi, and the four coefficients of slip_sinkage, lug and speed) on a lugged
    // cylinder: one solve plus two force evaluations per parameter and two for ∂/∂z.
    let full = model
        .with_effects(
            Effects::new([
                Effect::SlipSinkage(SlipSinkage::new(0.3).expect("valid n1")),
                Effect::Lug(LugEffect::new(0.5, 0.3).expect("valid lug")),
                Effect::Speed(SpeedEffect::new(0.1, 0.015).expect("valid speed")),
            ])
            .expect("distinct effects"),
        )
        .expect("valid model");
    let lugged = Wheel::new(
        0.15,
        0.11,
        ShapeKind::Cylinder,
        None,
        Some(Lugs::new(16, 0.01, 0.003).expect("valid lugs")),
    )
    .expect("valid wheel");
    let names = [
        "a0",
        "a1",
        "n",
        "kphi",
        "slip_sinkage.n1",
        "lug.lambda",
        "lug.thrust",
        "speed.alpha",
    ];
    let few: Vec<OperatingPoint> = pts.iter().step_by(10).copied().collect();
    let mut g = c.benchmark_group("lugged_cylinder_all_effects");
    g.throughput(Throughput::Elements(few.len() as u64));
    g.bench_function("single_core_100_solves", |b| {
        b.iter(|| {
            let mut acc = 0.0;
            for p in &few {
                if let Solve::Converged(pred) = full.solve(&lugged, black_box(p)) {
                    acc += pred.sinkage_m;
                }
            }
            black_box(acc)
        })
    });
    g.bench_function("single_core_100_sensitivities_8_params", |b| {
        b.iter(|| {
            let mut acc = 0.0;
            for p in &few {
                if let Ok(s) = full.sensitivities(&lugged, black_box(p), &names) {
                    acc += s.d_sinkage_m[0];
                }
            }
            black_box(acc)
        })
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
