//! The simulator's batches are in the laboratory's formats exactly (FORMATS.md), agree with their
//! truth, are reproducible, and bad campaigns are refused with errors that name the place.
#![allow(clippy::unwrap_used)]

mod common;

use common::*;
use soilbin_formats::SourceFormat;
use soilbin_sim::{Campaign, SimError, simulate};
use std::collections::BTreeSet;

fn keys(t: &toml::Table) -> BTreeSet<&str> {
    t.keys().map(String::as_str).collect()
}

#[test]
fn batch_toml_has_exactly_the_documented_layout() {
    let c = campaign("smoke.toml");
    let batch = simulate(&c, 3).unwrap();
    let manifest = std::str::from_utf8(&batch.files()[0].contents).unwrap();
    assert_eq!(batch.files()[0].path, "batch.toml");
    let t: toml::Table = toml::from_str(manifest).unwrap();
    assert_eq!(
        keys(&t),
        BTreeSet::from([
            "batch",
            "soil",
            "gravity_m_s2",
            "wheel",
            "plate_test",
            "shear_test",
            "trial"
        ])
    );
    assert_eq!(t["batch"].as_str(), Some("sim-smoke"));
    assert_eq!(t["gravity_m_s2"].as_float(), Some(9.81));
    let wheel_keys = BTreeSet::from([
        "id",
        "name",
        "shape",
        "radius_m",
        "width_m",
        "edge_radius_m",
        "lug_count",
        "lug_height_m",
        "lug_thickness_m",
    ]);
    for w in t["wheel"].as_array().unwrap() {
        assert_eq!(keys(w.as_table().unwrap()), wheel_keys);
    }
    let sc = t["wheel"][0].as_table().unwrap();
    assert_eq!(sc["edge_radius_m"].as_float(), Some(0.15));
    assert_eq!(sc["lug_count"].as_integer(), Some(0));
    for p in t["plate_test"].as_array().unwrap() {
        let p = p.as_table().unwrap();
        assert_eq!(
            keys(p),
            BTreeSet::from(["file", "soil_state", "plate_width_m"])
        );
        assert!(batch.file(p["file"].as_str().unwrap()).is_some());
    }
    for s in t["shear_test"].as_array().unwrap() {
        let s = s.as_table().unwrap();
        assert_eq!(
            keys(s),
            BTreeSet::from(["file", "soil_state", "normal_stress_Pa"])
        );
        assert!(
            s["normal_stress_Pa"].is_integer(),
            "whole pascals are integers like the examples"
        );
    }
    let trials = t["trial"].as_array().unwrap();
    assert_eq!(trials.len(), 8);
    let generic_keys = BTreeSet::from([
        "file",
        "format",
        "id",
        "wheel",
        "soil_state",
        "load_N",
        "slip_set",
        "speed_set_mm_s",
        "sample_rate_Hz",
    ]);
    let mut listed = BTreeSet::from(["batch.toml".to_string()]);
    for (i, tr) in trials.iter().enumerate() {
        let tr = tr.as_table().unwrap();
        let run = &batch.truth().runs[i];
        assert_eq!(tr["file"].as_str(), Some(run.file.as_str()));
        match tr["format"].as_str().unwrap() {
            "jlu-daq-v1" => {
                assert_eq!(keys(tr), BTreeSet::from(["file", "format"]));
                assert_eq!(run.file, format!("{}.txt", run.trial_id));
            }
            "generic-v1" => {
                assert_eq!(keys(tr), generic_keys);
                assert_eq!(tr["id"].as_str(), Some(run.trial_id.as_str()));
                assert_eq!(tr["load_N"].as_float(), Some(run.load_n));
                assert_eq!(tr["slip_set"].as_float(), Some(run.slip_set));
                assert_eq!(tr["sample_rate_Hz"].as_integer(), Some(100));
                assert!(run.file.starts_with("run-") && run.file.ends_with(".csv"));
            }
            other => panic!("format {other}"),
        }
        listed.insert(run.file.clone());
    }
    // Alternating formats, like the example batches.
    let formats: Vec<SourceFormat> = batch.truth().runs.iter().map(|r| r.format).collect();
    assert!(
        formats
            .chunks(2)
            .all(|p| p == [SourceFormat::JluDaqV1, SourceFormat::GenericV1])
    );
    for p in &batch.truth().plate_tests {
        listed.insert(p.file.clone());
    }
    for s in &batch.truth().shear_tests {
        listed.insert(s.file.clone());
    }
    // Only what a laboratory delivers: every file is listed, and no truth leaks into the batch.
    let files: BTreeSet<String> = batch.files().iter().map(|f| f.path.clone()).collect();
    assert_eq!(files, listed);
    assert!(
        !manifest.contains("kphi") && !manifest.contains("effects") && !manifest.contains("n1")
    );
}

#[test]
fn trial_ids_and_file_names_follow_the_laboratory() {
    let c = campaign("smoke.toml");
    let batch = simulate(&c, 3).unwrap();
    let ids: Vec<&str> = batch
        .truth()
        .runs
        .iter()
        .map(|r| r.trial_id.as_str())
        .collect();
    assert_eq!(
        ids,
        [
            "N-SC-040-10-40-r1",
            "N-SC-040-50-40-r1",
            "N-LD-040-10-40-r1",
            "N-LD-040-50-40-r1",
            "L-SC-040-10-40-r1",
            "L-SC-040-50-40-r1",
            "L-LD-040-10-40-r1",
            "L-LD-040-50-40-r1",
        ]
    );
    assert_eq!(batch.truth().runs[1].file, "run-0002.csv");
    assert_eq!(batch.truth().runs[2].file, "N-LD-040-10-40-r1.txt");
    let plates: Vec<&str> = batch
        .truth()
        .plate_tests
        .iter()
        .map(|p| p.file.as_str())
        .collect();
    assert_eq!(plates, ["plate/natural-b30.csv", "plate/natural-b50.csv"]);
    let shears: Vec<&str> = batch
        .truth()
        .shear_tests
        .iter()
        .map(|p| p.file.as_str())
        .collect();
    assert_eq!(
        shears,
        ["shear/natural-s2000.csv", "shear/natural-s8000.csv"]
    );
}

#[test]
fn listed_trials_run_after_the_grid_or_alone() {
    let good = std::fs::read_to_string(campaign_path("smoke.toml")).unwrap();
    let trials = "\n[[design.trial]]\nwheel = \"LD\"\nsoil_state = \"loose\"\nload_N = 70.0\nslip = 0.6\nspeed_mm_s = 10.0\n";
    // Beside the grid: the grid's 8 runs, then the listed one.
    let c = Campaign::from_toml_str(&format!("{good}{trials}")).unwrap();
    let batch = simulate(&c, 3).unwrap();
    let runs = &batch.truth().runs;
    assert_eq!(runs.len(), 9);
    assert_eq!(runs[8].trial_id, "L-LD-070-60-10-r1");
    // Alone: no grid lists at all.
    let alone = good
        .replace("loads_N = [40.0]\n", "")
        .replace("slips = [0.1, 0.5]\n", "")
        .replace("speeds_mm_s = [40.0]\n", "");
    let c = Campaign::from_toml_str(&format!("{alone}{trials}")).unwrap();
    let ids: Vec<String> = simulate(&c, 3)
        .unwrap()
        .truth()
        .runs
        .iter()
        .map(|r| r.trial_id.clone())
        .collect();
    assert_eq!(ids, ["L-LD-070-60-10-r1"]);
    // Refusals name the entry.
    let e = refusal(&alone);
    assert!(e.contains("no runs"), "{e}");
    let e = refusal(&format!("{alone}{}", trials.replace("\"LD\"", "\"XX\"")));
    assert!(
        e.contains("design.trial[0].wheel") && e.contains("XX"),
        "{e}"
    );
    let e = refusal(&format!(
        "{alone}{}",
        trials.replace("slip = 0.6", "slip = 1.2")
    ));
    assert!(e.contains("design.trial[0].slip = 1.2"), "{e}");
    let e = refusal(&format!("{good}{trials}").replace("slips = [0.1, 0.5]\n", ""));
    assert!(
        e.contains("design.slips") && e.contains("at least one"),
        "{e}"
    );
}

#[test]
fn logs_are_in_the_formats_and_agree_with_the_truth() {
    let c = campaign("smoke.toml");
    let batch = simulate(&c, 11).unwrap();
    let mut boms = 0;
    for run in &batch.truth().runs {
        let jlu = run.format == SourceFormat::JluDaqV1;
        let log = parse_log(&batch.file(&run.file).unwrap().contents, jlu);
        boms += usize::from(log.bom);
        assert_eq!(log.bom, run.bom);
        if jlu {
            let h: Vec<&str> = log.header.iter().map(|(_, v)| v.as_str()).collect();
            let state = if run.soil_state == "natural" {
                "自然"
            } else {
                "松软"
            };
            let pct = format!("{}", (run.slip_set * 100.0).round());
            assert_eq!(
                h,
                [
                    &run.trial_id,
                    "2011-05-14",
                    &run.wheel,
                    "JLU-2a",
                    state,
                    "40",
                    &pct,
                    "40",
                    "100"
                ]
            );
        }
        assert_eq!(log.rows.len() as u64, run.rows);
        // Rows 10 ms apart from 0; the run lasts the pre-roll plus the travel.
        for (k, r) in log.rows.iter().enumerate() {
            assert!((r[0].unwrap() - k as f64 * 0.01).abs() < 1e-9);
        }
        let t_end = 0.5 + 0.4 / (run.speed_mm_s / 1000.0);
        let last_t = log.rows.last().unwrap()[0].unwrap();
        assert!(
            last_t < t_end && last_t >= t_end - 0.01 - 1e-9,
            "{last_t} vs {t_end}"
        );
        // Dropouts: exactly one empty cell in each lossy row.
        let lossy: Vec<usize> = log
            .rows
            .iter()
            .map(|r| r.iter().filter(|c| c.is_none()).count())
            .filter(|&n| n > 0)
            .collect();
        assert!(lossy.iter().all(|&n| n == 1));
        assert_eq!(lossy.len() as u64, run.rows_with_dropout);
        // Pre-roll: stationary for at least 0.5 s at the static sinkage.
        for r in log.rows.iter().filter(|r| r[0].unwrap() <= 0.5 + 1e-9) {
            assert!(r[1].is_none_or(|x| x == 0.0) && r[3].is_none_or(|a| a == 0.0));
        }
        let z_pre = log.pre_roll(2, 0.5);
        assert!(
            (z_pre - run.static_sinkage_m).abs() < 6e-5,
            "{z_pre} vs {}",
            run.static_sinkage_m
        );
        assert!(log.pre_roll(4, 0.5).abs() < 0.02 && log.pre_roll(5, 0.5).abs() < 0.3);
        // Steady values: within the lug oscillation and noise of the truth.
        let lugged = run.wheel == "LD";
        let (tz, tt, td) = if lugged {
            (4e-4, 0.15, 1.0)
        } else {
            (1e-4, 0.03, 0.3)
        };
        let td = td + 0.12 * run.drawbar_n.abs();
        assert!(
            (log.steady(2) - run.sinkage_m).abs() < tz,
            "{} sinkage",
            run.trial_id
        );
        assert!(
            (log.steady(4) - run.torque_nm).abs() < tt + 0.1 * run.torque_nm,
            "{} torque",
            run.trial_id
        );
        assert!(
            (log.steady(5) - run.drawbar_n).abs() < td,
            "{} drawbar",
            run.trial_id
        );
        // Actual slip, measured as FORMATS.md says, is the truth's, and differs from the set one.
        let s = log.measured_slip(0.15);
        assert!(
            (s - run.slip).abs() < 2e-3,
            "{} slip {s} vs {}",
            run.trial_id,
            run.slip
        );
    }
    assert!(boms > 0 && boms < 4, "some jlu files carry a BOM: {boms}");
    assert!(
        batch
            .truth()
            .runs
            .iter()
            .any(|r| (r.slip - r.slip_set).abs() > 1e-3)
    );
    assert!(batch.truth().runs.iter().map(|r| r.spikes).sum::<u64>() > 0);
}

#[test]
fn lugged_runs_oscillate_with_the_lug_period() {
    let mut c = campaign("smoke.toml");
    c.signal.spikes.rate_per_sample = 0.0;
    c.signal.dropouts.rate_per_row = 0.0;
    let batch = simulate(&c, 5).unwrap();
    for run in &batch.truth().runs {
        let log = log_of(&batch, &run.trial_id);
        // Amplitude of the torque at the lug frequency over the second half.
        let x_end = log.rows.last().unwrap()[1].unwrap();
        let pts: Vec<(f64, f64)> = log
            .rows
            .iter()
            .filter(|r| r[1].unwrap() > 0.5 * x_end)
            .map(|r| (r[3].unwrap(), r[4].unwrap()))
            .collect();
        let m = pts.iter().map(|p| p.1).sum::<f64>() / pts.len() as f64;
        let proj = |k: f64| {
            let (c, s) = pts.iter().fold((0.0, 0.0), |(c, s), (a, v)| {
                (c + (v - m) * (k * a).cos(), s + (v - m) * (k * a).sin())
            });
            2.0 * (c * c + s * s).sqrt() / pts.len() as f64
        };
        let at_lug = proj(16.0);
        if run.wheel == "LD" {
            let want = 0.085 * run.torque_nm;
            assert!(
                (at_lug - want).abs() < 0.25 * want,
                "{}: {at_lug} vs {want}",
                run.trial_id
            );
            assert!(proj(11.0) < 0.3 * at_lug);
        } else {
            assert!(
                at_lug < 0.01,
                "{}: smooth wheel oscillates {at_lug}",
                run.trial_id
            );
        }
    }
}

#[test]
fn plate_and_shear_tests_follow_bekker_and_janosi() {
    let c = campaign("smoke.toml");
    let batch = simulate(&c, 1).unwrap();
    let soil = c.soil_states["natural"].parameters;
    for p in &batch.truth().plate_tests {
        let text = std::str::from_utf8(&batch.file(&p.file).unwrap().contents).unwrap();
        let mut lines = text.lines();
        assert_eq!(lines.next(), Some("sinkage_m,pressure_Pa"));
        let rows: Vec<(f64, f64)> = lines
            .map(|l| {
                let (a, b) = l.split_once(',').unwrap();
                assert_eq!(
                    (
                        a.split('.').nth(1).unwrap().len(),
                        b.split('.').nth(1).unwrap().len()
                    ),
                    (6, 2)
                );
                (a.parse().unwrap(), b.parse().unwrap())
            })
            .collect();
        assert_eq!(rows.len(), 20);
        assert_eq!(rows[0].0, 0.0005);
        assert_eq!(rows[19].0, 0.03);
        let rel: Vec<f64> = rows
            .iter()
            .map(|(z, pr)| pr / ((soil.kc / p.plate_width_m + soil.kphi) * z.powf(soil.n)) - 1.0)
            .collect();
        let sd = (rel.iter().map(|r| r * r).sum::<f64>() / rel.len() as f64).sqrt();
        assert!(sd > 0.005 && sd < 0.04, "relative noise {sd}");
    }
    for s in &batch.truth().shear_tests {
        let text = std::str::from_utf8(&batch.file(&s.file).unwrap().contents).unwrap();
        let rows: Vec<(f64, f64)> = text
            .lines()
            .skip(1)
            .map(|l| {
                let (a, b) = l.split_once(',').unwrap();
                (a.parse().unwrap(), b.parse().unwrap())
            })
            .collect();
        assert!(text.starts_with("shear_disp_m,shear_stress_Pa\n"));
        assert_eq!(rows.len(), 30);
        let strength = soil.c + s.normal_stress_pa * soil.phi_deg.to_radians().tan();
        let last = rows.last().unwrap();
        assert_eq!(last.0, 0.04);
        let want = strength * (1.0 - (-0.04f64 / soil.k).exp());
        assert!(
            (last.1 - want).abs() < 0.06 * strength,
            "{} vs {want}",
            last.1
        );
    }
}

#[test]
fn same_seed_same_bytes_whatever_the_threads() {
    let c = campaign("smoke.toml");
    let a = simulate(&c, 42).unwrap();
    let b = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap()
        .install(|| simulate(&c, 42).unwrap());
    assert_eq!(a.files(), b.files());
    assert_eq!(a.truth_json().unwrap(), b.truth_json().unwrap());
    let other = simulate(&c, 43).unwrap();
    assert_ne!(a.files()[1], other.files()[1]);
}

#[test]
fn write_refuses_a_non_empty_folder_and_writes_the_tree() {
    let c = campaign("smoke.toml");
    let batch = simulate(&c, 2).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("b");
    batch.write(&out).unwrap();
    for f in batch.files() {
        assert_eq!(std::fs::read(out.join(&f.path)).unwrap(), f.contents);
    }
    let err = batch.write(&out).unwrap_err();
    assert!(matches!(err, SimError::OutputNotEmpty(_)), "{err}");
    // The truth is rendered here and written by the CLI's one atomic write.
    let back: soilbin_sim::Truth = serde_json::from_str(&batch.truth_json().unwrap()).unwrap();
    assert_eq!(&back, batch.truth());
}

fn refusal(text: &str) -> String {
    Campaign::from_toml_str(text).unwrap_err().to_string()
}

#[test]
fn bad_campaigns_are_refused_naming_the_place() {
    let good = std::fs::read_to_string(campaign_path("smoke.toml")).unwrap();
    assert!(Campaign::from_toml_str(&good).is_ok());

    let e = refusal(&good.replace("slips = [0.1, 0.5]", "slips = [0.1, 0.5"));
    assert!(e.contains("line") && e.contains("column"), "{e}");
    let e = refusal(&good.replace("travel_m = 0.4", "travel_m = 0.4\nslipz = 3"));
    assert!(
        e.contains("unknown field `slipz`") && e.contains("line"),
        "{e}"
    );
    let e = refusal(&good.replace("[effects.lug]", "[effects.bulldozer]"));
    assert!(e.contains("unknown field `bulldozer`"), "{e}");
    let e = refusal(&good.replace("slips = [0.1, 0.5]", "slips = [0.1, 1.5]"));
    assert_eq!(
        e,
        "campaign: design.slips[1] = 1.5 is out of range: expected 0 <= slip < 0.995"
    );
    let e = refusal(&good.replace("kphi = 820000.0", "kphi = -1.0"));
    assert!(
        e.starts_with("campaign: soil_states.natural.parameters: kphi"),
        "{e}"
    );
    let e = refusal(&good.replace(
        "[soil_states.loose.parameters]",
        "[soil_states.wet.parameters]",
    ));
    assert!(
        e.contains("soil_states.wet") && e.contains("unknown soil state"),
        "{e}"
    );
    let e = refusal(&good.replace("sample_rate_Hz = 100", "sample_rate_Hz = 300"));
    assert!(e.contains("design.sample_rate_Hz = 300"), "{e}");
    let e = refusal(&good.replace("pre_roll_s = 0.5", "pre_roll_s = 0.2"));
    assert!(e.contains("design.pre_roll_s = 0.2"), "{e}");
    let e = refusal(&good.replace("slips = [0.1, 0.5]", "slips = [0.1, 0.101]"));
    assert!(e.contains("N-SC-040-10-40-r1"), "{e}");
    let e = refusal(&good.replace("edge_radius_m = 0.135", "edge_radius_m = 0.16"));
    assert!(
        e.starts_with("campaign: wheel[1]: edge_radius_m = 0.16"),
        "{e}"
    );
    let e = refusal(&good.replace("n1 = 0.4", "n1 = 1.6"));
    assert!(e.contains("slip_sinkage.n1"), "{e}");
    let e = refusal(&good.replace("date = \"2011-05-14\"", "date = \"14.05.2011\""));
    assert!(e.contains("date"), "{e}");
    // The calendar rule is ingest's (soilbin-formats has the one rule): a date ingest would
    // refuse in the header it is written into is refused here, naming the field and the value.
    for (date, ok) in [
        ("2011-02-31", false),
        ("2011-02-29", false),
        ("2011-04-31", false),
        ("2012-02-29", true),
    ] {
        let text = good.replace("date = \"2011-05-14\"", &format!("date = \"{date}\""));
        if ok {
            assert!(Campaign::from_toml_str(&text).is_ok(), "{date}");
        } else {
            assert_eq!(
                refusal(&text),
                format!(
                    "campaign: date = \"{date}\" is out of range: expected a calendar date YYYY-MM-DD (e.g. 2011-05-14)"
                )
            );
        }
    }
    let e = refusal(&good.replace("rate_per_row = 0.02", "rate_per_row = 2.0"));
    assert!(e.contains("signal.dropouts.rate_per_row = 2"), "{e}");
}

#[test]
fn schemas_describe_the_files() {
    let schemas = soilbin_sim::json_schemas();
    let names: Vec<&str> = schemas.iter().map(|(n, _)| *n).collect();
    assert_eq!(names, ["campaign.schema.json", "truth.schema.json"]);
    let campaign = serde_json::to_value(&schemas[0].1).unwrap();
    assert_eq!(campaign["additionalProperties"], serde_json::json!(false));
    let props = campaign["properties"].as_object().unwrap();
    for k in [
        "wheel",
        "soil_states",
        "stress",
        "effects",
        "design",
        "variability",
        "signal",
    ] {
        assert!(props.contains_key(k), "{k}");
    }
    let truth = serde_json::to_value(&schemas[1].1).unwrap();
    let run = &truth["$defs"]["RunTruth"]["properties"];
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
        "soil",
    ] {
        assert!(run.get(k).is_some(), "truth run field {k}");
    }
}
