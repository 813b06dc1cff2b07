//! End-to-end tests of `soilbin fit`: simulate a campaign, ingest it, fit the catalog, and use
//! the fit file with `soilbin predict`.

#![allow(clippy::unwrap_used)] // test helpers outside #[test] fns

use soilbin_model::{ModelFile, OperatingPoint, Quantity, SoilState};
use std::path::Path;
use std::process::Command;

struct Run {
    ok: bool,
    stdout: String,
    stderr: String,
}

fn soilbin(args: &[&str]) -> Run {
    let o = Command::new(env!("CARGO_BIN_EXE_soilbin"))
        .args(args)
        .output()
        .expect("run soilbin");
    Run {
        ok: o.status.success(),
        stdout: String::from_utf8_lossy(&o.stdout).into_owned(),
        stderr: String::from_utf8_lossy(&o.stderr).into_owned(),
    }
}

/// 2 wheels × 2 soil states × 2 loads × 4 slips, all effects in the truth, soil tests for both
/// states; short, coarse logs so the test stays fast.
const CAMPAIGN: &str = r#"
campaign = "fit-e2e"
soil = "JLU-2a"
date = "2011-05-14"

[stress]
a0 = 0.4
a1 = 0.3

[effects.slip_sinkage]
n1 = 0.4

[effects.lug]
lambda = 0.5
thrust = 0.3

[[wheel]]
id = "SC"
name = "smooth cylinder"
shape = "cylinder"
radius_m = 0.15
width_m = 0.11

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

[soil_states.natural.parameters]
kc = 1400.0
kphi = 820000.0
n = 1.0
c = 170.0
phi_deg = 35.0
K = 0.018

[soil_states.natural.plate_tests]
widths_m = [0.03, 0.05]
points = 30

[soil_states.natural.shear_tests]
normal_stresses_Pa = [1000.0, 4000.0, 8000.0]
points = 40

[soil_states.loose.parameters]
kc = 1000.0
kphi = 520000.0
n = 1.1
c = 110.0
phi_deg = 32.0
K = 0.022

[soil_states.loose.plate_tests]
widths_m = [0.03, 0.05]
points = 30

[soil_states.loose.shear_tests]
normal_stresses_Pa = [1000.0, 4000.0, 8000.0]
points = 40

[design]
loads_N = [40.0, 80.0]
slips = [0.1, 0.25, 0.4, 0.6]
speeds_mm_s = [20.0]
travel_m = 0.3
pre_roll_s = 0.5
sample_rate_Hz = 50
"#;

/// Simulate and ingest the campaign into `dir/cat`; returns the catalog path.
fn catalog(dir: &Path, campaign: &str) -> std::path::PathBuf {
    let cfg = dir.join("campaign.toml");
    std::fs::write(&cfg, campaign).unwrap();
    let batch = dir.join("batch");
    let r = soilbin(&[
        "simulate",
        "--config",
        cfg.to_str().unwrap(),
        "--out",
        batch.to_str().unwrap(),
        "--seed",
        "5",
    ]);
    assert!(r.ok, "simulate: {}", r.stderr);
    let cat = dir.join("cat");
    let r = soilbin(&[
        "ingest",
        batch.to_str().unwrap(),
        "--catalog",
        cat.to_str().unwrap(),
    ]);
    assert!(r.ok, "ingest: {}", r.stderr);
    cat
}

#[test]
fn fits_a_catalog_and_predict_reproduces_the_corrected_values() {
    let dir = tempfile::tempdir().unwrap();
    let cat = catalog(dir.path(), CAMPAIGN);
    let before = dir_listing(&cat);
    let fit = dir.path().join("fit.json");
    let r = soilbin(&[
        "fit",
        "--catalog",
        cat.to_str().unwrap(),
        "--effects",
        "none",
        "--bootstrap",
        "5",
        "--seed",
        "3",
        "--out",
        fit.to_str().unwrap(),
    ]);
    assert!(r.ok, "fit: {}\n{}", r.stderr, r.stdout);
    // The catalog is only read.
    assert_eq!(dir_listing(&cat), before);
    assert!(r.stdout.contains("error table"), "{}", r.stdout);
    assert!(r.stdout.contains("[plate.natural]"), "{}", r.stdout);
    assert!(r.stdout.contains("[corrections.sinkage]"), "{}", r.stdout);
    // The printed kphi has its unit and the digits its standard error supports: the value's
    // last digit is at the se's second significant digit (cross-checked with the file).
    let kphi_line = r
        .stdout
        .lines()
        .skip_while(|l| !l.starts_with("[plate.natural]"))
        .find(|l| l.trim_start().starts_with("kphi "))
        .unwrap();
    assert!(kphi_line.contains("N/m^(n+2)"), "{kphi_line}");
    let printed: f64 = kphi_line
        .split_whitespace()
        .nth(1)
        .unwrap()
        .parse()
        .unwrap();

    let text = std::fs::read_to_string(&fit).unwrap();
    let file: ModelFile = serde_json::from_str(&text).unwrap();
    let set = file.build().unwrap();
    let rec = file.fit.as_ref().unwrap();
    assert_eq!(rec.batches, ["fit-e2e"]);
    // The gravity the runs were taken at (batch.toml's, read back through the catalog), so
    // that predict can take the fitted Bekker soils to the Moon.
    let data = soilbin_ingest::catalog::CatalogReader::open(&cat)
        .unwrap()
        .load(&[])
        .unwrap();
    assert_eq!(file.gravity_m_s2, Some(data.trials[0].gravity_m_s2));
    // Tractive efficiency per wheel × state, over the runs with a measured drawbar pull and a
    // positive measured torque (counted here from the catalog), printed in efficiency points.
    assert!(!rec.efficiency_errors.is_empty());
    for row in &rec.efficiency_errors {
        let n = data
            .trials
            .iter()
            .filter(|t| t.wheel == row.wheel && t.soil_state == row.soil_state)
            .filter(|t| t.drawbar_n.is_some() && t.torque_nm.is_some_and(|t| t > 0.0))
            .filter(|t| t.slip.is_some() && t.speed_m_s.is_some())
            .count();
        assert_eq!(row.runs, n, "{row:?}");
        assert!(row.classical_mean.unwrap() <= row.classical_worst.unwrap());
    }
    assert!(
        r.stdout
            .contains("tractive efficiency: mean / worst absolute error in efficiency points"),
        "{}",
        r.stdout
    );
    let moon = file.build_at_gravity(Some(1.62)).unwrap();
    let g0 = data.trials[0].gravity_m_s2;
    for state in SoilState::ALL {
        let (earth, there) = (
            set.get(state).unwrap().soil(),
            moon.get(state).unwrap().soil(),
        );
        assert_eq!(there.kc(), earth.kc());
        assert!((there.kphi() - earth.kphi() * 1.62 / g0).abs() <= 1e-9 * earth.kphi());
    }
    // predict at the Moon's gravity: a load that presses as hard as the fit's middle load
    // does on Earth is inside the fit's data (no extrapolation warning), the Earth load itself
    // is not; the intervals say they are the fit's, not rescaled.
    let range = &rec.ranges[0];
    let mid = |r: [f64; 2]| 0.5 * (r[0] + r[1]);
    let (load, slip, speed) = (
        mid(range.load_N),
        mid(range.slip),
        mid(range.speed_m_s) * 1e3,
    );
    let points = dir.path().join("moon-points.csv");
    std::fs::write(
        &points,
        format!(
            "radius_m,width_m,shape,edge_radius_m,lug_count,lug_height_m,soil_state,load_N,slip,speed_mm_s\n0.15,0.11,cylinder,0.15,0,0,{state},{},{slip},{speed}\n0.15,0.11,cylinder,0.15,0,0,{state},{load},{slip},{speed}\n",
            load * 1.62 / g0,
            state = range.soil_state
        ),
    )
    .unwrap();
    let r = soilbin(&[
        "predict",
        "--model",
        fit.to_str().unwrap(),
        "--points",
        points.to_str().unwrap(),
        "--out",
        dir.path().join("moon-pred.csv").to_str().unwrap(),
        "--gravity",
        "1.62",
    ]);
    assert!(r.ok, "{}", r.stderr);
    assert!(r.stderr.contains("converted by assumption"), "{}", r.stderr);
    assert!(
        r.stderr.contains("not rescaled to --gravity"),
        "{}",
        r.stderr
    );
    assert!(!r.stderr.contains("line 2:"), "{}", r.stderr);
    assert!(
        r.stderr.contains("line 3: load at the fit's gravity"),
        "{}",
        r.stderr
    );
    assert_eq!(rec.bootstrap_samples, Some(5));
    for state in SoilState::ALL {
        let so = rec.soils.iter().find(|s| s.soil_state == state).unwrap();
        // The simulator keeps the true parameters out of batch.toml when it writes soil tests.
        assert_eq!(so.source, soilbin_model::fit_record::SoilOrigin::Fitted);
        let plate = rec
            .problems
            .iter()
            .find(|p| p.problem == format!("plate.{state}"))
            .unwrap();
        let n = plate.estimates.iter().find(|e| e.name == "n").unwrap();
        let truth = if state == SoilState::Natural {
            1.0
        } else {
            1.1
        };
        assert!((n.value - truth).abs() < 0.03, "{state}: n = {}", n.value);
        assert_eq!(n.given, None);
        if state == SoilState::Natural {
            let kphi = plate.estimates.iter().find(|e| e.name == "kphi").unwrap();
            let se = kphi.std_err.unwrap();
            let step = 10f64.powi(se.log10().floor() as i32 - 1);
            assert!(
                (printed - kphi.value).abs() <= 0.5 * step + 1e-9 * kphi.value.abs(),
                "printed {printed}, value {}, se {se}",
                kphi.value
            );
            assert!(
                (printed / step - (printed / step).round()).abs() < 1e-6,
                "printed {printed} has digits below the se's second ({step}): {kphi_line}"
            );
        }
    }
    let cal = rec
        .problems
        .iter()
        .find(|p| p.problem == "calibration")
        .unwrap();
    assert!(cal.estimates.iter().all(|e| e.bootstrap_ci95.is_some()));
    assert_eq!(
        rec.error_tables.len(),
        2 * 2 * 4,
        "wheels × states × quantities"
    );
    // Constraints hold in the file: every value within the bounds the fit used, every interval
    // inside them, and each slip factor non-decreasing over the data's slips (0.1 .. 0.6).
    for p in &rec.problems {
        for e in &p.estimates {
            let lo = e.lower.unwrap_or(f64::NEG_INFINITY);
            let hi = e.upper.unwrap_or(f64::INFINITY);
            assert!(lo <= e.value && e.value <= hi, "{}: {e:?}", p.problem);
            if let Some([a, b]) = e.ci95 {
                assert!(lo <= a && b <= hi, "{}: {e:?}", p.problem);
            }
        }
    }
    let corr = file.corrections.as_ref().unwrap();
    for f in [&corr.sinkage, &corr.torque, &corr.rolling_resistance] {
        let wheel = soilbin_model::Wheel::cylinder(0.15, 0.11).unwrap();
        let mut last = f64::NEG_INFINITY;
        for i in 0..=50 {
            let v = f.ln_factor(SoilState::Natural, &wheel, 0.1 + 0.5 * i as f64 / 50.0);
            assert!(v >= last - 1e-9, "slip factor decreasing: {f:?}");
            last = v;
        }
    }
    assert_eq!(
        rec.sensitivity.len(),
        4,
        "2 states × sinkage, rolling resistance"
    );

    // Points file of every catalog run; predict with the fit file.
    let trials = dir.path().join("trials.csv");
    let r = soilbin(&[
        "trials",
        "--catalog",
        cat.to_str().unwrap(),
        "--out",
        trials.to_str().unwrap(),
    ]);
    assert!(r.ok, "trials: {}", r.stderr);
    let mut rd = csv::Reader::from_path(&trials).unwrap();
    let h: Vec<String> = rd.headers().unwrap().iter().map(String::from).collect();
    let col = |name: &str| h.iter().position(|c| c == name).unwrap();
    let points = dir.path().join("points.csv");
    let mut w = csv::Writer::from_path(&points).unwrap();
    w.write_record([
        "radius_m",
        "width_m",
        "shape",
        "edge_radius_m",
        "lug_count",
        "lug_height_m",
        "soil_state",
        "load_N",
        "slip",
        "speed_mm_s",
    ])
    .unwrap();
    let mut specs = Vec::new();
    for rec in rd.records() {
        let rec = rec.unwrap();
        let g = |n: &str| rec[col(n)].to_string();
        w.write_record([
            g("radius_m"),
            g("width_m"),
            g("shape"),
            g("edge_radius_m"),
            g("lug_count"),
            g("lug_height_m"),
            g("soil_state"),
            g("load_N"),
            g("slip"),
            g("speed_mm_s"),
        ])
        .unwrap();
        specs.push(rec);
    }
    w.flush().unwrap();
    drop(w);
    let pred = dir.path().join("pred.csv");
    let r = soilbin(&[
        "predict",
        "--model",
        fit.to_str().unwrap(),
        "--points",
        points.to_str().unwrap(),
        "--out",
        pred.to_str().unwrap(),
    ]);
    assert!(r.ok, "predict: {}", r.stderr);

    // The fit's own corrected predictions (soilbin-fit's path: predict_runs + tables::corrected)
    // equal predict's corrected columns.
    let mut rd = csv::Reader::from_path(&pred).unwrap();
    let ph: Vec<String> = rd.headers().unwrap().iter().map(String::from).collect();
    let pcol = |name: &str| {
        ph.iter()
            .position(|c| c == name)
            .unwrap_or_else(|| panic!("PRED.csv has no {name} column: {ph:?}"))
    };
    let rows: Vec<csv::StringRecord> = rd.records().map(|r| r.unwrap()).collect();
    let mut runs = Vec::new();
    for row in &rows {
        let f = |n: &str| row[pcol(n)].parse::<f64>().unwrap();
        let shape: soilbin_model::ShapeKind = row[pcol("shape")].parse().unwrap();
        let lugs = (f("lug_count") > 0.0).then(|| {
            soilbin_model::Lugs::new(f("lug_count") as u32, f("lug_height_m"), 0.0).unwrap()
        });
        let wheel = soilbin_model::Wheel::new(
            f("radius_m"),
            f("width_m"),
            shape,
            Some(f("edge_radius_m")),
            lugs,
        )
        .unwrap();
        let state: SoilState = row[pcol("soil_state")].parse().unwrap();
        runs.push(soilbin_fit::RunData {
            trial_id: String::new(),
            condition: String::new(),
            wheel_id: String::new(),
            wheel,
            state,
            point: OperatingPoint::new(f("load_N"), f("slip"), f("speed_mm_s") / 1000.0).unwrap(),
            sinkage_m: None,
            drawbar_n: None,
            torque_nm: None,
        });
    }
    let models = soilbin_fit::StateModels(
        set.states()
            .map(|s| (s, set.get(s).unwrap().clone()))
            .collect(),
    );
    let solves = soilbin_fit::predict_runs(&runs, &models);
    let own = soilbin_fit::tables::corrected(&runs, &solves, set.corrections().unwrap());
    for (i, row) in rows.iter().enumerate() {
        let q = own[i].unwrap();
        for (k, name) in [
            (0, "sinkage_corrected_m"),
            (3, "rolling_resistance_corrected_N"),
            (1, "drawbar_corrected_N"),
            (2, "torque_corrected_Nm"),
        ] {
            let v: f64 = row[pcol(name)].parse().unwrap();
            assert!(
                (v - q[k]).abs() <= 1e-9 * q[k].abs().max(1e-6),
                "row {i} {name}: predict {v} vs fit {}",
                q[k]
            );
        }
    }
}

fn dir_listing(p: &Path) -> Vec<(String, u64)> {
    let mut out = Vec::new();
    let mut stack = vec![p.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap() {
            let e = e.unwrap();
            let m = e.metadata().unwrap();
            if m.is_dir() {
                stack.push(e.path());
            } else {
                out.push((e.path().display().to_string(), m.len()));
            }
        }
    }
    out.sort();
    out
}

#[test]
fn refuses_one_plate_width_and_unknown_effects_by_name() {
    let dir = tempfile::tempdir().unwrap();
    let one_width = CAMPAIGN.replacen("widths_m = [0.03, 0.05]", "widths_m = [0.03]", 1);
    let cat = catalog(dir.path(), &one_width);
    let fit = dir.path().join("fit.json");
    let r = soilbin(&[
        "fit",
        "--catalog",
        cat.to_str().unwrap(),
        "--out",
        fit.to_str().unwrap(),
    ]);
    assert!(!r.ok);
    assert!(
        r.stderr
            .contains("soil state 'natural': the plate tests have one plate width only (0.03 m)"),
        "{}",
        r.stderr
    );
    assert!(!fit.exists(), "nothing written on a refusal");
    let r = soilbin(&[
        "fit",
        "--catalog",
        cat.to_str().unwrap(),
        "--effects",
        "lug,wobble",
        "--out",
        fit.to_str().unwrap(),
    ]);
    assert!(!r.ok);
    assert!(
        r.stderr.contains("effect 'wobble' is not an effect id"),
        "{}",
        r.stderr
    );
}

/// A summary-v1 batch from `datasets/published-like` with the drawbar-pull column emptied too:
/// sinkage only.
fn sinkage_only(dir: &Path) -> std::path::PathBuf {
    let src = root().join("datasets/published-like");
    let out = dir.join("sinkage-only");
    std::fs::create_dir_all(&out).unwrap();
    let toml = std::fs::read_to_string(src.join("batch.toml"))
        .unwrap()
        .replace("batch = \"published-like\"", "batch = \"sinkage-only\"");
    std::fs::write(out.join("batch.toml"), toml).unwrap();
    let table: Vec<String> = std::fs::read_to_string(src.join("steady-values.csv"))
        .unwrap()
        .lines()
        .enumerate()
        .map(|(i, l)| {
            if i == 0 {
                l.to_string()
            } else {
                let mut cells: Vec<&str> = l.split(',').collect();
                let last = cells.len() - 1;
                cells[last] = "";
                cells.join(",")
            }
        })
        .collect();
    std::fs::write(out.join("steady-values.csv"), table.join("\n") + "\n").unwrap();
    out
}

#[test]
fn fits_with_its_defaults_a_batch_without_torque_and_one_without_drawbar_pull() {
    let dir = tempfile::tempdir().unwrap();
    for (batch, measured) in [
        (
            root().join("datasets/published-like"),
            vec![Quantity::Sinkage, Quantity::Drawbar],
        ),
        (sinkage_only(dir.path()), vec![Quantity::Sinkage]),
    ] {
        let cat = dir.path().join(format!(
            "cat-{}",
            batch.file_name().unwrap().to_string_lossy()
        ));
        let r = soilbin(&[
            "ingest",
            batch.to_str().unwrap(),
            "--catalog",
            cat.to_str().unwrap(),
        ]);
        assert!(r.ok, "{}", r.stderr);
        let fit = cat.with_extension("fit.json");
        let r = soilbin(&[
            "fit",
            "--catalog",
            cat.to_str().unwrap(),
            "--out",
            fit.to_str().unwrap(),
        ]);
        assert!(r.ok, "{}: {}", batch.display(), r.stderr);
        let file: ModelFile =
            serde_json::from_str(&std::fs::read_to_string(&fit).unwrap()).unwrap();
        let rec = file.fit.unwrap();
        // What is not measured is said, left out of the error table, and not corrected.
        for q in [Quantity::Torque, Quantity::RollingResistance] {
            assert!(rec.not_measured.contains(&q), "{q}: {:?}", rec.not_measured);
            assert!(
                rec.corrections_not_fitted.iter().any(|n| n.quantity == q),
                "{q}"
            );
            assert!(rec.error_tables.iter().all(|e| e.quantity != q));
        }
        for q in &measured {
            assert!(rec.error_tables.iter().any(|e| e.quantity == *q), "{q}");
        }
        assert!(
            r.stdout
                .contains("corrections.torque: not fitted (torque is not measured)"),
            "{}",
            r.stdout
        );
        // The corrections file still builds and predicts.
        assert!(file.corrections.is_some());
    }
}

fn root() -> std::path::PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

#[test]
fn a_stated_soil_test_error_drives_the_sensitivity_and_bad_statements_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let cat = catalog(dir.path(), CAMPAIGN);
    let fitted = dir.path().join("fit.json");
    let stated = dir.path().join("stated.json");
    let fit = |out: &Path, extra: &[&str]| {
        let mut args = vec![
            "fit",
            "--catalog",
            cat.to_str().unwrap(),
            "--no-corrections",
            "--out",
            out.to_str().unwrap(),
        ];
        args.extend_from_slice(extra);
        soilbin(&args)
    };
    let r = fit(&fitted, &[]);
    assert!(r.ok, "{}", r.stderr);
    assert!(
        r.stdout.contains("the plate tests' covariance"),
        "{}",
        r.stdout
    );
    let example = root().join("datasets/soil-test-error.json");
    let r = fit(&stated, &["--soil-test-error", example.to_str().unwrap()]);
    assert!(r.ok, "{}", r.stderr);
    assert!(
        r.stdout
            .contains("stated at 90 % confidence: kc ± 30 %, kphi ± 16 %, n ± 0.05"),
        "{}",
        r.stdout
    );
    let sens = |p: &Path| {
        let f: ModelFile = serde_json::from_slice(&std::fs::read(p).unwrap()).unwrap();
        f.fit.unwrap().sensitivity
    };
    let (a, b) = (sens(&fitted), sens(&stated));
    assert_eq!(a.len(), b.len());
    for (x, y) in a.iter().zip(&b) {
        assert!(x.error_source.starts_with("the plate tests' covariance"));
        assert!(y.error_source.starts_with("stated at 90 %"));
        // A stated ±16 % in kphi is far more than these simulated tests' own scatter.
        assert!(
            y.rel_error_90 > x.rel_error_90,
            "{} vs {}",
            y.rel_error_90,
            x.rel_error_90
        );
    }
    // Refusals name the file and the place.
    let bad = dir.path().join("bad.json");
    let out = dir.path().join("never.json");
    std::fs::write(
        &bad,
        "{\"level\": 0.9, \"errors\": [{\"parameter\": \"n\"}]}",
    )
    .unwrap();
    let r = fit(&out, &["--soil-test-error", bad.to_str().unwrap()]);
    assert!(!r.ok);
    assert!(
        r.stderr.contains("bad.json") && r.stderr.contains("errors[0] (n): expected exactly one"),
        "{}",
        r.stderr
    );
    std::fs::write(
        &bad,
        "{\"level\": 0.9,\n \"errors\": [{\"parameter\": \"n\", \"absolute\": 0.05, \"sd\": 1}]}",
    )
    .unwrap();
    let r = fit(&out, &["--soil-test-error", bad.to_str().unwrap()]);
    assert!(!r.ok);
    assert!(
        r.stderr.contains("bad.json:2:") && r.stderr.contains("unknown field `sd`"),
        "{}",
        r.stderr
    );
    assert!(!out.exists(), "nothing written on a refusal");
}

#[test]
fn fit_discover_and_plan_on_an_empty_catalog_say_it_is_empty() {
    let dir = tempfile::tempdir().unwrap();
    let cat = dir.path().join("cat");
    let natural = root().join("datasets/2011-05-natural");
    assert!(
        soilbin(&[
            "ingest",
            natural.to_str().unwrap(),
            "--catalog",
            cat.to_str().unwrap()
        ])
        .ok
    );
    assert!(
        soilbin(&[
            "remove",
            "--catalog",
            cat.to_str().unwrap(),
            "2011-05-natural"
        ])
        .ok
    );
    let out = dir.path().join("out.json");
    for args in [
        vec![
            "fit",
            "--catalog",
            cat.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ],
        vec![
            "discover",
            "--catalog",
            cat.to_str().unwrap(),
            "--out",
            dir.path().join("d").to_str().unwrap(),
        ],
    ] {
        let r = soilbin(&args);
        assert!(!r.ok);
        assert!(
            r.stderr
                .contains("is empty: no batch has been ingested into it yet"),
            "{}: {}",
            args[0],
            r.stderr
        );
    }
    assert!(!out.exists());
}
