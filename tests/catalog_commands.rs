//! End-to-end tests of the catalog commands a lab uses every day and of the refusals a new user
//! runs into: `ingest --check`, `ingest --verbose`, `batches`, `remove`, awkward batch names,
//! catalog paths that are files, loads above the rig's rating, output files that cannot be
//! written.

#![allow(clippy::unwrap_used)] // a test crate: helpers outside #[test] fns unwrap too

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};

use crate::common::*;

/// The names the manifest lists.
fn batch_names(catalog: &Path) -> Vec<String> {
    let m: serde_json::Value =
        serde_json::from_slice(&std::fs::read(catalog.join("manifest.json")).unwrap()).unwrap();
    m["batches"]
        .as_array()
        .unwrap()
        .iter()
        .map(|b| b["name"].as_str().unwrap().to_string())
        .collect()
}

/// The loose example batch under another name.
fn renamed_loose(dir: &Path, name: &str) -> PathBuf {
    let b = dir.join(format!("batch-{}", name.len()));
    copy_dir(&loose(), &b);
    let toml = std::fs::read_to_string(b.join("batch.toml")).unwrap();
    let toml = toml.replacen(
        "batch = \"2011-06-loose\"",
        &format!("batch = \"{name}\""),
        1,
    );
    std::fs::write(b.join("batch.toml"), toml).unwrap();
    b
}

#[test]
fn check_validates_whole_prints_the_quality_table_and_writes_nothing() {
    let tmp = tempfile::tempdir().unwrap();
    let cat = tmp.path().join("cat");
    let before = snapshot(&natural());
    let out = soilbin(&[&"ingest", &"--check", &natural()]);
    let stdout = ok(&out);
    assert_eq!(snapshot(&natural()), before);
    assert!(!cat.exists());
    let lines: Vec<&str> = stdout.lines().collect();
    assert!(
        lines[0].starts_with("batch \"2011-05-natural\" ("),
        "{stdout}"
    );
    let header: Vec<&str> = lines[1].split_whitespace().collect();
    assert_eq!(
        header,
        [
            "file",
            "trial_id",
            "wheel",
            "load_N",
            "runs",
            "samples",
            "dropped_rows",
            "spikes_removed",
            "steady_window_s",
            "slip_set",
            "slip"
        ]
    );
    // One line per run file (48 logs), each cross-checked against the library's reading.
    let batch_rows: Vec<Vec<&str>> = lines[2..]
        .iter()
        .take_while(|l| l.starts_with("  "))
        .map(|l| l.split_whitespace().collect())
        .collect();
    assert_eq!(batch_rows.len(), 48, "{stdout}");
    let b = soilbin_ingest::read_batch(&natural()).unwrap();
    for t in &b.trials {
        let row = batch_rows.iter().find(|r| r[0] == t.file).unwrap();
        assert_eq!(row[1], t.trial_id);
        assert_eq!(row[2], t.wheel);
        assert_eq!(row[3].parse::<f64>().unwrap(), t.load_n, "{}", t.file);
        assert_eq!(row[4], "1");
        assert_eq!(row[5], t.samples.to_string());
        assert_eq!(row[6], t.dropped_rows.to_string());
        assert_eq!(row[7], t.spikes_removed.to_string());
        assert_eq!(
            row[8],
            format!(
                "{:.2}-{:.2}",
                t.steady_start_s.unwrap(),
                t.steady_end_s.unwrap()
            )
        );
        assert_eq!(row[9], format!("{:.3}", t.slip_set.unwrap()));
        assert_eq!(row[10], format!("{:.3}", t.slip.unwrap()));
    }
    assert!(
        stdout.trim_end().ends_with(
            "batch \"2011-05-natural\" is valid: 48 runs, 2 plate tests, 4 shear tests; nothing written"
        ),
        "{stdout}"
    );
    // An invalid batch: refused, exit status 1, still nothing written.
    let bad = tmp.path().join("bad");
    copy_dir(&natural(), &bad);
    std::fs::write(bad.join("run-0004.csv"), "time_s,oops\n1,2\n").unwrap();
    let out = soilbin(&[&"ingest", &"--check", &bad]);
    assert!(!out.status.success());
    assert!(
        text(&out.stderr).contains("run-0004.csv:1:"),
        "{}",
        text(&out.stderr)
    );
    // --check with --catalog still writes nothing, not even a catalog that is not there.
    let out = soilbin(&[&"ingest", &"--check", &natural(), &"--catalog", &cat]);
    assert!(
        ok(&out).contains(&format!(
            "catalog {}: batch \"2011-05-natural\" is new: not in the catalog; ingest adds it",
            cat.display()
        )),
        "{}",
        text(&out.stdout)
    );
    assert!(!cat.exists());
}

#[test]
fn verbose_prints_the_same_table_after_a_real_ingest() {
    let tmp = tempfile::tempdir().unwrap();
    let cat = tmp.path().join("cat");
    let check = ok(&soilbin(&[&"ingest", &"--check", &loose()]));
    let verbose = ok(&soilbin(&[
        &"ingest",
        &"--verbose",
        &loose(),
        &"--catalog",
        &cat,
    ]));
    let table = |s: &str| -> Vec<String> {
        s.lines()
            .filter(|l| l.starts_with("  ") || l.starts_with("batch "))
            .map(String::from)
            .collect()
    };
    assert_eq!(table(&check), table(&verbose));
    assert!(verbose.contains("ingested 2011-06-loose"), "{verbose}");
    assert_eq!(batch_names(&cat), ["2011-06-loose"]);
    // Without --verbose, no table.
    let quiet = ok(&soilbin(&[&"ingest", &natural(), &"--catalog", &cat]));
    assert!(!quiet.contains("steady_window_s"), "{quiet}");
}

#[test]
fn batches_lists_runs_states_wheels_time_and_version() {
    let tmp = tempfile::tempdir().unwrap();
    let cat = tmp.path().join("cat");
    ok(&soilbin(&[
        &"ingest",
        &natural(),
        &loose(),
        &"--catalog",
        &cat,
    ]));
    let out = ok(&soilbin(&[&"batches", &"--catalog", &cat]));
    let lines: Vec<Vec<&str>> = out
        .lines()
        .map(|l| l.split_whitespace().collect())
        .collect();
    assert_eq!(
        lines[0],
        [
            "batch",
            "runs",
            "soil_states",
            "wheels",
            "ingested_at",
            "soilbin"
        ]
    );
    assert_eq!(lines.len(), 3, "{out}");
    let m: serde_json::Value =
        serde_json::from_slice(&std::fs::read(cat.join("manifest.json")).unwrap()).unwrap();
    for (line, entry) in lines[1..].iter().zip(m["batches"].as_array().unwrap()) {
        assert_eq!(line[0], entry["name"].as_str().unwrap());
        assert_eq!(line[1], entry["counts"]["runs"].to_string());
        assert_eq!(line[4], entry["ingested_at"].as_str().unwrap());
        assert_eq!(line[5], entry["soilbin_version"].as_str().unwrap());
    }
    assert_eq!(
        lines[1][..4],
        ["2011-05-natural", "48", "natural", "LC,LD,SC,SD"]
    );
    assert_eq!(lines[2][0], "2011-06-loose");
    assert_eq!(lines[2][2], "loose");
    // Not a catalog: refused.
    let out = soilbin(&[&"batches", &"--catalog", &tmp.path()]);
    assert!(!out.status.success());
    assert!(text(&out.stderr).contains("is not a soilbin catalog"));
}

#[test]
fn remove_takes_batches_out_through_the_commit() {
    let tmp = tempfile::tempdir().unwrap();
    let cat = tmp.path().join("cat");
    ok(&soilbin(&[
        &"ingest",
        &natural(),
        &loose(),
        &"--catalog",
        &cat,
    ]));
    // An unknown name: refused, nothing changed.
    let before = snapshot(&cat);
    let out = soilbin(&[&"remove", &"--catalog", &cat, &"2011-06-loose", &"nope"]);
    assert!(!out.status.success());
    assert_eq!(
        text(&out.stderr),
        format!(
            "error: catalog {}: no batch \"nope\" in the catalog (it holds: 2011-05-natural, 2011-06-loose)\n",
            cat.display()
        )
    );
    assert_eq!(snapshot(&cat), before);

    let out = ok(&soilbin(&[&"remove", &"--catalog", &cat, &"2011-06-loose"]));
    assert_eq!(
        out,
        "removed 2011-06-loose: 12 runs, 2 plate tests, 4 shear tests\n"
    );
    assert_eq!(batch_names(&cat), ["2011-05-natural"]);
    let files: Vec<String> = snapshot(&cat).into_keys().collect();
    assert!(
        files.iter().all(|f| !f.contains("2011-06-loose")),
        "{files:?}"
    );
    let csv = ok(&soilbin(&[&"trials", &"--catalog", &cat]));
    assert_eq!(csv.lines().count(), 1 + 48);

    // Killed right after the manifest commit: the manifest no longer lists the batch, its
    // files are still there (deleted only after), readers see the new state, and the next
    // writer removes the leftovers.
    let out = Command::new(BIN)
        .args(["remove", "--catalog"])
        .arg(&cat)
        .arg("2011-05-natural")
        .env("SOILBIN_CATALOG_CRASH_AT", "manifest")
        .stderr(Stdio::null())
        .output()
        .unwrap();
    assert!(!out.status.success(), "the crash hook did not fire");
    assert!(batch_names(&cat).is_empty());
    let parts = |c: &Path| {
        snapshot(c)
            .into_keys()
            .filter(|k| k.ends_with(".parquet"))
            .count()
    };
    assert_eq!(parts(&cat), 4, "the parts go only after the manifest");
    let csv = ok(&soilbin(&[&"trials", &"--catalog", &cat]));
    assert_eq!(csv.lines().count(), 1);
    ok(&soilbin(&[&"ingest", &loose(), &"--catalog", &cat]));
    assert_eq!(parts(&cat), 4);
    assert_eq!(batch_names(&cat), ["2011-06-loose"]);
    // A folder that is no catalog is not made one.
    let none = tmp.path().join("none");
    let out = soilbin(&[&"remove", &"--catalog", &none, &"x"]);
    assert!(!out.status.success());
    assert!(!none.exists());
}

#[test]
fn awkward_batch_names_never_brick_the_catalog() {
    let tmp = tempfile::tempdir().unwrap();
    let cat = tmp.path().join("cat");
    let mut names = vec!["2011-05-natural".to_string()];
    ok(&soilbin(&[&"ingest", &natural(), &"--catalog", &cat]));
    for name in ["run..2", "..", "../evil", "50% sand", "月"] {
        let b = renamed_loose(tmp.path(), name);
        // The same logs under each name: duplicates, accepted on purpose.
        ok(&soilbin(&[
            &"ingest",
            &b,
            &"--catalog",
            &cat,
            &"--allow-duplicate",
        ]));
        names.push(name.to_string());
        // Every later command still works on the catalog.
        let csv = ok(&soilbin(&[
            &"trials",
            &"--catalog",
            &cat,
            &"--batch",
            &name,
        ]));
        assert_eq!(csv.lines().count(), 1 + 12, "{name}");
        ok(&soilbin(&[&"batches", &"--catalog", &cat]));
    }
    names.sort();
    assert_eq!(batch_names(&cat), names);
    let all = ok(&soilbin(&[&"trials", &"--catalog", &cat]));
    assert_eq!(all.lines().count(), 1 + 48 + 5 * 12);
    // Nothing was written beside the catalog (only the batch copies are there).
    let beside: Vec<String> = std::fs::read_dir(tmp.path())
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| !n.starts_with("batch-"))
        .collect();
    assert_eq!(beside, ["cat"]);
    ok(&soilbin(&[
        &"remove",
        &"--catalog",
        &cat,
        &"run..2",
        &"../evil",
    ]));
    assert_eq!(batch_names(&cat).len(), 4);
}

#[test]
fn a_catalog_path_that_is_a_file_is_named_as_one() {
    let tmp = tempfile::tempdir().unwrap();
    let file = tmp.path().join("cat");
    std::fs::write(&file, "x").unwrap();
    let want = format!(
        "{} is a file, not a folder: expected a catalog folder",
        file.display()
    );
    let n = natural();
    let cases: [Vec<&dyn AsRef<std::ffi::OsStr>>; 4] = [
        vec![&"ingest", &n, &"--catalog", &file],
        vec![&"trials", &"--catalog", &file],
        vec![&"batches", &"--catalog", &file],
        vec![&"remove", &"--catalog", &file, &"x"],
    ];
    for args in cases {
        let out = soilbin(&args);
        assert!(!out.status.success());
        let err = text(&out.stderr);
        assert!(err.contains(&want), "{err}");
        assert!(!err.contains("os error"), "{err}");
    }
    assert_eq!(std::fs::read(&file).unwrap(), b"x");
}

#[test]
fn a_load_above_100_n_is_ingested_with_a_warning_naming_the_trial() {
    let tmp = tempfile::tempdir().unwrap();
    let b = tmp.path().join("heavy");
    copy_dir(&natural(), &b);
    let toml = std::fs::read_to_string(b.join("batch.toml")).unwrap();
    let toml = toml.replacen(
        "id = \"N-SC-030-60-15-r1\"\nwheel = \"SC\"\nsoil_state = \"natural\"\nload_N = 30.0",
        "id = \"N-SC-030-60-15-r1\"\nwheel = \"SC\"\nsoil_state = \"natural\"\nload_N = 130.0",
        1,
    );
    assert!(toml.contains("load_N = 130.0"));
    std::fs::write(b.join("batch.toml"), toml).unwrap();
    let cat = tmp.path().join("cat");
    let out = soilbin(&[&"ingest", &b, &"--catalog", &cat]);
    let stdout = ok(&out);
    let stderr = text(&out.stderr);
    assert!(
        stderr.contains(&format!(
            "warning: batch {}: run-0004.csv: trial \"N-SC-030-60-15-r1\": load_N = 130 is above the rig's rated 100 N",
            b.display()
        )),
        "{stdout}"
    );
    assert!(
        stdout.contains("ingested 2011-05-natural: 48 runs"),
        "{stdout}"
    );
}

#[test]
fn trials_out_into_a_missing_folder_names_the_file_asked_for() {
    let tmp = tempfile::tempdir().unwrap();
    let cat = tmp.path().join("cat");
    ok(&soilbin(&[&"ingest", &loose(), &"--catalog", &cat]));
    let out_path = tmp.path().join("no-such-folder/trials.csv");
    let out = soilbin(&[&"trials", &"--catalog", &cat, &"--out", &out_path]);
    assert!(!out.status.success());
    assert_eq!(
        text(&out.stderr),
        format!(
            "error: cannot write {}: No such file or directory (os error 2)\n",
            out_path.display()
        )
    );
    // Into a folder: written whole, no temporary file left beside it.
    let good = tmp.path().join("t.json");
    ok(&soilbin(&[&"trials", &"--catalog", &cat, &"--out", &good]));
    let rows: serde_json::Value = serde_json::from_slice(&std::fs::read(&good).unwrap()).unwrap();
    assert_eq!(rows.as_array().unwrap().len(), 12);
    let names: Vec<String> = std::fs::read_dir(tmp.path())
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    assert!(names.iter().all(|n| !n.contains(".tmp")), "{names:?}");
}
