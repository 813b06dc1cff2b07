//! Error tables per wheel × soil state: mean and worst relative error of sinkage, rolling
//! resistance, drawbar pull and torque, classical model beside the fitted model and the
//! corrected model.
//!
//! Relative error = |predicted − measured| / |measured|; for the forces (drawbar pull, rolling
//! resistance), where |measured| < [`NEAR_ZERO_OF_LOAD`] × load, relative to the load instead
//! (drawbar pull crosses zero near the self-propelled point, where a ratio to the measured value
//! means nothing).

use crate::wheel::RunData;
use soilbin_model::fit_record::ErrorRow;
use soilbin_model::{Corrections, Solve};
use std::collections::BTreeMap;

/// Below this fraction of the load a measured force counts as near zero.
pub const NEAR_ZERO_OF_LOAD: f64 = 0.05;

/// The four quantities of the table, in print order.
pub const QUANTITIES: [&str; 4] = ["sinkage", "rolling_resistance", "drawbar", "torque"];

/// Predicted values of one run: [sinkage, rolling resistance, drawbar, torque].
pub type Quad = [f64; 4];

fn predicted(s: &Solve) -> Option<Quad> {
    s.converged().map(|p| {
        [
            p.sinkage_m,
            p.rolling_resistance_n,
            p.drawbar_n,
            p.torque_nm,
        ]
    })
}

/// Corrected predictions of each run (None where the solve did not converge).
pub fn corrected(runs: &[RunData], solves: &[Solve], c: &Corrections) -> Vec<Option<Quad>> {
    runs.iter()
        .zip(solves)
        .map(|(r, s)| {
            s.converged().map(|p| {
                let k = c.apply(r.state, &r.wheel, &r.point, p);
                [
                    k.sinkage_m,
                    k.rolling_resistance_n,
                    k.drawbar_n,
                    k.torque_nm,
                ]
            })
        })
        .collect()
}

fn measured(r: &RunData) -> [Option<f64>; 4] {
    [
        r.sinkage_m,
        r.rolling_resistance_n(),
        r.drawbar_n,
        r.torque_nm,
    ]
}

/// The relative error of one value (see the module doc) and whether it is relative to the load.
pub fn rel_error(q: usize, predicted: f64, measured: f64, load_n: f64) -> (f64, bool) {
    let force = q == 1 || q == 2;
    if force && measured.abs() < NEAR_ZERO_OF_LOAD * load_n {
        ((predicted - measured).abs() / load_n, true)
    } else {
        ((predicted - measured).abs() / measured.abs(), false)
    }
}

#[derive(Default)]
struct Acc {
    n: usize,
    to_load: usize,
    sum: [f64; 3],
    worst: [f64; 3],
    count: [usize; 3],
}

/// The table: one row per wheel × soil state × quantity with a measured value. `model` are the
/// fitted model's predictions (effects on), `corr` the corrected ones.
pub fn error_table(
    runs: &[RunData],
    classical: &[Solve],
    model: Option<&[Solve]>,
    corr: Option<&[Option<Quad>]>,
) -> Vec<ErrorRow> {
    let mut acc: BTreeMap<(String, String, usize), Acc> = BTreeMap::new();
    for (i, r) in runs.iter().enumerate() {
        let meas = measured(r);
        let preds = [
            predicted(&classical[i]),
            model.and_then(|m| predicted(&m[i])),
            corr.and_then(|c| c[i]),
        ];
        for q in 0..4 {
            let Some(y) = meas[q] else { continue };
            let a = acc
                .entry((r.wheel_id.clone(), r.state.as_str().to_string(), q))
                .or_default();
            a.n += 1;
            let mut to_load = false;
            for (k, p) in preds.iter().enumerate() {
                if let Some(p) = p {
                    let (e, l) = rel_error(q, p[q], y, r.point.load_n());
                    to_load = l;
                    a.sum[k] += e;
                    a.worst[k] = a.worst[k].max(e);
                    a.count[k] += 1;
                }
            }
            if to_load {
                a.to_load += 1;
            }
        }
    }
    acc.into_iter()
        .map(|((wheel, state, q), a)| {
            let mean = |k: usize| (a.count[k] > 0).then(|| a.sum[k] / a.count[k] as f64);
            let worst = |k: usize| (a.count[k] > 0).then_some(a.worst[k]);
            ErrorRow {
                wheel,
                soil_state: state,
                quantity: QUANTITIES[q].to_string(),
                runs: a.n,
                relative_to_load: a.to_load,
                classical_mean: mean(0).unwrap_or(f64::NAN),
                classical_worst: worst(0).unwrap_or(f64::NAN),
                model_mean: if model.is_some() { mean(1) } else { None },
                model_worst: if model.is_some() { worst(1) } else { None },
                corrected_mean: mean(2),
                corrected_worst: worst(2),
            }
        })
        .collect()
}

/// Mean relative error of one quantity over runs (for comparisons, e.g. held-out data).
pub fn mean_error(runs: &[RunData], preds: &[Option<Quad>], q: usize) -> f64 {
    let mut s = 0.0;
    let mut n = 0;
    for (r, p) in runs.iter().zip(preds) {
        if let (Some(y), Some(p)) = (measured(r)[q], p) {
            s += rel_error(q, p[q], y, r.point.load_n()).0;
            n += 1;
        }
    }
    if n > 0 { s / n as f64 } else { f64::NAN }
}

/// Predicted quads of solves.
pub fn quads(solves: &[Solve]) -> Vec<Option<Quad>> {
    solves.iter().map(predicted).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn near_zero_forces_are_relative_to_the_load() {
        // Drawbar pull 0.5 N at a 60 N load: below 5 % of the load → relative to the load.
        let (e, l) = rel_error(2, 1.1, 0.5, 60.0);
        assert!(l && (e - 0.6 / 60.0).abs() < 1e-15);
        // Sinkage is never relative to the load.
        let (e, l) = rel_error(0, 0.011, 0.010, 60.0);
        assert!(!l && (e - 0.1).abs() < 1e-12);
        // A force well away from zero is relative to itself.
        let (e, l) = rel_error(1, 9.0, 10.0, 60.0);
        assert!(!l && (e - 0.1).abs() < 1e-12);
    }
}
