//! Where the model fails: residuals against every covariate of the runs, as statistics and as
//! plain-words statements with numbers.
//!
//! For each quantity (sinkage, drawbar pull, torque) the scaled residual r = (prediction −
//! measurement)/scale of every run is tested against each covariate:
//! - a continuous covariate (slip, load, speed): its values are grouped into levels (runs within
//!   [`SLIP_LEVEL`] of slip, [`REL_LEVEL`] of load or speed are one level; more than
//!   [`MAX_LEVELS`] levels are merged into equal-count bins), and every split between two
//!   neighbouring levels is tried: the side whose mean residual is larger in size against the
//!   other side, by Welch's t; the split with the largest |t| is the statement ("sinkage
//!   under-predicted by 35 % above slip 0.45"). Spearman's rank correlation of r with the
//!   covariate is reported beside it.
//! - a categorical covariate (soil state, wheel, shape, crown, lug count, lug height): every level
//!   against the rest, by Welch's t; the level with the largest |t| is the statement.
//!
//! A statement is *significant* when |t| ≥ the threshold given (3 by default: two-sided
//! p ≈ 0.003 for one test; with 3 quantities × up to 9 covariates the family-wise rate stays below
//! about 10 %, and these statements describe, they do not select) and the relative error of the
//! region is at least the given percentage (an effect too small to matter is not reported
//! however many runs show it).
//!
//! Tractive efficiency η = DP·r(1 − s)/T is judged the same way ([`efficiency_statements`]),
//! on its absolute error η_pred − η_meas in efficiency points (×100): η is near zero at low
//! slip, where a relative error means nothing. A region is significant when |t| passes the same
//! threshold and its mean error is at least [`EFFICIENCY_POINTS`]. The statements describe the
//! model's efficiency; they do not select effects (efficiency is a ratio of the drawbar pull and
//! torque the selection already fits).

use crate::RunData;
use crate::stats::{mean, spearman, welch_t};
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};
use soilbin_model::ShapeKind;

/// Slips closer than this are one level (the rig's slip control scatters by about 0.01).
pub const SLIP_LEVEL: f64 = 0.02;
/// Loads or speeds closer than this fraction are one level.
pub const REL_LEVEL: f64 = 0.05;
/// More levels than this are merged into [`BINS`] equal-count bins.
pub const MAX_LEVELS: usize = 8;
/// Number of bins when a covariate has too many levels.
pub const BINS: usize = 6;
/// Fewest runs on each side of a split or in a level for a statement.
pub const MIN_RUNS: usize = 3;

/// Smallest mean efficiency error of a significant efficiency statement, in efficiency points.
pub const EFFICIENCY_POINTS: f64 = 2.0;

/// A measured quantity: the model crate's one [`soilbin_model::Quantity`] (residuals use its
/// first three, [`Quantity::MEASURED`]).
pub use soilbin_model::Quantity;

/// A covariate of the runs.
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize, JsonSchema,
)]
#[serde(rename_all = "snake_case")]
pub enum Covariate {
    /// Measured slip.
    Slip,
    /// Vertical load, N.
    Load,
    /// Carriage speed, mm/s.
    Speed,
    /// Soil state.
    SoilState,
    /// Wheel id.
    Wheel,
    /// Cylinder or drum.
    Shape,
    /// Crown of the rim: edge radius over centre radius.
    Crown,
    /// Number of lugs (smooth: 0).
    LugCount,
    /// Lug height, mm (smooth: 0).
    LugHeight,
}

/// A covariate's value on one run.
#[derive(Debug, Clone, PartialEq)]
pub(crate) enum Value {
    Num(f64),
    Cat(String),
}

impl Covariate {
    /// Every covariate.
    pub const ALL: [Covariate; 9] = [
        Covariate::Slip,
        Covariate::Load,
        Covariate::Speed,
        Covariate::SoilState,
        Covariate::Wheel,
        Covariate::Shape,
        Covariate::Crown,
        Covariate::LugCount,
        Covariate::LugHeight,
    ];

    /// In words.
    pub fn label(self) -> &'static str {
        match self {
            Covariate::Slip => "slip",
            Covariate::Load => "load",
            Covariate::Speed => "speed",
            Covariate::SoilState => "soil state",
            Covariate::Wheel => "wheel",
            Covariate::Shape => "wheel shape",
            Covariate::Crown => "crown",
            Covariate::LugCount => "lug count",
            Covariate::LugHeight => "lug height",
        }
    }

    /// Whether the covariate is a number along which a trend can be read.
    pub fn continuous(self) -> bool {
        matches!(self, Covariate::Slip | Covariate::Load | Covariate::Speed)
    }

    /// The numeric value on a run where the covariate has one (continuous covariates, lug count
    /// and height, crown ratio); `None` for soil state, wheel and shape.
    pub fn number(self, r: &RunData) -> Option<f64> {
        match self.value(r) {
            Value::Num(x) => Some(x),
            Value::Cat(_) => match self {
                Covariate::LugCount => Some(r.wheel.lugs().map_or(0.0, |l| f64::from(l.count()))),
                Covariate::LugHeight => Some(r.wheel.lugs().map_or(0.0, |l| l.height_m() * 1e3)),
                Covariate::Crown => Some(r.wheel.edge_radius_m() / r.wheel.radius_m()),
                _ => None,
            },
        }
    }

    pub(crate) fn value(self, r: &RunData) -> Value {
        match self {
            Covariate::Slip => Value::Num(r.point.slip()),
            Covariate::Load => Value::Num(r.point.load_n()),
            Covariate::Speed => Value::Num(r.point.speed_m_s() * 1e3),
            Covariate::SoilState => Value::Cat(r.state.as_str().to_string()),
            Covariate::Wheel => Value::Cat(r.wheel_id.clone()),
            Covariate::Shape => Value::Cat(r.wheel.shape().as_str().to_string()),
            Covariate::Crown => Value::Cat(match r.wheel.shape() {
                ShapeKind::Cylinder => "no crown".to_string(),
                ShapeKind::Drum => format!(
                    "crown r_edge/r = {:.2}",
                    r.wheel.edge_radius_m() / r.wheel.radius_m()
                ),
            }),
            Covariate::LugCount => Value::Cat(match r.wheel.lugs() {
                None => "smooth".to_string(),
                Some(l) => format!("{} lugs", l.count()),
            }),
            Covariate::LugHeight => Value::Cat(match r.wheel.lugs() {
                None => "smooth".to_string(),
                Some(l) => format!("lugs {:.1} mm high", l.height_m() * 1e3),
            }),
        }
    }

    fn unit(self) -> &'static str {
        match self {
            Covariate::Load => " N",
            Covariate::Speed => " mm/s",
            _ => "",
        }
    }

    fn close(self, a: f64, b: f64) -> bool {
        match self {
            Covariate::Slip => (b - a).abs() <= SLIP_LEVEL,
            _ => (b - a).abs() <= REL_LEVEL * a.abs().max(b.abs()),
        }
    }
}

/// One run's scaled residuals, with what the statements and figures need.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct RunResidual {
    /// Trial id.
    pub trial_id: String,
    /// Wheel id.
    pub wheel: String,
    /// Soil state.
    pub soil_state: String,
    /// Measured slip.
    pub slip: f64,
    /// Load, N.
    #[serde(rename = "load_N")]
    pub load_n: f64,
    /// Carriage speed, mm/s.
    pub speed_mm_s: f64,
    /// (prediction − measurement)/scale of sinkage, `null` where not measured or not predicted.
    pub sinkage: Option<f64>,
    /// (prediction − measurement)/scale of drawbar pull.
    pub drawbar: Option<f64>,
    /// (prediction − measurement)/scale of torque.
    pub torque: Option<f64>,
    /// Predicted sinkage, drawbar pull, torque (SI), where the model converged.
    #[serde(skip)]
    pub predicted: [Option<f64>; 3],
}

impl RunResidual {
    /// The scaled residual of a quantity.
    pub fn get(&self, q: Quantity) -> Option<f64> {
        match q {
            Quantity::Sinkage => self.sinkage,
            Quantity::Drawbar => self.drawbar,
            Quantity::Torque => self.torque,
            Quantity::RollingResistance => None,
        }
    }
}

/// A statement about where the model fails, with its numbers.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct Statement {
    /// The quantity.
    pub quantity: Quantity,
    /// The covariate along which it shows.
    pub covariate: Covariate,
    /// In plain words, e.g. "sinkage under-predicted by 35 % above slip 0.45 (t = 6.1, 24 runs;
    /// on all 4 wheels)".
    pub text: String,
    /// The region, e.g. "slip > 0.45", "wheel LD".
    pub region: String,
    /// 100 · mean(prediction − measurement) / mean(|measurement|) over the region's runs:
    /// negative when the model under-predicts.
    pub relative_error_pct: f64,
    /// Mean scaled residual in the region.
    pub mean_residual: f64,
    /// Welch's t of the region's residuals against the other runs'.
    pub t: f64,
    /// Spearman's rank correlation of the residual with a continuous covariate.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rank_correlation: Option<f64>,
    /// Runs in the region.
    pub runs: usize,
    /// Wheels that show the same sign in the region (at least half the overall mean), of the
    /// wheels with runs there (only for covariates that are not properties of the wheel).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub wheels_agreeing: Option<usize>,
    /// Wheels with at least two runs in the region.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub wheels_with_runs: Option<usize>,
    /// Whether |t| and the relative error pass the thresholds.
    pub significant: bool,
    /// Indices of the region's runs (to merge statements about the same runs).
    #[serde(skip)]
    pub members: Vec<usize>,
}

/// Thresholds of a statement.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StructureThresholds {
    /// Smallest |t|.
    pub t: f64,
    /// Smallest |relative error|, %.
    pub relative_error_pct: f64,
}

/// Levels of a covariate over the runs at `idx`: (label, representative number, run indices).
fn levels(cov: Covariate, runs: &[RunData], idx: &[usize]) -> Vec<(String, f64, Vec<usize>)> {
    if cov.continuous() {
        let mut v: Vec<(f64, usize)> = idx
            .iter()
            .filter_map(|&i| match cov.value(&runs[i]) {
                Value::Num(x) if x.is_finite() => Some((x, i)),
                _ => None,
            })
            .collect();
        v.sort_by(|a, b| a.0.total_cmp(&b.0));
        let mut groups: Vec<Vec<(f64, usize)>> = Vec::new();
        for item in v {
            match groups.last_mut() {
                Some(g) if g.last().is_some_and(|l| cov.close(l.0, item.0)) => g.push(item),
                _ => groups.push(vec![item]),
            }
        }
        if groups.len() > MAX_LEVELS {
            let all: Vec<(f64, usize)> = groups.into_iter().flatten().collect();
            let n = all.len();
            groups = (0..BINS)
                .map(|b| all[b * n / BINS..(b + 1) * n / BINS].to_vec())
                .filter(|g| !g.is_empty())
                .collect();
        }
        groups
            .into_iter()
            .map(|g| {
                let xs: Vec<f64> = g.iter().map(|p| p.0).collect();
                let m = mean(&xs);
                (number_text(cov, m), m, g.into_iter().map(|p| p.1).collect())
            })
            .collect()
    } else {
        let mut out: Vec<(String, f64, Vec<usize>)> = Vec::new();
        for &i in idx {
            let Value::Cat(label) = cov.value(&runs[i]) else {
                continue;
            };
            match out.iter_mut().find(|l| l.0 == label) {
                Some(l) => l.2.push(i),
                None => out.push((label, f64::NAN, vec![i])),
            }
        }
        out.sort_by(|a, b| a.0.cmp(&b.0));
        out
    }
}

fn number_text(cov: Covariate, x: f64) -> String {
    match cov {
        Covariate::Slip => format!("{x:.2}"),
        _ => format!("{}", (x * 10.0).round() / 10.0),
    }
}

/// The best statement of one quantity along one covariate, or `None` when the covariate has a
/// single level on the runs that measure the quantity.
pub fn test(
    q: Quantity,
    cov: Covariate,
    runs: &[RunData],
    res: &[RunResidual],
    th: StructureThresholds,
) -> Option<Statement> {
    let idx: Vec<usize> = (0..runs.len())
        .filter(|&i| res[i].get(q).is_some() && res[i].predicted[q.index()].is_some())
        .collect();
    let lv = levels(cov, runs, &idx);
    if lv.len() < 2 {
        return None;
    }
    let r = |i: usize| res[i].get(q).unwrap_or(0.0);
    let (t, region, inside) = strongest_region(cov, &lv, &idx, &r)?;
    let a: Vec<f64> = inside.iter().map(|&i| r(i)).collect();
    let m = mean(&a);
    let (dev, size): (f64, f64) = inside.iter().fold((0.0, 0.0), |(d, s), &i| {
        let meas = runs[i].measured(q).unwrap_or(0.0);
        let pred = res[i].predicted[q.index()].unwrap_or(meas);
        (d + pred - meas, s + meas.abs())
    });
    let pct = if size > 0.0 { 100.0 * dev / size } else { 0.0 };
    let rho = cov.continuous().then(|| {
        let x: Vec<f64> = idx
            .iter()
            .filter_map(|&i| match cov.value(&runs[i]) {
                Value::Num(x) => Some(x),
                Value::Cat(_) => None,
            })
            .collect();
        let y: Vec<f64> = idx.iter().map(|&i| r(i)).collect();
        spearman(&x, &y)
    });
    // Agreement across wheels, for covariates that are not a property of the wheel.
    let (agree, with_runs) = if matches!(
        cov,
        Covariate::Slip | Covariate::Load | Covariate::Speed | Covariate::SoilState
    ) {
        let mut wheels: Vec<&str> = inside.iter().map(|&i| runs[i].wheel_id.as_str()).collect();
        wheels.sort_unstable();
        wheels.dedup();
        let mut agree = 0;
        let mut with = 0;
        for w in &wheels {
            let v: Vec<f64> = inside
                .iter()
                .filter(|&&i| runs[i].wheel_id == *w)
                .map(|&i| r(i))
                .collect();
            if v.len() < 2 {
                continue;
            }
            with += 1;
            let mw = mean(&v);
            if mw.signum() == m.signum() && mw.abs() >= 0.5 * m.abs() {
                agree += 1;
            }
        }
        (Some(agree), Some(with))
    } else {
        (None, None)
    };
    let significant = t.abs() >= th.t && pct.abs() >= th.relative_error_pct;
    let direction = if pct < 0.0 { "under" } else { "over" };
    let place = place_words(cov, &region);
    let mut text = format!(
        "{} {direction}-predicted by {:.0} % {place} (t = {t:.1}, {} runs",
        q.label(),
        pct.abs(),
        inside.len()
    );
    if let Some(rho) = rho {
        text.push_str(&format!(", rank correlation with {} {rho:.2}", cov.label()));
    }
    text.push(')');
    if let (Some(a), Some(w)) = (agree, with_runs)
        && w > 1
    {
        if a == w && w == 2 {
            text.push_str(" on both wheels");
        } else if a == w {
            text.push_str(&format!(" on all {w} wheels"));
        } else {
            text.push_str(&format!(" on {a} of {w} wheels"));
        }
    }
    Some(Statement {
        quantity: q,
        covariate: cov,
        text,
        region,
        relative_error_pct: pct,
        mean_residual: m,
        t,
        rank_correlation: rho,
        runs: inside.len(),
        wheels_agreeing: agree,
        wheels_with_runs: with_runs,
        significant,
        members: {
            let mut m = inside;
            m.sort_unstable();
            m
        },
    })
}

/// The candidate regions of a covariate's levels over the runs `idx`, each tried against the
/// rest by Welch's t on `r`: for a continuous covariate every split between neighbouring levels
/// (either side), for a categorical one every level. The one with the largest |t| among those
/// with [`MIN_RUNS`] on each side whose mean is the larger in size: (t, region, its runs).
fn strongest_region(
    cov: Covariate,
    lv: &[(String, f64, Vec<usize>)],
    idx: &[usize],
    r: &dyn Fn(usize) -> f64,
) -> Option<(f64, String, Vec<usize>)> {
    let mut regions: Vec<(String, Vec<usize>, Vec<usize>)> = Vec::new();
    if cov.continuous() {
        for k in 0..lv.len().saturating_sub(1) {
            let below: Vec<usize> = lv[..=k].iter().flat_map(|l| l.2.clone()).collect();
            let above: Vec<usize> = lv[k + 1..].iter().flat_map(|l| l.2.clone()).collect();
            let cut = number_text(cov, 0.5 * (lv[k].1 + lv[k + 1].1));
            regions.push((
                format!("{} > {cut}{}", cov.label(), cov.unit()),
                above.clone(),
                below.clone(),
            ));
            regions.push((
                format!("{} < {cut}{}", cov.label(), cov.unit()),
                below,
                above,
            ));
        }
    } else {
        for (label, _, members) in lv {
            let rest: Vec<usize> = idx
                .iter()
                .copied()
                .filter(|i| !members.contains(i))
                .collect();
            let region = match cov {
                Covariate::Wheel => format!("wheel {label}"),
                Covariate::SoilState => format!("{label} soil"),
                Covariate::Shape => format!("{label} wheels"),
                _ => label.clone(),
            };
            regions.push((region, members.clone(), rest));
        }
    }
    let mut best: Option<(f64, String, Vec<usize>)> = None;
    for (label, inside, outside) in regions {
        if inside.len() < MIN_RUNS || outside.len() < MIN_RUNS {
            continue;
        }
        let a: Vec<f64> = inside.iter().map(|&i| r(i)).collect();
        let b: Vec<f64> = outside.iter().map(|&i| r(i)).collect();
        // The region must be the side with the larger mean residual in size.
        if mean(&a).abs() < mean(&b).abs() {
            continue;
        }
        let t = welch_t(&a, &b);
        if best.as_ref().is_none_or(|bst| t.abs() > bst.0.abs()) {
            best = Some((t, label, inside));
        }
    }
    best
}

/// Where a region is, in words: "above slip 0.45", "in loose soil", "on wheel LD".
fn place_words(cov: Covariate, region: &str) -> String {
    match cov {
        Covariate::Slip | Covariate::Load | Covariate::Speed => {
            let (side, cut) = region
                .split_once(" > ")
                .map(|(_, c)| ("above", c))
                .or_else(|| region.split_once(" < ").map(|(_, c)| ("below", c)))
                .unwrap_or(("at", region));
            format!("{side} {} {cut}", cov.label())
        }
        Covariate::SoilState => format!("in {region}"),
        Covariate::Shape => format!("on {region}"),
        Covariate::Wheel => format!("on {region}"),
        _ if region == "smooth" => "on smooth wheels".to_string(),
        _ => format!("on wheels with {region}"),
    }
}

/// Order of preference when several covariates single out the same runs (a lugged wheel is
/// "wheel LC", "16 lugs" and "lugs 10 mm high" at once): the physical property first, the wheel
/// id last.
const PREFERENCE: [Covariate; 9] = [
    Covariate::Slip,
    Covariate::Load,
    Covariate::Speed,
    Covariate::SoilState,
    Covariate::LugHeight,
    Covariate::LugCount,
    Covariate::Crown,
    Covariate::Shape,
    Covariate::Wheel,
];

/// Every quantity against every covariate: the best statement of each pair (significant or not),
/// strongest first. Of statements about the same quantity and the same runs only the one with
/// the most physical covariate is kept.
pub fn analyse(runs: &[RunData], res: &[RunResidual], th: StructureThresholds) -> Vec<Statement> {
    merge(&analyse_all(runs, res, th))
}

/// Every quantity against every covariate, without merging (one statement per pair that has
/// two levels), in [`PREFERENCE`] order per quantity.
pub fn analyse_all(
    runs: &[RunData],
    res: &[RunResidual],
    th: StructureThresholds,
) -> Vec<Statement> {
    Quantity::MEASURED
        .iter()
        .flat_map(|&q| PREFERENCE.iter().map(move |&c| (q, c)))
        .filter_map(|(q, c)| test(q, c, runs, res, th))
        .collect()
}

/// Keep, of statements about the same quantity and runs, the first in [`PREFERENCE`] order;
/// strongest first.
pub fn merge(all: &[Statement]) -> Vec<Statement> {
    let mut out: Vec<Statement> = Vec::new();
    for s in all {
        if out
            .iter()
            .any(|o| o.quantity == s.quantity && o.members == s.members)
        {
            continue;
        }
        out.push(s.clone());
    }
    out.sort_by(|a, b| b.t.abs().total_cmp(&a.t.abs()));
    out
}

/// Where the model's tractive efficiency fails: one region of one covariate, in points.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct EfficiencyStatement {
    /// The covariate along which it shows.
    pub covariate: Covariate,
    /// The region, e.g. "slip > 0.45", "wheel LD".
    pub region: String,
    /// Mean of η_pred − η_meas over the region's runs, efficiency points (×100): negative when
    /// the model under-predicts.
    pub error_points: f64,
    /// Welch's t of the region's errors against the other runs'.
    pub t: f64,
    /// Runs in the region.
    pub runs: usize,
    /// Whether |t| and the error pass the thresholds.
    pub significant: bool,
    /// In plain words, e.g. "tractive efficiency over-predicted by 3.1 points above slip 0.45
    /// (t = 4.2, 24 runs)".
    pub text: String,
    /// Indices of the region's runs.
    #[serde(skip)]
    pub members: Vec<usize>,
}

/// η_pred − η_meas of each run in efficiency points, None where either has no efficiency
/// (torque not positive, drawbar pull or torque not measured or not predicted).
pub fn efficiency_errors(runs: &[RunData], res: &[RunResidual]) -> Vec<Option<f64>> {
    runs.iter()
        .zip(res)
        .map(|(r, e)| {
            let (s, radius) = (r.point.slip(), r.wheel.radius_m());
            let eta = |dp: Option<f64>, t: Option<f64>| {
                soilbin_model::tractive_efficiency(dp?, t?, radius, s)
            };
            let meas = eta(r.measured(Quantity::Drawbar), r.measured(Quantity::Torque))?;
            let pred = eta(
                e.predicted[Quantity::Drawbar.index()],
                e.predicted[Quantity::Torque.index()],
            )?;
            Some(100.0 * (pred - meas))
        })
        .collect()
}

/// The efficiency error against every covariate: per covariate the region (a split of a
/// continuous covariate's levels, or one level of a categorical one, as for the quantities) with
/// the largest |t|; of regions with the same runs the most physical covariate's; strongest
/// first. `th.t` is the t threshold; the error threshold is [`EFFICIENCY_POINTS`].
pub fn efficiency_statements(
    runs: &[RunData],
    res: &[RunResidual],
    th: StructureThresholds,
) -> Vec<EfficiencyStatement> {
    let err = efficiency_errors(runs, res);
    let idx: Vec<usize> = (0..runs.len()).filter(|&i| err[i].is_some()).collect();
    let e = |i: usize| err[i].unwrap_or(0.0);
    let mut out: Vec<EfficiencyStatement> = Vec::new();
    for cov in PREFERENCE {
        let lv = levels(cov, runs, &idx);
        if lv.len() < 2 {
            continue;
        }
        let Some((t, region, mut inside)) = strongest_region(cov, &lv, &idx, &e) else {
            continue;
        };
        inside.sort_unstable();
        if out.iter().any(|o| o.members == inside) {
            continue;
        }
        let m = mean(&inside.iter().map(|&i| e(i)).collect::<Vec<_>>());
        let direction = if m < 0.0 { "under" } else { "over" };
        let place = place_words(cov, &region);
        out.push(EfficiencyStatement {
            covariate: cov,
            text: format!(
                "tractive efficiency {direction}-predicted by {:.1} points {place} (t = {t:.1}, {} runs)",
                m.abs(),
                inside.len()
            ),
            region,
            error_points: m,
            t,
            runs: inside.len(),
            significant: t.abs() >= th.t && m.abs() >= EFFICIENCY_POINTS,
            members: inside,
        });
    }
    out.sort_by(|a, b| b.t.abs().total_cmp(&a.t.abs()));
    out
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;
    use soilbin_model::{OperatingPoint, SoilState, Wheel};

    /// 8 slips × 3 replicates on one wheel: measured DP = 10·s N, T = 2 N·m; the prediction
    /// matches below slip 0.35 and over-predicts the drawbar pull by 1 N above it.
    fn case() -> (Vec<RunData>, Vec<RunResidual>) {
        let slips = [0.05, 0.1, 0.15, 0.2, 0.4, 0.45, 0.5, 0.55];
        let mut runs = Vec::new();
        let mut res = Vec::new();
        for (k, &s) in slips.iter().enumerate() {
            for rep in 0..3 {
                let dp = 10.0 * s + 0.01 * rep as f64;
                runs.push(RunData {
                    trial_id: format!("t{k}-{rep}"),
                    condition: format!("c{k}"),
                    wheel_id: "SC".into(),
                    wheel: Wheel::cylinder(0.15, 0.11).unwrap(),
                    state: SoilState::Natural,
                    point: OperatingPoint::new(40.0, s, 0.01).unwrap(),
                    sinkage_m: Some(0.01),
                    drawbar_n: Some(dp),
                    torque_nm: Some(2.0),
                });
                let extra = if s > 0.35 { 1.0 } else { 0.002 * rep as f64 };
                res.push(RunResidual {
                    trial_id: format!("t{k}-{rep}"),
                    wheel: "SC".into(),
                    soil_state: "natural".into(),
                    slip: s,
                    load_n: 40.0,
                    speed_mm_s: 10.0,
                    sinkage: Some(0.0),
                    drawbar: Some(0.0),
                    torque: Some(0.0),
                    predicted: [Some(0.01), Some(dp + extra), Some(2.0)],
                });
            }
        }
        (runs, res)
    }

    const TH: StructureThresholds = StructureThresholds {
        t: 3.0,
        relative_error_pct: 5.0,
    };

    #[test]
    fn efficiency_errors_are_points_of_the_one_definition() {
        let (runs, res) = case();
        let e = efficiency_errors(&runs, &res);
        // Above 0.35: 1 N more drawbar pull at T = 2 N·m, r = 0.15: Δη = 0.15·(1 − s)/2.
        for (i, r) in runs.iter().enumerate() {
            let s = r.point.slip();
            if s > 0.35 {
                let want = 100.0 * 0.15 * (1.0 - s) / 2.0;
                assert!((e[i].unwrap() - want).abs() < 1e-9, "{s}: {:?}", e[i]);
            } else {
                assert!(e[i].unwrap().abs() < 0.1);
            }
        }
        // No torque measured: no efficiency.
        let mut runs2 = runs.clone();
        runs2[0].torque_nm = None;
        assert_eq!(efficiency_errors(&runs2, &res)[0], None);
    }

    #[test]
    fn the_strongest_efficiency_region_is_named_in_points() {
        let (runs, res) = case();
        let all = efficiency_statements(&runs, &res, TH);
        let top = &all[0];
        assert_eq!(top.covariate, Covariate::Slip);
        assert_eq!(top.region, "slip > 0.30");
        assert_eq!(top.runs, 12);
        // The mean of 100·0.15·(1 − s)/2 over the four slips above.
        let want = [0.4, 0.45, 0.5, 0.55]
            .iter()
            .map(|s| 100.0 * 0.15 * (1.0 - s) / 2.0)
            .sum::<f64>()
            / 4.0;
        assert!((top.error_points - want).abs() < 1e-9);
        assert!(top.significant && top.t > 3.0);
        assert!(
            top.text.starts_with(
                "tractive efficiency over-predicted by 3.9 points above slip 0.30 (t = "
            ),
            "{}",
            top.text
        );
        // One wheel, one state: those covariates have one level and say nothing.
        assert!(all.iter().all(|s| s.covariate == Covariate::Slip));
        // An error below 2 points is not significant however clear: 0.2 N more drawbar pull
        // above slip 0.35 is at most 0.9 points, with |t| far above 3.
        let (runs, mut res) = case();
        for (r, e) in runs.iter().zip(&mut res) {
            let dp = r.drawbar_n.unwrap();
            e.predicted[1] = Some(if r.point.slip() > 0.35 { dp + 0.2 } else { dp });
        }
        let small = efficiency_statements(&runs, &res, TH);
        let top = &small[0];
        assert_eq!(top.region, "slip > 0.30");
        assert!(top.t.abs() > 3.0 && top.error_points.abs() < 1.0, "{top:?}");
        assert!(small.iter().all(|s| !s.significant), "{small:?}");
    }
}
