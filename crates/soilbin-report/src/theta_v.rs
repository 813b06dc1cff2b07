//! The θv analysis's figures and table: θv and the contact angles against slip, the drawbar
//! pull split at θv against slip, and the slip of the smallest contact margin θ1 − θv (and of
//! θv leaving the contact) against load and speed. The numbers come from the caller
//! ([`ThetaVStudy`]); nothing here computes physics.

use std::collections::BTreeMap;

use plotters::style::RGBColor;

use crate::ReportError;
use crate::document::{Align, Block, Table};
use crate::figures::{
    Figure, Section, darken, deg, level_of, levels_of, load_shade, sig3, state_legend,
    state_marker, wheel_colour, wheel_legend, wheel_states,
};
use crate::input::{MarginMinimumRow, ReportInput, ThetaVStudy};
use crate::plot::{
    self, FigureSpec, GREY, Glyph, Layer, LegendEntry, Marker, Panel, PanelKind, SERIES_COLOURS,
};

/// The colour of θv's line: near-black, apart from every wheel's colour.
const THETA_V_COLOUR: RGBColor = RGBColor(30, 30, 30);
/// The colours of the drawbar pull's parts: total, above θv, below θv; heavier loads darker,
/// by at most [`PART_DARKEN`] (less than the other figures' half-way to black, so that the
/// three hues stay apart).
const TOTAL: RGBColor = SERIES_COLOURS[0];
const ABOVE: RGBColor = SERIES_COLOURS[1];
const BELOW: RGBColor = SERIES_COLOURS[2];
const PART_DARKEN: f64 = 0.3;

/// A part's colour at load level `i` of `n`.
fn part_shade(c: RGBColor, i: usize, n: usize) -> RGBColor {
    if n <= 1 {
        c
    } else {
        darken(c, PART_DARKEN * i as f64 / (n - 1) as f64)
    }
}

/// The wheel × soil state pairs the study has curves or runs for, in the report's order.
fn panels_of(input: &ReportInput, t: &ThetaVStudy) -> Vec<(String, String)> {
    wheel_states(input)
        .into_iter()
        .filter(|(w, s)| {
            t.curves.iter().any(|c| &c.wheel == w && &c.soil_state == s)
                || t.runs.iter().any(|r| &r.wheel == w && &r.soil_state == s)
        })
        .collect()
}

/// The three figures of the θv section.
pub(crate) fn figures(input: &ReportInput, t: &ThetaVStudy) -> Result<Vec<Figure>, ReportError> {
    let mut out = Vec::new();
    if panels_of(input, t).is_empty() {
        return Ok(out);
    }
    out.push(contact(input, t)?);
    out.push(split(input, t)?);
    if !t.minima.is_empty() {
        out.push(minimum(input, t)?);
    }
    Ok(out)
}

fn marker(i: usize) -> Marker {
    Marker::ALL[i % Marker::ALL.len()]
}

fn series(slip: &[f64], v: &[Option<f64>], scale: f64) -> Vec<(f64, f64)> {
    slip.iter()
        .zip(v)
        .filter_map(|(&s, v)| v.filter(|v| v.is_finite()).map(|v| (s, v * scale)))
        .collect()
}

/// θv = acos(1 − s) against the entry angle θ1 (and the exit angle θ2 where it is not 0),
/// per wheel × soil state: the model's θ1 of the solved sinkage as lines per nominal load,
/// each run's θ1 at its measured sinkage as a point.
fn contact(input: &ReportInput, t: &ThetaVStudy) -> Result<Figure, ReportError> {
    let title = "θv and the contact angles against slip".to_string();
    let mut panels = Vec::new();
    let exit_drawn = t
        .curves
        .iter()
        .flat_map(|c| c.exit_angle_rad.iter().flatten())
        .any(|v| *v != 0.0);
    for (wheel, state) in panels_of(input, t) {
        let levels = levels_of(input, &wheel, &state);
        let base = wheel_colour(input, &wheel);
        let shade = |i: usize| load_shade(base, i, levels.len());
        let mut p = Panel::new(
            format!("wheel {wheel}, {state} soil"),
            "slip (-)",
            "angle from bottom dead centre (deg)",
        );
        p.y_zero = true;
        let curves: Vec<_> = t
            .curves
            .iter()
            .filter(|c| c.wheel == wheel && c.soil_state == state)
            .collect();
        for c in &curves {
            let i = level_of(&levels, c.load_n).unwrap_or(0);
            p.layers.push(Layer::Line {
                points: series(&c.slip, &c.entry_angle_rad, 180.0 / std::f64::consts::PI),
                colour: shade(i),
                dashed: false,
            });
            if exit_drawn {
                p.layers.push(Layer::Line {
                    points: series(&c.slip, &c.exit_angle_rad, 180.0 / std::f64::consts::PI),
                    colour: shade(i),
                    dashed: true,
                });
            }
        }
        if let Some(c) = curves.first() {
            p.layers.push(Layer::Line {
                points: c
                    .slip
                    .iter()
                    .zip(&c.theta_v_rad)
                    .map(|(&s, &v)| (s, deg(v)))
                    .collect(),
                colour: THETA_V_COLOUR,
                dashed: false,
            });
        }
        for (i, l) in levels.iter().enumerate() {
            let pts: Vec<(f64, f64)> = t
                .runs
                .iter()
                .filter(|r| r.wheel == wheel && r.soil_state == state)
                .filter(|r| level_of(&levels, r.load_n) == Some(i))
                .map(|r| (r.slip, deg(r.entry_angle_rad)))
                .collect();
            if !pts.is_empty() {
                p.layers.push(Layer::Points {
                    points: pts,
                    colour: shade(i),
                    marker: marker(i),
                });
            }
            p.legend.push(LegendEntry::new(
                l.label(),
                Glyph::Marker {
                    colour: shade(i),
                    marker: marker(i),
                },
            ));
        }
        panels.push(PanelKind::Xy(p));
    }
    let mut legend = vec![
        LegendEntry::new(
            "θv = acos(1 − s)",
            Glyph::Line {
                colour: THETA_V_COLOUR,
                dashed: false,
            },
        ),
        LegendEntry::new(
            "θ1 of the model's sinkage",
            Glyph::Line {
                colour: GREY,
                dashed: false,
            },
        ),
    ];
    if exit_drawn {
        legend.push(LegendEntry::new(
            "θ2 (model)",
            Glyph::Line {
                colour: GREY,
                dashed: true,
            },
        ));
    }
    let inside = t.runs.iter().filter(|r| r.theta_v_in_contact).count();
    let svg = plot::render(&FigureSpec {
        title: title.clone(),
        legend,
        cols: 2,
        panel_h: 250,
        panels,
    })?;
    Ok(Figure {
        id: "theta-v-contact".into(),
        caption: format!(
            "θv = acos(1 − s), the rim point whose absolute velocity points straight down, \
             against the entry angle θ1: lines, θ1 = acos(1 − z/r) of the sinkage {} predicts \
             per nominal load (darker for heavier loads; {} slips over the measured range, at \
             the median speed of the load's runs); points, θ1 of each run's measured sinkage \
             (the marker of its load in the panel's legend). Where θv is below θ1 it lies in \
             the contact; {inside} of the {} runs have it there at their measured sinkage.{}",
            t.model,
            t.curves.first().map_or(0, |c| c.slip.len()),
            t.runs.len(),
            if exit_drawn {
                " Dashed: the exit angle θ2 (θv ≥ 0 ≥ θ2, so θv never lies behind the contact)."
            } else {
                " The exit angle θ2 is 0 throughout (the model has no rear contact), so θv, \
                 never negative, never lies behind the contact."
            }
        ),
        title,
        section: Section::ThetaV,
        svg,
    })
}

/// The drawbar pull split at θv against slip, per wheel × soil state: the model's total, the
/// part from the contact above θv and the part below it, per nominal load; the runs' parts at
/// their measured sinkage as points.
fn split(input: &ReportInput, t: &ThetaVStudy) -> Result<Figure, ReportError> {
    let title = "Drawbar pull above and below θv against slip".to_string();
    let mut panels = Vec::new();
    for (wheel, state) in panels_of(input, t) {
        let levels = levels_of(input, &wheel, &state);
        let n = levels.len();
        let mut p = Panel::new(
            format!("wheel {wheel}, {state} soil"),
            "slip (-)",
            "drawbar pull (N)",
        );
        p.layers.push(Layer::HLine { y: 0.0 });
        for c in t
            .curves
            .iter()
            .filter(|c| c.wheel == wheel && c.soil_state == state)
        {
            let i = level_of(&levels, c.load_n).unwrap_or(0);
            // The total last and dashed: where θv is beyond θ1 it equals the part below, and
            // both stay visible.
            for (v, colour, dashed) in [
                (&c.drawbar_above_n, ABOVE, false),
                (&c.drawbar_below_n, BELOW, false),
                (&c.drawbar_n, TOTAL, true),
            ] {
                p.layers.push(Layer::Line {
                    points: series(&c.slip, v, 1.0),
                    colour: part_shade(colour, i, n),
                    dashed,
                });
            }
        }
        for (i, _) in levels.iter().enumerate() {
            let runs: Vec<_> = t
                .runs
                .iter()
                .filter(|r| r.wheel == wheel && r.soil_state == state)
                .filter(|r| level_of(&levels, r.load_n) == Some(i))
                .collect();
            if runs.is_empty() {
                continue;
            }
            p.layers.push(Layer::Points {
                points: runs.iter().map(|r| (r.slip, r.drawbar_above_n)).collect(),
                colour: part_shade(ABOVE, i, n),
                marker: Marker::Triangle,
            });
            p.layers.push(Layer::Points {
                points: runs.iter().map(|r| (r.slip, r.drawbar_below_n)).collect(),
                colour: part_shade(BELOW, i, n),
                marker: Marker::Square,
            });
        }
        p.legend = levels
            .iter()
            .enumerate()
            .map(|(i, l)| {
                LegendEntry::new(
                    l.label(),
                    Glyph::Line {
                        colour: part_shade(GREY, i, n),
                        dashed: false,
                    },
                )
            })
            .collect();
        panels.push(PanelKind::Xy(p));
    }
    let legend = vec![
        LegendEntry::new(
            "total",
            Glyph::Line {
                colour: TOTAL,
                dashed: true,
            },
        ),
        LegendEntry::new(
            "above θv: bulldozing",
            Glyph::Line {
                colour: ABOVE,
                dashed: false,
            },
        ),
        LegendEntry::new(
            "below θv: traction",
            Glyph::Line {
                colour: BELOW,
                dashed: false,
            },
        ),
        LegendEntry::new(
            "run, above θv",
            Glyph::Marker {
                colour: ABOVE,
                marker: Marker::Triangle,
            },
        ),
        LegendEntry::new(
            "run, below θv",
            Glyph::Marker {
                colour: BELOW,
                marker: Marker::Square,
            },
        ),
    ];
    let svg = plot::render(&FigureSpec {
        title: title.clone(),
        legend,
        cols: 2,
        panel_h: 250,
        panels,
    })?;
    Ok(Figure {
        id: "theta-v-split".into(),
        caption: format!(
            "The drawbar pull DP = r·b·∫(τ cos θ − σ sin θ) dθ split at θv: the part from the \
             contact above θv (θv..θ1, where the rim moves forward relative to the soil and \
             bulldozes it, with the bulldozing wedge ahead of the rim where the model has one) \
             and the part below it (θ2..θv, where the rim moves backward and shears the soil \
             into traction); they add up to the total (dashed). Lines: {} at the solved sinkage \
             per nominal load, darker for heavier loads; points: the same model's stresses at each \
             run's measured sinkage. Where θv lies beyond θ1 the whole contact is below it and \
             the part above is 0 (a drum is split strip by strip across its crown, each strip \
             at its own θv).",
            t.model
        ),
        title,
        section: Section::ThetaV,
        svg,
    })
}

/// The slip of the smallest margin θ1 − θv and the slip at which θv leaves the contact,
/// against load and against speed: one point per wheel × soil state × load × speed.
fn minimum(input: &ReportInput, t: &ThetaVStudy) -> Result<Figure, ReportError> {
    let title = "Slip of the smallest contact margin θ1 − θv against load and speed".to_string();
    type Pick = (&'static str, fn(&MarginMinimumRow) -> Option<f64>);
    let rows: [Pick; 2] = [
        ("smallest margin", |m| m.slip),
        ("θv leaving the contact", |m| m.exit_slip),
    ];
    type Axis = (&'static str, &'static str, fn(&MarginMinimumRow) -> f64);
    let axes: [Axis; 2] = [
        ("load", "load (N)", |m| m.load_n),
        ("speed", "speed (mm/s)", |m| m.speed_m_s * 1000.0),
    ];
    let at_end = t.minima.iter().filter(|m| m.at_range_end).count();
    let exits = t.minima.iter().filter(|m| m.exit_slip.is_some()).count();
    let mut panels = Vec::new();
    for (what, get) in rows {
        for (name, label, x) in axes {
            let mut p = Panel::new(format!("{what} against {name}"), label, "slip (-)");
            type Key<'a> = (usize, &'a str, &'a str);
            let mut groups: BTreeMap<Key, Vec<(f64, f64)>> = BTreeMap::new();
            for m in &t.minima {
                let Some(s) = get(m) else { continue };
                let wi = input
                    .wheels
                    .iter()
                    .position(|w| w.id == m.wheel)
                    .unwrap_or(usize::MAX);
                groups
                    .entry((wi, &m.wheel, &m.soil_state))
                    .or_default()
                    .push((x(m), s));
            }
            for ((_, wheel, state), pts) in groups {
                p.layers.push(Layer::Points {
                    points: pts,
                    colour: wheel_colour(input, wheel),
                    marker: state_marker(state),
                });
            }
            // Headroom above the points for the note.
            if let Some((_, (lo, hi))) = p.extent() {
                let span = (hi - lo).max(0.01);
                p.y_range = Some((lo - 0.1 * span, hi + 0.4 * span));
            }
            if what == "smallest margin" && at_end > 0 {
                p.note = vec![format!(
                    "{at_end} of {} at the end of the slip range",
                    t.minima.len()
                )];
            }
            if what != "smallest margin" {
                p.empty_text = "θv stays on one side of θ1 over every range".into();
            }
            panels.push(PanelKind::Xy(p));
        }
    }
    let mut legend = wheel_legend(input);
    legend.extend(state_legend(input));
    let svg = plot::render(&FigureSpec {
        title: title.clone(),
        legend,
        cols: 2,
        panel_h: 260,
        panels,
    })?;
    Ok(Figure {
        id: "theta-v-minimum".into(),
        caption: format!(
            "Top: the slip at which the contact margin θ1 − θv of the model curve is smallest, \
             per wheel × soil state × nominal load × nominal speed ({} of them), over the \
             measured slip range of the wheel × soil state; {at_end} of them are at the end of \
             the range, where the margin is still falling and the curve's minimum may lie \
             beyond the measured slips. Bottom: the slip at which θv leaves the contact (θ1 − θv \
             crosses zero), {exits} of {}. Found as {}.",
            t.minima.len(),
            t.minima.len(),
            t.method
        ),
        title,
        section: Section::ThetaV,
        svg,
    })
}

/// The section's opening paragraph and its table of minima.
pub(crate) fn blocks(t: &ThetaVStudy) -> Vec<Block> {
    let inside = t.runs.iter().filter(|r| r.theta_v_in_contact).count();
    let mut b = vec![Block::Para(format!(
        "θv = acos(1 − s) is the point of the rim whose absolute velocity points straight down: \
         above it (θv..θ1) the rim moves forward relative to the soil and bulldozes it, below it \
         (θ2..θv) it moves backward and shears the soil into traction. θv grows with slip; at \
         their measured sinkage, θv lies inside the contact in {inside} of the {} runs. The \
         numbers (here, in summary.json's theta_v) come from {}; the drawbar pull is split with \
         the solver's own stresses and quadrature, so the parts add up to its drawbar pull.",
        t.runs.len(),
        t.model
    ))];
    if t.minima.is_empty() {
        return b;
    }
    let angle = |v: Option<f64>| v.map_or_else(|| "–".to_string(), |v| format!("{:.1}", deg(v)));
    let slip = |v: Option<f64>| v.map_or_else(|| "–".to_string(), |v| format!("{v:.3}"));
    b.push(Block::Table(Table {
        header: [
            "Wheel",
            "Soil",
            "Load (N)",
            "Speed (mm/s)",
            "Runs",
            "Slip range",
            "Slip of smallest margin",
            "Margin θ1 − θv (deg)",
            "θv, θ1 there (deg)",
            "θv leaves contact at slip",
        ]
        .map(String::from)
        .to_vec(),
        rows: t
            .minima
            .iter()
            .map(|m| {
                vec![
                    m.wheel.clone(),
                    m.soil_state.clone(),
                    sig3(m.load_n),
                    sig3(m.speed_m_s * 1000.0),
                    m.runs.to_string(),
                    format!("{:.3}\u{a0}…\u{a0}{:.3}", m.slip_lo, m.slip_hi),
                    slip(m.slip) + if m.at_range_end { " *" } else { "" },
                    angle(m.margin_rad),
                    format!("{}, {}", angle(m.theta_v_rad), angle(m.entry_angle_rad)),
                    slip(m.exit_slip),
                ]
            })
            .collect(),
        widths: vec![0.5, 0.65, 0.6, 0.7, 0.45, 1.1, 1.0, 0.9, 0.9, 1.0],
        align: vec![
            Align::Left,
            Align::Left,
            Align::Right,
            Align::Right,
            Align::Right,
            Align::Right,
            Align::Right,
            Align::Right,
            Align::Right,
            Align::Right,
        ],
        size: 7.5,
    }));
    b.push(Block::Note(format!(
        "The smallest contact margin θ1 − θv of the model curve per wheel, soil state, nominal \
         load and nominal speed (negative: θv beyond the entry angle, outside the contact), \
         searched over the wheel × soil state's measured slip range: {}. * at the end of the \
         range: the margin still falls toward it. θv leaves the contact where θ1 − θv crosses \
         zero (– when it does not within the range).",
        t.method
    )));
    b
}
