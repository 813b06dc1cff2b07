//! End-to-end tests of the second soil form: `soilbin fit --soil-form reece` on the example
//! batches with a density per soil state, checked against the plate files themselves and against
//! the Bekker fit of the same plates; the refusal when a density is missing.

#![allow(clippy::unwrap_used)] // test helpers outside #[test] fns

use crate::common::{copy_dir, loose, natural, ok, soilbin, text};
use soilbin_model::{ModelFile, SoilSpec};
use std::path::{Path, PathBuf};

/// Densities assumed for the test (the example batches do not record one): kg/m³.
const DENSITY: [(&str, f64); 2] = [("natural", 1600.0), ("loose", 1450.0)];

/// The example batches copied with `[soil_state.<state>] density_kg_m3` appended, ingested.
fn catalog_with_densities(dir: &Path) -> PathBuf {
    let mut args: Vec<PathBuf> = Vec::new();
    for (src, (state, rho)) in [natural(), loose()].into_iter().zip(DENSITY) {
        let dst = dir.join(state);
        copy_dir(&src, &dst);
        let toml = dst.join("batch.toml");
        let mut t = std::fs::read_to_string(&toml).unwrap();
        t.push_str(&format!(
            "\n[soil_state.{state}]\ndensity_kg_m3 = {rho:.1}\n"
        ));
        std::fs::write(&toml, t).unwrap();
        args.push(dst);
    }
    let cat = dir.join("cat");
    ok(&soilbin(&[
        &"ingest",
        &args[0],
        &args[1],
        &"--catalog",
        &cat,
    ]));
    cat
}

/// (b m, z m, p Pa) of every plate file of a batch, read here from the CSVs.
fn plate_points(batch: &Path) -> Vec<(f64, f64, f64)> {
    let mut out = Vec::new();
    for e in std::fs::read_dir(batch.join("plate")).unwrap() {
        let path = e.unwrap().path();
        let name = path.file_stem().unwrap().to_string_lossy().into_owned();
        // natural-b30 → 0.030 m
        let mm: f64 = name.rsplit("-b").next().unwrap().parse().unwrap();
        for line in std::fs::read_to_string(&path).unwrap().lines().skip(1) {
            let mut cells = line.split(',').map(|c| c.trim().parse::<f64>().unwrap());
            let (z, p) = (cells.next().unwrap(), cells.next().unwrap());
            out.push((mm / 1000.0, z, p));
        }
    }
    out
}

fn read_fit(path: &Path) -> ModelFile {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

#[test]
fn reece_fit_of_the_examples_matches_their_plates_and_bekkers_fit() {
    let dir = tempfile::tempdir().unwrap();
    let cat = catalog_with_densities(dir.path());
    let reece_path = dir.path().join("reece.json");
    let bekker_path = dir.path().join("bekker.json");
    let out = ok(&soilbin(&[
        &"fit",
        &"--catalog",
        &cat,
        &"--effects",
        &"none",
        &"--soil-form",
        &"reece",
        &"--out",
        &reece_path,
    ]));
    assert!(
        out.contains("Reece's k'c, k'phi, n (rho = 1600 kg/m^3 from [soil_state.natural], g = 9.81 m/s^2) from the plate tests"),
        "{out}"
    );
    assert!(
        out.contains("sensitivity to soil-test error (kc_prime, kphi_prime, n;"),
        "{out}"
    );
    ok(&soilbin(&[
        &"fit",
        &"--catalog",
        &cat,
        &"--effects",
        &"none",
        &"--out",
        &bekker_path,
    ]));
    let (reece, bekker) = (read_fit(&reece_path), read_fit(&bekker_path));
    assert_eq!(reece.gravity_m_s2, Some(9.81));
    let rec = reece.fit.as_ref().unwrap();
    for (state, rho) in DENSITY {
        let SoilSpec::Reece(r) = reece.soils[state] else {
            panic!("{state}: {:?}", reece.soils[state]);
        };
        let SoilSpec::Bekker(b) = bekker.soils[state] else {
            panic!("{state}: {:?}", bekker.soils[state]);
        };
        assert_eq!(r.density_kg_m3, rho);
        // The shear part is the same fit in both forms.
        assert_eq!((r.c, r.phi_deg, r.k), (b.c, b.phi_deg, b.k));
        // The record's soil is the model's, and its plate problem has Reece's parameters.
        let src = rec
            .soils
            .iter()
            .find(|s| s.soil_state.as_str() == state)
            .unwrap();
        assert_eq!(src.used, reece.soils[state]);
        let plate = rec
            .problems
            .iter()
            .find(|p| p.problem == format!("plate.{state}"))
            .unwrap();
        let names: Vec<&str> = plate.estimates.iter().map(|e| e.name.as_str()).collect();
        assert_eq!(names, ["kc_prime", "kphi_prime", "n"]);
        // Against the plate files: the Reece law fits them as well as Bekker's (log-space RMS
        // within 1.5 × and below 5 %), and at every plate width and sinkage the two laws agree
        // within 3 %.
        let batch = dir.path().join(state);
        let g = 9.81;
        let (mut sr, mut sb, mut worst, mut count) = (0.0, 0.0, 0.0f64, 0.0);
        for (w, z, p) in plate_points(&batch) {
            if z <= 0.0 || p <= 0.0 {
                continue;
            }
            let pr = (r.c * r.kc_prime + rho * g * w * r.kphi_prime) * (z / w).powf(r.n);
            let pb = (b.kc / w + b.kphi) * z.powf(b.n);
            sr += (pr / p).ln().powi(2);
            sb += (pb / p).ln().powi(2);
            worst = worst.max((pr / pb - 1.0).abs());
            count += 1.0;
        }
        let (rms_r, rms_b) = ((sr / count).sqrt(), (sb / count).sqrt());
        assert!(count > 50.0, "{state}: {count} points");
        assert!(
            rms_r < 0.05 && rms_r < 1.5 * rms_b,
            "{state}: RMS {rms_r} vs {rms_b}"
        );
        assert!(worst < 0.03, "{state}: the two laws differ by {worst}");
        // Reece's n is Bekker's (both are the slope of ln p over ln z at a fixed width).
        assert!((r.n - b.n).abs() < 0.01, "{state}: n {} vs {}", r.n, b.n);
    }
    // predict at the Moon's gravity takes γ = ρ·1.62 for the fitted Reece soils.
    let pts = dir.path().join("pts.csv");
    std::fs::write(
        &pts,
        "radius_m,width_m,shape,edge_radius_m,lug_count,lug_height_m,soil_state,load_N,slip,speed_mm_s\n0.15,0.11,cylinder,0.15,0,0,natural,9.908,0.2,15\n",
    )
    .unwrap();
    let o = soilbin(&[
        &"predict",
        &"--model",
        &reece_path,
        &"--points",
        &pts,
        &"--gravity",
        &"1.62",
        &"--out",
        &dir.path().join("moon.csv"),
    ]);
    ok(&o);
    let want = format!(
        "natural soil (Reece's form): γ = ρ·g = {:.0} N/m³",
        1600.0 * 1.62
    );
    assert!(text(&o.stderr).contains(&want), "{}", text(&o.stderr));
    // The report of the Reece fit: its classical model uses the same form, and at the Moon's
    // gravity the conversion needs no assumption.
    let rep = dir.path().join("rep");
    ok(&soilbin(&[
        &"report",
        &"--catalog",
        &cat,
        &"--fit",
        &reece_path,
        &"--gravity",
        &"1.62",
        &"--out",
        &rep,
    ]));
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(rep.join("summary.json")).unwrap()).unwrap();
    let classical = summary["classical"]["description"].as_str().unwrap();
    assert!(classical.contains("Reece's k'c, k'phi, n"), "{classical}");
    // Its stress study and sensitivities take Reece's k′φ (and k′c): no part fails for want of
    // Bekker's kphi.
    let notes = summary["notes"].to_string();
    assert!(!notes.contains("Sensitivities at"), "{notes}");
    let svg = std::fs::read_to_string(rep.join("figures/sensitivity.svg")).unwrap();
    assert!(
        svg.contains("kphi_prime") && svg.contains("kc_prime"),
        "sensitivity figure"
    );
    let basis = summary["gravity"]["basis"].as_str().unwrap();
    assert!(
        basis.contains("(Reece's form): γ = ρ·g") && !basis.contains("assumption"),
        "{basis}"
    );
}

#[test]
fn reece_without_a_density_is_refused_and_nothing_written() {
    let dir = tempfile::tempdir().unwrap();
    let cat = dir.path().join("cat");
    ok(&soilbin(&[&"ingest", &natural(), &"--catalog", &cat]));
    let out = dir.path().join("fit.json");
    let o = soilbin(&[
        &"fit",
        &"--catalog",
        &cat,
        &"--soil-form",
        &"reece",
        &"--out",
        &out,
    ]);
    assert!(!o.status.success());
    let err = text(&o.stderr);
    assert!(
        err.contains("soil state 'natural': Reece's pressure-sinkage form needs the soil's bulk density: add [soil_state.natural] density_kg_m3 = ... (kg/m^3) to batch.toml"),
        "{err}"
    );
    assert!(!err.contains("panicked"), "{err}");
    assert!(!out.exists());
    // An unknown form is refused by the flag parser, naming the forms.
    let o = soilbin(&[
        &"fit",
        &"--catalog",
        &cat,
        &"--soil-form",
        &"wong",
        &"--out",
        &out,
    ]);
    let err = text(&o.stderr);
    assert!(
        !o.status.success() && err.contains("bekker") && err.contains("reece"),
        "{err}"
    );
}

/// The value of column `name` in row `row` of a CSV text.
fn csv_value(text: &str, row: usize, name: &str) -> f64 {
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let col = header.iter().position(|h| *h == name).unwrap();
    lines
        .nth(row)
        .unwrap()
        .split(',')
        .nth(col)
        .unwrap()
        .parse()
        .unwrap()
}

#[test]
fn report_at_the_moons_gravity_draws_both_and_agrees_with_predict() {
    let dir = tempfile::tempdir().unwrap();
    let cat = dir.path().join("cat");
    ok(&soilbin(&[
        &"ingest",
        &natural(),
        &loose(),
        &"--catalog",
        &cat,
    ]));
    let fit = dir.path().join("fit.json");
    ok(&soilbin(&[
        &"fit",
        &"--catalog",
        &cat,
        &"--effects",
        &"slip_sinkage",
        &"--out",
        &fit,
    ]));
    // A gravity the soils cannot be taken to is refused before anything is written.
    let bad = dir.path().join("bad");
    let o = soilbin(&[
        &"report",
        &"--catalog",
        &cat,
        &"--fit",
        &fit,
        &"--gravity",
        &"0",
        &"--out",
        &bad,
    ]);
    let err = text(&o.stderr);
    assert!(
        !o.status.success() && err.contains("--gravity 0") && err.contains("gravity"),
        "{err}"
    );
    assert!(!bad.exists());

    let out = dir.path().join("rep");
    let stdout = ok(&soilbin(&[
        &"report",
        &"--catalog",
        &cat,
        &"--fit",
        &fit,
        &"--gravity",
        &"1.62",
        &"--out",
        &out,
    ]));
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    let g = &summary["gravity"];
    assert_eq!(g["measured_m_s2"], 9.81);
    assert_eq!(g["target_m_s2"], 1.62);
    assert!(
        g["basis"]
            .as_str()
            .unwrap()
            .contains("kc held, kphi and bulldozing's unit weight scaled"),
        "{g}"
    );
    // Each wheel × soil state of the runs has its side-by-side figure.
    for (w, s) in [
        ("SC", "natural"),
        ("LC", "natural"),
        ("SD", "natural"),
        ("LD", "natural"),
        ("SC", "loose"),
        ("LD", "loose"),
    ] {
        let id = format!("gravity-{}-{s}", w.to_lowercase());
        assert!(
            out.join("figures").join(format!("{id}.svg")).exists(),
            "{id}\n{stdout}"
        );
    }
    // Against soilbin predict, at the middle slip of every SC curve: the same mass at 9.81 and
    // at 1.62 m/s² (load · 1.62/9.81), corrected values as predict writes them.
    let mut checked = 0;
    for c in g["curves"].as_array().unwrap() {
        if c["wheel"] != "SC" {
            continue;
        }
        let k = c["slip"].as_array().unwrap().len() / 2;
        let slip = c["slip"][k].as_f64().unwrap();
        let (load, load_there) = (
            c["load_N"].as_f64().unwrap(),
            c["load_at_target_N"].as_f64().unwrap(),
        );
        assert!((load_there / load - 1.62 / 9.81).abs() < 1e-12);
        let speed = 1000.0 * c["speed_m_s"].as_f64().unwrap();
        let state = c["soil_state"].as_str().unwrap();
        for (side, load, gravity) in [
            ("measured", load, None),
            ("target", load_there, Some("1.62")),
        ] {
            let pts = dir.path().join(format!("pts-{state}-{side}-{checked}.csv"));
            std::fs::write(
                &pts,
                format!("radius_m,width_m,shape,edge_radius_m,lug_count,lug_height_m,soil_state,load_N,slip,speed_mm_s\n0.15,0.11,cylinder,0.15,0,0,{state},{load:.17},{slip:.17},{speed:.17}\n"),
            )
            .unwrap();
            let pred = dir
                .path()
                .join(format!("pred-{state}-{side}-{checked}.csv"));
            let mut args: Vec<&dyn AsRef<std::ffi::OsStr>> = vec![
                &"predict",
                &"--model",
                &fit,
                &"--points",
                &pts,
                &"--out",
                &pred,
            ];
            if let Some(g) = &gravity {
                args.push(&"--gravity");
                args.push(g);
            }
            ok(&soilbin(&args));
            let p = std::fs::read_to_string(&pred).unwrap();
            for (col, key) in [
                ("sinkage_corrected_m", "sinkage_m"),
                ("drawbar_corrected_N", "drawbar_n"),
                ("torque_corrected_Nm", "torque_nm"),
            ] {
                let want = csv_value(&p, 0, col);
                let got = c[side][k][key].as_f64().unwrap();
                assert!(
                    (got / want - 1.0).abs() < 1e-9,
                    "{state} {side} {key}: {got} vs predict {want}"
                );
            }
        }
        checked += 1;
    }
    assert!(checked >= 3, "{checked} SC curves");
    // The same mass pulls less on the Moon (its weight, and the soil's frictional strength with
    // it, are a sixth).
    let sc = g["curves"]
        .as_array()
        .unwrap()
        .iter()
        .find(|c| c["wheel"] == "SC")
        .unwrap();
    let k = sc["slip"].as_array().unwrap().len() / 2;
    assert!(
        sc["target"][k]["drawbar_n"].as_f64().unwrap()
            < sc["measured"][k]["drawbar_n"].as_f64().unwrap()
    );
}
