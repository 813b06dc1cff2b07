//! End-to-end tests of `soilbin ingest`: the binary against real batches and a catalog folder.

#![allow(clippy::unwrap_used)] // a test crate: helpers outside #[test] fns unwrap too

use std::path::Path;
use std::process::{Command, Stdio};
use std::time::Duration;

use crate::common::*;

/// Changes one digit of a data row of `file`: still a valid log, different content.
fn touch_a_value(file: &Path) {
    let s = std::fs::read_to_string(file).unwrap();
    let mut lines: Vec<String> = s.lines().map(String::from).collect();
    let i = lines.len() / 2;
    let last = lines[i].pop().unwrap();
    assert!(last.is_ascii_digit(), "{}", lines[i]);
    lines[i].push(if last == '1' { '2' } else { '1' });
    std::fs::write(file, lines.join("\n") + "\n").unwrap();
}

fn manifest(catalog: &Path) -> serde_json::Value {
    serde_json::from_slice(&std::fs::read(catalog.join("manifest.json")).unwrap()).unwrap()
}

fn batch_names(catalog: &Path) -> Vec<String> {
    manifest(catalog)["batches"]
        .as_array()
        .unwrap()
        .iter()
        .map(|b| b["name"].as_str().unwrap().to_string())
        .collect()
}

/// Rows of `soilbin trials` (CSV on stdout), header excluded.
fn trial_rows(catalog: &Path) -> Vec<String> {
    let out = soilbin(&[&"trials", &"--catalog", &catalog]);
    let s = ok(&out);
    let mut lines = s.lines();
    assert!(lines.next().unwrap().starts_with("trial_id,batch,"));
    lines.map(String::from).collect()
}

fn sha256_hex(bytes: &[u8]) -> String {
    use sha2::Digest;
    sha2::Sha256::digest(bytes)
        .iter()
        .map(|b| format!("{b:02x}"))
        .collect()
}

#[test]
fn ingests_both_example_batches_with_provenance_and_counts() {
    let dir = tempfile::tempdir().unwrap();
    let cat = dir.path().join("catalog");
    let out = soilbin(&[&"ingest", &natural(), &loose(), &"--catalog", &cat]);
    let stdout = ok(&out);
    assert!(
        stdout.contains("ingested 2011-05-natural: 48 runs,"),
        "{stdout}"
    );
    assert!(
        stdout.contains("ingested 2011-06-loose: 12 runs,"),
        "{stdout}"
    );
    for word in ["samples", "dropped rows", "spikes removed"] {
        assert_eq!(stdout.matches(word).count(), 2, "{word}: {stdout}");
    }

    let m = manifest(&cat);
    assert_eq!(m["catalog_version"], 1);
    let b = &m["batches"][1];
    assert_eq!(b["name"], "2011-06-loose");
    assert_eq!(b["soil"], "JLU-2a");
    assert_eq!(b["soilbin_version"], env!("CARGO_PKG_VERSION"));
    assert_eq!(b["counts"]["runs"], 12);
    assert_eq!(b["counts"]["plate_tests"], 2);
    let files = b["files"].as_array().unwrap();
    // batch.toml, 12 logs, 2 plate and 4 shear tests... every file is hashed as delivered.
    assert!(files.len() >= 15, "{files:?}");
    for f in files {
        let path = loose().join(f["path"].as_str().unwrap());
        let bytes = std::fs::read(&path).unwrap();
        assert_eq!(f["size_bytes"], bytes.len() as u64, "{}", path.display());
        assert_eq!(f["sha256"], sha256_hex(&bytes), "{}", path.display());
    }
    let at = b["ingested_at"].as_str().unwrap();
    assert!(at.starts_with("20") && at.ends_with('Z'), "{at}");
    // Hive layout on disk, every listed file present with its size.
    for table in ["trials", "samples", "plate", "shear"] {
        let part = &b["tables"][table];
        let path = part["path"].as_str().unwrap();
        assert!(
            path.starts_with(&format!("{table}/batch=2011-06-loose/part-")),
            "{path}"
        );
        let meta = std::fs::metadata(cat.join(path)).unwrap();
        assert_eq!(part["size_bytes"], meta.len());
    }
    assert!(!cat.join(".staging").exists());
    assert_eq!(trial_rows(&cat).len(), 60);
}

#[test]
fn identical_reingest_is_a_no_op_that_says_so_and_changes_no_byte() {
    let dir = tempfile::tempdir().unwrap();
    let cat = dir.path().join("catalog");
    ok(&soilbin(&[&"ingest", &loose(), &"--catalog", &cat]));
    let before = snapshot(&cat);
    let loose_dir = loose();
    for extra in [None, Some("--replace")] {
        let mut args: Vec<&dyn AsRef<std::ffi::OsStr>> =
            vec![&"ingest", &loose_dir, &"--catalog", &cat];
        if let Some(flag) = &extra {
            args.push(flag);
        }
        let stdout = ok(&soilbin(&args));
        assert!(
            stdout
                .contains("unchanged 2011-06-loose: already in the catalog with identical content"),
            "{stdout}"
        );
        assert_eq!(
            snapshot(&cat),
            before,
            "catalog changed by a no-op ({extra:?})"
        );
    }
}

#[test]
fn changed_content_is_refused_naming_the_files_and_replaced_with_replace() {
    let dir = tempfile::tempdir().unwrap();
    let cat = dir.path().join("catalog");
    let batch = dir.path().join("loose");
    copy_dir(&loose(), &batch);
    ok(&soilbin(&[
        &"ingest",
        &batch,
        &natural(),
        &"--catalog",
        &cat,
    ]));
    let before = snapshot(&cat);
    let rows_before = trial_rows(&cat);

    touch_a_value(&batch.join("run-0004.csv"));
    let out = soilbin(&[&"ingest", &batch, &"--catalog", &cat]);
    assert!(!out.status.success());
    let stderr = text(&out.stderr);
    assert!(stderr.contains("\"2011-06-loose\""), "{stderr}");
    assert!(stderr.contains("run-0004.csv changed"), "{stderr}");
    assert!(stderr.contains("--replace"), "{stderr}");
    assert!(
        !stderr.contains("panicked") && !stderr.contains("RUST_BACKTRACE"),
        "{stderr}"
    );
    assert_eq!(
        snapshot(&cat),
        before,
        "a refused batch changed the catalog"
    );

    let out = soilbin(&[&"ingest", &batch, &"--catalog", &cat, &"--replace"]);
    let stdout = ok(&out);
    assert!(
        stdout.contains("replaced 2011-06-loose (run-0004.csv changed): 12 runs"),
        "{stdout}"
    );
    let after = snapshot(&cat);
    // The other batch is untouched byte for byte; the replaced one has new part files only.
    for (k, v) in &before {
        if k.contains("batch=2011-05-natural") {
            assert_eq!(after.get(k), Some(v), "{k}");
        }
        if k.contains("batch=2011-06-loose/part-") {
            assert!(!after.contains_key(k), "old part {k} left behind");
        }
    }
    let rows_after = trial_rows(&cat);
    assert_eq!(rows_after.len(), rows_before.len());
    let m = manifest(&cat);
    let f = m["batches"][1]["files"]
        .as_array()
        .unwrap()
        .iter()
        .find(|f| f["path"] == "run-0004.csv")
        .unwrap()
        .clone();
    assert_eq!(
        f["sha256"],
        sha256_hex(&std::fs::read(batch.join("run-0004.csv")).unwrap())
    );
}

#[test]
fn an_invalid_batch_is_refused_whole_and_the_catalog_is_unchanged() {
    let dir = tempfile::tempdir().unwrap();
    let cat = dir.path().join("catalog");
    ok(&soilbin(&[&"ingest", &natural(), &"--catalog", &cat]));
    let before = snapshot(&cat);

    let bad = dir.path().join("bad");
    copy_dir(&loose(), &bad);
    // A truncated last row in one log: the batch goes in whole or not at all.
    let log = bad.join("run-0006.csv");
    let s = std::fs::read_to_string(&log).unwrap();
    let cut = s.trim_end().rfind(',').unwrap();
    std::fs::write(&log, &s[..cut]).unwrap();
    let out = soilbin(&[&"ingest", &bad, &"--catalog", &cat]);
    assert!(!out.status.success());
    let stderr = text(&out.stderr);
    assert!(stderr.contains("run-0006.csv"), "{stderr}");
    assert!(stderr.contains("refused"), "{stderr}");
    assert!(!stderr.contains("panicked"), "{stderr}");
    assert_eq!(snapshot(&cat), before);

    // A listed file that is missing; a fresh catalog is not even created.
    let bad2 = dir.path().join("bad2");
    copy_dir(&loose(), &bad2);
    std::fs::remove_file(bad2.join("shear/loose-s4000.csv")).unwrap();
    let fresh = dir.path().join("fresh");
    let out = soilbin(&[&"ingest", &bad2, &"--catalog", &fresh]);
    assert!(!out.status.success());
    assert!(
        text(&out.stderr).contains("loose-s4000.csv"),
        "{}",
        text(&out.stderr)
    );
    assert!(!fresh.exists(), "a refused batch created the catalog");
}

/// A batch name the catalog cannot use is refused while reading the batch, at its batch.toml
/// line and column, before the catalog folder (or its lock) is created.
#[test]
fn an_invalid_batch_name_is_refused_before_the_catalog_is_touched() {
    let dir = tempfile::tempdir().unwrap();
    let bad = dir.path().join("bad");
    copy_dir(&loose(), &bad);
    let toml_path = bad.join("batch.toml");
    let toml = std::fs::read_to_string(&toml_path).unwrap();
    let first = toml.lines().next().unwrap();
    assert!(first.starts_with("batch = \"2011-06-loose\""), "{first}");
    let toml = toml.replacen("\"2011-06-loose\"", r#""loose\tv2""#, 1);
    std::fs::write(&toml_path, toml).unwrap();
    let cat = dir.path().join("catalog");
    let out = soilbin(&[&"ingest", &bad, &"--catalog", &cat]);
    assert!(!out.status.success());
    let stderr = text(&out.stderr);
    assert!(
        stderr.contains(
            "batch.toml:1:9: batch = \"loose\\tv2\" is not a valid batch name: it holds a control character"
        ),
        "{stderr}"
    );
    assert!(!stderr.contains("panicked"), "{stderr}");
    assert!(!cat.exists(), "a refused batch name created the catalog");
}

#[test]
fn with_several_batches_a_bad_one_is_refused_and_the_good_ones_go_in() {
    let dir = tempfile::tempdir().unwrap();
    let cat = dir.path().join("catalog");
    let bad = dir.path().join("bad");
    copy_dir(&loose(), &bad);
    std::fs::write(bad.join("batch.toml"), "batch = \"x\"\n[[wheel]\n").unwrap();
    let out = soilbin(&[&"ingest", &bad, &natural(), &"--catalog", &cat]);
    assert!(!out.status.success());
    let stderr = text(&out.stderr);
    assert!(stderr.contains("batch.toml"), "{stderr}");
    assert!(stderr.contains("1 of 2 batches refused"), "{stderr}");
    assert!(text(&out.stdout).contains("ingested 2011-05-natural"));
    assert_eq!(batch_names(&cat), ["2011-05-natural"]);
}

/// Runs an ingest that aborts (as a crash or `kill -9` would) right after `step`.
fn crashed_ingest(step: &str, batch: &Path, cat: &Path, replace: bool) {
    let mut c = Command::new(BIN);
    c.args([
        "ingest".as_ref(),
        batch.as_os_str(),
        "--catalog".as_ref(),
        cat.as_os_str(),
    ]);
    if replace {
        c.arg("--replace");
    }
    let out = c
        .env("SOILBIN_CATALOG_CRASH_AT", step)
        .stderr(Stdio::null())
        .output()
        .unwrap();
    assert!(
        !out.status.success(),
        "the crash hook did not fire at {step}"
    );
}

#[test]
fn a_crash_at_any_commit_step_leaves_the_previous_catalog_readable() {
    for step in ["staged", "parts", "manifest"] {
        let dir = tempfile::tempdir().unwrap();
        let cat = dir.path().join("catalog");
        ok(&soilbin(&[&"ingest", &natural(), &"--catalog", &cat]));
        let before = snapshot(&cat);

        crashed_ingest(step, &loose(), &cat, false);
        assert!(
            cat.join(".staging").exists(),
            "{step}: the crash left no staging"
        );
        let committed = step == "manifest";
        let rows = trial_rows(&cat);
        assert_eq!(
            rows.len(),
            if committed { 60 } else { 48 },
            "after a crash at {step}"
        );
        if committed {
            assert_eq!(batch_names(&cat), ["2011-05-natural", "2011-06-loose"]);
        } else {
            assert_eq!(batch_names(&cat), ["2011-05-natural"]);
        }

        // The next writer removes the leftovers: back to the exact previous bytes.
        let stdout = ok(&soilbin(&[&"ingest", &natural(), &"--catalog", &cat]));
        assert!(stdout.contains("unchanged"), "{stdout}");
        if !committed {
            assert_eq!(snapshot(&cat), before, "leftovers of a crash at {step}");
        } else {
            assert!(!cat.join(".staging").exists());
        }
        // And the interrupted batch can then go in (or is already in).
        let stdout = ok(&soilbin(&[&"ingest", &loose(), &"--catalog", &cat]));
        let word = if committed { "unchanged" } else { "ingested" };
        assert!(stdout.starts_with(word), "{step}: {stdout}");
        assert_eq!(trial_rows(&cat).len(), 60);
    }
}

#[test]
fn a_crash_during_a_replace_keeps_either_the_old_or_the_new_batch() {
    for step in ["staged", "parts", "manifest"] {
        let dir = tempfile::tempdir().unwrap();
        let cat = dir.path().join("catalog");
        let batch = dir.path().join("loose");
        copy_dir(&loose(), &batch);
        ok(&soilbin(&[&"ingest", &batch, &"--catalog", &cat]));
        let old_hash = sha256_hex(&std::fs::read(batch.join("run-0002.csv")).unwrap());
        let before = snapshot(&cat);
        touch_a_value(&batch.join("run-0002.csv"));
        let new_hash = sha256_hex(&std::fs::read(batch.join("run-0002.csv")).unwrap());

        crashed_ingest(step, &batch, &cat, true);
        assert_eq!(trial_rows(&cat).len(), 12);
        let m = manifest(&cat);
        let listed = m["batches"][0]["files"]
            .as_array()
            .unwrap()
            .iter()
            .find(|f| f["path"] == "run-0002.csv")
            .unwrap()["sha256"]
            .clone();
        let want = if step == "manifest" {
            &new_hash
        } else {
            &old_hash
        };
        assert_eq!(listed, *want, "{step}");
        // Every part file the manifest lists is there.
        for table in ["trials", "samples", "plate", "shear"] {
            let p = m["batches"][0]["tables"][table]["path"].as_str().unwrap();
            assert!(cat.join(p).is_file(), "{step}: {p}");
        }
        // A reader-side no-op (same content as committed) cleans up.
        let out = ok(&soilbin(&[
            &"ingest",
            &batch,
            &"--catalog",
            &cat,
            &"--replace",
        ]));
        if step == "manifest" {
            assert!(out.contains("unchanged"), "{out}");
            let parts = snapshot(&cat)
                .keys()
                .filter(|k| k.ends_with(".parquet"))
                .count();
            assert_eq!(parts, 4, "old parts of the replaced batch left behind");
        } else {
            assert!(out.contains("replaced"), "{out}");
            assert_ne!(snapshot(&cat), before);
        }
    }
}

/// Part files under `catalog` that its manifest does not list (what an interrupted commit
/// leaves for the next writer to remove).
fn unlisted_parts(catalog: &Path) -> Vec<String> {
    let m = manifest(catalog);
    let listed: Vec<&str> = (m["batches"].as_array().unwrap().iter())
        .flat_map(|b| b["tables"].as_object().unwrap().values())
        .map(|p| p["path"].as_str().unwrap())
        .collect();
    snapshot(catalog)
        .into_keys()
        .filter(|k| k.ends_with(".parquet") && !k.starts_with(".staging"))
        .filter(|k| !listed.contains(&k.as_str()))
        .collect()
}

/// Runs `soilbin ingest <batch> --catalog <catalog> --replace`, watching the catalog: returns
/// the child once its commit has started (`.staging/` exists) or it has ended, and whether the
/// commit was seen to start.
fn replace_until_its_commit_starts(batch: &Path, catalog: &Path) -> (std::process::Child, bool) {
    let mut child = Command::new(BIN)
        .args([
            "ingest".as_ref(),
            batch.as_os_str(),
            "--catalog".as_ref(),
            catalog.as_os_str(),
            "--replace".as_ref(),
        ])
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    loop {
        if catalog.join(".staging").exists() {
            return (child, true);
        }
        if child.try_wait().unwrap().is_some() {
            return (child, false);
        }
        std::thread::sleep(Duration::from_micros(20));
    }
}

#[test]
fn killed_at_random_moments_the_catalog_stays_consistent() {
    // The crash-point tests above stop a commit exactly after a step; this one kills real
    // processes at moments inside the steps (a part half written into staging, some parts moved
    // into their partitions and others not, old parts half deleted). Each replace is killed a
    // random time after its commit starts, within the length of a commit measured first, and
    // the test counts the kills that left a commit unfinished (`.staging/` or parts the
    // manifest does not list, for the next writer to remove): at least one must have, or the
    // test showed nothing about a kill inside a commit.
    let dir = tempfile::tempdir().unwrap();
    let cat = dir.path().join("catalog");
    let a = dir.path().join("a");
    let b = dir.path().join("b");
    copy_dir(&loose(), &a);
    copy_dir(&loose(), &b);
    touch_a_value(&b.join("run-0008.csv"));
    let hash_a = sha256_hex(&std::fs::read(a.join("run-0008.csv")).unwrap());
    ok(&soilbin(&[&"ingest", &a, &"--catalog", &cat]));
    // The batch the catalog does not hold: replacing with it always commits.
    let other = |cat: &Path| {
        let m = manifest(cat);
        let files = m["batches"][0]["files"].as_array().unwrap();
        let f = files.iter().find(|f| f["path"] == "run-0008.csv").unwrap();
        if f["sha256"] == hash_a.as_str() {
            &b
        } else {
            &a
        }
    };
    // How long a commit keeps `.staging/`: from its first sight to the process's end.
    let (mut child, started) = replace_until_its_commit_starts(other(&cat), &cat);
    let t0 = std::time::Instant::now();
    assert!(child.wait().unwrap().success());
    assert!(started, "the commit of a replace was never seen");
    let commit_us = t0.elapsed().as_micros() as u64;

    let mut seed = 0x9e37_79b9_7f4a_7c15_u64;
    let mut unfinished = 0;
    for i in 0..12 {
        seed ^= seed << 13;
        seed ^= seed >> 7;
        seed ^= seed << 17;
        let (mut child, started) = replace_until_its_commit_starts(other(&cat), &cat);
        if started {
            std::thread::sleep(Duration::from_micros(seed % (commit_us + 1)));
        }
        let _ = child.kill();
        child.wait().unwrap();
        if cat.join(".staging").exists() || !unlisted_parts(&cat).is_empty() {
            unfinished += 1;
        }
        // Whatever the moment, the catalog reads whole: 12 runs, every listed file present.
        assert_eq!(trial_rows(&cat).len(), 12, "kill {i}");
        let m = manifest(&cat);
        assert_eq!(m["batches"].as_array().unwrap().len(), 1);
        for table in ["trials", "samples", "plate", "shear"] {
            let p = m["batches"][0]["tables"][table]["path"].as_str().unwrap();
            assert!(cat.join(p).is_file(), "kill {i}: {p}");
        }
    }
    assert!(
        unfinished > 0,
        "none of 12 kills landed inside a commit (a commit takes {commit_us} µs here)"
    );
    // The next writer finishes the clean-up whatever the last kill left.
    ok(&soilbin(&[&"ingest", &a, &"--catalog", &cat, &"--replace"]));
    let parts = snapshot(&cat)
        .keys()
        .filter(|k| k.ends_with(".parquet"))
        .count();
    assert_eq!(parts, 4);
    assert!(!cat.join(".staging").exists());
    assert!(unlisted_parts(&cat).is_empty());
}

#[test]
fn two_ingests_at_once_on_one_catalog_both_finish() {
    let dir = tempfile::tempdir().unwrap();
    let cat = dir.path().join("catalog");
    let spawn = |batch: &Path| {
        Command::new(BIN)
            .args([
                "ingest".as_ref(),
                batch.as_os_str(),
                "--catalog".as_ref(),
                cat.as_os_str(),
            ])
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap()
    };
    // Different batches at once: both committed.
    let (p1, p2) = (spawn(&natural()), spawn(&loose()));
    let (o1, o2) = (
        p1.wait_with_output().unwrap(),
        p2.wait_with_output().unwrap(),
    );
    assert!(ok(&o1).contains("ingested 2011-05-natural"));
    assert!(ok(&o2).contains("ingested 2011-06-loose"));
    assert_eq!(batch_names(&cat), ["2011-05-natural", "2011-06-loose"]);
    assert_eq!(trial_rows(&cat).len(), 60);

    // The same new batch twice at once: one commits, the other finds it there.
    let cat2 = dir.path().join("catalog2");
    let spawn2 = || {
        Command::new(BIN)
            .args([
                "ingest".as_ref(),
                loose().as_os_str(),
                "--catalog".as_ref(),
                cat2.as_os_str(),
            ])
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap()
    };
    let (p1, p2) = (spawn2(), spawn2());
    let outs = [
        ok(&p1.wait_with_output().unwrap()),
        ok(&p2.wait_with_output().unwrap()),
    ];
    let added = outs.iter().filter(|s| s.starts_with("ingested")).count();
    let same = outs.iter().filter(|s| s.starts_with("unchanged")).count();
    assert_eq!((added, same), (1, 1), "{outs:?}");
    let parts = snapshot(&cat2)
        .keys()
        .filter(|k| k.ends_with(".parquet"))
        .count();
    assert_eq!(parts, 4);
}

#[test]
fn readers_never_see_a_half_written_state_while_writers_replace() {
    let dir = tempfile::tempdir().unwrap();
    let cat = dir.path().join("catalog");
    let a = dir.path().join("a");
    let b = dir.path().join("b");
    copy_dir(&loose(), &a);
    copy_dir(&loose(), &b);
    touch_a_value(&b.join("run-0010.csv"));
    ok(&soilbin(&[&"ingest", &a, &natural(), &"--catalog", &cat]));
    let writers: Vec<_> = (0..4)
        .map(|i| {
            let src = if i % 2 == 0 { b.clone() } else { a.clone() };
            let cat = cat.clone();
            std::thread::spawn(move || {
                let out = Command::new(BIN)
                    .args([
                        "ingest".as_ref(),
                        src.as_os_str(),
                        "--catalog".as_ref(),
                        cat.as_os_str(),
                        "--replace".as_ref(),
                    ])
                    .output()
                    .unwrap();
                ok(&out);
            })
        })
        .collect();
    let mut reads = 0;
    while writers.iter().any(|w| !w.is_finished()) || reads < 5 {
        assert_eq!(trial_rows(&cat).len(), 60, "read {reads}");
        reads += 1;
    }
    for w in writers {
        w.join().unwrap();
    }
    let parts = snapshot(&cat)
        .keys()
        .filter(|k| k.ends_with(".parquet"))
        .count();
    assert_eq!(parts, 8);
}

/// A missing batch folder is refused as such (not as a missing batch.toml), a folder without
/// batch.toml saying so plainly, and the OS reason is said once: the CLI does not repeat a
/// cause that the library's message already quotes.
#[test]
fn a_missing_batch_folder_is_refused_saying_the_reason_once() {
    let tmp = tempfile::tempdir().unwrap();
    let missing = tmp.path().join("no-such-batch");
    let cat = tmp.path().join("cat");
    let out = soilbin(&[&"ingest", &missing, &"--catalog", &cat]);
    assert!(!out.status.success());
    let err = text(&out.stderr);
    assert_eq!(
        err,
        format!(
            "error: batch {} refused: batch folder {}: it does not exist\n",
            missing.display(),
            missing.display()
        )
    );
    let empty = tmp.path().join("empty");
    std::fs::create_dir(&empty).unwrap();
    let out = soilbin(&[&"ingest", &empty, &"--catalog", &cat]);
    assert!(!out.status.success());
    let err = text(&out.stderr);
    assert_eq!(
        err,
        format!(
            "error: batch {} refused: batch folder {}: it has no batch.toml (a batch folder holds a batch.toml that lists its logs and tests)\n",
            empty.display(),
            empty.display()
        )
    );
    assert!(
        !cat.exists(),
        "no catalog may be created for a refused batch"
    );
}

/// The loose example batch copied to `dir/<folder>` under the batch name `name`.
fn loose_as(dir: &Path, folder: &str, name: &str) -> std::path::PathBuf {
    let b = dir.join(folder);
    copy_dir(&loose(), &b);
    let toml = std::fs::read_to_string(b.join("batch.toml")).unwrap();
    let toml = toml.replacen(
        "batch = \"2011-06-loose\"",
        &format!("batch = \"{name}\""),
        1,
    );
    assert!(toml.contains(&format!("batch = \"{name}\"")));
    std::fs::write(b.join("batch.toml"), toml).unwrap();
    b
}

#[test]
fn a_copy_under_a_new_name_is_refused_naming_the_original_unless_allow_duplicate() {
    let tmp = tempfile::tempdir().unwrap();
    let cat = tmp.path().join("cat");
    ok(&soilbin(&[&"ingest", &loose(), &"--catalog", &cat]));
    let copy = loose_as(tmp.path(), "copy", "2011-06-loose-again");
    let before = snapshot(&cat);
    let out = soilbin(&[&"ingest", &copy, &"--catalog", &cat]);
    assert!(!out.status.success());
    let err = text(&out.stderr);
    let hash = sha256_hex(&std::fs::read(copy.join("plate/loose-b30.csv")).unwrap());
    assert!(
        err.contains(&format!(
            "batch \"2011-06-loose-again\" repeats data already ingested: plate/loose-b30.csv (sha256 {}…) repeats plate/loose-b30.csv of batch \"2011-06-loose\"",
            &hash[..12]
        )),
        "{err}"
    );
    assert!(err.contains("more files)"), "{err}");
    assert!(err.contains("--allow-duplicate"), "{err}");
    assert_eq!(snapshot(&cat), before, "a refused copy changed the catalog");

    // Accepted on request, and the output says which files repeat which, and which trial ids
    // the other batch holds already.
    let out = soilbin(&[&"ingest", &copy, &"--catalog", &cat, &"--allow-duplicate"]);
    let stdout = ok(&out);
    let err = text(&out.stderr);
    assert!(
        stdout.starts_with("ingested 2011-06-loose-again: 12 runs"),
        "{stdout}"
    );
    assert!(
        stdout.contains("accepted 18 duplicate files (--allow-duplicate): plate/loose-b30.csv"),
        "{stdout}"
    );
    assert!(
        err.contains(
            "run-0002.csv: trial \"L-SC-040-30-40-r1\" is already in batch \"2011-06-loose\""
        ),
        "{err}"
    );
    assert_eq!(err.matches("is already in batch").count(), 12, "{err}");
    assert_eq!(batch_names(&cat), ["2011-06-loose", "2011-06-loose-again"]);
}

#[test]
fn a_same_name_re_ingest_is_still_unchanged_and_a_replace_is_no_duplicate() {
    let tmp = tempfile::tempdir().unwrap();
    let cat = tmp.path().join("cat");
    let b = tmp.path().join("loose");
    copy_dir(&loose(), &b);
    ok(&soilbin(&[&"ingest", &b, &"--catalog", &cat]));
    let before = snapshot(&cat);
    let out = soilbin(&[&"ingest", &b, &"--catalog", &cat]);
    let stdout = ok(&out);
    assert!(stdout.starts_with("unchanged 2011-06-loose"), "{stdout}");
    assert!(
        !text(&out.stderr).contains("already in batch"),
        "{}",
        text(&out.stderr)
    );
    assert_eq!(snapshot(&cat), before);
    // Replacing the batch by itself with one log changed: its other files repeat only the
    // batch being replaced, which is no duplicate.
    touch_a_value(&b.join("run-0004.csv"));
    let out = soilbin(&[&"ingest", &b, &"--catalog", &cat, &"--replace"]);
    let stdout = ok(&out);
    assert!(
        stdout.starts_with("replaced 2011-06-loose (run-0004.csv changed)"),
        "{stdout}"
    );
    assert!(!stdout.contains("duplicate"), "{stdout}");
}

#[test]
fn a_byte_identical_log_listed_as_a_second_replicate_is_refused() {
    let tmp = tempfile::tempdir().unwrap();
    let b = tmp.path().join("twice");
    copy_dir(&loose(), &b);
    std::fs::copy(b.join("run-0002.csv"), b.join("run-0002-r2.csv")).unwrap();
    let mut toml = std::fs::read_to_string(b.join("batch.toml")).unwrap();
    toml.push_str(
        "\n[[trial]]\nfile = \"run-0002-r2.csv\"\nformat = \"generic-v1\"\nid = \"L-SC-040-30-40-r2\"\nwheel = \"SC\"\nsoil_state = \"loose\"\nload_N = 40.0\nslip_set = 0.3\nspeed_set_mm_s = 40.0\nsample_rate_Hz = 100\n",
    );
    std::fs::write(b.join("batch.toml"), toml).unwrap();
    let hash = sha256_hex(&std::fs::read(b.join("run-0002.csv")).unwrap());
    let expected = format!(
        "run-0002-r2.csv (sha256 {}…) repeats run-0002.csv of the same batch",
        &hash[..12]
    );
    let cat = tmp.path().join("cat");
    let out = soilbin(&[&"ingest", &b, &"--catalog", &cat]);
    assert!(!out.status.success());
    let err = text(&out.stderr);
    assert!(err.contains(&expected), "{err}");
    assert!(err.contains("--allow-duplicate"), "{err}");
    assert!(
        !cat.join("manifest.json").exists(),
        "a refused batch was committed"
    );
    // --check refuses it too, and both accept it on request, saying so.
    let out = soilbin(&[&"ingest", &"--check", &b]);
    assert!(!out.status.success());
    assert!(
        text(&out.stderr).contains(&expected),
        "{}",
        text(&out.stderr)
    );
    let out = soilbin(&[&"ingest", &"--check", &b, &"--allow-duplicate"]);
    ok(&out);
    assert!(
        text(&out.stderr).contains(&expected),
        "{}",
        text(&out.stderr)
    );
    let out = soilbin(&[&"ingest", &b, &"--catalog", &cat, &"--allow-duplicate"]);
    let stdout = ok(&out);
    assert!(
        stdout.starts_with("ingested 2011-06-loose: 13 runs"),
        "{stdout}"
    );
    assert!(
        stdout.contains(&format!(
            "accepted 1 duplicate file (--allow-duplicate): {expected}"
        )),
        "{stdout}"
    );
}

#[test]
fn a_catalog_inside_a_batch_folder_is_refused_and_nothing_is_written() {
    let tmp = tempfile::tempdir().unwrap();
    let b = tmp.path().join("loose");
    copy_dir(&loose(), &b);
    let before = snapshot(tmp.path());
    for cat in [b.clone(), b.join("catalog"), b.join("plate/deeper/cat")] {
        let out = soilbin(&[&"ingest", &b, &"--catalog", &cat]);
        assert!(!out.status.success(), "{}", cat.display());
        let err = text(&out.stderr);
        assert!(
            err.contains(&format!(
                "catalog {} is inside the batch folder",
                cat.display()
            )) && err.contains("nothing written"),
            "{err}"
        );
        assert!(!err.contains("panicked"), "{err}");
        assert_eq!(snapshot(tmp.path()), before, "{}", cat.display());
    }
    // Whichever batch the catalog is in, even one not being ingested.
    let out = soilbin(&[&"ingest", &natural(), &"--catalog", &b.join("cat")]);
    assert!(!out.status.success());
    assert_eq!(snapshot(tmp.path()), before);
}

#[test]
fn a_batch_inside_a_catalog_is_refused_and_nothing_is_written() {
    let tmp = tempfile::tempdir().unwrap();
    // A folder of batches given as the catalog.
    let data = tmp.path().join("data");
    let b = data.join("loose");
    copy_dir(&loose(), &b);
    let before = snapshot(tmp.path());
    let out = soilbin(&[&"ingest", &b, &"--catalog", &data]);
    assert!(!out.status.success());
    let err = text(&out.stderr);
    assert!(
        err.contains(&format!(
            "batch folder {} is inside the catalog {}",
            b.display(),
            data.display()
        )),
        "{err}"
    );
    assert_eq!(snapshot(tmp.path()), before);
    // A batch inside an existing catalog, ingested into another one.
    let cat = tmp.path().join("cat");
    ok(&soilbin(&[&"ingest", &natural(), &"--catalog", &cat]));
    let inside = cat.join("loose");
    copy_dir(&loose(), &inside);
    let other = tmp.path().join("other");
    let out = soilbin(&[&"ingest", &inside, &"--catalog", &other]);
    assert!(!out.status.success());
    assert!(
        text(&out.stderr).contains("is inside the catalog"),
        "{}",
        text(&out.stderr)
    );
    assert!(!other.exists());
}

#[test]
fn log_files_the_batch_toml_does_not_list_are_warned_by_name() {
    let tmp = tempfile::tempdir().unwrap();
    let b = tmp.path().join("loose");
    copy_dir(&loose(), &b);
    std::fs::write(b.join("run-0099.csv"), "time_s\n").unwrap();
    std::fs::write(b.join("shear/loose-s16000.CSV"), "x\n").unwrap();
    std::fs::write(b.join("notes.md"), "not a log\n").unwrap();
    let out = soilbin(&[&"ingest", &"--check", &b]);
    ok(&out);
    let err = text(&out.stderr);
    assert!(
        err.contains(&format!(
            "warning: batch {}: 2 log-like files in the folder not listed in batch.toml (not ingested): run-0099.csv, shear/loose-s16000.CSV",
            b.display()
        )),
        "{err}"
    );
    // The example batches list every file they hold.
    let out = soilbin(&[&"ingest", &"--check", &loose(), &natural()]);
    ok(&out);
    assert!(
        !text(&out.stderr).contains("not listed"),
        "{}",
        text(&out.stderr)
    );
}

/// `file` with column `col` (0-based) of every data row passed through `f` (header and `#`
/// lines kept; a BOM-led first line is a header line).
fn edit_column(file: &Path, col: usize, f: impl Fn(f64) -> String) {
    let s = std::fs::read_to_string(file).unwrap();
    let mut out = String::new();
    for line in s.lines() {
        let data = line.starts_with(|c: char| c.is_ascii_digit() || c == '-');
        if data {
            let cells: Vec<String> = line
                .split(',')
                .enumerate()
                .map(|(k, c)| match c.trim().parse::<f64>() {
                    Ok(v) if k == col => f(v),
                    _ => c.to_string(),
                })
                .collect();
            out.push_str(&cells.join(","));
        } else {
            out.push_str(line);
        }
        out.push('\n');
    }
    std::fs::write(file, out).unwrap();
}

/// Wheel angle in the wrong unit and torque of the wrong sign are refused with the probable
/// mistake; a slip far from the commanded one that no unit explains is a warning naming the run;
/// the example batches ingest without either.
#[test]
fn slip_units_and_torque_signs_are_checked_end_to_end() {
    let dir = tempfile::tempdir().unwrap();
    let refused = |name: &str, edit: &dyn Fn(&Path)| {
        let b = dir.path().join(name);
        copy_dir(&loose(), &b);
        edit(&b);
        let out = soilbin(&[&"ingest", &"--check", &b]);
        assert!(!out.status.success(), "{name}: accepted");
        let err = text(&out.stderr);
        assert!(!err.contains("panicked"), "{err}");
        err
    };
    // generic-v1, commanded 0.3: degrees under wheel_angle_rad.
    let err = refused("deg", &|b| {
        edit_column(&b.join("run-0002.csv"), 3, |v| {
            format!("{:.4}", v.to_degrees())
        })
    });
    assert!(
        err.contains("run-0002.csv:1:4 (column wheel_angle_rad): measured slip 0.988 against the commanded 0.300")
            && err.contains("was wheel_angle_rad logged in degrees?"),
        "{err}"
    );
    // jlu-daq-v1, commanded 0.05: radians under 轮转角(°).
    let err = refused("rad", &|b| {
        edit_column(&b.join("L-SC-040-05-20-r1.txt"), 3, |v| {
            format!("{:.5}", v.to_radians())
        })
    });
    assert!(
        err.contains("L-SC-040-05-20-r1.txt:11:4 (column 轮转角(°)): measured slip -5")
            && err.contains("was 轮转角(°) logged in radians?"),
        "{err}"
    );
    // The torque of a driven wheel with its sign flipped.
    let err = refused("torque", &|b| {
        edit_column(&b.join("run-0002.csv"), 4, |v| format!("{:.4}", -v))
    });
    assert!(
        err.contains("run-0002.csv:1:5 (column torque_Nm): torque of a driven wheel below 0")
            && err.contains("torque logged with the opposite sign?"),
        "{err}"
    );
    // Commanded 0.6, measured 0.300: no unit explains it, a warning; the batch is valid.
    let b = dir.path().join("far");
    copy_dir(&loose(), &b);
    let toml = std::fs::read_to_string(b.join("batch.toml")).unwrap();
    let toml = toml.replacen(
        "id = \"L-SC-040-30-40-r1\"\nwheel = \"SC\"\nsoil_state = \"loose\"\nload_N = 40.0\nslip_set = 0.3",
        "id = \"L-SC-040-30-40-r1\"\nwheel = \"SC\"\nsoil_state = \"loose\"\nload_N = 40.0\nslip_set = 0.6",
        1,
    );
    std::fs::write(b.join("batch.toml"), toml).unwrap();
    let out = soilbin(&[&"ingest", &"--check", &b]);
    ok(&out);
    let err = text(&out.stderr);
    assert!(
        err.contains("warning: batch ")
            && err.contains("run-0002.csv: trial \"L-SC-040-30-40-r1\": measured slip 0.300 is 0.300 from the commanded 0.600"),
        "{err}"
    );
    // The examples: valid, and no slip warning.
    for batch in [natural(), loose(), datasets().join("published-like")] {
        let out = soilbin(&[&"ingest", &"--check", &batch]);
        ok(&out);
        assert!(
            !text(&out.stderr).contains("from the commanded"),
            "{}",
            text(&out.stderr)
        );
    }
}

/// A log saved from a spreadsheet in a decimal-comma locale, and a dropped sample written as
/// NaN, are refused at the cell with what the file looks like and what to do, by `--check` and
/// by `ingest` alike, and nothing is written.
#[test]
fn a_semicolon_export_and_a_nan_cell_are_refused_with_a_hint() {
    let dir = tempfile::tempdir().unwrap();
    let cat = dir.path().join("cat");
    let semi = dir.path().join("semi");
    copy_dir(&loose(), &semi);
    let log = semi.join("run-0004.csv");
    let s = std::fs::read_to_string(&log).unwrap();
    std::fs::write(&log, s.replace(',', ";").replace('.', ",")).unwrap();
    let nan = dir.path().join("nan");
    copy_dir(&loose(), &nan);
    let log = nan.join("run-0006.csv");
    let s = std::fs::read_to_string(&log).unwrap();
    let mut lines: Vec<String> = s.lines().map(String::from).collect();
    let mut cells: Vec<&str> = lines[40].split(',').collect();
    cells[2] = "NaN";
    lines[40] = cells.join(",");
    std::fs::write(&log, lines.join("\n") + "\n").unwrap();
    for check in [true, false] {
        let run = |b: &Path| {
            let out = if check {
                soilbin(&[&"ingest", &"--check", &b])
            } else {
                soilbin(&[&"ingest", &b, &"--catalog", &cat])
            };
            assert!(!out.status.success(), "{}: accepted", b.display());
            text(&out.stderr)
        };
        let err = run(&semi);
        assert!(
            err.contains("run-0004.csv:1:1 (column time_s;carriage_x_m;sinkage_m;")
                && err.contains(
                    "; the file looks like a semicolon-separated export with decimal commas: save it comma-separated with decimal points (0.123, not 0,123)\n"
                ),
            "{err}"
        );
        let err = run(&nan);
        assert!(
            err.contains(
                "run-0006.csv:41:3 (column sinkage_m): expected a number, found \"NaN\"; leave a dropped sample empty (a row with an empty cell is left out and counted as dropped)\n"
            ),
            "{err}"
        );
        assert!(!err.contains("panicked"), "{err}");
    }
    assert!(!cat.exists(), "a refused batch created the catalog");
}

/// `path` with every line ending CRLF.
fn to_crlf(path: &Path) {
    let s = std::fs::read_to_string(path).unwrap();
    assert!(!s.contains('\r'), "{}", path.display());
    std::fs::write(path, s.replace('\n', "\r\n")).unwrap();
}

/// `ingest --check --catalog` says per batch whether it is new, unchanged, the committed
/// batch in other line endings, or conflicting (naming the files), and writes nothing;
/// `ingest` of the line-endings copy says so and writes nothing either.
#[test]
fn check_against_a_catalog_tells_new_unchanged_line_endings_and_conflicting() {
    let tmp = tempfile::tempdir().unwrap();
    let cat = tmp.path().join("cat");
    let status = |b: &Path| -> String {
        let before = snapshot(&cat);
        let out = soilbin(&[&"ingest", &"--check", &b, &"--catalog", &cat]);
        let stdout = ok(&out);
        assert_eq!(snapshot(&cat), before, "--check wrote to the catalog");
        let prefix = format!("catalog {}: batch \"2011-06-loose\" ", cat.display());
        let lines: Vec<&str> = stdout.lines().filter(|l| l.starts_with(&prefix)).collect();
        assert_eq!(lines.len(), 1, "{stdout}");
        lines[0][prefix.len()..].to_string()
    };
    let loose_dir = loose();
    assert_eq!(
        status(&loose_dir),
        "is new: not in the catalog; ingest adds it"
    );
    ok(&soilbin(&[&"ingest", &loose_dir, &"--catalog", &cat]));
    assert_eq!(
        status(&loose_dir),
        "is unchanged: already in the catalog with identical content (19 files); ingest writes nothing"
    );

    // The same batch with CRLF line endings in batch.toml and two logs.
    let crlf = tmp.path().join("crlf");
    copy_dir(&loose(), &crlf);
    for f in ["batch.toml", "run-0002.csv", "L-SC-040-05-20-r1.txt"] {
        to_crlf(&crlf.join(f));
    }
    assert_eq!(
        status(&crlf),
        "is already in the catalog; its files differ only in line endings (CRLF here, LF in the catalog: batch.toml, L-SC-040-05-20-r1.txt, run-0002.csv); ingest writes nothing (--replace records this copy's hashes)"
    );
    let before = snapshot(&cat);
    let out = soilbin(&[&"ingest", &crlf, &"--catalog", &cat]);
    assert_eq!(
        ok(&out),
        "batch \"2011-06-loose\" is already in the catalog; its files differ only in line endings (CRLF here, LF in the catalog: batch.toml, L-SC-040-05-20-r1.txt, run-0002.csv): the same data, nothing written (--replace records this copy's hashes)\n"
    );
    assert!(
        !text(&out.stderr).contains("already in batch"),
        "{}",
        text(&out.stderr)
    );
    assert_eq!(
        snapshot(&cat),
        before,
        "line endings alone wrote to the catalog"
    );

    // A value changed besides: a conflict naming that file, as ingest refuses it.
    touch_a_value(&crlf.join("run-0004.csv"));
    let conflict = "is conflicting: already in the catalog with different content (run-0004.csv changed; besides, 3 files differ only in line endings (CRLF here, LF in the catalog: batch.toml, L-SC-040-05-20-r1.txt, run-0002.csv))";
    assert_eq!(
        status(&crlf),
        format!("{conflict}; ingest refuses it unless --replace")
    );
    let out = soilbin(&[&"ingest", &crlf, &"--catalog", &cat]);
    assert!(!out.status.success());
    assert!(
        text(&out.stderr)
            .contains("run-0004.csv changed; besides, 3 files differ only in line endings"),
        "{}",
        text(&out.stderr)
    );
    assert_eq!(snapshot(&cat), before);

    // Several batches at once: one line each.
    let out = soilbin(&[
        &"ingest",
        &"--check",
        &loose_dir,
        &natural(),
        &"--catalog",
        &cat,
    ]);
    let stdout = ok(&out);
    assert!(
        stdout.contains("batch \"2011-06-loose\" is unchanged"),
        "{stdout}"
    );
    assert!(
        stdout.contains("batch \"2011-05-natural\" is new"),
        "{stdout}"
    );
}
