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
    // 5 parity + 4 wheel×state + 3 residuals + 2 stress + 3 θv + sensitivity + time series +
    // gap + 1 effect.
    assert_eq!(
        figs.len(),
        5 + 4 + 3 + 2 + 3 + 1 + 1 + 1 + 1,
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
            "parity-efficiency",
            &[
                "measured tractive efficiency (-)",
                "predicted tractive efficiency (-)",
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
        (
            "theta-v-contact",
            &[
                "slip (-)",
                "angle from bottom dead centre (deg)",
                "θv = acos(1 − s)",
                "θ2 (model)",
                "wheel LC, loose soil",
            ][..],
        ),
        (
            "theta-v-split",
            &[
                "drawbar pull (N)",
                "above θv: bulldozing",
                "below θv: traction",
            ][..],
        ),
        (
            "theta-v-minimum",
            &[
                "load (N)",
                "speed (mm/s)",
                "smallest margin against load",
                "θv leaving the contact against speed",
                "8 of 24 at the end of the slip range",
            ][..],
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

/// Every rendered figure spec of `input` (the figures drawn on this thread by `figures`).
fn specs_of(input: &ReportInput) -> (Vec<Figure>, Vec<crate::plot::FigureSpec>) {
    crate::plot::RENDERED.with(|r| r.borrow_mut().clear());
    let figs = figures(input).expect("figures");
    let specs = crate::plot::RENDERED.with(|r| r.borrow_mut().drain(..).collect());
    (figs, specs)
}

/// The points of every `<polyline class="curve">` of an SVG.
fn curves(svg: &str) -> Vec<Vec<(f64, f64)>> {
    let mut out = Vec::new();
    for part in svg.split("<polyline class=\"curve\"").skip(1) {
        let pts = part
            .split("points=\"")
            .nth(1)
            .and_then(|p| p.split('"').next())
            .expect("points");
        out.push(
            pts.split(' ')
                .map(|xy| {
                    let (x, y) = xy.split_once(',').expect("x,y");
                    (x.parse().expect("x"), y.parse().expect("y"))
                })
                .collect(),
        );
    }
    out
}

#[test]
fn curves_keep_fractional_coordinates_and_stay_inside_the_plot() {
    let input = sample_input();
    let figs = figures(&input).expect("figures");
    let slip = figs
        .iter()
        .find(|f| f.id == "slip-sc-natural")
        .expect("fig");
    let cs = curves(&slip.svg);
    // 4 panels × 2 loads × (classical + corrected).
    assert_eq!(cs.len(), 4 * 2 * 2, "{}", slip.svg);
    // The sample's curves have 20 slips each: every one is a vertex, not snapped to a pixel.
    assert!(cs.iter().any(|c| c.len() == 20));
    let fractional = cs
        .iter()
        .flatten()
        .filter(|(x, y)| x.fract() != 0.0 || y.fract() != 0.0)
        .count();
    assert!(
        fractional * 2 > cs.iter().map(Vec::len).sum::<usize>(),
        "most vertices are between pixels"
    );
    // Clipped: every vertex lies inside the figure.
    let (w, h) = (crate::plot::WIDTH as f64, 2000.0);
    for (x, y) in cs.iter().flatten() {
        assert!((0.0..=w).contains(x) && (0.0..=h).contains(y), "{x},{y}");
    }
}

#[test]
fn a_polyline_is_cut_where_it_leaves_the_plot() {
    let r = (0.0, 0.0, 10.0, 10.0);
    // From inside to beyond the right edge and back: two pieces, cut at x = 10.
    let pieces = crate::plot::clip_polyline(&[(5.0, 5.0), (15.0, 5.0), (15.0, 8.0), (5.0, 8.0)], r);
    assert_eq!(
        pieces,
        vec![vec![(5.0, 5.0), (10.0, 5.0)], vec![(10.0, 8.0), (5.0, 8.0)]]
    );
    // (5, 5) → (10, −5) crosses the top edge y = 0 half-way, at x = 7.5.
    let pieces = crate::plot::clip_polyline(&[(5.0, 5.0), (10.0, -5.0)], r);
    assert_eq!(pieces, vec![vec![(5.0, 5.0), (7.5, 0.0)]]);
    // A square larger than the plot becomes the plot.
    let mut poly =
        crate::plot::clip_polygon(&[(-5.0, -5.0), (15.0, -5.0), (15.0, 15.0), (-5.0, 15.0)], r);
    poly.sort_by(|a, b| a.partial_cmp(b).expect("finite"));
    assert_eq!(
        poly,
        vec![(0.0, 0.0), (0.0, 10.0), (10.0, 0.0), (10.0, 10.0)]
    );
}

#[test]
fn rmse_and_r2_are_the_hand_computed_ones() {
    // Residuals 0.5, 0, -0.5, 0: RMSE = √(0.5/4) = 0.35355; measured mean 2.5, Σ(m - m̄)² = 5,
    // R² = 1 - 0.5/5 = 0.9.
    let pairs = [(1.0, 1.5), (2.0, 2.0), (3.0, 2.5), (4.0, 4.0)];
    let (rmse, r2) = crate::figures::rmse_r2(&pairs).expect("stats");
    assert!((rmse - 0.125_f64.sqrt()).abs() < 1e-12, "{rmse}");
    assert!((r2.expect("r2") - 0.9).abs() < 1e-12);
    assert_eq!(
        crate::figures::parity_note(&pairs, "mm"),
        ["RMSE = 0.354 mm", "R² = 0.900 (n = 4)"]
    );
    // One pair: an RMSE, no R².
    assert_eq!(crate::figures::rmse_r2(&[(1.0, 3.0)]), Some((2.0, None)));
    assert_eq!(crate::figures::rmse_r2(&[]), None);
}

#[test]
fn each_parity_panel_prints_the_rmse_and_r2_of_its_runs() {
    let input = sample_input();
    let figs = figures(&input).expect("figures");
    let parity = figs.iter().find(|f| f.id == "parity-sinkage").expect("fig");
    let texts = svg_texts(&parity.svg);
    for (k, pick) in [
        |r: &RunRow| r.classical.and_then(|q| q.sinkage_m),
        |r: &RunRow| r.corrected.and_then(|q| q.sinkage_m),
    ]
    .iter()
    .enumerate()
    {
        // Independently: mm, over the runs with both values.
        let pairs: Vec<(f64, f64)> = input
            .runs
            .iter()
            .filter_map(|r| Some((r.measured.sinkage_m? * 1e3, pick(r)? * 1e3)))
            .collect();
        let n = pairs.len() as f64;
        let ss: f64 = pairs.iter().map(|(m, p)| (p - m).powi(2)).sum();
        let mean = pairs.iter().map(|p| p.0).sum::<f64>() / n;
        let tot: f64 = pairs.iter().map(|(m, _)| (m - mean).powi(2)).sum();
        let rmse = format!("RMSE = {} mm", crate::figures::sig3((ss / n).sqrt()));
        let r2 = format!("R² = {:.3} (n = {})", 1.0 - ss / tot, pairs.len());
        let at: Vec<usize> = texts
            .iter()
            .enumerate()
            .filter(|(_, t)| t.starts_with("RMSE = "))
            .map(|(i, _)| i)
            .collect();
        assert_eq!(at.len(), 2, "{texts:?}");
        assert_eq!(texts[at[k]], rmse);
        assert_eq!(texts[at[k] + 1], r2);
    }
}

#[test]
fn line_and_marker_colours_are_readable_on_white() {
    use crate::plot::{GREY, MIN_CONTRAST, SERIES_COLOURS, WHEEL_COLOURS, contrast_on_white};
    // WCAG's own examples: black on white 21:1, white on white 1:1.
    assert!((contrast_on_white(plotters::style::RGBColor(0, 0, 0)) - 21.0).abs() < 1e-9);
    assert!((contrast_on_white(plotters::style::RGBColor(255, 255, 255)) - 1.0).abs() < 1e-9);
    for c in WHEEL_COLOURS.iter().chain(&SERIES_COLOURS).chain([&GREY]) {
        assert!(contrast_on_white(*c) >= MIN_CONTRAST, "{c:?}");
        for n in 1..=6 {
            for i in 0..n {
                let s = crate::figures::load_shade(*c, i, n);
                assert!(contrast_on_white(s) >= MIN_CONTRAST, "{c:?} {i}/{n}: {s:?}");
            }
        }
    }
    // And every curve drawn in every figure.
    for f in figures(&sample_input()).expect("figures") {
        for part in f.svg.split("class=\"curve\"").skip(1) {
            let hex = part
                .split("stroke=\"#")
                .nth(1)
                .map(|h| &h[..6])
                .expect("stroke");
            let v = |i: usize| u8::from_str_radix(&hex[i..i + 2], 16).expect("hex");
            let c = plotters::style::RGBColor(v(0), v(2), v(4));
            assert!(contrast_on_white(c) >= MIN_CONTRAST, "{}: #{hex}", f.id);
        }
    }
}

#[test]
fn every_marker_drawn_is_in_its_legend() {
    use crate::plot::{Glyph, Layer, PanelKind};
    let (_, specs) = specs_of(&sample_input());
    assert!(specs.len() > 10);
    for s in &specs {
        let mut legend: Vec<crate::plot::Marker> = Vec::new();
        let mut drawn = Vec::new();
        let mut entries: Vec<&crate::plot::LegendEntry> = s.legend.iter().collect();
        for p in &s.panels {
            if let PanelKind::Xy(p) = p {
                entries.extend(&p.legend);
                for l in &p.layers {
                    match l {
                        Layer::Points { marker, .. } | Layer::ErrorPoints { marker, .. } => {
                            drawn.push(*marker)
                        }
                        _ => {}
                    }
                }
            }
        }
        for e in entries {
            if let Glyph::Marker { marker, .. } = e.glyph {
                legend.push(marker);
            }
        }
        for m in drawn {
            assert!(legend.contains(&m), "{}: {m:?} not in {legend:?}", s.title);
        }
    }
}

#[test]
fn a_scattering_dead_weight_is_one_load_level() {
    use crate::figures::{level_of, load_levels};
    let levels = load_levels([58.35, 60.59, 54.74, 64.49, 30.0, 30.2, 61.8, 90.0, 56.4]);
    let nominal: Vec<f64> = levels.iter().map(|l| l.nominal_n).collect();
    // 54.74 … 64.49 (median of 6: (58.35 + 60.59) / 2), and 30 … 30.2, and 90.
    assert_eq!(nominal, [30.1, 59.47, 90.0]);
    assert_eq!(levels[1].label(), "59 N (55–64 N)");
    assert_eq!(levels[2].label(), "90 N");
    assert_eq!(level_of(&levels, 63.0), Some(1));
    assert_eq!(level_of(&levels, 75.0), Some(2), "nearest nominal load");

    // In a figure: wheel SC's loads scatter around 60 N from run to run; one legend entry.
    let mut input = sample_input();
    for (i, r) in input.runs.iter_mut().enumerate() {
        if r.wheel == "SC" && r.soil_state == "natural" {
            r.load_n = 55.0 + (i % 10) as f64;
        }
    }
    for c in &mut input.curves {
        if c.wheel == "SC" && c.soil_state == "natural" {
            c.load_n = 59.5;
        }
    }
    let figs = figures(&input).expect("figures");
    let slip = figs
        .iter()
        .find(|f| f.id == "slip-sc-natural")
        .expect("fig");
    let measured: Vec<String> = svg_texts(&slip.svg)
        .into_iter()
        .filter(|t| t.ends_with(" measured"))
        .collect();
    assert_eq!(measured.len(), 1, "{measured:?}");
    assert!(measured[0].contains("(55–64 N)"), "{measured:?}");
}

#[test]
fn efficiency_is_drawn_from_zero_and_negative_runs_are_left_out_and_counted() {
    use crate::plot::{Layer, PanelKind};
    let input = sample_input();
    let negative = input
        .runs
        .iter()
        .filter(|r| r.wheel == "SC" && r.soil_state == "natural")
        .filter(|r| r.measured.efficiency.is_some_and(|e| e < 0.0))
        .count();
    assert!(negative > 0, "the sample has runs that do not pull");
    let (figs, specs) = specs_of(&input);
    let spec = specs
        .iter()
        .find(|s| s.title == "Wheel SC in natural soil against slip")
        .expect("spec");
    let Some(PanelKind::Xy(eff)) = spec.panels.get(3) else {
        panic!("no efficiency panel")
    };
    assert_eq!(eff.title, "tractive efficiency");
    let (lo, hi) = eff.y_range.expect("fixed range");
    assert_eq!(lo, 0.0);
    assert!(hi <= 1.06 && hi > 0.0);
    for l in &eff.layers {
        if let Layer::ErrorPoints { points, .. } = l {
            assert!(points.iter().all(|p| p.1 >= 0.0), "{points:?}");
        }
    }
    let fig = figs
        .iter()
        .find(|f| f.id == "slip-sc-natural")
        .expect("fig");
    assert!(
        fig.caption.contains(&format!(
            "{negative} runs with negative measured efficiency are left out of that panel"
        )),
        "{}",
        fig.caption
    );
}

#[test]
fn a_stress_panel_whose_curves_overlap_says_so() {
    let mut input = sample_input();
    let study = input.stress.as_mut().expect("stress");
    // The second variation's profiles made identical: no visible effect; the first varies.
    let same = study.variations[1].profiles[0].clone();
    for p in &mut study.variations[1].profiles {
        let label = p.label.clone();
        *p = same.clone();
        p.label = label;
    }
    let varied = study.variations[0].parameter.clone();
    let flat = study.variations[1].parameter.clone();
    let (figs, specs) = specs_of(&input);
    let spec = specs
        .iter()
        .find(|s| s.title.starts_with("How the stress distribution"))
        .expect("spec");
    let note = |param: &str| {
        spec.panels.iter().find_map(|p| match p {
            crate::plot::PanelKind::Xy(p) if p.title == format!("varying {param}") => {
                Some(p.note.clone())
            }
            _ => None,
        })
    };
    let flat_note = note(&flat).expect("panel");
    assert_eq!(
        flat_note.first().map(String::as_str),
        Some("no visible effect: the curves overlap")
    );
    assert!(
        flat_note[1].contains("at most 0 kPa, 0.0 %"),
        "{flat_note:?}"
    );
    assert!(note(&varied).expect("panel").is_empty());
    let fig = figs.iter().find(|f| f.id == "stress-study").expect("fig");
    assert!(fig.svg.contains("no visible effect: the curves overlap"));
    assert!(
        fig.caption.contains("has no visible effect here"),
        "{}",
        fig.caption
    );
}

#[test]
fn the_pdf_puts_results_first_and_provenance_with_whole_hashes_and_names_in_an_appendix() {
    let mut input = sample_input();
    input.wheels.push(WheelRow {
        id: "SD".into(),
        shape: "drum".into(),
        radius_m: 0.15,
        width_m: 0.11,
        lug_count: 0,
        lug_height_m: 0.0,
        edge_radius_m: Some(0.135),
    });
    // Long names that a narrow column used to cut with "…", and one-sided intervals.
    let long = [
        (
            "corrections.rolling_resistance",
            "wheel_shape.crown_exponent",
            None,
        ),
        (
            "effects",
            "lug.lambda",
            Some(crate::input::OneSided::AtLowerBound),
        ),
        (
            "calibration",
            "a1",
            Some(crate::input::OneSided::BlockedAbove(
                "0 <= a0 + a1 <= 1".into(),
            )),
        ),
    ];
    for (group, name, one_sided) in long {
        input.coefficients.push(CoefficientRow {
            group: group.into(),
            name: name.into(),
            value: 0.2,
            std_err: Some(0.1),
            ci95: Some((0.0, 0.4)),
            at_bound: one_sided.is_some(),
            identifiable: true,
            one_sided,
        });
    }
    let hash = "0123456789abcdef".repeat(4);
    input.batches[0].files.push(FileRow {
        path: "plate/natural-b30.csv".into(),
        size_bytes: 726,
        sha256: hash.clone(),
        runs: None,
        dropped_rows: None,
        spikes_removed: None,
    });
    // The fitted model failed on every run of one row.
    let mut failed = input.error_table[0].clone();
    failed.quantity = "torque".into();
    failed.model_mean = None;
    failed.model_worst = None;
    failed.model_solved = Some(0);
    input.error_table.push(failed);
    let report = render(&input).expect("report");
    let dir = std::env::temp_dir().join(format!("soilbin-report-order-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("dir");
    let path = dir.join("report.pdf");
    std::fs::write(&path, &report.pdf).expect("write");
    let text = poppler("pdftotext", &[path.to_str().expect("utf-8"), "-"]);
    let _ = std::fs::remove_dir_all(&dir);
    let at = |s: &str| {
        text.find(s)
            .unwrap_or_else(|| panic!("{s:?} not in {text}"))
    };
    // Results, then the appendix; the appendix's tables after every figure.
    let appendix = at(crate::document::APPENDIX);
    assert!(at("Error table") < appendix);
    for f in &report.figures {
        assert!(at(&f.title) < appendix, "{}", f.id);
    }
    assert!(at("Files of batch b:") > appendix);
    // Whole hashes and names, each one word of the text (not broken over lines); nothing cut
    // with "…" at the end of a cell.
    let words: Vec<&str> = text.split_whitespace().collect();
    assert!(words.contains(&hash.as_str()), "{text}");
    assert!(words.contains(&"ab".repeat(32).as_str()));
    for name in [
        "corrections.rolling_resistance",
        "wheel_shape.crown_exponent",
        "plate/natural-b30.csv",
    ] {
        assert!(words.contains(&name), "{name}: {text}");
    }
    assert!(!text.lines().any(|l| l.trim_end().ends_with('…')), "{text}");
    // The drum's edge radius; per-file runs, dropped rows and spikes (– for a soil test).
    let flat = text.split_whitespace().collect::<Vec<_>>().join(" ");
    assert!(
        flat.contains("SD (drum, r = 150 mm, edge radius 135 mm, b = 110 mm, smooth)"),
        "{flat}"
    );
    // One-sided intervals carry their mark, and the marks are explained once each.
    assert!(flat.contains("0.4000† at a bound"), "{flat}");
    assert!(flat.contains("0.4000§"), "{flat}");
    assert_eq!(
        flat.matches("† one-sided: the value is at its lower bound")
            .count(),
        1
    );
    assert_eq!(flat.matches("§ upper end shortened").count(), 1);
    assert!(
        !flat.contains("‡ one-sided"),
        "a mark no row uses is not explained"
    );
    assert!(flat.contains("on 0 <= a0 + a1 <= 1"));
    // All the model's predictions failed: said, not a dash; the model column stays between
    // the classical and the corrected.
    assert!(flat.contains("none solved (0 of 12)"), "{flat}");
    assert!(
        flat.contains("None solved (0 of N): the model was there"),
        "{flat}"
    );
    let h = crate::document::ERROR_HEADER;
    assert!(at(h[4]) < at(h[5]) && at(h[5]) < at(h[6]));
    // The per-file table of the batch.
    let html = &report.html;
    assert!(
        html.contains("<td class=\"r\">48</td><td class=\"r\">3</td><td class=\"r\">7</td>"),
        "per-file counts"
    );
}

#[test]
fn three_significant_figures_zero_the_digits_beyond_the_third() {
    use crate::figures::sig3;
    assert_eq!(sig3(1234.0), "1230");
    assert_eq!(sig3(-98765.0), "-98800");
    assert_eq!(sig3(0.0123456), "0.0123");
    assert_eq!(sig3(123.4), "123");
    assert_eq!(sig3(9.996), "10.0");
}

#[test]
fn the_efficiency_table_is_in_efficiency_points_with_its_note() {
    let input = sample::sample_input();
    let blocks = document::blocks(&input, &[]);
    let at = blocks
        .iter()
        .position(|b| matches!(b, document::Block::Heading(h) if h == "Tractive efficiency"))
        .unwrap();
    let document::Block::Table(t) = &blocks[at + 1] else {
        panic!("no table after the heading");
    };
    // 0.0412 / 0.0987 → 4.1 / 9.9 points; no model → –.
    assert_eq!(
        t.rows[0],
        ["SC", "natural", "12", "4.1 / 9.9", "–", "1.2 / 3.0"]
    );
    assert!(matches!(&blocks[at + 2], document::Block::Note(n) if n.contains("efficiency points")));
}

#[test]
fn gravity_figures_put_both_gravities_side_by_side_on_one_scale_per_row() {
    let mut input = sample_input();
    assert!(
        !figures(&input)
            .unwrap()
            .iter()
            .any(|f| f.section == figures::Section::Gravity)
    );
    input.gravity = Some(crate::sample::gravity_study(&input));
    let figs = figures(&input).unwrap();
    let gravity: Vec<&figures::Figure> = figs
        .iter()
        .filter(|f| f.section == figures::Section::Gravity)
        .collect();
    // One figure per wheel × soil state with curves (the sample's four).
    let ids: Vec<&str> = gravity.iter().map(|f| f.id.as_str()).collect();
    assert_eq!(ids.len(), 4, "{ids:?}");
    assert!(ids.contains(&"gravity-sc-natural"), "{ids:?}");
    for f in &gravity {
        parse_svg(&f.svg);
        let texts = svg_texts(&f.svg);
        for panel in [
            "sinkage at 9.81 m/s²",
            "sinkage at 1.62 m/s²",
            "driving torque at 1.62 m/s²",
        ] {
            assert!(
                texts.iter().any(|t| t == panel),
                "{}: no panel {panel}: {texts:?}",
                f.id
            );
        }
        assert!(
            f.caption.contains("the same mass") && f.caption.contains("(made up)"),
            "{}",
            f.caption
        );
        // The legend gives each curve's load at both gravities.
        assert!(texts.iter().any(|t| t.ends_with(" N there")), "{texts:?}");
    }
    // One y scale per row: the two panels of each row have the same tick labels, although the
    // target's forces are a fifth of the measured gravity's.
    let texts = svg_texts(&gravity[0].svg);
    let at = |t: &str| texts.iter().position(|x| x == t).unwrap();
    let ticks = |a: usize, b: usize| -> Vec<&String> {
        texts[a..b]
            .iter()
            .filter(|t| t.parse::<f64>().is_ok())
            .collect()
    };
    for (left, right, next) in [
        (
            "sinkage at 9.81 m/s²",
            "sinkage at 1.62 m/s²",
            "drawbar pull at 9.81 m/s²",
        ),
        (
            "drawbar pull at 9.81 m/s²",
            "drawbar pull at 1.62 m/s²",
            "driving torque at 9.81 m/s²",
        ),
    ] {
        let (l, r, n) = (at(left), at(right), at(next));
        assert!(!ticks(l, r).is_empty());
        assert_eq!(ticks(l, r), ticks(r, n), "{left} and {right}");
    }
    // The section opens with what the conversion rests on, and summary.json carries the curves.
    let doc = document::blocks(&input, &figs);
    let intro = doc.iter().any(|b| matches!(b, document::Block::Para(p) if p.contains("for the same mass: a load W here is W · 1.62 m/s² / 9.81 m/s² there")));
    assert!(intro);
    let sum = summary::summary(&input, &figs, &vec![1; figs.len()], 1);
    let g = sum.gravity.unwrap();
    assert_eq!(g.curves.len(), input.gravity.as_ref().unwrap().curves.len());
    assert_eq!(g.target_m_s2, 1.62);
}
