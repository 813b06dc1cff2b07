//! End-to-end tests of `soilbin report` and `soilbin demo`, and the staleness check of the
//! committed example in reports/example (the report of the example batches in datasets/).
//! Regenerate the example with `SOILBIN_BLESS=1 cargo test --test cli report::`.
//!
//! The PDF checks need poppler-utils (pdfinfo, pdftotext); without them they fail and say so.

#![allow(clippy::unwrap_used)] // test helpers outside #[test] fns

use std::path::{Path, PathBuf};
use std::process::Command;

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../..")
        .canonicalize()
        .unwrap()
}

struct Run {
    ok: bool,
    stdout: String,
    stderr: String,
}

/// Run soilbin from the repository root (so paths in the report are relative to it).
fn soilbin(args: &[&str]) -> Run {
    let o = Command::new(env!("CARGO_BIN_EXE_soilbin"))
        .current_dir(root())
        .args(args)
        .output()
        .expect("run soilbin");
    Run {
        ok: o.status.success(),
        stdout: String::from_utf8_lossy(&o.stdout).into_owned(),
        stderr: String::from_utf8_lossy(&o.stderr).into_owned(),
    }
}

fn poppler(tool: &str, args: &[&str]) -> String {
    let out = Command::new(tool).args(args).output().unwrap_or_else(|e| {
        panic!("cannot run {tool} ({e}): install poppler-utils (apt-get install -y poppler-utils)")
    });
    assert!(
        out.status.success(),
        "{tool} {args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8_lossy(&out.stdout).into_owned()
}

fn pages(pdf: &Path) -> usize {
    poppler("pdfinfo", &[pdf.to_str().unwrap()])
        .lines()
        .find_map(|l| l.strip_prefix("Pages:"))
        .and_then(|v| v.trim().parse().ok())
        .expect("pdfinfo gives Pages")
}

/// Checks every report folder must pass: pages, text layer, SVGs, HTML, summary.
fn check_report(dir: &Path) -> serde_json::Value {
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap();
    let pdf = dir.join("report.pdf");
    let n = pages(&pdf);
    assert_eq!(
        n as u64,
        summary["pages"].as_u64().unwrap(),
        "pages of report.pdf vs summary.json"
    );
    let text = poppler("pdftotext", &[pdf.to_str().unwrap(), "-"]);
    for h in [
        "Wheel",
        "Soil",
        "Quantity",
        "Runs",
        "Classical mean / worst",
        "Model mean / worst",
        "Corrected mean / worst",
    ] {
        assert!(
            text.contains(h),
            "PDF text lacks the error-table header {h:?}"
        );
    }
    assert!(text.contains("Error table") && text.contains(soilbin_report::document::APPENDIX));
    // The results come before the provenance appendix.
    assert!(text.find("Error table") < text.find(soilbin_report::document::APPENDIX));
    let html = std::fs::read_to_string(dir.join("report.html")).unwrap();
    assert!(
        !html.contains("<script") && !html.contains("<link"),
        "report.html loads nothing"
    );
    let figures = summary["figures"].as_array().unwrap();
    assert!(!figures.is_empty());
    let mut on_disk: Vec<String> = std::fs::read_dir(dir.join("figures"))
        .unwrap()
        .map(|e| e.unwrap().file_name().into_string().unwrap())
        .collect();
    on_disk.sort();
    let mut listed: Vec<String> = figures
        .iter()
        .map(|f| {
            f["file"]
                .as_str()
                .unwrap()
                .trim_start_matches("figures/")
                .to_string()
        })
        .collect();
    listed.sort();
    assert_eq!(on_disk, listed, "figures/ holds exactly the listed figures");
    for f in figures {
        let title = f["title"].as_str().unwrap();
        let svg = std::fs::read_to_string(dir.join(f["file"].as_str().unwrap())).unwrap();
        let (w, h) = soilbin_report::parse_svg(&svg).unwrap_or_else(|e| panic!("{title}: {e}"));
        assert!(w >= 400.0 && h >= 200.0, "{title}: {w} x {h}");
        assert!(
            text.contains(title),
            "PDF text lacks the figure title {title:?}"
        );
        let page = f["page"].as_u64().unwrap().to_string();
        let on_page = poppler(
            "pdftotext",
            &["-f", &page, "-l", &page, pdf.to_str().unwrap(), "-"],
        );
        assert!(on_page.contains(title), "{title:?} is not on page {page}");
        assert!(
            html.contains(svg.trim()),
            "report.html does not embed {title:?}"
        );
    }
    summary
}

/// The θv section of the example report: its three figures after the stress figures, its
/// heading and table in the PDF, and summary.json's numbers consistent with one another and
/// with the physics they claim.
fn check_theta_v(dir: &Path, summary: &serde_json::Value) {
    let t = &summary["theta_v"];
    let runs = t["runs"].as_array().unwrap();
    assert_eq!(runs.len(), 60, "every example run has a measured sinkage");
    let f = |v: &serde_json::Value, k: &str| v[k].as_f64().unwrap_or_else(|| panic!("{k}: {v}"));
    let (mut inside, mut outside) = (0, 0);
    for r in runs {
        let (theta_v, theta1) = (f(r, "theta_v_rad"), f(r, "entry_angle_rad"));
        assert!((theta_v - (1.0 - f(r, "slip")).acos()).abs() < 1e-12, "{r}");
        assert_eq!(r["theta_v_in_contact"], theta_v <= theta1, "{r}");
        if theta_v <= theta1 {
            inside += 1;
        } else {
            outside += 1;
            // θv beyond the entry angle: no contact above it (the wedge alone, here ~0).
            assert!(f(r, "drawbar_above_n").abs() < 1e-6, "{r}");
        }
    }
    assert!(
        inside > 0 && outside > 0,
        "{inside} inside, {outside} outside"
    );
    let minima = t["minima"].as_array().unwrap();
    // Natural soil: 4 wheels × 3 loads × 3 speeds; loose: 2 wheels × 2 loads × 2 speeds.
    assert_eq!(minima.len(), 4 * 3 * 3 + 2 * 2 * 2);
    assert_eq!(
        minima
            .iter()
            .map(|m| m["runs"].as_u64().unwrap())
            .sum::<u64>(),
        60
    );
    for m in minima {
        let (lo, hi, slip) = (f(m, "slip_lo"), f(m, "slip_hi"), f(m, "slip"));
        assert!(lo <= slip && slip <= hi, "{m}");
        let end = (slip - lo).abs() < 1e-12 || (slip - hi).abs() < 1e-12;
        assert_eq!(m["at_range_end"], end, "{m}");
        assert!(
            (f(m, "margin_rad") - (f(m, "entry_angle_rad") - f(m, "theta_v_rad"))).abs() < 1e-12
        );
        if let Some(x) = m["exit_slip"].as_f64() {
            assert!(lo < x && x < hi, "{m}");
        }
    }
    // A heavier load sinks the wheel deeper, so θv leaves the contact at a larger slip: for
    // every wheel, soil state and speed, the exit slip rises with the load.
    let mut by: std::collections::BTreeMap<(String, String, i64), Vec<(f64, f64)>> =
        std::collections::BTreeMap::new();
    for m in minima {
        if let Some(x) = m["exit_slip"].as_f64() {
            by.entry((
                m["wheel"].as_str().unwrap().to_string(),
                m["soil_state"].as_str().unwrap().to_string(),
                (f(m, "speed_m_s") * 1e4).round() as i64,
            ))
            .or_default()
            .push((f(m, "load_n"), x));
        }
    }
    assert!(by.values().any(|v| v.len() >= 2));
    for (k, mut v) in by {
        v.sort_by(|a, b| a.0.total_cmp(&b.0));
        assert!(v.windows(2).all(|w| w[1].1 > w[0].1), "{k:?}: {v:?}");
    }
    // The figures, in the section's order after the stress figures, and the section's text.
    let ids: Vec<&str> = summary["figures"]
        .as_array()
        .unwrap()
        .iter()
        .map(|f| f["id"].as_str().unwrap())
        .collect();
    let at = |id: &str| {
        ids.iter()
            .position(|i| *i == id)
            .unwrap_or_else(|| panic!("{id}"))
    };
    assert!(at("stress-study") < at("theta-v-contact"));
    assert!(
        at("theta-v-contact") < at("theta-v-split") && at("theta-v-split") < at("theta-v-minimum")
    );
    assert!(at("theta-v-minimum") < at("sensitivity"));
    let text = poppler(
        "pdftotext",
        &[dir.join("report.pdf").to_str().unwrap(), "-"],
    );
    for s in [
        "θv analysis",
        "Slip of smallest margin",
        "θv leaves contact at slip",
    ] {
        assert!(text.contains(s), "PDF text lacks {s:?}");
    }
    // The contact figure draws a θ1 curve per load and θv in every panel (6 wheel × states).
    let svg = std::fs::read_to_string(dir.join("figures/theta-v-contact.svg")).unwrap();
    let curves = svg.matches("class=\"curve\"").count();
    assert!(curves >= 6 + 6 * 2, "{curves} curves");
}

fn ingest(catalog: &Path) {
    let run = soilbin(&[
        "ingest",
        "datasets/2011-05-natural",
        "datasets/2011-06-loose",
        "--catalog",
        catalog.to_str().unwrap(),
    ]);
    assert!(run.ok, "{}", run.stderr);
}

#[test]
fn report_of_the_example_batches_is_complete_and_the_committed_example_is_fresh() {
    let tmp = tempfile::tempdir().unwrap();
    let catalog = tmp.path().join("catalog");
    let out = tmp.path().join("report");
    ingest(&catalog);
    let disc = tmp.path().join("discovery");
    let cat = catalog.to_str().unwrap();
    let run = soilbin(&[
        "discover",
        "--catalog",
        cat,
        "--out",
        disc.to_str().unwrap(),
    ]);
    assert!(run.ok, "{}", run.stderr);
    let (disc, out_s) = (disc.to_str().unwrap(), out.to_str().unwrap());
    let run = soilbin(&[
        "report",
        "--catalog",
        cat,
        "--discovery",
        disc,
        "--out",
        out_s,
    ]);
    assert!(run.ok, "{}", run.stderr);
    assert!(run.stdout.contains("report: 60 runs"), "{}", run.stdout);
    assert!(
        run.stdout.contains("fitting"),
        "without --fit the report fits: {}",
        run.stdout
    );
    let summary = check_report(&out);
    assert_eq!(summary["runs"], 60);
    let batches: Vec<&str> = summary["batches"]
        .as_array()
        .unwrap()
        .iter()
        .map(|b| b["name"].as_str().unwrap())
        .collect();
    assert_eq!(batches, ["2011-05-natural", "2011-06-loose"]);
    // The classical predictions exist for every run: the error table has both soil states.
    let rows = summary["error_table"].as_array().unwrap();
    assert!(
        rows.iter().any(|r| r["soil_state"] == "loose")
            && rows.iter().any(|r| r["soil_state"] == "natural")
    );
    assert!(
        rows.iter()
            .all(|r| r["classical_mean"].is_number() && r["corrected_mean"].is_number()),
        "{rows:?}"
    );
    assert_eq!(summary["discovery_included"], true);
    check_theta_v(&out, &summary);

    // The committed example is what this code writes now, compared by meaning: the named
    // effects, the classical model, the error table to 3 significant figures, the figures' ids
    // and titles, and the PDF's text with every decimal number to 3 significant figures.
    let example = root().join("reports/example");
    let snapshot = semantic_snapshot(&out, disc);
    if std::env::var_os("SOILBIN_BLESS").is_some() {
        let _ = std::fs::remove_dir_all(&example);
        std::fs::create_dir_all(example.join("figures")).unwrap();
        for f in ["report.pdf", "report.html", "summary.json"] {
            std::fs::copy(out.join(f), example.join(f)).unwrap();
        }
        std::fs::copy(
            Path::new(disc).join("discovery.json"),
            example.join("discovery.json"),
        )
        .unwrap();
        for e in std::fs::read_dir(out.join("figures")).unwrap() {
            let e = e.unwrap();
            std::fs::copy(e.path(), example.join("figures").join(e.file_name())).unwrap();
        }
        std::fs::write(example.join("snapshot.txt"), &snapshot).unwrap();
        return;
    }
    let committed = std::fs::read_to_string(example.join("snapshot.txt")).unwrap_or_default();
    if committed != snapshot {
        let diff: Vec<String> = committed
            .lines()
            .zip(snapshot.lines())
            .filter(|(a, b)| a != b)
            .take(8)
            .map(|(a, b)| format!("  committed: {a}\n  now:       {b}"))
            .collect();
        panic!(
            "reports/example/snapshot.txt is stale ({} lines committed, {} now); first differences:\n{}\nregenerate with SOILBIN_BLESS=1 cargo test --test cli report::",
            committed.lines().count(),
            snapshot.lines().count(),
            diff.join("\n")
        );
    }
}

/// Decimal numbers in `text` (those with a point or an exponent) to 3 significant figures;
/// integers (counts, years, ids) as they are.
fn round_numbers(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    let b = text.as_bytes();
    let mut i = 0;
    while i < b.len() {
        let starts = b[i].is_ascii_digit() && (i == 0 || !(b[i - 1].is_ascii_alphanumeric()));
        if !starts {
            out.push(text[i..].chars().next().unwrap());
            i += text[i..].chars().next().unwrap().len_utf8();
            continue;
        }
        let mut j = i;
        while j < b.len() && b[j].is_ascii_digit() {
            j += 1;
        }
        let mut decimal = false;
        if j + 1 < b.len() && b[j] == b'.' && b[j + 1].is_ascii_digit() {
            decimal = true;
            j += 1;
            while j < b.len() && b[j].is_ascii_digit() {
                j += 1;
            }
        }
        if j + 1 < b.len() && (b[j] == b'e' || b[j] == b'E') {
            let k = if b[j + 1] == b'-' || b[j + 1] == b'+' {
                j + 2
            } else {
                j + 1
            };
            if k < b.len() && b[k].is_ascii_digit() {
                decimal = true;
                j = k;
                while j < b.len() && b[j].is_ascii_digit() {
                    j += 1;
                }
            }
        }
        // A dotted version or date-like word (0.1.0) is not a number.
        if j + 1 < b.len() && b[j] == b'.' && b[j + 1].is_ascii_digit() {
            while j < b.len() && (b[j].is_ascii_digit() || b[j] == b'.') {
                j += 1;
            }
            decimal = false;
        }
        let word = &text[i..j];
        match (decimal, word.parse::<f64>()) {
            (true, Ok(v)) => out.push_str(&sig3(v)),
            _ => out.push_str(word),
        }
        i = j;
    }
    out
}

fn sig3(v: f64) -> String {
    if v == 0.0 || !v.is_finite() {
        return format!("{v}");
    }
    let mag = v.abs().log10().floor() as i32;
    let d = (2 - mag).max(0) as usize;
    let s = format!("{v:.d$}");
    // Rounding can carry into a new digit (9.996 → "10.00"): one decimal fewer keeps 3 figures.
    match s.parse::<f64>() {
        Ok(x) if d > 0 && x.abs() >= 10f64.powi(mag + 1) => format!("{v:.*}", d - 1),
        _ => s,
    }
}

/// The semantic snapshot of a report folder and the discovery it shows.
fn semantic_snapshot(out: &Path, disc: &str) -> String {
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    let discovery: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(Path::new(disc).join("discovery.json")).unwrap(),
    )
    .unwrap();
    let mut s = String::from(
        "# The example report by meaning (regenerate: SOILBIN_BLESS=1 cargo test --test cli report::)\n",
    );
    s.push_str(&format!("named effects: {}\n", discovery["named_effects"]));
    let c = &summary["classical"];
    s.push_str(&format!(
        "classical: a0 = {}, a1 = {}, runs {}\n",
        sig3(c["a0"].as_f64().unwrap()),
        sig3(c["a1"].as_f64().unwrap()),
        c["runs"]
    ));
    s.push_str("error table (mean, worst of classical, model, corrected):\n");
    let v = |x: &serde_json::Value| x.as_f64().map_or("-".to_string(), sig3);
    for r in summary["error_table"].as_array().unwrap() {
        s.push_str(&format!(
            "  {} {} {} runs {}: {} {} | {} {} | {} {}\n",
            r["wheel"].as_str().unwrap(),
            r["soil_state"].as_str().unwrap(),
            r["quantity"].as_str().unwrap(),
            r["runs"],
            v(&r["classical_mean"]),
            v(&r["classical_worst"]),
            v(&r["model_mean"]),
            v(&r["model_worst"]),
            v(&r["corrected_mean"]),
            v(&r["corrected_worst"]),
        ));
    }
    s.push_str("figures:\n");
    for f in summary["figures"].as_array().unwrap() {
        s.push_str(&format!(
            "  {} (page {}): {}\n",
            f["id"].as_str().unwrap(),
            f["page"],
            f["title"].as_str().unwrap()
        ));
    }
    s.push_str("pdf text:\n");
    let text = poppler(
        "pdftotext",
        &[out.join("report.pdf").to_str().unwrap(), "-"],
    );
    for line in text.lines() {
        let line = line.trim_end();
        if !line.is_empty() {
            s.push_str(&round_numbers(line));
            s.push('\n');
        }
    }
    s
}

#[test]
fn numbers_round_to_three_figures_and_integers_stay() {
    assert_eq!(
        round_numbers(
            "a0 = 0.412345, 2011-05-natural, 60 runs, 1.2345e-5 m, 9.996 N, soilbin 0.1.0"
        ),
        "a0 = 0.412, 2011-05-natural, 60 runs, 0.0000123 m, 10.0 N, soilbin 0.1.0"
    );
    assert_eq!(sig3(123.456), "123");
    assert_eq!(sig3(-0.0012345), "-0.00123");
}

#[test]
fn report_of_one_batch_leaves_the_other_out() {
    let tmp = tempfile::tempdir().unwrap();
    let catalog = tmp.path().join("catalog");
    let out = tmp.path().join("report");
    ingest(&catalog);
    let run = soilbin(&[
        "report",
        "--catalog",
        catalog.to_str().unwrap(),
        "--batch",
        "2011-06-loose",
        "--out",
        out.to_str().unwrap(),
        "--quiet",
    ]);
    assert!(run.ok, "{}", run.stderr);
    assert!(
        run.stdout.is_empty(),
        "--quiet prints nothing: {}",
        run.stdout
    );
    let summary = check_report(&out);
    assert_eq!(summary["runs"], 12);
    assert!(
        summary["error_table"]
            .as_array()
            .unwrap()
            .iter()
            .all(|r| r["soil_state"] == "loose")
    );
    // Without --discovery the report says the section is left out.
    assert_eq!(summary["discovery_included"], false);
    let text = poppler(
        "pdftotext",
        &[out.join("report.pdf").to_str().unwrap(), "-"],
    );
    assert!(text.contains("No discovery was given"));
}

#[test]
fn report_refuses_a_missing_catalog_and_a_missing_discovery() {
    let tmp = tempfile::tempdir().unwrap();
    let missing = tmp.path().join("no-such-catalog");
    let run = soilbin(&[
        "report",
        "--catalog",
        missing.to_str().unwrap(),
        "--out",
        tmp.path().join("r").to_str().unwrap(),
    ]);
    assert!(!run.ok);
    assert!(run.stderr.contains("no-such-catalog"), "{}", run.stderr);
    let catalog = tmp.path().join("catalog");
    ingest(&catalog);
    let run = soilbin(&[
        "report",
        "--catalog",
        catalog.to_str().unwrap(),
        "--discovery",
        tmp.path().join("no-discovery").to_str().unwrap(),
        "--out",
        tmp.path().join("r").to_str().unwrap(),
    ]);
    assert!(!run.ok);
    assert!(run.stderr.contains("discovery.json"), "{}", run.stderr);
    // A fit file that is not JSON: the refusal names the file, line and column.
    let bad = tmp.path().join("fit.json");
    std::fs::write(&bad, "{\n  \"soils\": oops\n}\n").unwrap();
    let run = soilbin(&[
        "report",
        "--catalog",
        catalog.to_str().unwrap(),
        "--fit",
        bad.to_str().unwrap(),
        "--out",
        tmp.path().join("r").to_str().unwrap(),
    ]);
    assert!(!run.ok);
    assert!(run.stderr.contains("fit.json:2:"), "{}", run.stderr);
    assert!(
        !tmp.path().join("r/report.pdf").exists(),
        "nothing written on a refusal"
    );
}

/// The demo campaign cut down to 4 wheels × 2 states × 1 load × 3 slips = 24 runs.
fn small_campaign(dir: &Path) -> PathBuf {
    let text = std::fs::read_to_string(root().join("datasets/campaigns/demo.toml")).unwrap();
    let small = text
        .replace("loads_N = [30.0, 60.0, 90.0]", "loads_N = [60.0]")
        .replace(
            "slips = [0.05, 0.15, 0.3, 0.45, 0.6]",
            "slips = [0.1, 0.3, 0.5]",
        );
    assert_ne!(
        small, text,
        "the demo campaign's design lines changed: update this test"
    );
    let path = dir.join("small.toml");
    std::fs::write(&path, small).unwrap();
    path
}

#[test]
fn demo_runs_end_to_end_on_a_small_campaign() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("demo");
    let config = small_campaign(tmp.path());
    let (config, out_s) = (config.to_str().unwrap(), out.to_str().unwrap());
    let run = soilbin(&["demo", "--config", config, "--out", out_s]);
    assert!(run.ok, "{}", run.stderr);
    for stage in [
        "1/5 simulate: 24 runs",
        "2/5 ingest: 24 runs",
        "3/5 fit: effects [",
        "4/5 discover: done",
        "5/5 report:",
        "demo done",
    ] {
        assert!(
            run.stdout.contains(stage),
            "demo output lacks {stage:?}: {}",
            run.stdout
        );
    }
    let summary = check_report(&out);
    assert_eq!(summary["runs"], 24);
    for f in [
        "truth.json",
        "catalog/manifest.json",
        "fit.json",
        "discovery/discovery.json",
    ] {
        assert!(out.join(f).exists(), "demo wrote no {f}");
    }
    assert_eq!(summary["discovery_included"], true);
    let rows = summary["error_table"].as_array().unwrap();
    assert!(
        rows.iter().all(|r| r["corrected_mean"].is_number()),
        "{rows:?}"
    );
    // A second run replaces the first (fresh batch, re-ingest, same report).
    let again = soilbin(&["demo", "--config", config, "--out", out_s, "--quiet"]);
    assert!(again.ok, "{}", again.stderr);
    assert!(again.stdout.is_empty(), "--quiet: {}", again.stdout);
    let summary2: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary, summary2, "the demo is deterministic");
}

#[test]
fn report_with_a_fit_file_and_a_discovery_shows_both() {
    let tmp = tempfile::tempdir().unwrap();
    let catalog = tmp.path().join("catalog");
    ingest(&catalog);
    let cat = catalog.to_str().unwrap();
    let fit = tmp.path().join("fit.json");
    let run = soilbin(&["fit", "--catalog", cat, "--out", fit.to_str().unwrap()]);
    assert!(run.ok, "{}", run.stderr);
    let disc = tmp.path().join("discovery");
    let run = soilbin(&[
        "discover",
        "--catalog",
        cat,
        "--outer-folds",
        "0",
        "--out",
        disc.to_str().unwrap(),
    ]);
    assert!(run.ok, "{}", run.stderr);
    let out = tmp.path().join("report");
    let run = soilbin(&[
        "report",
        "--catalog",
        cat,
        "--fit",
        fit.to_str().unwrap(),
        "--discovery",
        disc.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(run.ok, "{}", run.stderr);
    assert!(
        !run.stdout.contains("fitting"),
        "a given fit is not redone: {}",
        run.stdout
    );
    let summary = check_report(&out);
    assert_eq!(summary["discovery_included"], true);
    // The discovery's steps, in its order, with the baseline first.
    let discovery: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(disc.join("discovery.json")).unwrap())
            .unwrap();
    let named: Vec<String> = discovery["named_effects"]
        .as_array()
        .unwrap()
        .iter()
        .map(|e| format!("+ {}", e.as_str().unwrap()))
        .collect();
    let steps: Vec<String> = summary["discovery_steps"]
        .as_array()
        .unwrap()
        .iter()
        .map(|s| s["label"].as_str().unwrap().to_string())
        .collect();
    assert_eq!(steps[1..], named[..], "{steps:?}");
    assert_eq!(
        summary["discovery_steps"][0]["gap"],
        discovery["baseline"]["gap"]["combined"]
    );
    let ids: Vec<&str> = summary["figures"]
        .as_array()
        .unwrap()
        .iter()
        .map(|f| f["id"].as_str().unwrap())
        .collect();
    assert!(ids.contains(&"discovery-gap"));
    assert_eq!(
        ids.iter()
            .filter(|i| i.starts_with("discovery-residuals-"))
            .count(),
        named.len()
    );
    // Corrected predictions from the fit file: the corrected error is below the classical one
    // for sinkage on every wheel × state.
    for r in summary["error_table"].as_array().unwrap() {
        assert!(r["corrected_mean"].is_number(), "{r}");
        if r["quantity"] == "sinkage" {
            assert!(
                r["corrected_mean"].as_f64() < r["classical_mean"].as_f64(),
                "{r}"
            );
        }
    }
    // The fit's coefficients are in the coefficient table.
    assert!(
        summary["coefficients"]
            .as_array()
            .unwrap()
            .iter()
            .any(|c| c["name"] == "slip_sinkage.n1")
    );
    // For the same runs the report's error table is the fit file's, value for value: one
    // definition of "classical", one error-table rule.
    let fit_file: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&fit).unwrap()).unwrap();
    let theirs = fit_file["fit"]["error_tables"].as_array().unwrap();
    let ours = summary["error_table"].as_array().unwrap();
    assert_eq!(ours.len(), theirs.len());
    let label = |q: &str| {
        match q {
            "drawbar" => "drawbar pull",
            "rolling_resistance" => "rolling resistance",
            other => other,
        }
        .to_string()
    };
    for (a, b) in ours.iter().zip(theirs) {
        assert_eq!(a["wheel"], b["wheel"]);
        assert_eq!(a["soil_state"], b["soil_state"]);
        assert_eq!(
            a["quantity"].as_str().unwrap(),
            label(b["quantity"].as_str().unwrap())
        );
        for k in [
            "runs",
            "relative_to_load",
            "classical_mean",
            "classical_worst",
            "model_mean",
            "model_worst",
            "corrected_mean",
            "corrected_worst",
        ] {
            let (x, y) = (&a[k], &b[k]);
            assert!(
                x == y || (x.is_null() && y.is_null()),
                "{} {} {}: {k} report {x} vs fit {y}",
                a["wheel"],
                a["soil_state"],
                a["quantity"]
            );
        }
    }
    assert_eq!(
        summary["classical"]["a0"],
        fit_file["fit"]["classical"]["a0"]
    );
    // A figure of one name is one figure: discover's SVGs and the report's are the same bytes.
    for e in std::fs::read_dir(&disc).unwrap() {
        let path = e.unwrap().path();
        if path.extension().is_some_and(|x| x == "svg") {
            let theirs = std::fs::read(&path).unwrap();
            let ours = std::fs::read(out.join("figures").join(path.file_name().unwrap())).unwrap();
            assert!(ours == theirs, "{} differs", path.display());
        }
    }
}

/// PDF text with its line breaks and runs of spaces as single spaces (captions wrap).
fn flat_text(pdf: &Path) -> String {
    poppler("pdftotext", &[pdf.to_str().unwrap(), "-"])
        .split_whitespace()
        .collect::<Vec<_>>()
        .join(" ")
}

#[test]
fn report_draws_prediction_bands_with_a_fit_record_and_says_when_there_are_none() {
    let tmp = tempfile::tempdir().unwrap();
    let catalog = tmp.path().join("catalog");
    ingest(&catalog);
    let cat = catalog.to_str().unwrap();
    let fit = tmp.path().join("fit.json");
    let run = soilbin(&["fit", "--catalog", cat, "--out", fit.to_str().unwrap()]);
    assert!(run.ok, "{}", run.stderr);
    let band = "95 % prediction band: parameter uncertainty (delta method) plus the run-to-run \
                scatter the fit measured";
    // The numbers of the band are checked against `soilbin predict` in soilbin-workflow
    // (report::tests); here, what the documents say, with and without a fit record.
    let report = |model: &Path, out: &Path| {
        let run = soilbin(&[
            "report",
            "--catalog",
            cat,
            "--fit",
            model.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ]);
        assert!(run.ok, "{}", run.stderr);
        let summary = check_report(out);
        let slip_figures = summary["figures"]
            .as_array()
            .unwrap()
            .iter()
            .filter(|f| f["id"].as_str().unwrap().starts_with("slip-"))
            .count();
        assert!(slip_figures > 0);
        (run.stdout, slip_figures)
    };
    let with = tmp.path().join("with");
    let (stdout, slip_figures) = report(&fit, &with);
    assert!(!stdout.contains("No prediction bands"), "{stdout}");
    let text = flat_text(&with.join("report.pdf"));
    // The gravity the predictions were made at: batch.toml's, as the catalog recorded it.
    let g = soilbin_ingest::catalog::CatalogReader::open(&tmp.path().join("catalog"))
        .unwrap()
        .load(&[])
        .unwrap()
        .trials[0]
        .gravity_m_s2;
    assert!(
        text.contains(&format!(
            "Predictions at {g} m/s², the gravity the runs were taken at"
        )),
        "{text}"
    );
    // Tractive efficiency: the report's table is the fit file's, row for row, and the PDF
    // has it in efficiency points.
    assert!(text.contains("Tractive efficiency") && text.contains("efficiency points"));
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(with.join("summary.json")).unwrap()).unwrap();
    let file: soilbin_model::ModelFile =
        serde_json::from_str(&std::fs::read_to_string(&fit).unwrap()).unwrap();
    let rec = file.fit.unwrap();
    let shown = summary["efficiency_table"].as_array().unwrap();
    assert_eq!(shown.len(), rec.efficiency_errors.len());
    assert!(!shown.is_empty());
    for (s, r) in shown.iter().zip(&rec.efficiency_errors) {
        assert_eq!(s["wheel"], r.wheel.as_str());
        assert_eq!(s["runs"], r.runs);
        let close = |a: &serde_json::Value, b: Option<f64>| match b {
            Some(b) => assert!((a.as_f64().unwrap() - b).abs() <= 1e-12, "{a} {b}"),
            None => assert!(a.is_null(), "{a}"),
        };
        close(&s["classical_mean"], r.classical_mean);
        close(&s["corrected_worst"], r.corrected_worst);
    }
    // Each slip figure's caption, and the section's opening paragraph with what Σ is.
    assert_eq!(text.matches(band).count(), slip_figures + 1, "{text}");
    assert!(
        text.contains("Σ: the `effects` problem's covariance"),
        "{text}"
    );
    let html = std::fs::read_to_string(with.join("report.html")).unwrap();
    assert!(html.contains(band));

    // The same fit file without its fit record: the curves are drawn, without bands, and the
    // captions and the notes say why.
    let mut file: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&fit).unwrap()).unwrap();
    file.as_object_mut().unwrap().remove("fit");
    let bare = tmp.path().join("model.json");
    std::fs::write(&bare, serde_json::to_string_pretty(&file).unwrap()).unwrap();
    let without = tmp.path().join("without");
    let (stdout, _) = report(&bare, &without);
    assert!(
        stdout.contains(
            "note: No prediction bands on the curves against slip: the model file has no fit record"
        ),
        "{stdout}"
    );
    let text = flat_text(&without.join("report.pdf"));
    assert!(!text.contains(band), "{text}");
    assert!(
        text.contains("No prediction band: the model file has no fit record"),
        "{text}"
    );
}

#[test]
fn a_fit_or_discovery_of_other_runs_is_refused_naming_them() {
    let tmp = tempfile::tempdir().unwrap();
    let catalog = tmp.path().join("catalog");
    ingest(&catalog);
    let cat = catalog.to_str().unwrap();
    // Fitted and discovered on the natural batch only.
    let fit = tmp.path().join("fit.json");
    let disc = tmp.path().join("disc");
    let run = soilbin(&[
        "fit",
        "--catalog",
        cat,
        "--batch",
        "2011-05-natural",
        "--no-corrections",
        "--out",
        fit.to_str().unwrap(),
    ]);
    assert!(run.ok, "{}", run.stderr);
    let run = soilbin(&[
        "discover",
        "--catalog",
        cat,
        "--batch",
        "2011-05-natural",
        "--outer-folds",
        "0",
        "--out",
        disc.to_str().unwrap(),
    ]);
    assert!(run.ok, "{}", run.stderr);
    let out = tmp.path().join("r");
    // The report of both batches with that fit: refused, naming both selections.
    let run = soilbin(&[
        "report",
        "--catalog",
        cat,
        "--fit",
        fit.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(!run.ok);
    assert!(
        run.stderr.contains("fit.json")
            && run.stderr.contains("fitted on batches 2011-05-natural but the report's selection is 2011-05-natural, 2011-06-loose"),
        "{}",
        run.stderr
    );
    // With that discovery: refused before any fit is made for the report.
    let run = soilbin(&[
        "report",
        "--catalog",
        cat,
        "--discovery",
        disc.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(!run.ok);
    assert!(
        run.stderr
            .contains("discovery.json: made from 48 runs, the report's selection has 60"),
        "{}",
        run.stderr
    );
    assert!(!out.join("report.pdf").exists());
    // The same selection is accepted.
    let run = soilbin(&[
        "report",
        "--catalog",
        cat,
        "--batch",
        "2011-05-natural",
        "--fit",
        fit.to_str().unwrap(),
        "--discovery",
        disc.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(run.ok, "{}", run.stderr);

    // The same batch name and runs, but a file that changed since the fit (here batch.toml,
    // edited by a comment): the fit and the discovery record every file's SHA-256, so both are
    // refused, naming the file and both hashes (read back through the library).
    let edited = tmp.path().join("2011-05-natural");
    crate::common::copy_dir(&root().join("datasets/2011-05-natural"), &edited);
    let toml = edited.join("batch.toml");
    let text = std::fs::read_to_string(&toml).unwrap();
    std::fs::write(&toml, format!("{text}# edited after the fit\n")).unwrap();
    let catalog2 = tmp.path().join("catalog2");
    let run = soilbin(&[
        "ingest",
        edited.to_str().unwrap(),
        "--catalog",
        catalog2.to_str().unwrap(),
    ]);
    assert!(run.ok, "{}", run.stderr);
    let sha = |cat: &Path| {
        let data = soilbin_ingest::catalog::CatalogReader::open(cat)
            .unwrap()
            .load(&["2011-05-natural".to_string()])
            .unwrap();
        data.batches[0]
            .files
            .iter()
            .find(|f| f.path == "batch.toml")
            .unwrap()
            .sha256
            .clone()
    };
    let (then, now) = (sha(&catalog), sha(&catalog2));
    assert_ne!(then, now);
    for (flag, path, what) in [
        ("--fit", fit.clone(), "the fit"),
        ("--discovery", disc.clone(), "the discovery"),
    ] {
        let run = soilbin(&[
            "report",
            "--catalog",
            catalog2.to_str().unwrap(),
            flag,
            path.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ]);
        assert!(!run.ok, "{flag}");
        assert!(
            run.stderr.contains(&format!(
                "{what} was made from batch.toml of batch 2011-05-natural with sha256 {then}; the catalog now holds sha256 {now}"
            )),
            "{}",
            run.stderr
        );
    }
}

/// A CSV written by soilbin (no quoted cells) as header → column index and rows.
fn read_csv(path: &Path) -> (Vec<String>, Vec<Vec<String>>) {
    let text = std::fs::read_to_string(path).unwrap();
    let mut lines = text.lines();
    let header = lines.next().unwrap().split(',').map(String::from).collect();
    let rows = lines
        .map(|l| l.split(',').map(String::from).collect())
        .collect();
    (header, rows)
}

fn cell<'a>(header: &[String], row: &'a [String], name: &str) -> &'a str {
    let i = header
        .iter()
        .position(|h| h == name)
        .unwrap_or_else(|| panic!("no column {name} in {header:?}"));
    &row[i]
}

/// The points of every `<polyline class="curve">` of an SVG.
fn svg_curves(svg: &str) -> Vec<Vec<(f64, f64)>> {
    svg.split("<polyline class=\"curve\"")
        .skip(1)
        .map(|part| {
            let pts = part
                .split("points=\"")
                .nth(1)
                .unwrap()
                .split('"')
                .next()
                .unwrap();
            pts.split(' ')
                .map(|xy| {
                    let (x, y) = xy.split_once(',').unwrap();
                    (x.parse().unwrap(), y.parse().unwrap())
                })
                .collect()
        })
        .collect()
}

/// The text elements of an SVG.
fn svg_texts(svg: &str) -> Vec<String> {
    svg.split("<text")
        .skip(1)
        .filter_map(|t| {
            let open = t.find('>')?;
            let close = t.find("</text>")?;
            Some(t[open + 1..close].trim().to_string())
        })
        .collect()
}

/// Issue 17, items 9 and 10: what the figures and the PDF of the example batches show, checked
/// against independent computations from `soilbin trials`, `soilbin predict` and the manifest.
#[test]
fn report_figures_and_pdf_show_what_they_claim() {
    let tmp = tempfile::tempdir().unwrap();
    let catalog = tmp.path().join("catalog");
    ingest(&catalog);
    let cat = catalog.to_str().unwrap();
    let fit = tmp.path().join("fit.json");
    let run = soilbin(&["fit", "--catalog", cat, "--out", fit.to_str().unwrap()]);
    assert!(run.ok, "{}", run.stderr);
    let out = tmp.path().join("report");
    let run = soilbin(&[
        "report",
        "--catalog",
        cat,
        "--fit",
        fit.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(run.ok, "{}", run.stderr);
    let summary = check_report(&out);
    let trials_csv = tmp.path().join("trials.csv");
    let run = soilbin(&[
        "trials",
        "--catalog",
        cat,
        "--out",
        trials_csv.to_str().unwrap(),
    ]);
    assert!(run.ok, "{}", run.stderr);
    let (th, trials) = read_csv(&trials_csv);
    let num = |row: &[String], name: &str| -> Option<f64> { cell(&th, row, name).parse().ok() };
    let svg =
        |id: &str| std::fs::read_to_string(out.join("figures").join(format!("{id}.svg"))).unwrap();

    // Smooth curves: at least 100 vertices, between whole pixels.
    let curves = svg_curves(&svg("slip-sc-natural"));
    assert!(!curves.is_empty());
    assert!(
        curves.iter().any(|c| c.len() >= 100),
        "{:?}",
        curves.iter().map(Vec::len).collect::<Vec<_>>()
    );
    assert!(
        curves
            .iter()
            .flatten()
            .any(|(x, y)| x.fract() != 0.0 && y.fract() != 0.0),
        "fractional coordinates"
    );

    // RMSE and R² of the corrected sinkage panel: the corrected predictions of `soilbin
    // predict` at the runs' measured points against the measured sinkage, in mm.
    let mut points = String::from(
        "radius_m,width_m,shape,edge_radius_m,lug_count,lug_height_m,lug_thickness_m,soil_state,load_N,slip,speed_mm_s\n",
    );
    for r in &trials {
        let c = |n: &str| cell(&th, r, n).to_string();
        points.push_str(
            &[
                c("radius_m"),
                c("width_m"),
                c("shape"),
                c("edge_radius_m"),
                c("lug_count"),
                c("lug_height_m"),
                c("lug_thickness_m"),
                c("soil_state"),
                c("load_N"),
                c("slip"),
                c("speed_mm_s"),
            ]
            .join(","),
        );
        points.push('\n');
    }
    let points_csv = tmp.path().join("points.csv");
    std::fs::write(&points_csv, points).unwrap();
    let pred_csv = tmp.path().join("pred.csv");
    let run = soilbin(&[
        "predict",
        "--model",
        fit.to_str().unwrap(),
        "--points",
        points_csv.to_str().unwrap(),
        "--out",
        pred_csv.to_str().unwrap(),
    ]);
    assert!(run.ok, "{}", run.stderr);
    let (ph, preds) = read_csv(&pred_csv);
    assert_eq!(preds.len(), trials.len());
    let pairs: Vec<(f64, f64)> = trials
        .iter()
        .zip(&preds)
        .filter_map(|(t, p)| {
            Some((
                num(t, "sinkage_m")? * 1e3,
                cell(&ph, p, "sinkage_corrected_m").parse::<f64>().ok()? * 1e3,
            ))
        })
        .collect();
    assert_eq!(pairs.len(), 60);
    let n = pairs.len() as f64;
    let ss: f64 = pairs.iter().map(|(m, p)| (p - m).powi(2)).sum();
    let mean = pairs.iter().map(|p| p.0).sum::<f64>() / n;
    let tot: f64 = pairs.iter().map(|(m, _)| (m - mean).powi(2)).sum();
    let (rmse, r2) = ((ss / n).sqrt(), 1.0 - ss / tot);
    let texts = svg_texts(&svg("parity-sinkage"));
    let shown: Vec<&String> = texts.iter().filter(|t| t.starts_with("RMSE = ")).collect();
    assert_eq!(shown.len(), 2, "{texts:?}");
    let value = |t: &str, prefix: &str| -> f64 {
        t.strip_prefix(prefix)
            .unwrap()
            .split(' ')
            .next()
            .unwrap()
            .parse()
            .unwrap()
    };
    let printed = value(shown[1], "RMSE = ");
    assert!(
        (printed - rmse).abs() <= 0.006 * rmse,
        "RMSE {printed} vs {rmse}"
    );
    let r2_text = texts
        .iter()
        .filter(|t| t.starts_with("R² = "))
        .nth(1)
        .unwrap();
    assert!(
        (value(r2_text, "R² = ") - r2).abs() <= 0.0015,
        "{r2_text} vs {r2}"
    );
    assert!(r2_text.ends_with("(n = 60)"), "{r2_text}");

    // The efficiency parity panel: measured η against the corrected η = DP·r(1 − s)/T from
    // predict's corrected drawbar pull and torque, runs with a negative value on either side
    // left out; the caption counts the negative measured ones.
    let eff_pairs: Vec<(f64, f64)> = trials
        .iter()
        .zip(&preds)
        .filter_map(|(t, p)| {
            let m = num(t, "efficiency")?;
            let dp = cell(&ph, p, "drawbar_corrected_N").parse::<f64>().ok()?;
            let tq = cell(&ph, p, "torque_corrected_Nm").parse::<f64>().ok()?;
            let (r, s) = (num(t, "radius_m")?, num(t, "slip")?);
            let e = (tq > 0.0).then(|| dp * r * (1.0 - s) / tq)?;
            (m >= 0.0 && e >= 0.0).then_some((m, e))
        })
        .collect();
    let en = eff_pairs.len() as f64;
    let eff_rmse = (eff_pairs.iter().map(|(m, p)| (p - m).powi(2)).sum::<f64>() / en).sqrt();
    let texts = svg_texts(&svg("parity-efficiency"));
    let shown: Vec<&String> = texts.iter().filter(|t| t.starts_with("RMSE = ")).collect();
    assert_eq!(shown.len(), 2, "{texts:?}");
    let printed = value(shown[1], "RMSE = ");
    assert!(
        (printed - eff_rmse).abs() <= 0.006 * eff_rmse,
        "efficiency RMSE {printed} vs {eff_rmse}"
    );
    let r2_eff = texts
        .iter()
        .filter(|t| t.starts_with("R² = "))
        .nth(1)
        .unwrap();
    assert!(
        r2_eff.ends_with(&format!("(n = {})", eff_pairs.len())),
        "{r2_eff}"
    );

    // Tractive efficiency from 0: the caption counts the runs with negative efficiency that
    // its panel leaves out.
    let text = flat_text(&out.join("report.pdf"));
    for (wheel, state) in [("SC", "natural"), ("LD", "loose")] {
        let negative = trials
            .iter()
            .filter(|t| cell(&th, t, "wheel") == wheel && cell(&th, t, "soil_state") == state)
            .filter(|t| num(t, "efficiency").is_some_and(|e| e < 0.0))
            .count();
        let caption = text
            .split(&format!(
                "Wheel {wheel}, {state} soil: mean of the replicates"
            ))
            .nth(1)
            .unwrap();
        let says = match negative {
            1 => "1 run with negative measured efficiency is left out".to_string(),
            k => format!("{k} runs with negative measured efficiency are left out"),
        };
        assert!(
            caption[..1200.min(caption.len())].contains(&says),
            "{wheel} {state}: {says}"
        );
    }

    // Units of titles and legends agree.
    let study = svg_texts(&svg("stress-study"));
    assert!(
        study.iter().any(|t| t == "varying r (mm)") && study.iter().any(|t| t == "r = 150 mm"),
        "{study:?}"
    );
    assert!(!study.iter().any(|t| t == "varying r (m)"));

    // The PDF: the drums' edge radius, whole coefficient names, every file's full hash (from
    // the manifest) and per-file dropped rows and spikes (from the trials table).
    for t in &trials {
        if cell(&th, t, "shape") == "drum" {
            let e = num(t, "edge_radius_m").unwrap() * 1000.0;
            assert!(
                text.contains(&format!(
                    "{} (drum, r = 150 mm, edge radius {e:.0} mm",
                    cell(&th, t, "wheel")
                )),
                "{e}"
            );
        }
    }
    let words: std::collections::BTreeSet<&str> = text.split_whitespace().collect();
    for c in summary["coefficients"].as_array().unwrap() {
        for k in ["name", "group"] {
            let v = c[k].as_str().unwrap();
            if !v.contains(' ') {
                assert!(words.contains(v), "{k} {v} is not whole in the PDF");
            }
        }
    }
    // One-sided intervals are marked and the marks explained.
    let one_sided: Vec<&serde_json::Value> = summary["coefficients"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|c| !c["one_sided"].is_null())
        .collect();
    assert!(
        !one_sided.is_empty(),
        "the example fit has intervals on a bound or a constraint"
    );
    for c in one_sided {
        let (mark, meaning) = match c["one_sided"].as_str().or_else(|| {
            c["one_sided"]
                .as_object()
                .and_then(|o| o.keys().next().map(String::as_str))
        }) {
            Some("at_lower_bound") => ("†", "† one-sided: the value is at its lower bound"),
            Some("at_upper_bound") => ("‡", "‡ one-sided: the value is at its upper bound"),
            Some("blocked_above") => ("§", "§ upper end shortened"),
            Some("blocked_below") => ("¶", "¶ lower end shortened"),
            other => panic!("{other:?}"),
        };
        assert!(text.contains(mark) && text.contains(meaning), "{meaning}");
    }
    let manifest: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(catalog.join("manifest.json")).unwrap())
            .unwrap();
    let html = std::fs::read_to_string(out.join("report.html")).unwrap();
    let appendix = text.find(soilbin_report::document::APPENDIX).unwrap();
    for b in manifest["batches"].as_array().unwrap() {
        for f in b["files"].as_array().unwrap() {
            let sha = f["sha256"].as_str().unwrap();
            assert_eq!(sha.len(), 64);
            assert!(words.contains(sha), "{sha} not whole in the PDF");
            assert!(
                text.find(sha).unwrap() > appendix,
                "hashes are in the appendix"
            );
            let path = f["path"].as_str().unwrap();
            let of: Vec<&Vec<String>> = trials
                .iter()
                .filter(|t| {
                    cell(&th, t, "batch") == b["name"].as_str().unwrap()
                        && cell(&th, t, "file") == path
                })
                .collect();
            let sum = |name: &str| of.iter().map(|t| num(t, name).unwrap() as u64).sum::<u64>();
            let row = if of.is_empty() {
                format!(
                    "<td>{path}</td><td class=\"r\">{}</td><td class=\"r\">–</td><td class=\"r\">–</td><td class=\"r\">–</td>",
                    f["size_bytes"]
                )
            } else {
                format!(
                    "<td>{path}</td><td class=\"r\">{}</td><td class=\"r\">{}</td><td class=\"r\">{}</td><td class=\"r\">{}</td>",
                    f["size_bytes"],
                    of.len(),
                    sum("dropped_rows"),
                    sum("spikes_removed")
                )
            };
            assert!(html.contains(&row), "{row}");
        }
    }
    // Every figure comes before the appendix.
    for f in summary["figures"].as_array().unwrap() {
        assert!(text.find(f["title"].as_str().unwrap()).unwrap() < appendix);
    }

    // A fit file whose predictions all fail (a soil that cannot carry the wheel): stated in the
    // error table and in a note, not shown as dashes.
    let mut bad: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&fit).unwrap()).unwrap();
    for state in ["natural", "loose"] {
        let soil = &mut bad["soils"][state];
        soil["kc"] = 0.0.into();
        soil["kphi"] = 1.0.into();
        soil["n"] = 0.2.into();
    }
    let bad_path = tmp.path().join("bad.json");
    std::fs::write(&bad_path, serde_json::to_string_pretty(&bad).unwrap()).unwrap();
    let bad_out = tmp.path().join("bad-report");
    let run = soilbin(&[
        "report",
        "--catalog",
        cat,
        "--fit",
        bad_path.to_str().unwrap(),
        "--out",
        bad_out.to_str().unwrap(),
    ]);
    assert!(run.ok, "{}", run.stderr);
    assert!(run.stdout.contains("note: The fitted model's predictions all failed: its load balance converged for none of the 60 runs"), "{}", run.stdout);
    let bad_summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(bad_out.join("summary.json")).unwrap())
            .unwrap();
    let bad_text = flat_text(&bad_out.join("report.pdf"));
    for r in bad_summary["error_table"].as_array().unwrap() {
        assert_eq!(r["corrected_solved"], 0, "{r}");
        assert!(r["corrected_mean"].is_null() && r["classical_mean"].is_number());
    }
    let rows = bad_summary["error_table"].as_array().unwrap().len();
    assert!(
        bad_text.matches("none solved (0 of").count() >= rows,
        "{bad_text}"
    );
}

/// A dead weight whose load scatters from run to run (the published-like batch: 55-64 N) is one
/// legend entry and one pair of curves per wheel, spanning the runs' slips (to 0.91).
#[test]
fn a_scattering_dead_weight_is_one_nominal_load() {
    let tmp = tempfile::tempdir().unwrap();
    let catalog = tmp.path().join("catalog");
    let run = soilbin(&[
        "ingest",
        "datasets/published-like",
        "--catalog",
        catalog.to_str().unwrap(),
    ]);
    assert!(run.ok, "{}", run.stderr);
    let out = tmp.path().join("report");
    let run = soilbin(&[
        "report",
        "--catalog",
        catalog.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(run.ok, "{}", run.stderr);
    let svg = std::fs::read_to_string(out.join("figures/slip-sc-natural.svg")).unwrap();
    let measured: Vec<String> = svg_texts(&svg)
        .into_iter()
        .filter(|t| t.ends_with(" measured"))
        .collect();
    // The SC runs' loads in the batch file: one level from their least to their largest.
    let table =
        std::fs::read_to_string(root().join("datasets/published-like/steady-values.csv")).unwrap();
    let loads: Vec<f64> = table
        .lines()
        .skip(1)
        .filter(|l| l.split(',').nth(1) == Some("SC"))
        .map(|l| l.split(',').nth(3).unwrap().parse().unwrap())
        .collect();
    let (lo, hi) = loads
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| {
            (a.min(v), b.max(v))
        });
    assert_eq!(measured.len(), 1, "{measured:?}");
    assert!(
        measured[0].contains(&format!("({lo:.0}–{hi:.0} N)")),
        "{measured:?}"
    );
    // 4 panels × (classical + corrected), each of at least 100 vertices (the efficiency panel's
    // may be cut where it goes below 0).
    let curves = svg_curves(&svg);
    assert!(
        curves.iter().filter(|c| c.len() >= 100).count() >= 6,
        "{:?}",
        curves.iter().map(Vec::len).collect::<Vec<_>>()
    );
}
