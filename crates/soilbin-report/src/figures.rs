//! The report's figures, built from a [`ReportInput`] as SVG strings.

use std::collections::BTreeMap;

use plotters::style::RGBColor;

use crate::ReportError;
use crate::input::{ModelKind, Quantities, ReportInput, RunRow, StressProfile};
use crate::plot::{
    self, BarPanel, FigureSpec, GREY, Glyph, Layer, LegendEntry, Marker, Panel, PanelKind,
    SERIES_COLOURS, WHEEL_COLOURS,
};

/// One figure of the report.
#[derive(Debug, Clone, PartialEq)]
pub struct Figure {
    /// File stem, e.g. "parity-sinkage" (written as figures/<id>.svg).
    pub id: String,
    /// Title, drawn at the top of the figure.
    pub title: String,
    /// One or two sentences for the documents.
    pub caption: String,
    /// The report section the figure belongs to.
    pub section: Section,
    pub svg: String,
}

/// Sections of the report, in order.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub enum Section {
    Parity,
    Slip,
    Residuals,
    Stress,
    ThetaV,
    Gravity,
    Sensitivity,
    TimeSeries,
    Discovery,
}

impl Section {
    pub fn heading(self) -> &'static str {
        match self {
            Section::Parity => "Measured against predicted",
            Section::Slip => "Quantities against slip",
            Section::Residuals => "Residuals",
            Section::Stress => "Stress distribution",
            Section::ThetaV => "θv analysis",
            Section::Gravity => "At another gravity",
            Section::Sensitivity => "Sensitivity",
            Section::TimeSeries => "A lugged run",
            Section::Discovery => "Discovery",
        }
    }
}

/// A quantity the figures show, with its display unit.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Q {
    Sinkage,
    Drawbar,
    Torque,
    RollingResistance,
    Efficiency,
}

impl Q {
    pub const PARITY: [Q; 5] = [
        Q::Sinkage,
        Q::Drawbar,
        Q::Torque,
        Q::RollingResistance,
        Q::Efficiency,
    ];
    pub fn id(self) -> &'static str {
        match self {
            Q::Sinkage => "sinkage",
            Q::Drawbar => "drawbar",
            Q::Torque => "torque",
            Q::RollingResistance => "rolling-resistance",
            Q::Efficiency => "efficiency",
        }
    }
    pub fn name(self) -> &'static str {
        match self {
            Q::Sinkage => "sinkage",
            Q::Drawbar => "drawbar pull",
            Q::Torque => "driving torque",
            Q::RollingResistance => "rolling resistance",
            Q::Efficiency => "tractive efficiency",
        }
    }
    pub fn unit(self) -> &'static str {
        match self {
            Q::Sinkage => "mm",
            Q::Drawbar | Q::RollingResistance => "N",
            Q::Torque => "N·m",
            Q::Efficiency => "-",
        }
    }
    /// Factor from SI to the display unit.
    pub fn scale(self) -> f64 {
        match self {
            Q::Sinkage => 1000.0,
            _ => 1.0,
        }
    }
    /// The value in SI.
    pub fn get(self, q: &Quantities) -> Option<f64> {
        match self {
            Q::Sinkage => q.sinkage_m,
            Q::Drawbar => q.drawbar_n,
            Q::Torque => q.torque_nm,
            Q::RollingResistance => q.rolling_resistance_n,
            Q::Efficiency => q.efficiency,
        }
        .filter(|v| v.is_finite())
    }
    pub(crate) fn shown(self, q: &Quantities) -> Option<f64> {
        self.get(q).map(|v| v * self.scale())
    }
    pub(crate) fn label(self) -> String {
        format!("{} ({})", self.name(), self.unit())
    }
}

/// File-name-safe form of an id.
pub fn slug(s: &str) -> String {
    s.chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || c == '-' {
                c.to_ascii_lowercase()
            } else {
                '-'
            }
        })
        .collect()
}

pub(crate) fn wheel_colour(input: &ReportInput, wheel: &str) -> RGBColor {
    match input.wheels.iter().position(|w| w.id == wheel) {
        Some(i) => WHEEL_COLOURS[i % WHEEL_COLOURS.len()],
        None => GREY,
    }
}

pub(crate) fn state_marker(state: &str) -> Marker {
    if state == "loose" {
        Marker::Triangle
    } else {
        Marker::Circle
    }
}

/// Mix a colour toward white by `t` in [0, 1] (for fills; lines and markers are never lightened,
/// see [`plot::MIN_CONTRAST`]).
fn lighten(c: RGBColor, t: f64) -> RGBColor {
    let f = |v: u8| (v as f64 + (255.0 - v as f64) * t).round() as u8;
    RGBColor(f(c.0), f(c.1), f(c.2))
}

/// Mix a colour toward black by `t` in [0, 1]: darkening keeps a line readable on white.
pub(crate) fn darken(c: RGBColor, t: f64) -> RGBColor {
    let f = |v: u8| (v as f64 * (1.0 - t)).round() as u8;
    RGBColor(f(c.0), f(c.1), f(c.2))
}

/// The colour of load level `i` of `n` in a wheel's figure: the wheel's colour for the
/// lightest load, darker for heavier ones (at most half-way to black).
pub(crate) fn load_shade(base: RGBColor, i: usize, n: usize) -> RGBColor {
    if n <= 1 {
        base
    } else {
        darken(base, 0.5 * i as f64 / (n - 1) as f64)
    }
}

/// A nominal load: the loads of one level, e.g. a dead weight whose load scatters from run to
/// run (55–64 N), or one of a design's load levels (30, 60, 90 N).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LoadLevel {
    /// The median of the level's loads, N.
    pub nominal_n: f64,
    pub min_n: f64,
    pub max_n: f64,
}

impl LoadLevel {
    /// "60 N", or "60 N (55–64 N)" when the loads scatter by more than 1 N.
    pub fn label(&self) -> String {
        if self.max_n - self.min_n > 1.0 {
            format!(
                "{:.0} N ({:.0}–{:.0} N)",
                self.nominal_n, self.min_n, self.max_n
            )
        } else {
            format!("{:.0} N", self.nominal_n)
        }
    }
}

/// The nominal loads of a set of loads (the one rule of the figures and of the curves against
/// slip): sorted, a new level where a load exceeds the one below it by more than 10 % (and
/// 0.5 N). A dead weight scattering by a few percent is one level; design levels such as 30,
/// 60 and 90 N (50 % apart) are three.
pub fn load_levels(loads: impl IntoIterator<Item = f64>) -> Vec<LoadLevel> {
    let mut v: Vec<f64> = loads.into_iter().filter(|l| l.is_finite()).collect();
    v.sort_by(f64::total_cmp);
    let mut groups: Vec<Vec<f64>> = Vec::new();
    for l in v {
        match groups.last_mut() {
            Some(g) if g.last().is_some_and(|&p| l - p <= (0.1 * l).max(0.5)) => g.push(l),
            _ => groups.push(vec![l]),
        }
    }
    groups
        .into_iter()
        .filter_map(|g| {
            let n = g.len();
            let median = if n % 2 == 1 {
                g[n / 2]
            } else {
                (g[n / 2 - 1] + g[n / 2]) / 2.0
            };
            Some(LoadLevel {
                nominal_n: median,
                min_n: *g.first()?,
                max_n: *g.last()?,
            })
        })
        .collect()
}

/// The level a load belongs to: the one whose range holds it (0.5 N of slack), else the
/// nearest nominal load.
pub fn level_of(levels: &[LoadLevel], load: f64) -> Option<usize> {
    levels
        .iter()
        .position(|l| load >= l.min_n - 0.5 && load <= l.max_n + 0.5)
        .or_else(|| {
            levels
                .iter()
                .enumerate()
                .min_by(|a, b| {
                    (a.1.nominal_n - load)
                        .abs()
                        .total_cmp(&(b.1.nominal_n - load).abs())
                })
                .map(|(i, _)| i)
        })
}

/// Root-mean-square error and coefficient of determination of (measured, predicted) pairs:
/// RMSE = √(Σ(p − m)²/n), R² = 1 − Σ(p − m)²/Σ(m − m̄)² (None with fewer than two pairs or no
/// spread in the measured values). None without pairs.
pub fn rmse_r2(pairs: &[(f64, f64)]) -> Option<(f64, Option<f64>)> {
    let pairs: Vec<(f64, f64)> = pairs
        .iter()
        .copied()
        .filter(|(m, p)| m.is_finite() && p.is_finite())
        .collect();
    if pairs.is_empty() {
        return None;
    }
    let n = pairs.len() as f64;
    let ss_res: f64 = pairs.iter().map(|(m, p)| (p - m).powi(2)).sum();
    let mean = pairs.iter().map(|(m, _)| m).sum::<f64>() / n;
    let ss_tot: f64 = pairs.iter().map(|(m, _)| (m - mean).powi(2)).sum();
    let r2 = (pairs.len() >= 2 && ss_tot > 0.0).then(|| 1.0 - ss_res / ss_tot);
    Some(((ss_res / n).sqrt(), r2))
}

/// A number to 3 significant figures, plainly ("0.0123", "1.23", "123", "1230"): digits left
/// of the point beyond the third are zeros.
pub fn sig3(v: f64) -> String {
    if v == 0.0 || !v.is_finite() {
        return format!("{v}");
    }
    let mag = v.abs().log10().floor() as i32;
    if mag > 2 {
        let q = 10f64.powi(mag - 2);
        return format!("{:.0}", (v / q).round() * q);
    }
    let d = (2 - mag).max(0) as usize;
    let s = format!("{v:.d$}");
    match s.parse::<f64>() {
        Ok(x) if d > 0 && x.abs() >= 10f64.powi(mag + 1) => format!("{v:.*}", d - 1),
        _ => s,
    }
}

/// The lines a parity panel prints: "RMSE = 1.23 mm", "R² = 0.954 (n = 60)".
pub fn parity_note(pairs: &[(f64, f64)], unit: &str) -> Vec<String> {
    // n counts the pairs RMSE and R² are computed from (both values finite).
    let n = pairs
        .iter()
        .filter(|(m, p)| m.is_finite() && p.is_finite())
        .count();
    match rmse_r2(pairs) {
        None => Vec::new(),
        Some((rmse, r2)) => vec![
            format!("RMSE = {} {unit}", sig3(rmse)),
            match r2 {
                Some(r2) => format!("R² = {r2:.3} (n = {n})"),
                None => format!("R² undefined (n = {n})"),
            },
        ],
    }
}

fn states(input: &ReportInput) -> Vec<String> {
    let mut s: Vec<String> = input.runs.iter().map(|r| r.soil_state.clone()).collect();
    s.sort();
    s.dedup();
    s
}

pub(crate) fn wheel_legend(input: &ReportInput) -> Vec<LegendEntry> {
    let used: Vec<&str> = input.runs.iter().map(|r| r.wheel.as_str()).collect();
    input
        .wheels
        .iter()
        .filter(|w| used.contains(&w.id.as_str()))
        .map(|w| {
            LegendEntry::new(
                format!("wheel {}", w.id),
                Glyph::Patch {
                    colour: wheel_colour(input, &w.id),
                },
            )
        })
        .collect()
}

pub(crate) fn state_legend(input: &ReportInput) -> Vec<LegendEntry> {
    states(input)
        .into_iter()
        .map(|s| {
            let m = state_marker(&s);
            LegendEntry::new(
                format!("{s} soil"),
                Glyph::Marker {
                    colour: GREY,
                    marker: m,
                },
            )
        })
        .collect()
}

fn prediction(r: &RunRow, kind: ModelKind) -> Option<&Quantities> {
    match kind {
        ModelKind::Classical => r.classical.as_ref(),
        ModelKind::Corrected => r.corrected.as_ref(),
    }
}

fn kind_name(kind: ModelKind) -> &'static str {
    match kind {
        ModelKind::Classical => "classical",
        ModelKind::Corrected => "corrected",
    }
}

/// All figures of the report, in document order.
pub fn figures(input: &ReportInput) -> Result<Vec<Figure>, ReportError> {
    let mut out = Vec::new();
    for q in Q::PARITY {
        out.push(parity(input, q)?);
    }
    for (wheel, state) in wheel_states(input) {
        out.push(slip_figure(input, &wheel, &state)?);
    }
    for q in [Q::Sinkage, Q::Drawbar, Q::Torque] {
        out.push(residuals(input, q)?);
    }
    if let Some(s) = &input.stress {
        out.push(stress_base(s)?);
        if !s.variations.is_empty() {
            out.push(stress_study(s)?);
        }
    }
    if let Some(t) = &input.theta_v {
        out.extend(crate::theta_v::figures(input, t)?);
    }
    if let Some(g) = &input.gravity {
        out.extend(crate::gravity::figures(input, g)?);
    }
    if !input.sensitivity.is_empty() {
        out.push(sensitivity(input)?);
    }
    if let Some(ts) = &input.time_series {
        out.push(time_series(input, ts)?);
    }
    if let Some(d) = &input.discovery {
        if !d.steps.is_empty() {
            out.push(discovery_gap(d)?);
        }
        for (i, e) in d.residuals.iter().enumerate() {
            out.push(discovery_residuals(e, i)?);
        }
    }
    Ok(out)
}

/// (wheel, soil state) pairs with runs, wheels in the report's order.
pub fn wheel_states(input: &ReportInput) -> Vec<(String, String)> {
    let mut out = Vec::new();
    let mut wheels: Vec<String> = input.wheels.iter().map(|w| w.id.clone()).collect();
    for r in &input.runs {
        if !wheels.contains(&r.wheel) {
            wheels.push(r.wheel.clone());
        }
    }
    for w in &wheels {
        for s in states(input) {
            if input
                .runs
                .iter()
                .any(|r| &r.wheel == w && r.soil_state == s)
            {
                out.push((w.clone(), s));
            }
        }
    }
    out
}

/// What an empty panel says: "not measured" when no run measures the quantity, else that the
/// model gave no predictions.
fn empty_text(input: &ReportInput, q: Q, kind: ModelKind) -> String {
    if input.runs.iter().all(|r| q.shown(&r.measured).is_none()) {
        format!("{} not measured", q.name())
    } else {
        format!("no {} predictions", kind_name(kind))
    }
}

fn parity(input: &ReportInput, q: Q) -> Result<Figure, ReportError> {
    let title = format!("Measured and predicted {}", q.name());
    // A negative efficiency (drawbar pull below zero: the wheel does no useful work) is not
    // an efficiency to compare: such runs are left out of the efficiency panels and counted.
    let shown = |v: &Quantities| q.shown(v).filter(|x| q != Q::Efficiency || *x >= 0.0);
    let negative = if q == Q::Efficiency {
        input
            .runs
            .iter()
            .filter(|r| q.shown(&r.measured).is_some() && shown(&r.measured).is_none())
            .count()
    } else {
        0
    };
    let mut panels = Vec::new();
    // Both panels share one square range, so the two models compare at a glance.
    let mut all: Vec<f64> = Vec::new();
    for r in &input.runs {
        if let Some(m) = shown(&r.measured) {
            all.push(m);
            for k in [ModelKind::Classical, ModelKind::Corrected] {
                if let Some(p) = prediction(r, k).and_then(shown) {
                    all.push(p);
                }
            }
        }
    }
    let range = all
        .iter()
        .fold(None, |acc: Option<(f64, f64)>, &v| {
            Some(acc.map_or((v, v), |(a, b)| (a.min(v), b.max(v))))
        })
        .map(plot::pad);
    for kind in [ModelKind::Classical, ModelKind::Corrected] {
        let mut p = Panel::new(
            format!("{} model", kind_name(kind)),
            format!("measured {}", q.label()),
            format!("predicted {}", q.label()),
        );
        p.empty_text = empty_text(input, q, kind);
        p.layers.push(Layer::Diagonal);
        let mut groups: BTreeMap<(usize, String), Vec<(f64, f64)>> = BTreeMap::new();
        for r in &input.runs {
            let (Some(m), Some(pr)) = (shown(&r.measured), prediction(r, kind).and_then(shown))
            else {
                continue;
            };
            let wi = input
                .wheels
                .iter()
                .position(|w| w.id == r.wheel)
                .unwrap_or(usize::MAX);
            groups
                .entry((wi, r.soil_state.clone()))
                .or_default()
                .push((m, pr));
        }
        let pairs: Vec<(f64, f64)> = groups.values().flatten().copied().collect();
        p.note = parity_note(&pairs, q.unit());
        for ((wi, state), pts) in groups {
            let colour = if wi == usize::MAX {
                GREY
            } else {
                WHEEL_COLOURS[wi % WHEEL_COLOURS.len()]
            };
            p.layers.push(Layer::Points {
                points: pts,
                colour,
                marker: state_marker(&state),
            });
        }
        p.x_range = range;
        p.y_range = range;
        panels.push(PanelKind::Xy(p));
    }
    let mut legend = wheel_legend(input);
    legend.extend(state_legend(input));
    legend.push(LegendEntry::new(
        "1:1",
        Glyph::Line {
            colour: GREY,
            dashed: true,
        },
    ));
    let svg = plot::render(&FigureSpec {
        title: title.clone(),
        legend,
        cols: 2,
        panel_h: 400,
        panels,
    })?;
    Ok(Figure {
        id: format!("parity-{}", q.id()),
        caption: format!(
            "Each run's measured {} against the {} prediction (left) and the corrected one \
             (right); points on the dashed line are predicted exactly. Each panel prints the \
             RMSE and R² = 1 − Σ(predicted − measured)²/Σ(measured − mean measured)² of its runs.",
            q.name(),
            input.classical.short()
        ) + &if negative > 0 {
            format!(
                " {negative} runs with a negative measured efficiency (drawbar pull below zero) are left out, as are predictions below zero."
            )
        } else if q == Q::Efficiency {
            " Efficiency is DP·r(1 − s)/T, dimensionless; predictions below zero are left out."
                .to_string()
        } else {
            String::new()
        },
        title,
        section: Section::Parity,
        svg,
    })
}

/// Mean and spread of replicates: run-to-run standard deviation when there are replicates,
/// otherwise the run's own steady-window standard deviation.
fn replicate_points(runs: &[&RunRow], q: Q) -> Vec<(f64, f64, f64)> {
    let mut by: BTreeMap<&str, Vec<&RunRow>> = BTreeMap::new();
    for r in runs {
        by.entry(r.condition.as_str()).or_default().push(r);
    }
    let mut out = Vec::new();
    for group in by.values() {
        let vals: Vec<(f64, f64)> = group
            .iter()
            .filter_map(|r| q.shown(&r.measured).map(|v| (r.slip, v)))
            .collect();
        if vals.is_empty() {
            continue;
        }
        let n = vals.len() as f64;
        let slip = vals.iter().map(|v| v.0).sum::<f64>() / n;
        let mean = vals.iter().map(|v| v.1).sum::<f64>() / n;
        let spread = if vals.len() >= 2 {
            (vals.iter().map(|v| (v.1 - mean).powi(2)).sum::<f64>() / (n - 1.0)).sqrt()
        } else {
            group
                .first()
                .and_then(|r| q.shown(&r.measured_std))
                .unwrap_or(0.0)
        };
        out.push((slip, mean, spread));
    }
    out.sort_by(|a, b| a.0.total_cmp(&b.0));
    out
}

/// The nominal loads of a wheel × soil state: its runs' loads (the curves' where it has no
/// runs), by [`load_levels`].
pub(crate) fn levels_of(input: &ReportInput, wheel: &str, state: &str) -> Vec<LoadLevel> {
    let runs: Vec<f64> = input
        .runs
        .iter()
        .filter(|r| r.wheel == wheel && r.soil_state == state)
        .map(|r| r.load_n)
        .collect();
    if runs.is_empty() {
        load_levels(
            input
                .curves
                .iter()
                .filter(|c| c.wheel == wheel && c.soil_state == state)
                .map(|c| c.load_n),
        )
    } else {
        load_levels(runs)
    }
}

/// What the tractive-efficiency panels show: efficiency from 0 up; a run with negative
/// efficiency (drawbar pull below 0: the wheel does not pull) is left out, and the curves end
/// at 0.
fn efficiency_text(left_out: usize) -> String {
    format!(
        " Tractive efficiency is drawn from 0: negative efficiency (drawbar pull < 0, no useful \
         traction) is not shown; {} with negative measured efficiency {} left out of that panel \
         and the predicted curves end at 0.",
        match left_out {
            1 => "1 run".to_string(),
            n => format!("{n} runs"),
        },
        if left_out == 1 { "is" } else { "are" }
    )
}

fn slip_figure(input: &ReportInput, wheel: &str, state: &str) -> Result<Figure, ReportError> {
    let title = format!("Wheel {wheel} in {state} soil against slip");
    let base = wheel_colour(input, wheel);
    let levels = levels_of(input, wheel, state);
    let shade = |i: usize| load_shade(base, i, levels.len());
    let marker = |i: usize| Marker::ALL[i % Marker::ALL.len()];
    let runs: Vec<&RunRow> = input
        .runs
        .iter()
        .filter(|r| r.wheel == wheel && r.soil_state == state)
        .collect();
    let negative_efficiency = runs
        .iter()
        .filter(|r| Q::Efficiency.shown(&r.measured).is_some_and(|e| e < 0.0))
        .count();
    let mut panels = Vec::new();
    for q in [Q::Sinkage, Q::Torque, Q::Drawbar, Q::Efficiency] {
        let mut p = Panel::new(q.name(), "slip (-)", q.label());
        p.y_zero = matches!(q, Q::Sinkage | Q::Torque);
        for c in input
            .curves
            .iter()
            .filter(|c| c.wheel == wheel && c.soil_state == state)
        {
            let i = level_of(&levels, c.load_n).unwrap_or(0);
            if let Some(b) = &c.band {
                for points in band_segments(&c.slip, &b.lo, &b.hi, q) {
                    p.layers.push(Layer::Area {
                        points,
                        colour: shade(i),
                    });
                }
            }
            let pts: Vec<(f64, f64)> = c
                .slip
                .iter()
                .zip(&c.values)
                .filter_map(|(&s, v)| q.shown(v).map(|y| (s, y)))
                .collect();
            p.layers.push(Layer::Line {
                points: pts,
                colour: shade(i),
                dashed: c.model == ModelKind::Classical,
            });
        }
        for i in 0..levels.len() {
            let at: Vec<&RunRow> = runs
                .iter()
                .copied()
                .filter(|r| level_of(&levels, r.load_n) == Some(i))
                .filter(|r| q != Q::Efficiency || q.shown(&r.measured).is_none_or(|e| e >= 0.0))
                .collect();
            let pts = replicate_points(&at, q);
            if !pts.is_empty() {
                p.layers.push(Layer::ErrorPoints {
                    points: pts,
                    colour: shade(i),
                    marker: marker(i),
                });
            }
        }
        if q == Q::Efficiency {
            // From 0 (negative efficiency is not traction) to at most 1 (efficiency diverges
            // where the torque goes to zero).
            let hi = p
                .extent()
                .map(|(_, (_, hi))| hi.clamp(0.05, 1.0))
                .unwrap_or(1.0);
            p.y_range = Some((0.0, hi * 1.06));
        }
        panels.push(PanelKind::Xy(p));
    }
    let mut legend: Vec<LegendEntry> = levels
        .iter()
        .enumerate()
        .map(|(i, l)| {
            LegendEntry::new(
                format!("{} measured", l.label()),
                Glyph::Marker {
                    colour: shade(i),
                    marker: marker(i),
                },
            )
        })
        .collect();
    legend.push(LegendEntry::new(
        "classical",
        Glyph::Line {
            colour: GREY,
            dashed: true,
        },
    ));
    let banded = input
        .curves
        .iter()
        .any(|c| c.wheel == wheel && c.soil_state == state && c.band.is_some());
    // With a band, one legend entry for the corrected curve and its band, so that the legend
    // keeps one row.
    let (entry, band) = match input.slip_band.level {
        Some(level) if banded => (
            LegendEntry::new(
                format!("corrected, {:.0} % band", 100.0 * level),
                Glyph::LineOnPatch {
                    colour: GREY,
                    patch: lighten(GREY, 1.0 - plot::AREA_OPACITY),
                },
            ),
            format!(
                " Shaded: the {}: parameter uncertainty (delta method) plus the run-to-run \
                 scatter the fit measured.",
                band_name(level)
            ),
        ),
        level => (
            LegendEntry::new(
                "corrected",
                Glyph::Line {
                    colour: GREY,
                    dashed: false,
                },
            ),
            match level {
                Some(_) => {
                    " No prediction band: the corrected predictions gave no interval here.".into()
                }
                None => format!(" No prediction band: {}.", input.slip_band.basis),
            },
        ),
    };
    legend.push(entry);
    let svg = plot::render(&FigureSpec {
        title: title.clone(),
        legend,
        cols: 2,
        panel_h: 212,
        panels,
    })?;
    Ok(Figure {
        id: format!("slip-{}-{}", slug(wheel), slug(state)),
        caption: format!(
            "Wheel {wheel}, {state} soil: mean of the replicates with their run-to-run standard \
             deviation (the steady-window deviation where a condition has one run); {} \
             (dashed) and corrected (solid) predictions per nominal load (a load that scatters \
             from run to run is one level, its range in the legend), darker for heavier loads.{band}{}",
            input.classical.short(),
            efficiency_text(negative_efficiency)
        ),
        title,
        section: Section::Slip,
        svg,
    })
}

/// The paragraph that opens the section of the curves against slip when they have bands:
/// what the bands are and what they rest on (without bands, each caption says why).
pub fn slip_band_text(input: &ReportInput) -> Option<String> {
    let level = input.slip_band.level?;
    Some(format!(
        "The shaded areas around the corrected curves (sinkage, torque, drawbar pull) are \
         the {}: parameter uncertainty (delta method) plus the run-to-run scatter the fit \
         measured, q ± z·√(gᵀΣg + sd²) as soilbin predict writes it, with g the model's \
         sensitivities to the fitted parameters and sd the scatter per quantity. Σ: {}.",
        band_name(level),
        input.slip_band.basis
    ))
}

/// "95 % prediction band".
fn band_name(level: f64) -> String {
    format!("{:.0} % prediction band", 100.0 * level)
}

/// A band's (slip, lo, hi) in display units, split where a bound is missing, so that an area
/// never bridges a gap of the curve.
pub(crate) fn band_segments(
    slip: &[f64],
    lo: &[Quantities],
    hi: &[Quantities],
    q: Q,
) -> Vec<Vec<(f64, f64, f64)>> {
    let mut out: Vec<Vec<(f64, f64, f64)>> = vec![Vec::new()];
    for ((&s, l), h) in slip.iter().zip(lo).zip(hi) {
        match (q.shown(l), q.shown(h)) {
            (Some(a), Some(b)) if s.is_finite() => {
                if let Some(seg) = out.last_mut() {
                    seg.push((s, a, b));
                }
            }
            _ => {
                if out.last().is_some_and(|seg| !seg.is_empty()) {
                    out.push(Vec::new());
                }
            }
        }
    }
    out.retain(|seg| seg.len() >= 2);
    out
}

fn residuals(input: &ReportInput, q: Q) -> Result<Figure, ReportError> {
    let title = format!("Residuals of {}", q.name());
    type Covariate = (&'static str, fn(&RunRow) -> f64);
    let covariates: [Covariate; 3] = [
        ("slip (-)", |r| r.slip),
        ("load (N)", |r| r.load_n),
        ("speed (mm/s)", |r| r.speed_m_s * 1000.0),
    ];
    let mut panels = Vec::new();
    let mut ys: Vec<f64> = Vec::new();
    for r in &input.runs {
        for k in [ModelKind::Classical, ModelKind::Corrected] {
            if let (Some(m), Some(p)) = (
                q.shown(&r.measured),
                prediction(r, k).and_then(|p| q.shown(p)),
            ) {
                ys.push(p - m);
            }
        }
    }
    let yr = ys
        .iter()
        .fold(None, |acc: Option<(f64, f64)>, &v| {
            Some(acc.map_or((v, v), |(a, b)| (a.min(v), b.max(v))))
        })
        .map(|(a, b)| plot::pad((a.min(0.0), b.max(0.0))));
    for (name, f) in covariates {
        for kind in [ModelKind::Classical, ModelKind::Corrected] {
            let mut p = Panel::new(
                format!(
                    "{} against {}",
                    kind_name(kind),
                    name.split(' ').next().unwrap_or(name)
                ),
                name,
                format!("predicted − measured ({})", q.unit()),
            );
            p.empty_text = empty_text(input, q, kind);
            p.layers.push(Layer::HLine { y: 0.0 });
            let mut groups: BTreeMap<(usize, String), Vec<(f64, f64)>> = BTreeMap::new();
            for r in &input.runs {
                let (Some(m), Some(pr)) = (
                    q.shown(&r.measured),
                    prediction(r, kind).and_then(|p| q.shown(p)),
                ) else {
                    continue;
                };
                let wi = input
                    .wheels
                    .iter()
                    .position(|w| w.id == r.wheel)
                    .unwrap_or(usize::MAX);
                groups
                    .entry((wi, r.soil_state.clone()))
                    .or_default()
                    .push((f(r), pr - m));
            }
            for ((wi, state), pts) in groups {
                let colour = if wi == usize::MAX {
                    GREY
                } else {
                    WHEEL_COLOURS[wi % WHEEL_COLOURS.len()]
                };
                p.layers.push(Layer::Points {
                    points: pts,
                    colour,
                    marker: state_marker(&state),
                });
            }
            p.y_range = yr;
            panels.push(PanelKind::Xy(p));
        }
    }
    let mut legend = wheel_legend(input);
    legend.extend(state_legend(input));
    let svg = plot::render(&FigureSpec {
        title: title.clone(),
        legend,
        cols: 2,
        panel_h: 270,
        panels,
    })?;
    Ok(Figure {
        id: format!("residuals-{}", q.id()),
        caption: format!(
            "Predicted minus measured {} against slip, load and speed, before (left) and after \
             (right) correction; a trend left in a column is an effect the model misses.",
            q.name()
        ),
        title,
        section: Section::Residuals,
        svg,
    })
}

pub(crate) fn deg(v: f64) -> f64 {
    v.to_degrees()
}

fn profile_layers(p: &StressProfile, colour: RGBColor) -> Vec<Layer> {
    let sigma = p
        .theta_rad
        .iter()
        .zip(&p.sigma_pa)
        .map(|(t, s)| (deg(*t), s / 1000.0))
        .collect();
    let tau = p
        .theta_rad
        .iter()
        .zip(&p.tau_pa)
        .map(|(t, s)| (deg(*t), s / 1000.0))
        .collect();
    vec![
        Layer::Line {
            points: sigma,
            colour,
            dashed: false,
        },
        Layer::Line {
            points: tau,
            colour,
            dashed: true,
        },
    ]
}

fn stress_base(s: &crate::input::StressStudy) -> Result<Figure, ReportError> {
    let title = "Normal and shear stress under a smooth cylindrical wheel".to_string();
    let mut p = Panel::new(
        &s.description,
        "θ from bottom dead centre (deg)",
        "stress (kPa)",
    );
    p.y_zero = true;
    let c = SERIES_COLOURS[0];
    p.layers.extend(profile_layers(&s.base, c));
    p.layers.push(Layer::VLine {
        x: deg(s.base.theta_m_rad),
        colour: SERIES_COLOURS[1],
        label: "θm".into(),
    });
    // θv is drawn where it is, inside the contact or beyond the entry angle.
    p.layers.push(Layer::VLine {
        x: deg(s.base.theta_v_rad),
        colour: SERIES_COLOURS[2],
        label: "θv".into(),
    });
    let legend = vec![
        LegendEntry::new(
            "normal stress σ",
            Glyph::Line {
                colour: c,
                dashed: false,
            },
        ),
        LegendEntry::new(
            "shear stress τ",
            Glyph::Line {
                colour: c,
                dashed: true,
            },
        ),
        LegendEntry::new(
            "θm: maximum σ",
            Glyph::Line {
                colour: SERIES_COLOURS[1],
                dashed: true,
            },
        ),
        LegendEntry::new(
            "θv = acos(1 − s): rim point moving straight down",
            Glyph::Line {
                colour: SERIES_COLOURS[2],
                dashed: true,
            },
        ),
    ];
    let svg = plot::render(&FigureSpec {
        title: title.clone(),
        legend,
        cols: 1,
        panel_h: 420,
        panels: vec![PanelKind::Xy(p)],
    })?;
    Ok(Figure {
        id: "stress-distribution".into(),
        caption: format!(
            "Wong-Reece normal stress σ(θ) and Janosi-Hanamoto shear stress τ(θ) along the contact, \
             from the exit angle θ2 to the entry angle θ1 = {:.1}°; θm = {:.1}° marks the maximum normal stress, \
             θv = {:.1}° (rim point moving straight down) lies {} the contact. Base case: {}.",
            deg(s.base.theta_1_rad),
            deg(s.base.theta_m_rad),
            deg(s.base.theta_v_rad),
            if s.base.theta_v_in_contact {
                "inside"
            } else {
                "outside"
            },
            s.description
        ),
        title,
        section: Section::Stress,
        svg,
    })
}

/// Curves of a stress panel that differ by less than this share of the peak stress overlap
/// (about a line's width at the panels' height).
const OVERLAP: f64 = 0.03;

/// The largest difference between any two profiles (σ and τ, each profile 0 outside its
/// contact, compared on a common θ grid), and the largest stress, both Pa. None with fewer
/// than two profiles.
pub(crate) fn profiles_spread(profiles: &[StressProfile]) -> Option<(f64, f64)> {
    if profiles.len() < 2 {
        return None;
    }
    let at = |theta: &[f64], v: &[f64], t: f64| -> f64 {
        let i = theta.partition_point(|&x| x < t);
        if i == 0 || i >= theta.len() {
            return if theta.first() == Some(&t) {
                v.first().copied().unwrap_or(0.0)
            } else {
                0.0
            };
        }
        let (t0, t1) = (theta[i - 1], theta[i]);
        let w = if t1 > t0 { (t - t0) / (t1 - t0) } else { 0.0 };
        v[i - 1] + w * (v[i] - v[i - 1])
    };
    let lo = profiles
        .iter()
        .filter_map(|p| p.theta_rad.first())
        .fold(f64::INFINITY, |a, &b| a.min(b));
    let hi = profiles
        .iter()
        .filter_map(|p| p.theta_rad.last())
        .fold(f64::NEG_INFINITY, |a, &b| a.max(b));
    if !(lo.is_finite() && hi.is_finite() && hi > lo) {
        return None;
    }
    let peak = profiles
        .iter()
        .flat_map(|p| p.sigma_pa.iter().chain(&p.tau_pa))
        .fold(0.0_f64, |a, &b| a.max(b.abs()));
    let mut diff = 0.0_f64;
    for k in 0..=400 {
        let t = lo + (hi - lo) * k as f64 / 400.0;
        for which in [false, true] {
            let vals: Vec<f64> = profiles
                .iter()
                .map(|p| at(&p.theta_rad, if which { &p.tau_pa } else { &p.sigma_pa }, t))
                .collect();
            let (mn, mx) = vals
                .iter()
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| {
                    (a.min(v), b.max(v))
                });
            diff = diff.max(mx - mn);
        }
    }
    Some((diff, peak))
}

fn stress_study(s: &crate::input::StressStudy) -> Result<Figure, ReportError> {
    let title = "How the stress distribution changes with n, kphi, r, c, φ and slip".to_string();
    let mut panels = Vec::new();
    let mut overlapping: Vec<String> = Vec::new();
    for v in &s.variations {
        let mut p = Panel::new(
            format!("varying {}", v.parameter),
            "θ (deg)",
            "stress (kPa)",
        );
        p.y_zero = true;
        if let Some((diff, peak)) = profiles_spread(&v.profiles)
            && diff < OVERLAP * peak
        {
            overlapping.push(v.parameter.clone());
            p.note = vec![
                "no visible effect: the curves overlap".to_string(),
                format!(
                    "(they differ by at most {} kPa, {:.1} % of the peak)",
                    sig3(diff / 1000.0),
                    100.0 * diff / peak
                ),
            ];
        }
        for (i, prof) in v.profiles.iter().enumerate() {
            let c = SERIES_COLOURS[i % SERIES_COLOURS.len()];
            p.layers.extend(profile_layers(prof, c));
            p.legend.push(LegendEntry::new(
                &prof.label,
                Glyph::Line {
                    colour: c,
                    dashed: false,
                },
            ));
        }
        panels.push(PanelKind::Xy(p));
    }
    let legend = vec![
        LegendEntry::new(
            "σ (solid)",
            Glyph::Line {
                colour: GREY,
                dashed: false,
            },
        ),
        LegendEntry::new(
            "τ (dashed)",
            Glyph::Line {
                colour: GREY,
                dashed: true,
            },
        ),
    ];
    let svg = plot::render(&FigureSpec {
        title: title.clone(),
        legend,
        cols: 2,
        panel_h: 300,
        panels,
    })?;
    Ok(Figure {
        id: "stress-study".into(),
        caption: format!(
            "The base case of the previous figure with one parameter changed at a time ({}).{}",
            s.description,
            if overlapping.is_empty() {
                String::new()
            } else {
                format!(
                    " Changing {} has no visible effect here: its curves differ by less than \
                     {:.0} % of the peak stress, less than a line's width, and the panel says so.",
                    overlapping
                        .iter()
                        .map(|p| p.split(" (").next().unwrap_or(p))
                        .collect::<Vec<_>>()
                        .join(", "),
                    100.0 * OVERLAP
                )
            }
        ),
        title,
        section: Section::Stress,
        svg,
    })
}

fn sensitivity(input: &ReportInput) -> Result<Figure, ReportError> {
    let title = "Sensitivity of sinkage and rolling resistance".to_string();
    let cats: Vec<String> = input
        .sensitivity
        .iter()
        .map(|r| r.parameter.clone())
        .collect();
    let panels = vec![
        PanelKind::Bars(BarPanel {
            title: "sinkage".into(),
            categories: cats.clone(),
            y_label: "elasticity ∂ln z/∂ln p (-)".into(),
            series: vec![(
                SERIES_COLOURS[0],
                input
                    .sensitivity
                    .iter()
                    .map(|r| r.sinkage_elasticity)
                    .collect(),
            )],
            bar_colours: Vec::new(),
            log_y: false,
        }),
        PanelKind::Bars(BarPanel {
            title: "rolling resistance".into(),
            categories: cats,
            y_label: "elasticity ∂ln RR/∂ln p (-)".into(),
            series: vec![(
                SERIES_COLOURS[1],
                input
                    .sensitivity
                    .iter()
                    .map(|r| r.rolling_resistance_elasticity)
                    .collect(),
            )],
            bar_colours: Vec::new(),
            log_y: false,
        }),
    ];
    let svg = plot::render(&FigureSpec {
        title: title.clone(),
        legend: Vec::new(),
        cols: 2,
        panel_h: 290,
        panels,
    })?;
    Ok(Figure {
        id: "sensitivity".into(),
        caption: format!(
            "Relative change of sinkage and rolling resistance per relative change of each soil \
             parameter (1 % change of p gives the bar's value in % change), at {}.",
            input.sensitivity_point
        ),
        title,
        section: Section::Sensitivity,
        svg,
    })
}

fn time_series(input: &ReportInput, ts: &crate::input::TimeSeries) -> Result<Figure, ReportError> {
    let title = format!("Time series of run {}", ts.trial_id);
    let colour = wheel_colour(input, &ts.wheel);
    let mut panels = Vec::new();
    let channels: [(&str, &Vec<f64>, f64); 3] = [
        ("sinkage (mm)", &ts.sinkage_m, 1000.0),
        ("driving torque (N·m)", &ts.torque_nm, 1.0),
        ("drawbar pull (N)", &ts.drawbar_n, 1.0),
    ];
    for (label, values, scale) in channels {
        let mut p = Panel::new(label.split(" (").next().unwrap_or(label), "time (s)", label);
        if let (Some(a), Some(b)) = (ts.steady_start_s, ts.steady_end_s) {
            p.layers.push(Layer::Band {
                x0: a,
                x1: b,
                colour: SERIES_COLOURS[2],
            });
        }
        let pts = ts
            .time_s
            .iter()
            .zip(values.iter())
            .map(|(t, v)| (*t, v * scale))
            .collect();
        p.layers.push(Layer::Line {
            points: pts,
            colour,
            dashed: false,
        });
        panels.push(PanelKind::Xy(p));
    }
    let legend = vec![
        LegendEntry::new(
            format!("wheel {} ({} lugs)", ts.wheel, ts.lug_count),
            Glyph::Line {
                colour,
                dashed: false,
            },
        ),
        LegendEntry::new(
            "steady window chosen by ingest",
            Glyph::Patch {
                colour: lighten(SERIES_COLOURS[2], 0.8),
            },
        ),
    ];
    let svg = plot::render(&FigureSpec {
        title: title.clone(),
        legend,
        cols: 1,
        panel_h: 175,
        panels,
    })?;
    Ok(Figure {
        id: "lug-time-series".into(),
        caption: format!(
            "Logged sinkage, torque and drawbar pull of run {} (wheel {}): the lug-passing oscillation \
             and the steady window (shaded, whole lug periods) whose means are the run's values.",
            ts.trial_id, ts.wheel
        ),
        title,
        section: Section::TimeSeries,
        svg,
    })
}

fn discovery_gap(d: &crate::input::Discovery) -> Result<Figure, ReportError> {
    let title = "Discovery: the gap after each step".to_string();
    let series = vec![(SERIES_COLOURS[0], d.steps.iter().map(|s| s.gap).collect())];
    let bar_colours = d
        .steps
        .iter()
        .map(|s| if s.accepted { SERIES_COLOURS[0] } else { GREY })
        .collect();
    // Step labels under the bars when they fit (about 150 px each), else numbered with a key.
    let inline = d.steps.len() <= 5 && d.steps.iter().all(|s| s.label.chars().count() <= 22);
    let panel = BarPanel {
        title: "gap to the data".into(),
        categories: if inline {
            d.steps.iter().map(|s| s.label.clone()).collect()
        } else {
            (0..d.steps.len()).map(|i| format!("step {i}")).collect()
        },
        y_label: "gap (scaled RMS residual, -)".into(),
        series,
        bar_colours,
        log_y: false,
    };
    let mut legend = vec![LegendEntry::new(
        "accepted",
        Glyph::Patch {
            colour: SERIES_COLOURS[0],
        },
    )];
    if d.steps.iter().any(|s| !s.accepted) {
        legend.push(LegendEntry::new("rejected", Glyph::Patch { colour: GREY }));
    }
    for (i, s) in d.steps.iter().enumerate().filter(|_| !inline) {
        legend.push(LegendEntry::new(
            format!("step {i}: {}", s.label),
            Glyph::Patch {
                colour: RGBColor(255, 255, 255),
            },
        ));
    }
    let svg = plot::render(&FigureSpec {
        title: title.clone(),
        legend,
        cols: 1,
        panel_h: 360,
        panels: vec![PanelKind::Bars(panel)],
    })?;
    Ok(Figure {
        id: "discovery-gap".into(),
        caption: "The gap between model and data after each discovery step (lower is better)."
            .into(),
        title,
        section: Section::Discovery,
        svg,
    })
}

fn discovery_residuals(e: &crate::input::EffectResiduals, i: usize) -> Result<Figure, ReportError> {
    let title = format!("Discovery: residuals that named {}", e.effect);
    let all: Vec<f64> = e
        .before
        .iter()
        .chain(&e.after)
        .copied()
        .filter(|v| v.is_finite())
        .collect();
    let yr = all
        .iter()
        .fold(None, |acc: Option<(f64, f64)>, &v| {
            Some(acc.map_or((v, v), |(a, b)| (a.min(v), b.max(v))))
        })
        .map(|(a, b)| plot::pad((a.min(0.0), b.max(0.0))));
    let mut panels = Vec::new();
    for (name, ys, c) in [
        ("before", &e.before, SERIES_COLOURS[1]),
        ("after", &e.after, SERIES_COLOURS[0]),
    ] {
        let mut p = Panel::new(
            format!("{name} adding {}", e.effect),
            &e.covariate,
            &e.quantity,
        );
        p.layers.push(Layer::HLine { y: 0.0 });
        p.layers.push(Layer::Points {
            points: e.x.iter().zip(ys.iter()).map(|(x, y)| (*x, *y)).collect(),
            colour: c,
            marker: Marker::Circle,
        });
        p.y_range = yr;
        panels.push(PanelKind::Xy(p));
    }
    // Every marker drawn is in the legend.
    let legend = vec![
        LegendEntry::new(
            format!("run before adding {}", e.effect),
            Glyph::Marker {
                colour: SERIES_COLOURS[1],
                marker: Marker::Circle,
            },
        ),
        LegendEntry::new(
            format!("run after adding {}", e.effect),
            Glyph::Marker {
                colour: SERIES_COLOURS[0],
                marker: Marker::Circle,
            },
        ),
    ];
    let svg = plot::render(&FigureSpec {
        title: title.clone(),
        legend,
        cols: 2,
        panel_h: 360,
        panels,
    })?;
    Ok(Figure {
        id: format!("discovery-residuals-{}-{}", i + 1, slug(&e.effect)),
        caption: format!(
            "Residuals against {} before and after adding {}: the trend on the left is what named it.",
            e.covariate, e.effect
        ),
        title,
        section: Section::Discovery,
        svg,
    })
}
