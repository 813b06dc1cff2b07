//! End-to-end tests of `soilbin trials`: the catalog's trials table out as CSV, JSON, Parquet.

#![allow(clippy::unwrap_used)] // a test crate: helpers outside #[test] fns unwrap too

use polars_core::prelude::*;
use polars_io::SerReader;
use polars_io::parquet::read::ParquetReader;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::sync::OnceLock;

const BIN: &str = env!("CARGO_BIN_EXE_soilbin");

const COLUMNS: [&str; 39] = [
    "trial_id",
    "batch",
    "wheel",
    "shape",
    "radius_m",
    "width_m",
    "edge_radius_m",
    "lug_count",
    "lug_height_m",
    "soil_state",
    "load_N",
    "slip_set",
    "speed_set_mm_s",
    "slip",
    "speed_mm_s",
    "sinkage_m",
    "torque_Nm",
    "drawbar_N",
    "rolling_resistance_N",
    "efficiency",
    "samples",
    "dropped_rows",
    "slip_std",
    "speed_std_mm_s",
    "sinkage_std_m",
    "torque_std_Nm",
    "drawbar_std_N",
    "static_sinkage_m",
    "lug_amplitude_sinkage_m",
    "lug_amplitude_torque_Nm",
    "lug_amplitude_drawbar_N",
    "spikes_removed",
    "steady_start_s",
    "steady_end_s",
    "format",
    "file",
    "date",
    "gravity_m_s2",
    "lug_thickness_m",
];

fn datasets() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../datasets")
}

fn soilbin(args: &[&dyn AsRef<std::ffi::OsStr>]) -> Output {
    let mut c = Command::new(BIN);
    for a in args {
        c.arg(a);
    }
    c.output().unwrap()
}

fn ok(out: &Output) -> String {
    assert!(
        out.status.success(),
        "soilbin failed ({}):\nstdout: {}\nstderr: {}",
        out.status,
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8(out.stdout.clone()).unwrap()
}

/// One catalog with both example batches, shared by the tests (read-only after creation).
fn catalog() -> &'static Path {
    static CAT: OnceLock<(tempfile::TempDir, PathBuf)> = OnceLock::new();
    let (_, p) = CAT.get_or_init(|| {
        let dir = tempfile::tempdir().unwrap();
        let cat = dir.path().join("catalog");
        ok(&soilbin(&[
            &"ingest",
            &datasets().join("2011-05-natural"),
            &datasets().join("2011-06-loose"),
            &"--catalog",
            &cat,
        ]));
        (dir, cat)
    });
    p
}

fn read_parquet(path: &Path) -> DataFrame {
    ParquetReader::new(std::fs::File::open(path).unwrap())
        .finish()
        .unwrap()
}

fn names(df: &DataFrame) -> Vec<String> {
    df.get_column_names()
        .iter()
        .map(|s| s.to_string())
        .collect()
}

fn strs(df: &DataFrame, col: &str) -> Vec<String> {
    let ca = df.column(col).unwrap().str().unwrap().clone();
    (0..ca.len())
        .map(|i| ca.get(i).unwrap_or("").to_string())
        .collect()
}

fn f64s(df: &DataFrame, col: &str) -> Vec<Option<f64>> {
    let ca = df.column(col).unwrap().f64().unwrap().clone();
    (0..ca.len()).map(|i| ca.get(i)).collect()
}

#[test]
fn csv_on_stdout_has_the_documented_columns_one_row_per_run() {
    let out = ok(&soilbin(&[&"trials", &"--catalog", &catalog()]));
    let mut lines = out.lines();
    assert_eq!(lines.next().unwrap(), COLUMNS.join(","));
    let rows: Vec<&str> = lines.collect();
    assert_eq!(rows.len(), 60);
    for r in &rows {
        assert_eq!(r.split(',').count(), COLUMNS.len(), "{r}");
    }
    // Batches in name order, batch column second.
    assert!(
        rows[0].split(',').nth(1) == Some("2011-05-natural"),
        "{}",
        rows[0]
    );
    assert!(
        rows[59].split(',').nth(1) == Some("2011-06-loose"),
        "{}",
        rows[59]
    );
}

#[test]
fn the_three_formats_hold_the_same_table_as_the_batch_read_directly() {
    let dir = tempfile::tempdir().unwrap();
    let pq = dir.path().join("t.parquet");
    let js = dir.path().join("t.json");
    let cs = dir.path().join("t.csv");
    for p in [&pq, &js, &cs] {
        let out = soilbin(&[&"trials", &"--catalog", &catalog(), &"--out", p]);
        ok(&out);
        assert!(String::from_utf8_lossy(&out.stderr).contains("wrote 60 trials"));
    }
    let df = read_parquet(&pq);
    assert_eq!(names(&df), COLUMNS);
    assert_eq!(df.height(), 60);
    assert_eq!(df.column("lug_count").unwrap().dtype(), &DataType::Int32);
    assert_eq!(df.column("samples").unwrap().dtype(), &DataType::Int64);
    assert_eq!(df.column("batch").unwrap().dtype(), &DataType::String);

    // The values are those of the reading half, unchanged by the catalog.
    let batch = soilbin_ingest::read_batch(&datasets().join("2011-06-loose")).unwrap();
    let ids = strs(&df, "trial_id");
    let slip = f64s(&df, "slip");
    let torque = f64s(&df, "torque_Nm");
    let sinkage = f64s(&df, "sinkage_m");
    let state = strs(&df, "soil_state");
    for t in &batch.trials {
        let i = ids.iter().position(|id| *id == t.trial_id).unwrap();
        assert_eq!(slip[i], t.slip, "{}", t.trial_id);
        assert_eq!(torque[i], t.torque_nm, "{}", t.trial_id);
        assert_eq!(sinkage[i], t.sinkage_m, "{}", t.trial_id);
        assert_eq!(state[i], t.soil_state.as_str());
    }

    // JSON: an array of row objects, nulls as null, same numbers.
    let v: serde_json::Value = serde_json::from_slice(&std::fs::read(&js).unwrap()).unwrap();
    let rows = v.as_array().unwrap();
    assert_eq!(rows.len(), 60);
    let keys: Vec<&String> = rows[0].as_object().unwrap().keys().collect();
    assert_eq!(keys.len(), COLUMNS.len());
    for (i, r) in rows.iter().enumerate() {
        assert_eq!(r["trial_id"], ids[i].as_str());
        match slip[i] {
            Some(s) => assert_eq!(r["slip"].as_f64(), Some(s)),
            None => assert!(r["slip"].is_null()),
        }
    }
    let lugless = rows.iter().find(|r| r["lug_count"] == 0).unwrap();
    assert!(lugless["lug_amplitude_torque_Nm"].is_null(), "{lugless}");
    conforms_to_the_trials_schema(rows);

    // CSV: same rows, numbers that parse back to the same values.
    let text = std::fs::read_to_string(&cs).unwrap();
    let mut lines = text.lines();
    assert_eq!(lines.next().unwrap(), COLUMNS.join(","));
    let slip_col = COLUMNS.iter().position(|c| *c == "slip").unwrap();
    for (i, line) in lines.enumerate() {
        let cell = line.split(',').nth(slip_col).unwrap();
        let parsed = if cell.is_empty() {
            None
        } else {
            Some(cell.parse::<f64>().unwrap())
        };
        assert_eq!(parsed, slip[i], "row {i}");
    }
    // stdout CSV and --out CSV are the same bytes.
    assert_eq!(ok(&soilbin(&[&"trials", &"--catalog", &catalog()])), text);
}

#[test]
fn filters_by_batch_wheel_and_soil_state() {
    let dir = tempfile::tempdir().unwrap();
    let run = |args: &[&str]| -> DataFrame {
        let out = dir.path().join("f.parquet");
        let cat = catalog();
        let mut a: Vec<&dyn AsRef<std::ffi::OsStr>> =
            vec![&"trials", &"--catalog", &cat, &"--out", &out];
        for x in args {
            a.push(x);
        }
        ok(&soilbin(&a));
        read_parquet(&out)
    };
    let df = run(&["--batch", "2011-06-loose"]);
    assert_eq!(df.height(), 12);
    assert!(strs(&df, "batch").iter().all(|b| b == "2011-06-loose"));
    // --batch is repeatable, as in fit, discover and report.
    let df = run(&["--batch", "2011-06-loose", "--batch", "2011-05-natural"]);
    assert_eq!(df.height(), 60);
    let df = run(&["--wheel", "LD"]);
    assert!(df.height() > 0);
    assert!(strs(&df, "wheel").iter().all(|w| w == "LD"));
    let df = run(&["--soil-state", "loose"]);
    assert!(df.height() >= 12);
    assert!(strs(&df, "soil_state").iter().all(|s| s == "loose"));
    let all = run(&[]);
    let expected = strs(&all, "wheel")
        .iter()
        .zip(strs(&all, "batch"))
        .filter(|(w, b)| *w == "SC" && b == "2011-05-natural")
        .count();
    let df = run(&["--batch", "2011-05-natural", "--wheel", "SC"]);
    assert_eq!(df.height(), expected);
    assert!(expected > 0);
    // A filter that matches nothing is an error listing the values present, as --batch is.
    for (flag, value, present) in [
        ("--wheel", "no-such-wheel", "LC, LD, SC, SD"),
        ("--wheel", "lc", "LC, LD, SC, SD"),
    ] {
        let out = soilbin(&[&"trials", &"--catalog", &catalog(), &flag, &value]);
        assert!(!out.status.success());
        assert!(out.stdout.is_empty());
        assert_eq!(
            String::from_utf8_lossy(&out.stderr),
            format!(
                "error: catalog {}: no trial has wheel {value:?} (the selected trials have: {present})\n",
                catalog().display()
            )
        );
    }
    let out = soilbin(&[
        &"trials",
        &"--catalog",
        &catalog(),
        &"--batch",
        &"2011-06-loose",
        &"--soil-state",
        &"natural",
    ]);
    assert!(!out.status.success());
    assert!(
        String::from_utf8_lossy(&out.stderr)
            .contains("no trial has soil_state \"natural\" (the selected trials have: loose)"),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );

    let out = soilbin(&[
        &"trials",
        &"--catalog",
        &catalog(),
        &"--batch",
        &"1999-nope",
    ]);
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("\"1999-nope\"") && err.contains("2011-06-loose"),
        "{err}"
    );
    let out = soilbin(&[&"trials", &"--catalog", &catalog(), &"--soil-state", &"wet"]);
    assert!(!out.status.success());
}

#[test]
fn an_unknown_extension_is_refused_before_anything_is_written() {
    let dir = tempfile::tempdir().unwrap();
    for name in ["t.xlsx", "t", "t.csv.gz"] {
        let out_path = dir.path().join(name);
        let out = soilbin(&[&"trials", &"--catalog", &catalog(), &"--out", &out_path]);
        assert!(!out.status.success(), "{name}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains(".csv, .json or .parquet"), "{err}");
        assert!(err.contains(name), "{err}");
        assert!(!err.contains("panicked"), "{err}");
    }
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 0);
}

#[test]
fn a_folder_that_is_no_catalog_is_refused_clearly() {
    let dir = tempfile::tempdir().unwrap();
    let out = soilbin(&[&"trials", &"--catalog", &dir.path()]);
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("not a soilbin catalog"), "{err}");
    assert!(err.contains(&dir.path().display().to_string()), "{err}");
}

/// What a hive reader (polars' `scan_parquet` with hive partitioning, DuckDB, Spark) sees of
/// `root/<table>/` without the manifest: the `batch=<value>` folders, their values
/// percent-decoded (by a decoder of this test's own), and every `*.parquet` file in them read
/// whole by the eager reader, as (batch, path relative to `root`, frame), in folder order.
fn hive_parts(root: &Path, table: &str) -> Vec<(String, String, DataFrame)> {
    fn decode(s: &str) -> String {
        let b = s.as_bytes();
        let mut out = Vec::new();
        let mut i = 0;
        while i < b.len() {
            if b[i] == b'%' {
                out.push(
                    u8::from_str_radix(std::str::from_utf8(&b[i + 1..i + 3]).unwrap(), 16).unwrap(),
                );
                i += 3;
            } else {
                out.push(b[i]);
                i += 1;
            }
        }
        String::from_utf8(out).unwrap()
    }
    let sorted = |dir: &Path| {
        let mut v: Vec<std::fs::DirEntry> = std::fs::read_dir(dir)
            .unwrap()
            .map(|e| e.unwrap())
            .collect();
        v.sort_by_key(std::fs::DirEntry::file_name);
        v
    };
    let mut out = Vec::new();
    for p in sorted(&root.join(table)) {
        let pname = p.file_name().to_string_lossy().into_owned();
        let value = pname
            .strip_prefix("batch=")
            .unwrap_or_else(|| panic!("{table}/{pname}"));
        for f in sorted(&p.path()) {
            let fname = f.file_name().to_string_lossy().into_owned();
            if fname.ends_with(".parquet") {
                out.push((
                    decode(value),
                    format!("{table}/{pname}/{fname}"),
                    read_parquet(&f.path()),
                ));
            }
        }
    }
    out
}

#[test]
fn the_catalog_reads_as_is_with_hive_partitioning() {
    // What a hive reader sees reading the folders without the manifest: per table, one
    // `batch=<name>` folder per batch holding exactly the part the manifest lists, of the form
    // `<table>/batch=<name>/part-<16 hex>.parquet`, with the documented columns (no `batch`:
    // it is the partition key) and the rows the manifest records.
    let root = catalog();
    let manifest: serde_json::Value =
        serde_json::from_slice(&std::fs::read(root.join("manifest.json")).unwrap()).unwrap();
    let batches = manifest["batches"].as_array().unwrap();
    let batch_names: Vec<&str> = batches
        .iter()
        .map(|b| b["name"].as_str().unwrap())
        .collect();
    assert_eq!(batch_names, ["2011-05-natural", "2011-06-loose"]);
    let is_part = |path: &str, table: &str, name: &str| {
        path.strip_prefix(&format!("{table}/batch={name}/part-"))
            .and_then(|id| id.strip_suffix(".parquet"))
            .is_some_and(|id| id.len() == 16 && id.bytes().all(|b| b.is_ascii_hexdigit()))
    };
    let mut frames = std::collections::BTreeMap::new();
    for table in ["trials", "samples", "plate", "shear"] {
        let parts = hive_parts(root, table);
        let got: Vec<&str> = parts.iter().map(|(b, _, _)| b.as_str()).collect();
        assert_eq!(got, batch_names, "{table}: one folder per batch");
        for (b, (_, path, df)) in batches.iter().zip(&parts) {
            let listed = &b["tables"][table];
            // These names need no percent-encoding.
            assert!(is_part(path, table, b["name"].as_str().unwrap()), "{path}");
            assert_eq!(listed["path"], path.as_str(), "{table}");
            assert_eq!(listed["rows"], df.height() as u64, "{path}");
            assert!(!names(df).contains(&"batch".to_string()), "{path}");
        }
        frames.insert(table, parts);
    }
    let trials = &frames["trials"];
    let trial_rows: usize = trials.iter().map(|(_, _, df)| df.height()).sum();
    assert_eq!(trial_rows, 60);
    let mut file_columns = COLUMNS.to_vec();
    file_columns.retain(|c| *c != "batch");
    for (_, path, df) in trials {
        assert_eq!(names(df), file_columns, "{path}");
    }
    // The samples: as many rows as the trials count, per batch, with the documented columns.
    for ((b, _, t), (sb, path, s)) in trials.iter().zip(&frames["samples"]) {
        assert_eq!(b, sb);
        let total: i64 = t.column("samples").unwrap().i64().unwrap().sum().unwrap();
        assert_eq!(s.height() as i64, total, "{path}");
        assert_eq!(
            names(s),
            [
                "trial_id",
                "time_s",
                "carriage_x_m",
                "sinkage_m",
                "wheel_angle_rad",
                "torque_Nm",
                "drawbar_N",
                "carriage_speed_m_s",
                "wheel_speed_rad_s",
                "slip",
                "spike"
            ],
            "{path}"
        );
    }
    let loose = frames["samples"]
        .iter()
        .find(|(b, _, _)| b == "2011-06-loose")
        .unwrap();
    assert_eq!(loose.2.height(), 21_042);
    for table in ["plate", "shear"] {
        assert!(
            frames[table].iter().all(|(_, _, df)| df.height() > 0),
            "{table}"
        );
    }
}

/// The JSON output against the committed schemas/trials.schema.json: each row has exactly the
/// required properties, and each value has one of its property's types. (The schema is flat:
/// an array of objects whose properties have a `type` only, so this is a full check of it.)
fn conforms_to_the_trials_schema(rows: &[serde_json::Value]) {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../schemas/trials.schema.json");
    let schema: serde_json::Value = serde_json::from_slice(&std::fs::read(path).unwrap()).unwrap();
    let items = &schema["items"];
    let props = items["properties"].as_object().unwrap();
    let required: Vec<&str> = items["required"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_str().unwrap())
        .collect();
    assert_eq!(
        required, COLUMNS,
        "the schema requires the documented columns, in order"
    );
    for (i, row) in rows.iter().enumerate() {
        let row = row.as_object().unwrap();
        let mut keys: Vec<&str> = row.keys().map(String::as_str).collect();
        let mut want = required.clone();
        keys.sort_unstable();
        want.sort_unstable();
        assert_eq!(keys, want, "row {i}: properties");
        for (k, v) in row {
            let types: Vec<&str> = match &props[k]["type"] {
                serde_json::Value::String(t) => vec![t.as_str()],
                serde_json::Value::Array(ts) => ts.iter().map(|t| t.as_str().unwrap()).collect(),
                other => panic!("{k}: unexpected type {other}"),
            };
            let ok = types.iter().any(|t| match *t {
                "string" => v.is_string(),
                "number" => v.is_number(),
                "integer" => v.is_i64() || v.is_u64(),
                "null" => v.is_null(),
                _ => false,
            });
            assert!(ok, "row {i}: {k} = {v} is not of type {types:?}");
        }
    }
}

/// ARCHITECTURE.md lists the trials columns once ("trials columns: `…`"); that list is the
/// table builder's, in order.
#[test]
fn architecture_lists_the_trials_columns_of_the_table_builder() {
    let doc = std::fs::read_to_string(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../../ARCHITECTURE.md"),
    )
    .unwrap();
    let start = doc
        .find("trials columns: `")
        .expect("ARCHITECTURE.md names the trials columns")
        + "trials columns: `".len();
    let end = start + doc[start..].find('`').unwrap();
    let listed: Vec<String> = doc[start..end]
        .split(',')
        .map(|c| c.trim().to_string())
        .collect();
    assert_eq!(listed, soilbin_ingest::catalog::tables::trial_columns());
    // And the binary writes exactly those.
    assert_eq!(listed, COLUMNS);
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

/// `--out` inside `--catalog` (its manifest, however spelt, or a new table there) is refused
/// with a message naming both paths, and the catalog is left byte for byte as it was.
#[test]
fn out_inside_the_catalog_is_refused_and_the_catalog_kept() {
    let dir = tempfile::tempdir().unwrap();
    let cat = dir.path().join("catalog");
    ok(&soilbin(&[
        &"ingest",
        &datasets().join("2011-05-natural"),
        &"--catalog",
        &cat,
    ]));
    let before = snapshot(&cat);
    assert!(before.iter().any(|(p, _)| p == Path::new("manifest.json")));
    std::fs::create_dir(dir.path().join("sub")).unwrap();
    for out_path in [
        cat.join("manifest.json"),
        dir.path().join("sub/../catalog/./manifest.json"),
        cat.join("trials.parquet"),
    ] {
        let out = soilbin(&[&"trials", &"--catalog", &cat, &"--out", &out_path]);
        assert!(!out.status.success(), "{}", out_path.display());
        assert_eq!(
            String::from_utf8_lossy(&out.stderr).trim_end(),
            format!(
                "error: --out {} is inside the --catalog folder {}: expected a path outside it (writing there would change what the command reads)",
                out_path.display(),
                cat.display()
            )
        );
        assert!(
            snapshot(&cat) == before,
            "{}: catalog changed",
            out_path.display()
        );
    }
    ok(&soilbin(&[
        &"trials",
        &"--catalog",
        &cat,
        &"--out",
        &dir.path().join("t.json"),
    ]));
}
