//! A small declarative layer over plotters: a figure is a title, a legend strip (outside the
//! data) and a grid of panels; a panel is axes with units and a list of layers. Every figure
//! is drawn by the same code, so fonts, margins, legends and tick formats agree everywhere.

use plotters::coord::Shift;
use plotters::coord::types::RangedCoordf64;
use plotters::element::{Circle, DashedPathElement, PathElement, Rectangle, Text};
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use crate::ReportError;

/// The generic family plotters writes; the PDF's font database maps it to DejaVu Sans.
pub const FONT: &str = "sans-serif";
/// Figure width, px.
pub const WIDTH: u32 = 800;

const TITLE_H: u32 = 34;
const LEGEND_ROW_H: u32 = 22;
const TICK_SIZE: f64 = 14.0;
const DESC_SIZE: f64 = 15.0;
const CAPTION_SIZE: f64 = 16.0;
const LEGEND_SIZE: f64 = 14.0;

/// Colours for wheels (index in the report's wheel list): Okabe-Ito's colour-blind-safe hues,
/// the pale ones (orange, sky blue, reddish purple) replaced by darker ones, so that every line
/// and marker has a contrast of at least 3:1 on white (WCAG's rule for graphics;
/// [`contrast_on_white`], checked by a test).
pub const WHEEL_COLOURS: [RGBColor; 6] = [
    RGBColor(0, 114, 178),
    RGBColor(213, 94, 0),
    RGBColor(0, 158, 115),
    RGBColor(190, 100, 150),
    RGBColor(153, 120, 0),
    RGBColor(136, 34, 85),
];
/// The least contrast on white of a line or marker colour (WCAG 2's 3:1 for graphics).
#[cfg(test)]
pub const MIN_CONTRAST: f64 = 3.0;

/// WCAG 2 contrast ratio of a colour against white: (1 + 0.05) / (L + 0.05), L the relative
/// luminance of the sRGB colour.
#[cfg(test)]
pub fn contrast_on_white(c: RGBColor) -> f64 {
    let lin = |v: u8| {
        let v = f64::from(v) / 255.0;
        if v <= 0.04045 {
            v / 12.92
        } else {
            ((v + 0.055) / 1.055).powf(2.4)
        }
    };
    let l = 0.2126 * lin(c.0) + 0.7152 * lin(c.1) + 0.0722 * lin(c.2);
    1.05 / (l + 0.05)
}
/// Colours for series that are not wheels (values of a parameter, steps).
pub const SERIES_COLOURS: [RGBColor; 4] = [
    RGBColor(0, 90, 160),
    RGBColor(200, 80, 0),
    RGBColor(0, 140, 100),
    RGBColor(120, 60, 150),
];
/// Opacity of a [`Layer::Area`], so that overlapping bands stay readable.
pub const AREA_OPACITY: f64 = 0.16;
pub const GREY: RGBColor = RGBColor(110, 110, 110);
pub const LIGHT: RGBColor = RGBColor(235, 235, 235);

/// A marker shape.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Marker {
    Circle,
    Triangle,
    Square,
    Diamond,
}

impl Marker {
    pub const ALL: [Marker; 4] = [
        Marker::Circle,
        Marker::Triangle,
        Marker::Square,
        Marker::Diamond,
    ];
}

/// How a legend entry is drawn.
#[derive(Debug, Clone, Copy)]
pub enum Glyph {
    Line {
        colour: RGBColor,
        dashed: bool,
    },
    Marker {
        colour: RGBColor,
        marker: Marker,
    },
    Patch {
        colour: RGBColor,
    },
    /// A solid line over a shaded patch: a curve with its band.
    LineOnPatch {
        colour: RGBColor,
        patch: RGBColor,
    },
}

#[derive(Debug, Clone)]
pub struct LegendEntry {
    pub label: String,
    pub glyph: Glyph,
}

impl LegendEntry {
    pub fn new(label: impl Into<String>, glyph: Glyph) -> Self {
        LegendEntry {
            label: label.into(),
            glyph,
        }
    }
}

/// What a panel draws, in data coordinates.
#[derive(Debug, Clone)]
pub enum Layer {
    Line {
        points: Vec<(f64, f64)>,
        colour: RGBColor,
        dashed: bool,
    },
    Points {
        points: Vec<(f64, f64)>,
        colour: RGBColor,
        marker: Marker,
    },
    /// (x, y, half-width of the error bar).
    ErrorPoints {
        points: Vec<(f64, f64, f64)>,
        colour: RGBColor,
        marker: Marker,
    },
    /// A shaded vertical band from x0 to x1 over the whole height.
    Band { x0: f64, x1: f64, colour: RGBColor },
    /// A shaded area between two curves, (x, lower y, upper y) in increasing x: a prediction
    /// band around a line.
    Area {
        points: Vec<(f64, f64, f64)>,
        colour: RGBColor,
    },
    /// A vertical line over the whole height, labelled at the top.
    VLine {
        x: f64,
        colour: RGBColor,
        label: String,
    },
    /// A horizontal reference line (e.g. zero residual).
    HLine { y: f64 },
    /// The 1:1 line of a parity plot.
    Diagonal,
}

#[derive(Debug, Clone)]
pub struct Panel {
    pub title: String,
    pub x_label: String,
    pub y_label: String,
    pub layers: Vec<Layer>,
    /// Fixed ranges (otherwise from the data, padded).
    pub x_range: Option<(f64, f64)>,
    pub y_range: Option<(f64, f64)>,
    /// Extend the automatic y range to 0.
    pub y_zero: bool,
    /// A legend strip above this panel only (e.g. the values of a parameter).
    pub legend: Vec<LegendEntry>,
    /// Shown in the middle of an empty panel.
    pub empty_text: String,
    /// Lines written inside the plot at its top left, on a white box (e.g. a parity plot's
    /// RMSE and R², or that the curves of a panel overlap).
    pub note: Vec<String>,
}

impl Panel {
    pub fn new(
        title: impl Into<String>,
        x_label: impl Into<String>,
        y_label: impl Into<String>,
    ) -> Self {
        Panel {
            title: title.into(),
            x_label: x_label.into(),
            y_label: y_label.into(),
            layers: Vec::new(),
            x_range: None,
            y_range: None,
            y_zero: false,
            legend: Vec::new(),
            empty_text: "no data".into(),
            note: Vec::new(),
        }
    }

    fn has_data(&self) -> bool {
        self.layers.iter().any(|l| match l {
            Layer::Line { points, .. } | Layer::Points { points, .. } => !points.is_empty(),
            Layer::ErrorPoints { points, .. } | Layer::Area { points, .. } => !points.is_empty(),
            _ => false,
        })
    }

    /// Data extent (x and y) over layers that carry points.
    pub fn extent(&self) -> Option<((f64, f64), (f64, f64))> {
        let mut xs = Range::default();
        let mut ys = Range::default();
        for l in &self.layers {
            match l {
                Layer::Line { points, .. } | Layer::Points { points, .. } => {
                    for &(x, y) in points {
                        xs.add(x);
                        ys.add(y);
                    }
                }
                Layer::ErrorPoints { points, .. } => {
                    for &(x, y, e) in points {
                        xs.add(x);
                        ys.add(y - e);
                        ys.add(y + e);
                    }
                }
                Layer::Area { points, .. } => {
                    for &(x, lo, hi) in points {
                        xs.add(x);
                        ys.add(lo);
                        ys.add(hi);
                    }
                }
                Layer::Band { x0, x1, .. } => {
                    xs.add(*x0);
                    xs.add(*x1);
                }
                Layer::VLine { x, .. } => xs.add(*x),
                Layer::HLine { y } => ys.add(*y),
                Layer::Diagonal => {}
            }
        }
        Some((xs.get()?, ys.get()?))
    }
}

#[derive(Debug, Default, Clone, Copy)]
struct Range(Option<(f64, f64)>);

impl Range {
    fn add(&mut self, v: f64) {
        if !v.is_finite() {
            return;
        }
        self.0 = Some(match self.0 {
            None => (v, v),
            Some((a, b)) => (a.min(v), b.max(v)),
        });
    }
    fn get(self) -> Option<(f64, f64)> {
        self.0
    }
}

/// Pad a data range by 6 % on each side; a degenerate range gets a unit-sized window.
pub fn pad((a, b): (f64, f64)) -> (f64, f64) {
    if (b - a).abs() < 1e-12 * (a.abs() + b.abs()).max(1e-300) || b <= a {
        let w = if a == 0.0 { 1.0 } else { a.abs() * 0.1 };
        return (a - w, b + w);
    }
    let m = 0.06 * (b - a);
    (a - m, b + m)
}

/// Tick labels with as many decimals as the range needs, no float noise ("0.30000000004").
pub fn tick_label(v: f64, span: f64) -> String {
    if span <= 0.0 || !span.is_finite() {
        return format!("{v}");
    }
    let step = span / 6.0;
    let decimals = (-step.log10().floor()).max(0.0) as usize;
    let decimals = decimals.min(6);
    let s = format!("{v:.decimals$}");
    if s.starts_with('-') && s[1..].chars().all(|c| c == '0' || c == '.') {
        s[1..].to_string()
    } else {
        s
    }
}

/// plotters' error; [`render`] names the figure.
fn err<E: std::fmt::Debug>(e: E) -> ReportError {
    ReportError::Plot {
        figure: String::new(),
        message: format!("{e:?}"),
    }
}

/// Estimated width of a label in px at a plotters font size (generous, so nothing overlaps).
fn text_width(text: &str, size: f64) -> u32 {
    (text.chars().count() as f64 * size / 1.24 * 0.58).ceil() as u32
}

fn legend_rows(entries: &[LegendEntry], width: u32) -> Vec<Vec<&LegendEntry>> {
    let mut rows: Vec<Vec<&LegendEntry>> = Vec::new();
    let mut used = u32::MAX;
    for e in entries {
        let w = entry_width(e);
        if used.saturating_add(w) > width.saturating_sub(20) {
            rows.push(Vec::new());
            used = 10;
        }
        if let Some(r) = rows.last_mut() {
            r.push(e);
        }
        used += w;
    }
    rows
}

fn entry_width(e: &LegendEntry) -> u32 {
    34 + text_width(&e.label, LEGEND_SIZE) + 22
}

fn draw_marker<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    at: (i32, i32),
    colour: RGBColor,
    marker: Marker,
    size: i32,
) -> Result<(), ReportError> {
    let style = colour.filled();
    match marker {
        Marker::Circle => area.draw(&Circle::new(at, size, style)).map_err(err),
        Marker::Triangle => {
            let (x, y) = at;
            let s = size + 1;
            area.draw(&Polygon::new(
                vec![(x, y - s), (x - s, y + s - 1), (x + s, y + s - 1)],
                style,
            ))
            .map_err(err)
        }
        Marker::Square => {
            let (x, y) = at;
            let s = size - 1;
            area.draw(&Rectangle::new([(x - s, y - s), (x + s, y + s)], style))
                .map_err(err)
        }
        Marker::Diamond => {
            let (x, y) = at;
            let s = size + 1;
            area.draw(&Polygon::new(
                vec![(x, y - s), (x + s, y), (x, y + s), (x - s, y)],
                style,
            ))
            .map_err(err)
        }
    }
}

fn draw_legend<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    entries: &[LegendEntry],
    width: u32,
) -> Result<(), ReportError> {
    let style = TextStyle::from((FONT, LEGEND_SIZE).into_font())
        .color(&BLACK)
        .pos(Pos::new(HPos::Left, VPos::Center));
    for (r, row) in legend_rows(entries, width).iter().enumerate() {
        let total: u32 = row.iter().map(|e| entry_width(e)).sum();
        let mut x = (width.saturating_sub(total) / 2) as i32;
        let y = (r as u32 * LEGEND_ROW_H + LEGEND_ROW_H / 2) as i32;
        for e in row {
            match e.glyph {
                Glyph::Line { colour, dashed } => {
                    let pts = vec![(x, y), (x + 28, y)];
                    if dashed {
                        area.draw(&DashedPathElement::new(pts, 5, 3, colour.stroke_width(2)))
                            .map_err(err)?;
                    } else {
                        area.draw(&PathElement::new(pts, colour.stroke_width(2)))
                            .map_err(err)?;
                    }
                }
                Glyph::Marker { colour, marker } => {
                    draw_marker(area, (x + 14, y), colour, marker, 4)?
                }
                Glyph::Patch { colour } => {
                    area.draw(&Rectangle::new(
                        [(x + 4, y - 6), (x + 24, y + 6)],
                        colour.filled(),
                    ))
                    .map_err(err)?;
                }
                Glyph::LineOnPatch { colour, patch } => {
                    area.draw(&Rectangle::new(
                        [(x + 1, y - 6), (x + 27, y + 6)],
                        patch.filled(),
                    ))
                    .map_err(err)?;
                    area.draw(&PathElement::new(
                        vec![(x, y), (x + 28, y)],
                        colour.stroke_width(2),
                    ))
                    .map_err(err)?;
                }
            }
            area.draw(&Text::new(e.label.clone(), (x + 34, y), style.clone()))
                .map_err(err)?;
            x += entry_width(e) as i32;
        }
    }
    Ok(())
}

/// A figure: title, legend strip, `rows × cols` panels of `panel_h` px each (row-major).
#[derive(Debug, Clone)]
pub struct FigureSpec {
    pub title: String,
    pub legend: Vec<LegendEntry>,
    pub cols: usize,
    pub panel_h: u32,
    pub panels: Vec<PanelKind>,
}

/// A panel: x-y axes, or a bar chart over named categories.
#[derive(Debug, Clone)]
pub enum PanelKind {
    Xy(Panel),
    Bars(BarPanel),
}

/// Bars over named categories; each category may carry several bars (one per series).
#[derive(Debug, Clone)]
pub struct BarPanel {
    pub title: String,
    pub categories: Vec<String>,
    pub y_label: String,
    /// Per series: colour and one value per category.
    pub series: Vec<(RGBColor, Vec<f64>)>,
    /// Per-category colours overriding a single series' colour (e.g. accepted/rejected steps).
    pub bar_colours: Vec<RGBColor>,
    /// Logarithmic value axis (decades).
    pub log_y: bool,
}

#[cfg(test)]
thread_local! {
    /// Every figure rendered on this thread, for tests that check what was drawn.
    pub static RENDERED: std::cell::RefCell<Vec<FigureSpec>> = const { std::cell::RefCell::new(Vec::new()) };
}

/// Render a figure into an SVG string.
pub fn render(spec: &FigureSpec) -> Result<String, ReportError> {
    #[cfg(test)]
    RENDERED.with(|r| r.borrow_mut().push(spec.clone()));
    draw(spec).map_err(|e| match e {
        ReportError::Plot { message, .. } => ReportError::Plot {
            figure: spec.title.clone(),
            message,
        },
        other => other,
    })
}

fn draw(spec: &FigureSpec) -> Result<String, ReportError> {
    let rows_n = spec.panels.len().div_ceil(spec.cols.max(1));
    let legend_h = legend_rows(&spec.legend, WIDTH).len() as u32 * LEGEND_ROW_H;
    let height = TITLE_H + legend_h + rows_n as u32 * spec.panel_h + 6;
    let mut svg = String::new();
    let mut raw = Vec::new();
    {
        let root = SVGBackend::with_string(&mut svg, (WIDTH, height)).into_drawing_area();
        root.fill(&WHITE).map_err(err)?;
        let (title, rest) = root.split_vertically(TITLE_H);
        title
            .draw(&Text::new(
                spec.title.clone(),
                (WIDTH as i32 / 2, TITLE_H as i32 / 2 + 2),
                TextStyle::from((FONT, 19.0).into_font().style(FontStyle::Bold))
                    .color(&BLACK)
                    .pos(Pos::new(HPos::Center, VPos::Center)),
            ))
            .map_err(err)?;
        let (legend, body) = rest.split_vertically(legend_h);
        draw_legend(&legend, &spec.legend, WIDTH)?;
        let (body, _) = body.split_vertically(rows_n as u32 * spec.panel_h);
        // Panels of one figure reserve the same legend height, so their plots line up.
        let panel_w = WIDTH / spec.cols.max(1) as u32;
        let panel_legend_rows = spec
            .panels
            .iter()
            .map(|p| match p {
                PanelKind::Xy(p) => legend_rows(&p.legend, panel_w).len(),
                PanelKind::Bars(_) => 0,
            })
            .max()
            .unwrap_or(0);
        let areas = body.split_evenly((rows_n.max(1), spec.cols.max(1)));
        for (area, panel) in areas.iter().zip(&spec.panels) {
            match panel {
                PanelKind::Xy(p) => draw_xy(area, p, panel_legend_rows, &mut raw)?,
                PanelKind::Bars(b) => draw_bars(area, b)?,
            }
        }
        root.present().map_err(err)?;
    }
    Ok(splice(&svg, &raw))
}

fn draw_xy<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    p: &Panel,
    legend_rows_n: usize,
    raw: &mut Vec<String>,
) -> Result<(), ReportError> {
    // With a panel legend: caption, then the legend, then the plot (the legend never covers data).
    let (area, caption) = if p.legend.is_empty() {
        (area.clone(), true)
    } else {
        let w = area.dim_in_pixel().0;
        let h = legend_rows_n as u32 * LEGEND_ROW_H;
        let (top, plot) = area.split_vertically(h + 24);
        let (cap, leg) = top.split_vertically(24);
        cap.draw(&Text::new(
            p.title.clone(),
            (w as i32 / 2, 12),
            TextStyle::from((FONT, CAPTION_SIZE).into_font())
                .color(&BLACK)
                .pos(Pos::new(HPos::Center, VPos::Center)),
        ))
        .map_err(err)?;
        draw_legend(&leg, &p.legend, w)?;
        (plot, false)
    };
    let extent = p.extent();
    let (mut x, mut y) = match extent {
        Some((x, y)) => (pad(x), pad(y)),
        None => ((0.0, 1.0), (0.0, 1.0)),
    };
    if p.y_zero {
        let (a, b) = extent.map(|e| e.1).unwrap_or((0.0, 1.0));
        y = pad((a.min(0.0), b.max(0.0)));
    }
    if p.layers.iter().any(|l| matches!(l, Layer::Diagonal)) {
        let lo = x.0.min(y.0);
        let hi = x.1.max(y.1);
        x = (lo, hi);
        y = (lo, hi);
    }
    if let Some(r) = p.x_range {
        x = r;
    }
    if let Some(r) = p.y_range {
        y = r;
    }
    let mut builder = ChartBuilder::on(&area);
    if caption {
        builder.caption(&p.title, (FONT, CAPTION_SIZE));
    }
    let mut chart = builder
        .margin_left(6)
        .margin_right(16)
        .margin_top(4)
        .margin_bottom(4)
        .x_label_area_size(44)
        .y_label_area_size(70)
        .build_cartesian_2d(x.0..x.1, y.0..y.1)
        .map_err(err)?;
    let (xs, ys) = (x.1 - x.0, y.1 - y.0);
    let xf = move |v: &f64| tick_label(*v, xs);
    let yf = move |v: &f64| tick_label(*v, ys);
    chart
        .configure_mesh()
        .x_desc(p.x_label.clone())
        .y_desc(p.y_label.clone())
        .label_style((FONT, TICK_SIZE))
        .axis_desc_style((FONT, DESC_SIZE))
        .x_labels(7)
        .y_labels(6)
        .x_label_formatter(&xf)
        .y_label_formatter(&yf)
        .light_line_style(WHITE)
        .bold_line_style(LIGHT)
        .draw()
        .map_err(err)?;
    let label_style = TextStyle::from((FONT, 13.0).into_font())
        .color(&BLACK)
        .pos(Pos::new(HPos::Left, VPos::Top));
    // Backgrounds first, then shaded areas, then reference lines, then data.
    for l in &p.layers {
        if let Layer::Band { x0, x1, colour } = l {
            chart
                .draw_series(std::iter::once(Rectangle::new(
                    [(*x0, y.0), (*x1, y.1)],
                    colour.mix(0.18).filled(),
                )))
                .map_err(err)?;
        }
    }
    // Curves and areas go in with fractional pixel coordinates (plotters' backend rounds every
    // coordinate to a whole pixel, which draws a flat curve as steps), clipped to the plot.
    let px = Pixels::of(&chart, x, y);
    for l in &p.layers {
        if let Layer::Area { points, colour } = l {
            // The upper edge forward, the lower edge back; points with a non-finite value
            // are left out (the caller splits an area at its gaps).
            let pts: Vec<(f64, f64, f64)> = points
                .iter()
                .copied()
                .filter(|(a, lo, hi)| a.is_finite() && lo.is_finite() && hi.is_finite())
                .collect();
            if pts.len() < 2 {
                continue;
            }
            let outline: Vec<(f64, f64)> = pts
                .iter()
                .map(|&(a, _, hi)| px.at(a, hi))
                .chain(pts.iter().rev().map(|&(a, lo, _)| px.at(a, lo)))
                .collect();
            let clipped = clip_polygon(&outline, px.rect());
            if clipped.len() >= 3 {
                let e = format!(
                    "<polygon class=\"area\" fill=\"{}\" opacity=\"{AREA_OPACITY}\" stroke=\"none\" points=\"{}\"/>",
                    hex(*colour),
                    svg_points(&clipped)
                );
                placeholder(&area, raw, e)?;
            }
        }
    }
    for l in &p.layers {
        match l {
            Layer::HLine { y: v } => {
                chart
                    .draw_series(std::iter::once(PathElement::new(
                        vec![(x.0, *v), (x.1, *v)],
                        GREY.stroke_width(1),
                    )))
                    .map_err(err)?;
            }
            Layer::Diagonal => {
                chart
                    .draw_series(std::iter::once(DashedPathElement::new(
                        vec![(x.0, x.0), (x.1, x.1)],
                        6,
                        4,
                        GREY.stroke_width(1),
                    )))
                    .map_err(err)?;
            }
            Layer::VLine {
                x: v,
                colour,
                label,
            } => {
                chart
                    .draw_series(std::iter::once(DashedPathElement::new(
                        vec![(*v, y.0), (*v, y.1)],
                        4,
                        3,
                        colour.stroke_width(1),
                    )))
                    .map_err(err)?;
                let plot = chart.plotting_area();
                let (px, py) = chart.backend_coord(&(*v, y.1));
                let (ox, oy) = plot.get_base_pixel();
                plot.strip_coord_spec()
                    .draw(&Text::new(
                        label.clone(),
                        (px - ox + 3, py - oy + 3),
                        label_style.clone().color(colour),
                    ))
                    .map_err(err)?;
            }
            _ => {}
        }
    }
    for l in &p.layers {
        match l {
            Layer::Line {
                points,
                colour,
                dashed,
            } => {
                let pts: Vec<(f64, f64)> = points
                    .iter()
                    .copied()
                    .filter(|(a, b)| a.is_finite() && b.is_finite())
                    .map(|(a, b)| px.at(a, b))
                    .collect();
                for piece in clip_polyline(&pts, px.rect()) {
                    let e = format!(
                        "<polyline class=\"curve\" fill=\"none\" stroke=\"{}\" stroke-width=\"2\" stroke-linejoin=\"round\"{} points=\"{}\"/>",
                        hex(*colour),
                        if *dashed {
                            " stroke-dasharray=\"7 4\""
                        } else {
                            ""
                        },
                        svg_points(&piece)
                    );
                    placeholder(&area, raw, e)?;
                }
            }
            Layer::Points {
                points,
                colour,
                marker,
            } => {
                let plot = chart.plotting_area().strip_coord_spec();
                let (ox, oy) = chart.plotting_area().get_base_pixel();
                for &(a, b) in points {
                    if a.is_finite()
                        && b.is_finite()
                        && a >= x.0
                        && a <= x.1
                        && b >= y.0
                        && b <= y.1
                    {
                        let (px, py) = chart.backend_coord(&(a, b));
                        draw_marker(&plot, (px - ox, py - oy), *colour, *marker, 4)?;
                    }
                }
            }
            Layer::ErrorPoints {
                points,
                colour,
                marker,
            } => {
                chart
                    .draw_series(points.iter().filter(|p| p.2 > 0.0).map(|&(a, b, e)| {
                        ErrorBar::new_vertical(a, b - e, b, b + e, colour.stroke_width(1), 8)
                    }))
                    .map_err(err)?;
                let plot = chart.plotting_area().strip_coord_spec();
                let (ox, oy) = chart.plotting_area().get_base_pixel();
                for &(a, b, _) in points {
                    if a.is_finite()
                        && b.is_finite()
                        && a >= x.0
                        && a <= x.1
                        && b >= y.0
                        && b <= y.1
                    {
                        let (px, py) = chart.backend_coord(&(a, b));
                        draw_marker(&plot, (px - ox, py - oy), *colour, *marker, 4)?;
                    }
                }
            }
            _ => {}
        }
    }
    if !p.note.is_empty() {
        let plot = chart.plotting_area().strip_coord_spec();
        let size = 13.0;
        let lead = 16;
        let w = p
            .note
            .iter()
            .map(|t| text_width(t, size))
            .max()
            .unwrap_or(0) as i32;
        let h = lead * p.note.len() as i32;
        plot.draw(&Rectangle::new(
            [(4, 4), (w + 14, h + 8)],
            WHITE.mix(0.85).filled(),
        ))
        .map_err(err)?;
        for (i, t) in p.note.iter().enumerate() {
            plot.draw(&Text::new(
                t.clone(),
                (9, 6 + lead * i as i32),
                TextStyle::from((FONT, size).into_font())
                    .color(&NOTE_TEXT)
                    .pos(Pos::new(HPos::Left, VPos::Top)),
            ))
            .map_err(err)?;
        }
    }
    if !p.has_data() {
        let plot = chart.plotting_area().strip_coord_spec();
        let (w, h) = plot.dim_in_pixel();
        plot.draw(&Text::new(
            p.empty_text.clone(),
            (w as i32 / 2, h as i32 / 2),
            TextStyle::from((FONT, 15.0).into_font())
                .color(&GREY)
                .pos(Pos::new(HPos::Center, VPos::Center)),
        ))
        .map_err(err)?;
    }
    Ok(())
}

/// The colour of a panel's note.
const NOTE_TEXT: RGBColor = RGBColor(40, 40, 40);

/// Data → pixel coordinates of a chart as real numbers: the same linear map plotters uses,
/// without its rounding to whole pixels.
struct Pixels {
    x: (f64, f64),
    y: (f64, f64),
    px: (f64, f64),
    py: (f64, f64),
}

impl Pixels {
    fn of<DB: DrawingBackend>(
        chart: &ChartContext<'_, DB, Cartesian2d<RangedCoordf64, RangedCoordf64>>,
        x: (f64, f64),
        y: (f64, f64),
    ) -> Pixels {
        // The corners of the data range map to whole pixels exactly (plotters' map at 0 and 1).
        let (x0, y0) = chart.backend_coord(&(x.0, y.0));
        let (x1, y1) = chart.backend_coord(&(x.1, y.1));
        Pixels {
            x,
            y,
            px: (f64::from(x0), f64::from(x1)),
            py: (f64::from(y0), f64::from(y1)),
        }
    }
    fn at(&self, a: f64, b: f64) -> (f64, f64) {
        let f = |v: f64, (d0, d1): (f64, f64), (p0, p1): (f64, f64)| {
            if d1 == d0 {
                (p0 + p1) / 2.0
            } else {
                p0 + (v - d0) / (d1 - d0) * (p1 - p0)
            }
        };
        (f(a, self.x, self.px), f(b, self.y, self.py))
    }
    /// The plot rectangle in pixels: (left, top, right, bottom).
    fn rect(&self) -> (f64, f64, f64, f64) {
        (
            self.px.0.min(self.px.1),
            self.py.0.min(self.py.1),
            self.px.0.max(self.px.1),
            self.py.0.max(self.py.1),
        )
    }
}

/// The prefix of the placeholder texts that [`splice`] replaces by raw SVG elements.
const RAW_MARK: &str = "soilbin-raw-element-";

/// Queue a raw SVG element and draw a placeholder text where it goes in the drawing order.
fn placeholder<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    raw: &mut Vec<String>,
    element: String,
) -> Result<(), ReportError> {
    let k = raw.len();
    raw.push(element);
    area.draw(&Text::new(
        format!("{RAW_MARK}{k}"),
        (0, 0),
        TextStyle::from((FONT, 10.0).into_font()).color(&BLACK),
    ))
    .map_err(err)
}

/// Replace each placeholder text of `svg` by its raw element.
fn splice(svg: &str, raw: &[String]) -> String {
    let mut out = String::with_capacity(svg.len() + raw.iter().map(String::len).sum::<usize>());
    let mut rest = svg;
    for (k, e) in raw.iter().enumerate() {
        let mark = format!(">\n{RAW_MARK}{k}\n</text>\n");
        let Some(end) = rest.find(&mark) else {
            continue;
        };
        let Some(start) = rest[..end].rfind("<text") else {
            continue;
        };
        out.push_str(&rest[..start]);
        out.push_str(e);
        out.push('\n');
        rest = &rest[end + mark.len()..];
    }
    out.push_str(rest);
    out
}

/// `#rrggbb`.
fn hex(c: RGBColor) -> String {
    format!("#{:02X}{:02X}{:02X}", c.0, c.1, c.2)
}

/// Points of an SVG polyline or polygon, to 1/100 px.
fn svg_points(pts: &[(f64, f64)]) -> String {
    let mut s = String::with_capacity(pts.len() * 16);
    for (i, (a, b)) in pts.iter().enumerate() {
        if i > 0 {
            s.push(' ');
        }
        s.push_str(&format!("{a:.2},{b:.2}"));
    }
    s
}

/// A polyline cut to a rectangle (left, top, right, bottom): the pieces inside it
/// (Liang-Barsky on each segment, consecutive inside parts joined).
pub(crate) fn clip_polyline(pts: &[(f64, f64)], r: (f64, f64, f64, f64)) -> Vec<Vec<(f64, f64)>> {
    let mut out: Vec<Vec<(f64, f64)>> = Vec::new();
    let mut cur: Vec<(f64, f64)> = Vec::new();
    for w in pts.windows(2) {
        let (a, b) = (w[0], w[1]);
        match clip_segment(a, b, r) {
            Some((p, q)) => {
                if cur
                    .last()
                    .is_none_or(|l| (l.0 - p.0).abs() > 1e-9 || (l.1 - p.1).abs() > 1e-9)
                {
                    if cur.len() >= 2 {
                        out.push(std::mem::take(&mut cur));
                    }
                    cur.clear();
                    cur.push(p);
                }
                cur.push(q);
            }
            None => {
                if cur.len() >= 2 {
                    out.push(std::mem::take(&mut cur));
                }
                cur.clear();
            }
        }
    }
    if cur.len() >= 2 {
        out.push(cur);
    }
    out
}

fn clip_segment(
    a: (f64, f64),
    b: (f64, f64),
    (x0, y0, x1, y1): (f64, f64, f64, f64),
) -> Option<((f64, f64), (f64, f64))> {
    let (dx, dy) = (b.0 - a.0, b.1 - a.1);
    let (mut t0, mut t1) = (0.0_f64, 1.0_f64);
    for (p, q) in [
        (-dx, a.0 - x0),
        (dx, x1 - a.0),
        (-dy, a.1 - y0),
        (dy, y1 - a.1),
    ] {
        if p == 0.0 {
            if q < 0.0 {
                return None;
            }
        } else {
            let t = q / p;
            if p < 0.0 {
                t0 = t0.max(t);
            } else {
                t1 = t1.min(t);
            }
        }
    }
    (t0 <= t1).then_some((
        (a.0 + t0 * dx, a.1 + t0 * dy),
        (a.0 + t1 * dx, a.1 + t1 * dy),
    ))
}

/// A polygon cut to a rectangle (Sutherland-Hodgman).
pub(crate) fn clip_polygon(
    pts: &[(f64, f64)],
    (x0, y0, x1, y1): (f64, f64, f64, f64),
) -> Vec<(f64, f64)> {
    type Edge = (
        fn((f64, f64), f64) -> bool,
        fn((f64, f64), (f64, f64), f64) -> (f64, f64),
        f64,
    );
    let cut_x = |a: (f64, f64), b: (f64, f64), x: f64| {
        let t = (x - a.0) / (b.0 - a.0);
        (x, a.1 + t * (b.1 - a.1))
    };
    let cut_y = |a: (f64, f64), b: (f64, f64), y: f64| {
        let t = (y - a.1) / (b.1 - a.1);
        (a.0 + t * (b.0 - a.0), y)
    };
    let edges: [Edge; 4] = [
        (|p, v| p.0 >= v, cut_x, x0),
        (|p, v| p.0 <= v, cut_x, x1),
        (|p, v| p.1 >= v, cut_y, y0),
        (|p, v| p.1 <= v, cut_y, y1),
    ];
    let mut poly = pts.to_vec();
    for (inside, cut, v) in edges {
        let input = std::mem::take(&mut poly);
        for (i, &b) in input.iter().enumerate() {
            let a = input[(i + input.len() - 1) % input.len()];
            match (inside(a, v), inside(b, v)) {
                (true, true) => poly.push(b),
                (true, false) => poly.push(cut(a, b, v)),
                (false, true) => {
                    poly.push(cut(a, b, v));
                    poly.push(b);
                }
                (false, false) => {}
            }
        }
    }
    poly
}

fn draw_bars<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    b: &BarPanel,
) -> Result<(), ReportError> {
    let n = b.categories.len().max(1);
    let mut r = Range::default();
    r.add(0.0);
    for (_, vals) in &b.series {
        for &v in vals {
            r.add(if b.log_y { v.max(1e-12).log10() } else { v });
        }
    }
    let (mut y0, mut y1) = pad(r.get().unwrap_or((0.0, 1.0)));
    if !b.log_y && r.get().is_some_and(|(a, _)| a >= 0.0) {
        y0 = 0.0;
    }
    if b.log_y {
        y0 = y0.floor();
        y1 = y1.ceil();
    }
    let mut chart = ChartBuilder::on(area)
        .caption(&b.title, (FONT, CAPTION_SIZE))
        .margin_left(6)
        .margin_right(16)
        .margin_top(4)
        .margin_bottom(4)
        .x_label_area_size(44)
        .y_label_area_size(70)
        .build_cartesian_2d(-0.5..(n as f64 - 0.5), y0..y1)
        .map_err(err)?;
    let cats = b.categories.clone();
    let xf = move |v: &f64| {
        let i = v.round();
        if (v - i).abs() < 1e-6 && i >= 0.0 {
            cats.get(i as usize).cloned().unwrap_or_default()
        } else {
            String::new()
        }
    };
    let span = y1 - y0;
    let log = b.log_y;
    let yf = move |v: &f64| {
        if log {
            let e = v.round();
            if (v - e).abs() < 1e-6 {
                format!("1e{e:.0}")
            } else {
                String::new()
            }
        } else {
            tick_label(*v, span)
        }
    };
    chart
        .configure_mesh()
        .y_desc(b.y_label.clone())
        .label_style((FONT, TICK_SIZE))
        .axis_desc_style((FONT, DESC_SIZE))
        .x_labels(n * 2 + 1)
        .y_labels(if log { (y1 - y0) as usize + 1 } else { 6 })
        .x_label_formatter(&xf)
        .y_label_formatter(&yf)
        .disable_x_mesh()
        .light_line_style(WHITE)
        .bold_line_style(LIGHT)
        .draw()
        .map_err(err)?;
    let k = b.series.len().max(1) as f64;
    let w = 0.7 / k;
    for (s, (colour, vals)) in b.series.iter().enumerate() {
        chart
            .draw_series(vals.iter().enumerate().map(|(i, &v)| {
                let left = i as f64 - 0.35 + s as f64 * w;
                let v = if log { v.max(1e-12).log10() } else { v };
                let base = if log { y0 } else { 0.0 };
                let c = b.bar_colours.get(i).copied().unwrap_or(*colour);
                Rectangle::new([(left + 0.02, base), (left + w - 0.02, v)], c.filled())
            }))
            .map_err(err)?;
    }
    if !log {
        chart
            .draw_series(std::iter::once(PathElement::new(
                vec![(-0.5, 0.0), (n as f64 - 0.5, 0.0)],
                GREY.stroke_width(1),
            )))
            .map_err(err)?;
    }
    Ok(())
}
