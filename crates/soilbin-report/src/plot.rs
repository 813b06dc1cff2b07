//! A small declarative layer over plotters: a figure is a title, a legend strip (outside the
//! data) and a grid of panels; a panel is axes with units and a list of layers. Every figure
//! is drawn by the same code, so fonts, margins, legends and tick formats agree everywhere.

use plotters::coord::Shift;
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

/// Colours for wheels (index in the report's wheel list); colour-blind-safe (Okabe-Ito).
pub const WHEEL_COLOURS: [RGBColor; 6] = [
    RGBColor(0, 114, 178),
    RGBColor(213, 94, 0),
    RGBColor(0, 158, 115),
    RGBColor(204, 121, 167),
    RGBColor(230, 159, 0),
    RGBColor(86, 180, 233),
];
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

/// Render a figure into an SVG string.
pub fn render(spec: &FigureSpec) -> Result<String, ReportError> {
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
                PanelKind::Xy(p) => draw_xy(area, p, panel_legend_rows)?,
                PanelKind::Bars(b) => draw_bars(area, b)?,
            }
        }
        root.present().map_err(err)?;
    }
    Ok(svg)
}

fn draw_xy<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    p: &Panel,
    legend_rows_n: usize,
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
                .map(|&(a, _, hi)| (a, hi))
                .chain(pts.iter().rev().map(|&(a, lo, _)| (a, lo)))
                .collect();
            chart
                .draw_series(std::iter::once(Polygon::new(
                    outline,
                    colour.mix(AREA_OPACITY).filled(),
                )))
                .map_err(err)?;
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
                    .collect();
                if *dashed {
                    chart
                        .draw_series(std::iter::once(DashedPathElement::new(
                            pts,
                            7,
                            4,
                            colour.stroke_width(2),
                        )))
                        .map_err(err)?;
                } else {
                    chart
                        .draw_series(std::iter::once(PathElement::new(
                            pts,
                            colour.stroke_width(2),
                        )))
                        .map_err(err)?;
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
