//! End-to-end tests of `soilbin plan`: the planned trials, once run (simulated) and fitted,
//! pin what they were planned for better than the same number of replicates of conditions
//! already run.

#![allow(clippy::unwrap_used)] // test helpers outside #[test] fns

use crate::common::{datasets, ok, soilbin, text};
use soilbin_fit::{Scales, StateModels, fit_wheel_runs};
use soilbin_model::{Design, EffectId};
use std::path::{Path, PathBuf};

/// A trial as PLAN.csv and `[[design.trial]]` give it: wheel, soil state, load, slip, speed.
type Trial = (String, String, f64, f64, f64);

fn campaign_text(name: &str) -> String {
    std::fs::read_to_string(datasets().join("campaigns").join(name)).unwrap()
}

/// Simulate a campaign text with a seed and ingest it into `cat`.
fn simulate_into(dir: &Path, name: &str, campaign: &str, seed: u64, cat: &Path) {
    let config = dir.join(format!("{name}.toml"));
    std::fs::write(&config, campaign).unwrap();
    let batch = dir.join(name);
    ok(&soilbin(&[
        &"simulate",
        &"--config",
        &config,
        &"--seed",
        &seed.to_string(),
        &"--out",
        &batch,
    ]));
    ok(&soilbin(&[&"ingest", &batch, &"--catalog", &cat]));
}

/// The campaign with its grid and listed trials replaced by these listed trials (wheel, state, load, slip, speed)
/// under another batch name.
fn with_trials(base: &str, name: &str, trials: &[Trial]) -> String {
    let grid = base.split("\n[[design.trial]]").next().unwrap();
    let mut out: String = grid
        .lines()
        .filter(|l| {
            ![
                "loads_N",
                "slips",
                "speeds_mm_s",
                "replicates",
                "speed_plan",
            ]
            .iter()
            .any(|k| l.starts_with(k))
        })
        .map(|l| {
            if l.starts_with("campaign = ") {
                format!("campaign = \"{name}\"\n")
            } else {
                format!("{l}\n")
            }
        })
        .collect();
    for (w, s, load, slip, speed) in trials {
        out.push_str(&format!(
            "\n[[design.trial]]\nwheel = \"{w}\"\nsoil_state = \"{s}\"\nload_N = {load:?}\nslip = {slip:?}\nspeed_mm_s = {speed:?}\n"
        ));
    }
    out
}

/// PLAN.csv's rows as (wheel, state, load, slip, speed), and its purposes.
fn read_plan(path: &Path) -> (Vec<Trial>, Vec<String>) {
    let mut r = csv::Reader::from_path(path).unwrap();
    let h: Vec<String> = r.headers().unwrap().iter().map(String::from).collect();
    assert_eq!(
        h,
        [
            "wheel",
            "soil_state",
            "load_N",
            "slip",
            "speed_mm_s",
            "purpose",
            "expected_gain",
            "gain_unit",
            "why"
        ]
    );
    let mut trials = Vec::new();
    let mut purposes = Vec::new();
    for rec in r.records() {
        let rec = rec.unwrap();
        let num = |i: usize| rec[i].parse::<f64>().unwrap();
        trials.push((
            rec[0].to_string(),
            rec[1].to_string(),
            num(2),
            num(3),
            num(4),
        ));
        purposes.push(rec[5].to_string());
        assert!(
            num(6).is_finite() && num(6) > 0.0,
            "expected_gain {}",
            &rec[6]
        );
    }
    (trials, purposes)
}

/// slip_sinkage.n1 and its standard error from the fit repeated on a catalog's runs: the fit
/// file's wheel-run problem (its parameters free, its soil held) with n1 added, from the same
/// start for every catalog compared.
fn n1_fit(cat: &Path, fit: &Path) -> (f64, f64) {
    let (_r, data) = soilbin_workflow::load_catalog(cat, &[]).unwrap();
    let runs = soilbin_workflow::from_catalog(&data).input.runs;
    let (file, set) = soilbin_workflow::model_file::read_model(fit).unwrap();
    let record = file.fit.as_ref().unwrap();
    let problem = record
        .problems
        .iter()
        .find(|p| p.problem == "effects")
        .unwrap_or_else(|| {
            record
                .problems
                .iter()
                .find(|p| p.problem == "calibration")
                .unwrap()
        });
    let mut free: Vec<&str> = problem
        .estimates
        .iter()
        .filter(|e| !e.at_bound)
        .map(|e| e.name.as_str())
        .collect();
    free.push("slip_sinkage.n1");
    let design = Design::of(runs.iter().map(|r| (&r.wheel, &r.point)));
    let start = StateModels(
        set.states()
            .map(|s| {
                let m = set.get(s).unwrap();
                let e = m
                    .effects()
                    .without(EffectId::SlipSinkage)
                    .with(EffectId::SlipSinkage.start_effect(&design));
                (s, m.with_effects(e).unwrap())
            })
            .collect(),
    );
    let f = fit_wheel_runs(
        &runs,
        &start,
        &free,
        &Scales::of(&runs),
        &Default::default(),
    )
    .unwrap();
    let n1 = f.estimates.last().unwrap();
    (n1.value, n1.std_err.unwrap())
}

/// Seeds of the whole batch over which the pinning is measured.
const SEEDS: u64 = 8;

#[test]
fn planned_trials_pin_slip_sinkage_twice_as_tightly_as_replicates() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let base = campaign_text("plan-low-slip.toml");
    let planned_cat = d.join("cat");
    simulate_into(d, "base", &base, 11, &planned_cat);
    let fit = d.join("fit.json");
    ok(&soilbin(&[
        &"fit",
        &"--catalog",
        &planned_cat,
        &"--out",
        &fit,
    ]));
    let plan = d.join("plan.csv");
    let out = ok(&soilbin(&[
        &"plan",
        &"--catalog",
        &planned_cat,
        &"--fit",
        &fit,
        &"--budget",
        &"4",
        &"--for",
        &"slip_sinkage.n1",
        &"--out",
        &plan,
    ]));
    assert!(out.contains("slip_sinkage.n1 (target)"), "{out}");
    let (trials, purposes) = read_plan(&plan);
    assert_eq!(trials.len(), 4, "{out}");
    // Inside the rig's envelope, and beyond the slips already run.
    for (_, _, load, slip, speed) in &trials {
        assert!((0.0..=100.0).contains(load) && (0.0..=0.6).contains(slip));
        assert!((0.0..=50.0).contains(speed));
    }
    assert!(trials.iter().any(|t| t.3 >= 0.3), "{trials:?}");
    assert!(
        purposes.iter().all(|p| p.starts_with("shrink ")),
        "{purposes:?}"
    );

    // Run them (simulated) over several seeds of the whole batch, beside 4 replicates of the
    // conditions already run that inform n1 most (the highest slips), and refit each time.
    let replicates: Vec<Trial> = [(30.0, 0.15), (60.0, 0.15), (90.0, 0.15), (90.0, 0.1)]
        .iter()
        .map(|&(l, s)| ("SC".to_string(), "natural".to_string(), l, s, 20.0))
        .collect();
    let planned_toml = with_trials(&base, "sim-planned", &trials);
    let replicates_toml = with_trials(&base, "sim-replicates", &replicates);
    let (mut with_plan, mut with_reps) = (Vec::new(), Vec::new());
    for seed in 0..SEEDS {
        let (p, r) = (d.join(format!("p{seed}")), d.join(format!("r{seed}")));
        simulate_into(d, &format!("bp{seed}"), &base, 100 + seed, &p);
        simulate_into(d, &format!("br{seed}"), &base, 100 + seed, &r);
        simulate_into(d, &format!("pt{seed}"), &planned_toml, 200 + seed, &p);
        simulate_into(d, &format!("rt{seed}"), &replicates_toml, 200 + seed, &r);
        with_plan.push(n1_fit(&p, &fit));
        with_reps.push(n1_fit(&r, &fit));
    }
    let median = |mut v: Vec<f64>| {
        v.sort_by(f64::total_cmp);
        (v[v.len() / 2 - 1] + v[v.len() / 2]) / 2.0
    };
    let se = |v: &[(f64, f64)]| median(v.iter().map(|x| x.1).collect());
    let spread = |v: &[(f64, f64)]| {
        let m = v.iter().map(|x| x.0).sum::<f64>() / v.len() as f64;
        (v.iter().map(|x| (x.0 - m).powi(2)).sum::<f64>() / (v.len() - 1) as f64).sqrt()
    };
    let mean = |v: &[(f64, f64)]| v.iter().map(|x| x.0).sum::<f64>() / v.len() as f64;
    let report = format!(
        "n1 over {SEEDS} seeds: planned median se {:.4}, spread {:.4}, mean {:.4}; replicates median se {:.4}, spread {:.4}, mean {:.4}",
        se(&with_plan),
        spread(&with_plan),
        mean(&with_plan),
        se(&with_reps),
        spread(&with_reps),
        mean(&with_reps)
    );
    eprintln!("{report}");
    // The repeated fit's interval is at least twice as tight with the planned trials ...
    assert!(2.0 * se(&with_plan) <= se(&with_reps), "{report}");
    // ... and that is real: the estimates themselves scatter less over the seeds, around the
    // truth (n1 = 0.4; the soil is the first batch's fit, a little off, as a real one is).
    assert!(1.5 * spread(&with_plan) < spread(&with_reps), "{report}");
    assert!((mean(&with_plan) - 0.4).abs() < 0.02, "{report}");

    // The fit repeated: with the planned trials the design identifies slip_sinkage and the fit
    // includes it; with the replicates it still cannot.
    let fit2 = d.join("fit2.json");
    ok(&soilbin(&[
        &"fit",
        &"--catalog",
        &d.join("p0"),
        &"--out",
        &fit2,
    ]));
    let fit3 = d.join("fit3.json");
    ok(&soilbin(&[
        &"fit",
        &"--catalog",
        &d.join("r0"),
        &"--out",
        &fit3,
    ]));
    let effects = |p: &PathBuf| -> Vec<String> {
        let v: serde_json::Value = serde_json::from_slice(&std::fs::read(p).unwrap()).unwrap();
        v["fit"]["effects"]
            .as_array()
            .unwrap()
            .iter()
            .map(|e| e.as_str().unwrap().to_string())
            .collect()
    };
    assert!(effects(&fit2).contains(&"slip_sinkage".to_string()));
    assert!(!effects(&fit3).contains(&"slip_sinkage".to_string()));
}

#[test]
fn refuses_a_model_file_without_a_fit_record_and_a_bad_range() {
    let dir = tempfile::tempdir().unwrap();
    let cat = dir.path().join("cat");
    ok(&soilbin(&[
        &"ingest",
        &crate::common::natural(),
        &"--catalog",
        &cat,
    ]));
    let plan = dir.path().join("plan.csv");
    let model = datasets().join("predict/lunar-model.json");
    let o = soilbin(&[
        &"plan",
        &"--catalog",
        &cat,
        &"--fit",
        &model,
        &"--budget",
        &"3",
        &"--out",
        &plan,
    ]);
    assert!(!o.status.success());
    let e = text(&o.stderr);
    assert!(
        e.contains("lunar-model.json") && e.contains("no fit record"),
        "{e}"
    );
    let o = soilbin(&[
        &"plan",
        &"--catalog",
        &cat,
        &"--fit",
        &model,
        &"--budget",
        &"3",
        &"--slips",
        &"0.5..0.2",
        &"--out",
        &plan,
    ]);
    let e = text(&o.stderr);
    assert!(e.contains("--slips") && e.contains("0.5..0.2"), "{e}");
    // A soil in Reece's form is named: the planner's parameters are a Bekker fit's.
    let reece = datasets().join("predict/lunar-reece-model.json");
    let o = soilbin(&[
        &"plan",
        &"--catalog",
        &cat,
        &"--fit",
        &reece,
        &"--budget",
        &"3",
        &"--out",
        &plan,
    ]);
    assert!(!o.status.success());
    let e = text(&o.stderr);
    assert!(e.contains("soils.loose is in Reece's form"), "{e}");
    assert!(!plan.exists());
}

/// discover's outcome for a candidate, and the final value of a coefficient (if named).
fn outcome(disc: &Path, effect: &str, coefficient: &str) -> (String, Option<f64>) {
    let v: serde_json::Value =
        serde_json::from_slice(&std::fs::read(disc.join("discovery.json")).unwrap()).unwrap();
    let c = v["candidates"]
        .as_array()
        .unwrap()
        .iter()
        .find(|c| c["effect"] == effect)
        .unwrap();
    let value = v["final"]["coefficients"]
        .as_array()
        .and_then(|cs| cs.iter().find(|c| c["name"] == coefficient))
        .and_then(|c| c["value"].as_f64());
    (c["outcome"].as_str().unwrap().to_string(), value)
}

fn discover(cat: &Path, out: &Path) {
    // The plan reads the verdicts, not the nested gap: no outer loop.
    ok(&soilbin(&[
        &"discover",
        &"--catalog",
        &cat,
        &"--outer-folds",
        &"0",
        &"--out",
        &out,
    ]));
}

#[test]
fn planned_trials_let_discover_separate_a_confounded_pair() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let base = campaign_text("plan-confounded.toml");
    let cat = d.join("cat");
    simulate_into(d, "base", &base, 1, &cat);
    let fit = d.join("fit.json");
    ok(&soilbin(&[&"fit", &"--catalog", &cat, &"--out", &fit]));
    let disc = d.join("disc");
    discover(&cat, &disc);
    // Loads and slips rise together: slip-sinkage cannot be told from a soil whose n is off.
    let (o, _) = outcome(&disc, "slip_sinkage", "slip_sinkage.n1");
    assert_eq!(o, "confounded");
    let plan = d.join("plan.csv");
    let out = ok(&soilbin(&[
        &"plan",
        &"--catalog",
        &cat,
        &"--fit",
        &fit,
        &"--discovery",
        &disc,
        &"--budget",
        &"4",
        &"--out",
        &plan,
    ]));
    let (trials, purposes) = read_plan(&plan);
    assert!(
        purposes
            .iter()
            .filter(|p| *p == "separate slip_sinkage from soil")
            .count()
            >= 2,
        "{out}"
    );
    // The same number of replicates of conditions already run, for comparison.
    let replicates: Vec<Trial> = [(30.0, 0.1), (60.0, 0.3), (75.0, 0.4), (90.0, 0.5)]
        .iter()
        .map(|&(l, s)| ("SC".to_string(), "natural".to_string(), l, s, 20.0))
        .collect();
    let planned_toml = with_trials(&base, "sim-planned", &trials);
    let replicates_toml = with_trials(&base, "sim-replicates", &replicates);
    for seed in 0..8u64 {
        let (p, r) = (d.join(format!("p{seed}")), d.join(format!("r{seed}")));
        simulate_into(d, &format!("bp{seed}"), &base, 10 + seed, &p);
        simulate_into(d, &format!("br{seed}"), &base, 10 + seed, &r);
        simulate_into(d, &format!("pt{seed}"), &planned_toml, 20 + seed, &p);
        simulate_into(d, &format!("rt{seed}"), &replicates_toml, 20 + seed, &r);
        let (dp, dr) = (d.join(format!("dp{seed}")), d.join(format!("dr{seed}")));
        discover(&p, &dp);
        discover(&r, &dr);
        // With the planned trials, discover names slip-sinkage, at its true coefficient ...
        let (o, n1) = outcome(&dp, "slip_sinkage", "slip_sinkage.n1");
        assert_eq!(o, "named", "seed {seed}");
        let n1 = n1.unwrap();
        assert!((n1 - 0.4).abs() < 0.05, "seed {seed}: n1 = {n1}");
        // ... with as many replicates, it still cannot.
        let (o, _) = outcome(&dr, "slip_sinkage", "slip_sinkage.n1");
        assert_ne!(o, "named", "seed {seed}");
    }
}
