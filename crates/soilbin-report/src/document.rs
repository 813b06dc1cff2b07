//! The report as a list of blocks, rendered by both the PDF and the HTML writer, so the two
//! documents carry the same content.

use crate::figures::{Figure, Section};
use crate::input::{OneSided, ReportInput};
use crate::summary::percent;

/// Column alignment.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Align {
    Left,
    Right,
}

/// A table: header, rows, relative column widths and alignments.
#[derive(Debug, Clone, PartialEq)]
pub struct Table {
    pub header: Vec<String>,
    pub rows: Vec<Vec<String>>,
    pub widths: Vec<f32>,
    pub align: Vec<Align>,
    /// Font size in the PDF, pt.
    pub size: f32,
}

/// A piece of the document.
#[derive(Debug, Clone, PartialEq)]
pub enum Block {
    Title(String),
    Heading(String),
    Para(String),
    /// A paragraph in small grey type (explanations under tables).
    Note(String),
    Table(Table),
    /// Index into the report's figures.
    Figure(usize),
    /// Start the next block on a new page (PDF only).
    PageBreak,
    /// Start a new page if less than about half of this one is left (PDF only).
    SoftBreak,
}

/// Header of the error table (checked in the PDF's text layer by the tests).
pub const ERROR_HEADER: [&str; 7] = [
    "Wheel",
    "Soil",
    "Quantity",
    "Runs",
    "Classical mean / worst",
    "Model mean / worst",
    "Corrected mean / worst",
];

/// "mean / worst" as percentages; "–" when either is absent, and when the model was there
/// but none of its predictions converged (`solved` = Some(0)), says so instead.
fn pair(mean: Option<f64>, worst: Option<f64>, solved: Option<usize>, runs: usize) -> String {
    match (mean, worst, solved) {
        (Some(_), Some(_), _) => format!("{} / {}", percent(mean), percent(worst)),
        (None, _, Some(0)) if runs > 0 => format!("none solved (0 of {runs})"),
        _ => "–".into(),
    }
}

/// The heading of the provenance appendix (checked in the PDF's text by the tests).
pub const APPENDIX: &str = "Appendix: provenance";

/// A wheel in words: "SD (drum, r = 150 mm, edge radius 135 mm, b = 110 mm, smooth)".
pub fn wheel_words(w: &crate::input::WheelRow) -> String {
    let edge = match w.edge_radius_m {
        Some(e) => format!(", edge radius {:.0} mm", e * 1000.0),
        None => String::new(),
    };
    let lugs = if w.lug_count > 0 {
        format!("{} lugs of {:.0} mm", w.lug_count, w.lug_height_m * 1000.0)
    } else {
        "smooth".to_string()
    };
    format!(
        "{} ({}, r = {:.0} mm{edge}, b = {:.0} mm, {lugs})",
        w.id,
        w.shape,
        w.radius_m * 1000.0,
        w.width_m * 1000.0
    )
}

fn num(v: f64, decimals: usize) -> String {
    if !v.is_finite() {
        return "–".into();
    }
    let a = v.abs();
    if a != 0.0 && !(1e-3..1e5).contains(&a) {
        format!("{v:.3e}")
    } else {
        format!("{v:.decimals$}")
    }
}

/// Significant digits for a coefficient and its error.
fn sig(v: f64) -> String {
    if !v.is_finite() {
        return "–".into();
    }
    let a = v.abs();
    if a == 0.0 {
        "0".into()
    } else if !(1e-3..1e5).contains(&a) {
        format!("{v:.3e}")
    } else {
        let d = (3 - a.log10().floor() as i32).clamp(0, 6) as usize;
        format!("{v:.d$}")
    }
}

/// The blocks of the report, in order: the results (error table, fit, figures, discovery),
/// then the notes, then the provenance (batches, every file with its full SHA-256) in an
/// appendix.
pub fn blocks(input: &ReportInput, figures: &[Figure]) -> Vec<Block> {
    let errors = &input.error_table;
    let mut b = vec![Block::Title(input.title.clone())];
    let wheels: Vec<String> = input.wheels.iter().map(wheel_words).collect();
    b.push(Block::Para(format!(
        "{} runs from {} batch{}; wheels: {}. Made by soilbin {}. The results come first; the \
         notes on the fit and the data follow them, and the provenance of every file (its \
         SHA-256, the rows dropped and the spikes removed) is in the appendix.",
        input.runs.len(),
        input.batches.len(),
        if input.batches.len() == 1 { "" } else { "es" },
        if wheels.is_empty() {
            "none".to_string()
        } else {
            wheels.join("; ")
        },
        input.soilbin_version
    )));

    b.push(Block::Heading("Error table".into()));
    b.push(Block::Table(Table {
        header: ERROR_HEADER.map(String::from).to_vec(),
        rows: errors
            .iter()
            .map(|e| {
                vec![
                    e.wheel.clone(),
                    e.soil_state.clone(),
                    e.quantity.clone(),
                    e.runs.to_string(),
                    pair(
                        e.classical_mean,
                        e.classical_worst,
                        Some(e.classical_solved),
                        e.runs,
                    ),
                    pair(e.model_mean, e.model_worst, e.model_solved, e.runs),
                    pair(
                        e.corrected_mean,
                        e.corrected_worst,
                        e.corrected_solved,
                        e.runs,
                    ),
                ]
            })
            .collect(),
        widths: vec![0.5, 0.65, 1.2, 0.45, 1.5, 1.5, 1.5],
        align: vec![
            Align::Left,
            Align::Left,
            Align::Left,
            Align::Right,
            Align::Right,
            Align::Right,
            Align::Right,
        ],
        size: 8.0,
    }));
    let efficiency = &input.efficiency_table;
    let none_solved = errors.iter().any(|e| {
        [
            (e.classical_mean, Some(e.classical_solved)),
            (e.model_mean, e.model_solved),
            (e.corrected_mean, e.corrected_solved),
        ]
        .iter()
        .any(|(m, s)| m.is_none() && *s == Some(0))
    });
    b.push(Block::Note(format!(
        "Relative error |predicted − measured| / |measured| over the runs of each wheel and soil \
         state; for drawbar pull and rolling resistance below 5 % of the load, relative to the \
         load. A quantity a wheel's runs do not measure has no row (not measured). Classical: {}. \
         Model: the fitted model (its effects, no correction factors; – when no effect was \
         fitted). Corrected: the fitted model times its correction factors.{}",
        input
            .classical
            .description
            .strip_prefix("classical: ")
            .unwrap_or(&input.classical.description),
        if none_solved {
            " None solved (0 of N): the model was there, but its load balance converged for \
             none of the N runs of that wheel and soil state, so it has no error to show."
        } else {
            ""
        }
    )));
    if !efficiency.is_empty() {
        b.push(Block::Heading("Tractive efficiency".into()));
        let points = |m: Option<f64>, w: Option<f64>| match (m, w) {
            (Some(m), Some(w)) => format!("{:.1} / {:.1}", 100.0 * m, 100.0 * w),
            _ => "–".to_string(),
        };
        b.push(Block::Table(Table {
            header: ["Wheel", "Soil", "Runs", "Classical", "Model", "Corrected"]
                .map(String::from)
                .to_vec(),
            rows: efficiency
                .iter()
                .map(|e| {
                    vec![
                        e.wheel.clone(),
                        e.soil_state.clone(),
                        e.runs.to_string(),
                        points(e.classical_mean, e.classical_worst),
                        points(e.model_mean, e.model_worst),
                        points(e.corrected_mean, e.corrected_worst),
                    ]
                })
                .collect(),
            widths: vec![0.5, 0.65, 0.45, 1.5, 1.5, 1.5],
            align: vec![
                Align::Left,
                Align::Left,
                Align::Right,
                Align::Right,
                Align::Right,
                Align::Right,
            ],
            size: 8.0,
        }));
        b.push(Block::Note(
            "Mean / worst absolute error of the tractive efficiency η = DP·r(1 − s)/T, in \
             efficiency points (|η_predicted − η_measured| × 100), over the runs with a measured \
             drawbar pull and a positive measured torque; a prediction with no positive torque \
             has no efficiency and is not counted. Absolute, not relative: η is near zero at low \
             slip, where a ratio to it means nothing."
                .into(),
        ));
    }

    b.push(Block::Heading("Fit".into()));
    if input.fits.is_empty() && input.coefficients.is_empty() {
        b.push(Block::Para(
            "No fit was given or made: corrected predictions are absent.".into(),
        ));
    }
    if !input.fits.is_empty() {
        b.push(Block::Table(Table {
            header: [
                "Group",
                "Points",
                "Parameters",
                "Reduced χ²",
                "AICc",
                "BIC",
                "R²",
                "Status",
            ]
            .map(String::from)
            .to_vec(),
            rows: input
                .fits
                .iter()
                .map(|f| {
                    vec![
                        f.group.clone(),
                        f.points.to_string(),
                        f.parameters.to_string(),
                        num(f.reduced_chi2, 3),
                        num(f.aicc, 1),
                        num(f.bic, 1),
                        num(f.r2, 4),
                        f.status.as_str().to_string(),
                    ]
                })
                .collect(),
            widths: vec![1.6, 0.6, 0.9, 0.9, 0.8, 0.8, 0.7, 1.1],
            align: vec![
                Align::Left,
                Align::Right,
                Align::Right,
                Align::Right,
                Align::Right,
                Align::Right,
                Align::Right,
                Align::Left,
            ],
            size: 8.5,
        }));
    }
    if !input.coefficients.is_empty() {
        b.push(Block::Table(Table {
            header: [
                "Group",
                "Parameter",
                "Value",
                "Std. error",
                "95 % interval",
                "Note",
            ]
            .map(String::from)
            .to_vec(),
            rows: input
                .coefficients
                .iter()
                .map(|c| {
                    let mut note = Vec::new();
                    match &c.one_sided {
                        Some(OneSided::BlockedAbove(k) | OneSided::BlockedBelow(k)) => {
                            note.push(format!("on {k}"))
                        }
                        Some(_) => note.push("at a bound".to_string()),
                        None if c.at_bound => note.push("at a bound".to_string()),
                        None => {}
                    }
                    if !c.identifiable {
                        note.push("not identifiable".to_string());
                    }
                    let mark = c.one_sided.as_ref().map_or("", |o| o.mark());
                    vec![
                        c.group.clone(),
                        c.name.clone(),
                        sig(c.value),
                        c.std_err.map(sig).unwrap_or_else(|| "–".into()),
                        c.ci95
                            // No-break spaces: an interval stays on one line.
                            .map(|(a, z)| format!("{}\u{a0}…\u{a0}{}{mark}", sig(a), sig(z)))
                            .unwrap_or_else(|| "–".into()),
                        note.join(", "),
                    ]
                })
                .collect(),
            widths: vec![1.5, 1.8, 0.9, 0.9, 1.7, 1.6],
            align: vec![
                Align::Left,
                Align::Left,
                Align::Right,
                Align::Right,
                Align::Right,
                Align::Left,
            ],
            // Small enough that the longest group and parameter names fit whole.
            size: 7.5,
        }));
        // One line per mark the table uses, in the marks' order.
        let mut kinds: Vec<&OneSided> = Vec::new();
        for c in &input.coefficients {
            if let Some(o) = &c.one_sided
                && !kinds.iter().any(|k| k.mark() == o.mark())
            {
                kinds.push(o);
            }
        }
        kinds.sort_by_key(|k| k.mark());
        if !kinds.is_empty() {
            b.push(Block::Note(
                kinds
                    .iter()
                    .map(|k| format!("{} {}.", k.mark(), k.meaning()))
                    .collect::<Vec<_>>()
                    .join(" "),
            ));
        }
    }

    let mut section = None;
    for (i, f) in figures.iter().enumerate() {
        if section != Some(f.section) {
            section = Some(f.section);
            b.push(Block::SoftBreak);
            b.push(Block::Heading(f.section.heading().into()));
            if f.section == Section::Slip
                && let Some(text) = crate::figures::slip_band_text(input)
            {
                b.push(Block::Para(text));
            }
            if f.section == Section::ThetaV
                && let Some(t) = &input.theta_v
            {
                b.extend(crate::theta_v::blocks(t));
            }
            if f.section == Section::Gravity
                && let Some(g) = &input.gravity
            {
                b.push(Block::Para(crate::gravity::intro(g)));
            }
        }
        b.push(Block::Figure(i));
    }
    if input.discovery.is_none() {
        if section != Some(Section::Discovery) {
            b.push(Block::Heading(Section::Discovery.heading().into()));
        }
        b.push(Block::Para(
            "No discovery was given (soilbin report --discovery DIR), so this section is left out."
                .into(),
        ));
    }

    if !input.notes.is_empty() {
        b.push(Block::SoftBreak);
        b.push(Block::Heading("Notes on the fit and the data".into()));
        for n in &input.notes {
            b.push(Block::Para(n.clone()));
        }
    }

    b.push(Block::PageBreak);
    b.push(Block::Heading(APPENDIX.into()));
    b.push(Block::Table(Table {
        header: [
            "Batch",
            "Soil",
            "Source",
            "Trials",
            "Dropped rows",
            "Spikes removed",
        ]
        .map(String::from)
        .to_vec(),
        rows: input
            .batches
            .iter()
            .map(|x| {
                vec![
                    x.name.clone(),
                    x.soil.clone(),
                    x.source_dir.clone(),
                    x.trials.to_string(),
                    x.dropped_rows.to_string(),
                    x.spikes_removed.to_string(),
                ]
            })
            .collect(),
        widths: vec![1.3, 1.6, 2.0, 0.6, 0.9, 1.0],
        align: vec![
            Align::Left,
            Align::Left,
            Align::Left,
            Align::Right,
            Align::Right,
            Align::Right,
        ],
        size: 8.5,
    }));
    b.push(Block::Note(
        "Dropped rows: logged rows with an empty cell, left out. Spikes removed: isolated samples \
         more than 7 noise deviations from their neighbourhood, replaced by the filter. Per file \
         below (– for a file that holds no runs: batch.toml, plate and shear tests), with each \
         file's size and full SHA-256."
            .into(),
    ));
    let count = |v: Option<u64>| v.map_or_else(|| "–".to_string(), |v| v.to_string());
    for x in &input.batches {
        if x.files.is_empty() {
            continue;
        }
        b.push(Block::Para(format!("Files of batch {}:", x.name)));
        b.push(Block::Table(Table {
            header: [
                "File",
                "Bytes",
                "Runs",
                "Dropped rows",
                "Spikes removed",
                "SHA-256",
            ]
            .map(String::from)
            .to_vec(),
            rows: x
                .files
                .iter()
                .map(|f| {
                    vec![
                        f.path.clone(),
                        f.size_bytes.to_string(),
                        count(f.runs),
                        count(f.dropped_rows),
                        count(f.spikes_removed),
                        f.sha256.clone(),
                    ]
                })
                .collect(),
            widths: vec![1.6, 0.55, 0.4, 0.6, 0.6, 3.4],
            align: vec![
                Align::Left,
                Align::Right,
                Align::Right,
                Align::Right,
                Align::Right,
                Align::Left,
            ],
            size: 6.5,
        }));
    }
    b
}
