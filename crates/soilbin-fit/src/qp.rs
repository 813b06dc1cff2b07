//! The one Clarabel layer: convex QPs with bounds and linear rows, and bounded / linearly
//! constrained least squares min ‖M x − y‖² in normal-equation form.
//!
//! What this layer takes care of (see ECOSYSTEM-NOTES.md):
//! - P goes to Clarabel as its upper triangle;
//! - the variables are scaled so that every diagonal entry of P is 1 (x = D u), bounds and rows
//!   scaled with them, so badly scaled columns do not hurt the interior-point method;
//! - absent bounds (±∞) are left out, never replaced by a large number;
//! - the solver's status is returned as a [`QpStatus`] the caller matches on: an infeasible
//!   problem is an answer, not an error.

use crate::linalg::{Mat, gram};
use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettings, DefaultSolver, IPSolver, SolverStatus, SupportedConeT::NonnegativeConeT,
    SupportedConeT::ZeroConeT,
};
use thiserror::Error;

/// The outcome of a QP as the caller must look at it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum QpStatus {
    /// Solved to the requested accuracy.
    Solved,
    /// Solved to reduced accuracy.
    AlmostSolved,
    /// The constraints contradict each other (or almost so).
    PrimalInfeasible,
    /// The objective is unbounded below over the feasible set.
    DualInfeasible,
    /// Iteration or time limit.
    MaxIterations,
    /// Numerical trouble or no progress.
    NumericalError,
}

impl QpStatus {
    /// Whether `x` is a usable solution.
    pub fn is_solved(self) -> bool {
        matches!(self, QpStatus::Solved | QpStatus::AlmostSolved)
    }

    /// The status as the fit record writes it.
    pub fn record(self) -> soilbin_model::fit_record::SolverStatus {
        use soilbin_model::fit_record::SolverStatus;
        match self {
            QpStatus::Solved => SolverStatus::Solved,
            QpStatus::AlmostSolved => SolverStatus::AlmostSolved,
            QpStatus::PrimalInfeasible => SolverStatus::PrimalInfeasible,
            QpStatus::DualInfeasible => SolverStatus::DualInfeasible,
            QpStatus::MaxIterations => SolverStatus::MaxIterations,
            QpStatus::NumericalError => SolverStatus::NumericalError,
        }
    }

    /// Name as written in messages.
    pub fn as_str(self) -> &'static str {
        match self {
            QpStatus::Solved => "solved",
            QpStatus::AlmostSolved => "almost_solved",
            QpStatus::PrimalInfeasible => "primal_infeasible",
            QpStatus::DualInfeasible => "dual_infeasible",
            QpStatus::MaxIterations => "max_iterations",
            QpStatus::NumericalError => "numerical_error",
        }
    }

    fn from_clarabel(s: SolverStatus) -> Self {
        match s {
            SolverStatus::Solved => QpStatus::Solved,
            SolverStatus::AlmostSolved => QpStatus::AlmostSolved,
            SolverStatus::PrimalInfeasible | SolverStatus::AlmostPrimalInfeasible => {
                QpStatus::PrimalInfeasible
            }
            SolverStatus::DualInfeasible | SolverStatus::AlmostDualInfeasible => {
                QpStatus::DualInfeasible
            }
            SolverStatus::MaxIterations | SolverStatus::MaxTime => QpStatus::MaxIterations,
            _ => QpStatus::NumericalError,
        }
    }
}

impl std::fmt::Display for QpStatus {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

/// One linear row `lower ≤ Σ coefs[j]·x[j] ≤ upper` (±∞ where absent; lower = upper is an
/// equality).
#[derive(Debug, Clone, PartialEq)]
pub struct Row {
    /// Name used in messages (e.g. "a0 + a1 <= 1").
    pub name: String,
    /// One coefficient per variable.
    pub coefs: Vec<f64>,
    pub lower: f64,
    pub upper: f64,
}

/// Whether `r` is active at `x` at its (lower, upper) side: its value within 1e-7 of the larger
/// of |value| and the coefficients' scale of that finite bound.
pub fn row_activity(r: &Row, x: &[f64]) -> (bool, bool) {
    let v: f64 = r.coefs.iter().zip(x).map(|(a, b)| a * b).sum();
    let scale: f64 = r
        .coefs
        .iter()
        .zip(x)
        .map(|(a, b)| (a * b).abs())
        .sum::<f64>()
        .max(r.coefs.iter().map(|a| a.abs()).sum::<f64>())
        .max(1e-12);
    let tol = 1e-7 * scale.max(v.abs());
    (
        r.lower.is_finite() && (v - r.lower).abs() <= tol,
        r.upper.is_finite() && (v - r.upper).abs() <= tol,
    )
}

/// The rows of `rows` active at `x`: the row's value within a small tolerance of a finite
/// bound (1e-7 of the larger of |value| and the coefficients' scale). A row whose name repeats
/// is listed once (a grid of rows for one rule, such as a monotone slip factor, shares a name's
/// prefix before " at ").
pub fn active_rows(rows: &[Row], x: &[f64]) -> Vec<String> {
    let mut out: Vec<String> = Vec::new();
    for r in rows {
        let (at_lower, at_upper) = row_activity(r, x);
        if at_lower || at_upper {
            let name = r.name.split(" at ").next().unwrap_or(&r.name).to_string();
            if !out.contains(&name) {
                out.push(name);
            }
        }
    }
    out
}

/// min ½ xᵀ P x + qᵀ x subject to lower ≤ x ≤ upper and the rows.
#[derive(Debug, Clone, PartialEq)]
pub struct Qp {
    /// Full symmetric P (n × n, positive semi-definite).
    pub p: Mat,
    pub q: Vec<f64>,
    /// Per-variable bounds, ±∞ where absent.
    pub lower: Vec<f64>,
    pub upper: Vec<f64>,
    pub rows: Vec<Row>,
}

/// A solved (or not) QP.
#[derive(Debug, Clone, PartialEq)]
pub struct QpSolution {
    pub status: QpStatus,
    /// The solution in the caller's variables (meaningful when `status.is_solved()`).
    pub x: Vec<f64>,
    pub iterations: u32,
}

/// A malformed problem (a programming error or non-finite data), not an infeasible one.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum QpError {
    #[error("QP dimensions do not agree: {0}")]
    Dimensions(String),
    #[error("QP data is not finite: {0}")]
    NotFinite(String),
    #[error("bound of variable {index} is empty: lower {lower} > upper {upper}")]
    EmptyBound {
        index: usize,
        lower: f64,
        upper: f64,
    },
    #[error("Clarabel refused the problem: {0}")]
    Setup(String),
}

impl Qp {
    /// A QP without constraints over `n` variables.
    pub fn new(p: Mat, q: Vec<f64>) -> Self {
        let n = q.len();
        Qp {
            p,
            q,
            lower: vec![f64::NEG_INFINITY; n],
            upper: vec![f64::INFINITY; n],
            rows: Vec::new(),
        }
    }

    /// The normal-equation form of min ‖W(M x − y)‖² (W diagonal, `weights` = W², none = 1).
    pub fn least_squares(m: &[Vec<f64>], y: &[f64], weights: Option<&[f64]>) -> Self {
        let n = m.first().map_or(0, Vec::len);
        let (p, q) = match weights {
            None => {
                let p = gram(m, n);
                let mut q = vec![0.0; n];
                for (row, &yi) in m.iter().zip(y) {
                    for j in 0..n {
                        q[j] -= row[j] * yi;
                    }
                }
                (p, q)
            }
            Some(w) => {
                let mut p = vec![vec![0.0; n]; n];
                let mut q = vec![0.0; n];
                for ((row, &yi), &wi) in m.iter().zip(y).zip(w) {
                    for a in 0..n {
                        q[a] -= wi * row[a] * yi;
                        for b in a..n {
                            p[a][b] += wi * row[a] * row[b];
                        }
                    }
                }
                for a in 0..n {
                    for b in 0..a {
                        p[a][b] = p[b][a];
                    }
                }
                (p, q)
            }
        };
        Qp::new(p, q)
    }

    pub fn n(&self) -> usize {
        self.q.len()
    }

    fn check(&self) -> Result<(), QpError> {
        let n = self.n();
        if self.p.len() != n || self.p.iter().any(|r| r.len() != n) {
            return Err(QpError::Dimensions(format!("P is not {n} × {n}")));
        }
        if self.lower.len() != n || self.upper.len() != n {
            return Err(QpError::Dimensions(format!("bounds are not of length {n}")));
        }
        for r in &self.rows {
            if r.coefs.len() != n {
                return Err(QpError::Dimensions(format!(
                    "row '{}' has {} coefficients, not {n}",
                    r.name,
                    r.coefs.len()
                )));
            }
            if r.coefs.iter().any(|c| !c.is_finite()) || r.lower.is_nan() || r.upper.is_nan() {
                return Err(QpError::NotFinite(format!("row '{}'", r.name)));
            }
        }
        if self
            .p
            .iter()
            .flatten()
            .chain(&self.q)
            .any(|v| !v.is_finite())
        {
            return Err(QpError::NotFinite("objective".into()));
        }
        for j in 0..n {
            let (lo, hi) = (self.lower[j], self.upper[j]);
            if lo.is_nan() || hi.is_nan() || lo == f64::INFINITY || hi == f64::NEG_INFINITY {
                return Err(QpError::NotFinite(format!("bound of variable {j}")));
            }
            if lo > hi {
                return Err(QpError::EmptyBound {
                    index: j,
                    lower: lo,
                    upper: hi,
                });
            }
        }
        Ok(())
    }

    /// Solve with Clarabel. Infeasibility is reported in the status.
    pub fn solve(&self) -> Result<QpSolution, QpError> {
        self.check()?;
        let n = self.n();
        // Scale: x = D u with D_j = 1/√P_jj so that the scaled P has a unit diagonal.
        let d: Vec<f64> = (0..n)
            .map(|j| {
                let pj = self.p[j][j];
                if pj > 0.0 { 1.0 / pj.sqrt() } else { 1.0 }
            })
            .collect();
        // Overall objective scale so that q does not dominate either.
        let qmax = self
            .q
            .iter()
            .zip(&d)
            .map(|(q, d)| (q * d).abs())
            .fold(1.0f64, f64::max);
        let obj = 1.0 / qmax.max(1.0);

        let mut pi = Vec::new();
        let mut pj = Vec::new();
        let mut pv = Vec::new();
        for a in 0..n {
            for b in a..n {
                let v = self.p[a][b] * d[a] * d[b] * obj;
                if v != 0.0 {
                    pi.push(a);
                    pj.push(b);
                    pv.push(v);
                }
            }
        }
        let p = CscMatrix::new_from_triplets(n, n, pi, pj, pv);
        let q: Vec<f64> = self.q.iter().zip(&d).map(|(q, d)| q * d * obj).collect();

        // Constraint rows: equalities first (zero cone), then inequalities a·u ≤ b.
        let mut eq: Vec<(Vec<(usize, f64)>, f64)> = Vec::new();
        let mut ineq: Vec<(Vec<(usize, f64)>, f64)> = Vec::new();
        for r in &self.rows {
            let terms: Vec<(usize, f64)> = r
                .coefs
                .iter()
                .enumerate()
                .filter(|(_, c)| **c != 0.0)
                .map(|(j, c)| (j, c * d[j]))
                .collect();
            // Row scale: unit largest coefficient.
            let s = terms.iter().map(|t| t.1.abs()).fold(0.0, f64::max);
            if s == 0.0 {
                // 0 must lie in [lower, upper]; otherwise the row alone is contradictory.
                if r.lower > 0.0 || r.upper < 0.0 {
                    return Ok(QpSolution {
                        status: QpStatus::PrimalInfeasible,
                        x: vec![f64::NAN; n],
                        iterations: 0,
                    });
                }
                continue;
            }
            let scaled: Vec<(usize, f64)> = terms.iter().map(|&(j, c)| (j, c / s)).collect();
            if r.lower == r.upper {
                eq.push((scaled, r.upper / s));
                continue;
            }
            if r.upper.is_finite() {
                ineq.push((scaled.clone(), r.upper / s));
            }
            if r.lower.is_finite() {
                ineq.push((scaled.iter().map(|&(j, c)| (j, -c)).collect(), -r.lower / s));
            }
        }
        for j in 0..n {
            if self.lower[j] == self.upper[j] {
                eq.push((vec![(j, 1.0)], self.upper[j] / d[j]));
                continue;
            }
            if self.upper[j].is_finite() {
                ineq.push((vec![(j, 1.0)], self.upper[j] / d[j]));
            }
            if self.lower[j].is_finite() {
                ineq.push((vec![(j, -1.0)], -self.lower[j] / d[j]));
            }
        }
        let m = eq.len() + ineq.len();
        let mut ai = Vec::new();
        let mut aj = Vec::new();
        let mut av = Vec::new();
        let mut b = Vec::with_capacity(m);
        for (i, (terms, rhs)) in eq.iter().chain(&ineq).enumerate() {
            for &(j, c) in terms {
                ai.push(i);
                aj.push(j);
                av.push(c);
            }
            b.push(*rhs);
        }
        let a = CscMatrix::new_from_triplets(m, n, ai, aj, av);
        let mut cones = Vec::new();
        if !eq.is_empty() {
            cones.push(ZeroConeT(eq.len()));
        }
        if !ineq.is_empty() {
            cones.push(NonnegativeConeT(ineq.len()));
        }
        let settings = DefaultSettings::<f64> {
            verbose: false,
            max_iter: 200,
            ..DefaultSettings::default()
        };
        let mut solver = DefaultSolver::new(&p, &q, &a, &b, &cones, settings)
            .map_err(|e| QpError::Setup(e.to_string()))?;
        solver.solve();
        let sol = &solver.solution;
        let status = QpStatus::from_clarabel(sol.status);
        let x = sol.x.iter().zip(&d).map(|(u, d)| u * d).collect();
        Ok(QpSolution {
            status,
            x,
            iterations: sol.iterations,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn design() -> (Vec<Vec<f64>>, Vec<f64>) {
        // y = 2 + 3 t − 0.5 t² exactly, t in [0, 4], plus a deterministic wiggle.
        let mut m = Vec::new();
        let mut y = Vec::new();
        for i in 0..40 {
            let t = i as f64 / 10.0;
            m.push(vec![1.0, t, t * t]);
            y.push(2.0 + 3.0 * t - 0.5 * t * t + 0.01 * (7.0 * t).sin());
        }
        (m, y)
    }

    /// Closed-form unconstrained least squares by solving the normal equations (Gaussian
    /// elimination), independent of Clarabel.
    fn normal_solution(m: &[Vec<f64>], y: &[f64]) -> Vec<f64> {
        let n = m[0].len();
        let mut a = gram(m, n);
        let mut b = vec![0.0; n];
        for (row, yi) in m.iter().zip(y) {
            for j in 0..n {
                b[j] += row[j] * yi;
            }
        }
        for k in 0..n {
            for i in k + 1..n {
                let f = a[i][k] / a[k][k];
                for j in k..n {
                    a[i][j] -= f * a[k][j];
                }
                b[i] -= f * b[k];
            }
        }
        let mut x = vec![0.0; n];
        for k in (0..n).rev() {
            let s: f64 = (k + 1..n).map(|j| a[k][j] * x[j]).sum();
            x[k] = (b[k] - s) / a[k][k];
        }
        x
    }

    #[test]
    fn unconstrained_matches_the_normal_equations() {
        let (m, y) = design();
        let sol = Qp::least_squares(&m, &y, None).solve().unwrap();
        assert_eq!(sol.status, QpStatus::Solved);
        let x = normal_solution(&m, &y);
        for (a, b) in sol.x.iter().zip(&x) {
            assert!(
                (a - b).abs() < 1e-6 * (1.0 + b.abs()),
                "{:?} vs {:?}",
                sol.x,
                x
            );
        }
    }

    #[test]
    fn badly_scaled_columns_still_match() {
        // Columns of size 1e-4 and 1e5: the scaling makes this an ordinary problem.
        let (m, y) = design();
        let m2: Vec<Vec<f64>> = m
            .iter()
            .map(|r| vec![r[0] * 1e-4, r[1] * 1e5, r[2]])
            .collect();
        let sol = Qp::least_squares(&m2, &y, None).solve().unwrap();
        assert!(sol.status.is_solved());
        let x = normal_solution(&m, &y);
        assert!((sol.x[0] * 1e-4 - x[0]).abs() < 1e-6 * (1.0 + x[0].abs()));
        assert!((sol.x[1] * 1e5 - x[1]).abs() < 1e-6 * (1.0 + x[1].abs()));
    }

    #[test]
    fn active_bound_gives_the_analytic_answer() {
        // min (x − 3)² + (y + 1)², x ≤ 1, y ≥ 0 → (1, 0): both bounds active.
        let m = vec![vec![1.0, 0.0], vec![0.0, 1.0]];
        let y = vec![3.0, -1.0];
        let mut qp = Qp::least_squares(&m, &y, None);
        qp.upper[0] = 1.0;
        qp.lower[1] = 0.0;
        let sol = qp.solve().unwrap();
        assert_eq!(sol.status, QpStatus::Solved);
        assert!((sol.x[0] - 1.0).abs() < 1e-7, "{:?}", sol.x);
        assert!(sol.x[1].abs() < 1e-7, "{:?}", sol.x);

        // Line fit y = a + b t on data with slope 2, constrained to b ≤ 1: with b at its bound
        // the best a is mean(y − t).
        let ts: Vec<f64> = (0..10).map(|i| i as f64).collect();
        let m: Vec<Vec<f64>> = ts.iter().map(|&t| vec![1.0, t]).collect();
        let y: Vec<f64> = ts.iter().map(|&t| 0.5 + 2.0 * t).collect();
        let mut qp = Qp::least_squares(&m, &y, None);
        qp.upper[1] = 1.0;
        let sol = qp.solve().unwrap();
        let a = ts.iter().map(|t| 0.5 + t).sum::<f64>() / 10.0;
        assert!((sol.x[1] - 1.0).abs() < 1e-7);
        assert!((sol.x[0] - a).abs() < 1e-6, "{} vs {a}", sol.x[0]);
    }

    #[test]
    fn linear_row_is_respected() {
        // Fit x0 = 0.8, x1 = 0.6 with x0 + x1 ≤ 1: projection onto the line → (0.6, 0.4).
        let m = vec![vec![1.0, 0.0], vec![0.0, 1.0]];
        let mut qp = Qp::least_squares(&m, &[0.8, 0.6], None);
        qp.rows.push(Row {
            name: "x0 + x1 <= 1".into(),
            coefs: vec![1.0, 1.0],
            lower: f64::NEG_INFINITY,
            upper: 1.0,
        });
        let sol = qp.solve().unwrap();
        assert!(sol.status.is_solved());
        assert!((sol.x[0] - 0.6).abs() < 1e-6 && (sol.x[1] - 0.4).abs() < 1e-6);
        // Equality row.
        qp.rows[0].lower = 1.0;
        let m = vec![vec![1.0, 0.0], vec![0.0, 1.0]];
        let mut qp2 = Qp::least_squares(&m, &[0.1, 0.1], None);
        qp2.rows = qp.rows.clone();
        let sol = qp2.solve().unwrap();
        assert!((sol.x[0] + sol.x[1] - 1.0).abs() < 1e-7);
    }

    #[test]
    fn contradictory_constraints_are_primal_infeasible() {
        let m = vec![vec![1.0, 0.0], vec![0.0, 1.0]];
        let mut qp = Qp::least_squares(&m, &[0.5, 0.5], None);
        qp.lower = vec![0.0, 0.0];
        qp.rows.push(Row {
            name: "x0 + x1 <= -1".into(),
            coefs: vec![1.0, 1.0],
            lower: f64::NEG_INFINITY,
            upper: -1.0,
        });
        let sol = qp.solve().unwrap();
        assert_eq!(sol.status, QpStatus::PrimalInfeasible);
        assert!(!sol.status.is_solved());
    }

    #[test]
    fn empty_bound_is_an_error_carrying_the_values() {
        let mut qp = Qp::least_squares(&[vec![1.0]], &[1.0], None);
        qp.lower[0] = 2.0;
        qp.upper[0] = 1.0;
        assert_eq!(
            qp.solve(),
            Err(QpError::EmptyBound {
                index: 0,
                lower: 2.0,
                upper: 1.0
            })
        );
    }
}
