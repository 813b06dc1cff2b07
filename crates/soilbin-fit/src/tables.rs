//! Error tables per wheel × soil state: mean and worst relative error of sinkage, rolling
//! resistance, drawbar pull and torque, classical model beside the fitted model and the
//! corrected model. The one error-table rule: the fit record and the report both come from
//! [`error_table`].
//!
//! Relative error = |predicted − measured| / |measured|; for the forces (drawbar pull, rolling
//! resistance), where |measured| < [`NEAR_ZERO_OF_LOAD`] × load, relative to the load instead
//! (drawbar pull crosses zero near the self-propelled point, where a ratio to the measured value
//! means nothing). A quantity no run measures has no row: it is not measured, not zero.

use crate::wheel::RunData;
use soilbin_model::fit_record::{EfficiencyRow, ErrorRow};
use soilbin_model::{Corrections, Quantity, Solve, tractive_efficiency};
use std::collections::BTreeMap;

/// Below this fraction of the load a measured force counts as near zero.
pub const NEAR_ZERO_OF_LOAD: f64 = 0.05;

/// The four quantities of the table, in print order.
pub const QUANTITIES: [Quantity; 4] = [
    Quantity::Sinkage,
    Quantity::RollingResistance,
    Quantity::Drawbar,
    Quantity::Torque,
];

/// Predicted values of one run, indexed by [`Quantity::index`]: [sinkage, drawbar, torque,
/// rolling resistance].
pub type Quad = [f64; 4];

fn predicted(s: &Solve) -> Option<Quad> {
    s.converged().map(|p| {
        [
            p.sinkage_m,
            p.drawbar_n,
            p.torque_nm,
            p.rolling_resistance_n,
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
                    k.drawbar_n,
                    k.torque_nm,
                    k.rolling_resistance_n,
                ]
            })
        })
        .collect()
}

/// The relative error of one value (see the module doc) and whether it is relative to the load.
pub fn rel_error(q: Quantity, predicted: f64, measured: f64, load_n: f64) -> (f64, bool) {
    let force = matches!(q, Quantity::Drawbar | Quantity::RollingResistance);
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

/// The table: one row per wheel × soil state × quantity with a measured value, in wheel, state
/// and [`QUANTITIES`] order. `model` are the fitted model's predictions (effects on), `corr`
/// the corrected ones.
pub fn error_table(
    runs: &[RunData],
    classical: &[Solve],
    model: Option<&[Solve]>,
    corr: Option<&[Option<Quad>]>,
) -> Vec<ErrorRow> {
    let mut acc: BTreeMap<(String, soilbin_model::SoilState, usize), Acc> = BTreeMap::new();
    for (i, r) in runs.iter().enumerate() {
        let preds = [
            predicted(&classical[i]),
            model.and_then(|m| predicted(&m[i])),
            corr.and_then(|c| c[i]),
        ];
        for (order, q) in QUANTITIES.into_iter().enumerate() {
            let Some(y) = r.measured(q) else { continue };
            let a = acc.entry((r.wheel_id.clone(), r.state, order)).or_default();
            a.n += 1;
            let mut to_load = false;
            for (k, p) in preds.iter().enumerate() {
                if let Some(p) = p {
                    let (e, l) = rel_error(q, p[q.index()], y, r.point.load_n());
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
        .map(|((wheel, state, order), a)| {
            let mean = |k: usize| (a.count[k] > 0).then(|| a.sum[k] / a.count[k] as f64);
            let worst = |k: usize| (a.count[k] > 0).then_some(a.worst[k]);
            ErrorRow {
                wheel,
                soil_state: state,
                quantity: QUANTITIES[order],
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

/// The efficiency table: one row per wheel × soil state with a measured efficiency (a
/// measured drawbar pull and a positive measured torque), in wheel and state order. Errors are
/// absolute, |η_pred − η_meas|: efficiency is near zero at low slip, where a ratio to it means
/// nothing. A prediction whose torque is not positive has no efficiency and is not counted.
pub fn efficiency_table(
    runs: &[RunData],
    classical: &[Solve],
    model: Option<&[Solve]>,
    corr: Option<&[Option<Quad>]>,
) -> Vec<EfficiencyRow> {
    // The error table's accumulator (its `to_load` is not used: efficiency errors are absolute).
    let mut acc: BTreeMap<(String, soilbin_model::SoilState), Acc> = BTreeMap::new();
    for (i, r) in runs.iter().enumerate() {
        let (radius, slip) = (r.wheel.radius_m(), r.point.slip());
        let Some(measured) = r
            .drawbar_n
            .zip(r.torque_nm)
            .and_then(|(dp, t)| tractive_efficiency(dp, t, radius, slip))
        else {
            continue;
        };
        let preds = [
            predicted(&classical[i]),
            model.and_then(|m| predicted(&m[i])),
            corr.and_then(|c| c[i]),
        ];
        let a = acc.entry((r.wheel_id.clone(), r.state)).or_default();
        a.n += 1;
        for (k, p) in preds.iter().enumerate() {
            let eta = p.and_then(|p| {
                tractive_efficiency(
                    p[Quantity::Drawbar.index()],
                    p[Quantity::Torque.index()],
                    radius,
                    slip,
                )
            });
            if let Some(eta) = eta {
                let e = (eta - measured).abs();
                a.sum[k] += e;
                a.worst[k] = a.worst[k].max(e);
                a.count[k] += 1;
            }
        }
    }
    acc.into_iter()
        .map(|((wheel, state), a)| {
            let mean = |k: usize| (a.count[k] > 0).then(|| a.sum[k] / a.count[k] as f64);
            let worst = |k: usize| (a.count[k] > 0).then_some(a.worst[k]);
            EfficiencyRow {
                wheel,
                soil_state: state,
                runs: a.n,
                classical_mean: mean(0),
                classical_worst: worst(0),
                model_mean: model.and(mean(1)),
                model_worst: model.and(worst(1)),
                corrected_mean: mean(2),
                corrected_worst: worst(2),
            }
        })
        .collect()
}

/// Mean relative error of one quantity over runs (for comparisons, e.g. held-out data).
pub fn mean_error(runs: &[RunData], preds: &[Option<Quad>], q: Quantity) -> f64 {
    let mut s = 0.0;
    let mut n = 0;
    for (r, p) in runs.iter().zip(preds) {
        if let (Some(y), Some(p)) = (r.measured(q), p) {
            s += rel_error(q, p[q.index()], y, r.point.load_n()).0;
            n += 1;
        }
    }
    if n > 0 { s / n as f64 } else { f64::NAN }
}

/// Predicted quads of solves.
pub fn quads(solves: &[Solve]) -> Vec<Option<Quad>> {
    solves.iter().map(predicted).collect()
}

/// Run-to-run scatter of each measured quantity around `model` (and around `corrected`, when
/// given): √(Σ r² / dof) over the runs with a measured value and a converged prediction, dof =
/// those runs less their share of the `parameters` free in the fit of all quantities together
/// (at least 1). None for a quantity no run measures.
pub fn scatter(
    runs: &[RunData],
    model: &[Solve],
    corrected: Option<&[Option<Quad>]>,
    parameters: usize,
) -> Vec<soilbin_model::fit_record::ScatterRecord> {
    let model: Vec<Option<Quad>> = model.iter().map(predicted).collect();
    let residuals = |pred: &[Option<Quad>], q: Quantity| -> Vec<f64> {
        runs.iter()
            .zip(pred)
            .filter_map(|(r, p)| Some(p.as_ref()?[q.index()] - r.measured(q)?))
            .collect()
    };
    let points: usize = Quantity::MEASURED
        .iter()
        .map(|&q| residuals(&model, q).len())
        .sum();
    let mut out = Vec::new();
    for q in Quantity::ALL {
        let r = residuals(&model, q);
        if r.is_empty() {
            continue;
        }
        let share = if points > 0 {
            parameters as f64 * r.len() as f64 / points as f64
        } else {
            0.0
        };
        let dof = (r.len() as f64 - share).max(1.0);
        let sd = |r: &[f64]| (r.iter().map(|x| x * x).sum::<f64>() / dof).sqrt();
        out.push(soilbin_model::fit_record::ScatterRecord {
            quantity: q,
            unit: match q {
                Quantity::Sinkage => "m",
                Quantity::Torque => "N·m",
                Quantity::Drawbar | Quantity::RollingResistance => "N",
            }
            .to_string(),
            runs: r.len(),
            dof,
            model_sd: sd(&r),
            corrected_sd: corrected.map(|c| sd(&residuals(c, q))),
        });
    }
    out
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;
    use soilbin_model::{OperatingPoint, Prediction, SoilState, Wheel};

    fn run(i: usize, slip: f64, sinkage_m: f64, drawbar_n: f64, torque_nm: f64) -> RunData {
        RunData {
            trial_id: format!("t{i}"),
            condition: format!("c{i}"),
            wheel_id: "SC".into(),
            wheel: Wheel::cylinder(0.15, 0.11).unwrap(),
            state: SoilState::Natural,
            point: OperatingPoint::new(60.0, slip, 0.01).unwrap(),
            sinkage_m: Some(sinkage_m),
            drawbar_n: Some(drawbar_n),
            torque_nm: Some(torque_nm),
        }
    }

    fn solve(sinkage_m: f64, drawbar_n: f64, torque_nm: f64) -> Solve {
        Solve::Converged(Prediction {
            sinkage_m,
            entry_angle_rad: 0.3,
            max_stress_angle_rad: 0.1,
            exit_angle_rad: 0.0,
            load_n: 60.0,
            drawbar_n,
            torque_nm,
            efficiency: None,
            rolling_resistance_n: soilbin_model::rolling_resistance_n(torque_nm, 0.15, drawbar_n),
            theta_v_rad: 0.5,
            theta_v_in_contact: true,
            evaluations: 4,
        })
    }

    #[test]
    fn efficiency_errors_are_absolute_and_skip_undriven_runs() {
        // η = DP·r(1 − s)/T with r = 0.15 m. Run 0: measured 10 N, 2 N·m at s = 0.2 → 0.6;
        // classical 8 N, 2 N·m → 0.48 (error 0.12), model exact. Run 1: measured 5 N, 3 N·m
        // at s = 0.5 → 0.125; classical 5 N, 1.5 N·m → 0.25 (0.125), model's torque -1 N·m:
        // no efficiency, not counted. Run 2: measured torque 0: no measured efficiency.
        let runs = [
            run(0, 0.2, 0.01, 10.0, 2.0),
            run(1, 0.5, 0.01, 5.0, 3.0),
            run(2, 0.1, 0.01, -1.0, 0.0),
        ];
        let classical = [
            solve(0.01, 8.0, 2.0),
            solve(0.01, 5.0, 1.5),
            solve(0.01, 1.0, 1.0),
        ];
        let model = [
            solve(0.01, 10.0, 2.0),
            solve(0.01, 5.0, -1.0),
            solve(0.01, 1.0, 1.0),
        ];
        let t = efficiency_table(&runs, &classical, Some(&model), None);
        assert_eq!(t.len(), 1);
        let row = &t[0];
        assert_eq!(row.runs, 2);
        let close = |a: Option<f64>, b: f64| assert!((a.unwrap() - b).abs() < 1e-12, "{a:?} {b}");
        close(row.classical_mean, 0.5 * (0.12 + 0.125));
        close(row.classical_worst, 0.125);
        close(row.model_mean, 0.0);
        close(row.model_worst, 0.0);
        assert_eq!(row.corrected_mean, None);
        // Without a model, no model column.
        let t = efficiency_table(&runs, &classical, None, None);
        assert_eq!(t[0].model_mean, None);
    }

    #[test]
    fn scatter_is_the_residual_sd_with_the_parameters_share_of_the_dof() {
        // Four runs, sinkage residuals ±1 mm, drawbar ±2 N, torque exact and not measured in
        // one run: 4 + 4 + 3 = 11 residuals share the 3 parameters, so a quantity with 4
        // residuals has dof 4 − 3·4/11 and sd = √(Σ r² / dof).
        let mut runs: Vec<RunData> = (0..4)
            .map(|i| {
                let s = if i % 2 == 0 { 1.0 } else { -1.0 };
                run(i, 0.1 * i as f64, 0.010 + 0.001 * s, 10.0 + 2.0 * s, 3.0)
            })
            .collect();
        runs[3].torque_nm = None;
        let pred: Vec<Solve> = (0..4).map(|_| solve(0.010, 10.0, 3.0)).collect();
        let sc = scatter(&runs, &pred, None, 3);
        let get = |q: Quantity| sc.iter().find(|s| s.quantity == q).unwrap();
        let dof = 4.0 - 3.0 * 4.0 / 11.0;
        assert!((get(Quantity::Sinkage).model_sd - (4e-6f64 / dof).sqrt()).abs() < 1e-12);
        assert!((get(Quantity::Drawbar).model_sd - (16.0f64 / dof).sqrt()).abs() < 1e-12);
        assert_eq!(get(Quantity::Torque).runs, 3);
        assert!(get(Quantity::Torque).model_sd.abs() < 1e-12);
        assert_eq!(get(Quantity::Sinkage).unit, "m");
        assert_eq!(get(Quantity::Sinkage).corrected_sd, None);
    }

    #[test]
    fn the_table_is_mean_and_worst_per_wheel_state_and_quantity() {
        // Sinkage 10 mm and 12 mm measured, 8 mm predicted: errors 0.2 and 1/3.
        // Drawbar 1.5 N (below 5 % of 60 N: relative to the load) and 20 N, predicted 3 N and
        // 18 N: errors 1.5/60 and 0.1.
        let runs = [run(0, 0.1, 0.010, 1.5, 2.0), run(1, 0.4, 0.012, 20.0, 4.0)];
        let classical = [solve(0.008, 3.0, 2.0), solve(0.008, 18.0, 4.4)];
        let rows = error_table(&runs, &classical, None, None);
        // Four quantities of one wheel in one state, in print order.
        let order: Vec<Quantity> = rows.iter().map(|r| r.quantity).collect();
        assert_eq!(order, QUANTITIES);
        let sink = &rows[0];
        assert!((sink.classical_mean - (0.2 + 1.0 / 3.0) / 2.0).abs() < 1e-12);
        assert!((sink.classical_worst - 1.0 / 3.0).abs() < 1e-12);
        assert_eq!((sink.runs, sink.relative_to_load), (2, 0));
        assert_eq!((sink.model_mean, sink.corrected_mean), (None, None));
        let dp = rows
            .iter()
            .find(|r| r.quantity == Quantity::Drawbar)
            .unwrap();
        assert!((dp.classical_mean - (1.5 / 60.0 + 0.1) / 2.0).abs() < 1e-12);
        assert_eq!(dp.relative_to_load, 1);
        // A quantity no run measures has no row: torque left out of both runs.
        let mut no_torque = runs.clone();
        for r in &mut no_torque {
            r.torque_nm = None;
        }
        let rows = error_table(&no_torque, &classical, None, None);
        assert!(
            rows.iter().all(
                |r| r.quantity != Quantity::Torque && r.quantity != Quantity::RollingResistance
            )
        );
        assert_eq!(rows.len(), 2);
    }

    #[test]
    fn near_zero_forces_are_relative_to_the_load() {
        // Drawbar pull 0.5 N at a 60 N load: below 5 % of the load → relative to the load.
        let (e, l) = rel_error(Quantity::Drawbar, 1.1, 0.5, 60.0);
        assert!(l && (e - 0.6 / 60.0).abs() < 1e-15);
        // Sinkage is never relative to the load.
        let (e, l) = rel_error(Quantity::Sinkage, 0.011, 0.010, 60.0);
        assert!(!l && (e - 0.1).abs() < 1e-12);
        // A force well away from zero is relative to itself.
        let (e, l) = rel_error(Quantity::RollingResistance, 9.0, 10.0, 60.0);
        assert!(!l && (e - 0.1).abs() < 1e-12);
    }
}
