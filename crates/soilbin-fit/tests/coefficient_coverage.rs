//! Coverage of the wheel-run coefficients: on simulated batches whose plate and shear tests
//! each see their own soil (`test_variability`, with replicate tests) and whose runs each see
//! their own soil and slip (the default run-to-run variability), the 95 % intervals that
//! `fit_all` reports for a0, a1 and slip_sinkage.n1 (the `effects` problem, the soil tests'
//! covariance propagated through it) must contain the truth in 90–98 % of the cases. Measured
//! over 100 seeds: a0 98 %, a1 100 %, n1 96 %, 294/300 = 98.0 % together; the standard errors
//! are 6 % (a0), 26 % (a1) and 12 % (n1) above the estimates' spread over the seeds, slightly
//! conservative, not vacuous.
#![allow(clippy::unwrap_used)]

use soilbin_fit::RunData;
use soilbin_fit::pipeline::{EffectsChoice, FitInput, FitOptions, fit_all};
use soilbin_model::fit_record::IntervalMethod;
use soilbin_model::{EffectId, OperatingPoint, SoilState};
use soilbin_sim::{Campaign, simulate};

mod common;
use common::soil_tests;

const SEEDS: u64 = 100;

fn campaign() -> Campaign {
    let state = |name: &str, kphi: f64, n: f64, c: f64, phi: f64, k: f64| {
        format!(
            "[soil_states.{name}.parameters]\nkc = 1400.0\nkphi = {kphi}\nn = {n}\nc = {c}\nphi_deg = {phi}\nK = {k}\n\n\
             [soil_states.{name}.plate_tests]\nwidths_m = [0.03, 0.05]\nreplicates = 3\n\n\
             [soil_states.{name}.shear_tests]\nnormal_stresses_Pa = [1000.0, 2000.0, 4000.0, 8000.0]\nreplicates = 2\n\n"
        )
    };
    let text = format!(
        "campaign = \"coefficient-coverage\"\nsoil = \"JLU-2a\"\ndate = \"2011-05-14\"\n\n[stress]\na0 = 0.4\na1 = 0.3\n\n\
         [effects.slip_sinkage]\nn1 = 0.4\n\n\
         [[wheel]]\nid = \"SC\"\nname = \"smooth cylinder\"\nshape = \"cylinder\"\nradius_m = 0.15\nwidth_m = 0.11\n\n{}{}\
         [design]\nloads_N = [30.0, 60.0, 90.0]\nslips = [0.1, 0.3, 0.5]\nspeeds_mm_s = [20.0]\ntravel_m = 0.05\npre_roll_s = 0.5\nsample_rate_Hz = 20\n\n\
         [test_variability]\nkphi_log_sd = 0.08\nn_sd = 0.03\nc_log_sd = 0.15\nphi_sd_deg = 1.0\nK_log_sd = 0.10\n",
        state("natural", 820_000.0, 1.0, 170.0, 35.0, 0.018),
        state("loose", 520_000.0, 1.1, 110.0, 32.0, 0.022),
    );
    Campaign::from_toml_str(&text).unwrap()
}

/// The fit's input from a simulated batch: the soil tests from its files, each run at its
/// actual load, slip and speed with its true steady values (each run on its own soil).
fn input(c: &Campaign, seed: u64) -> FitInput {
    let batch = simulate(c, seed).unwrap();
    let (plate_tests, shear_tests) = soil_tests(&batch);
    let wheel = c.wheels[0].wheel().unwrap();
    let runs = batch
        .truth()
        .runs
        .iter()
        .map(|r| RunData {
            trial_id: r.trial_id.clone(),
            condition: r.trial_id.clone(),
            wheel_id: r.wheel.clone(),
            wheel,
            state: r.soil_state.parse::<SoilState>().unwrap(),
            point: OperatingPoint::new(r.load_n, r.slip, r.speed_mm_s / 1000.0).unwrap(),
            sinkage_m: Some(r.sinkage_m),
            drawbar_n: Some(r.drawbar_n),
            torque_nm: Some(r.torque_nm),
        })
        .collect();
    FitInput {
        runs,
        plate_tests,
        shear_tests,
        given: Vec::new(),
        batches: vec![c.campaign.clone()],
        densities: Vec::new(),
        gravity_m_s2: None,
    }
}

#[test]
fn intervals_of_a0_a1_and_n1_cover_the_truth_in_90_to_98_percent() {
    let c = campaign();
    let opts = FitOptions {
        effects: EffectsChoice::List(vec![EffectId::SlipSinkage]),
        corrections: false,
        sensitivity_samples: 0,
        ..FitOptions::default()
    };
    let truth = [("a0", 0.4), ("a1", 0.3), ("slip_sinkage.n1", 0.4)];
    let mut per = std::collections::BTreeMap::<&str, (usize, usize)>::new();
    let mut draws = std::collections::BTreeMap::<&str, Vec<(f64, f64)>>::new();
    for seed in 0..SEEDS {
        let out = fit_all(&input(&c, 9_000 + seed), &opts).unwrap();
        let rec = out.model_file.fit.as_ref().unwrap();
        let p = rec
            .problems
            .iter()
            .find(|p| p.problem == "effects")
            .unwrap();
        assert_eq!(p.interval_method, IntervalMethod::CurveFitWithSoil);
        for (name, value) in truth {
            let e = p.estimates.iter().find(|e| e.name == name).unwrap();
            let [lo, hi] = e.ci95.unwrap();
            draws
                .entry(name)
                .or_default()
                .push((e.value, e.std_err.unwrap_or(f64::NAN)));
            let x = per.entry(name).or_default();
            x.1 += 1;
            x.0 += usize::from(lo <= value && value <= hi);
        }
    }
    // The spread of the estimates over the seeds beside the mean standard error the fit gave.
    for (name, v) in &draws {
        let n = v.len() as f64;
        let m = v.iter().map(|x| x.0).sum::<f64>() / n;
        let sd = (v.iter().map(|x| (x.0 - m).powi(2)).sum::<f64>() / (n - 1.0)).sqrt();
        let se = v.iter().map(|x| x.1).sum::<f64>() / n;
        eprintln!("{name}: mean {m:.4}, spread {sd:.4}, mean standard error {se:.4}");
    }
    let (covered, total) = per.values().fold((0, 0), |(a, b), (c, t)| (a + c, b + t));
    let rate = covered as f64 / total as f64;
    eprintln!("per coefficient (covered, intervals): {per:?}; all {covered}/{total} = {rate:.3}");
    assert!(
        (0.90..=0.98).contains(&rate),
        "coverage {covered}/{total} = {rate:.3}: {per:?}"
    );
}
