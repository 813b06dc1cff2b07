//! Sensitivity of predicted sinkage and rolling resistance to soil-test error: a seeded Monte
//! Carlo over the fitted covariance of (kc, kphi, n), the relative change at 90 % confidence at
//! the data's operating points, and one-at-a-time shares (each parameter moved by ± its
//! standard error alone; share = its squared change over the sum). A parameter whose error the
//! laboratory stated ([`SoilTestError`]) is drawn from that instead: normal, independent of the
//! others, sd = half-width / z of the stated level.

use crate::linalg::cholesky;
use crate::soiltests::ProblemFit;
use crate::wheel::RunData;
use rayon::prelude::*;
use soilbin_model::Quantity;
use soilbin_model::fit_record::{SensitivityRecord, SoilTestError};
use soilbin_model::rng::Rng;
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

/// The pressure–sinkage parameters of a Bekker soil's plate fit, and of a Reece soil's.
const BEKKER: [&str; 3] = ["kc", "kphi", "n"];
const REECE: [&str; 3] = ["kc_prime", "kphi_prime", "n"];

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
    stated: Option<&SoilTestError>,
) -> Option<Vec<SensitivityRecord>> {
    let est = &plate.analysis.estimates;
    let names = if model.soil().is_reece() {
        REECE
    } else {
        BEKKER
    };
    let idx: Vec<usize> = names
        .iter()
        .map(|n| est.iter().position(|e| e.name == *n))
        .collect::<Option<_>>()?;
    let mean: Vec<f64> = idx.iter().map(|&i| est[i].value).collect();
    let mut cov: Vec<Vec<f64>> = idx
        .iter()
        .map(|&a| {
            idx.iter()
                .map(|&b| plate.analysis.covariance[a][b])
                .collect()
        })
        .collect();
    // The stated errors replace their parameters' rows and columns.
    let mut said = Vec::new();
    let mut fitted = Vec::new();
    let mut se: Vec<Option<f64>> = idx.iter().map(|&i| est[i].std_err).collect();
    for j in 0..3 {
        let stated_sd = stated.and_then(|st| {
            let z = crate::stats::normal_quantile(0.5 + st.level / 2.0);
            st.half_width(state, names[j], mean[j]).map(|h| {
                (
                    h / z,
                    format!("{} ± {}", names[j], describe_half(st, state, names[j], h)),
                )
            })
        });
        match stated_sd {
            Some((sd, text)) => {
                for k in 0..3 {
                    cov[j][k] = 0.0;
                    cov[k][j] = 0.0;
                }
                cov[j][j] = sd * sd;
                se[j] = Some(sd);
                said.push(text);
            }
            None => fitted.push(names[j]),
        }
    }
    let se: Vec<f64> = se.into_iter().collect::<Option<_>>()?;
    let error_source = match (said.is_empty(), stated) {
        (false, Some(st)) => format!(
            "stated at {:.0} % confidence: {}{}",
            100.0 * st.level,
            said.join(", "),
            if fitted.is_empty() {
                String::new()
            } else {
                format!(
                    "; {} from the plate tests' covariance ({})",
                    fitted.join(", "),
                    plate.interval_method.describe()
                )
            }
        ),
        _ => format!(
            "the plate tests' covariance ({}); no error stated (soilbin fit --soil-test-error FILE)",
            plate.interval_method.describe()
        ),
    };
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
            .with_parameters(&[
                (names[0], vals[0]),
                (names[1], vals[1]),
                (names[2], vals[2]),
            ])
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
    for (q, quantity) in [Quantity::Sinkage, Quantity::RollingResistance]
        .into_iter()
        .enumerate()
    {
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
        let shares: BTreeMap<String, f64> = names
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
            soil_state: state,
            quantity,
            samples: sims.len(),
            points: per_point.len(),
            rel_error_90: per_point.iter().sum::<f64>() / per_point.len() as f64,
            worst_rel_error_90: per_point.iter().copied().fold(0.0, f64::max),
            shares,
            dominant,
            error_source: error_source.clone(),
        });
    }
    Some(out)
}

/// A stated half-width in the statement's own terms: `16 %` or an absolute value.
fn describe_half(st: &SoilTestError, state: SoilState, name: &str, h: f64) -> String {
    let e = st
        .errors
        .iter()
        .find(|e| e.parameter == name && e.soil_state.is_none_or(|s| s == state));
    match e.and_then(|e| e.relative) {
        Some(r) => format!("{} %", 100.0 * r),
        None => format!("{h}"),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::lm::LmOptions;
    use crate::soiltests::{PlateData, fit_plate};
    use soilbin_model::{Effects, OperatingPoint, Soil, SoilParams, Stress, Wheel};

    fn plates(noise: f64) -> Vec<PlateData> {
        let mut rng = Rng::new(9);
        [0.03, 0.05, 0.08]
            .iter()
            .map(|&b| {
                let z: Vec<f64> = (0..30).map(|i| 0.001 + 0.001 * i as f64).collect();
                let p = z
                    .iter()
                    .map(|z| (1400.0 / b + 820_000.0) * z * (1.0 + noise * rng.normal()))
                    .collect();
                PlateData {
                    file: String::new(),
                    state: SoilState::Natural,
                    plate_width_m: b,
                    sinkage_m: z,
                    pressure_pa: p,
                }
            })
            .collect()
    }

    #[test]
    fn monte_carlo_agrees_with_the_delta_method_and_shares_sum_to_one() {
        let plate = fit_plate(SoilState::Natural, &plates(0.05), &LmOptions::default()).unwrap();
        let soil = Soil::new(SoilParams {
            kc: plate.value("kc").unwrap(),
            kphi: plate.value("kphi").unwrap(),
            n: plate.value("n").unwrap(),
            c: 170.0,
            phi_deg: 35.0,
            k: 0.018,
        })
        .unwrap();
        let model = Model::new(soil, Stress::classical(), Effects::none()).unwrap();
        let wheel = Wheel::cylinder(0.15, 0.11).unwrap();
        let runs: Vec<RunData> = [30.0, 60.0, 90.0]
            .iter()
            .map(|&w| RunData {
                trial_id: String::new(),
                condition: String::new(),
                wheel_id: "SC".into(),
                wheel,
                state: SoilState::Natural,
                point: OperatingPoint::new(w, 0.2, 0.02).unwrap(),
                sinkage_m: None,
                drawbar_n: None,
                torque_nm: None,
            })
            .collect();
        let opts = SensitivityOptions {
            samples: 2000,
            max_points: 10,
            seed: 4,
        };
        let rec = soil_sensitivity(SoilState::Natural, &model, &plate, &runs, &opts, None).unwrap();
        let sink = &rec[0];
        assert_eq!(sink.quantity, Quantity::Sinkage);
        let total: f64 = sink.shares.values().sum();
        assert!((total - 1.0).abs() < 1e-12);
        // Delta method: σ_z² = gᵀΣg with g from central differences; the 90 % quantile of
        // |N(0, σ²)| is 1.645 σ.
        let names = ["kc", "kphi", "n"];
        let est = &plate.analysis.estimates;
        let idx: Vec<usize> = names
            .iter()
            .map(|n| est.iter().position(|e| e.name == *n).unwrap())
            .collect();
        let fitted: Vec<Vec<f64>> = idx
            .iter()
            .map(|&a| {
                idx.iter()
                    .map(|&b| plate.analysis.covariance[a][b])
                    .collect()
            })
            .collect();
        let delta = |cov: &[Vec<f64>]| -> f64 {
            let mut expect = 0.0;
            for r in &runs {
                let z0 = model
                    .solve(&r.wheel, &r.point)
                    .converged()
                    .unwrap()
                    .sinkage_m;
                let g: Vec<f64> = idx
                    .iter()
                    .enumerate()
                    .map(|(j, &i)| {
                        let h = 1e-4 * est[i].value.abs();
                        let at = |d: f64| {
                            model
                                .with_parameters(&[(names[j], est[i].value + d)])
                                .unwrap()
                                .solve(&r.wheel, &r.point)
                                .converged()
                                .unwrap()
                                .sinkage_m
                        };
                        (at(h) - at(-h)) / (2.0 * h)
                    })
                    .collect();
                let mut var = 0.0;
                for a in 0..3 {
                    for b in 0..3 {
                        var += g[a] * cov[a][b] * g[b];
                    }
                }
                expect += 1.645 * var.sqrt() / z0;
            }
            expect / runs.len() as f64
        };
        let expect = delta(&fitted);
        assert!(
            sink.error_source.starts_with("the plate tests' covariance"),
            "{}",
            sink.error_source
        );
        assert!(
            (sink.rel_error_90 / expect - 1.0).abs() < 0.1,
            "Monte Carlo {} vs delta method {expect}",
            sink.rel_error_90
        );

        // The laboratory's own error, as the thesis states it (±16 % at 90 %): kphi ± 16 %,
        // n ± 0.05; kc keeps the plate fit's variance (its covariances with the stated two
        // dropped).
        let stated = SoilTestError {
            level: 0.9,
            errors: vec![
                soilbin_model::fit_record::StatedError {
                    parameter: "kphi".into(),
                    soil_state: None,
                    relative: Some(0.16),
                    absolute: None,
                },
                soilbin_model::fit_record::StatedError {
                    parameter: "n".into(),
                    soil_state: Some(SoilState::Natural),
                    relative: None,
                    absolute: Some(0.05),
                },
            ],
        };
        assert_eq!(stated.check(), Ok(()));
        let rec = soil_sensitivity(
            SoilState::Natural,
            &model,
            &plate,
            &runs,
            &opts,
            Some(&stated),
        )
        .unwrap();
        let z = crate::stats::normal_quantile(0.95);
        let kphi_sd = 0.16 * est[idx[1]].value / z;
        let n_sd = 0.05 / z;
        let mut cov = vec![vec![0.0; 3]; 3];
        cov[0][0] = fitted[0][0];
        cov[1][1] = kphi_sd * kphi_sd;
        cov[2][2] = n_sd * n_sd;
        let expect_stated = delta(&cov);
        assert!(
            (rec[0].rel_error_90 / expect_stated - 1.0).abs() < 0.1,
            "Monte Carlo {} vs delta method {expect_stated}",
            rec[0].rel_error_90
        );
        // Far larger than the fitted covariance gives, and it says where it came from.
        assert!(rec[0].rel_error_90 > 2.0 * sink.rel_error_90);
        assert!(
            rec[0]
                .error_source
                .starts_with("stated at 90 % confidence: kphi ± 16 %, n ± 0.05; kc from"),
            "{}",
            rec[0].error_source
        );
    }

    #[test]
    fn a_stated_error_is_checked_naming_the_entry() {
        let e = |p: &str, r: Option<f64>, a: Option<f64>| soilbin_model::fit_record::StatedError {
            parameter: p.into(),
            soil_state: None,
            relative: r,
            absolute: a,
        };
        let st = |level: f64, errors| SoilTestError { level, errors };
        assert!(st(1.2, vec![]).check().unwrap_err().contains("level = 1.2"));
        let m = st(0.9, vec![e("phi", Some(0.1), None)])
            .check()
            .unwrap_err();
        assert!(m.contains("errors[0].parameter = \"phi\""), "{m}");
        let m = st(0.9, vec![e("n", Some(0.1), Some(0.05))])
            .check()
            .unwrap_err();
        assert!(m.contains("exactly one"), "{m}");
        let m = st(0.9, vec![e("n", None, Some(-0.05))])
            .check()
            .unwrap_err();
        assert!(m.contains("errors[0].absolute = -0.05"), "{m}");
        let m = st(0.9, vec![e("n", None, Some(0.05)), e("n", Some(0.1), None)])
            .check()
            .unwrap_err();
        assert!(m.contains("errors[1]") && m.contains("twice"), "{m}");
    }
}
