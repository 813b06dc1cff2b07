//! End-to-end tests of `soilbin predict` on the example in datasets/predict.

#![allow(clippy::unwrap_used)] // test helpers outside #[test] fns

use std::path::{Path, PathBuf};
use std::process::Command;

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

struct Run {
    ok: bool,
    stderr: String,
}

fn predict(model: &Path, points: &Path, out: &Path) -> Run {
    let o = Command::new(env!("CARGO_BIN_EXE_soilbin"))
        .args(["predict", "--model"])
        .arg(model)
        .arg("--points")
        .arg(points)
        .arg("--out")
        .arg(out)
        .output()
        .expect("run soilbin");
    Run {
        ok: o.status.success(),
        stderr: String::from_utf8_lossy(&o.stderr).into_owned(),
    }
}

fn read_csv(path: &Path) -> (Vec<String>, Vec<Vec<String>>) {
    let mut r = csv::Reader::from_path(path).unwrap();
    let h = r.headers().unwrap().iter().map(String::from).collect();
    let rows = r
        .records()
        .map(|rec| rec.unwrap().iter().map(String::from).collect())
        .collect();
    (h, rows)
}

#[test]
fn predicts_the_example_and_agrees_with_the_library() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("pred.csv");
    let data = root().join("datasets/predict");
    let run = predict(
        &data.join("lunar-model.json"),
        &data.join("points.csv"),
        &out,
    );
    assert!(run.ok, "{}", run.stderr);
    // PRED.csv is an ordinary output file, not a private (0600) temporary one: the same mode as
    // a file created plainly under the same umask (the child inherits ours).
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        let plain = dir.path().join("plain.csv");
        std::fs::write(&plain, "x").unwrap();
        let mode = |p: &Path| std::fs::metadata(p).unwrap().permissions().mode() & 0o777;
        assert_eq!(mode(&out), mode(&plain), "PRED.csv mode {:o}", mode(&out));
    }
    let (h, rows) = read_csv(&out);
    let (h_in, rows_in) = read_csv(&data.join("points.csv"));
    assert_eq!(
        &h[..h_in.len()],
        &h_in[..],
        "input columns first, unchanged"
    );
    assert_eq!(
        &h[h_in.len()..],
        [
            "sinkage_m",
            "drawbar_N",
            "torque_Nm",
            "efficiency",
            "rolling_resistance_N",
            "entry_angle_rad",
            "theta_v_rad",
            "status"
        ]
    );
    assert_eq!(rows.len(), rows_in.len());

    // The same points through the library directly.
    let file: soilbin_model::ModelFile =
        serde_json::from_str(&std::fs::read_to_string(data.join("lunar-model.json")).unwrap())
            .unwrap();
    let set = file.build().unwrap();
    for (row, input) in rows.iter().zip(&rows_in) {
        assert_eq!(&row[..input.len()], &input[..]);
        let f = |i: usize| input[i].parse::<f64>().unwrap();
        let shape: soilbin_model::ShapeKind = input[2].parse().unwrap();
        let lugs = (input[4] != "0")
            .then(|| soilbin_model::Lugs::new(input[4].parse().unwrap(), f(5), 0.0).unwrap());
        let wheel = soilbin_model::Wheel::new(f(0), f(1), shape, Some(f(3)), lugs).unwrap();
        let point = soilbin_model::OperatingPoint::new(f(7), f(8), f(9) / 1000.0).unwrap();
        let model = set.get(input[6].parse().unwrap()).unwrap();
        let p = *model.solve(&wheel, &point).converged().unwrap();
        let got = |name: &str| {
            row[h.iter().position(|c| c == name).unwrap()]
                .parse::<f64>()
                .unwrap()
        };
        assert_eq!(got("sinkage_m"), p.sinkage_m);
        assert_eq!(got("drawbar_N"), p.drawbar_n);
        assert_eq!(got("torque_Nm"), p.torque_nm);
        assert_eq!(got("theta_v_rad"), (1.0 - f(8)).acos());
        assert!((got("rolling_resistance_N") - (p.torque_nm / f(0) - p.drawbar_n)).abs() < 1e-12);
        assert_eq!(row.last().unwrap(), "converged");
        // Light wheels: millimetres to centimetres, under half the rim radius.
        assert!(
            p.sinkage_m > 0.001 && p.sinkage_m < 0.075,
            "{}",
            p.sinkage_m
        );
    }
}

#[test]
fn speed_is_converted_from_mm_per_s_once() {
    // With the speed effect at v_ref = 20 mm/s, a point at 20 mm/s must predict exactly the
    // classical values; at 40 mm/s (α > 0) more drawbar pull.
    let dir = tempfile::tempdir().unwrap();
    let model = dir.path().join("m.json");
    let classical = dir.path().join("c.json");
    let base = r#""soils": {"natural": {"kc": 1400, "kphi": 820000, "n": 1.0, "c": 170, "phi_deg": 35, "K": 0.018}}, "stress": {"a0": 0.4, "a1": 0.3}"#;
    std::fs::write(
        &model,
        format!(r#"{{{base}, "effects": {{"speed": {{"alpha": 0.1, "v_ref_mm_s": 20}}}}}}"#),
    )
    .unwrap();
    std::fs::write(&classical, format!(r#"{{{base}, "effects": {{}}}}"#)).unwrap();
    let points = dir.path().join("p.csv");
    std::fs::write(
        &points,
        "radius_m,width_m,shape,edge_radius_m,lug_count,lug_height_m,soil_state,load_N,slip,speed_mm_s\n\
         0.15,0.11,cylinder,,0,,natural,60,0.3,20\n0.15,0.11,cylinder,,0,,natural,60,0.3,40\n",
    )
    .unwrap();
    let (a, b) = (dir.path().join("a.csv"), dir.path().join("b.csv"));
    assert!(predict(&model, &points, &a).ok);
    assert!(predict(&classical, &points, &b).ok);
    let dp = |p: &Path| {
        read_csv(p)
            .1
            .iter()
            .map(|r| r[11].parse::<f64>().unwrap())
            .collect::<Vec<_>>()
    };
    let (with, without) = (dp(&a), dp(&b));
    assert!((with[0] - without[0]).abs() < 1e-9, "{with:?} {without:?}");
    assert!(with[1] > without[1] + 0.1, "{with:?} {without:?}");
}

#[test]
fn an_unbalanceable_point_gets_a_status_not_a_panic() {
    let dir = tempfile::tempdir().unwrap();
    let points = dir.path().join("p.csv");
    std::fs::write(
        &points,
        "radius_m,width_m,shape,edge_radius_m,lug_count,lug_height_m,soil_state,load_N,slip,speed_mm_s\n\
         0.15,0.11,cylinder,0.15,0,0,natural,60,0.2,15\n0.02,0.01,cylinder,0.02,0,0,natural,90000,0.2,15\n",
    )
    .unwrap();
    let out = dir.path().join("pred.csv");
    let run = predict(
        &root().join("datasets/predict/lunar-model.json"),
        &points,
        &out,
    );
    assert!(run.ok, "{}", run.stderr);
    assert!(
        run.stderr
            .contains("line 3: load 90000 N cannot be balanced"),
        "{}",
        run.stderr
    );
    let (_, rows) = read_csv(&out);
    assert_eq!(rows[0].last().unwrap(), "converged");
    assert_eq!(rows[1].last().unwrap(), "infeasible");
    assert!(
        rows[1][10..17].iter().all(|c| c.is_empty()),
        "{:?}",
        rows[1]
    );
}

/// Bad input: (points CSV body, model JSON or None for the example model, expected message part).
fn check_refusal(points: &str, model: Option<&str>, expected: &str) {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("points.csv");
    std::fs::write(&p, points).unwrap();
    let m = match model {
        Some(text) => {
            let m = dir.path().join("model.json");
            std::fs::write(&m, text).unwrap();
            m
        }
        None => root().join("datasets/predict/lunar-model.json"),
    };
    let out = dir.path().join("pred.csv");
    let run = predict(&m, &p, &out);
    assert!(!run.ok, "expected a refusal for {points:?}");
    assert!(
        run.stderr.contains(expected),
        "expected {expected:?} in: {}",
        run.stderr
    );
    assert!(
        !run.stderr.contains("panicked") && !run.stderr.contains("RUST_BACKTRACE"),
        "{}",
        run.stderr
    );
    assert!(!out.exists(), "nothing may be written on refusal");
}

const HEADER: &str = "radius_m,width_m,shape,edge_radius_m,lug_count,lug_height_m,soil_state,load_N,slip,speed_mm_s\n";

#[test]
fn refuses_bad_points_naming_file_line_and_column() {
    let cases = [
        (
            format!("{HEADER}0.15,0.11,cylinder,0.15,0,0,natural,abc,0.2,15\n"),
            "points.csv:2:8 (column load_N): expected a number, found \"abc\"",
        ),
        (
            format!(
                "{HEADER}0.15,0.11,cylinder,0.15,0,0,natural,60,0.2,15\n0.15,0.11,cylinder,0.15,0,0,natural,-5,0.2,15\n"
            ),
            "points.csv:3:8 (column load_N): load_N = -5 is out of range",
        ),
        (
            format!("{HEADER}0.15,0.11,cylinder,0.15,0,0,natural,60,1.2,15\n"),
            "points.csv:2:9 (column slip): slip = 1.2 is out of range: expected 0 <= slip < 1",
        ),
        // A spreadsheet's CRLF export with a blank line: the bad row is on line 4 of the file.
        (
            format!(
                "{}0.15,0.11,cylinder,0.15,0,0,natural,60,0.2,15\r\n\r\n0.15,0.11,cylinder,0.15,0,0,natural,60,1.2,15\r\n",
                HEADER.replace('\n', "\r\n")
            ),
            "points.csv:4:9 (column slip): slip = 1.2 is out of range",
        ),
        (
            format!("{HEADER}0,0.11,cylinder,,0,0,natural,60,0.2,15\n"),
            "points.csv:2:1 (column radius_m): radius_m = 0 is out of range",
        ),
        (
            format!("{HEADER}0.15,0.11,sphere,0.15,0,0,natural,60,0.2,15\n"),
            "points.csv:2:3 (column shape): unknown wheel shape `sphere`",
        ),
        (
            format!("{HEADER}0.15,0.11,cylinder,0.15,0,0,wet,60,0.2,15\n"),
            "points.csv:2:7 (column soil_state): unknown soil state `wet`",
        ),
        (
            format!("{HEADER}0.15,0.11,drum,0.16,0,0,natural,60,0.2,15\n"),
            "points.csv:2:4 (column edge_radius_m): edge_radius_m = 0.16",
        ),
        (
            format!("{HEADER}0.15,0.11,cylinder,0.15,0,0,natural,60,0.2\n"),
            "points.csv:2: expected 10 cells as in the header, found 9",
        ),
        (
            "radius_m,width_m,shape\n0.15,0.11,cylinder\n".to_string(),
            "points.csv:1: missing column(s) edge_radius_m, lug_count",
        ),
        (
            format!("{HEADER}0.15,0.11,cylinder,0.15,300,0.01,natural,60,0.2,15\n"),
            "points.csv:2:5 (column lug_count): lug_count = 300 is out of range",
        ),
        (
            format!("{HEADER}0.15,0.11,cylinder,0.15,0,0,natural,60,0.2,-15\n"),
            "points.csv:2:10 (column speed_mm_s): speed_mm_s = -15 is out of range: expected speed_mm_s >= 0",
        ),
        (
            format!(
                "{}slip\n0.15,0.11,cylinder,0.15,0,0,natural,60,0.2,15,0.3\n",
                HEADER.trim_end().to_string() + ","
            ),
            "points.csv:1:11 (column slip): column slip appears twice (columns 9 and 11): expected each column once",
        ),
        (String::new(), "points.csv:1: empty file"),
        (HEADER.to_string(), "no points"),
    ];
    for (points, expected) in cases {
        check_refusal(&points, None, expected);
    }
}

#[test]
fn refuses_bad_model_files_naming_the_place() {
    let row = format!("{HEADER}0.15,0.11,cylinder,0.15,0,0,natural,60,0.2,15\n");
    check_refusal(
        &row,
        Some("{\"soils\": {\n  \"natural\": {\"kc\": 1400,,}}}"),
        "model.json:2:",
    );
    check_refusal(
        &row,
        Some(
            r#"{"soils": {"natural": {"kc": 1400, "kphi": 820000, "n": 1.0, "c": 170, "phi_deg": 35, "K": 0.018}}, "stress": {"a0": 0.4, "a1": 0.3}, "effects": {"bulldozer": {}}}"#,
        ),
        "unknown field `bulldozer`",
    );
    check_refusal(
        &row,
        Some(
            r#"{"soils": {"natural": {"kc": 1400, "kphi": -5, "n": 1.0, "c": 170, "phi_deg": 35, "K": 0.018}}, "stress": {"a0": 0.4, "a1": 0.3}}"#,
        ),
        "soils.natural: kphi (N/m^(n+2)) = -5 is out of range",
    );
    // Valid for the solver, implausible for a soil: refused with the range and the unit.
    for (soil, says) in [
        (
            r#""kc": 1400, "kphi": 820, "n": 1.0, "c": 170, "phi_deg": 35, "K": 0.018"#,
            "soils.natural: kphi = 820: expected 10000 to 1000000000 N/m^(n+2) for a granular soil; was it given in kN/m^(n+2)?",
        ),
        (
            r#""kc": 1400, "kphi": 820000, "n": 1.0, "c": 170, "phi_deg": 5, "K": 0.018"#,
            "soils.natural: phi_deg = 5: expected 10 to 60 ° for a granular soil",
        ),
        (
            r#""kc": 1400, "kphi": 820000, "n": 1.0, "c": 170, "phi_deg": 35, "K": 0.5"#,
            "soils.natural: K = 0.5: expected 0.0001 to 0.2 m for a granular soil; was it given in mm?",
        ),
    ] {
        check_refusal(
            &row,
            Some(&format!(
                r#"{{"soils": {{"natural": {{{soil}}}}}, "stress": {{"a0": 0.4, "a1": 0.3}}}}"#
            )),
            says,
        );
    }
    check_refusal(
        &format!("{HEADER}0.15,0.11,cylinder,0.15,0,0,loose,60,0.2,15\n"),
        Some(
            r#"{"soils": {"natural": {"kc": 1400, "kphi": 820000, "n": 1.0, "c": 170, "phi_deg": 35, "K": 0.018}}, "stress": {"a0": 0.4, "a1": 0.3}}"#,
        ),
        "soil state loose has no parameters in the model file (it has: natural)",
    );
}

#[test]
fn refuses_a_model_file_that_is_not_utf8_with_its_position() {
    let dir = tempfile::tempdir().unwrap();
    let (m, p, out) = (
        dir.path().join("model.json"),
        dir.path().join("points.csv"),
        dir.path().join("pred.csv"),
    );
    std::fs::write(&m, b"{\"soils\": {\n  \"nat\xe9ral\": {}}}").unwrap();
    std::fs::write(
        &p,
        format!("{HEADER}0.15,0.11,cylinder,0.15,0,0,natural,60,0.2,15\n"),
    )
    .unwrap();
    let run = predict(&m, &p, &out);
    assert!(!run.ok);
    assert!(
        run.stderr
            .contains("model.json:2:7: invalid UTF-8: expected a UTF-8 JSON file"),
        "{}",
        run.stderr
    );
    assert!(!out.exists());
}

#[test]
fn unnamed_extra_columns_pass_through() {
    // A spreadsheet export often ends its header in `,,`: columns soilbin does not read pass
    // through, named or not; only a column it reads may not be given twice.
    let dir = tempfile::tempdir().unwrap();
    let (p, out) = (dir.path().join("points.csv"), dir.path().join("pred.csv"));
    std::fs::write(
        &p,
        format!(
            "{},,\n0.15,0.11,cylinder,0.15,0,0,natural,60,0.2,15,a,b\n",
            HEADER.trim_end()
        ),
    )
    .unwrap();
    let run = predict(&root().join("datasets/predict/lunar-model.json"), &p, &out);
    assert!(run.ok, "{}", run.stderr);
    let (h, rows) = read_csv(&out);
    assert_eq!(&h[10..12], ["", ""]);
    assert_eq!(&rows[0][10..12], ["a", "b"]);
}

#[test]
fn empty_cells_and_fractional_lug_counts_say_what_was_expected() {
    let cases = [
        (
            format!("{HEADER}0.15,0.11,drum,,0,0,natural,60,0.2,15\n"),
            "points.csv:2:4 (column edge_radius_m): expected the edge radius of a drum (m, less than radius_m), found an empty cell",
        ),
        (
            format!("{HEADER}0.15,0.11,cylinder,0.15,16,,natural,60,0.2,15\n"),
            "points.csv:2:6 (column lug_height_m): expected the lug height of a wheel with lug_count 16 (m), found an empty cell",
        ),
        (
            format!("{HEADER}0.15,0.11,cylinder,0.15,2.5,0.01,natural,60,0.2,15\n"),
            "points.csv:2:5 (column lug_count): expected a whole number of lugs (0 for a smooth wheel), found \"2.5\"",
        ),
    ];
    for (points, expected) in cases {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("points.csv");
        std::fs::write(&p, &points).unwrap();
        let out = dir.path().join("pred.csv");
        let run = predict(&root().join("datasets/predict/lunar-model.json"), &p, &out);
        assert!(!run.ok);
        // The whole message, so that no NaN, no 0 and no Rust parse error trails it.
        assert_eq!(
            run.stderr.trim_end(),
            format!("error: {}/{expected}", dir.path().display())
        );
        assert!(!out.exists());
    }
}

#[test]
fn lug_thickness_is_read_when_given() {
    // A thicker lug is a different wheel: the optional column reaches the model.
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("points.csv");
    std::fs::write(
        &p,
        "radius_m,width_m,shape,edge_radius_m,lug_count,lug_height_m,lug_thickness_m,soil_state,load_N,slip,speed_mm_s\n\
         0.15,0.11,cylinder,0.15,16,0.01,0.003,natural,60,0.3,15\n\
         0.15,0.11,cylinder,0.15,16,0.01,-1,natural,60,0.3,15\n",
    )
    .unwrap();
    let out = dir.path().join("pred.csv");
    let run = predict(&root().join("datasets/predict/lunar-model.json"), &p, &out);
    assert!(!run.ok);
    assert!(
        run.stderr
            .contains("points.csv:3:7 (column lug_thickness_m): lug_thickness_m = -1"),
        "{}",
        run.stderr
    );
}

#[test]
fn out_equal_to_points_is_refused_and_the_points_kept() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("points.csv");
    let body = format!("{HEADER}0.15,0.11,cylinder,0.15,0,0,natural,60,0.2,15\n");
    std::fs::write(&p, &body).unwrap();
    let model = root().join("datasets/predict/lunar-model.json");
    // The same file spelt another way is the same file.
    let other_spelling = dir.path().join(".").join("sub/../points.csv");
    std::fs::create_dir(dir.path().join("sub")).unwrap();
    for out in [p.clone(), other_spelling] {
        let run = predict(&model, &p, &out);
        assert!(!run.ok);
        assert_eq!(
            run.stderr.trim_end(),
            format!(
                "error: --out {} is the --points file: expected another file (the input would be overwritten)",
                out.display()
            )
        );
        assert_eq!(std::fs::read_to_string(&p).unwrap(), body);
    }
    let run = predict(&model, &p, &model);
    assert!(!run.ok);
    assert!(run.stderr.contains("is the --model file"), "{}", run.stderr);
}

/// The example batches in a fresh catalog.
fn catalog_of_examples(dir: &Path) -> PathBuf {
    let cat = dir.join("cat");
    let o = Command::new(env!("CARGO_BIN_EXE_soilbin"))
        .arg("ingest")
        .arg(root().join("datasets/2011-05-natural"))
        .arg(root().join("datasets/2011-06-loose"))
        .arg("--catalog")
        .arg(&cat)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    cat
}

fn predict_catalog(model: &Path, cat: &Path, batches: &[&str], out: &Path) -> Run {
    let mut c = Command::new(env!("CARGO_BIN_EXE_soilbin"));
    c.args(["predict", "--model"])
        .arg(model)
        .arg("--catalog")
        .arg(cat)
        .arg("--out")
        .arg(out);
    for b in batches {
        c.args(["--batch", b]);
    }
    let o = c.output().unwrap();
    Run {
        ok: o.status.success(),
        stderr: String::from_utf8_lossy(&o.stderr).into_owned(),
    }
}

#[test]
fn catalog_mode_puts_measured_beside_predicted_for_every_run() {
    let dir = tempfile::tempdir().unwrap();
    let cat = catalog_of_examples(dir.path());
    let out = dir.path().join("pred.csv");
    let model = root().join("datasets/predict/lunar-model.json");
    let run = predict_catalog(&model, &cat, &["2011-05-natural"], &out);
    assert!(run.ok, "{}", run.stderr);
    let (h, rows) = read_csv(&out);
    assert_eq!(
        h,
        [
            "trial_id",
            "batch",
            "wheel",
            "shape",
            "radius_m",
            "width_m",
            "edge_radius_m",
            "lug_count",
            "lug_height_m",
            "lug_thickness_m",
            "soil_state",
            "load_N",
            "slip",
            "speed_mm_s",
            "measured_sinkage_m",
            "measured_drawbar_N",
            "measured_torque_Nm",
            "measured_rolling_resistance_N",
            "file",
            "sinkage_m",
            "drawbar_N",
            "torque_Nm",
            "efficiency",
            "rolling_resistance_N",
            "entry_angle_rad",
            "theta_v_rad",
            "status"
        ]
    );
    // Cross-checked against the catalog read through the library and the model solved there.
    let data = soilbin_ingest::catalog::CatalogReader::open(&cat)
        .unwrap()
        .load(&["2011-05-natural".to_string()])
        .unwrap();
    assert_eq!(rows.len(), data.trials.len());
    assert_eq!(rows.len(), 48);
    let file: soilbin_model::ModelFile =
        serde_json::from_str(&std::fs::read_to_string(&model).unwrap()).unwrap();
    let set = file.build().unwrap();
    let col = |name: &str| h.iter().position(|c| c == name).unwrap();
    let f = |row: &[String], name: &str| row[col(name)].parse::<f64>().unwrap();
    for (row, t) in rows.iter().zip(&data.trials) {
        assert_eq!(row[0], t.trial_id);
        assert_eq!(row[1], "2011-05-natural");
        assert_eq!(f(row, "load_N"), t.load_n);
        assert_eq!(f(row, "slip"), t.slip.unwrap());
        assert!((f(row, "speed_mm_s") - t.speed_m_s.unwrap() * 1e3).abs() < 1e-12);
        assert_eq!(f(row, "measured_sinkage_m"), t.sinkage_m.unwrap());
        assert_eq!(f(row, "measured_drawbar_N"), t.drawbar_n.unwrap());
        assert_eq!(f(row, "measured_torque_Nm"), t.torque_nm.unwrap());
        assert_eq!(
            f(row, "measured_rolling_resistance_N"),
            t.rolling_resistance_n.unwrap()
        );
        let (state, wheel, point) = t.point_spec().unwrap().resolve().unwrap();
        match set.get(state).unwrap().solve(&wheel, &point) {
            soilbin_model::Solve::Converged(p) => {
                assert_eq!(row.last().unwrap(), "converged");
                assert_eq!(f(row, "sinkage_m"), p.sinkage_m);
                assert_eq!(f(row, "torque_Nm"), p.torque_nm);
                assert_eq!(f(row, "drawbar_N"), p.drawbar_n);
            }
            other => assert_eq!(row.last().unwrap(), other.status()),
        }
    }
    // An unknown batch: refused with the names present, nothing written.
    let out2 = dir.path().join("pred2.csv");
    let run = predict_catalog(&model, &cat, &["1999-x"], &out2);
    assert!(!run.ok);
    assert!(
        run.stderr.contains(
            "no batch \"1999-x\" in the catalog (it holds: 2011-05-natural, 2011-06-loose)"
        ),
        "{}",
        run.stderr
    );
    assert!(!out2.exists());
}

#[test]
fn a_model_with_corrections_adds_the_corrected_columns() {
    let dir = tempfile::tempdir().unwrap();
    let cat = catalog_of_examples(dir.path());
    let out = dir.path().join("pred.csv");
    let model = root().join("datasets/predict/lunar-model-full.json");
    let run = predict_catalog(&model, &cat, &[], &out);
    assert!(run.ok, "{}", run.stderr);
    let (h, rows) = read_csv(&out);
    let n = h.len();
    assert_eq!(
        h[n - 5..],
        [
            "sinkage_corrected_m",
            "torque_corrected_Nm",
            "rolling_resistance_corrected_N",
            "drawbar_corrected_N",
            "status"
        ]
    );
    let file: soilbin_model::ModelFile =
        serde_json::from_str(&std::fs::read_to_string(&model).unwrap()).unwrap();
    let set = file.build().unwrap();
    let corrections = set.corrections().unwrap();
    let data = soilbin_ingest::catalog::CatalogReader::open(&cat)
        .unwrap()
        .load(&[])
        .unwrap();
    assert_eq!(rows.len(), data.trials.len());
    let col = |name: &str| h.iter().position(|c| c == name).unwrap();
    let mut converged = 0;
    for (row, t) in rows.iter().zip(&data.trials) {
        let (state, wheel, point) = t.point_spec().unwrap().resolve().unwrap();
        let soilbin_model::Solve::Converged(p) = set.get(state).unwrap().solve(&wheel, &point)
        else {
            assert_eq!(row[col("sinkage_corrected_m")], "");
            continue;
        };
        converged += 1;
        let c = corrections.apply(state, &wheel, &point, &p);
        let f = |name: &str| row[col(name)].parse::<f64>().unwrap();
        assert_eq!(f("sinkage_corrected_m"), c.sinkage_m);
        assert_eq!(f("torque_corrected_Nm"), c.torque_nm);
        assert_eq!(f("rolling_resistance_corrected_N"), c.rolling_resistance_n);
        assert_eq!(f("drawbar_corrected_N"), c.drawbar_n);
        // The factors do something: a corrected value is not the classical one.
        assert_ne!(c.sinkage_m, p.sinkage_m);
        // Drawbar pull keeps its definition: T_c/r − RR_c.
        assert!(
            (c.drawbar_n - (c.torque_nm / wheel.radius_m() - c.rolling_resistance_n)).abs() < 1e-9
        );
    }
    assert!(converged > 40, "{converged}");
    // The points mode gets them too.
    let pred = dir.path().join("points-pred.csv");
    let run = predict(&model, &root().join("datasets/predict/points.csv"), &pred);
    assert!(run.ok, "{}", run.stderr);
    let (h, _) = read_csv(&pred);
    assert!(h.iter().any(|c| c == "drawbar_corrected_N"));
}

/// Every file under `dir` with its bytes, by relative path.
fn snapshot(dir: &Path) -> Vec<(PathBuf, Vec<u8>)> {
    let mut out = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                stack.push(p);
            } else {
                out.push((
                    p.strip_prefix(dir).unwrap().to_path_buf(),
                    std::fs::read(&p).unwrap(),
                ));
            }
        }
    }
    out.sort();
    out
}

/// `--out` inside `--catalog` (its manifest, however spelt, or a new file there) is refused
/// with a message naming both paths, and the catalog is left byte for byte as it was.
#[test]
fn out_inside_the_catalog_is_refused_and_the_catalog_kept() {
    let dir = tempfile::tempdir().unwrap();
    let cat = catalog_of_examples(dir.path());
    let before = snapshot(&cat);
    assert!(before.iter().any(|(p, _)| p == Path::new("manifest.json")));
    let model = root().join("datasets/predict/lunar-model.json");
    std::fs::create_dir(dir.path().join("sub")).unwrap();
    for out in [
        cat.join("manifest.json"),
        dir.path().join("sub/../cat/./manifest.json"),
        cat.join("pred.csv"),
    ] {
        let run = predict_catalog(&model, &cat, &[], &out);
        assert!(!run.ok, "{}", out.display());
        assert_eq!(
            run.stderr.trim_end(),
            format!(
                "error: --out {} is inside the --catalog folder {}: expected a path outside it (writing there would change what the command reads)",
                out.display(),
                cat.display()
            )
        );
        assert!(
            snapshot(&cat) == before,
            "{}: catalog changed",
            out.display()
        );
    }
    // Beside the catalog is fine.
    let run = predict_catalog(&model, &cat, &[], &dir.path().join("cat-pred.csv"));
    assert!(run.ok, "{}", run.stderr);
}

fn soilbin_ok(args: &[&std::ffi::OsStr]) -> String {
    let o = Command::new(env!("CARGO_BIN_EXE_soilbin"))
        .args(args)
        .output()
        .expect("run soilbin");
    let stderr = String::from_utf8_lossy(&o.stderr).into_owned();
    assert!(o.status.success(), "soilbin {args:?}: {stderr}");
    stderr
}

/// Share of the rows of PRED.csv whose `measured` value lies in [`lo`, `hi`] (rows with all
/// three present; at least 150 of them).
fn coverage(pred: &Path, measured: &str, lo: &str, hi: &str) -> f64 {
    let (h, rows) = read_csv(pred);
    let col = |name: &str| {
        h.iter()
            .position(|c| c == name)
            .unwrap_or_else(|| panic!("no column {name} in {h:?}"))
    };
    let (m, l, u) = (col(measured), col(lo), col(hi));
    let (mut inside, mut n) = (0, 0);
    for row in &rows {
        let get = |i: usize| row[i].parse::<f64>().ok();
        if let (Some(m), Some(l), Some(u)) = (get(m), get(l), get(u)) {
            assert!(l <= u, "{lo} {l} > {hi} {u}");
            n += 1;
            if l <= m && m <= u {
                inside += 1;
            }
        }
    }
    assert!(n >= 150, "{measured}: {n} rows with an interval");
    inside as f64 / n as f64
}

#[test]
fn prediction_intervals_of_a_fit_cover_90_to_98_percent_of_a_held_out_batch() {
    // Fit on one simulated 168-run batch, predict another batch of the same campaign (other
    // seed: other soil draws, noise, slips): the measured runs of the held-out batch must lie
    // inside their 95 % intervals in 90-98 % of the cases, per corrected quantity.
    let dir = tempfile::tempdir().unwrap();
    let campaign = root().join("datasets/campaigns/full-168.toml");
    let os = |p: &Path| p.as_os_str().to_owned();
    let mut cats = Vec::new();
    for seed in ["21", "22"] {
        let batch = dir.path().join(format!("batch-{seed}"));
        let cat = dir.path().join(format!("cat-{seed}"));
        soilbin_ok(&[
            "simulate".as_ref(),
            "--config".as_ref(),
            &os(&campaign),
            "--out".as_ref(),
            &os(&batch),
            "--seed".as_ref(),
            seed.as_ref(),
        ]);
        soilbin_ok(&[
            "ingest".as_ref(),
            &os(&batch),
            "--catalog".as_ref(),
            &os(&cat),
        ]);
        cats.push(cat);
    }
    let fit = dir.path().join("fit.json");
    soilbin_ok(&[
        "fit".as_ref(),
        "--catalog".as_ref(),
        &os(&cats[0]),
        "--out".as_ref(),
        &os(&fit),
    ]);
    let pred = dir.path().join("pred.csv");
    let stderr = soilbin_ok(&[
        "predict".as_ref(),
        "--model".as_ref(),
        &os(&fit),
        "--catalog".as_ref(),
        &os(&cats[1]),
        "--out".as_ref(),
        &os(&pred),
    ]);
    assert!(
        stderr.contains("intervals: 95 % prediction intervals: the `effects` problem's covariance"),
        "{stderr}"
    );
    let mut rates = Vec::new();
    for (q, unit) in [("sinkage", "m"), ("drawbar", "N"), ("torque", "Nm")] {
        let measured = format!("measured_{q}_{unit}");
        let model = coverage(
            &pred,
            &measured,
            &format!("{q}_lo_{unit}"),
            &format!("{q}_hi_{unit}"),
        );
        let corrected = coverage(
            &pred,
            &measured,
            &format!("{q}_corrected_lo_{unit}"),
            &format!("{q}_corrected_hi_{unit}"),
        );
        rates.push(format!("{q}: model {model:.3}, corrected {corrected:.3}"));
        assert!(
            (0.90..=0.98).contains(&corrected),
            "{q}: corrected coverage {corrected:.3} ({rates:?})"
        );
        assert!(
            (0.85..=0.99).contains(&model),
            "{q}: model coverage {model:.3} ({rates:?})"
        );
    }
    eprintln!("held-out coverage: {rates:?}");
    // Another level is another width: at 50 % the intervals hold about half the runs.
    let pred50 = dir.path().join("pred50.csv");
    soilbin_ok(&[
        "predict".as_ref(),
        "--model".as_ref(),
        &os(&fit),
        "--catalog".as_ref(),
        &os(&cats[1]),
        "--out".as_ref(),
        &os(&pred50),
        "--level".as_ref(),
        "0.5".as_ref(),
    ]);
    let rate = coverage(
        &pred50,
        "measured_sinkage_m",
        "sinkage_corrected_lo_m",
        "sinkage_corrected_hi_m",
    );
    assert!((0.35..=0.65).contains(&rate), "50 % level: {rate:.3}");

    // The fit records the operating points its runs covered, cross-checked against the
    // catalog read through the library; points beyond them are warned as extrapolation,
    // naming the line, and the speed effect's rate law says so.
    let file: soilbin_model::ModelFile =
        serde_json::from_str(&std::fs::read_to_string(&fit).unwrap()).unwrap();
    let rec = file.fit.as_ref().unwrap();
    assert!(
        rec.effects.iter().any(|e| e == "speed"),
        "{:?}",
        rec.effects
    );
    let data = soilbin_ingest::catalog::CatalogReader::open(&cats[0])
        .unwrap()
        .load(&[])
        .unwrap();
    let natural = rec
        .ranges
        .iter()
        .find(|r| r.soil_state == soilbin_model::SoilState::Natural)
        .unwrap();
    let trials: Vec<_> = data
        .trials
        .iter()
        .filter(|t| t.soil_state == soilbin_model::SoilState::Natural)
        .collect();
    let max_load = trials.iter().map(|t| t.load_n).fold(f64::MIN, f64::max);
    let max_speed = trials
        .iter()
        .filter_map(|t| t.speed_m_s)
        .fold(f64::MIN, f64::max);
    assert_eq!(natural.load_N[1], max_load);
    assert_eq!(natural.speed_m_s[1], max_speed);
    assert_eq!(natural.runs, trials.len());
    let mid = |r: [f64; 2]| 0.5 * (r[0] + r[1]);
    let (load, slip, speed) = (
        mid(natural.load_N),
        mid(natural.slip),
        mid(natural.speed_m_s) * 1e3,
    );
    let wheel = "0.15,0.11,cylinder,0.15,0,0,natural";
    let points = dir.path().join("points.csv");
    std::fs::write(
        &points,
        format!(
            "{HEADER}{wheel},{load},{slip},{speed}\n{wheel},{load},{slip},{}\n{wheel},{},{slip},{speed}\n",
            (max_speed * 2e3).round(),
            (max_load * 1.5).round()
        ),
    )
    .unwrap();
    let stderr = soilbin_ok(&[
        "predict".as_ref(),
        "--model".as_ref(),
        &os(&fit),
        "--points".as_ref(),
        &os(&points),
        "--out".as_ref(),
        &os(&dir.path().join("points-pred.csv")),
    ]);
    assert!(
        stderr.contains("warning: 2 of 3 lie outside the operating points the fit's runs covered"),
        "{stderr}"
    );
    assert!(
        !stderr.contains("line 2:"),
        "the point inside is not warned: {stderr}"
    );
    assert!(
        stderr.contains(&format!(
            "line 3: speed {} mm/s outside the fit's",
            (max_speed * 2e3).round()
        )) && stderr.contains("(the speed effect is extrapolated)"),
        "{stderr}"
    );
    assert!(
        stderr.contains(&format!(
            "line 4: load {} N outside the fit's",
            (max_load * 1.5).round()
        )),
        "{stderr}"
    );
}

#[test]
fn a_level_outside_0_1_is_refused_and_nothing_written() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("pred.csv");
    let o = Command::new(env!("CARGO_BIN_EXE_soilbin"))
        .args(["predict", "--model"])
        .arg(root().join("datasets/predict/lunar-model.json"))
        .arg("--points")
        .arg(root().join("datasets/predict/points.csv"))
        .arg("--out")
        .arg(&out)
        .args(["--level", "1.5"])
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success());
    assert!(
        stderr.contains("--level 1.5: expected a level between 0 and 1"),
        "{stderr}"
    );
    assert!(!out.exists());
}

#[test]
fn predicts_at_the_moons_gravity_as_the_library_does_and_refuses_a_bekker_soil_without_its_gravity()
{
    let dir = tempfile::tempdir().unwrap();
    let model = root().join("datasets/predict/lunar-reece-model.json");
    let points = root().join("datasets/predict/points.csv");
    let run = |model: &Path, out: &Path, gravity: Option<&str>| {
        let mut c = Command::new(env!("CARGO_BIN_EXE_soilbin"));
        c.args(["predict", "--model"])
            .arg(model)
            .arg("--points")
            .arg(&points)
            .arg("--out")
            .arg(out);
        if let Some(g) = gravity {
            c.args(["--gravity", g]);
        }
        let o = c.output().unwrap();
        Run {
            ok: o.status.success(),
            stderr: String::from_utf8_lossy(&o.stderr).into_owned(),
        }
    };
    let (earth, moon) = (dir.path().join("earth.csv"), dir.path().join("moon.csv"));
    let r = run(&model, &earth, None);
    assert!(r.ok, "{}", r.stderr);
    assert!(!r.stderr.contains("gravity:"), "{}", r.stderr);
    let r = run(&model, &moon, Some("1.62"));
    assert!(r.ok, "{}", r.stderr);
    assert!(
        r.stderr
            .contains("gravity: 1.62 m/s² (the soil was measured at 9.81 m/s²)")
            && r.stderr
                .contains("natural soil (Reece's form): γ = ρ·g = 2592 N/m³"),
        "{}",
        r.stderr
    );
    // The written values are the library's at that gravity, row by row.
    let file: soilbin_model::ModelFile =
        serde_json::from_str(&std::fs::read_to_string(&model).unwrap()).unwrap();
    let set = file.build_at_gravity(Some(1.62)).unwrap();
    let (h, rows) = read_csv(&moon);
    let (_, earth_rows) = read_csv(&earth);
    let col = |name: &str| h.iter().position(|c| c == name).unwrap();
    let f = |row: &[String], name: &str| row[col(name)].parse::<f64>().unwrap();
    assert_eq!(rows.len(), 5);
    for (row, e) in rows.iter().zip(&earth_rows) {
        let state: soilbin_model::SoilState = row[col("soil_state")].parse().unwrap();
        let wheel = if row[col("shape")] == "drum" {
            soilbin_model::Wheel::new(
                f(row, "radius_m"),
                f(row, "width_m"),
                soilbin_model::ShapeKind::Drum,
                Some(f(row, "edge_radius_m")),
                None,
            )
            .unwrap()
        } else if f(row, "lug_count") > 0.0 {
            soilbin_model::Wheel::new(
                f(row, "radius_m"),
                f(row, "width_m"),
                soilbin_model::ShapeKind::Cylinder,
                None,
                Some(
                    soilbin_model::Lugs::new(
                        f(row, "lug_count") as u32,
                        f(row, "lug_height_m"),
                        0.0, // no lug_thickness_m column: 0
                    )
                    .unwrap(),
                ),
            )
            .unwrap()
        } else {
            soilbin_model::Wheel::cylinder(f(row, "radius_m"), f(row, "width_m")).unwrap()
        };
        let p = soilbin_model::OperatingPoint::new(
            f(row, "load_N"),
            f(row, "slip"),
            f(row, "speed_mm_s") / 1e3,
        )
        .unwrap();
        let soilbin_model::Solve::Converged(pred) = set.get(state).unwrap().solve(&wheel, &p)
        else {
            panic!("library did not converge on {row:?}");
        };
        assert!(
            (f(row, "sinkage_m") - pred.sinkage_m).abs() <= 1e-9 * pred.sinkage_m,
            "{row:?}: {pred:?}"
        );
        assert!((f(row, "torque_Nm") - pred.torque_nm).abs() <= 1e-9 * pred.torque_nm.abs());
        // A weaker soil weight under the same load in newtons: the wheel sinks deeper.
        assert!(f(row, "sinkage_m") > f(e, "sinkage_m"), "{row:?} vs {e:?}");
    }
    // A Bekker soil whose file does not say at which gravity it was measured is refused, and
    // nothing is written; with gravity_m_s2 given, it is converted and the output says how.
    let bekker = root().join("datasets/predict/lunar-model.json");
    let out = dir.path().join("bekker.csv");
    let r = run(&bekker, &out, Some("1.62"));
    assert!(!r.ok);
    assert!(
        r.stderr.contains("--gravity 1.62: soils.natural: a Bekker soil's kphi carries the gravity it was measured at"),
        "{}",
        r.stderr
    );
    assert!(!out.exists());
    let text =
        std::fs::read_to_string(&bekker)
            .unwrap()
            .replacen('{', "{\"gravity_m_s2\": 9.81, ", 1);
    let with_g = dir.path().join("bekker-g.json");
    std::fs::write(&with_g, text).unwrap();
    let r = run(&with_g, &out, Some("1.62"));
    assert!(r.ok, "{}", r.stderr);
    assert!(
        r.stderr.contains("natural soil (Bekker's form) converted by assumption: kc held, kphi and bulldozing's unit weight scaled by g/g_measured = 0.1651"),
        "{}",
        r.stderr
    );
}

#[test]
fn the_readme_lunar_table_is_what_predict_writes() {
    // The README's Earth/Moon table, row by row, against PRED.csv at 3 significant digits.
    let readme = std::fs::read_to_string(root().join("README.md")).unwrap();
    let rows: Vec<Vec<String>> = readme
        .lines()
        .filter(|l| l.starts_with("| Earth (9.81") || l.starts_with("| Moon (1.62"))
        .map(|l| l.split('|').map(|c| c.trim().to_string()).collect())
        .collect();
    assert_eq!(rows.len(), 3, "{rows:?}");
    let dir = tempfile::tempdir().unwrap();
    let predicted = |gravity: Option<&str>| {
        let out = dir.path().join("pred.csv");
        let mut c = Command::new(env!("CARGO_BIN_EXE_soilbin"));
        c.args(["predict", "--model"])
            .arg(root().join("datasets/predict/lunar-reece-model.json"))
            .arg("--points")
            .arg(root().join("datasets/predict/points-moon.csv"))
            .arg("--out")
            .arg(&out);
        if let Some(g) = gravity {
            c.args(["--gravity", g]);
        }
        assert!(c.output().unwrap().status.success());
        read_csv(&out)
    };
    let sig3 = |v: f64| {
        let d = 2 - v.abs().log10().floor() as i32;
        let f = 10f64.powi(d);
        (v * f).round() / f
    };
    let (h, earth) = predicted(None);
    let (_, moon) = predicted(Some("1.62"));
    let col = |name: &str| h.iter().position(|c| c == name).unwrap();
    for (shown, pred) in rows.iter().zip([&earth[0], &moon[1], &moon[0]]) {
        assert_eq!(shown[2], pred[col("load_N")], "{shown:?}");
        let cells = [
            (3, pred[col("sinkage_m")].parse::<f64>().unwrap() * 1e3),
            (4, pred[col("drawbar_N")].parse::<f64>().unwrap()),
            (5, pred[col("torque_Nm")].parse::<f64>().unwrap()),
        ];
        for (i, v) in cells {
            assert_eq!(
                shown[i].parse::<f64>().unwrap(),
                sig3(v),
                "{shown:?} column {i}: {v}"
            );
        }
    }
}
