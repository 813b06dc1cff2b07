//! Constrained Levenberg-Marquardt: each step a Clarabel QP in the step δ,
//!
//! min ½ δᵀ(JᵀJ + λ·D²)δ + (Jᵀr)ᵀδ  s.t.  lower − x ≤ δ ≤ upper − x,  l − a·x ≤ a·δ ≤ u − a·x,
//!
//! with D² the running maximum of diag(JᵀJ) (Moré's scaling), and the gain ratio
//! ρ = (‖r‖² − ‖r(x+δ)‖²) / (‖r‖² − ‖r + Jδ‖²) deciding acceptance (ρ > 10⁻⁴) and the damping
//! (Nielsen's update). Every iterate is feasible; open bounds (kphi > 0) keep a small margin.

use crate::linalg::{Mat, gradient, gram};
use crate::qp::{Qp, QpError, QpStatus, Row};

/// A bound of one variable, with whether its ends are open.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct VarBound {
    pub lower: f64,
    pub upper: f64,
    pub lower_open: bool,
    pub upper_open: bool,
}

impl VarBound {
    pub fn closed(lower: f64, upper: f64) -> Self {
        VarBound {
            lower,
            upper,
            lower_open: false,
            upper_open: false,
        }
    }

    /// The bound a solver iterate must satisfy: open ends moved inward by a small margin.
    pub fn working(&self, typical: f64) -> (f64, f64) {
        let margin = 1e-8 * typical.abs().max(1e-3);
        let lo = if self.lower_open && self.lower.is_finite() {
            self.lower + margin
        } else {
            self.lower
        };
        let hi = if self.upper_open && self.upper.is_finite() {
            self.upper - margin
        } else {
            self.upper
        };
        (lo, hi)
    }
}

/// Settings of the iteration.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LmOptions {
    pub max_iterations: u32,
    /// Stop when an accepted step reduces ‖r‖² by less than this fraction.
    pub ftol: f64,
    /// Stop when the scaled step is below this fraction of the scaled parameters.
    pub xtol: f64,
    /// Initial damping relative to the largest diagonal entry of JᵀJ.
    pub lambda0: f64,
}

impl Default for LmOptions {
    fn default() -> Self {
        LmOptions {
            max_iterations: 60,
            ftol: 1e-9,
            xtol: 1e-8,
            lambda0: 1e-3,
        }
    }
}

/// How the iteration ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LmStatus {
    /// A stopping test was met.
    Converged,
    /// `max_iterations` steps without meeting a stopping test (the point is the best found).
    IterationLimit,
    /// A step QP did not solve (its status).
    StepFailed(QpStatus),
    /// The bounds and rows have no common point (found when projecting the start).
    Infeasible,
}

impl LmStatus {
    /// The status as the fit record writes it (a failed step's QP status is in
    /// [`LmStatus::as_str`]).
    pub fn record(&self) -> soilbin_model::fit_record::SolverStatus {
        use soilbin_model::fit_record::SolverStatus;
        match self {
            LmStatus::Converged => SolverStatus::Converged,
            LmStatus::IterationLimit => SolverStatus::IterationLimit,
            LmStatus::StepFailed(_) => SolverStatus::StepFailed,
            LmStatus::Infeasible => SolverStatus::PrimalInfeasible,
        }
    }

    pub fn as_str(&self) -> String {
        match self {
            LmStatus::Converged => "converged".into(),
            LmStatus::IterationLimit => "iteration_limit".into(),
            LmStatus::StepFailed(s) => format!("step_failed_{s}"),
            LmStatus::Infeasible => "primal_infeasible".into(),
        }
    }
}

/// The result of a constrained least-squares iteration.
#[derive(Debug, Clone, PartialEq)]
pub struct LmOutcome {
    pub x: Vec<f64>,
    pub residuals: Vec<f64>,
    /// Jacobian at `x`, row per residual.
    pub jacobian: Mat,
    pub ssr: f64,
    pub status: LmStatus,
    pub iterations: u32,
}

/// What goes wrong outside the solver's statuses.
#[derive(Debug, thiserror::Error, Clone, PartialEq)]
pub enum LmError {
    #[error("the residuals cannot be evaluated at the start point: {0}")]
    Start(String),
    #[error(transparent)]
    Qp(#[from] QpError),
}

/// Residuals and, when asked for, the Jacobian (row per residual).
pub type Eval = Result<(Vec<f64>, Option<Mat>), String>;

/// The residual function: residuals at `x`, and the Jacobian when `jacobian` is true. An `Err`
/// at a trial point rejects the step (e.g. the model's solve did not converge there).
pub trait Residuals {
    fn eval(&mut self, x: &[f64], jacobian: bool) -> Eval;
}

impl<F> Residuals for F
where
    F: FnMut(&[f64], bool) -> Eval,
{
    fn eval(&mut self, x: &[f64], jacobian: bool) -> Eval {
        self(x, jacobian)
    }
}

fn ssq(r: &[f64]) -> f64 {
    r.iter().map(|v| v * v).sum()
}

/// Project `x0` onto the feasible set (a QP: min ‖x − x0‖² in scaled variables).
fn feasible_start(
    x0: &[f64],
    lo: &[f64],
    hi: &[f64],
    rows: &[Row],
) -> Result<Option<Vec<f64>>, QpError> {
    let n = x0.len();
    let clamped: Vec<f64> = (0..n).map(|j| x0[j].clamp(lo[j], hi[j])).collect();
    let ok = rows.iter().all(|r| {
        let v: f64 = r.coefs.iter().zip(&clamped).map(|(a, x)| a * x).sum();
        v >= r.lower - 1e-12 * v.abs().max(1.0) && v <= r.upper + 1e-12 * v.abs().max(1.0)
    });
    if ok {
        return Ok(Some(clamped));
    }
    let s: Vec<f64> = clamped.iter().map(|v| v.abs().max(1e-6)).collect();
    let mut p = vec![vec![0.0; n]; n];
    for j in 0..n {
        p[j][j] = 1.0 / (s[j] * s[j]);
    }
    let q = (0..n).map(|j| -clamped[j] / (s[j] * s[j])).collect();
    let qp = Qp {
        p,
        q,
        lower: lo.to_vec(),
        upper: hi.to_vec(),
        rows: rows.to_vec(),
    };
    let sol = qp.solve()?;
    Ok(if sol.status.is_solved() {
        Some((0..n).map(|j| sol.x[j].clamp(lo[j], hi[j])).collect())
    } else {
        None
    })
}

/// Minimize ‖r(x)‖² over the bounds and rows, starting from `x0`.
pub fn minimize(
    f: &mut dyn Residuals,
    x0: &[f64],
    bounds: &[VarBound],
    rows: &[Row],
    opts: &LmOptions,
) -> Result<LmOutcome, LmError> {
    let n = x0.len();
    let (lo, hi): (Vec<f64>, Vec<f64>) = bounds.iter().zip(x0).map(|(b, &x)| b.working(x)).unzip();
    let Some(mut x) = feasible_start(x0, &lo, &hi, rows)? else {
        return Ok(LmOutcome {
            x: x0.to_vec(),
            residuals: Vec::new(),
            jacobian: Vec::new(),
            ssr: f64::NAN,
            status: LmStatus::Infeasible,
            iterations: 0,
        });
    };
    let (mut r, j) = f.eval(&x, true).map_err(LmError::Start)?;
    let mut jac = j.ok_or_else(|| LmError::Start("no Jacobian returned".into()))?;
    let mut cost = ssq(&r);
    let mut dscale = vec![0.0f64; n];
    let mut lambda = f64::NAN;
    let mut nu = 2.0;
    let mut iterations = 0;
    let mut status = LmStatus::IterationLimit;
    let mut rejected_in_row = 0;

    while iterations < opts.max_iterations {
        iterations += 1;
        let jtj = gram(&jac, n);
        let g = gradient(&jac, &r, n);
        let maxdiag = (0..n).map(|i| jtj[i][i]).fold(0.0, f64::max);
        if maxdiag == 0.0 {
            status = LmStatus::Converged;
            break;
        }
        for i in 0..n {
            dscale[i] = dscale[i].max(jtj[i][i]).max(1e-12 * maxdiag);
        }
        if lambda.is_nan() {
            lambda = opts.lambda0;
        }
        // Step QP.
        let mut p = jtj.clone();
        for i in 0..n {
            p[i][i] += lambda * dscale[i];
        }
        let step_rows: Vec<Row> = rows
            .iter()
            .map(|row| {
                let ax: f64 = row.coefs.iter().zip(&x).map(|(a, x)| a * x).sum();
                Row {
                    name: row.name.clone(),
                    coefs: row.coefs.clone(),
                    lower: (row.lower - ax).min(0.0),
                    upper: (row.upper - ax).max(0.0),
                }
            })
            .collect();
        let qp = Qp {
            p,
            q: g.clone(),
            lower: (0..n).map(|i| (lo[i] - x[i]).min(0.0)).collect(),
            upper: (0..n).map(|i| (hi[i] - x[i]).max(0.0)).collect(),
            rows: step_rows,
        };
        let sol = qp.solve()?;
        if !sol.status.is_solved() {
            status = LmStatus::StepFailed(sol.status);
            break;
        }
        let delta = sol.x;
        let jd: f64 = {
            let mut s = 0.0;
            for i in 0..n {
                for k in 0..n {
                    s += delta[i] * jtj[i][k] * delta[k];
                }
            }
            s
        };
        let gd: f64 = g.iter().zip(&delta).map(|(a, b)| a * b).sum();
        let predicted = -2.0 * gd - jd;
        let dnorm: f64 = (0..n)
            .map(|i| dscale[i] * delta[i] * delta[i])
            .sum::<f64>()
            .sqrt();
        let xnorm: f64 = (0..n).map(|i| dscale[i] * x[i] * x[i]).sum::<f64>().sqrt();
        if predicted <= opts.ftol * 1e-3 * cost || dnorm <= opts.xtol * 1e-3 * (xnorm + opts.xtol) {
            // No descent left within the constraints.
            status = LmStatus::Converged;
            break;
        }
        // Interior-point steps stop a hair inside an active bound: snap to it (unless that
        // would break a row).
        let plain: Vec<f64> = (0..n)
            .map(|i| (x[i] + delta[i]).clamp(lo[i], hi[i]))
            .collect();
        let snapped: Vec<f64> = (0..n)
            .map(|i| {
                let v = (x[i] + delta[i]).clamp(lo[i], hi[i]);
                let tol = 1e-8 * x0[i].abs().max(1e-3);
                if v - lo[i] <= tol {
                    lo[i]
                } else if hi[i] - v <= tol {
                    hi[i]
                } else {
                    v
                }
            })
            .collect();
        let holds = |v: &[f64]| {
            rows.iter().all(|r| {
                let a: f64 = r.coefs.iter().zip(v).map(|(c, x)| c * x).sum();
                a >= r.lower && a <= r.upper
            })
        };
        let xn = if holds(&snapped) || !holds(&plain) {
            snapped
        } else {
            plain
        };
        let trial = f.eval(&xn, false);
        let accepted = match trial {
            Ok((rn, _)) => {
                let cn = ssq(&rn);
                let rho = (cost - cn) / predicted;
                if cn.is_finite() && rho > 1e-4 {
                    let actual = cost - cn;
                    lambda *= (1.0f64 / 3.0).max(1.0 - (2.0 * rho - 1.0).powi(3));
                    nu = 2.0;
                    let small_f = actual <= opts.ftol * cost && predicted <= opts.ftol * cost;
                    let small_x = dnorm <= opts.xtol * (xnorm + opts.xtol);
                    match f.eval(&xn, true) {
                        Ok((r2, Some(j2))) => {
                            x = xn;
                            r = r2;
                            jac = j2;
                            cost = ssq(&r);
                        }
                        _ => {
                            // The Jacobian failed at an accepted point: stay where we were.
                            lambda *= nu;
                            nu *= 2.0;
                            rejected_in_row += 1;
                            if rejected_in_row > 30 {
                                break;
                            }
                            continue;
                        }
                    }
                    if small_f || small_x {
                        status = LmStatus::Converged;
                        break;
                    }
                    true
                } else {
                    false
                }
            }
            Err(_) => false,
        };
        if accepted {
            rejected_in_row = 0;
        } else {
            lambda *= nu;
            nu *= 2.0;
            rejected_in_row += 1;
            if rejected_in_row > 30 || !lambda.is_finite() {
                // The damping has grown so large that no step is possible: a stationary point
                // to the resolution of the residuals.
                status = LmStatus::Converged;
                break;
            }
        }
    }
    Ok(LmOutcome {
        x,
        ssr: cost,
        residuals: r,
        jacobian: jac,
        status,
        iterations,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Exponential decay y = A e^(−k t) + C.
    fn data() -> (Vec<f64>, Vec<f64>) {
        let t: Vec<f64> = (0..30).map(|i| i as f64 * 0.2).collect();
        let y = t
            .iter()
            .map(|t| 3.0 * (-0.7 * t).exp() + 0.5 + 0.001 * (13.0 * t).sin())
            .collect();
        (t, y)
    }

    fn residuals<'a>(t: &'a [f64], y: &'a [f64]) -> impl FnMut(&[f64], bool) -> Eval + 'a {
        move |x: &[f64], want: bool| {
            let r = t
                .iter()
                .zip(y)
                .map(|(t, y)| x[0] * (-x[1] * t).exp() + x[2] - y)
                .collect();
            let j = want.then(|| {
                t.iter()
                    .map(|t| {
                        let e = (-x[1] * t).exp();
                        vec![e, -x[0] * t * e, 1.0]
                    })
                    .collect()
            });
            Ok((r, j))
        }
    }

    #[test]
    fn recovers_an_unconstrained_nonlinear_fit() {
        let (t, y) = data();
        let mut f = residuals(&t, &y);
        let b = [VarBound::closed(f64::NEG_INFINITY, f64::INFINITY); 3];
        let out = minimize(&mut f, &[1.0, 0.2, 0.0], &b, &[], &LmOptions::default()).unwrap();
        assert_eq!(out.status, LmStatus::Converged);
        assert!((out.x[0] - 3.0).abs() < 1e-2, "{:?}", out.x);
        assert!((out.x[1] - 0.7).abs() < 1e-2, "{:?}", out.x);
        assert!((out.x[2] - 0.5).abs() < 1e-2, "{:?}", out.x);
        // Stationarity: the gradient vanishes at an interior optimum.
        let g = gradient(&out.jacobian, &out.residuals, 3);
        assert!(g.iter().all(|v| v.abs() < 1e-6), "{g:?}");
    }

    #[test]
    fn bound_and_row_hold_at_every_iterate_and_at_the_end() {
        let (t, y) = data();
        let mut seen = Vec::new();
        let mut inner = residuals(&t, &y);
        let mut f = |x: &[f64], want: bool| {
            seen.push(x.to_vec());
            inner(x, want)
        };
        // C ≤ 0.3 (the truth 0.5 is outside), A + C ≤ 3.2.
        let b = [
            VarBound::closed(0.0, f64::INFINITY),
            VarBound::closed(0.0, 5.0),
            VarBound::closed(f64::NEG_INFINITY, 0.3),
        ];
        let rows = [Row {
            name: "A + C <= 3.2".into(),
            coefs: vec![1.0, 0.0, 1.0],
            lower: f64::NEG_INFINITY,
            upper: 3.2,
        }];
        let out = minimize(&mut f, &[1.0, 0.2, 0.0], &b, &rows, &LmOptions::default()).unwrap();
        assert_eq!(out.status, LmStatus::Converged);
        assert!((out.x[2] - 0.3).abs() < 1e-9, "C at its bound: {:?}", out.x);
        for x in &seen {
            assert!(x[2] <= 0.3 + 1e-12 && x[0] >= 0.0 && x[0] + x[2] <= 3.2 + 1e-9);
        }
        // The projected gradient vanishes in the free coordinates (A and k, unless A + C is
        // active, in which case the gradient is along the row's normal).
        let g = gradient(&out.jacobian, &out.residuals, 3);
        assert!(g[1].abs() < 1e-6, "{g:?}");
        assert!(g[2] < 0.0, "C wants to grow: {g:?}");
    }

    #[test]
    fn contradictory_bounds_and_rows_are_infeasible() {
        let (t, y) = data();
        let mut f = residuals(&t, &y);
        let b = [
            VarBound::closed(1.0, 2.0),
            VarBound::closed(0.0, 5.0),
            VarBound::closed(1.0, 2.0),
        ];
        let rows = [Row {
            name: "A + C <= 1".into(),
            coefs: vec![1.0, 0.0, 1.0],
            lower: f64::NEG_INFINITY,
            upper: 1.0,
        }];
        let out = minimize(&mut f, &[1.5, 0.5, 1.5], &b, &rows, &LmOptions::default()).unwrap();
        assert_eq!(out.status, LmStatus::Infeasible);
    }
}
