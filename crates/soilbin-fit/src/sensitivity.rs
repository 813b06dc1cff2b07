//! Sensitivity of predicted sinkage and rolling resistance to soil-test error: a seeded Monte
//! Carlo over the fitted covariance of (kc, kphi, n), the relative change at 90 % confidence at
//! the data's operating points, and one-at-a-time shares (each parameter moved by ± its
//! standard error alone; share = its squared change over the sum).

use crate::linalg::cholesky;
use crate::rng::Rng;
use crate::soiltests::ProblemFit;
use crate::wheel::RunData;
use rayon::prelude::*;
use soilbin_model::fit_record::SensitivityRecord;
use soilbin_model::{Model, SoilState};
use std::collections::BTreeMap;

/// Settings of the Monte Carlo.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SensitivityOptions {
    pub samples: usize,
    /// At most this many operating points (evenly spread over the state's runs).
    pub max_points: usize,
    pub seed: u64,
}

impl Default for SensitivityOptions {
    fn default() -> Self {
        SensitivityOptions {
            samples: 200,
            max_points: 24,
            seed: 1,
        }
    }
}

const NAMES: [&str; 3] = ["kc", "kphi", "n"];

/// [sinkage, rolling resistance] of every point with `model`, None where a solve fails.
fn predict(model: &Model, runs: &[&RunData]) -> Vec<Option<[f64; 2]>> {
    runs.iter()
        .map(|r| {
            model
                .solve(&r.wheel, &r.point)
                .converged()
                .map(|p| [p.sinkage_m, p.rolling_resistance_n])
        })
        .collect()
}

fn quantile(mut v: Vec<f64>, q: f64) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    v.sort_by(f64::total_cmp);
    let pos = q * (v.len() - 1) as f64;
    let lo = pos.floor() as usize;
    let hi = pos.ceil() as usize;
    v[lo] + (v[hi] - v[lo]) * (pos - lo as f64)
}

/// The two records (sinkage, rolling resistance) of one soil state; None when the plate fit has
/// no covariance for kc, kphi and n (e.g. a parameter at its bound) or no run converges.
pub fn soil_sensitivity(
    state: SoilState,
    model: &Model,
    plate: &ProblemFit,
    runs: &[RunData],
    opts: &SensitivityOptions,
) -> Option<Vec<SensitivityRecord>> {
    let est = &plate.analysis.estimates;
    let idx: Vec<usize> = NAMES
        .iter()
        .map(|n| est.iter().position(|e| e.name == *n))
        .collect::<Option<_>>()?;
    let mean: Vec<f64> = idx.iter().map(|&i| est[i].value).collect();
    let se: Vec<f64> = idx.iter().map(|&i| est[i].std_err).collect::<Option<_>>()?;
    let cov: Vec<Vec<f64>> = idx
        .iter()
        .map(|&a| {
            idx.iter()
                .map(|&b| plate.analysis.covariance[a][b])
                .collect()
        })
        .collect();
    let l = cholesky(&cov);
    let all: Vec<&RunData> = runs.iter().filter(|r| r.state == state).collect();
    if all.is_empty() {
        return None;
    }
    let step = all.len().div_ceil(opts.max_points.max(1));
    let pts: Vec<&RunData> = all.iter().step_by(step.max(1)).copied().collect();
    let base = predict(model, &pts);
    let bounds = &plate.bounds;
    let with = |v: &[f64]| -> Option<Model> {
        let vals: Vec<f64> = v
            .iter()
            .enumerate()
            .map(|(j, x)| {
                let (lo, hi) = bounds[idx[j]].working(mean[j]);
                x.clamp(lo, hi)
            })
            .collect();
        model
            .with_parameters(&[("kc", vals[0]), ("kphi", vals[1]), ("n", vals[2])])
            .ok()
    };
    // Draws (serially from one stream, so the result does not depend on threads).
    let mut rng = Rng::new(opts.seed ^ (state as u64).wrapping_mul(0x9E37_79B9));
    let draws: Vec<Vec<f64>> = (0..opts.samples)
        .map(|_| {
            let z: Vec<f64> = (0..3).map(|_| rng.normal()).collect();
            (0..3)
                .map(|i| mean[i] + (0..3).map(|k| l[i][k] * z[k]).sum::<f64>())
                .collect()
        })
        .collect();
    let sims: Vec<Vec<Option<[f64; 2]>>> = draws
        .par_iter()
        .filter_map(|d| with(d).map(|m| predict(&m, &pts)))
        .collect();
    // One at a time: ± one standard error.
    let oat: Vec<[f64; 2]> = (0..3)
        .map(|j| {
            let mut up = mean.clone();
            let mut dn = mean.clone();
            up[j] += se[j];
            dn[j] -= se[j];
            let (pu, pd) = match (with(&up), with(&dn)) {
                (Some(a), Some(b)) => (predict(&a, &pts), predict(&b, &pts)),
                _ => return [0.0, 0.0],
            };
            let mut s = [0.0; 2];
            for ((u, d), b) in pu.iter().zip(&pd).zip(&base) {
                if let (Some(u), Some(d), Some(b)) = (u, d, b) {
                    for q in 0..2 {
                        let rel = (u[q] - d[q]) / (2.0 * b[q].abs().max(1e-12));
                        s[q] += rel * rel;
                    }
                }
            }
            s
        })
        .collect();
    let mut out = Vec::new();
    for (q, quantity) in ["sinkage", "rolling_resistance"].iter().enumerate() {
        let mut per_point = Vec::new();
        for (p, b) in base.iter().enumerate() {
            let Some(b) = b else { continue };
            let rel: Vec<f64> = sims
                .iter()
                .filter_map(|s| s[p].map(|v| (v[q] - b[q]).abs() / b[q].abs().max(1e-12)))
                .collect();
            per_point.push(quantile(rel, 0.9));
        }
        if per_point.is_empty() {
            return None;
        }
        let total: f64 = oat.iter().map(|s| s[q]).sum();
        let shares: BTreeMap<String, f64> = NAMES
            .iter()
            .zip(&oat)
            .map(|(n, s)| (n.to_string(), if total > 0.0 { s[q] / total } else { 0.0 }))
            .collect();
        let dominant = shares
            .iter()
            .max_by(|a, b| a.1.total_cmp(b.1))
            .map(|(k, _)| k.clone())
            .unwrap_or_default();
        out.push(SensitivityRecord {
            soil_state: state.as_str().to_string(),
            quantity: quantity.to_string(),
            samples: sims.len(),
            points: per_point.len(),
            rel_error_90: per_point.iter().sum::<f64>() / per_point.len() as f64,
            worst_rel_error_90: per_point.iter().copied().fold(0.0, f64::max),
            shares,
            dominant,
        });
    }
    Some(out)
}
