//! The laboratory's correction factors, fitted in log space, one Clarabel QP per quantity:
//!
//! ln measured − ln classical = level[state] + Σ slip_k·s^k + Σ shape_k·κ^k + Σ lug_k·lug_terms_k
//!
//! with the basis functions of `soilbin_model::corrections` (so the definition lives in one
//! place) and the slip polynomial constrained non-decreasing (d/ds ≥ 0) on a grid over the
//! data's slips; it is 1 at s = 0 by construction (no constant term: the level carries it).
//! The number of terms of each kind follows what the data can tell apart: slip degree ≤ the
//! number of distinct slips − 1, shape terms ≤ the number of distinct crowns − 1, lug terms ≤
//! the number of distinct lug geometries − 1 (smooth wheels included). Points where the measured
//! or the classical value is not positive have no logarithm: they are left out and counted.

use crate::error::FitError;
use crate::lm::VarBound;
use crate::qp::{Qp, Row};
use crate::soiltests::ProblemFit;
use crate::stats;
use crate::wheel::RunData;
use soilbin_model::corrections::{lug_terms, shape_terms, slip_terms};
use soilbin_model::{CorrectionFactor, Corrections, Quantity, SoilState, Solve, Wheel};

/// Settings of the correction fits.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CorrectionOptions {
    /// Highest power of s in the slip factor (fewer when the data have fewer slips).
    pub slip_degree: usize,
    /// Highest power of κ in the shape factor.
    pub shape_degree: usize,
    /// Most lug terms.
    pub lug_terms: usize,
    /// Grid points over the data's slips where d(ln factor)/ds ≥ 0 is imposed.
    pub grid: usize,
}

impl Default for CorrectionOptions {
    fn default() -> Self {
        CorrectionOptions {
            slip_degree: 2,
            shape_degree: 2,
            lug_terms: 2,
            grid: 21,
        }
    }
}

/// One point of a correction fit.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CorrectionPoint<'a> {
    pub state: SoilState,
    pub wheel: &'a Wheel,
    pub slip: f64,
    pub classical: f64,
    pub measured: f64,
}

/// The fitted factor of one quantity and its statistics.
#[derive(Debug, Clone, PartialEq)]
pub struct CorrectionFit {
    pub quantity: Quantity,
    pub factor: CorrectionFactor,
    pub fit: ProblemFit,
}

/// Distinct vectors (to 1e-9) among `values`: sort, then count changes (n log n).
fn distinct_count(values: impl Iterator<Item = Vec<f64>>) -> usize {
    let mut v: Vec<Vec<f64>> = values.collect();
    let cmp = |a: &Vec<f64>, b: &Vec<f64>| {
        a.iter()
            .zip(b)
            .map(|(x, y)| x.total_cmp(y))
            .find(|o| o.is_ne())
            .unwrap_or(std::cmp::Ordering::Equal)
    };
    v.sort_by(cmp);
    let same = |a: &Vec<f64>, b: &Vec<f64>| a.iter().zip(b).all(|(x, y)| (x - y).abs() <= 1e-9);
    let mut n = 0;
    for i in 0..v.len() {
        if i == 0 || !same(&v[i - 1], &v[i]) {
            n += 1;
        }
    }
    n
}

/// Fit the factor of one quantity.
pub fn fit_correction(
    quantity: Quantity,
    points: &[CorrectionPoint<'_>],
    opts: &CorrectionOptions,
) -> Result<CorrectionFit, FitError> {
    let problem = format!("corrections.{quantity}");
    let usable: Vec<&CorrectionPoint<'_>> = points
        .iter()
        .filter(|p| {
            p.measured > 0.0
                && p.classical > 0.0
                && p.measured.is_finite()
                && p.classical.is_finite()
        })
        .collect();
    let left_out = points.len() - usable.len();
    if usable.is_empty() {
        return Err(FitError::Design {
            problem,
            what: format!(
                "no point with a positive measured and classical value ({left_out} left out)"
            ),
        });
    }
    let mut states: Vec<SoilState> = usable.iter().map(|p| p.state).collect();
    states.sort();
    states.dedup();
    let slips = distinct_count(usable.iter().map(|p| vec![p.slip]));
    let slip_deg = opts.slip_degree.min(slips.saturating_sub(1));
    let crowns = distinct_count(usable.iter().map(|p| shape_terms(p.wheel, 1)));
    let shape_deg = opts.shape_degree.min(crowns.saturating_sub(1));
    let lugs = distinct_count(usable.iter().map(|p| lug_terms(p.wheel, 2)));
    let lug_n = opts.lug_terms.min(lugs.saturating_sub(1));

    let mut names: Vec<String> = states.iter().map(|s| format!("level.{s}")).collect();
    names.extend((1..=slip_deg).map(|k| format!("slip[{k}]")));
    names.extend((1..=shape_deg).map(|k| format!("shape[{k}]")));
    names.extend((1..=lug_n).map(|k| format!("lug[{k}]")));
    let ncol = names.len();
    let mut m = Vec::with_capacity(usable.len());
    let mut y = Vec::with_capacity(usable.len());
    for p in &usable {
        let mut row = vec![0.0; ncol];
        if let Some(i) = states.iter().position(|s| *s == p.state) {
            row[i] = 1.0;
        }
        let mut c = states.len();
        for v in slip_terms(p.slip, slip_deg) {
            row[c] = v;
            c += 1;
        }
        for v in shape_terms(p.wheel, shape_deg) {
            row[c] = v;
            c += 1;
        }
        for v in lug_terms(p.wheel, lug_n) {
            row[c] = v;
            c += 1;
        }
        m.push(row);
        y.push(p.measured.ln() - p.classical.ln());
    }
    let mut qp = Qp::least_squares(&m, &y, None);
    // Non-decreasing slip factor on a grid over the data's slips.
    if slip_deg >= 2 {
        let (lo, hi) = usable
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), p| {
                (a.min(p.slip), b.max(p.slip))
            });
        let g = opts.grid.max(2);
        for i in 0..g {
            let s = lo + (hi - lo) * i as f64 / (g - 1) as f64;
            let mut coefs = vec![0.0; ncol];
            for k in 1..=slip_deg {
                coefs[states.len() + k - 1] = k as f64 * s.powi(k as i32 - 1);
            }
            qp.rows.push(Row {
                name: format!("d(ln slip factor)/ds >= 0 at s = {s:.3}"),
                coefs,
                lower: 0.0,
                upper: f64::INFINITY,
            });
        }
    } else if slip_deg == 1 {
        let mut coefs = vec![0.0; ncol];
        coefs[states.len()] = 1.0;
        qp.rows.push(Row {
            name: "slip[1] >= 0 (non-decreasing slip factor)".into(),
            coefs,
            lower: 0.0,
            upper: f64::INFINITY,
        });
    }
    let rows = qp.rows.clone();
    let sol = qp.solve()?;
    if !sol.status.is_solved() {
        return Err(FitError::Solver {
            problem,
            status: sol.status.to_string(),
        });
    }
    let x = sol.x;
    let r: Vec<f64> = m
        .iter()
        .zip(&y)
        .map(|(row, yi)| row.iter().zip(&x).map(|(a, b)| a * b).sum::<f64>() - yi)
        .collect();
    let bounds = vec![VarBound::closed(f64::NEG_INFINITY, f64::INFINITY); ncol];
    let sst = stats::grouped_sst(&y, &vec![0; y.len()]);
    let mut analysis = stats::analyze(
        &names,
        &x,
        &bounds,
        &m,
        &r,
        sst,
        sol.status.record(),
        sol.iterations,
    );
    let dof = analysis
        .stats
        .points
        .saturating_sub(analysis.stats.parameters);
    stats::constrain_intervals(
        &mut analysis.estimates,
        &rows,
        &x,
        dof,
        &analysis.covariance,
    );
    let mut factor = CorrectionFactor::default();
    for (i, s) in states.iter().enumerate() {
        factor.level.insert(s.as_str().to_string(), x[i]);
    }
    let mut c = states.len();
    factor.slip = x[c..c + slip_deg].to_vec();
    c += slip_deg;
    factor.shape = x[c..c + shape_deg].to_vec();
    c += shape_deg;
    factor.lug = x[c..c + lug_n].to_vec();
    Ok(CorrectionFit {
        quantity,
        factor,
        fit: ProblemFit {
            problem,
            analysis,
            bounds,
            left_out,
            active_constraints: crate::qp::active_rows(&rows, &x),
            interval_method: soilbin_model::fit_record::IntervalMethod::CurveFit,
        },
    })
}

/// The points of one quantity from runs and their classical predictions (non-converged
/// predictions are left out like non-positive values).
pub fn correction_points<'a>(
    quantity: Quantity,
    runs: &'a [RunData],
    classical: &[Solve],
) -> Vec<CorrectionPoint<'a>> {
    runs.iter()
        .zip(classical)
        .filter_map(|(r, s)| {
            let measured = match quantity {
                Quantity::Sinkage => r.sinkage_m,
                Quantity::Torque => r.torque_nm,
                Quantity::RollingResistance => r.rolling_resistance_n(),
                Quantity::Drawbar => r.drawbar_n,
            }?;
            let classical = match s.converged() {
                Some(p) => match quantity {
                    Quantity::Sinkage => p.sinkage_m,
                    Quantity::Torque => p.torque_nm,
                    Quantity::RollingResistance => p.rolling_resistance_n,
                    Quantity::Drawbar => p.drawbar_n,
                },
                None => f64::NAN,
            };
            Some(CorrectionPoint {
                state: r.state,
                wheel: &r.wheel,
                slip: r.point.slip(),
                classical,
                measured,
            })
        })
        .collect()
}

/// The three factors (sinkage, torque, rolling resistance; drawbar pull follows as
/// T_c/r − RR_c).
/// The correction factors of sinkage, torque and rolling resistance. A quantity no run
/// measures, or whose points cannot carry a fit, is not fitted: its factor is 1, and it comes
/// back with why (quantity, reason) instead of stopping the fit.
pub fn fit_corrections(
    runs: &[RunData],
    classical: &[Solve],
    opts: &CorrectionOptions,
) -> Result<NotFittedCorrections, FitError> {
    let mut fits = Vec::new();
    let mut skipped = Vec::new();
    let mut corrections = Corrections::default();
    for q in [
        Quantity::Sinkage,
        Quantity::Torque,
        Quantity::RollingResistance,
    ] {
        if runs.iter().all(|r| r.measured(q).is_none()) {
            let why = match q {
                Quantity::RollingResistance => {
                    "rolling resistance T/r - DP needs torque and drawbar pull, and no run measures both"
                        .to_string()
                }
                _ => format!("{} is not measured", q.label()),
            };
            skipped.push((q, why));
            continue;
        }
        let pts = correction_points(q, runs, classical);
        match fit_correction(q, &pts, opts) {
            Ok(f) => {
                match q {
                    Quantity::Sinkage => corrections.sinkage = f.factor.clone(),
                    Quantity::Torque => corrections.torque = f.factor.clone(),
                    _ => corrections.rolling_resistance = f.factor.clone(),
                }
                fits.push(f);
            }
            Err(FitError::Design { what, .. }) => skipped.push((q, what)),
            Err(e) => return Err(e),
        }
    }
    Ok((corrections, fits, skipped))
}

/// What [`fit_corrections`] gives: the factors, the fits made, and the quantities not fitted
/// with why.
pub type NotFittedCorrections = (Corrections, Vec<CorrectionFit>, Vec<(Quantity, String)>);

#[cfg(test)]
mod tests {
    use super::*;
    use soilbin_model::{Lugs, ShapeKind};

    fn wheels() -> Vec<Wheel> {
        let lugs = Some(Lugs::new(16, 0.01, 0.003).unwrap());
        vec![
            Wheel::cylinder(0.15, 0.11).unwrap(),
            Wheel::new(0.15, 0.11, ShapeKind::Cylinder, None, lugs).unwrap(),
            Wheel::new(0.15, 0.11, ShapeKind::Drum, Some(0.135), None).unwrap(),
            Wheel::new(0.15, 0.11, ShapeKind::Drum, Some(0.135), lugs).unwrap(),
        ]
    }

    /// Data generated from a known factor, with a little deterministic noise.
    fn points<'a>(wheels: &'a [Wheel], truth: &CorrectionFactor) -> Vec<CorrectionPoint<'a>> {
        let mut rng = soilbin_model::rng::Rng::new(3);
        let mut out = Vec::new();
        for w in wheels {
            for &state in &SoilState::ALL {
                for &s in &[0.0, 0.05, 0.1, 0.2, 0.3, 0.45, 0.6] {
                    for rep in 0..3 {
                        let classical = 0.01 + 0.001 * rep as f64;
                        let f = truth.factor(state, w, s) * (1.0 + 0.005 * rng.normal());
                        out.push(CorrectionPoint {
                            state,
                            wheel: w,
                            slip: s,
                            classical,
                            measured: classical * f,
                        });
                    }
                }
            }
        }
        out
    }

    #[test]
    fn recovers_a_known_factor_and_respects_monotonicity() {
        let ws = wheels();
        let truth = CorrectionFactor {
            level: [("natural".into(), 0.1), ("loose".into(), -0.05)].into(),
            slip: vec![0.8, -0.3],
            shape: vec![1.5],
            lug: vec![2.0],
        };
        let pts = points(&ws, &truth);
        let fit = fit_correction(Quantity::Sinkage, &pts, &CorrectionOptions::default()).unwrap();
        assert_eq!(fit.factor.slip.len(), 2);
        assert_eq!(fit.factor.shape.len(), 1, "one crown besides the cylinders");
        assert_eq!(fit.factor.lug.len(), 1, "one lug geometry besides smooth");
        let want = [
            ("level.natural", 0.1),
            ("level.loose", -0.05),
            ("slip[1]", 0.8),
            ("slip[2]", -0.3),
            ("shape[1]", 1.5),
            ("lug[1]", 2.0),
        ];
        assert_eq!(fit.fit.analysis.estimates.len(), want.len());
        for (name, t) in want {
            let e = fit
                .fit
                .analysis
                .estimates
                .iter()
                .find(|e| e.name == name)
                .unwrap();
            let se = e.std_err.unwrap();
            assert!(
                (e.value - t).abs() < 4.0 * se + 1e-9,
                "{}: {} ± {se} vs {t}",
                e.name,
                e.value
            );
        }
        // Factor 1 at s = 0 apart from the level; non-decreasing over the data's slips.
        let w = &ws[0];
        let f0 = fit.factor.ln_factor(SoilState::Natural, w, 0.0);
        assert!((f0 - fit.factor.level["natural"]).abs() < 1e-15);
        let mut last = f64::NEG_INFINITY;
        for i in 0..=60 {
            let v = fit.factor.ln_factor(SoilState::Natural, w, i as f64 * 0.01);
            assert!(v >= last - 1e-9, "decreasing at s = {}", i as f64 * 0.01);
            last = v;
        }
    }

    #[test]
    fn a_decreasing_truth_is_held_non_decreasing() {
        let ws = wheels();
        let truth = CorrectionFactor {
            level: [("natural".into(), 0.0), ("loose".into(), 0.0)].into(),
            slip: vec![-0.5],
            shape: vec![],
            lug: vec![],
        };
        let pts = points(&ws, &truth);
        let fit = fit_correction(Quantity::Torque, &pts, &CorrectionOptions::default()).unwrap();
        let d = |s: f64| {
            fit.factor
                .slip
                .iter()
                .enumerate()
                .map(|(k, c)| (k + 1) as f64 * c * s.powi(k as i32))
                .sum::<f64>()
        };
        for i in 0..=20 {
            assert!(d(0.6 * i as f64 / 20.0) >= -1e-7);
        }
    }

    #[test]
    fn non_positive_points_are_left_out_and_counted() {
        let ws = wheels();
        let truth = CorrectionFactor::default();
        let mut pts = points(&ws, &truth);
        pts[0].measured = -1.0;
        pts[1].classical = 0.0;
        pts[2].measured = f64::NAN;
        let fit = fit_correction(
            Quantity::RollingResistance,
            &pts,
            &CorrectionOptions::default(),
        )
        .unwrap();
        assert_eq!(fit.fit.left_out, 3);
        assert_eq!(fit.fit.analysis.stats.points, pts.len() - 3);
    }

    #[test]
    fn one_slip_gives_no_slip_terms() {
        let ws = wheels();
        let pts: Vec<CorrectionPoint<'_>> = points(&ws, &CorrectionFactor::default())
            .into_iter()
            .filter(|p| p.slip == 0.2)
            .collect();
        let fit = fit_correction(Quantity::Sinkage, &pts, &CorrectionOptions::default()).unwrap();
        assert!(fit.factor.slip.is_empty());
    }
}
