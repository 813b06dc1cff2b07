//! The fit's two speed targets (issue 8):
//! - one correction-factor QP (Clarabel, normal-equation form, monotone slip rows) on 10,000
//!   runs: target < 50 ms;
//! - the whole library fit of the 168-run campaign datasets/campaigns/full-168.toml (plate and
//!   shear fits of both states, calibration, every identifiable effect, three correction QPs,
//!   error tables, Monte Carlo sensitivity): target < 5 s.
//!
//! `cargo bench -p soilbin-fit --bench fit`; the figures go to the README with the machine.

use criterion::{Criterion, criterion_group, criterion_main};
use soilbin_fit::corrections::{CorrectionOptions, CorrectionPoint, fit_correction};
use soilbin_fit::pipeline::{FitInput, FitOptions, fit_all};
use soilbin_fit::rng::Rng;
use soilbin_fit::{PlateData, RunData, ShearData};
use soilbin_model::{
    CorrectionFactor, Lugs, OperatingPoint, Quantity, ShapeKind, SoilState, Wheel,
};
use std::collections::BTreeMap;
use std::hint::black_box;
use std::path::Path;

fn wheels() -> Vec<Wheel> {
    let lugs = Some(Lugs::new(16, 0.01, 0.003).expect("valid lugs"));
    vec![
        Wheel::cylinder(0.15, 0.11).expect("valid wheel"),
        Wheel::new(0.15, 0.11, ShapeKind::Cylinder, None, lugs).expect("valid wheel"),
        Wheel::new(0.15, 0.11, ShapeKind::Drum, Some(0.135), None).expect("valid wheel"),
        Wheel::new(0.15, 0.11, ShapeKind::Drum, Some(0.135), lugs).expect("valid wheel"),
    ]
}

fn correction_qp(c: &mut Criterion) {
    let ws = wheels();
    let truth = CorrectionFactor {
        level: [("natural".into(), 0.1), ("loose".into(), -0.05)].into(),
        slip: vec![0.8, -0.3],
        shape: vec![1.5],
        lug: vec![2.0],
    };
    let mut rng = Rng::new(1);
    let pts: Vec<CorrectionPoint<'_>> = (0..10_000)
        .map(|i| {
            let w = &ws[i % 4];
            let state = SoilState::ALL[(i / 4) % 2];
            let s = 0.02 + 0.68 * rng.uniform();
            let classical = 0.005 + 0.02 * rng.uniform();
            CorrectionPoint {
                state,
                wheel: w,
                slip: s,
                classical,
                measured: classical * truth.factor(state, w, s) * (1.0 + 0.02 * rng.normal()),
            }
        })
        .collect();
    let opts = CorrectionOptions::default();
    c.bench_function("correction QP, 10000 runs", |b| {
        b.iter(|| fit_correction(Quantity::Sinkage, black_box(&pts), &opts).expect("fit"))
    });
}

fn csv(text: &[u8]) -> (Vec<f64>, Vec<f64>) {
    String::from_utf8_lossy(text)
        .lines()
        .skip(1)
        .filter_map(|l| {
            let mut it = l.split(',');
            Some((
                it.next()?.parse::<f64>().ok()?,
                it.next()?.parse::<f64>().ok()?,
            ))
        })
        .unzip()
}

/// The simulated 168-run campaign as the fit's input (true steady values plus 1 % channel noise).
fn input_168() -> FitInput {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../datasets/campaigns/full-168.toml");
    let c = soilbin_sim::Campaign::from_path(&path).expect("campaign");
    let batch = soilbin_sim::simulate(&c, 1).expect("simulate");
    let wheels: BTreeMap<String, Wheel> = c
        .wheels
        .iter()
        .map(|w| (w.id.clone(), w.wheel().expect("wheel")))
        .collect();
    let t = batch.truth();
    let rms = |f: &dyn Fn(&soilbin_sim::RunTruth) -> f64| {
        (t.runs.iter().map(|r| f(r).powi(2)).sum::<f64>() / t.runs.len() as f64).sqrt()
    };
    let sd = [
        0.01 * rms(&|r| r.sinkage_m),
        0.01 * rms(&|r| r.drawbar_n),
        0.01 * rms(&|r| r.torque_nm),
    ];
    let mut rng = Rng::new(2);
    let runs = t
        .runs
        .iter()
        .map(|r| RunData {
            trial_id: r.trial_id.clone(),
            condition: format!("{}/{}/{}/{}", r.wheel, r.soil_state, r.load_n, r.slip_set),
            wheel_id: r.wheel.clone(),
            wheel: wheels[&r.wheel],
            state: r.soil_state.parse().expect("state"),
            point: OperatingPoint::new(r.load_n, r.slip, r.speed_mm_s / 1000.0).expect("point"),
            sinkage_m: Some(r.sinkage_m + sd[0] * rng.normal()),
            drawbar_n: Some(r.drawbar_n + sd[1] * rng.normal()),
            torque_nm: Some(r.torque_nm + sd[2] * rng.normal()),
        })
        .collect();
    let file = |p: &str| batch.file(p).map(|f| csv(&f.contents)).unwrap_or_default();
    FitInput {
        runs,
        plate_tests: t
            .plate_tests
            .iter()
            .map(|p| {
                let (z, pr) = file(&p.file);
                PlateData {
                    file: p.file.clone(),
                    state: p.soil_state.parse().expect("state"),
                    plate_width_m: p.plate_width_m,
                    sinkage_m: z,
                    pressure_pa: pr,
                }
            })
            .collect(),
        shear_tests: t
            .shear_tests
            .iter()
            .map(|s| {
                let (j, tau) = file(&s.file);
                ShearData {
                    file: s.file.clone(),
                    state: s.soil_state.parse().expect("state"),
                    normal_stress_pa: s.normal_stress_pa,
                    shear_disp_m: j,
                    shear_stress_pa: tau,
                }
            })
            .collect(),
        given: Vec::new(),
        batches: vec![c.campaign.clone()],
        densities: Vec::new(),
        gravity_m_s2: None,
    }
}

fn full_fit(c: &mut Criterion) {
    let input = input_168();
    let opts = FitOptions::default();
    let mut g = c.benchmark_group("full fit");
    g.sample_size(10);
    g.bench_function("168 runs, all effects, corrections", |b| {
        b.iter(|| fit_all(black_box(&input), &opts).expect("fit"))
    });
    g.finish();
}

criterion_group!(benches, correction_qp, full_fit);
criterion_main!(benches);
