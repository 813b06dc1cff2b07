//! Grouped cross-validation: folds by test condition, and the held-out gap.
//!
//! Runs sharing a condition key (`RunData::condition`: same wheel, soil state, load, commanded
//! slip and speed; replicates and the two halves of one condition share it) always fall in the
//! same fold, so no model is scored on a replicate of a run it was fitted to. Conditions are
//! shuffled with the seed and dealt round-robin into the folds, so fold sizes differ by at most
//! one condition.

use crate::structure::Quantity;
use crate::{RunData, Scales};
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};
use soilbin_model::Solve;

/// Scaled residual given to a held-out run whose prediction does not converge: an error as
/// large as the RMS of the quantity (the model predicting nothing), so a candidate that breaks
/// the solve is penalized instead of silently scored on fewer runs.
pub const FAILED_PREDICTION_RESIDUAL: f64 = 1.0;

/// The fold of every run (0..k), grouped by condition and shuffled by `seed`; `k` is lowered to
/// the number of conditions when there are fewer.
pub fn folds(runs: &[RunData], k: usize, seed: u64) -> (Vec<usize>, usize) {
    let mut conditions: Vec<&str> = runs.iter().map(|r| r.condition.as_str()).collect();
    conditions.sort_unstable();
    conditions.dedup();
    let k = k.min(conditions.len()).max(1);
    // Fisher-Yates with the seed.
    let mut rng = soilbin_model::rng::SplitMix64::new(seed ^ 0x5EED_F01D);
    for i in (1..conditions.len()).rev() {
        let j = rng.below(i + 1);
        conditions.swap(i, j);
    }
    let fold_of: std::collections::HashMap<&str, usize> = conditions
        .iter()
        .enumerate()
        .map(|(i, c)| (*c, i % k))
        .collect();
    (
        runs.iter()
            .map(|r| fold_of.get(r.condition.as_str()).copied().unwrap_or(0))
            .collect(),
        k,
    )
}

/// The gap between model and measurement: root-mean-square scaled residuals.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct Gap {
    /// RMS over runs and over the three quantities of (prediction − measurement)/scale.
    pub combined: f64,
    /// RMS over runs of the sinkage residual (`null` when no run measures it).
    pub sinkage: Option<f64>,
    /// RMS over runs of the drawbar-pull residual.
    pub drawbar: Option<f64>,
    /// RMS over runs of the torque residual.
    pub torque: Option<f64>,
    /// Runs scored.
    pub runs: usize,
    /// Runs whose prediction did not converge (scored with
    /// [`FAILED_PREDICTION_RESIDUAL`]).
    pub failed_predictions: usize,
}

impl Gap {
    /// The gap of scaled residuals (`[sinkage, drawbar, torque]` per run, `None` where not
    /// measured).
    pub fn of(residuals: &[[Option<f64>; 3]], failed: usize) -> Gap {
        let mut sum = [0.0; 3];
        let mut n = [0usize; 3];
        for r in residuals {
            for q in 0..3 {
                if let Some(v) = r[q] {
                    sum[q] += v * v;
                    n[q] += 1;
                }
            }
        }
        let per = |q: usize| (n[q] > 0).then(|| (sum[q] / n[q] as f64).sqrt());
        let total: usize = n.iter().sum();
        Gap {
            combined: if total > 0 {
                (sum.iter().sum::<f64>() / total as f64).sqrt()
            } else {
                0.0
            },
            sinkage: per(0),
            drawbar: per(1),
            torque: per(2),
            runs: residuals.len(),
            failed_predictions: failed,
        }
    }

    /// The entry of one quantity.
    pub fn get(&self, q: Quantity) -> Option<f64> {
        match q {
            Quantity::Sinkage => self.sinkage,
            Quantity::Drawbar => self.drawbar,
            Quantity::Torque => self.torque,
            Quantity::RollingResistance => None,
        }
    }
}

/// Scaled residuals of one run from its solve: `None` where not measured; the failed-prediction
/// residual where measured but not converged. Also the predicted values and whether it failed.
pub fn run_residuals(
    r: &RunData,
    solve: &Solve,
    s: &Scales,
) -> ([Option<f64>; 3], [Option<f64>; 3], bool) {
    let scale = [s.sinkage_m, s.drawbar_n, s.torque_nm];
    let p = solve.converged();
    let pred = p.map(|p| [p.sinkage_m, p.drawbar_n, p.torque_nm]);
    let mut res = [None; 3];
    let mut out_pred = [None; 3];
    for q in Quantity::MEASURED {
        let i = q.index();
        if let Some(m) = r.measured(q) {
            res[i] = Some(match pred {
                Some(v) => (v[i] - m) / scale[i],
                None => FAILED_PREDICTION_RESIDUAL,
            });
        }
        out_pred[i] = pred.map(|v| v[i]);
    }
    (res, out_pred, pred.is_none())
}

/// The drop of the squared combined gap from `before` to `after` (held-out residuals of the same
/// runs), and its standard error from the spread over conditions: D_g = Σ over condition g's
/// entries of (e_before² − e_after²), drop = Σ D_g / N, SE = √(G·s²_D) / N with N the number of
/// entries and G of conditions. Returns (drop of gap², SE).
pub fn paired_drop(
    runs: &[RunData],
    before: &[[Option<f64>; 3]],
    after: &[[Option<f64>; 3]],
) -> (f64, f64) {
    let mut by: std::collections::BTreeMap<&str, f64> = std::collections::BTreeMap::new();
    let mut n = 0usize;
    for ((r, b), a) in runs.iter().zip(before).zip(after) {
        for q in 0..3 {
            if let (Some(x), Some(y)) = (b[q], a[q]) {
                *by.entry(r.condition.as_str()).or_default() += x * x - y * y;
                n += 1;
            }
        }
    }
    if n == 0 {
        return (0.0, 0.0);
    }
    let d: Vec<f64> = by.values().copied().collect();
    let g = d.len() as f64;
    let drop = d.iter().sum::<f64>() / n as f64;
    let se = (g * crate::stats::variance(&d)).sqrt() / n as f64;
    (drop, se)
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;
    use soilbin_model::{OperatingPoint, SoilState, Wheel};

    fn run(i: usize, condition: &str) -> RunData {
        RunData {
            trial_id: format!("t{i}"),
            condition: condition.into(),
            wheel_id: "SC".into(),
            wheel: Wheel::cylinder(0.15, 0.11).unwrap(),
            state: SoilState::Natural,
            point: OperatingPoint::new(40.0, 0.2, 0.01).unwrap(),
            sinkage_m: Some(0.01),
            drawbar_n: Some(5.0),
            torque_nm: None,
        }
    }

    #[test]
    fn replicates_share_a_fold_and_the_seed_decides_the_deal() {
        // 12 conditions, three replicates each.
        let runs: Vec<RunData> = (0..36).map(|i| run(i, &format!("c{}", i % 12))).collect();
        let (f, k) = folds(&runs, 5, 7);
        assert_eq!(k, 5);
        for (a, ra) in runs.iter().enumerate() {
            for (b, rb) in runs.iter().enumerate() {
                if ra.condition == rb.condition {
                    assert_eq!(f[a], f[b]);
                }
            }
        }
        // Sizes in conditions differ by at most one: 12 = 3 + 3 + 2 + 2 + 2.
        let mut sizes = [0usize; 5];
        for (i, r) in runs.iter().enumerate().take(12) {
            assert_eq!(r.condition, format!("c{i}"));
            sizes[f[i]] += 1;
        }
        sizes.sort_unstable();
        assert_eq!(sizes, [2, 2, 2, 3, 3]);
        assert_eq!(folds(&runs, 5, 7).0, f);
        assert_ne!(folds(&runs, 5, 8).0, f);
        // Fewer conditions than folds: one condition per fold.
        assert_eq!(folds(&runs[..3], 5, 1).1, 3);
    }

    #[test]
    fn gap_is_the_rms_over_entries_and_per_quantity() {
        let g = Gap::of(&[[Some(3.0), Some(0.0), None], [Some(4.0), None, None]], 0);
        assert!((g.combined - (25.0f64 / 3.0).sqrt()).abs() < 1e-15);
        assert!((g.sinkage.unwrap() - 12.5f64.sqrt()).abs() < 1e-15);
        assert_eq!((g.drawbar, g.torque), (Some(0.0), None));
        // Paired drop: two conditions, entries 3 in all.
        let runs = [run(0, "a"), run(1, "b")];
        let (d, se) = paired_drop(
            &runs,
            &[[Some(2.0), Some(1.0), None], [Some(2.0), None, None]],
            &[[Some(1.0), Some(1.0), None], [Some(0.0), None, None]],
        );
        // D_a = 3, D_b = 4: drop 7/3, se = sqrt(2·0.5)/3.
        assert!((d - 7.0 / 3.0).abs() < 1e-15 && (se - 1.0 / 3.0).abs() < 1e-15);
    }
}
