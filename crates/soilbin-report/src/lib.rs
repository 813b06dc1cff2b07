//! soilbin-report: figures (SVG, plotters) and documents (PDF with selectable text, HTML, a
//! JSON summary) of soilbin's results.
//!
//! The crate depends on no other soilbin crate: the caller fills a [`ReportInput`] (plain data
//! with SI units in the field names) from ingest, fit, model and discover, and [`render`] turns
//! it into a [`Report`]. Nothing here computes physics.

pub mod document;
pub mod figures;
mod gravity;
mod html;
pub mod input;
pub mod pdf;
mod plot;
#[cfg(test)]
mod sample;
pub mod summary;
mod theta_v;

pub use figures::{Figure, LoadLevel, Section, figures, level_of, load_levels, rmse_r2};
pub use input::*;
pub use summary::Summary;

/// A rendered report: what `soilbin report` writes into its output folder.
#[derive(Debug, Clone)]
pub struct Report {
    /// `figures/<id>.svg`.
    pub figures: Vec<Figure>,
    /// `report.pdf`.
    pub pdf: Vec<u8>,
    /// `report.html`.
    pub html: String,
    /// `summary.json`.
    pub summary: Summary,
}

/// Draw every figure and assemble the documents.
pub fn render(input: &ReportInput) -> Result<Report, ReportError> {
    let figures = figures::figures(input)?;
    let blocks = document::blocks(input, &figures);
    let (pdf, figure_pages, pages) = pdf::write(&input.title, &blocks, &figures)?;
    let html = html::write(&input.title, &blocks, &figures);
    let summary = summary::summary(input, &figures, &figure_pages, pages);
    Ok(Report {
        figures,
        pdf,
        html,
        summary,
    })
}

/// Parse an SVG the way the PDF writer does (DejaVu fonts, sans-serif = DejaVu Sans); returns
/// its size in px. For checking written figures.
pub fn parse_svg(svg: &str) -> Result<(f32, f32), ReportError> {
    let tree = usvg::Tree::from_str(svg, &pdf::svg_options()).map_err(|e| ReportError::Svg {
        figure: String::new(),
        message: e.to_string(),
    })?;
    Ok((tree.size().width(), tree.size().height()))
}

/// JSON Schemas of the files this crate writes: (file name in schemas/, schema).
pub fn json_schemas() -> Vec<(&'static str, schemars::Schema)> {
    vec![("report-summary.schema.json", schemars::schema_for!(Summary))]
}

/// What can go wrong while drawing or assembling a report; each variant names the figure or
/// the part of the document and carries the library's own words.
#[derive(Debug, thiserror::Error)]
pub enum ReportError {
    /// plotters refused to draw a figure.
    #[error("figure {figure}: drawing failed: {message}")]
    Plot {
        /// The figure's title.
        figure: String,
        /// plotters' error.
        message: String,
    },
    /// A figure's SVG did not parse.
    #[error("figure {figure}: SVG does not parse: {message}")]
    Svg {
        /// The figure's id (empty for an SVG given to [`parse_svg`]).
        figure: String,
        /// usvg's error.
        message: String,
    },
    /// A bundled font did not load.
    #[error("the bundled font {font} does not load")]
    Font {
        /// Which font.
        font: &'static str,
    },
    /// A page or a figure has a size the PDF writer refuses (width, height in pt).
    #[error("{what}: size {width} × {height} pt is not drawable")]
    Size {
        /// Which page or figure.
        what: String,
        width: f32,
        height: f32,
    },
    /// A figure did not draw into the PDF.
    #[error("figure {figure} did not draw into the PDF")]
    Draw {
        /// The figure's id.
        figure: String,
    },
    /// krilla refused to finish the document.
    #[error("writing the PDF: {message}")]
    Pdf {
        /// krilla's error.
        message: String,
    },
}

#[cfg(test)]
mod tests;
