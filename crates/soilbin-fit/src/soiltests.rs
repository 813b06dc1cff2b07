//! Soil parameters per soil state from the soil tests.
//!
//! - Plate tests: p = (kc/b + kphi)·zⁿ, fitted jointly over all plate widths b of a state, in
//!   **log space** (r = ln p̂ − ln p). Why: the plate rig's error is proportional to the
//!   pressure (the load cell's error is a fraction of its reading, and the simulator's noise is
//!   multiplicative), so ln p has a constant variance; a linear-space fit would let the deepest
//!   points of the widest plate decide n alone. Points with z ≤ 0 or p ≤ 0 have no logarithm:
//!   they are left out and counted.
//! - Shear tests: τ = (c + σ tan φ)(1 − e^(−j/K)) over all normal stresses σ of a state,
//!   **weighted**: each test's residuals are divided by that test's shear strength (the mean of
//!   its largest quarter of readings), because the rig's error scales with the stress range of
//!   the test, not with each reading (τ starts at 0).
//!
//! Bounds: kc ≥ 0, kphi > 0, 0.3 ≤ n ≤ 2.5, c ≥ 0, 0° ≤ φ ≤ 60°, 0 < K ≤ 1 m (the model's
//! bounds narrowed as in [`crate::wheel::bounds_of`]).

use crate::error::FitError;
use crate::lm::{self, LmOptions, VarBound};
use crate::stats::{self, Analysis};
use crate::wheel::bounds_of;
use soilbin_model::{Soil, SoilState};

/// One plate test: a plate of one width pushed into one soil state.
#[derive(Debug, Clone, PartialEq)]
pub struct PlateData {
    pub file: String,
    pub state: SoilState,
    pub plate_width_m: f64,
    pub sinkage_m: Vec<f64>,
    pub pressure_pa: Vec<f64>,
}

/// One shear test at one normal stress.
#[derive(Debug, Clone, PartialEq)]
pub struct ShearData {
    pub file: String,
    pub state: SoilState,
    pub normal_stress_pa: f64,
    pub shear_disp_m: Vec<f64>,
    pub shear_stress_pa: Vec<f64>,
}

/// A fitted least-squares problem: its parameters' statistics and what was left out.
#[derive(Debug, Clone, PartialEq)]
pub struct ProblemFit {
    /// e.g. "plate.natural", "shear.loose".
    pub problem: String,
    pub analysis: Analysis,
    pub bounds: Vec<VarBound>,
    /// Points left out (not positive for a log-space fit).
    pub left_out: usize,
    /// Linear constraints active at the solution (by name).
    pub active_constraints: Vec<String>,
}

impl ProblemFit {
    /// The fitted value of `name`.
    pub fn value(&self, name: &str) -> Option<f64> {
        self.analysis
            .estimates
            .iter()
            .find(|e| e.name == name)
            .map(|e| e.value)
    }
}

fn distinct(values: impl Iterator<Item = f64>) -> Vec<f64> {
    let mut v: Vec<f64> = Vec::new();
    for x in values {
        if !v.iter().any(|y| (x - y).abs() <= 1e-9 * y.abs().max(1e-12)) {
            v.push(x);
        }
    }
    v.sort_by(f64::total_cmp);
    v
}

/// Least squares line y = a + b·x (closed form; for start values only).
fn line(x: &[f64], y: &[f64]) -> (f64, f64) {
    let n = x.len() as f64;
    let xm = x.iter().sum::<f64>() / n;
    let ym = y.iter().sum::<f64>() / n;
    let sxx: f64 = x.iter().map(|v| (v - xm) * (v - xm)).sum();
    let sxy: f64 = x.iter().zip(y).map(|(a, b)| (a - xm) * (b - ym)).sum();
    let b = if sxx > 0.0 { sxy / sxx } else { 0.0 };
    (ym - b * xm, b)
}

/// kc, kphi, n of one soil state from its plate tests (log space, see the module doc).
pub fn fit_plate(
    state: SoilState,
    tests: &[PlateData],
    opts: &LmOptions,
) -> Result<ProblemFit, FitError> {
    let tests: Vec<&PlateData> = tests.iter().filter(|t| t.state == state).collect();
    if tests.is_empty() {
        return Err(FitError::NoPlateData { state });
    }
    for t in &tests {
        if !(t.plate_width_m > 0.0 && t.plate_width_m.is_finite()) {
            return Err(FitError::SoilTest {
                state,
                what: format!(
                    "plate test {}: plate_width_m = {} is not positive",
                    t.file, t.plate_width_m
                ),
            });
        }
    }
    let widths = distinct(tests.iter().map(|t| t.plate_width_m));
    if widths.len() < 2 {
        return Err(FitError::OnePlateWidth {
            state,
            width_m: widths[0],
        });
    }
    // (1/b, ln z, ln p) of every usable point.
    let mut pts: Vec<(f64, f64, f64)> = Vec::new();
    let mut left_out = 0;
    for t in &tests {
        for (&z, &p) in t.sinkage_m.iter().zip(&t.pressure_pa) {
            if z > 0.0 && p > 0.0 && z.is_finite() && p.is_finite() {
                pts.push((1.0 / t.plate_width_m, z.ln(), p.ln()));
            } else {
                left_out += 1;
            }
        }
    }
    // Start: per width a log-log line; n the mean slope; k_b = kc/b + kphi a line in 1/b.
    let mut slopes = Vec::new();
    let mut kb = Vec::new();
    for &b in &widths {
        let (lz, lp): (Vec<f64>, Vec<f64>) = pts
            .iter()
            .filter(|p| (p.0 - 1.0 / b).abs() <= 1e-9 / b)
            .map(|p| (p.1, p.2))
            .unzip();
        if lz.len() < 2 {
            return Err(FitError::SoilTest {
                state,
                what: format!("plate width {b} m has fewer than two usable points"),
            });
        }
        slopes.push(line(&lz, &lp).1);
    }
    let n0 = (slopes.iter().sum::<f64>() / slopes.len() as f64).clamp(0.35, 2.45);
    for &b in &widths {
        let v: Vec<f64> = pts
            .iter()
            .filter(|p| (p.0 - 1.0 / b).abs() <= 1e-9 / b)
            .map(|p| p.2 - n0 * p.1)
            .collect();
        kb.push((v.iter().sum::<f64>() / v.len() as f64).exp());
    }
    let inv_b: Vec<f64> = widths.iter().map(|b| 1.0 / b).collect();
    let (mut kphi0, mut kc0) = line(&inv_b, &kb);
    if kc0 < 0.0 || kphi0 <= 0.0 {
        kc0 = kc0.max(0.0);
        kphi0 = kb.iter().sum::<f64>() / kb.len() as f64;
    }
    let names = ["kc", "kphi", "n"];
    let bounds: Vec<VarBound> = [Soil::KC, Soil::KPHI, Soil::N]
        .iter()
        .zip(names)
        .map(|(b, n)| bounds_of(n, *b))
        .collect();
    let mut f = |x: &[f64], want: bool| -> lm::Eval {
        let (kc, kphi, n) = (x[0], x[1], x[2]);
        let mut r = Vec::with_capacity(pts.len());
        let mut j = want.then(|| Vec::with_capacity(pts.len()));
        for &(ib, lz, lp) in &pts {
            let k = kc * ib + kphi;
            if k <= 0.0 {
                return Err(format!("kc/b + kphi = {k} is not positive"));
            }
            r.push(k.ln() + n * lz - lp);
            if let Some(j) = j.as_mut() {
                j.push(vec![ib / k, 1.0 / k, lz]);
            }
        }
        Ok((r, j))
    };
    let out = lm::minimize(&mut f, &[kc0, kphi0, n0], &bounds, &[], opts)?;
    let sst = stats::grouped_sst(
        &pts.iter().map(|p| p.2).collect::<Vec<_>>(),
        &vec![0; pts.len()],
    );
    finish(
        format!("plate.{state}"),
        &names,
        &out,
        bounds,
        sst,
        left_out,
    )
}

/// The statistics of a solved soil-test problem, after its status is checked: the one ending of
/// the plate and the shear fits.
fn finish(
    problem: String,
    names: &[&str],
    out: &lm::LmOutcome,
    bounds: Vec<VarBound>,
    sst: f64,
    left_out: usize,
) -> Result<ProblemFit, FitError> {
    let names: Vec<String> = names.iter().map(|s| s.to_string()).collect();
    let analysis = stats::analyze(
        &names,
        &out.x,
        &bounds,
        &out.jacobian,
        &out.residuals,
        sst,
        out.status.record(),
        out.iterations,
    );
    check_status(&problem, &out.status)?;
    Ok(ProblemFit {
        problem,
        analysis,
        bounds,
        left_out,
        active_constraints: Vec::new(),
    })
}

fn check_status(problem: &str, s: &lm::LmStatus) -> Result<(), FitError> {
    match s {
        lm::LmStatus::Converged | lm::LmStatus::IterationLimit => Ok(()),
        other => Err(FitError::Solver {
            problem: problem.into(),
            status: other.as_str(),
        }),
    }
}

/// c, φ, K of one soil state from its shear tests (weighted, see the module doc).
pub fn fit_shear(
    state: SoilState,
    tests: &[ShearData],
    opts: &LmOptions,
) -> Result<ProblemFit, FitError> {
    let tests: Vec<&ShearData> = tests.iter().filter(|t| t.state == state).collect();
    if tests.is_empty() {
        return Err(FitError::NoShearData { state });
    }
    let sigmas = distinct(tests.iter().map(|t| t.normal_stress_pa));
    if sigmas.len() < 2 {
        return Err(FitError::OneNormalStress {
            state,
            normal_stress_pa: sigmas[0],
        });
    }
    // (σ, j, τ, weight) and each test's strength.
    let mut pts: Vec<(f64, f64, f64, f64)> = Vec::new();
    let mut strengths: Vec<(f64, f64)> = Vec::new();
    let mut k_guesses = Vec::new();
    let mut left_out = 0;
    for t in &tests {
        let mut tau: Vec<f64> = t
            .shear_stress_pa
            .iter()
            .copied()
            .filter(|v| v.is_finite())
            .collect();
        tau.sort_by(|a, b| b.total_cmp(a));
        let top = (tau.len() / 4).max(1);
        let strength = tau.iter().take(top).sum::<f64>() / top as f64;
        if strength.is_nan() || strength <= 0.0 {
            return Err(FitError::SoilTest {
                state,
                what: format!(
                    "shear test {} at {} Pa has no positive shear stress",
                    t.file, t.normal_stress_pa
                ),
            });
        }
        strengths.push((t.normal_stress_pa, strength));
        for (&j, &tau) in t.shear_disp_m.iter().zip(&t.shear_stress_pa) {
            if j.is_finite() && tau.is_finite() && j >= 0.0 {
                pts.push((t.normal_stress_pa, j, tau, 1.0 / strength));
            } else {
                left_out += 1;
            }
        }
        // K: the displacement where τ first reaches 1 − 1/e of the strength.
        if let Some(j) = t
            .shear_disp_m
            .iter()
            .zip(&t.shear_stress_pa)
            .find(|(_, tau)| **tau >= (1.0 - (-1.0f64).exp()) * strength)
            .map(|(j, _)| *j)
            && j > 0.0
        {
            k_guesses.push(j);
        }
    }
    let (s, tmax): (Vec<f64>, Vec<f64>) = strengths.iter().copied().unzip();
    let (c0, tan0) = line(&s, &tmax);
    let c0 = c0.max(0.0);
    let phi0 = tan0.atan().to_degrees().clamp(1.0, 59.0);
    k_guesses.sort_by(f64::total_cmp);
    let k0 = k_guesses
        .get(k_guesses.len() / 2)
        .copied()
        .unwrap_or(0.01)
        .clamp(1e-4, 0.5);
    let names = ["c", "phi_deg", "K"];
    let bounds: Vec<VarBound> = [Soil::C, Soil::PHI_DEG, Soil::K]
        .iter()
        .zip(names)
        .map(|(b, n)| bounds_of(n, *b))
        .collect();
    let mut f = |x: &[f64], want: bool| -> lm::Eval {
        let (c, phi, k) = (x[0], x[1].to_radians(), x[2]);
        if k <= 0.0 {
            return Err(format!("K = {k} is not positive"));
        }
        let tan = phi.tan();
        let sec2 = 1.0 + tan * tan;
        let mut r = Vec::with_capacity(pts.len());
        let mut jac = want.then(|| Vec::with_capacity(pts.len()));
        for &(sigma, j, tau, w) in &pts {
            let e = (-j / k).exp();
            let strength = c + sigma * tan;
            r.push(w * (strength * (1.0 - e) - tau));
            if let Some(jac) = jac.as_mut() {
                jac.push(vec![
                    w * (1.0 - e),
                    w * sigma * sec2 * std::f64::consts::PI / 180.0 * (1.0 - e),
                    w * strength * (-e * j / (k * k)),
                ]);
            }
        }
        Ok((r, jac))
    };
    let out = lm::minimize(&mut f, &[c0, phi0, k0], &bounds, &[], opts)?;
    let wy: Vec<f64> = pts.iter().map(|p| p.2 * p.3).collect();
    let sst = stats::grouped_sst(&wy, &vec![0; wy.len()]);
    finish(
        format!("shear.{state}"),
        &names,
        &out,
        bounds,
        sst,
        left_out,
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Gaussian draws from a fixed-seed generator (test only).
    fn normals(seed: u64, n: usize) -> Vec<f64> {
        let mut rng = soilbin_model::rng::Rng::new(seed);
        (0..n).map(|_| rng.normal()).collect()
    }

    fn plates(seed: u64, widths: &[f64], noise: f64) -> Vec<PlateData> {
        let (kc, kphi, n) = (1400.0, 820_000.0, 1.0);
        let e = normals(seed, widths.len() * 40);
        widths
            .iter()
            .enumerate()
            .map(|(w, &b)| {
                let z: Vec<f64> = (0..40).map(|i| 0.0005 + 0.0295 * i as f64 / 39.0).collect();
                let p = z
                    .iter()
                    .enumerate()
                    .map(|(i, z)| (kc / b + kphi) * z.powf(n) * (1.0 + noise * e[w * 40 + i]))
                    .collect();
                PlateData {
                    file: format!("plate/natural-b{b}.csv"),
                    state: SoilState::Natural,
                    plate_width_m: b,
                    sinkage_m: z,
                    pressure_pa: p,
                }
            })
            .collect()
    }

    #[test]
    fn plate_fit_recovers_exact_data() {
        let fit = fit_plate(
            SoilState::Natural,
            &plates(1, &[0.03, 0.05], 0.0),
            &LmOptions::default(),
        )
        .unwrap();
        assert!((fit.value("n").unwrap() - 1.0).abs() < 1e-8);
        assert!((fit.value("kphi").unwrap() / 820_000.0 - 1.0).abs() < 1e-6);
        assert!((fit.value("kc").unwrap() / 1400.0 - 1.0).abs() < 1e-4);
    }

    #[test]
    fn plate_intervals_cover_the_truth_over_seeds() {
        // 2 % multiplicative noise: count how often the 95 % interval of n covers 1.0.
        let mut covered = 0;
        let seeds = 40;
        for seed in 0..seeds {
            let fit = fit_plate(
                SoilState::Natural,
                &plates(seed, &[0.03, 0.05], 0.02),
                &LmOptions::default(),
            )
            .unwrap();
            let e = &fit.analysis.estimates[2];
            assert!((e.value - 1.0).abs() < 0.03, "seed {seed}: n = {}", e.value);
            let (lo, hi) = e.ci95.unwrap();
            if lo <= 1.0 && 1.0 <= hi {
                covered += 1;
            }
        }
        // Binomial(40, 0.95): fewer than 33 has probability < 0.1 %.
        assert!(covered >= 33, "coverage {covered}/{seeds}");
    }

    #[test]
    fn one_plate_width_is_refused_naming_the_state() {
        let e = fit_plate(
            SoilState::Natural,
            &plates(1, &[0.03, 0.03], 0.01),
            &LmOptions::default(),
        )
        .unwrap_err();
        assert_eq!(
            e.to_string(),
            "soil state 'natural': the plate tests have one plate width only (0.03 m); kc and kphi need plates of at least two widths"
        );
    }

    #[test]
    fn non_positive_plate_points_are_left_out_and_counted() {
        let mut p = plates(2, &[0.03, 0.05], 0.0);
        p[0].pressure_pa[3] = -5.0;
        p[1].sinkage_m[0] = 0.0;
        let fit = fit_plate(SoilState::Natural, &p, &LmOptions::default()).unwrap();
        assert_eq!(fit.left_out, 2);
        assert!((fit.value("n").unwrap() - 1.0).abs() < 1e-8);
    }

    fn shears(seed: u64, sigmas: &[f64], noise: f64) -> Vec<ShearData> {
        let (c, phi, k) = (170.0f64, 35.0f64.to_radians(), 0.018);
        let e = normals(seed, sigmas.len() * 60);
        sigmas
            .iter()
            .enumerate()
            .map(|(w, &s)| {
                let strength = c + s * phi.tan();
                let j: Vec<f64> = (0..60).map(|i| 0.04 * i as f64 / 59.0).collect();
                let tau = j
                    .iter()
                    .enumerate()
                    .map(|(i, j)| {
                        strength * (1.0 - (-j / k).exp()) + noise * strength * e[w * 60 + i]
                    })
                    .collect();
                ShearData {
                    file: format!("shear/natural-s{s}.csv"),
                    state: SoilState::Natural,
                    normal_stress_pa: s,
                    shear_disp_m: j,
                    shear_stress_pa: tau,
                }
            })
            .collect()
    }

    #[test]
    fn shear_fit_recovers_phi_within_a_degree_and_covers() {
        let mut covered = 0;
        for seed in 0..30 {
            let fit = fit_shear(
                SoilState::Natural,
                &shears(seed, &[1000.0, 2000.0, 4000.0, 8000.0], 0.013),
                &LmOptions::default(),
            )
            .unwrap();
            let phi = &fit.analysis.estimates[1];
            assert!((phi.value - 35.0).abs() < 1.0, "seed {seed}: {}", phi.value);
            let k = fit.value("K").unwrap();
            assert!((k / 0.018 - 1.0).abs() < 0.1, "K = {k}");
            let (lo, hi) = phi.ci95.unwrap();
            if lo <= 35.0 && 35.0 <= hi {
                covered += 1;
            }
        }
        assert!(covered >= 24, "coverage {covered}/30");
    }

    #[test]
    fn one_normal_stress_is_refused() {
        let e = fit_shear(
            SoilState::Loose,
            &shears(1, &[2000.0], 0.01)
                .into_iter()
                .map(|mut s| {
                    s.state = SoilState::Loose;
                    s
                })
                .collect::<Vec<_>>(),
            &LmOptions::default(),
        )
        .unwrap_err();
        assert!(
            e.to_string().contains("'loose'") && e.to_string().contains("2000 Pa"),
            "{e}"
        );
    }
}
