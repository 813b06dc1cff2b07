//! Recovery on simulated batches (soilbin-sim in memory): the truth is known, the fit must find
//! it within its stated intervals, over several seeds and both soil states.
#![allow(clippy::unwrap_used)]

use soilbin_fit::pipeline::{EffectsChoice, FitInput, FitOptions, fit_all};
use soilbin_fit::rng::Rng;
use soilbin_fit::soiltests::{fit_plate, fit_shear};
use soilbin_fit::tables::{self, mean_error};
use soilbin_fit::{
    FitError, LmOptions, RunData, Scales, StateModels, fit_wheel_runs, predict_runs,
};
use soilbin_model::fit_record::{SoilOrigin, SolverStatus};
use soilbin_model::{Model, OperatingPoint, Quantity, SoilState};
use soilbin_sim::{Campaign, SimulatedBatch, simulate};

mod common;
use common::soil_tests;
use std::collections::BTreeMap;

const WHEELS: &str = r#"
[[wheel]]
id = "SC"
name = "smooth cylinder"
shape = "cylinder"
radius_m = 0.15
width_m = 0.11

[[wheel]]
id = "LC"
name = "lugged cylinder"
shape = "cylinder"
radius_m = 0.15
width_m = 0.11
lug_count = 16
lug_height_m = 0.01
lug_thickness_m = 0.003

[[wheel]]
id = "SD"
name = "smooth drum"
shape = "drum"
radius_m = 0.15
width_m = 0.11
edge_radius_m = 0.135

[[wheel]]
id = "LD"
name = "lugged drum"
shape = "drum"
radius_m = 0.15
width_m = 0.11
edge_radius_m = 0.135
lug_count = 16
lug_height_m = 0.01
lug_thickness_m = 0.003
"#;

const SOILS: &str = r#"
[soil_states.natural.parameters]
kc = 1400.0
kphi = 820000.0
n = 1.0
c = 170.0
phi_deg = 35.0
K = 0.018

[soil_states.natural.plate_tests]
widths_m = [0.03, 0.05]
sinkage_min_m = 0.0005
sinkage_max_m = 0.03
points = 40
noise_rel = 0.02

[soil_states.natural.shear_tests]
normal_stresses_Pa = [1000.0, 2000.0, 4000.0, 8000.0]
disp_max_m = 0.04
points = 60
noise_rel = 0.013

[soil_states.loose.parameters]
kc = 1000.0
kphi = 520000.0
n = 1.1
c = 110.0
phi_deg = 32.0
K = 0.022

[soil_states.loose.plate_tests]
widths_m = [0.03, 0.05]
sinkage_min_m = 0.0005
sinkage_max_m = 0.03
points = 40
noise_rel = 0.02

[soil_states.loose.shear_tests]
normal_stresses_Pa = [1000.0, 2000.0, 4000.0, 8000.0]
disp_max_m = 0.04
points = 60
noise_rel = 0.013
"#;

const ALL_EFFECTS: &str = r#"
[effects.slip_sinkage]
n1 = 0.4

[effects.lug]
lambda = 0.5
thrust = 0.3

[effects.wheel_shape]
crown_exponent = 2.0

[effects.speed]
alpha = 0.05
v_ref_mm_s = 25.0
"#;

fn campaign(effects: &str, design: &str) -> Campaign {
    let text = format!(
        "campaign = \"fit-test\"\nsoil = \"JLU-2a\"\ndate = \"2011-05-14\"\n\n[stress]\na0 = 0.4\na1 = 0.3\n{effects}\n{WHEELS}\n{SOILS}\n{design}\n[variability]\nkphi_log_sd = 0.0\nslip_sd = 0.0\n"
    );
    Campaign::from_toml_str(&text).unwrap()
}

fn design(wheels: &str, loads: &str, slips: &str, speeds: &str) -> String {
    format!(
        "[design]\nwheels = {wheels}\nloads_N = {loads}\nslips = {slips}\nspeeds_mm_s = {speeds}\ntravel_m = 0.1\npre_roll_s = 0.5\nsample_rate_Hz = 20\n"
    )
}

/// The batch as the fit's input: the runs' true steady values plus Gaussian channel noise (seeded)
/// of `noise` × the RMS of the channel over the runs (a rig channel's noise is a fixed fraction
/// of its range, and the steady-window mean of a log keeps it absolute), the plate and shear
/// curves from the batch's files.
fn input(c: &Campaign, batch: &SimulatedBatch, noise: f64, seed: u64) -> FitInput {
    let wheels: BTreeMap<String, soilbin_model::Wheel> = c
        .wheels
        .iter()
        .map(|w| (w.id.clone(), w.wheel().unwrap()))
        .collect();
    let mut rng = Rng::new(seed);
    let t = batch.truth();
    let rms = |f: &dyn Fn(&soilbin_sim::RunTruth) -> f64| {
        (t.runs.iter().map(|r| f(r).powi(2)).sum::<f64>() / t.runs.len() as f64).sqrt()
    };
    let sd = [
        noise * rms(&|r| r.sinkage_m),
        noise * rms(&|r| r.drawbar_n),
        noise * rms(&|r| r.torque_nm),
    ];
    let runs = t
        .runs
        .iter()
        .map(|r| {
            let wheel = wheels[&r.wheel];
            let z = [rng.normal(), rng.normal(), rng.normal()];
            RunData {
                trial_id: r.trial_id.clone(),
                condition: format!(
                    "{}/{}/{}/{}/{}",
                    r.wheel, r.soil_state, r.load_n, r.slip_set, r.speed_set_mm_s
                ),
                wheel_id: r.wheel.clone(),
                wheel,
                state: r.soil_state.parse().unwrap(),
                point: OperatingPoint::new(r.load_n, r.slip, r.speed_mm_s / 1000.0).unwrap(),
                sinkage_m: Some(r.sinkage_m + sd[0] * z[0]),
                drawbar_n: Some(r.drawbar_n + sd[1] * z[1]),
                torque_nm: Some(r.torque_nm + sd[2] * z[2]),
            }
        })
        .collect();
    let (plate_tests, shear_tests) = soil_tests(batch);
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

fn truth_soil(c: &Campaign, state: SoilState) -> soilbin_model::SoilParams {
    c.soil_states[state.as_str()].parameters
}

#[test]
fn soil_parameters_recovered_with_coverage_over_seeds_and_both_states() {
    let c = campaign("", &design("[\"SC\"]", "[40.0]", "[0.2]", "[20.0]"));
    let seeds = 12u64;
    let mut inside = 0;
    let mut total = 0;
    for seed in 0..seeds {
        let batch = simulate(&c, 100 + seed).unwrap();
        let inp = input(&c, &batch, 0.0, seed);
        for state in SoilState::ALL {
            let t = truth_soil(&c, state);
            let plate = fit_plate(state, &inp.plate_tests, &LmOptions::default()).unwrap();
            let shear = fit_shear(state, &inp.shear_tests, &LmOptions::default()).unwrap();
            let n = plate.value("n").unwrap();
            let kphi = plate.value("kphi").unwrap();
            let phi = shear.value("phi_deg").unwrap();
            assert!(
                (n - t.n).abs() < 0.03,
                "{state} seed {seed}: n {n} vs {}",
                t.n
            );
            assert!(
                (kphi / t.kphi - 1.0).abs() < 0.10,
                "{state} seed {seed}: kphi {kphi}"
            );
            assert!(
                (phi - t.phi_deg).abs() < 1.0,
                "{state} seed {seed}: phi {phi}"
            );
            // Every estimate within its bounds.
            for f in [&plate, &shear] {
                for (e, b) in f.analysis.estimates.iter().zip(&f.bounds) {
                    assert!(e.value >= b.lower && e.value <= b.upper, "{e:?} {b:?}");
                }
            }
            for (f, names) in [
                (&plate, ["kc", "kphi", "n"]),
                (&shear, ["c", "phi_deg", "K"]),
            ] {
                for name in names {
                    let e = f
                        .analysis
                        .estimates
                        .iter()
                        .find(|e| e.name == name)
                        .unwrap();
                    let truth = match name {
                        "kc" => t.kc,
                        "kphi" => t.kphi,
                        "n" => t.n,
                        "c" => t.c,
                        "phi_deg" => t.phi_deg,
                        _ => t.k,
                    };
                    let (lo, hi) = e.ci95.unwrap();
                    total += 1;
                    if lo <= truth && truth <= hi {
                        inside += 1;
                    }
                }
            }
        }
    }
    // 144 intervals at 95 %: fewer than 128 inside has probability well below 0.1 %.
    assert!(
        inside * 100 >= total * 89,
        "coverage {inside}/{total} of the soil parameters' 95 % intervals"
    );
}

/// Start models: the truth's effects with their coefficients moved, soil at the truth.
fn start_models(c: &Campaign, moved: &[(&str, f64)]) -> StateModels {
    let m = c.soil_states.keys().map(|s| {
        let state: SoilState = s.parse().unwrap();
        let soil = soilbin_model::Soil::new(truth_soil(c, state)).unwrap();
        let stress = soilbin_model::Stress::new(c.stress).unwrap();
        let effects = c.effects.build().unwrap();
        let model = Model::new(soil, stress, effects).unwrap();
        (state, model.with_parameters(moved).unwrap())
    });
    StateModels(m.collect())
}

#[test]
fn stress_and_effect_coefficients_recovered_within_their_intervals_over_seeds() {
    let c = campaign(
        ALL_EFFECTS,
        &design(
            "[\"SC\", \"LC\", \"SD\", \"LD\"]",
            "[30.0, 80.0]",
            "[0.05, 0.2, 0.4, 0.6]",
            "[10.0, 40.0]",
        ),
    );
    let truth = [
        ("a0", 0.4),
        ("a1", 0.3),
        ("slip_sinkage.n1", 0.4),
        ("lug.lambda", 0.5),
        ("lug.thrust", 0.3),
        ("wheel_shape.crown_exponent", 2.0),
        ("speed.alpha", 0.05),
    ];
    let free: Vec<&str> = truth.iter().map(|t| t.0).collect();
    let moved: Vec<(&str, f64)> = truth.iter().map(|&(n, v)| (n, v * 0.8)).collect();
    let batch = simulate(&c, 7).unwrap();
    let mut inside = 0;
    let mut total = 0;
    for seed in 0..6 {
        let inp = input(&c, &batch, 0.01, seed);
        let start = start_models(&c, &moved);
        let fit = fit_wheel_runs(
            &inp.runs,
            &start,
            &free,
            &Scales::of(&inp.runs),
            &LmOptions::default(),
        )
        .unwrap();
        assert_eq!(fit.stats.status, SolverStatus::Converged, "seed {seed}");
        for ((e, (name, t)), b) in fit.estimates.iter().zip(truth).zip(&fit.bounds) {
            assert_eq!(e.name, name);
            assert!(e.value >= b.lower && e.value <= b.upper, "{e:?}");
            let (lo, hi) = e
                .ci95
                .unwrap_or_else(|| panic!("{name} has no interval: {e:?}"));
            // Far off would mean a wrong fit, not an unlucky draw.
            assert!(
                (e.value - t).abs() < 6.0 * e.std_err.unwrap(),
                "seed {seed} {e:?} vs {t}"
            );
            total += 1;
            if lo <= t && t <= hi {
                inside += 1;
            } else {
                eprintln!("seed {seed}: {name} = {} [{lo}, {hi}] misses {t}", e.value);
            }
        }
        // The linear constraint a0 + a1 <= 1 holds.
        assert!(fit.estimates[0].value + fit.estimates[1].value <= 1.0 + 1e-12);
    }
    // 42 intervals at 95 %: fewer than 36 inside has probability below 1 %.
    assert!(inside >= 36, "coverage {inside}/{total}");
}

#[test]
fn corrections_cut_the_classical_error_on_held_out_runs() {
    let c = campaign(
        ALL_EFFECTS,
        &design(
            "[\"SC\", \"LC\", \"SD\", \"LD\"]",
            "[30.0, 60.0, 90.0]",
            "[0.05, 0.15, 0.3, 0.45, 0.6]",
            "[25.0]",
        ),
    );
    let batch = simulate(&c, 3).unwrap();
    let all = input(&c, &batch, 0.01, 5);
    // Split by condition: alternate conditions go to the fit and to the held-out half.
    let mut conds: Vec<String> = all.runs.iter().map(|r| r.condition.clone()).collect();
    conds.sort();
    conds.dedup();
    let held: Vec<&String> = conds.iter().skip(1).step_by(2).collect();
    let (test, train): (Vec<RunData>, Vec<RunData>) = all
        .runs
        .iter()
        .cloned()
        .partition(|r| held.contains(&&r.condition));
    let inp = FitInput {
        runs: train,
        ..all.clone()
    };
    let opts = FitOptions {
        effects: EffectsChoice::None,
        sensitivity_samples: 40,
        ..FitOptions::default()
    };
    let out = fit_all(&inp, &opts).unwrap();
    let (corr, _) = out.corrections.as_ref().unwrap();
    let solves = predict_runs(&test, &out.fitted);
    let classical = tables::quads(&solves);
    let corrected = tables::corrected(&test, &solves, corr);
    for (q, name) in [
        (Quantity::Sinkage, "sinkage"),
        (Quantity::RollingResistance, "rolling resistance"),
        (Quantity::Torque, "torque"),
    ] {
        let before = mean_error(&test, &classical, q);
        let after = mean_error(&test, &corrected, q);
        assert!(
            after < before,
            "{name}: held-out error {after} not below {before}"
        );
    }
    // Sinkage is where the classical model misses most (slip sinkage, drum shape).
    let before = mean_error(&test, &classical, Quantity::Sinkage);
    let after = mean_error(&test, &corrected, Quantity::Sinkage);
    assert!(after < 0.6 * before, "sinkage held-out {after} vs {before}");
    // The error table of the record shows the cut in-sample too.
    let rec = out.record().unwrap();
    let rows: Vec<_> = rec
        .error_tables
        .iter()
        .filter(|r| r.quantity == Quantity::Sinkage)
        .collect();
    assert_eq!(rows.len(), 8, "4 wheels x 2 states");
    let mean_c: f64 = rows.iter().map(|r| r.classical_mean).sum::<f64>() / 8.0;
    let mean_k: f64 = rows.iter().map(|r| r.corrected_mean.unwrap()).sum::<f64>() / 8.0;
    assert!(mean_k < mean_c);
    // The slip factors are non-decreasing over the data's slips.
    for f in [&corr.sinkage, &corr.torque, &corr.rolling_resistance] {
        let d = |s: f64| {
            f.slip
                .iter()
                .enumerate()
                .map(|(k, c)| (k + 1) as f64 * c * s.powi(k as i32))
                .sum::<f64>()
        };
        for i in 0..=20 {
            let s = 0.05 + 0.55 * i as f64 / 20.0;
            assert!(d(s) >= -1e-6, "slip factor decreasing at {s}: {f:?}");
        }
    }
    // The file round-trips and builds.
    let json = serde_json::to_string(&out.model_file).unwrap();
    let back: soilbin_model::ModelFile = serde_json::from_str(&json).unwrap();
    assert_eq!(back, out.model_file);
    back.build().unwrap();
}

#[test]
fn ill_posed_designs_give_clear_messages() {
    let c = campaign("", &design("[\"SC\"]", "[40.0]", "[0.2]", "[20.0]"));
    let batch = simulate(&c, 1).unwrap();
    let inp = input(&c, &batch, 0.01, 1);
    // One plate width.
    let mut one = inp.clone();
    one.plate_tests.retain(|p| p.plate_width_m == 0.03);
    let e = fit_all(&one, &FitOptions::default()).unwrap_err();
    assert!(
        matches!(
            e,
            FitError::OnePlateWidth {
                state: SoilState::Natural,
                ..
            }
        ),
        "{e}"
    );
    assert!(
        e.to_string().contains("one plate width only (0.03 m)"),
        "{e}"
    );
    // No soil data at all for a state.
    let mut none = inp.clone();
    none.plate_tests.retain(|p| p.state != SoilState::Loose);
    let e = fit_all(&none, &FitOptions::default()).unwrap_err();
    assert_eq!(
        e,
        FitError::NoPlateData {
            state: SoilState::Loose
        }
    );
    // One slip: slip_sinkage cannot be asked for.
    let opts = FitOptions {
        effects: "slip_sinkage".parse().unwrap(),
        ..FitOptions::default()
    };
    let e = fit_all(&inp, &opts).unwrap_err();
    assert_eq!(
        e.to_string(),
        "effect 'slip_sinkage' cannot be identified from this data: the slip takes 1 level spanning 0.00: run at least 3 slips spanning 0.15"
    );
    // A lug effect without lugged wheels.
    let opts = FitOptions {
        effects: "lug".parse().unwrap(),
        ..FitOptions::default()
    };
    assert!(
        fit_all(&inp, &opts)
            .unwrap_err()
            .to_string()
            .contains("no lugged wheel")
    );
    // One slip with a0 and a1 free: a singular design, flagged as not identifiable.
    let out = fit_all(
        &inp,
        &FitOptions {
            effects: EffectsChoice::None,
            corrections: false,
            sensitivity_samples: 10,
            ..FitOptions::default()
        },
    )
    .unwrap();
    let rec = out.record().unwrap();
    let cal = rec
        .problems
        .iter()
        .find(|p| p.problem == "calibration")
        .unwrap();
    assert!(cal.estimates.iter().any(|e| !e.identifiable), "{cal:?}");
    assert!(
        rec.warnings.iter().any(|w| w.contains("not identifiable")),
        "{:?}",
        rec.warnings
    );
    // Unknown effect id.
    assert!(matches!(
        "slip_sinkage,wobble".parse::<EffectsChoice>(),
        Err(FitError::UnknownEffect(s)) if s == "wobble"
    ));
}

#[test]
fn given_soil_parameters_are_used_when_tests_are_missing_and_reported_beside_fitted_ones() {
    let c = campaign(
        "",
        &design("[\"SC\"]", "[40.0, 80.0]", "[0.1, 0.3]", "[20.0]"),
    );
    let batch = simulate(&c, 2).unwrap();
    let mut inp = input(&c, &batch, 0.01, 2);
    // Loose: given only (its tests removed); natural: tests and given values.
    inp.plate_tests.retain(|p| p.state == SoilState::Natural);
    inp.shear_tests.retain(|p| p.state == SoilState::Natural);
    let loose = truth_soil(&c, SoilState::Loose);
    let natural_given = soilbin_model::SoilParams {
        n: 0.9,
        ..truth_soil(&c, SoilState::Natural)
    };
    inp.given = vec![
        (SoilState::Loose, loose),
        (SoilState::Natural, natural_given),
    ];
    let opts = FitOptions {
        effects: EffectsChoice::None,
        sensitivity_samples: 20,
        ..FitOptions::default()
    };
    let out = fit_all(&inp, &opts).unwrap();
    let rec = out.record().unwrap();
    let src = |s: SoilState| rec.soils.iter().find(|x| x.soil_state == s).unwrap();
    assert_eq!(src(SoilState::Loose).source, SoilOrigin::Given);
    assert_eq!(
        src(SoilState::Loose).used,
        soilbin_model::SoilSpec::Bekker(loose)
    );
    assert_eq!(
        src(SoilState::Natural).source,
        SoilOrigin::FittedBesideGiven
    );
    let plate = rec
        .problems
        .iter()
        .find(|p| p.problem == "plate.natural")
        .unwrap();
    let n = plate.estimates.iter().find(|e| e.name == "n").unwrap();
    assert_eq!(n.given, Some(0.9));
    assert!(
        (n.value - 1.0).abs() < 0.03,
        "the fitted value is used: {}",
        n.value
    );
    assert_eq!(src(SoilState::Natural).used.n(), n.value);
    assert!(!rec.problems.iter().any(|p| p.problem == "plate.loose"));
    assert!(
        rec.warnings
            .iter()
            .any(|w| w.contains("'loose': no plate tests"))
    );
    // The model file carries the given loose soil exactly.
    assert_eq!(
        out.model_file.soils["loose"],
        soilbin_model::SoilSpec::Bekker(loose)
    );
}

#[test]
fn bootstrap_intervals_are_seeded_and_agree_with_the_jacobian_ones() {
    let c = campaign(
        "",
        &design(
            "[\"SC\", \"SD\"]",
            "[30.0, 60.0, 90.0]",
            "[0.05, 0.2, 0.4, 0.6]",
            "[20.0]",
        ),
    );
    let batch = simulate(&c, 4).unwrap();
    let inp = input(&c, &batch, 0.01, 4);
    let opts = FitOptions {
        effects: EffectsChoice::None,
        corrections: false,
        bootstrap: 40,
        seed: 11,
        sensitivity_samples: 10,
        ..FitOptions::default()
    };
    let a = fit_all(&inp, &opts).unwrap();
    let b = fit_all(&inp, &opts).unwrap();
    assert_eq!(a.model_file, b.model_file, "same seed, same file");
    let rec = a.record().unwrap();
    let cal = rec
        .problems
        .iter()
        .find(|p| p.problem == "calibration")
        .unwrap();
    for e in &cal.estimates {
        let [blo, bhi] = e.bootstrap_ci95.unwrap();
        let [lo, hi] = e.ci95.unwrap();
        assert!(blo <= e.value && e.value <= bhi, "{e:?}");
        let ratio = (bhi - blo) / (hi - lo);
        assert!(
            (0.3..3.0).contains(&ratio),
            "{}: bootstrap/Jacobian width {ratio}",
            e.name
        );
    }
    let other = fit_all(&inp, &FitOptions { seed: 12, ..opts }).unwrap();
    let o = other.record().unwrap();
    assert_ne!(
        o.problems
            .iter()
            .find(|p| p.problem == "calibration")
            .unwrap()
            .estimates[0]
            .bootstrap_ci95,
        cal.estimates[0].bootstrap_ci95,
        "another seed draws other resamples"
    );
}

#[test]
fn whole_fit_with_fitted_soil_covers_the_truth_with_soil_error_propagated() {
    let c = campaign(
        ALL_EFFECTS,
        &design(
            "[\"SC\", \"LC\", \"SD\", \"LD\"]",
            "[30.0, 80.0]",
            "[0.05, 0.2, 0.4, 0.6]",
            "[10.0, 25.0, 40.0]",
        ),
    );
    let truth = [
        ("a0", 0.4),
        ("a1", 0.3),
        ("slip_sinkage.n1", 0.4),
        ("lug.lambda", 0.5),
        ("lug.thrust", 0.3),
        ("wheel_shape.crown_exponent", 2.0),
        ("speed.alpha", 0.05),
    ];
    let opts = FitOptions {
        effects: "slip_sinkage,lug,wheel_shape,speed".parse().unwrap(),
        corrections: false,
        sensitivity_samples: 10,
        ..FitOptions::default()
    };
    let mut inside = 0;
    let mut total = 0;
    for seed in 0..6 {
        // Each seed: new soil-test noise and new run noise.
        let batch = simulate(&c, 40 + seed).unwrap();
        let inp = input(&c, &batch, 0.01, seed);
        let out = fit_all(&inp, &opts).unwrap();
        let rec = out.record().unwrap();
        let eff = rec
            .problems
            .iter()
            .find(|p| p.problem == "effects")
            .unwrap();
        assert!(eff.residual.contains("soil-test covariance propagated"));
        for (name, t) in truth {
            let e = eff.estimates.iter().find(|e| e.name == name).unwrap();
            let [lo, hi] = e.ci95.unwrap();
            total += 1;
            if lo <= t && t <= hi {
                inside += 1;
            } else {
                eprintln!("seed {seed}: {name} = {} [{lo}, {hi}] misses {t}", e.value);
            }
            // Every value within the bounds the fit used.
            assert!(e.lower.is_none_or(|l| e.value >= l) && e.upper.is_none_or(|u| e.value <= u));
        }
    }
    // 42 intervals at 95 %: fewer than 36 inside has probability below 1 %.
    assert!(inside >= 36, "coverage {inside}/{total}");
}

#[test]
fn an_iteration_limit_is_a_stated_warning() {
    let c = campaign(
        "",
        &design("[\"SC\"]", "[40.0, 80.0]", "[0.1, 0.3, 0.5]", "[20.0]"),
    );
    let batch = simulate(&c, 6).unwrap();
    let inp = input(&c, &batch, 0.01, 6);
    let opts = FitOptions {
        effects: EffectsChoice::None,
        corrections: false,
        sensitivity_samples: 10,
        lm: LmOptions {
            max_iterations: 1,
            ..LmOptions::default()
        },
        ..FitOptions::default()
    };
    let out = fit_all(&inp, &opts).unwrap();
    let rec = out.record().unwrap();
    let cal = rec
        .problems
        .iter()
        .find(|p| p.problem == "calibration")
        .unwrap();
    assert_eq!(cal.stats.status, SolverStatus::IterationLimit);
    assert!(
        rec.warnings.iter().any(|w| w
            .starts_with("calibration: the Levenberg-Marquardt iteration stopped at its limit")),
        "{:?}",
        rec.warnings
    );
}

#[test]
fn lugs_only_on_the_drum_are_confounded_with_its_shape_and_the_fit_says_so() {
    // A smooth cylinder and a lugged drum: each of lug and wheel_shape has a reference wheel, so
    // both are fitted, but every lugged wheel is the drum.
    let c = campaign(
        ALL_EFFECTS,
        &design(
            "[\"SC\", \"LD\"]",
            "[40.0, 80.0]",
            "[0.1, 0.3, 0.5]",
            "[25.0]",
        ),
    );
    let batch = simulate(&c, 12).unwrap();
    let inp = input(&c, &batch, 0.01, 12);
    let opts = FitOptions {
        effects: "lug,wheel_shape".parse().unwrap(),
        corrections: false,
        sensitivity_samples: 10,
        ..FitOptions::default()
    };
    let out = fit_all(&inp, &opts).unwrap();
    let rec = out.record().unwrap();
    let pair = rec
        .confounded
        .iter()
        .find(|p| {
            let mut ab = [p.a.as_str(), p.b.as_str()];
            ab.sort();
            ab == ["lug", "wheel_shape"]
        })
        .unwrap_or_else(|| panic!("{:?}", rec.confounded));
    assert!(pair.cos > 0.95, "{pair:?}");
    assert!(
        rec.warnings
            .iter()
            .any(|w| w.contains("lug and wheel_shape cannot be told apart")),
        "{:?}",
        rec.warnings
    );
    // With a lugged cylinder beside them the two are told apart.
    let c = campaign(
        ALL_EFFECTS,
        &design(
            "[\"SC\", \"LC\", \"LD\"]",
            "[40.0, 80.0]",
            "[0.1, 0.3, 0.5]",
            "[25.0]",
        ),
    );
    let batch = simulate(&c, 12).unwrap();
    let out = fit_all(&input(&c, &batch, 0.01, 12), &opts).unwrap();
    assert!(out.record().unwrap().confounded.is_empty());
}

#[test]
fn more_parameters_than_conditions_and_active_constraints_are_warned() {
    // Three runs (three conditions) and every effect the design allows plus a0, a1.
    let c = campaign(
        ALL_EFFECTS,
        &design("[\"SC\", \"LC\"]", "[40.0]", "[0.1, 0.3, 0.5]", "[25.0]"),
    );
    let batch = simulate(&c, 4).unwrap();
    let mut inp = input(&c, &batch, 0.01, 4);
    inp.runs
        .retain(|r| r.wheel_id == "LC" && r.state == SoilState::Natural);
    assert_eq!(inp.runs.len(), 3);
    let opts = FitOptions {
        effects: "slip_sinkage".parse().unwrap(),
        corrections: false,
        sensitivity_samples: 10,
        ..FitOptions::default()
    };
    let rec = fit_all(&inp, &opts).unwrap().model_file.fit.unwrap();
    assert!(
        rec.warnings.iter().any(|w| w.starts_with(
            "effects: 3 free parameters from 3 test conditions: the fit can pass through every one"
        )),
        "{:?}",
        rec.warnings
    );
}

/// The per-state rule ([`soilbin_fit::per_state`]): with slip_sinkage's n1 = 0.15 in natural
/// and 0.55 in loose soil the fit fits n1 per state, each within 0.1 of its truth, and keeps
/// a0, a1 and the lugs shared; with one n1 for both states nothing is split. The model file
/// carries the per-state values in `states`, and `--per-state shared` fits one n1.
#[test]
fn coefficients_that_differ_between_soil_states_are_fitted_per_state_and_only_then() {
    let shared_fx =
        "[effects.slip_sinkage]\nn1 = 0.35\n\n[effects.lug]\nlambda = 0.5\nthrust = 0.3\n";
    let lug_only = "[effects.lug]\nlambda = 0.5\nthrust = 0.3\n";
    let d = design(
        "[\"SC\", \"LC\"]",
        "[30.0, 80.0]",
        "[0.05, 0.2, 0.4, 0.6]",
        "[25.0]",
    );
    let shared = campaign(shared_fx, &d);
    let mut split = campaign(lug_only, &d);
    let truth = [("natural", 0.15), ("loose", 0.55)];
    for (state, n1) in truth {
        let mut e = split.effects;
        e.slip_sinkage = Some(soilbin_model::spec::SlipSinkageSpec { n1 });
        split.soil_states.get_mut(state).unwrap().effects = Some(e);
    }
    let opts = FitOptions {
        effects: "slip_sinkage,lug".parse().unwrap(),
        corrections: false,
        sensitivity_samples: 10,
        ..FitOptions::default()
    };
    for seed in 0..4 {
        let batch = simulate(&split, 60 + seed).unwrap();
        let inp = input(&split, &batch, 0.01, seed);
        let out = fit_all(&inp, &opts).unwrap();
        let rec = out.record().unwrap();
        let group = |g: &str| rec.per_state.iter().find(|p| p.group == g).unwrap();
        assert!(group("slip_sinkage").per_state, "{:#?}", rec.per_state);
        assert!(group("slip_sinkage").p_value.unwrap() < 0.001);
        assert!(!group("stress").per_state, "{:#?}", rec.per_state);
        assert!(!group("lug").per_state, "{:#?}", rec.per_state);
        let eff = rec
            .problems
            .iter()
            .find(|p| p.problem == "effects")
            .unwrap();
        for (state, n1) in truth {
            let name = format!("slip_sinkage.n1[{state}]");
            let e = eff.estimates.iter().find(|e| e.name == name).unwrap();
            assert!(
                (e.value - n1).abs() < 0.1,
                "seed {seed}: {name} = {}",
                e.value
            );
            // The model file: the state's own effects.
            let own = out.model_file.states[state].effects.unwrap();
            assert!((own.slip_sinkage.unwrap().n1 - e.value).abs() < 1e-12);
        }
        assert!(eff.estimates.iter().any(|e| e.name == "a0"));

        let batch = simulate(&shared, 60 + seed).unwrap();
        let inp = input(&shared, &batch, 0.01, seed);
        let out = fit_all(&inp, &opts).unwrap();
        let rec = out.record().unwrap();
        assert!(
            rec.per_state.iter().all(|g| !g.per_state),
            "seed {seed}: {:#?}",
            rec.per_state
        );
        assert_eq!(rec.per_state.len(), 3);
        let eff = rec
            .problems
            .iter()
            .find(|p| p.problem == "effects")
            .unwrap();
        let n1 = eff
            .estimates
            .iter()
            .find(|e| e.name == "slip_sinkage.n1")
            .unwrap();
        assert!((n1.value - 0.35).abs() < 0.1);
        assert!(out.model_file.states.is_empty());
    }
    // Asked to share: one n1, the rule says why.
    let batch = simulate(&split, 60).unwrap();
    let inp = input(&split, &batch, 0.01, 0);
    let out = fit_all(
        &inp,
        &FitOptions {
            per_state: soilbin_fit::per_state::PerStateChoice::Shared,
            ..opts.clone()
        },
    )
    .unwrap();
    let rec = out.record().unwrap();
    assert!(
        rec.per_state
            .iter()
            .all(|g| !g.per_state && g.reason.contains("--per-state shared"))
    );
    let eff = rec
        .problems
        .iter()
        .find(|p| p.problem == "effects")
        .unwrap();
    assert!(eff.estimates.iter().any(|e| e.name == "slip_sinkage.n1"));
}
