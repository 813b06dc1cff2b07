//! Unit tests on a small hand-made input.

use crate::*;

pub use crate::sample::sample_input;

/// The contents of every `<text>` element of an SVG, trimmed.
pub fn svg_texts(svg: &str) -> Vec<String> {
    let mut out = Vec::new();
    let mut rest = svg;
    while let Some(i) = rest.find("<text") {
        rest = &rest[i..];
        let (Some(open), Some(close)) = (rest.find('>'), rest.find("</text>")) else {
            break;
        };
        out.push(rest[open + 1..close].trim().to_string());
        rest = &rest[close..];
    }
    out
}

pub fn parse_svg(svg: &str) -> usvg::Tree {
    usvg::Tree::from_str(svg, &usvg::Options::default()).expect("svg parses")
}

#[test]
fn every_figure_parses_and_names_its_title_and_axes() {
    let input = sample_input();
    let figs = figures(&input).expect("figures");
    // 4 parity + 4 wheel×state + 3 residuals + 2 stress + sensitivity + time series + gap + 1 effect.
    assert_eq!(
        figs.len(),
        4 + 4 + 3 + 2 + 1 + 1 + 1 + 1,
        "{:?}",
        figs.iter().map(|f| &f.id).collect::<Vec<_>>()
    );
    let mut ids: Vec<&str> = figs.iter().map(|f| f.id.as_str()).collect();
    ids.sort();
    ids.dedup();
    assert_eq!(ids.len(), figs.len(), "figure ids are unique");
    for f in &figs {
        let tree = parse_svg(&f.svg);
        assert!(tree.size().width() > 100.0, "{}", f.id);
        assert!(
            f.svg.contains(&format!(">{}</text>", f.title)) || f.svg.contains(&f.title),
            "{} lacks its title",
            f.id
        );
    }
    let find = |id: &str| {
        figs.iter()
            .find(|f| f.id == id)
            .unwrap_or_else(|| panic!("no figure {id}"))
    };
    for (id, axes) in [
        (
            "parity-sinkage",
            &["measured sinkage (mm)", "predicted sinkage (mm)"][..],
        ),
        (
            "parity-torque",
            &[
                "measured driving torque (N·m)",
                "predicted driving torque (N·m)",
            ][..],
        ),
        (
            "slip-sc-natural",
            &[
                "slip (-)",
                "sinkage (mm)",
                "driving torque (N·m)",
                "drawbar pull (N)",
                "tractive efficiency (-)",
            ][..],
        ),
        (
            "residuals-drawbar",
            &[
                "slip (-)",
                "load (N)",
                "speed (mm/s)",
                "predicted − measured (N)",
            ][..],
        ),
        (
            "stress-distribution",
            &[
                "θ from bottom dead centre (deg)",
                "stress (kPa)",
                "θm",
                "θv",
            ][..],
        ),
        (
            "stress-study",
            &["varying kphi (kPa/m^n)", "varying φ (deg)", "n high"][..],
        ),
        ("sensitivity", &["elasticity ∂ln z/∂ln p (-)", "kphi"][..]),
        (
            "lug-time-series",
            &["time (s)", "steady window chosen by ingest"][..],
        ),
        (
            "discovery-gap",
            &["gap (scaled RMS residual, -)", "+ slip_sinkage"][..],
        ),
        (
            "discovery-residuals-1-slip-sinkage",
            &["slip (-)", "sinkage residual (mm)"][..],
        ),
    ] {
        let texts = svg_texts(&find(id).svg);
        for a in axes {
            assert!(texts.iter().any(|t| t == a), "{id} lacks {a:?}: {texts:?}");
        }
    }
}

#[test]
fn wheel_colours_are_the_same_in_every_figure() {
    let input = sample_input();
    let figs = figures(&input).expect("figures");
    // Wheel LC is the second wheel: its colour (213, 94, 0) = #D55E00 appears in its slip figure
    // and in the parity plots, and not in wheel SC's slip figure.
    let lc = "#D55E00";
    let has = |id: &str| {
        figs.iter()
            .find(|f| f.id == id)
            .is_some_and(|f| f.svg.to_uppercase().contains(lc))
    };
    assert!(has("parity-sinkage"));
    assert!(has("slip-lc-natural"));
    assert!(!has("slip-sc-natural"));
}

#[test]
fn a_missing_model_leaves_an_explained_empty_panel() {
    let mut input = sample_input();
    for r in &mut input.runs {
        r.corrected = None;
    }
    let figs = figures(&input).expect("figures");
    let parity = figs
        .iter()
        .find(|f| f.id == "parity-drawbar")
        .expect("parity");
    assert!(parity.svg.contains("no corrected predictions"));
}

#[test]
fn slip_figures_shade_the_prediction_band_and_say_what_it_is() {
    let input = sample_input();
    let figs = figures(&input).expect("figures");
    let slip = figs
        .iter()
        .find(|f| f.id == "slip-sc-natural")
        .expect("slip figure");
    assert!(
        slip.caption.contains(
            "Shaded: the 95 % prediction band: parameter uncertainty (delta method) plus the \
             run-to-run scatter the fit measured."
        ),
        "{}",
        slip.caption
    );
    assert!(
        svg_texts(&slip.svg)
            .iter()
            .any(|t| t == "corrected, 95 % band")
    );
    // The section says once what the band rests on.
    let blocks = crate::document::blocks(&input, &figs);
    assert!(
        blocks.contains(&crate::document::Block::Para(
            "The shaded areas around the corrected curves (sinkage, torque, drawbar pull) are \
             the 95 % prediction band: parameter uncertainty (delta method) plus the run-to-run \
             scatter the fit measured, q ± z·√(gᵀΣg + sd²) as soilbin predict writes it, with \
             g the model's sensitivities to the fitted parameters and sd the scatter per \
             quantity. Σ: the `effects` problem's covariance."
                .into()
        ))
    );
    // One translucent area per load and banded quantity (sinkage, torque, drawbar pull; not
    // efficiency), drawn as polygons: 2 loads × 3 panels.
    let areas = slip
        .svg
        .matches(&format!("opacity=\"{}\"", crate::plot::AREA_OPACITY))
        .count();
    assert_eq!(areas, 2 * 3, "{}", slip.svg);

    // Without the fit's intervals: no area, and the caption says why.
    let mut input = sample_input();
    for c in &mut input.curves {
        c.band = None;
    }
    input.slip_band = BandInfo {
        level: None,
        basis: "the model file has no fit record".into(),
    };
    let figs = figures(&input).expect("figures");
    let slip = figs
        .iter()
        .find(|f| f.id == "slip-sc-natural")
        .expect("slip figure");
    assert!(
        slip.caption
            .contains("No prediction band: the model file has no fit record."),
        "{}",
        slip.caption
    );
    assert!(!svg_texts(&slip.svg).iter().any(|t| t.contains("band")));
    assert!(
        !slip
            .svg
            .contains(&format!("opacity=\"{}\"", crate::plot::AREA_OPACITY))
    );
    let blocks = crate::document::blocks(&input, &figs);
    assert!(
        !blocks
            .iter()
            .any(|b| matches!(b, crate::document::Block::Para(p) if p.contains("prediction band")))
    );
}

#[test]
fn a_band_is_split_at_its_gaps() {
    let q = |v: Option<f64>| Quantities {
        sinkage_m: v,
        ..Default::default()
    };
    let slip = [0.1, 0.2, 0.3, 0.4, 0.5, 0.6];
    let lo: Vec<Quantities> = [Some(1.0), Some(1.0), None, Some(1.0), None, Some(1.0)]
        .into_iter()
        .map(q)
        .collect();
    let hi: Vec<Quantities> = lo.iter().map(|l| q(l.sinkage_m.map(|v| v + 1.0))).collect();
    // Sinkage is shown in mm: 1 m -> 1000 mm. The lone points at 0.4 and 0.6 make no area.
    let segs = crate::figures::band_segments(&slip, &lo, &hi, crate::figures::Q::Sinkage);
    assert_eq!(
        segs,
        vec![vec![(0.1, 1000.0, 2000.0), (0.2, 1000.0, 2000.0)]]
    );
}

#[test]
fn tick_labels_carry_no_float_noise() {
    assert_eq!(crate::plot::tick_label(0.30000000000000004, 1.0), "0.3");
    assert_eq!(crate::plot::tick_label(-0.0001, 1.0), "0.0");
    assert_eq!(crate::plot::tick_label(0.0125, 0.05), "0.013");
    assert_eq!(crate::plot::tick_label(120.0, 600.0), "120");
}

/// `SOILBIN_REPORT_DUMP=DIR cargo test -p soilbin-report dump` writes the sample's figures, to look at.
#[test]
fn dump() {
    if let Ok(dir) = std::env::var("SOILBIN_REPORT_DUMP") {
        std::fs::create_dir_all(&dir).expect("dir");
        for f in figures(&sample_input()).expect("figures") {
            std::fs::write(format!("{dir}/{}.svg", f.id), &f.svg).expect("write");
        }
    }
}

/// Run a poppler tool on a PDF; fails (never skips) when poppler-utils is missing.
pub fn poppler(tool: &str, args: &[&str]) -> String {
    let out = std::process::Command::new(tool)
        .args(args)
        .output()
        .unwrap_or_else(|e| {
            panic!(
                "cannot run {tool} ({e}): install poppler-utils (apt-get install -y poppler-utils)"
            )
        });
    assert!(
        out.status.success(),
        "{tool} {args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8_lossy(&out.stdout).into_owned()
}

#[test]
fn the_pdf_carries_every_title_and_the_error_header_as_text() {
    let input = sample_input();
    let report = render(&input).expect("report");
    let dir = std::env::temp_dir().join(format!("soilbin-report-unit-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("dir");
    let path = dir.join("report.pdf");
    std::fs::write(&path, &report.pdf).expect("write");
    let p = path.to_str().expect("utf-8 path");
    if let Ok(d) = std::env::var("SOILBIN_REPORT_DUMP") {
        std::fs::write(format!("{d}/report.pdf"), &report.pdf).expect("dump");
        std::fs::write(format!("{d}/report.html"), &report.html).expect("dump");
    }
    let info = poppler("pdfinfo", &[p]);
    let pages: usize = info
        .lines()
        .find_map(|l| l.strip_prefix("Pages:"))
        .and_then(|v| v.trim().parse().ok())
        .expect("pdfinfo gives Pages");
    assert_eq!(pages, report.summary.pages);
    // Title page with provenance, error table and fit, then at least one page per section.
    assert!(pages >= 2 + 7, "{pages} pages");
    let text = poppler("pdftotext", &[p, "-"]);
    for f in &report.figures {
        assert!(
            text.contains(&f.title),
            "PDF text lacks figure title {:?}",
            f.title
        );
        // ... on the page the summary says.
        let page = report
            .summary
            .figures
            .iter()
            .find(|e| e.id == f.id)
            .expect("entry")
            .page
            .to_string();
        let on_page = poppler("pdftotext", &["-f", &page, "-l", &page, p, "-"]);
        assert!(on_page.contains(&f.title), "{} not on page {page}", f.id);
    }
    // Axis titles of the embedded SVGs are text too (the sans-serif mapping works).
    assert!(text.contains("predicted drawbar pull (N)"));
    for h in crate::document::ERROR_HEADER {
        assert!(text.contains(h), "PDF text lacks error-table header {h:?}");
    }
    assert!(
        text.contains(&"ab".repeat(32)),
        "file hash in the provenance table"
    );
    // The HTML embeds every figure.
    for f in &report.figures {
        assert!(report.html.contains(&format!("<figure id=\"{}\">", f.id)));
        assert!(report.html.contains(&f.svg));
    }
    assert!(
        !report.html.contains("http://") || !report.html.contains("<link"),
        "no external resources"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn the_error_table_and_the_classical_model_are_shown_as_given() {
    let input = sample_input();
    let report = render(&input).expect("render");
    // summary.json carries the caller's rows and the classical model's definition unchanged.
    assert_eq!(report.summary.error_table, input.error_table);
    assert_eq!(report.summary.classical, input.classical);
    // The HTML table shows mean / worst as percentages; a pair with a value absent (the model's
    // worst here) as a dash.
    for cell in ["20.1 % / 21.6 %", "2.0 % / 3.9 %"] {
        assert!(report.html.contains(cell), "{cell}");
    }
    // Every caption that says "classical" names its a0 and a1.
    for f in &report.figures {
        if f.caption.contains("classical") {
            assert!(
                f.caption.contains("a0 = 0.4123") && f.caption.contains("a1 = 0.1532"),
                "{}: {}",
                f.id,
                f.caption
            );
        }
    }
}

/// `SOILBIN_REPORT_DUMP=DIR cargo test -p soilbin-report schema_dump` writes this crate's schemas.
#[test]
fn schema_dump() {
    if let Ok(dir) = std::env::var("SOILBIN_REPORT_DUMP") {
        for (name, schema) in json_schemas() {
            let text = serde_json::to_string_pretty(&schema).expect("schema") + "\n";
            std::fs::write(format!("{dir}/{name}"), text).expect("write");
        }
    }
}

#[test]
fn many_discovery_steps_are_numbered_with_a_key() {
    let mut input = sample_input();
    if let Some(d) = &mut input.discovery {
        d.steps = (0..7)
            .map(|i| DiscoveryStep {
                label: format!("+ effect_{i}"),
                gap: 1.0 / (i + 1) as f64,
                accepted: i < 6,
            })
            .collect();
    }
    let figs = figures(&input).expect("figures");
    let gap = figs
        .iter()
        .find(|f| f.id == "discovery-gap")
        .expect("gap figure");
    let texts = svg_texts(&gap.svg);
    for t in ["step 6", "step 6: + effect_6", "rejected"] {
        assert!(texts.iter().any(|x| x == t), "{t:?} not in {texts:?}");
    }
}

#[test]
fn a_quantity_no_run_measures_is_said_not_measured() {
    let mut input = sample_input();
    for r in &mut input.runs {
        r.measured.torque_nm = None;
        r.measured.rolling_resistance_n = None;
        r.measured.efficiency = None;
    }
    let figures = crate::figures::figures(&input).expect("figures");
    let torque = figures
        .iter()
        .find(|f| f.id == "parity-torque")
        .expect("figure");
    assert!(
        torque.svg.contains("driving torque not measured"),
        "{}",
        torque.id
    );
    assert!(!torque.svg.contains("no classical predictions"));
    // A measured quantity keeps its points.
    let sinkage = figures
        .iter()
        .find(|f| f.id == "parity-sinkage")
        .expect("figure");
    assert!(!sinkage.svg.contains("not measured"));
}
