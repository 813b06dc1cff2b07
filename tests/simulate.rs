//! End-to-end tests of `soilbin simulate`: the binary writes a batch and its truth, byte-identical
//! for the same campaign and seed, and refuses bad input with clear errors.
#![allow(clippy::unwrap_used)]

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_soilbin"))
}

fn campaign(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../datasets/campaigns")
        .join(name)
}

fn simulate(config: &Path, out: &Path, truth: Option<&Path>, seed: Option<u64>) -> Output {
    let mut cmd = bin();
    cmd.arg("simulate")
        .arg("--config")
        .arg(config)
        .arg("--out")
        .arg(out);
    if let Some(t) = truth {
        cmd.arg("--truth").arg(t);
    }
    if let Some(s) = seed {
        cmd.arg("--seed").arg(s.to_string());
    }
    cmd.output().unwrap()
}

/// Every file under `dir`, by relative path.
fn tree(dir: &Path) -> BTreeMap<String, Vec<u8>> {
    fn walk(root: &Path, dir: &Path, out: &mut BTreeMap<String, Vec<u8>>) {
        for e in std::fs::read_dir(dir).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                walk(root, &p, out);
            } else {
                let rel = p
                    .strip_prefix(root)
                    .unwrap()
                    .to_string_lossy()
                    .replace('\\', "/");
                out.insert(rel, std::fs::read(&p).unwrap());
            }
        }
    }
    let mut out = BTreeMap::new();
    walk(dir, dir, &mut out);
    out
}

fn ok(o: &Output) {
    assert!(
        o.status.success(),
        "stdout: {}\nstderr: {}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    );
}

#[test]
fn same_campaign_and_seed_give_byte_identical_batches() {
    let tmp = tempfile::tempdir().unwrap();
    let (a, b, c) = (
        tmp.path().join("a"),
        tmp.path().join("b"),
        tmp.path().join("c"),
    );
    let (ta, tb) = (tmp.path().join("ta.json"), tmp.path().join("tb.json"));
    ok(&simulate(&campaign("smoke.toml"), &a, Some(&ta), Some(9)));
    ok(&simulate(&campaign("smoke.toml"), &b, Some(&tb), Some(9)));
    ok(&simulate(&campaign("smoke.toml"), &c, None, Some(10)));
    let (fa, fb, fc) = (tree(&a), tree(&b), tree(&c));
    assert_eq!(fa.len(), 1 + 8 + 2 + 2);
    assert_eq!(fa, fb);
    assert_eq!(std::fs::read(&ta).unwrap(), std::fs::read(&tb).unwrap());
    assert_ne!(
        fa["run-0002.csv"], fc["run-0002.csv"],
        "another seed, other noise"
    );
    // The truth never goes into the batch.
    assert!(fa.keys().all(|k| !k.contains("truth")));
}

#[test]
fn truth_has_the_documented_fields() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("batch");
    let truth = tmp.path().join("truth.json");
    ok(&simulate(&campaign("smoke.toml"), &out, Some(&truth), None));
    let t: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&truth).unwrap()).unwrap();
    assert_eq!(t["campaign"], "sim-smoke");
    assert_eq!(t["seed"], 0, "no --seed and no campaign seed: 0");
    // The model is a model file `soilbin predict` can read.
    let model: soilbin_model::ModelFile = serde_json::from_value(t["model"].clone()).unwrap();
    assert!(model.build().is_ok());
    assert_eq!(model.effects.slip_sinkage.unwrap().n1, 0.4);
    let runs = t["runs"].as_array().unwrap();
    assert_eq!(runs.len(), 8);
    for r in runs {
        for k in [
            "trial_id",
            "file",
            "format",
            "wheel",
            "soil_state",
            "load_N",
            "slip_set",
            "speed_set_mm_s",
            "slip",
            "speed_mm_s",
            "sinkage_m",
            "torque_Nm",
            "drawbar_N",
            "static_sinkage_m",
        ] {
            assert!(!r[k].is_null(), "{k} in {r}");
        }
        let soil: soilbin_model::SoilParams = serde_json::from_value(r["soil"].clone()).unwrap();
        assert!(soil.kphi > 0.0);
        assert!(out.join(r["file"].as_str().unwrap()).is_file());
    }
    // The campaign's own seed is used when the flag is absent.
    let out2 = tmp.path().join("batch2");
    let truth2 = tmp.path().join("truth2.json");
    ok(&simulate(
        &campaign("full-168.toml"),
        &out2,
        Some(&truth2),
        None,
    ));
    let t2: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&truth2).unwrap()).unwrap();
    assert_eq!(t2["seed"], 20110514);
}

#[test]
fn full_campaign_has_168_runs_in_both_formats() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("batch");
    let truth = tmp.path().join("truth.json");
    let start = std::time::Instant::now();
    ok(&simulate(
        &campaign("full-168.toml"),
        &out,
        Some(&truth),
        Some(1),
    ));
    eprintln!(
        "full-168 (test profile): {:.2} s",
        start.elapsed().as_secs_f64()
    );
    let files = tree(&out);
    let logs: Vec<&String> = files
        .keys()
        .filter(|k| k.ends_with(".txt") || k.starts_with("run-"))
        .collect();
    assert_eq!(logs.len(), 168);
    let jlu = logs.iter().filter(|k| k.ends_with(".txt")).count();
    assert_eq!(jlu, 84);
    let bytes: usize = files.values().map(Vec::len).sum();
    assert!((10_000_000..20_000_000).contains(&bytes), "{bytes} bytes");
    let boms = files
        .iter()
        .filter(|(k, v)| k.ends_with(".txt") && v.starts_with("\u{feff}".as_bytes()))
        .count();
    assert!(boms > 20 && boms < 64, "{boms} BOMs among 84 jlu files");
    let manifest = std::str::from_utf8(&files["batch.toml"]).unwrap();
    let count = |table: &str| manifest.lines().filter(|l| *l == table).count();
    assert_eq!(count("[[trial]]"), 168);
    assert_eq!(count("[[wheel]]"), 4);
    assert_eq!(count("[[plate_test]]"), 4);
    assert_eq!(count("[[shear_test]]"), 8);
    let t: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&truth).unwrap()).unwrap();
    // Three speeds, cycled over loads and slips.
    let speeds: std::collections::BTreeSet<i64> = t["runs"]
        .as_array()
        .unwrap()
        .iter()
        .map(|r| r["speed_set_mm_s"].as_f64().unwrap() as i64)
        .collect();
    assert_eq!(speeds, [15, 25, 35].into());
}

#[test]
fn bad_input_is_refused_with_the_place() {
    let tmp = tempfile::tempdir().unwrap();
    let good = std::fs::read_to_string(campaign("smoke.toml")).unwrap();
    let bad = tmp.path().join("bad.toml");
    std::fs::write(&bad, good.replace("loads_N = [40.0]", "loads_N = [40.0,")).unwrap();
    let o = simulate(&bad, &tmp.path().join("x"), None, None);
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("bad.toml") && err.contains("line") && err.contains("column"),
        "{err}"
    );
    assert!(
        !tmp.path().join("x").exists(),
        "nothing is written for a refused campaign"
    );

    std::fs::write(&bad, good.replace("loads_N = [40.0]", "loads_N = [-40.0]")).unwrap();
    let o = simulate(&bad, &tmp.path().join("x"), None, None);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        !o.status.success() && err.contains("design.loads_N[0] = -40"),
        "{err}"
    );

    let o = simulate(
        &tmp.path().join("missing.toml"),
        &tmp.path().join("x"),
        None,
        None,
    );
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("missing.toml"));

    // A non-empty output folder is refused: batches are never mixed.
    let out = tmp.path().join("full");
    std::fs::create_dir(&out).unwrap();
    std::fs::write(out.join("old.txt"), "x").unwrap();
    let o = simulate(&campaign("smoke.toml"), &out, None, None);
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("not empty"));

    // The truth is never written into the batch it describes.
    let out = tmp.path().join("with-truth");
    let o = simulate(
        &campaign("smoke.toml"),
        &out,
        Some(&out.join("truth.json")),
        None,
    );
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        !o.status.success() && err.contains("is inside the batch folder"),
        "{err}"
    );
    assert!(!out.exists(), "nothing is written for a refused command");
    // Nor through `..` or a link: the check compares the resolved paths.
    let dotdot = simulate(
        &campaign("smoke.toml"),
        &tmp.path().join("nowhere/../b"),
        Some(&tmp.path().join("b/TRUTH.json")),
        None,
    );
    assert!(
        !dotdot.status.success(),
        "{}",
        String::from_utf8_lossy(&dotdot.stderr)
    );
    #[cfg(unix)]
    {
        let real = tmp.path().join("b2");
        std::os::unix::fs::symlink(&real, tmp.path().join("link")).unwrap();
        let o = simulate(
            &campaign("smoke.toml"),
            &real,
            Some(&tmp.path().join("link/TRUTH.json")),
            None,
        );
        assert!(
            !o.status.success(),
            "{}",
            String::from_utf8_lossy(&o.stderr)
        );
        assert!(!real.exists());
    }
}

#[test]
fn batch_and_truth_are_moved_into_place_whole() {
    // Written aside and renamed: into an existing empty folder too, and nothing is left beside.
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("batch");
    std::fs::create_dir(&out).unwrap();
    let truth = tmp.path().join("truth.json");
    ok(&simulate(
        &campaign("smoke.toml"),
        &out,
        Some(&truth),
        Some(3),
    ));
    let mut names: Vec<String> = std::fs::read_dir(tmp.path())
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    assert_eq!(names, ["batch", "truth.json"]);
    assert!(out.join("batch.toml").is_file());
    let t: serde_json::Value = serde_json::from_slice(&std::fs::read(&truth).unwrap()).unwrap();
    assert!(t["runs"].as_array().is_some_and(|r| !r.is_empty()));

    // `--out .` in an empty folder, and a link to an empty folder, are empty targets too.
    let here = tmp.path().join("here");
    std::fs::create_dir(&here).unwrap();
    let o = bin()
        .current_dir(&here)
        .args(["simulate", "--config"])
        .arg(campaign("smoke.toml"))
        .args(["--out", "."])
        .output()
        .unwrap();
    ok(&o);
    assert!(here.join("batch.toml").is_file());
    #[cfg(unix)]
    {
        let real = tmp.path().join("real");
        std::fs::create_dir(&real).unwrap();
        let link = tmp.path().join("to-real");
        std::os::unix::fs::symlink(&real, &link).unwrap();
        ok(&simulate(&campaign("smoke.toml"), &link, None, Some(3)));
        assert_eq!(tree(&real), tree(&out), "same batch through a link");
    }

    // A batch folder that cannot be created (its parent is a file) leaves no partial folder.
    let blocker = tmp.path().join("file");
    std::fs::write(&blocker, "x").unwrap();
    let o = simulate(&campaign("smoke.toml"), &blocker.join("b"), None, None);
    assert!(!o.status.success());
    let leftovers: Vec<_> = std::fs::read_dir(tmp.path())
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.starts_with('.'))
        .collect();
    assert!(leftovers.is_empty(), "{leftovers:?}");
}

/// simulate → ingest → trials: the simulator's batch passes `soilbin ingest` unchanged, and the
/// steady values the ingest finds are the truth's, within lug oscillation and noise.
#[test]
fn simulated_batches_pass_ingest_and_give_back_the_truth() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("batch");
    let truth = tmp.path().join("truth.json");
    let cat = tmp.path().join("catalog");
    ok(&simulate(
        &campaign("smoke.toml"),
        &out,
        Some(&truth),
        Some(3),
    ));
    let o = bin()
        .arg("ingest")
        .arg(&out)
        .arg("--catalog")
        .arg(&cat)
        .output()
        .unwrap();
    ok(&o);
    let o = bin()
        .arg("trials")
        .arg("--catalog")
        .arg(&cat)
        .output()
        .unwrap();
    ok(&o);
    let csv = String::from_utf8(o.stdout).unwrap();
    let mut lines = csv.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let col = |name: &str| header.iter().position(|h| *h == name).unwrap();
    let (id, z, tq, dp, s) = (
        col("trial_id"),
        col("sinkage_m"),
        col("torque_Nm"),
        col("drawbar_N"),
        col("slip"),
    );
    let t: soilbin_sim::Truth =
        serde_json::from_str(&std::fs::read_to_string(&truth).unwrap()).unwrap();
    let rows: Vec<Vec<&str>> = lines.map(|l| l.split(',').collect()).collect();
    assert_eq!(rows.len(), t.runs.len());
    for r in &t.runs {
        let row = rows.iter().find(|row| row[id] == r.trial_id).unwrap();
        let num = |i: usize| row[i].parse::<f64>().unwrap();
        assert!(
            (num(z) - r.sinkage_m).abs() < 5e-4,
            "{} sinkage {}",
            r.trial_id,
            num(z)
        );
        assert!(
            (num(s) - r.slip).abs() < 5e-3,
            "{} slip {}",
            r.trial_id,
            num(s)
        );
        assert!(
            (num(tq) - r.torque_nm).abs() < 0.1 + 0.1 * r.torque_nm.abs(),
            "{} torque {}",
            r.trial_id,
            num(tq)
        );
        assert!(
            (num(dp) - r.drawbar_n).abs() < 0.5 + 0.1 * r.drawbar_n.abs(),
            "{} drawbar {}",
            r.trial_id,
            num(dp)
        );
    }
}

#[test]
fn a_truth_path_in_a_missing_folder_is_refused_before_anything_is_written() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("batch");
    let truth = tmp.path().join("missing-folder/t.json");
    let o = simulate(&campaign("smoke.toml"), &out, Some(&truth), None);
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(
        err.trim_end(),
        format!(
            "error: --truth {}: the folder {} does not exist: expected an existing folder",
            truth.display(),
            tmp.path().join("missing-folder").display()
        )
    );
    assert!(
        !out.exists(),
        "a batch was written although the truth cannot be"
    );
    let left: Vec<_> = std::fs::read_dir(tmp.path()).unwrap().collect();
    assert!(left.is_empty(), "{left:?}");
}

fn simulate_with_model(out: &Path, truth: &Path, model: &Path) -> Output {
    bin()
        .arg("simulate")
        .arg("--config")
        .arg(campaign("smoke.toml"))
        .arg("--model")
        .arg(model)
        .arg("--out")
        .arg(out)
        .arg("--truth")
        .arg(truth)
        .output()
        .unwrap()
}

#[test]
fn a_model_file_replaces_the_campaigns_truth() {
    let dir = tempfile::tempdir().unwrap();
    let model_path =
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../../datasets/predict/lunar-model.json");
    let file: soilbin_model::ModelFile =
        serde_json::from_str(&std::fs::read_to_string(&model_path).unwrap()).unwrap();
    let (out, truth_path) = (dir.path().join("b"), dir.path().join("truth.json"));
    ok(&simulate_with_model(&out, &truth_path, &model_path));
    let truth: soilbin_sim::Truth =
        serde_json::from_str(&std::fs::read_to_string(&truth_path).unwrap()).unwrap();
    // The truth's model is the file's (soils of both states, stress, effects, description),
    // not the campaign's (smoke.toml has loose kc = 1000 and a lug effect; the file 900 and
    // slip_sinkage only).
    assert_eq!(truth.model.soils, file.soils);
    assert_eq!(truth.model.stress, file.stress);
    assert_eq!(truth.model.effects, file.effects);
    assert_eq!(truth.model.description, file.description);
    assert!(truth.model.effects.lug.is_none());
    // The batch's soil tests are of the file's soils too.
    for p in &truth.plate_tests {
        assert_eq!(
            soilbin_model::SoilSpec::Bekker(p.soil),
            file.soils[&p.soil_state],
            "{}",
            p.file
        );
    }
    // Design and wheels stay the campaign's: the same trials as without --model.
    let (out2, truth2) = (dir.path().join("c"), dir.path().join("truth2.json"));
    ok(&simulate(
        &campaign("smoke.toml"),
        &out2,
        Some(&truth2),
        None,
    ));
    let plain: soilbin_sim::Truth =
        serde_json::from_str(&std::fs::read_to_string(&truth2).unwrap()).unwrap();
    let ids = |t: &soilbin_sim::Truth| {
        t.runs
            .iter()
            .map(|r| r.trial_id.clone())
            .collect::<Vec<_>>()
    };
    assert_eq!(ids(&truth), ids(&plain));
    // Only the natural smooth cylinder has the same truth in both (same natural soil, stress
    // and slip_sinkage, no lugs); loose runs (kc 900 vs 1000) and lugged runs (no lug effect)
    // differ.
    for (a, b) in truth.runs.iter().zip(&plain.runs) {
        let same = a.soil_state == "natural" && a.wheel == "SC";
        assert_eq!(a.sinkage_m == b.sinkage_m, same, "{}", a.trial_id);
        assert_eq!(a.torque_nm == b.torque_nm, same, "{}", a.trial_id);
    }
}

#[test]
fn a_bad_model_file_is_refused_with_its_name_and_nothing_is_written() {
    let dir = tempfile::tempdir().unwrap();
    let good = std::fs::read_to_string(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../../datasets/predict/lunar-model.json"),
    )
    .unwrap();
    let cases = [
        // Out of range: refused by ModelFile::build.
        ("a0.json", good.replace("\"a0\": 0.4", "\"a0\": 1.5"), "a0"),
        // A campaign state the file lacks.
        (
            "natural-only.json",
            good.replace(
                ",\n    \"loose\": {\"kc\": 900, \"kphi\": 420000, \"n\": 1.1, \"c\": 90, \"phi_deg\": 31, \"K\": 0.022}",
                "",
            ),
            "no soils.loose",
        ),
        // A state's own stress out of range (a state's own stress and effects are simulated).
        (
            "per-state.json",
            good.replace(
                "\"effects\": {\"slip_sinkage\": {\"n1\": 0.4}}",
                "\"effects\": {\"slip_sinkage\": {\"n1\": 0.4}},\n  \"states\": {\"loose\": {\"stress\": {\"a0\": 1.5, \"a1\": 0.3}}}",
            ),
            "a0",
        ),
        // Not JSON of a model file: the place in the file.
        ("syntax.json", good.replace("\"stress\"", "\"stres\""), "syntax.json:"),
    ];
    for (name, text, expect) in cases {
        assert_ne!(text, good, "{name}: the case must change the file");
        let path = dir.path().join(name);
        std::fs::write(&path, text).unwrap();
        let (out, truth) = (dir.path().join("b"), dir.path().join("truth.json"));
        let o = simulate_with_model(&out, &truth, &path);
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(!o.status.success(), "{name}: {err}");
        assert!(err.contains(name) && err.contains(expect), "{name}: {err}");
        assert!(
            !out.exists() && !truth.exists(),
            "{name}: something was written"
        );
    }
}
