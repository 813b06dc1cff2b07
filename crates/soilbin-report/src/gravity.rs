//! The figures of `soilbin report --gravity`: per wheel × soil state the fitted model's sinkage,
//! drawbar pull and torque against slip at the gravity the runs were taken at (left) and at
//! the gravity asked for (right), the same mass on both sides, each row on one y scale. The
//! numbers come from the caller ([`GravityStudy`]); nothing here computes physics.

use crate::ReportError;
use crate::figures::{Figure, Q, Section, level_of, levels_of, load_shade, slug, wheel_colour};
use crate::input::{GravityCurve, GravityStudy, ReportInput};
use crate::plot::{self, FigureSpec, Glyph, Layer, LegendEntry, Panel, PanelKind};

/// `9.81 m/s²` with at most four significant digits.
fn g_text(g: f64) -> String {
    let s = format!("{g:.3}");
    let s = s.trim_end_matches('0').trim_end_matches('.');
    format!("{s} m/s²")
}

/// The paragraph that opens the section.
pub(crate) fn intro(g: &GravityStudy) -> String {
    format!(
        "The {} at {} (the gravity the runs were taken at, left) and at {} (right), for the \
         same mass: a load W here is W · {} / {} there. {}",
        g.model,
        g_text(g.measured_m_s2),
        g_text(g.target_m_s2),
        g_text(g.target_m_s2),
        g_text(g.measured_m_s2),
        g.basis
    )
}

/// One figure per wheel × soil state that has curves, in the report's wheel order.
pub(crate) fn figures(input: &ReportInput, g: &GravityStudy) -> Result<Vec<Figure>, ReportError> {
    let mut pairs: Vec<(String, String)> = Vec::new();
    for w in &input.wheels {
        for c in g.curves.iter().filter(|c| c.wheel == w.id) {
            let pair = (c.wheel.clone(), c.soil_state.clone());
            if !pairs.contains(&pair) {
                pairs.push(pair);
            }
        }
    }
    pairs
        .iter()
        .map(|(wheel, state)| figure(input, g, wheel, state))
        .collect()
}

fn points(c: &GravityCurve, values: &[crate::input::Quantities], q: Q) -> Vec<(f64, f64)> {
    c.slip
        .iter()
        .zip(values)
        .filter_map(|(&s, v)| q.shown(v).map(|y| (s, y)))
        .collect()
}

fn figure(
    input: &ReportInput,
    g: &GravityStudy,
    wheel: &str,
    state: &str,
) -> Result<Figure, ReportError> {
    let curves: Vec<&GravityCurve> = g
        .curves
        .iter()
        .filter(|c| c.wheel == wheel && c.soil_state == state)
        .collect();
    let base = wheel_colour(input, wheel);
    let levels = levels_of(input, wheel, state);
    let n = levels.len().max(curves.len());
    let shade = |c: &GravityCurve| {
        let i = level_of(&levels, c.load_n).unwrap_or(0);
        load_shade(base, i, n)
    };
    let (here, there) = (g_text(g.measured_m_s2), g_text(g.target_m_s2));
    let mut panels = Vec::new();
    for q in [Q::Sinkage, Q::Drawbar, Q::Torque] {
        let mut pair = [
            Panel::new(format!("{} at {here}", q.name()), "slip (-)", q.label()),
            Panel::new(format!("{} at {there}", q.name()), "slip (-)", q.label()),
        ];
        for c in &curves {
            for (p, values) in pair.iter_mut().zip([&c.measured, &c.target]) {
                p.layers.push(Layer::Line {
                    points: points(c, values, q),
                    colour: shade(c),
                    dashed: false,
                });
            }
        }
        // One y scale per row, from 0 for sinkage and torque, so that the two gravities compare
        // by eye.
        let mut lo = f64::INFINITY;
        let mut hi = f64::NEG_INFINITY;
        for p in &pair {
            if let Some((_, (a, b))) = p.extent() {
                lo = lo.min(a);
                hi = hi.max(b);
            }
        }
        if matches!(q, Q::Sinkage | Q::Torque) {
            lo = lo.min(0.0);
        }
        for p in &mut pair {
            if lo.is_finite() && hi.is_finite() && hi > lo {
                let pad = 0.05 * (hi - lo);
                p.y_range = Some((if lo == 0.0 { 0.0 } else { lo - pad }, hi + pad));
            }
            if p.layers
                .iter()
                .all(|l| matches!(l, Layer::Line { points, .. } if points.is_empty()))
            {
                p.empty_text = "no solve converged".into();
            }
        }
        panels.extend(pair.map(PanelKind::Xy));
    }
    let legend: Vec<LegendEntry> = curves
        .iter()
        .map(|c| {
            LegendEntry::new(
                format!(
                    "{} N here, {} N there",
                    crate::figures::sig3(c.load_n),
                    crate::figures::sig3(c.load_at_target_n)
                ),
                Glyph::Line {
                    colour: shade(c),
                    dashed: false,
                },
            )
        })
        .collect();
    let title = format!("Wheel {wheel} in {state} soil at {here} and {there}");
    let svg = plot::render(&FigureSpec {
        title: title.clone(),
        legend,
        cols: 2,
        panel_h: 212,
        panels,
    })?;
    let speeds: Vec<String> = curves
        .iter()
        .map(|c| crate::figures::sig3(c.speed_m_s * 1e3))
        .collect();
    Ok(Figure {
        id: format!("gravity-{}-{}", slug(wheel), slug(state)),
        caption: format!(
            "Wheel {wheel}, {state} soil: the {} against slip over the measured slip range, at \
             {here} (left) and at {there} (right), one curve per nominal load, the same mass on \
             both sides (legend: its load at each gravity), darker for heavier loads; carriage \
             speed {} mm/s. {}",
            g.model,
            speeds.join(", "),
            g.basis
        ),
        title,
        section: Section::Gravity,
        svg,
    })
}
