//! Catalog tests on batches built in memory.

use super::*;
use crate::{PlateTest, RawFile, RunSamples, ShearTest, SourceFormat, TrialSummary};
use polars_core::prelude::*;
use polars_io::SerReader;
use polars_io::parquet::read::ParquetReader;
use soilbin_model::{ShapeKind, SoilParams, SoilState};
use std::collections::BTreeMap;
use std::path::Path;

fn trial(batch: &str, id: &str, wheel: &str, state: SoilState, slip: f64) -> TrialSummary {
    TrialSummary {
        trial_id: id.into(),
        batch: batch.into(),
        wheel: wheel.into(),
        shape: ShapeKind::Cylinder,
        radius_m: 0.15,
        width_m: 0.11,
        edge_radius_m: 0.15,
        lug_count: 16,
        lug_height_m: 0.01,
        lug_thickness_m: 0.003,
        soil_state: state,
        load_n: 60.0,
        slip_set: Some(slip),
        speed_set_m_s: Some(0.015),
        slip: Some(slip + 0.004),
        speed_m_s: Some(0.0149),
        sinkage_m: Some(0.012),
        torque_nm: Some(1.25),
        drawbar_n: Some(8.5),
        rolling_resistance_n: Some(1.25 / 0.15 - 8.5),
        efficiency: Some(0.6),
        slip_std: Some(0.002),
        speed_std_m_s: Some(0.0001),
        sinkage_std_m: Some(0.0003),
        torque_std_nm: Some(0.05),
        drawbar_std_n: Some(0.3),
        static_sinkage_m: Some(0.005),
        lug_amplitude_sinkage_m: Some(0.0004),
        lug_amplitude_torque_nm: Some(0.1),
        lug_amplitude_drawbar_n: Some(0.5),
        samples: 3,
        dropped_rows: 1,
        spikes_removed: 2,
        steady_start_s: Some(1.0),
        steady_end_s: Some(9.0),
        format: SourceFormat::JluDaqV1,
        file: format!("{id}.txt"),
        date: Some("2011-05-14".into()),
        gravity_m_s2: 9.81,
    }
}

fn summary_trial(batch: &str, id: &str) -> TrialSummary {
    TrialSummary {
        slip_set: None,
        speed_set_m_s: None,
        speed_m_s: None,
        torque_nm: None,
        rolling_resistance_n: None,
        efficiency: None,
        slip_std: None,
        speed_std_m_s: None,
        sinkage_std_m: None,
        torque_std_nm: None,
        drawbar_std_n: None,
        static_sinkage_m: None,
        lug_amplitude_sinkage_m: None,
        lug_amplitude_torque_nm: None,
        lug_amplitude_drawbar_n: None,
        samples: 0,
        dropped_rows: 0,
        spikes_removed: 0,
        steady_start_s: None,
        steady_end_s: None,
        format: SourceFormat::SummaryV1,
        file: "table.csv".into(),
        date: None,
        ..trial(batch, id, "SD", SoilState::Loose, 0.3)
    }
}

fn run(id: &str, t0: f64) -> RunSamples {
    RunSamples {
        trial_id: id.into(),
        time_s: vec![t0, t0 + 0.01, t0 + 0.02],
        carriage_x_m: vec![0.0, 0.001, 0.002],
        sinkage_m: vec![0.010, 0.011, 0.012],
        wheel_angle_rad: vec![0.0, 0.01, 0.02],
        torque_nm: vec![1.0, 1.1, 1.2],
        drawbar_n: vec![8.0, 8.1, 8.2],
        carriage_speed_m_s: vec![0.1, 0.1, 0.1],
        wheel_speed_rad_s: vec![1.0, 1.0, 1.0],
        slip: vec![f64::NAN, 0.2, 0.2],
        spike: vec![false, true, false],
    }
}

fn raw(path: &str, content: &str) -> RawFile {
    RawFile {
        path: path.into(),
        size_bytes: content.len() as u64,
        sha256: format!(
            "{:064x}",
            content.len() * 7919 + content.bytes().map(usize::from).sum::<usize>()
        ),
    }
}

fn batch(name: &str, version: &str) -> IngestedBatch {
    IngestedBatch {
        name: name.into(),
        source_dir: format!("/data/{name}").into(),
        soil: "JLU-2a".into(),
        gravity_m_s2: 9.81,
        files: vec![
            raw("batch.toml", name),
            // Each batch's own data: the same content in two batches is a duplicate.
            raw("N-LC-1.txt", &format!("{name}/{version}")),
            raw("plate/p.csv", &format!("{name}/plate")),
        ],
        trials: vec![
            trial(name, "N-LC-1", "LC", SoilState::Natural, 0.2),
            trial(name, "N-SD-2", "SD", SoilState::Loose, 0.4),
            summary_trial(name, "T-3"),
        ],
        samples: vec![run("N-LC-1", 0.0), run("N-SD-2", 5.0)],
        plate_tests: vec![PlateTest {
            file: "plate/p.csv".into(),
            soil_state: SoilState::Natural,
            plate_width_m: 0.05,
            sinkage_m: vec![0.0, 0.01],
            pressure_pa: vec![0.0, 1000.0],
        }],
        shear_tests: vec![ShearTest {
            file: "shear/s.csv".into(),
            soil_state: SoilState::Natural,
            normal_stress_pa: 2000.0,
            shear_disp_m: vec![0.0, 0.001, 0.002],
            shear_stress_pa: vec![0.0, 500.0, 800.0],
        }],
        soil_parameters: vec![(
            SoilState::Natural,
            SoilParams {
                kc: 1400.0,
                kphi: 820_000.0,
                n: 1.0,
                c: 170.0,
                phi_deg: 35.0,
                k: 0.018,
            },
        )],
        soil_densities: vec![(SoilState::Natural, 1650.0)],
    }
}

/// Every file under `root` with its bytes (folders included, as empty entries).
fn snapshot(root: &Path) -> BTreeMap<String, Vec<u8>> {
    fn walk(root: &Path, dir: &Path, out: &mut BTreeMap<String, Vec<u8>>) {
        for e in std::fs::read_dir(dir).unwrap() {
            let p = e.unwrap().path();
            let rel = p.strip_prefix(root).unwrap().to_string_lossy().into_owned();
            if p.is_dir() {
                out.insert(format!("{rel}/"), Vec::new());
                walk(root, &p, out);
            } else {
                out.insert(rel, std::fs::read(&p).unwrap());
            }
        }
    }
    let mut out = BTreeMap::new();
    if root.exists() {
        walk(root, root, &mut out);
    }
    out
}

fn all_trials(root: &Path) -> DataFrame {
    CatalogReader::open(root)
        .unwrap()
        .trials(&TrialsFilter::default())
        .unwrap()
}

fn f64_at(df: &DataFrame, name: &str, i: usize) -> Option<f64> {
    df.column(name).unwrap().f64().unwrap().get(i)
}

fn str_at(df: &DataFrame, name: &str, i: usize) -> Option<String> {
    df.column(name)
        .unwrap()
        .str()
        .unwrap()
        .get(i)
        .map(String::from)
}

#[test]
fn trials_read_back_with_the_documented_columns_values_and_nulls() {
    let dir = tempfile::tempdir().unwrap();
    let root = dir.path().join("cat");
    let out = ingest_batch(&root, &batch("b1", "v1"), &IngestSettings::default()).unwrap();
    let IngestOutcome::Added(entry) = out else {
        panic!("expected Added, got {out:?}")
    };
    assert_eq!(entry.counts.runs, 3);
    assert_eq!(entry.counts.samples, 6);
    assert_eq!(entry.counts.dropped_rows, 2);
    assert_eq!(entry.counts.spikes_removed, 4);
    assert_eq!(entry.tables.trials.rows, 3);
    assert_eq!(entry.tables.samples.rows, 6);
    assert_eq!(entry.tables.plate.rows, 2);
    assert_eq!(entry.tables.shear.rows, 3);
    assert_eq!(entry.soilbin_version, env!("CARGO_PKG_VERSION"));
    assert_eq!(entry.files.len(), 3);
    assert_eq!(entry.files[1].path, "N-LC-1.txt");

    let df = all_trials(&root);
    let names: Vec<String> = df
        .get_column_names()
        .iter()
        .map(|s| s.to_string())
        .collect();
    let expected = [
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
    assert_eq!(names, expected);
    assert_eq!(df.height(), 3);
    assert_eq!(str_at(&df, "trial_id", 1).as_deref(), Some("N-SD-2"));
    assert_eq!(str_at(&df, "batch", 1).as_deref(), Some("b1"));
    assert_eq!(str_at(&df, "soil_state", 1).as_deref(), Some("loose"));
    assert_eq!(str_at(&df, "shape", 0).as_deref(), Some("cylinder"));
    assert_eq!(str_at(&df, "format", 2).as_deref(), Some("summary-v1"));
    assert_eq!(f64_at(&df, "slip", 1), Some(0.404));
    assert_eq!(f64_at(&df, "load_N", 0), Some(60.0));
    assert_eq!(
        df.column("lug_count").unwrap().i32().unwrap().get(0),
        Some(16)
    );
    assert_eq!(df.column("samples").unwrap().i64().unwrap().get(0), Some(3));
    // The summary row has nulls where the table gave nothing.
    assert_eq!(f64_at(&df, "torque_Nm", 2), None);
    assert_eq!(f64_at(&df, "slip_set", 2), None);
    assert_eq!(str_at(&df, "date", 2), None);
    assert_eq!(f64_at(&df, "sinkage_m", 2), Some(0.012));
}

/// A percent-decoder written apart from the encoder (`batch_name::partition_dir_name`), as a
/// hive reader (polars, DuckDB, Spark) decodes a partition value.
fn percent_decode(s: &str) -> String {
    let b = s.as_bytes();
    let mut out = Vec::with_capacity(b.len());
    let mut i = 0;
    while i < b.len() {
        if b[i] == b'%' {
            let hex = std::str::from_utf8(&b[i + 1..i + 3]).unwrap();
            out.push(u8::from_str_radix(hex, 16).unwrap());
            i += 3;
        } else {
            out.push(b[i]);
            i += 1;
        }
    }
    String::from_utf8(out).unwrap()
}

/// What a hive reader sees of `root/<table>/` without the manifest: every `batch=<value>`
/// folder, its value percent-decoded, and every `*.parquet` file in it read whole by the eager
/// reader, as (decoded batch, path relative to `root`, frame), in folder order.
fn hive_parts(root: &Path, table: &str) -> Vec<(String, String, DataFrame)> {
    let mut out = Vec::new();
    let mut partitions: Vec<_> = std::fs::read_dir(root.join(table))
        .unwrap()
        .map(|e| e.unwrap())
        .collect();
    partitions.sort_by_key(|e| e.file_name());
    for p in partitions {
        let pname = p.file_name().to_string_lossy().into_owned();
        let value = pname
            .strip_prefix("batch=")
            .unwrap_or_else(|| panic!("{pname}"));
        let mut files: Vec<_> = std::fs::read_dir(p.path())
            .unwrap()
            .map(|e| e.unwrap())
            .collect();
        files.sort_by_key(|e| e.file_name());
        for f in files {
            let fname = f.file_name().to_string_lossy().into_owned();
            if !fname.ends_with(".parquet") {
                continue;
            }
            let df = ParquetReader::new(std::fs::File::open(f.path()).unwrap())
                .finish()
                .unwrap();
            out.push((
                percent_decode(value),
                format!("{table}/{pname}/{fname}"),
                df,
            ));
        }
    }
    out
}

/// Whether `path` is `<table>/batch=<encoded>/part-<16 hex digits>.parquet`.
fn is_hive_part(path: &str, table: &str, encoded: &str) -> bool {
    let Some(file) = path
        .strip_prefix(&format!("{table}/batch={encoded}/"))
        .and_then(|f| f.strip_prefix("part-"))
        .and_then(|f| f.strip_suffix(".parquet"))
    else {
        return false;
    };
    file.len() == 16 && file.bytes().all(|b| b.is_ascii_hexdigit())
}

#[test]
fn partitions_read_as_hive_with_string_keys() {
    // The property a hive reader (polars' `scan_parquet` with hive partitioning, DuckDB,
    // Spark) relies on: under `<table>/` there are only `batch=<percent-encoded name>` folders
    // holding `part-<id>.parquet` files; each file is a plain Parquet table with the
    // documented columns and no `batch` column; the files under a folder are exactly the
    // parts the manifest lists for that batch, and their rows are the rows it records.
    let dir = tempfile::tempdir().unwrap();
    let root = dir.path();
    let names = ["2011-05-a", "b c/d=e"];
    for name in names {
        ingest_batch(root, &batch(name, "v"), &IngestSettings::default()).unwrap();
    }
    assert!(root.join("trials/batch=2011-05-a").is_dir());
    assert!(root.join("trials/batch=b%20c%2Fd%3De").is_dir());
    let manifest = read_manifest(root).unwrap();
    let encoded = ["2011-05-a", "b%20c%2Fd%3De"];
    let trial_file_columns: Vec<&str> = tables::TRIAL_FILE_COLUMNS.to_vec();
    let documented: [(&str, usize, Vec<&str>); 4] = [
        ("trials", 3, trial_file_columns),
        (
            "samples",
            6,
            vec![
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
                "spike",
            ],
        ),
        (
            "plate",
            2,
            vec![
                "file",
                "soil_state",
                "plate_width_m",
                "sinkage_m",
                "pressure_Pa",
            ],
        ),
        (
            "shear",
            3,
            vec![
                "file",
                "soil_state",
                "normal_stress_Pa",
                "shear_disp_m",
                "shear_stress_Pa",
            ],
        ),
    ];
    for (table, rows, columns) in documented {
        let parts = hive_parts(root, table);
        // Every batch once, its folder value decoding to its name (in folder order, which is
        // the order of the encoded names).
        let got: Vec<&str> = parts.iter().map(|(b, _, _)| b.as_str()).collect();
        assert_eq!(got, names, "{table}");
        for (entry, enc) in manifest.batches.iter().zip(encoded) {
            let part = entry
                .tables
                .parts()
                .into_iter()
                .find(|(t, _)| *t == table)
                .map(|(_, p)| p)
                .unwrap();
            assert!(is_hive_part(&part.path, table, enc), "{}", part.path);
            // The one file under the batch's folder is the listed part.
            let (_, path, df) = parts.iter().find(|(b, _, _)| *b == entry.name).unwrap();
            assert_eq!(*path, part.path, "{table}");
            let got: Vec<String> = (df.get_column_names().iter())
                .map(|s| s.to_string())
                .collect();
            assert_eq!(got, columns, "{table}: columns of {path}");
            assert_eq!(df.height(), rows, "{table}: rows of {path}");
            assert_eq!(part.rows, rows as u64, "{table}: rows the manifest records");
        }
        // The union of the parts: every row of every batch.
        let total: usize = parts.iter().map(|(_, _, df)| df.height()).sum();
        assert_eq!(total, 2 * rows, "{table}");
    }
    let samples = ParquetReader::new(
        std::fs::File::open(
            root.join(&read_manifest(root).unwrap().batches[0].tables.samples.path),
        )
        .unwrap(),
    )
    .finish()
    .unwrap();
    let names: Vec<String> = samples
        .get_column_names()
        .iter()
        .map(|s| s.to_string())
        .collect();
    assert_eq!(
        names,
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
        ]
    );
    assert_eq!(
        samples.column("time_s").unwrap().f64().unwrap().get(3),
        Some(5.0)
    );
    assert!(
        samples
            .column("slip")
            .unwrap()
            .f64()
            .unwrap()
            .get(0)
            .unwrap()
            .is_nan()
    );
    assert_eq!(
        samples.column("spike").unwrap().bool().unwrap().get(1),
        Some(true)
    );
}

#[test]
fn identical_reingest_is_a_no_op_and_writes_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let root = dir.path();
    ingest_batch(root, &batch("b1", "v1"), &IngestSettings::default()).unwrap();
    let before = snapshot(root);
    for replace in [false, true] {
        let out = ingest_batch(
            root,
            &batch("b1", "v1"),
            &IngestSettings {
                replace,
                ..Default::default()
            },
        )
        .unwrap();
        assert!(matches!(out, IngestOutcome::Unchanged(_)), "{out:?}");
        assert_eq!(snapshot(root), before);
    }
}

#[test]
fn changed_content_is_refused_unchanged_and_replaced_on_request() {
    let dir = tempfile::tempdir().unwrap();
    let root = dir.path();
    ingest_batch(root, &batch("b1", "v1"), &IngestSettings::default()).unwrap();
    ingest_batch(root, &batch("b2", "v1"), &IngestSettings::default()).unwrap();
    let before = snapshot(root);
    let old = read_manifest(root).unwrap().batch("b1").unwrap().clone();

    let mut changed = batch("b1", "v2 longer");
    changed.files.push(raw("extra.csv", "x"));
    changed.files.retain(|f| f.path != "plate/p.csv");
    changed.trials[0].torque_nm = Some(2.5);
    let err = ingest_batch(root, &changed, &IngestSettings::default()).unwrap_err();
    match &err {
        CatalogError::BatchChanged { name, changes, .. } => {
            assert_eq!(name, "b1");
            assert_eq!(
                changes,
                &[
                    FileChange::Changed("N-LC-1.txt".into()),
                    FileChange::Added("extra.csv".into()),
                    FileChange::Removed("plate/p.csv".into()),
                ]
            );
        }
        other => panic!("expected BatchChanged, got {other:?}"),
    }
    let msg = err.to_string();
    assert!(
        msg.contains("\"b1\"") && msg.contains("N-LC-1.txt changed"),
        "{msg}"
    );
    assert_eq!(
        snapshot(root),
        before,
        "a refused batch must not touch the catalog"
    );

    let out = ingest_batch(
        root,
        &changed,
        &IngestSettings {
            replace: true,
            ..Default::default()
        },
    )
    .unwrap();
    let IngestOutcome::Replaced { entry, changes } = out else {
        panic!("expected Replaced")
    };
    assert_eq!(changes.len(), 3);
    assert_ne!(entry.tables.trials.path, old.tables.trials.path);
    for (_, part) in old.tables.parts() {
        assert!(
            !root.join(&part.path).exists(),
            "old {} left behind",
            part.path
        );
    }
    let df = all_trials(root);
    assert_eq!(df.height(), 6);
    assert_eq!(f64_at(&df, "torque_Nm", 0), Some(2.5));
    assert_eq!(str_at(&df, "batch", 3).as_deref(), Some("b2"));
    // b2 untouched, byte for byte.
    let after = snapshot(root);
    for (k, v) in &before {
        if k.contains("batch=b2") {
            assert_eq!(after.get(k), Some(v), "{k}");
        }
    }
    assert!(!root.join(STAGING_DIR).exists());
}

#[test]
fn a_failure_after_the_commit_rename_keeps_the_committed_batch_whole() {
    // The manifest rename is the commit. An error after it (here an injected failure of the
    // folder sync) must not make the clean-up delete the parts the new manifest lists.
    let dir = tempfile::tempdir().unwrap();
    let root = dir.path();
    ingest_batch(root, &batch("b1", "v1"), &IngestSettings::default()).unwrap();
    let changed = batch("b1", "v2 longer");
    FAIL_AT.with(|f| f.set(Some("sync-after-commit")));
    let result = ingest_batch(
        root,
        &changed,
        &IngestSettings {
            replace: true,
            ..Default::default()
        },
    );
    FAIL_AT.with(|f| f.set(None));
    let err = result.unwrap_err();
    match &err {
        CatalogError::CommittedNotDurable { batch, source } => {
            assert_eq!(batch, "b1");
            assert!(
                matches!(&**source, CatalogError::Io { op: "sync", source, .. } if source.to_string() == "injected failure"),
                "{source:?}"
            );
        }
        other => panic!("expected CommittedNotDurable, got {other:?}"),
    }
    assert!(
        err.to_string().starts_with("batch \"b1\" is committed"),
        "{err}"
    );
    let manifest = read_manifest(root).unwrap();
    let entry = manifest.batch("b1").unwrap();
    assert_eq!(
        entry.files,
        batch("b1", "v2 longer")
            .files
            .iter()
            .map(ManifestFile::from)
            .collect::<Vec<_>>()
    );
    for (table, part) in entry.tables.parts() {
        assert!(
            root.join(&part.path).is_file(),
            "{table}: committed part {} was deleted",
            part.path
        );
    }
    assert_eq!(all_trials(root).height(), 3);
}

#[test]
fn leftovers_of_an_interrupted_commit_are_ignored_by_readers_and_removed_by_the_next_writer() {
    let dir = tempfile::tempdir().unwrap();
    let root = dir.path();
    ingest_batch(root, &batch("b1", "v1"), &IngestSettings::default()).unwrap();
    let before = snapshot(root);
    // What a crash between moving the parts in and renaming the manifest leaves: staging with
    // a half-written manifest, orphan parts of a new batch and of a replacement.
    std::fs::create_dir_all(root.join(".staging/0123/trials")).unwrap();
    std::fs::write(root.join(".staging/0123/manifest.json"), "{\"catalog_ver").unwrap();
    std::fs::create_dir_all(root.join("trials/batch=b9")).unwrap();
    std::fs::write(root.join("trials/batch=b9/part-0123.parquet"), "PAR1 half").unwrap();
    std::fs::write(root.join("samples/batch=b1/part-0123.parquet"), "PAR1 half").unwrap();
    // A user's file in the catalog is not ours to delete.
    std::fs::write(root.join("trials/batch=b1/NOTES.txt"), "mine").unwrap();

    let df = all_trials(root);
    assert_eq!(df.height(), 3);
    let m = read_manifest(root).unwrap();
    assert_eq!(m.batches.len(), 1);

    let w = CatalogWriter::open(root).unwrap();
    drop(w);
    let mut after = snapshot(root);
    assert_eq!(
        after.remove("trials/batch=b1/NOTES.txt").as_deref(),
        Some(&b"mine"[..])
    );
    assert_eq!(after, before);
}

#[test]
fn filters_select_batch_wheel_and_soil_state() {
    let dir = tempfile::tempdir().unwrap();
    let root = dir.path();
    ingest_batch(root, &batch("b1", "v"), &IngestSettings::default()).unwrap();
    ingest_batch(root, &batch("b2", "v"), &IngestSettings::default()).unwrap();
    let reader = CatalogReader::open(root).unwrap();
    let count = |f: TrialsFilter| reader.trials(&f).unwrap().height();
    assert_eq!(count(TrialsFilter::default()), 6);
    assert_eq!(
        count(TrialsFilter {
            batches: vec!["b2".into()],
            ..Default::default()
        }),
        3
    );
    assert_eq!(
        count(TrialsFilter {
            wheel: Some("SD".into()),
            ..Default::default()
        }),
        4
    );
    assert_eq!(
        count(TrialsFilter {
            batches: vec!["b1".into()],
            wheel: Some("SD".into()),
            soil_state: Some(SoilState::Loose),
        }),
        2
    );
    assert_eq!(
        count(TrialsFilter {
            soil_state: Some(SoilState::Natural),
            wheel: Some("nope".into()),
            ..Default::default()
        }),
        0
    );
    let err = reader
        .trials(&TrialsFilter {
            batches: vec!["b3".into()],
            ..Default::default()
        })
        .unwrap_err();
    assert!(err.to_string().contains("\"b3\""), "{err}");
    assert!(err.to_string().contains("b1, b2"), "{err}");
}

#[test]
fn empty_selection_keeps_the_columns() {
    let dir = tempfile::tempdir().unwrap();
    let root = dir.path();
    ingest_batch(root, &batch("b1", "v"), &IngestSettings::default()).unwrap();
    let df = CatalogReader::open(root)
        .unwrap()
        .trials(&TrialsFilter {
            wheel: Some("none".into()),
            ..Default::default()
        })
        .unwrap();
    assert_eq!(df.height(), 0);
    assert_eq!(df.width(), 39);
}

#[test]
fn a_folder_without_manifest_is_not_a_catalog() {
    let dir = tempfile::tempdir().unwrap();
    let err = CatalogReader::open(dir.path()).unwrap_err();
    assert!(matches!(err, CatalogError::NotACatalog { .. }), "{err:?}");
    let err = CatalogReader::open(&dir.path().join("missing")).unwrap_err();
    assert!(matches!(err, CatalogError::NotACatalog { .. }), "{err:?}");
}

#[test]
fn a_broken_or_foreign_manifest_is_refused_with_its_path() {
    let dir = tempfile::tempdir().unwrap();
    let root = dir.path();
    std::fs::write(
        root.join(MANIFEST_FILE),
        "{\"catalog_version\": 1, \"batches\": [",
    )
    .unwrap();
    let err = CatalogReader::open(root).unwrap_err();
    assert!(
        matches!(err, CatalogError::ManifestSyntax { .. }),
        "{err:?}"
    );
    assert!(err.to_string().contains("manifest.json"), "{err}");
    std::fs::write(
        root.join(MANIFEST_FILE),
        "{\"catalog_version\": 7, \"batches\": []}",
    )
    .unwrap();
    let err = CatalogWriter::open(root).unwrap_err();
    assert!(
        matches!(err, CatalogError::UnsupportedVersion { found: 7, .. }),
        "{err:?}"
    );

    ingest_batch(
        &root.join("c"),
        &batch("b1", "v"),
        &IngestSettings::default(),
    )
    .unwrap();
    let path = root.join("c").join(MANIFEST_FILE);
    let text = std::fs::read_to_string(&path).unwrap();
    std::fs::write(&path, text.replace("trials/batch=b1/", "../../etc/")).unwrap();
    let err = CatalogReader::open(&root.join("c")).unwrap_err();
    assert!(
        matches!(err, CatalogError::ManifestInvalid { .. }),
        "{err:?}"
    );
}

#[test]
fn manifest_round_trips_and_matches_its_schema_shape() {
    let dir = tempfile::tempdir().unwrap();
    let root = dir.path();
    ingest_batch(root, &batch("b1", "v"), &IngestSettings::default()).unwrap();
    let text = std::fs::read_to_string(root.join(MANIFEST_FILE)).unwrap();
    let v: serde_json::Value = serde_json::from_str(&text).unwrap();
    assert_eq!(v["catalog_version"], 1);
    let b = &v["batches"][0];
    assert_eq!(b["name"], "b1");
    assert_eq!(b["files"][0]["path"], "batch.toml");
    assert_eq!(b["soil_parameters"]["natural"]["K"], 0.018);
    let at = b["ingested_at"].as_str().unwrap();
    assert_eq!(at.len(), 20, "{at}");
    assert!(at.ends_with('Z') && at.as_bytes()[10] == b'T', "{at}");
    let schema = serde_json::to_value(manifest_schema()).unwrap();
    assert_eq!(schema["additionalProperties"], false);
    assert_eq!(
        schema["required"],
        serde_json::json!(["catalog_version", "batches"])
    );
}

#[test]
fn batch_names_are_percent_encoded_and_bad_ones_refused() {
    assert_eq!(
        partition_dir("2011-05-JLU2a_natural.v1~").unwrap(),
        "batch=2011-05-JLU2a_natural.v1~"
    );
    assert_eq!(partition_dir("a/b c=%").unwrap(), "batch=a%2Fb%20c%3D%25");
    assert_eq!(partition_dir("月").unwrap(), "batch=%E6%9C%88");
    assert!(matches!(
        partition_dir(""),
        Err(CatalogError::InvalidBatchName { .. })
    ));
    assert!(matches!(
        partition_dir("a\nb"),
        Err(CatalogError::InvalidBatchName { .. })
    ));
    assert!(matches!(
        partition_dir(&"x".repeat(250)),
        Err(CatalogError::InvalidBatchName { .. })
    ));
    let dir = tempfile::tempdir().unwrap();
    let err = ingest_batch(dir.path(), &batch("", "v"), &IngestSettings::default()).unwrap_err();
    assert!(
        matches!(err, CatalogError::InvalidBatchName { .. }),
        "{err:?}"
    );
}

#[test]
fn output_formats_by_extension() {
    assert_eq!(
        TableFormat::from_path(Path::new("a.csv")).unwrap(),
        TableFormat::Csv
    );
    assert_eq!(
        TableFormat::from_path(Path::new("a.JSON")).unwrap(),
        TableFormat::Json
    );
    assert_eq!(
        TableFormat::from_path(Path::new("x/a.parquet")).unwrap(),
        TableFormat::Parquet
    );
    for bad in ["a.xlsx", "a", "a.csv.gz"] {
        let err = TableFormat::from_path(Path::new(bad)).unwrap_err();
        assert!(err.to_string().contains(".csv, .json or .parquet"), "{err}");
        assert!(err.to_string().contains(bad), "{err}");
    }
    let dir = tempfile::tempdir().unwrap();
    let root = dir.path().join("cat");
    ingest_batch(&root, &batch("b1", "v"), &IngestSettings::default()).unwrap();
    let mut df = all_trials(&root);
    for ext in ["csv", "json", "parquet"] {
        let out = dir.path().join(format!("t.{ext}"));
        let mut bytes = Vec::new();
        write_table(
            &mut df,
            TableFormat::from_path(&out).unwrap(),
            &mut bytes,
            &out,
        )
        .unwrap();
        match ext {
            "csv" => {
                let text = String::from_utf8(bytes).unwrap();
                assert!(
                    text.starts_with("trial_id,batch,wheel,shape,radius_m,"),
                    "{text}"
                );
                assert_eq!(text.lines().count(), 4);
            }
            "json" => {
                let v: serde_json::Value = serde_json::from_slice(&bytes).unwrap();
                assert_eq!(v.as_array().unwrap().len(), 3);
                assert_eq!(v[2]["torque_Nm"], serde_json::Value::Null);
                assert_eq!(v[0]["torque_Nm"], 1.25);
            }
            _ => {
                let back = ParquetReader::new(std::io::Cursor::new(bytes))
                    .finish()
                    .unwrap();
                assert!(back.equals_missing(&df));
            }
        }
    }
    let leftovers: Vec<_> = std::fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.contains(".tmp-"))
        .collect();
    assert!(leftovers.is_empty(), "{leftovers:?}");
}

#[test]
fn csv_and_json_text_cells_are_quoted_and_escaped_as_polars_wrote_them() {
    // An empty text is `""` in CSV (an empty cell is a null); a comma, a quote or a line break
    // quotes the cell, quotes doubled; JSON escapes as JSON does; numbers are the shortest text
    // that reads back as the value, integers as integers, booleans as words.
    let text: Vec<Option<&str>> = vec![
        Some(""),
        Some("a,b"),
        Some("say \"hi\""),
        Some("l1\nl2"),
        None,
        Some("月 é"),
    ];
    let mut df = DataFrame::new(
        6,
        vec![
            Column::new("t".into(), text),
            Column::new(
                "x".into(),
                vec![
                    Some(0.0),
                    Some(-1.5),
                    Some(9.813201256131103e-5),
                    Some(4.27890468120375e-13),
                    None,
                    Some(20.000000000000004),
                ],
            ),
            Column::new(
                "n".into(),
                vec![Some(0i64), Some(-3), Some(i64::MAX), None, Some(7), Some(1)],
            ),
            Column::new(
                "b".into(),
                vec![
                    Some(true),
                    Some(false),
                    None,
                    Some(true),
                    Some(false),
                    Some(true),
                ],
            ),
        ],
    )
    .unwrap();
    let render = |format: TableFormat, df: &mut DataFrame| {
        let mut bytes = Vec::new();
        write_table(df, format, &mut bytes, Path::new("t")).unwrap();
        String::from_utf8(bytes).unwrap()
    };
    assert_eq!(
        render(TableFormat::Csv, &mut df),
        "t,x,n,b\n\"\",0.0,0,true\n\"a,b\",-1.5,-3,false\n\"say \"\"hi\"\"\",0.00009813201256131103,9223372036854775807,\n\"l1\nl2\",4.27890468120375e-13,,true\n,,7,false\n月 é,20.000000000000004,1,true\n"
    );
    assert_eq!(
        render(TableFormat::Json, &mut df),
        r#"[{"t":"","x":0.0,"n":0,"b":true},{"t":"a,b","x":-1.5,"n":-3,"b":false},{"t":"say \"hi\"","x":0.00009813201256131103,"n":9223372036854775807,"b":null},{"t":"l1\nl2","x":4.27890468120375e-13,"n":null,"b":true},{"t":null,"x":null,"n":7,"b":false},{"t":"月 é","x":20.000000000000004,"n":1,"b":true}]"#
    );
    // A column type the tables never hold is refused by name, not written wrongly.
    let mut odd = DataFrame::new(1, vec![Column::new("u".into(), vec![1u32])]).unwrap();
    let mut bytes = Vec::new();
    let err = write_table(&mut odd, TableFormat::Csv, &mut bytes, Path::new("t.csv")).unwrap_err();
    assert!(err.to_string().contains("column u has type u32"), "{err}");
}

/// NaN-aware equality of sample vectors (slip is NaN where the wheel does not turn).
fn same_f64s(a: &[f64], b: &[f64]) -> bool {
    a.len() == b.len()
        && a.iter()
            .zip(b)
            .all(|(x, y)| x.to_bits() == y.to_bits() || (x.is_nan() && y.is_nan()))
}

/// A speed as the catalog gives it back: through the mm/s column and back to m/s.
fn through_mm(v: Option<f64>) -> Option<f64> {
    v.map(|v| super::tables::from_mm(super::tables::to_mm(v)))
}

#[test]
fn a_real_batch_loads_back_field_by_field() {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../datasets/2011-05-natural");
    let b = crate::read_batch(&src).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let root = dir.path().join("cat");
    let entry = ingest_batch(&root, &b, &IngestSettings::default())
        .unwrap()
        .entry()
        .clone();
    let reader = CatalogReader::open(&root).unwrap();
    let data = reader.load(&[]).unwrap();

    assert_eq!(data.batches, vec![entry]);
    assert_eq!(data.trials.len(), b.trials.len());
    for (got, want) in data.trials.iter().zip(&b.trials) {
        // Speeds leave the code in mm/s and come back in m/s: within 1e-15 relative.
        for (g, w) in [
            (got.speed_set_m_s, want.speed_set_m_s),
            (got.speed_m_s, want.speed_m_s),
            (got.speed_std_m_s, want.speed_std_m_s),
        ] {
            let (g, w) = (g.unwrap(), w.unwrap());
            assert!(
                (g - w).abs() <= 1e-14 * w.abs(),
                "{}: {g} vs {w}",
                want.trial_id
            );
        }
        let want = TrialSummary {
            speed_set_m_s: through_mm(want.speed_set_m_s),
            speed_m_s: through_mm(want.speed_m_s),
            speed_std_m_s: through_mm(want.speed_std_m_s),
            ..want.clone()
        };
        assert_eq!(*got, want);
    }
    // The commanded speeds of the batch are whole mm/s in batch.toml and in the table.
    let df = reader.trials(&TrialsFilter::default()).unwrap();
    for i in 0..df.height() {
        let mm = f64_at(&df, "speed_set_mm_s", i).unwrap();
        assert_eq!(mm, mm.round(), "row {i}: {mm}");
    }
    assert_eq!(data.plate_tests, b.plate_tests);
    assert_eq!(data.shear_tests, b.shear_tests);
    let params: Vec<(String, SoilState, SoilParams)> = b
        .soil_parameters
        .iter()
        .map(|(s, p)| (b.name.clone(), *s, *p))
        .collect();
    assert_eq!(data.soil_parameters, params);
    let densities: Vec<(String, SoilState, f64)> = b
        .soil_densities
        .iter()
        .map(|(s, rho)| (b.name.clone(), *s, *rho))
        .collect();
    assert_eq!(data.densities, densities);

    // Every run's samples, asked for out of file order, come back in the order asked, bit for
    // bit, across the part's row groups.
    let total: usize = b.samples.iter().map(|r| r.time_s.len()).sum();
    assert!(total > 3 * super::ROW_GROUP_ROWS, "{total} samples");
    let order: Vec<usize> = (0..b.samples.len()).rev().collect();
    let ids: Vec<String> = order
        .iter()
        .map(|&i| b.samples[i].trial_id.clone())
        .collect();
    let runs = reader.samples(&ids).unwrap();
    assert_eq!(runs.len(), b.samples.len());
    for (got, &i) in runs.iter().zip(&order) {
        let want = &b.samples[i];
        assert_eq!(got.trial_id, want.trial_id);
        assert_eq!(got.spike, want.spike);
        for (name, g, w) in [
            ("time_s", &got.time_s, &want.time_s),
            ("carriage_x_m", &got.carriage_x_m, &want.carriage_x_m),
            ("sinkage_m", &got.sinkage_m, &want.sinkage_m),
            (
                "wheel_angle_rad",
                &got.wheel_angle_rad,
                &want.wheel_angle_rad,
            ),
            ("torque_Nm", &got.torque_nm, &want.torque_nm),
            ("drawbar_N", &got.drawbar_n, &want.drawbar_n),
            (
                "carriage_speed_m_s",
                &got.carriage_speed_m_s,
                &want.carriage_speed_m_s,
            ),
            (
                "wheel_speed_rad_s",
                &got.wheel_speed_rad_s,
                &want.wheel_speed_rad_s,
            ),
            ("slip", &got.slip, &want.slip),
        ] {
            assert!(same_f64s(g, w), "{}: {name} differs", want.trial_id);
        }
    }
}

#[test]
fn load_selects_batches_and_refuses_unknown_names_and_trials() {
    let dir = tempfile::tempdir().unwrap();
    let root = dir.path().join("cat");
    ingest_batch(&root, &batch("b1", "v1"), &IngestSettings::default()).unwrap();
    ingest_batch(&root, &batch("b2", "v1"), &IngestSettings::default()).unwrap();
    let reader = CatalogReader::open(&root).unwrap();
    let all = reader.load(&[]).unwrap();
    assert_eq!(all.batches.len(), 2);
    assert_eq!(all.trials.len(), 6);
    assert_eq!(all.plate_tests.len(), 2);
    let one = reader.load(&["b2".to_string()]).unwrap();
    assert_eq!(one.batches.len(), 1);
    assert!(one.trials.iter().all(|t| t.batch == "b2"));
    assert_eq!(one.trials, batch("b2", "v1").trials);
    assert_eq!(
        one.soil_parameters,
        vec![(
            "b2".to_string(),
            SoilState::Natural,
            batch("b2", "v1").soil_parameters[0].1
        )]
    );
    // [soil_state.natural] density_kg_m3 travels through the manifest to the fit's input.
    assert_eq!(
        one.densities,
        vec![("b2".to_string(), SoilState::Natural, 1650.0)]
    );
    assert_eq!(one.batches[0].density_kg_m3.get("natural"), Some(&1650.0));
    let e = reader.load(&["b3".to_string()]).unwrap_err();
    assert_eq!(
        e.to_string(),
        "no batch \"b3\" in the catalog (it holds: b1, b2)"
    );
    // The same trial id in both batches: ambiguous. A summary run has no samples.
    let e = reader.samples(&["N-LC-1".to_string()]).unwrap_err();
    assert!(matches!(e, CatalogError::AmbiguousTrial { .. }), "{e}");
    let e = reader.samples(&["nope".to_string()]).unwrap_err();
    assert_eq!(e.to_string(), "no trial \"nope\" in the catalog");
    drop(reader);
    let dir2 = tempfile::tempdir().unwrap();
    let root2 = dir2.path().join("cat");
    ingest_batch(&root2, &batch("b1", "v1"), &IngestSettings::default()).unwrap();
    let reader = CatalogReader::open(&root2).unwrap();
    let e = reader.samples(&["T-3".to_string()]).unwrap_err();
    assert_eq!(
        e.to_string(),
        "trial \"T-3\" of batch \"b1\" comes from a summary table and has no samples"
    );
    let got = reader.samples(&["N-SD-2".to_string()]).unwrap();
    let want = run("N-SD-2", 5.0);
    assert_eq!(got[0].time_s, want.time_s);
    assert_eq!(got[0].spike, want.spike);
}

#[test]
fn replicates_share_a_condition_and_other_settings_do_not() {
    let a = trial("b", "A", "LC", SoilState::Natural, 0.2);
    // A replicate: same settings, other measured values.
    let replicate = TrialSummary {
        trial_id: "A2".into(),
        slip: Some(0.23),
        speed_m_s: Some(0.0151),
        sinkage_m: Some(0.02),
        ..a.clone()
    };
    assert_eq!(a.condition(), replicate.condition());
    assert_eq!(a.condition(), "LC|natural|load_N=60|slip=0.2|speed_mm_s=15");
    let others = [
        TrialSummary {
            wheel: "SC".into(),
            ..a.clone()
        },
        TrialSummary {
            soil_state: SoilState::Loose,
            ..a.clone()
        },
        TrialSummary {
            load_n: 90.0,
            ..a.clone()
        },
        TrialSummary {
            slip_set: Some(0.4),
            ..a.clone()
        },
        TrialSummary {
            speed_set_m_s: Some(0.035),
            ..a.clone()
        },
    ];
    for o in &others {
        assert_ne!(a.condition(), o.condition(), "{}", o.condition());
    }
    // A summary row has no commanded values: its measured ones key it.
    let s = summary_trial("b", "S");
    assert_eq!(s.condition(), "SD|loose|load_N=60|slip=0.304|speed_mm_s=-");
}

/// Every file and folder under `dir`, relative, sorted.
fn tree(dir: &Path) -> Vec<String> {
    snapshot(dir).into_keys().collect()
}

#[test]
fn any_accepted_batch_name_keeps_the_catalog_listing_reading_and_accepting() {
    let long_ok = "x".repeat(249);
    let wide_ok = "é".repeat(41); // 41 × %C3%A9 = 246 bytes
    let cases: Vec<(String, bool)> = [
        ("run..2", true),
        ("..", true),
        (".", true),
        ("../evil", true),
        ("../../../../tmp/evil", true),
        ("a/b", true),
        ("a\\b", true),
        ("/abs", true),
        ("C:\\x", true),
        ("50%", true),
        ("%2F..%2F", true),
        ("a b", true),
        (" lead", true),
        ("月の砂 JLU-2a", true),
        ("🌙", true),
        ("\u{200b}", true),
        ("CON", true),
        ("NUL.txt", true),
        ("batch=x", true),
        ("part-0000000000000001.parquet", true),
        (".staging", true),
        ("manifest.json", true),
        ("~", true),
        ("a\tb", false),
        ("a\nb", false),
        ("\u{7f}", false),
        ("", false),
        ("   ", false),
    ]
    .into_iter()
    .map(|(n, ok)| (n.to_string(), ok))
    .chain([
        (long_ok, true),
        ("x".repeat(250), false),
        ("x".repeat(300), false),
        (wide_ok, true),
        ("é".repeat(42), false),
    ])
    .collect();
    // One catalog takes every accepted name in turn (each commit is a few fsyncs).
    let dir = tempfile::tempdir().unwrap();
    let root = dir.path().join("cat");
    ingest_batch(&root, &batch("first", "v1"), &IngestSettings::default()).unwrap();
    let mut names = vec!["first".to_string()];
    for (name, accepted) in &cases {
        assert_eq!(
            crate::batch_name::partition_dir_name(name).is_ok(),
            *accepted,
            "{name:?}: the rule"
        );
        let before = snapshot(&root);
        let result = ingest_batch(&root, &batch(name, "v1"), &IngestSettings::default());
        if !*accepted {
            assert!(
                matches!(result, Err(CatalogError::InvalidBatchName { .. })),
                "{name:?}: {result:?}"
            );
            assert_eq!(
                snapshot(&root),
                before,
                "{name:?}: a refused name changed the catalog"
            );
            continue;
        }
        result.unwrap_or_else(|e| panic!("{name:?}: {e}"));
        names.push(name.clone());
        // The catalog still opens and reads the new batch back (the manifest check applies
        // the same rule as the writer).
        let reader = CatalogReader::open(&root).unwrap_or_else(|e| panic!("{name:?}: {e}"));
        let data = reader.load(std::slice::from_ref(name)).unwrap();
        assert_eq!(data.trials, batch(name, "v1").trials, "{name:?}");
    }
    // Replacing the names that look like paths works too.
    for name in ["run..2", "..", "../evil", "/abs"] {
        ingest_batch(
            &root,
            &batch(name, "v2"),
            &IngestSettings {
                replace: true,
                ..Default::default()
            },
        )
        .unwrap_or_else(|e| panic!("{name:?}: replace failed: {e}"));
    }
    // A later ingest, then everything lists and reads.
    ingest_batch(&root, &batch("later", "v1"), &IngestSettings::default()).unwrap();
    names.push("later".to_string());
    names.sort();
    let reader = CatalogReader::open(&root).unwrap();
    let listed: Vec<String> = (reader.manifest().batches.iter())
        .map(|b| b.name.clone())
        .collect();
    assert_eq!(listed, names);
    let df = reader.trials(&TrialsFilter::default()).unwrap();
    assert_eq!(df.height(), 3 * names.len());
    for name in &names {
        let only = reader
            .trials(&TrialsFilter {
                batches: vec![name.clone()],
                ..TrialsFilter::default()
            })
            .unwrap();
        assert_eq!(only.height(), 3, "{name:?}");
        assert_eq!(str_at(&only, "batch", 0).as_deref(), Some(name.as_str()));
    }
    assert_eq!(reader.load(&[]).unwrap().batches.len(), names.len());
    // Nothing was written outside the catalog folder, and inside it only the documented layout.
    let outside: Vec<String> = (tree(dir.path()).into_iter())
        .filter(|p| !p.starts_with("cat"))
        .collect();
    assert!(outside.is_empty(), "written outside: {outside:?}");
    for p in tree(&root) {
        let parts: Vec<&str> = p.trim_end_matches('/').split('/').collect();
        assert!(
            parts.len() == 1 || parts.get(1).is_some_and(|d| d.starts_with("batch=")),
            "unexpected path {p}"
        );
        assert!(parts.len() <= 3, "unexpected depth {p}");
    }
}

#[test]
fn a_catalog_path_that_is_a_file_is_named_as_one() {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("cat.txt");
    std::fs::write(&file, "not a catalog").unwrap();
    let want = format!(
        "catalog {}: {} is a file, not a folder: expected a catalog folder (or a path where one can be created)",
        file.display(),
        file.display()
    );
    assert_eq!(CatalogWriter::open(&file).unwrap_err().to_string(), want);
    assert_eq!(CatalogReader::open(&file).unwrap_err().to_string(), want);
    let under = file.join("sub");
    let e = CatalogWriter::open(&under).unwrap_err().to_string();
    assert_eq!(
        e,
        format!(
            "catalog {}: {} is a file, not a folder: expected a catalog folder (or a path where one can be created)",
            under.display(),
            file.display()
        )
    );
    assert_eq!(std::fs::read(&file).unwrap(), b"not a catalog");
}

#[test]
fn point_specs_of_loaded_runs_resolve_to_the_batch_toml_wheels_at_the_measured_point() {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../datasets/2011-06-loose");
    let b = crate::read_batch(&src).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let root = dir.path().join("cat");
    ingest_batch(&root, &b, &IngestSettings::default()).unwrap();
    let data = CatalogReader::open(&root).unwrap().load(&[]).unwrap();
    let text = std::fs::read_to_string(src.join("batch.toml")).unwrap();
    let manifest = crate::batch::parse_manifest("batch.toml", &text).unwrap();
    assert!(!data.trials.is_empty());
    for t in &data.trials {
        let spec = t.point_spec().unwrap();
        let (state, wheel, point) = spec.resolve().unwrap();
        let declared = manifest
            .wheel
            .iter()
            .find(|w| w.get_ref().id == t.wheel)
            .unwrap()
            .get_ref()
            .wheel()
            .unwrap();
        assert_eq!(wheel, declared, "{}", t.trial_id);
        assert_eq!(state, t.soil_state);
        assert_eq!(point.load_n(), t.load_n);
        assert_eq!(point.slip(), t.slip.unwrap());
        assert_eq!(point.speed_m_s(), t.speed_m_s.unwrap());
    }
    // A summary row without a speed is no operating point.
    let s = summary_trial("b", "S");
    assert_eq!(s.speed_m_s, None);
    assert!(s.point_spec().is_none());
    let with_speed = TrialSummary {
        speed_m_s: Some(0.02),
        ..s
    };
    assert_eq!(with_speed.point_spec().unwrap().speed_m_s, 0.02);
}

#[test]
fn filters_that_match_nothing_list_the_values_present() {
    let dir = tempfile::tempdir().unwrap();
    let root = dir.path();
    ingest_batch(root, &batch("b1", "v"), &IngestSettings::default()).unwrap();
    let reader = CatalogReader::open(root).unwrap();
    let f = |wheel: Option<&str>, soil_state: Option<SoilState>| TrialsFilter {
        wheel: wheel.map(String::from),
        soil_state,
        ..Default::default()
    };
    let e = reader.trials_matching(&f(Some("lc"), None)).unwrap_err();
    assert_eq!(
        e.to_string(),
        "no trial has wheel \"lc\" (the selected trials have: LC, SD)"
    );
    // Each filter is checked on what the earlier ones left: SD runs are natural... and loose.
    let e = reader
        .trials_matching(&f(Some("LC"), Some(SoilState::Loose)))
        .unwrap_err();
    assert_eq!(
        e.to_string(),
        "no trial has soil_state \"loose\" (the selected trials have: natural)"
    );
    assert_eq!(
        reader
            .trials_matching(&f(Some("SD"), Some(SoilState::Loose)))
            .unwrap()
            .height(),
        2
    );
    // The plain query still gives an empty table.
    assert_eq!(reader.trials(&f(Some("lc"), None)).unwrap().height(), 0);
}

#[test]
fn remove_commits_a_manifest_without_the_batches_then_deletes_their_parts() {
    let dir = tempfile::tempdir().unwrap();
    let root = dir.path().join("cat");
    for name in ["a", "b", "c"] {
        ingest_batch(&root, &batch(name, "v"), &IngestSettings::default()).unwrap();
    }
    let before = read_manifest(&root).unwrap();
    let mut w = CatalogWriter::open(&root).unwrap();
    let e = w.remove(&["b".into(), "zz".into()]).unwrap_err();
    assert_eq!(
        e.to_string(),
        "no batch \"zz\" in the catalog (it holds: a, b, c)"
    );
    assert_eq!(read_manifest(&root).unwrap(), before);
    let removed = w.remove(&["c".into(), "a".into()]).unwrap();
    drop(w);
    let names: Vec<&str> = removed.iter().map(|b| b.name.as_str()).collect();
    assert_eq!(names, ["a", "c"]);
    let after = read_manifest(&root).unwrap();
    assert_eq!(after.batches, vec![before.batch("b").unwrap().clone()]);
    // Their parts and partition folders are gone; b's are untouched.
    let files = tree(&root);
    assert!(
        files
            .iter()
            .all(|p| !p.contains("batch=a") && !p.contains("batch=c")),
        "{files:?}"
    );
    for (_, part) in before.batch("b").unwrap().tables.parts() {
        assert!(root.join(&part.path).is_file());
    }
    assert!(!root.join(STAGING_DIR).exists());
    let data = CatalogReader::open(&root).unwrap().load(&[]).unwrap();
    assert_eq!(data.trials, batch("b", "v").trials);
}

#[test]
fn data_already_in_another_batch_or_twice_in_one_is_refused_unless_allowed() {
    let dir = tempfile::tempdir().unwrap();
    let root = dir.path();
    let original = batch("orig", "v1");
    ingest_batch(root, &original, &IngestSettings::default()).unwrap();
    let before = snapshot(root);
    // The same files under another name (batch.toml differs: it names the batch).
    let mut copy = batch("copy", "v1");
    copy.files = original.files.clone();
    copy.files[0] = raw("batch.toml", "copy");
    let err = ingest_batch(root, &copy, &IngestSettings::default()).unwrap_err();
    let CatalogError::Duplicate(d) = &err else {
        panic!("{err:?}")
    };
    assert_eq!(d.batch, "copy");
    assert_eq!(d.duplicates.len(), 2, "{d:?}");
    assert_eq!(d.duplicates[0].file, "N-LC-1.txt");
    assert_eq!(d.duplicates[0].sha256, original.files[1].sha256);
    assert_eq!(
        d.duplicates[0].repeats,
        crate::duplicates::Repeats::InCatalog {
            batch: "orig".into(),
            file: "N-LC-1.txt".into()
        }
    );
    let msg = err.to_string();
    assert!(
        msg.contains(&format!(
            "N-LC-1.txt (sha256 {}…) repeats N-LC-1.txt of batch \"orig\"",
            &original.files[1].sha256[..12]
        )),
        "{msg}"
    );
    assert_eq!(
        snapshot(root),
        before,
        "a refused duplicate changed the catalog"
    );

    // Two identical files within one batch.
    let mut twice = batch("twice", "v1");
    twice.files.push(RawFile {
        path: "N-LC-1-r2.txt".into(),
        ..twice.files[1].clone()
    });
    let err = ingest_batch(root, &twice, &IngestSettings::default()).unwrap_err();
    let CatalogError::Duplicate(d) = &err else {
        panic!("{err:?}")
    };
    assert_eq!(
        d.duplicates[0].repeats,
        crate::duplicates::Repeats::InBatch {
            file: "N-LC-1.txt".into()
        }
    );
    assert_eq!(snapshot(root), before);

    // Allowed on request; the writer still says which files repeat.
    let allow = IngestSettings {
        allow_duplicate: true,
        ..Default::default()
    };
    let mut w = CatalogWriter::open(root).unwrap();
    // The batch of the same name is no duplicate of itself: unchanged, and replacing it with
    // files it held already is no duplicate either.
    assert!(matches!(
        w.ingest(&original, &IngestSettings::default()).unwrap(),
        IngestOutcome::Unchanged(_)
    ));
    let mut changed = batch("orig", "v2");
    changed.files[2] = original.files[2].clone();
    assert!(w.duplicates(&changed).is_empty());
    let replace = IngestSettings {
        replace: true,
        ..Default::default()
    };
    assert!(matches!(
        w.ingest(&changed, &replace).unwrap(),
        IngestOutcome::Replaced { .. }
    ));
    assert!(matches!(
        w.ingest(&original, &replace).unwrap(),
        IngestOutcome::Replaced { .. }
    ));
    assert_eq!(w.duplicates(&copy).len(), 2);
    let elsewhere = w.trial_ids_elsewhere(&copy).unwrap();
    assert_eq!(elsewhere.len(), 3, "{elsewhere:?}");
    assert_eq!(elsewhere[0].trial_id, "N-LC-1");
    assert_eq!(elsewhere[0].batches, ["orig"]);
    assert!(matches!(
        w.ingest(&copy, &allow).unwrap(),
        IngestOutcome::Added(_)
    ));
    assert_eq!(w.manifest().batches.len(), 2);
}

#[test]
fn a_catalog_in_a_batch_folder_and_a_batch_in_a_catalog_are_refused_writing_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let batch_dir = dir.path().join("b1");
    std::fs::create_dir_all(batch_dir.join("plate")).unwrap();
    std::fs::write(batch_dir.join("batch.toml"), "batch = \"b1\"\n").unwrap();
    let mut b = batch("b1", "v1");
    b.source_dir = batch_dir.clone();
    let before = snapshot(dir.path());
    for cat in [
        batch_dir.clone(),
        batch_dir.join("cat"),
        batch_dir.join("plate/../plate/x/y"),
    ] {
        let err = ingest_batch(&cat, &b, &IngestSettings::default()).unwrap_err();
        assert!(
            matches!(&err, CatalogError::CatalogInsideBatch { catalog, .. } if *catalog == cat),
            "{err:?}"
        );
        assert!(CatalogWriter::open(&cat).is_err());
        assert_eq!(snapshot(dir.path()), before);
    }
    // `..` out of a batch folder is outside it.
    let beside = batch_dir.join("../cat");
    folders::check_catalog_outside_batches(&beside).unwrap();

    // A batch folder inside the catalog folder (which holds no catalog yet), and inside a
    // catalog that is one.
    let err = ingest_batch(dir.path(), &b, &IngestSettings::default()).unwrap_err();
    assert!(
        matches!(&err, CatalogError::BatchInsideCatalog { .. }),
        "{err:?}"
    );
    assert_eq!(snapshot(dir.path()), before);
    let cat = dir.path().join("cat");
    ingest_batch(&cat, &batch("b0", "v1"), &IngestSettings::default()).unwrap();
    let inside = cat.join("raw");
    std::fs::create_dir_all(&inside).unwrap();
    let err = check_batch_outside_catalogs(&inside, &dir.path().join("other")).unwrap_err();
    assert!(
        matches!(&err, CatalogError::BatchInsideCatalog { catalog, .. } if *catalog == cat.canonicalize().unwrap()),
        "{err:?}"
    );
}

/// `batch(name, "v1")` whose raw files are real files in `dir`, with `content` for each path
/// (the hashes are the files').
fn batch_in(dir: &Path, name: &str, content: &[(&str, &str)]) -> IngestedBatch {
    let mut b = batch(name, "v1");
    b.source_dir = dir.to_path_buf();
    b.files = content
        .iter()
        .map(|(path, text)| {
            let p = dir.join(path);
            fs::create_dir_all(p.parent().unwrap()).unwrap();
            fs::write(&p, text).unwrap();
            RawFile {
                path: (*path).into(),
                size_bytes: text.len() as u64,
                sha256: crate::batch::sha256_hex(text.as_bytes()),
            }
        })
        .collect();
    b
}

#[test]
fn a_batch_that_differs_only_in_line_endings_is_said_to_and_writes_nothing() {
    let tmp = tempfile::tempdir().unwrap();
    let root = tmp.path().join("cat");
    let lf = [
        ("batch.toml", "batch = \"b1\"\n"),
        ("N-LC-1.txt", "# a\nt,x\n0,1\n"),
        ("plate/p.csv", "s,p\n0,0\n"),
    ];
    let crlf: Vec<(&str, String)> = lf
        .iter()
        .map(|(p, t)| (*p, t.replace('\n', "\r\n")))
        .collect();
    let crlf: Vec<(&str, &str)> = crlf.iter().map(|(p, t)| (*p, t.as_str())).collect();
    let committed = batch_in(&tmp.path().join("lf"), "b1", &lf);
    assert_eq!(batch_status(&committed, None), BatchStatus::New);
    ingest_batch(&root, &committed, &IngestSettings::default()).unwrap();
    let entry = read_manifest(&root).unwrap().batch("b1").unwrap().clone();
    assert_eq!(
        batch_status(&committed, Some(&entry)),
        BatchStatus::Unchanged { files: 3 }
    );
    let before = snapshot(&root);

    // Every file in CRLF: the same data.
    let windows = batch_in(&tmp.path().join("crlf"), "b1", &crlf);
    let status = batch_status(&windows, Some(&entry));
    let BatchStatus::LineEndingsOnly(files) = &status else {
        panic!("expected LineEndingsOnly, got {status:?}");
    };
    assert_eq!(files.len(), 3);
    assert!(
        files
            .iter()
            .all(|f| f.batch == LineEndings::Crlf && f.catalog == LineEndings::Lf)
    );
    assert_eq!(
        status.to_string(),
        "is already in the catalog; its files differ only in line endings (CRLF here, LF in the catalog: batch.toml, N-LC-1.txt, plate/p.csv)"
    );
    let out = ingest_batch(&root, &windows, &IngestSettings::default()).unwrap();
    assert!(
        matches!(out, IngestOutcome::LineEndingsOnly { .. }),
        "{out:?}"
    );
    assert_eq!(
        snapshot(&root),
        before,
        "line endings alone wrote to the catalog"
    );

    // One file in CRLF, the others LF: only that one is named.
    let mut mixed = lf;
    mixed[1] = crlf[1];
    let one = batch_in(&tmp.path().join("one"), "b1", &mixed);
    assert_eq!(
        batch_status(&one, Some(&entry)),
        BatchStatus::LineEndingsOnly(vec![LineEndingChange {
            path: "N-LC-1.txt".into(),
            batch: LineEndings::Crlf,
            catalog: LineEndings::Lf,
        }])
    );

    // CRLF and a changed value: a conflict, refused, naming the file.
    let mut edited = crlf.clone();
    edited[1] = ("N-LC-1.txt", "# a\r\nt,x\r\n0,2\r\n");
    let changed = batch_in(&tmp.path().join("edited"), "b1", &edited);
    let status = batch_status(&changed, Some(&entry));
    let BatchStatus::Conflicting {
        changes,
        line_endings,
    } = &status
    else {
        panic!("expected Conflicting, got {status:?}");
    };
    assert_eq!(changes, &[FileChange::Changed("N-LC-1.txt".into())]);
    assert_eq!(line_endings.len(), 2);
    let err = ingest_batch(&root, &changed, &IngestSettings::default()).unwrap_err();
    assert!(matches!(err, CatalogError::BatchChanged { .. }), "{err:?}");
    assert_eq!(
        err.to_string(),
        "batch \"b1\" is already in the catalog with different content (N-LC-1.txt changed; besides, 2 files differ only in line endings (CRLF here, LF in the catalog: batch.toml, plate/p.csv))"
    );
    assert_eq!(snapshot(&root), before);

    // A batch folder whose file is gone (or changed) since it was read: not claimed as line
    // endings.
    fs::remove_file(tmp.path().join("crlf/plate/p.csv")).unwrap();
    assert!(matches!(
        batch_status(&windows, Some(&entry)),
        BatchStatus::Conflicting { .. }
    ));

    // --replace records the CRLF copy; then the LF copy is the line-endings case the other
    // way round.
    let windows = batch_in(&tmp.path().join("crlf"), "b1", &crlf);
    let replace = IngestSettings {
        replace: true,
        ..Default::default()
    };
    let out = ingest_batch(&root, &windows, &replace).unwrap();
    assert!(matches!(out, IngestOutcome::Replaced { .. }), "{out:?}");
    let entry = read_manifest(&root).unwrap().batch("b1").unwrap().clone();
    let status = batch_status(&committed, Some(&entry));
    assert!(
        status
            .to_string()
            .contains("(LF here, CRLF in the catalog: batch.toml, N-LC-1.txt, plate/p.csv)"),
        "{status}"
    );
}

/// The samples table's row groups: every row once, in order, each group full but the last,
/// across run boundaries and past an empty run; the groups' frames stacked are the whole
/// table's frame.
#[test]
fn samples_row_groups_cover_every_row_once_in_order() {
    let mut empty = run("E-0", 0.0);
    for v in [
        &mut empty.time_s,
        &mut empty.carriage_x_m,
        &mut empty.sinkage_m,
        &mut empty.wheel_angle_rad,
        &mut empty.torque_nm,
        &mut empty.drawbar_n,
        &mut empty.carriage_speed_m_s,
        &mut empty.wheel_speed_rad_s,
        &mut empty.slip,
    ] {
        v.clear();
    }
    empty.spike.clear();
    let runs = vec![run("A-1", 0.0), empty, run("B-2", 5.0), run("C-3", 9.0)];
    for rows in [1, 2, 4, 9, 100] {
        let groups = super::tables::samples_groups(&runs, rows);
        let sizes: Vec<usize> = groups
            .iter()
            .map(|g| g.iter().map(|(_, r)| r.len()).sum())
            .collect();
        assert_eq!(sizes.iter().sum::<usize>(), 9, "rows {rows}");
        assert!(
            sizes[..sizes.len() - 1].iter().all(|&n| n == rows),
            "{sizes:?}"
        );
        let order: Vec<(usize, usize)> = groups
            .iter()
            .flatten()
            .flat_map(|(i, r)| r.clone().map(move |k| (*i, k)))
            .collect();
        let want: Vec<(usize, usize)> = [0, 2, 3]
            .iter()
            .flat_map(|&i| (0..3).map(move |k| (i, k)))
            .collect();
        assert_eq!(order, want, "rows {rows}");
        let mut stacked = super::tables::samples_rows(&runs, &groups[0]).unwrap();
        for g in &groups[1..] {
            stacked
                .vstack_mut(&super::tables::samples_rows(&runs, g).unwrap())
                .unwrap();
        }
        let whole = super::tables::samples_frame(&runs).unwrap();
        assert!(stacked.equals_missing(&whole), "rows {rows}");
    }
}

/// The samples part's trial ids, handed to polars-parquet as a ready dictionary, and its spike
/// flags, packed into bits here, are written byte for byte as polars-parquet writes polars' own
/// columns of them (it builds that dictionary itself): on a real batch's runs (spikes removed
/// among them) and on ids that are empty, non-ASCII or longer than the 12 bytes a string view
/// holds inline, in row groups that cut runs and hold several.
#[test]
fn trial_ids_and_spikes_built_here_are_written_as_polars_writes_its_own_columns() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../datasets/2011-05-natural");
    let mut runs = crate::read_batch(&dir).unwrap().samples;
    runs.truncate(5);
    assert!(
        runs.iter().any(|r| r.spike.iter().any(|&s| s)),
        "no spike to write"
    );
    for id in ["", "Ü-wheel-1", "a-trial-id-longer-than-twelve-bytes", "x"] {
        runs.push(run(id, 100.0));
    }
    // Runs of one row each, most rows distinct: polars-parquet may write such ids plain.
    for k in 0..600 {
        let mut one = run(&format!("one-row-{k}"), 200.0 + k as f64);
        for v in [
            &mut one.time_s,
            &mut one.carriage_x_m,
            &mut one.sinkage_m,
            &mut one.wheel_angle_rad,
            &mut one.torque_nm,
            &mut one.drawbar_n,
            &mut one.carriage_speed_m_s,
            &mut one.wheel_speed_rad_s,
            &mut one.slip,
        ] {
            v.truncate(1);
        }
        one.spike.truncate(1);
        runs.push(one);
    }
    let tmp = tempfile::tempdir().unwrap();
    let schema = super::tables::samples_rows(&runs, &[])
        .unwrap()
        .schema()
        .clone();
    for rows in [5, 200, 1000, ROW_GROUP_ROWS] {
        let groups = super::tables::samples_groups(&runs, rows);
        assert!(groups.iter().any(|g| g.len() > 1), "rows {rows}");
        let write =
            |name: &str, column: &(dyn Fn(usize, usize) -> PolarsResult<ArrayRef> + Sync)| {
                let path = tmp.path().join(format!("{name}-{rows}.parquet"));
                let (file, rest, _, n) =
                    write_parquet(&path, &schema, groups.len(), column).unwrap();
                rest.sync(&file).unwrap();
                (std::fs::read(&path).unwrap(), n)
            };
        let (ours, n) = write("dictionary", &|g, c| {
            samples_part_column(&runs, &groups[g], c)
        });
        let (polars, m) = write("strings", &|g, c| {
            let column = super::tables::samples_column(&runs, &groups[g], c);
            Ok(column
                .as_materialized_series()
                .to_arrow(0, CompatLevel::newest()))
        });
        assert_eq!(n, m);
        assert_eq!(
            n as usize,
            runs.iter().map(|r| r.time_s.len()).sum::<usize>()
        );
        assert!(ours == polars, "rows {rows}: the parts differ");
    }
}

/// A table other than the samples is cut into row groups as polars' `chunk_df_for_writing`
/// cuts it (the independent value), every row once: one group below the row-group size,
/// near-equal groups above it.
#[test]
fn small_tables_are_cut_into_row_groups_as_polars_cuts_them() {
    for rows in [
        0,
        1,
        5,
        ROW_GROUP_ROWS - 1,
        ROW_GROUP_ROWS,
        ROW_GROUP_ROWS + 1,
        20_000,
        40_000,
    ] {
        let test = PlateTest {
            file: "plate/p.csv".into(),
            soil_state: SoilState::Natural,
            plate_width_m: 0.03,
            sinkage_m: (0..rows).map(|k| k as f64 * 1e-6).collect(),
            pressure_pa: (0..rows).map(|k| k as f64).collect(),
        };
        let mut df = super::tables::plate_frame(std::slice::from_ref(&test)).unwrap();
        let ours: Vec<usize> = super::table_groups(&mut df.clone())
            .unwrap()
            .iter()
            .map(|g| g[0].len())
            .filter(|&n| n > 0)
            .collect();
        let polars: Vec<usize> = polars_core::frame::chunk_df_for_writing(&mut df, ROW_GROUP_ROWS)
            .unwrap()
            .iter_chunks(CompatLevel::newest(), false)
            .map(|g| g.len())
            .filter(|&n| n > 0)
            .collect();
        assert_eq!(ours, polars, "rows {rows}");
        assert_eq!(ours.iter().sum::<usize>(), rows);
        let groups = super::table_groups(&mut df.clone()).unwrap();
        let pressure: Vec<f64> = groups
            .iter()
            .flat_map(|g| {
                let a = g[4]
                    .as_any()
                    .downcast_ref::<polars_arrow::array::PrimitiveArray<f64>>();
                a.map(|a| a.values().as_slice().to_vec()).unwrap()
            })
            .collect();
        assert_eq!(pressure, test.pressure_pa, "rows {rows}");
    }
}
