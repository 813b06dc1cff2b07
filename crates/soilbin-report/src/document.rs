//! The report as a list of blocks, rendered by both the PDF and the HTML writer, so the two
//! documents carry the same content.

use crate::figures::{Figure, Section};
use crate::input::ReportInput;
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

/// "mean / worst" as percentages; "–" when either is absent.
fn pair(mean: Option<f64>, worst: Option<f64>) -> String {
    match (mean, worst) {
        (Some(_), Some(_)) => format!("{} / {}", percent(mean), percent(worst)),
        _ => "–".into(),
    }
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

/// The blocks of the report, in order.
pub fn blocks(input: &ReportInput, figures: &[Figure]) -> Vec<Block> {
    let errors = &input.error_table;
    let mut b = vec![Block::Title(input.title.clone())];
    let wheels: Vec<String> = input
        .wheels
        .iter()
        .map(|w| {
            if w.lug_count > 0 {
                format!(
                    "{} ({}, r = {:.0} mm, b = {:.0} mm, {} lugs of {:.0} mm)",
                    w.id,
                    w.shape,
                    w.radius_m * 1000.0,
                    w.width_m * 1000.0,
                    w.lug_count,
                    w.lug_height_m * 1000.0
                )
            } else {
                format!(
                    "{} ({}, r = {:.0} mm, b = {:.0} mm, smooth)",
                    w.id,
                    w.shape,
                    w.radius_m * 1000.0,
                    w.width_m * 1000.0
                )
            }
        })
        .collect();
    b.push(Block::Para(format!(
        "{} runs from {} batch{}; wheels: {}. Made by soilbin {}.",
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
    for n in &input.notes {
        b.push(Block::Para(n.clone()));
    }

    b.push(Block::Heading("Provenance".into()));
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
         more than 7 noise deviations from their neighbourhood, replaced by the filter."
            .into(),
    ));
    let files: Vec<Vec<String>> = input
        .batches
        .iter()
        .flat_map(|x| {
            x.files.iter().map(move |f| {
                vec![
                    x.name.clone(),
                    f.path.clone(),
                    f.size_bytes.to_string(),
                    f.sha256.clone(),
                ]
            })
        })
        .collect();
    if !files.is_empty() {
        b.push(Block::Table(Table {
            header: ["Batch", "File", "Bytes", "SHA-256"]
                .map(String::from)
                .to_vec(),
            rows: files,
            widths: vec![1.0, 1.5, 0.6, 3.6],
            align: vec![Align::Left, Align::Left, Align::Right, Align::Left],
            size: 6.5,
        }));
    }

    b.push(Block::PageBreak);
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
                    pair(e.classical_mean, e.classical_worst),
                    pair(e.model_mean, e.model_worst),
                    pair(e.corrected_mean, e.corrected_worst),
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
    b.push(Block::Note(format!(
        "Relative error |predicted − measured| / |measured| over the runs of each wheel and soil \
         state; for drawbar pull and rolling resistance below 5 % of the load, relative to the \
         load. A quantity a wheel's runs do not measure has no row (not measured). Classical: {}. \
         Model: the fitted model (its effects, no correction factors; – when no effect was \
         fitted). Corrected: the fitted model times its correction factors.",
        input
            .classical
            .description
            .strip_prefix("classical: ")
            .unwrap_or(&input.classical.description)
    )));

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
                    if c.at_bound {
                        note.push("at a bound");
                    }
                    if !c.identifiable {
                        note.push("not identifiable");
                    }
                    vec![
                        c.group.clone(),
                        c.name.clone(),
                        sig(c.value),
                        c.std_err.map(sig).unwrap_or_else(|| "–".into()),
                        c.ci95
                            .map(|(a, z)| format!("{} … {}", sig(a), sig(z)))
                            .unwrap_or_else(|| "–".into()),
                        note.join(", "),
                    ]
                })
                .collect(),
            widths: vec![1.5, 1.8, 0.9, 0.9, 1.7, 1.0],
            align: vec![
                Align::Left,
                Align::Left,
                Align::Right,
                Align::Right,
                Align::Right,
                Align::Left,
            ],
            size: 8.5,
        }));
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
    b
}
