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
//! Intervals: the soil test is the unit of error. Each reading of one continuous loading curve
//! is not an independent sample of the soil: a test sees its own slightly different soil, so
//! the curve fit's covariance s²(JᵀJ)⁻¹ is the curve's precision, not the error the state's
//! parameters carry. With replicate tests (two or more at one plate width or normal stress,
//! four or more in the state) the covariance comes from the spread between tests instead
//! (Bekker's two-stage procedure, see [`between_tests`]); without, the interval is the curve
//! fit's and [`ProblemFit::interval_method`] says so.
//!
//! Bounds: kc ≥ 0, kphi > 0, 0.3 ≤ n ≤ 2.5, c ≥ 0, 0° ≤ φ ≤ 60°, 0 < K ≤ 1 m (the model's
//! bounds narrowed as in [`crate::wheel::bounds_of`]).

use crate::error::FitError;
use crate::linalg::Mat;
use crate::lm::{self, LmOptions, VarBound};
use crate::stats::{self, Analysis};
use crate::wheel::bounds_of;
use soilbin_model::fit_record::IntervalMethod;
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
    /// How the standard errors and intervals were obtained.
    pub interval_method: IntervalMethod,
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
    let mut fit = finish(
        format!("plate.{state}"),
        &names,
        &out,
        bounds,
        sst,
        left_out,
    )?;
    // Stage one: each test alone, ln p = ln k + n ln z (k = kc/b + kphi at this test's b).
    let per_test = plate_stage_one(&tests, |b| 1.0 / b, |_| 1.0);
    if let Some(per_test) = per_test {
        // kc the line's slope in 1/b, kphi its intercept, n the mean.
        let identity: fn(f64) -> f64 = |s| s;
        let layout = Layout {
            intercept: 1,
            slope: 0,
            mean: 2,
        };
        between_tests(&mut fit, &per_test, layout, (identity, identity));
    }
    Ok(fit)
}

/// What Reece's plate fit holds fixed: the state's cohesion c (from its shear tests, with
/// their standard error, or given) and unit weight γ = ρ·g at the gravity the plates were
/// pressed at.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ReeceFixed {
    /// Cohesion c, Pa.
    pub c_pa: f64,
    /// Standard error of c, Pa (0 for a given value).
    pub c_std_err_pa: f64,
    /// Bulk density ρ, kg/m³.
    pub density_kg_m3: f64,
    /// Gravity of the plate tests, m/s².
    pub gravity_m_s2: f64,
}

/// k′c, k′φ, n of one soil state from its plate tests in Reece's form,
/// p = (c·k′c + γ·b·k′φ)·(z/b)ⁿ, with c and γ = ρ·g held ([`ReeceFixed`]).
///
/// The plates measure A = c·k′c (Pa) and B = γ·k′φ (Pa/m), the intercept and slope of the
/// modulus line A + B·b in the plate width: the fit is [`fit_plate`]'s with b in place of 1/b
/// and ln(z/b) in place of ln z (log space, the same start, bounds, left-out points and
/// two-stage intervals), then k′c = A/c and k′φ = B/γ. k′c's standard error also carries c's
/// (k′c = A/c: var k′c = var A/c² + k′c²·var c/c²), so its interval is what k′c is known to;
/// the plates' A itself is known better, and [`reece_c_covariance`] gives k′c's covariance with
/// the shear parameters (through c) that keeps A's error A's when both are propagated. A soil
/// with c = 0 has no cohesive term: A is held at 0 (the stage-two line through the origin), and
/// k′c is 0 with no standard error.
pub fn fit_plate_reece(
    state: SoilState,
    tests: &[PlateData],
    fixed: ReeceFixed,
    opts: &LmOptions,
) -> Result<ProblemFit, FitError> {
    let tests: Vec<&PlateData> = tests.iter().filter(|t| t.state == state).collect();
    if tests.is_empty() {
        return Err(FitError::ReeceNeedsPlates { state });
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
    let gamma = fixed.density_kg_m3 * fixed.gravity_m_s2;
    if !(gamma > 0.0 && gamma.is_finite()) {
        return Err(FitError::SoilTest {
            state,
            what: format!(
                "unit weight ρ·g = {} · {} N/m^3 is not positive",
                fixed.density_kg_m3, fixed.gravity_m_s2
            ),
        });
    }
    let cohesive = fixed.c_pa > 0.0;
    let widths = distinct(tests.iter().map(|t| t.plate_width_m));
    if widths.len() < 2 {
        return Err(FitError::OnePlateWidth {
            state,
            width_m: widths[0],
        });
    }
    // (b, ln(z/b), ln p) of every usable point.
    let mut pts: Vec<(f64, f64, f64)> = Vec::new();
    let mut left_out = 0;
    for t in &tests {
        let b = t.plate_width_m;
        for (&z, &p) in t.sinkage_m.iter().zip(&t.pressure_pa) {
            if z > 0.0 && p > 0.0 && z.is_finite() && p.is_finite() {
                pts.push((b, (z / b).ln(), p.ln()));
            } else {
                left_out += 1;
            }
        }
    }
    // Start: per width a log-log line; n the mean slope; K_b = A + B·b a line in b.
    let mut slopes = Vec::new();
    for &b in &widths {
        let (lz, lp): (Vec<f64>, Vec<f64>) = pts
            .iter()
            .filter(|p| (p.0 - b).abs() <= 1e-9 * b)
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
    let kb: Vec<f64> = widths
        .iter()
        .map(|&b| {
            let v: Vec<f64> = pts
                .iter()
                .filter(|p| (p.0 - b).abs() <= 1e-9 * b)
                .map(|p| p.2 - n0 * p.1)
                .collect();
            (v.iter().sum::<f64>() / v.len() as f64).exp()
        })
        .collect();
    let (mut a0, mut b0) = line(&widths, &kb);
    if !cohesive || a0 < 0.0 || b0 <= 0.0 {
        a0 = a0.max(0.0);
        b0 = widths.iter().zip(&kb).map(|(b, k)| k / b).sum::<f64>() / widths.len() as f64;
    }
    if !cohesive {
        a0 = 0.0;
    }
    // The fit in (A, B, n), or (B, n) with A = 0 held for a soil without cohesion.
    let names: Vec<&str> = if cohesive {
        vec!["kc_prime", "kphi_prime", "n"]
    } else {
        vec!["kphi_prime", "n"]
    };
    let bounds: Vec<VarBound> = names
        .iter()
        .map(|&name| match name {
            "kc_prime" => bounds_of(name, Soil::KC_PRIME),
            "kphi_prime" => bounds_of(name, Soil::KPHI_PRIME),
            _ => bounds_of(name, Soil::N),
        })
        .collect();
    let mut f = |x: &[f64], want: bool| -> lm::Eval {
        let (a, b, n) = if cohesive {
            (x[0], x[1], x[2])
        } else {
            (0.0, x[0], x[1])
        };
        let mut r = Vec::with_capacity(pts.len());
        let mut j = want.then(|| Vec::with_capacity(pts.len()));
        for &(w, lzb, lp) in &pts {
            let k = a + b * w;
            if k <= 0.0 {
                return Err(format!("c·k'c + γ·b·k'φ = {k} is not positive"));
            }
            r.push(k.ln() + n * lzb - lp);
            if let Some(j) = j.as_mut() {
                if cohesive {
                    j.push(vec![1.0 / k, w / k, lzb]);
                } else {
                    j.push(vec![w / k, lzb]);
                }
            }
        }
        Ok((r, j))
    };
    let start: Vec<f64> = if cohesive {
        vec![a0, b0, n0]
    } else {
        vec![b0, n0]
    };
    let out = lm::minimize(&mut f, &start, &bounds, &[], opts)?;
    let sst = stats::grouped_sst(
        &pts.iter().map(|p| p.2).collect::<Vec<_>>(),
        &vec![0; pts.len()],
    );
    let mut fit = finish(
        format!("plate.{state}"),
        &names,
        &out,
        bounds,
        sst,
        left_out,
    )?;
    // Stage one: each test alone, ln p = ln K + n ln(z/b) (K = A + B·b at this test's b).
    let per_test = plate_stage_one(&tests, |b| b, |b| b);
    if !cohesive {
        // A = 0 held: the line of stage two goes through the origin.
        hold_first(&mut fit, "kc_prime", 0.0, VarBound::closed(0.0, 0.0));
    }
    if let Some(per_test) = per_test {
        // A the line's intercept, B its slope in b, n the mean.
        let identity: fn(f64) -> f64 = |s| s;
        let layout = Layout {
            intercept: 0,
            slope: 1,
            mean: 2,
        };
        between_tests(&mut fit, &per_test, layout, (identity, identity));
    }
    rescale(&mut fit, 1, 1.0 / gamma);
    if cohesive {
        rescale(&mut fit, 0, 1.0 / fixed.c_pa);
        // c's own error in k′c = A/c.
        let kcp = fit.analysis.estimates[0].value;
        let add = (kcp * fixed.c_std_err_pa / fixed.c_pa).powi(2);
        if add > 0.0 && fit.analysis.estimates[0].std_err.is_some() {
            let var = fit.analysis.covariance[0][0] + add;
            let dof = match fit.interval_method {
                IntervalMethod::BetweenTests { dof, .. } => dof,
                _ => fit
                    .analysis
                    .stats
                    .points
                    .saturating_sub(fit.analysis.stats.parameters),
            };
            set_variance(&mut fit, 0, var, stats::t975(dof));
        }
    } else {
        // Held by construction, not by the data: neither at a bound nor unidentifiable.
        let e = &mut fit.analysis.estimates[0];
        e.value = 0.0;
        e.at_bound = false;
        e.identifiable = true;
        e.std_err = None;
        e.ci95 = None;
    }
    Ok(fit)
}

/// The covariance of k′c (a Reece plate fit's estimate) with a shear parameter θ of the same
/// state, through k′c = A/c with A independent of the shear tests: −k′c·cov(c, θ)/c (for θ = c,
/// −k′c·var c/c), so that A = c·k′c keeps the plates' error when both are propagated.
pub fn reece_c_covariance(kc_prime: f64, c_pa: f64, cov_c_theta: f64) -> f64 {
    if c_pa > 0.0 {
        -kc_prime * cov_c_theta / c_pa
    } else {
        0.0
    }
}

/// Multiply estimate `j` of `fit` by `factor` > 0: value, standard error, interval, bounds and
/// covariance (the correlation is unchanged).
fn rescale(fit: &mut ProblemFit, j: usize, factor: f64) {
    let e = &mut fit.analysis.estimates[j];
    e.value *= factor;
    e.std_err = e.std_err.map(|s| s * factor);
    e.ci95 = e.ci95.map(|(a, b)| (a * factor, b * factor));
    let b = &mut fit.bounds[j];
    b.lower *= factor;
    if b.upper.is_finite() {
        b.upper *= factor;
    }
    let k = fit.analysis.covariance.len();
    for i in 0..k {
        fit.analysis.covariance[i][j] *= factor;
        fit.analysis.covariance[j][i] *= factor;
    }
}

/// Add an independent error to estimate `j`: its variance becomes `var` (its interval widened
/// about the value by `t`·se, kept inside its bounds; a one-sided interval keeps its bound
/// end), its covariances stay and its correlations shrink accordingly.
fn set_variance(fit: &mut ProblemFit, j: usize, var: f64, t: f64) {
    let old = fit.analysis.covariance[j][j];
    let se = var.max(0.0).sqrt();
    let grow = if old > 0.0 { (var / old).sqrt() } else { 1.0 };
    // The added error is independent of the problem's other parameters: their covariances with
    // j stay, so j's correlations shrink as its standard error grows.
    let k = fit.analysis.correlation.len();
    for i in 0..k {
        if i != j {
            fit.analysis.correlation[i][j] /= grow;
            fit.analysis.correlation[j][i] /= grow;
        }
    }
    fit.analysis.covariance[j][j] = var;
    let b = fit.bounds[j];
    let e = &mut fit.analysis.estimates[j];
    e.std_err = Some(se);
    let (lo, hi) = (e.value - t * se, e.value + t * se);
    e.ci95 = Some(match (&e.one_sided, e.ci95) {
        (Some(soilbin_model::fit_record::OneSided::AtLowerBound), _) => (b.lower, hi.min(b.upper)),
        (Some(soilbin_model::fit_record::OneSided::AtUpperBound), _) => (lo.max(b.lower), b.upper),
        (_, Some((l, h))) => (l.min(lo).max(b.lower), h.max(hi).min(b.upper)),
        (_, None) => (lo.max(b.lower), hi.min(b.upper)),
    });
}

/// Put a held parameter `name` = `value` first among `fit`'s estimates: no standard error, not
/// identifiable (the data cannot move it), its covariance row and column 0.
fn hold_first(fit: &mut ProblemFit, name: &str, value: f64, bound: VarBound) {
    fit.analysis.estimates.insert(
        0,
        stats::Estimate {
            name: name.to_string(),
            value,
            std_err: None,
            ci95: None,
            at_bound: true,
            identifiable: false,
            one_sided: None,
        },
    );
    fit.bounds.insert(0, bound);
    for m in [&mut fit.analysis.covariance, &mut fit.analysis.correlation] {
        for row in m.iter_mut() {
            row.insert(0, 0.0);
        }
        let k = m.first().map_or(1, Vec::len);
        m.insert(0, vec![0.0; k]);
    }
}

/// Stage one of the plate fits: each test alone, ln p = ln y + n·ln(z/`unit`(b)), with the
/// line's covariate `x`(b) (1/b for Bekker's k = kc/b + kphi, b for Reece's A + B·b with z/b);
/// None when a test has fewer than three usable points.
fn plate_stage_one(
    tests: &[&PlateData],
    x: fn(f64) -> f64,
    unit: fn(f64) -> f64,
) -> Option<Vec<TestValues>> {
    tests
        .iter()
        .map(|t| {
            let (b, u) = (t.plate_width_m, unit(t.plate_width_m));
            let (lz, lp): (Vec<f64>, Vec<f64>) = t
                .sinkage_m
                .iter()
                .zip(&t.pressure_pa)
                .filter(|(z, p)| **z > 0.0 && **p > 0.0 && z.is_finite() && p.is_finite())
                .map(|(z, p)| ((z / u).ln(), p.ln()))
                .unzip();
            (lz.len() >= 3).then(|| {
                let (a, n) = line(&lz, &lp);
                TestValues {
                    x: x(b),
                    y: a.exp(),
                    mean: n,
                }
            })
        })
        .collect()
}

/// One test's own values (stage one of [`between_tests`]): the covariate `x` of the line
/// (1/b of a plate, σ of a shear test), the value `y` on it (k = kc/b + kphi; the strength
/// c + σ·tan φ) and the value `mean` whose average is a parameter (n; K).
#[derive(Debug, Clone, Copy)]
struct TestValues {
    x: f64,
    y: f64,
    mean: f64,
}

/// A monotone map of the slope to its parameter, or back.
type Map = fn(f64) -> f64;

/// Where the line's intercept and slope and the mean sit among a problem's parameters.
#[derive(Debug, Clone, Copy)]
struct Layout {
    intercept: usize,
    slope: usize,
    mean: usize,
}

/// Stage two of Bekker's procedure: when there are replicate tests (two or more at one `x`,
/// four or more in all) the tests' own values give the state's parameters and their
/// covariance, replacing the pooled curve fit's in `fit`; otherwise `fit` keeps the curve
/// fit's and its method says so.
///
/// The line y = intercept + slope·x is fitted to the tests by weighted least squares with the
/// weights 1/ŷ² (the tests' spread is relative: a soil 10 % stiffer is 10 % stiffer at every
/// width), the mean parameter is the tests' average. With the spreads s² of the line's
/// weighted residuals (tests − 2 degrees of freedom) and of the means (tests − 1), and their
/// correlation ρ, the covariance is Σₜ Cₜ Σₜ Cₜᵀ, Σₜ = [[s²/wₜ, ρ s s_m/√wₜ], [·, s_m²]] and Cₜ
/// the estimators' coefficients of test t: s²(XᵀWX)⁻¹ for the line, s_m²/T for the mean, which
/// is positive semi-definite by construction. A line coefficient whose pooled value sits on a
/// bound, or whose stage-two value would leave its bounds (kc < 0, c < 0), is held on the
/// bound (the line loses that column and gains a degree of freedom) and gets no interval.
/// `forward` maps the slope to its parameter and `inverse` back (tan φ to φ in degrees,
/// monotone increasing): the value and the interval's ends are mapped, the standard error by
/// the derivative.
fn between_tests(
    fit: &mut ProblemFit,
    tests: &[TestValues],
    at: Layout,
    (forward, inverse): (Map, Map),
) {
    let t_count = tests.len();
    let replicated = tests.iter().enumerate().any(|(i, a)| {
        tests[..i]
            .iter()
            .any(|b| (a.x - b.x).abs() <= 1e-9 * a.x.abs().max(1e-12))
    });
    if !replicated || t_count < 4 || fit.analysis.estimates[at.mean].at_bound {
        return;
    }
    // Held line coefficients, in line units (the slope as tan φ): [intercept, slope].
    let mut held: [Option<f64>; 2] = [at.intercept, at.slope].map(|j| {
        let e = &fit.analysis.estimates[j];
        e.at_bound.then(|| {
            if j == at.slope {
                inverse(e.value)
            } else {
                e.value
            }
        })
    });
    let line = loop {
        let Some(line) = stage_two_line(tests, held) else {
            return;
        };
        // A free coefficient outside its bounds: hold it on the bound and fit again.
        let mut moved = false;
        for (k, j) in [at.intercept, at.slope].into_iter().enumerate() {
            if held[k].is_some() {
                continue;
            }
            let v = if j == at.slope {
                forward(line.beta[k])
            } else {
                line.beta[k]
            };
            let b = &fit.bounds[j];
            if v < b.lower || v > b.upper {
                let on = if v < b.lower { b.lower } else { b.upper };
                held[k] = Some(if j == at.slope { inverse(on) } else { on });
                moved = true;
            }
        }
        if !moved {
            break line;
        }
    };
    let line_dof = line.dof;
    if line_dof < 2 {
        return;
    }
    let mean = tests.iter().map(|v| v.mean).sum::<f64>() / t_count as f64;
    let d: Vec<f64> = tests.iter().map(|v| v.mean - mean).collect();
    let swe2: f64 = line.e.iter().zip(&line.w).map(|(e, w)| w * e * e).sum();
    let sd2: f64 = d.iter().map(|d| d * d).sum();
    let s2 = swe2 / line_dof as f64;
    let sm2 = sd2 / (t_count - 1) as f64;
    let rho = if swe2 > 0.0 && sd2 > 0.0 {
        line.e
            .iter()
            .zip(&line.w)
            .zip(&d)
            .map(|((e, w), d)| w.sqrt() * e * d)
            .sum::<f64>()
            / (swe2 * sd2).sqrt()
    } else {
        0.0
    };
    // Covariance in (intercept, slope as tan φ, mean) coordinates, then mapped.
    let k = fit.analysis.estimates.len();
    let index = [at.intercept, at.slope];
    let mut cov = vec![vec![0.0; k]; k];
    for (ti, a) in line.coef.iter().enumerate() {
        let w = line.w[ti];
        let s_yy = s2 / w;
        let s_ym = rho * (s2 * sm2).sqrt() / w.sqrt();
        let mut terms: Vec<(usize, f64, f64)> = a
            .iter()
            .enumerate()
            .filter(|(c, _)| held[*c].is_none())
            .map(|(c, &ac)| (index[c], ac, 0.0))
            .collect();
        terms.push((at.mean, 0.0, 1.0 / t_count as f64));
        for &(i, ai, mi) in &terms {
            for &(j, aj, mj) in &terms {
                cov[i][j] += ai * aj * s_yy + (ai * mj + mi * aj) * s_ym + mi * mj * sm2;
            }
        }
    }
    let slope = line.beta[1];
    let hh = 1e-6 * slope.abs().max(1e-9);
    let dparam = (forward(slope + hh) - forward(slope - hh)) / (2.0 * hh);
    let slope_var = cov[at.slope][at.slope];
    for i in 0..k {
        for j in 0..k {
            let fi = if i == at.slope { dparam } else { 1.0 };
            let fj = if j == at.slope { dparam } else { 1.0 };
            cov[i][j] *= fi * fj;
        }
    }
    let values = [
        (at.intercept, line.beta[0], held[0].is_some()),
        (at.slope, forward(slope), held[1].is_some()),
        (at.mean, mean, false),
    ];
    for (j, value, on_bound) in values {
        let b = fit.bounds[j];
        let e = &mut fit.analysis.estimates[j];
        e.value = value;
        e.at_bound = on_bound;
        e.identifiable = true;
        e.one_sided = None;
        if on_bound {
            e.std_err = None;
            e.ci95 = None;
            continue;
        }
        let dof = if j == at.mean { t_count - 1 } else { line_dof };
        let t = stats::t975(dof);
        let se = cov[j][j].max(0.0).sqrt();
        e.std_err = Some(se);
        e.ci95 = Some(if j == at.slope {
            let half = t * slope_var.max(0.0).sqrt();
            let (lo, hi) = (forward(slope - half), forward(slope + half));
            (lo.max(b.lower), hi.min(b.upper))
        } else {
            stats::interval(value, se, t, &b)
        });
    }
    // A free line coefficient beside a held one: its interval with the held one at its bound
    // is conditional on the bound; the line fitted without the bound (the bound's side is
    // open to the data) gives the interval it must at least cover.
    if held.iter().any(Option::is_some)
        && let Some(open) = stage_two_line(tests, [None, None])
        && open.dof >= 2
    {
        let s2o = open
            .e
            .iter()
            .zip(&open.w)
            .map(|(e, w)| w * e * e)
            .sum::<f64>()
            / open.dof as f64;
        let t = stats::t975(open.dof);
        for (c, j) in [at.intercept, at.slope].into_iter().enumerate() {
            if held[c].is_some() {
                continue;
            }
            let var: f64 = open
                .coef
                .iter()
                .zip(&open.w)
                .map(|(a, w)| a[c] * a[c] * s2o / w)
                .sum();
            let half = t * var.max(0.0).sqrt();
            let (lo, hi) = if j == at.slope {
                (forward(open.beta[c] - half), forward(open.beta[c] + half))
            } else {
                (open.beta[c] - half, open.beta[c] + half)
            };
            let b = fit.bounds[j];
            if let Some((l, h)) = fit.analysis.estimates[j].ci95.as_mut() {
                *l = l.min(lo).max(b.lower);
                *h = h.max(hi).min(b.upper);
            }
        }
    }
    for i in 0..k {
        for j in 0..k {
            let (a, b) = (cov[i][i], cov[j][j]);
            fit.analysis.covariance[i][j] = cov[i][j];
            fit.analysis.correlation[i][j] = if i == j && a > 0.0 {
                1.0
            } else if a > 0.0 && b > 0.0 {
                cov[i][j] / (a * b).sqrt()
            } else {
                0.0
            };
        }
    }
    fit.interval_method = IntervalMethod::BetweenTests {
        tests: t_count,
        dof: line_dof,
    };
}

/// The weighted line of stage two: [intercept, slope] (held ones at their value), the weights,
/// the residuals, each test's coefficients in the free estimators (rows of (XᵀWX)⁻¹XᵀW by
/// test, in [intercept, slope] order, 0 for a held one) and the residual degrees of freedom.
struct StageTwoLine {
    beta: [f64; 2],
    w: Vec<f64>,
    e: Vec<f64>,
    coef: Vec<[f64; 2]>,
    dof: usize,
}

fn stage_two_line(tests: &[TestValues], held: [Option<f64>; 2]) -> Option<StageTwoLine> {
    let free: Vec<usize> = (0..2).filter(|&c| held[c].is_none()).collect();
    let row = |v: &TestValues| [1.0, v.x];
    let held_part =
        |v: &TestValues| -> f64 { (0..2).filter_map(|c| held[c].map(|h| h * row(v)[c])).sum() };
    let solve = |w: &[f64]| -> Option<([f64; 2], Mat)> {
        let p = free.len();
        let mut xtwx = vec![vec![0.0; p]; p];
        let mut xtwy = vec![0.0; p];
        for (v, &wt) in tests.iter().zip(w) {
            let r = row(v);
            let y = v.y - held_part(v);
            for a in 0..p {
                xtwy[a] += wt * r[free[a]] * y;
                for b in 0..p {
                    xtwx[a][b] += wt * r[free[a]] * r[free[b]];
                }
            }
        }
        let inv = if p == 0 {
            Vec::new()
        } else {
            invert_small(&xtwx)?
        };
        let mut beta = [held[0].unwrap_or(0.0), held[1].unwrap_or(0.0)];
        for a in 0..p {
            beta[free[a]] = (0..p).map(|b| inv[a][b] * xtwy[b]).sum();
        }
        Some((beta, inv))
    };
    let predict = |beta: &[f64; 2], v: &TestValues| beta[0] + beta[1] * v.x;
    // The weights 1/ŷ² from the unweighted line.
    let (beta0, _) = solve(&vec![1.0; tests.len()])?;
    let w: Vec<f64> = tests
        .iter()
        .map(|v| {
            let yhat = predict(&beta0, v);
            if yhat > 0.0 { 1.0 / (yhat * yhat) } else { 0.0 }
        })
        .collect();
    if w.iter().any(|&x| !(x > 0.0 && x.is_finite())) {
        return None;
    }
    let (beta, inv) = solve(&w)?;
    let e = tests.iter().map(|v| v.y - predict(&beta, v)).collect();
    let p = free.len();
    let coef = tests
        .iter()
        .zip(&w)
        .map(|(v, &wt)| {
            let r = row(v);
            let mut c = [0.0; 2];
            for a in 0..p {
                c[free[a]] = (0..p).map(|b| inv[a][b] * r[free[b]]).sum::<f64>() * wt;
            }
            c
        })
        .collect();
    Some(StageTwoLine {
        beta,
        w,
        e,
        coef,
        dof: tests.len().saturating_sub(p),
    })
}

/// The inverse of a 1×1 or 2×2 symmetric matrix (None when singular).
fn invert_small(m: &Mat) -> Option<Mat> {
    match m.len() {
        1 => (m[0][0] != 0.0).then(|| vec![vec![1.0 / m[0][0]]]),
        2 => {
            let det = m[0][0] * m[1][1] - m[0][1] * m[1][0];
            (det.abs() > 1e-300 * (m[0][0] * m[1][1]).abs().max(1e-300)).then(|| {
                vec![
                    vec![m[1][1] / det, -m[0][1] / det],
                    vec![-m[1][0] / det, m[0][0] / det],
                ]
            })
        }
        _ => None,
    }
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
        interval_method: IntervalMethod::CurveFit,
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
    let k_bounds = bounds[2];
    let mut fit = finish(
        format!("shear.{state}"),
        &names,
        &out,
        bounds,
        sst,
        left_out,
    )?;
    // Stage one: each test alone, τ = s·(1 − e^(−j/K)) with its own strength s and K.
    let per_test: Option<Vec<TestValues>> = tests
        .iter()
        .map(|t| {
            let pts: Vec<(f64, f64)> = t
                .shear_disp_m
                .iter()
                .zip(&t.shear_stress_pa)
                .filter(|(j, tau)| j.is_finite() && tau.is_finite() && **j >= 0.0)
                .map(|(j, tau)| (*j, *tau))
                .collect();
            let (s, k) = strength_and_k(&pts, k_bounds.lower.max(1e-6), k_bounds.upper)?;
            Some(TestValues {
                x: t.normal_stress_pa,
                y: s,
                mean: k,
            })
        })
        .collect();
    if let Some(per_test) = per_test {
        // c the line's intercept in σ, tan φ its slope, K the mean.
        let forward: fn(f64) -> f64 = |tan| tan.atan().to_degrees();
        let inverse: fn(f64) -> f64 = |deg| deg.to_radians().tan();
        let layout = Layout {
            intercept: 0,
            slope: 1,
            mean: 2,
        };
        between_tests(&mut fit, &per_test, layout, (forward, inverse));
    }
    Ok(fit)
}

/// One shear test's strength s and K of τ = s·(1 − e^(−j/K)) by least squares: for a given K
/// the strength is linear (s = Σ τg / Σ g², g = 1 − e^(−j/K)); K minimizes the profiled sum
/// of squares by golden section in ln K within `[k_min, k_max]`. None with fewer than three
/// points or no positive strength.
fn strength_and_k(pts: &[(f64, f64)], k_min: f64, k_max: f64) -> Option<(f64, f64)> {
    if pts.len() < 3 || !(k_min > 0.0 && k_max > k_min) {
        return None;
    }
    let profile = |ln_k: f64| -> (f64, f64) {
        let k = ln_k.exp();
        let (mut sg, mut sgg) = (0.0, 0.0);
        for &(j, tau) in pts {
            let g = 1.0 - (-j / k).exp();
            sg += tau * g;
            sgg += g * g;
        }
        let s = if sgg > 0.0 { sg / sgg } else { 0.0 };
        let ssr = pts
            .iter()
            .map(|&(j, tau)| {
                let r = s * (1.0 - (-j / k).exp()) - tau;
                r * r
            })
            .sum();
        (ssr, s)
    };
    let (mut a, mut b) = (k_min.ln(), k_max.ln());
    let g = 0.5 * (5f64.sqrt() - 1.0);
    let mut x1 = b - g * (b - a);
    let mut x2 = a + g * (b - a);
    let (mut f1, mut f2) = (profile(x1).0, profile(x2).0);
    for _ in 0..120 {
        if f1 <= f2 {
            b = x2;
            x2 = x1;
            f2 = f1;
            x1 = b - g * (b - a);
            f1 = profile(x1).0;
        } else {
            a = x1;
            x1 = x2;
            f1 = f2;
            x2 = a + g * (b - a);
            f2 = profile(x2).0;
        }
    }
    let ln_k = 0.5 * (a + b);
    let (_, s) = profile(ln_k);
    (s > 0.0 && s.is_finite()).then(|| (s, ln_k.exp()))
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
    fn replicate_plates_give_the_between_test_standard_error_of_n() {
        // Two widths × two tests, exact curves, each test with its own n: stage one recovers
        // each n exactly, so the standard error of n is the tests' sd / √4 (an independent
        // closed form: sd of [1.00, 1.02, 0.98, 1.00] = √(0.0008/3)).
        let ns = [1.00, 1.02, 0.98, 1.00];
        let widths = [0.03, 0.03, 0.05, 0.05];
        let tests: Vec<PlateData> = widths
            .iter()
            .zip(ns)
            .enumerate()
            .map(|(i, (&b, n))| {
                let z: Vec<f64> = (0..40).map(|i| 0.0005 + 0.0295 * i as f64 / 39.0).collect();
                let p = z
                    .iter()
                    .map(|z| (1400.0 / b + 820_000.0) * z.powf(n))
                    .collect();
                PlateData {
                    file: format!("plate/natural-{i}.csv"),
                    state: SoilState::Natural,
                    plate_width_m: b,
                    sinkage_m: z,
                    pressure_pa: p,
                }
            })
            .collect();
        let fit = fit_plate(SoilState::Natural, &tests, &LmOptions::default()).unwrap();
        assert_eq!(
            fit.interval_method,
            IntervalMethod::BetweenTests { tests: 4, dof: 2 }
        );
        let n = &fit.analysis.estimates[2];
        let se = (0.0008f64 / 3.0).sqrt() / 2.0;
        assert!(
            (n.std_err.unwrap() / se - 1.0).abs() < 1e-6,
            "{:?} vs {se}",
            n.std_err
        );
        let (lo, hi) = n.ci95.unwrap();
        assert!(((hi - lo) / 2.0 / (stats::t975(3) * se) - 1.0).abs() < 1e-6);
        // One test per width: the curve fit's interval, stated.
        let single = fit_plate(SoilState::Natural, &tests[1..3], &LmOptions::default()).unwrap();
        assert_eq!(single.interval_method, IntervalMethod::CurveFit);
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

    /// Reece's truth of the plate tests below: k′c, k′φ, n, c (Pa), ρ (kg/m³), g (m/s²). The
    /// cohesive term c·k′c is a tenth of the modulus at b = 5 cm, so that k′c is measurable.
    const REECE: (f64, f64, f64, f64, f64, f64) = (200.0, 420.0, 0.9, 170.0, 1650.0, 9.81);

    /// Plate tests in Reece's form, p = (c·k′c + ρ·g·b·k′φ)·(z/b)ⁿ, two replicates per width,
    /// each test's soil off by a log-normal factor (sd `soil`) and each reading by `noise`.
    fn reece_plates(
        seed: u64,
        truth: (f64, f64, f64, f64, f64, f64),
        noise: f64,
        soil: f64,
    ) -> Vec<PlateData> {
        let (kcp, kphip, n, c, rho, g) = truth;
        let widths = [0.03, 0.05, 0.08, 0.1];
        let e = normals(seed, widths.len() * 2 * 41);
        let mut out = Vec::new();
        for (w, &b) in widths.iter().enumerate() {
            for r in 0..2 {
                let base = (w * 2 + r) * 41;
                let factor = (soil * e[base]).exp();
                let z: Vec<f64> = (0..40).map(|i| 0.0005 + 0.0295 * i as f64 / 39.0).collect();
                let p = z
                    .iter()
                    .enumerate()
                    .map(|(i, z)| {
                        factor
                            * (c * kcp + rho * g * b * kphip)
                            * (z / b).powf(n)
                            * (1.0 + noise * e[base + 1 + i])
                    })
                    .collect();
                out.push(PlateData {
                    file: format!("plate/natural-b{b}-r{r}.csv"),
                    state: SoilState::Natural,
                    plate_width_m: b,
                    sinkage_m: z,
                    pressure_pa: p,
                });
            }
        }
        out
    }

    fn fixed(c_std_err_pa: f64) -> ReeceFixed {
        ReeceFixed {
            c_pa: REECE.3,
            c_std_err_pa,
            density_kg_m3: REECE.4,
            gravity_m_s2: REECE.5,
        }
    }

    #[test]
    fn reece_plates_recover_their_moduli() {
        // Reading noise 2 %, no test-to-test spread: k′c within 10 %, k′φ within 2 %, n within
        // 0.01 in every one of 10 batches.
        for seed in 0..10 {
            let fit = fit_plate_reece(
                SoilState::Natural,
                &reece_plates(seed, REECE, 0.02, 0.0),
                fixed(0.0),
                &LmOptions::default(),
            )
            .unwrap();
            let v = |name: &str| fit.value(name).unwrap();
            assert!(
                (v("kc_prime") / REECE.0 - 1.0).abs() < 0.1,
                "seed {seed}: k'c {}",
                v("kc_prime")
            );
            assert!(
                (v("kphi_prime") / REECE.1 - 1.0).abs() < 0.02,
                "seed {seed}: k'phi {}",
                v("kphi_prime")
            );
            assert!((v("n") - REECE.2).abs() < 0.01, "seed {seed}: n {}", v("n"));
        }
    }

    #[test]
    fn reece_intervals_cover_the_truth_between_tests() {
        // 5 % test-to-test soil spread (what replicate plates show) dominates: the two-stage
        // intervals (two replicates per width) cover k′c, k′φ and n in at least 24 of 30
        // batches, and k′φ, n stay within 10 % and 0.03.
        let mut covered = [0; 3];
        let names = ["kc_prime", "kphi_prime", "n"];
        let truth = [REECE.0, REECE.1, REECE.2];
        for seed in 0..30 {
            let fit = fit_plate_reece(
                SoilState::Natural,
                &reece_plates(seed, REECE, 0.02, 0.05),
                fixed(0.0),
                &LmOptions::default(),
            )
            .unwrap();
            assert_eq!(fit.problem, "plate.natural");
            assert!(matches!(
                fit.interval_method,
                IntervalMethod::BetweenTests { tests: 8, .. }
            ));
            let v = |name: &str| fit.value(name).unwrap();
            assert!(
                (v("kphi_prime") / REECE.1 - 1.0).abs() < 0.1,
                "seed {seed}: k'phi {}",
                v("kphi_prime")
            );
            assert!((v("n") - REECE.2).abs() < 0.03, "seed {seed}: n {}", v("n"));
            for (k, (name, t)) in names.iter().zip(truth).enumerate() {
                let e = fit
                    .analysis
                    .estimates
                    .iter()
                    .find(|e| e.name == *name)
                    .unwrap();
                let (lo, hi) = e.ci95.unwrap();
                covered[k] += usize::from(lo <= t && t <= hi);
            }
        }
        for (name, c) in names.iter().zip(covered) {
            assert!(c >= 24, "{name} coverage {c}/30");
        }
    }

    #[test]
    fn kc_prime_intervals_cover_the_truth_when_c_itself_is_off() {
        // The shear tests give c with a 10 % error: each batch's plates are fitted with its
        // own drawn c (sd 17 Pa, stated as the standard error). k′c = A/c then moves with c,
        // and only its interval with c's error added covers the truth in at least 24 of 30
        // batches; without it far fewer.
        let normal = normals(99, 30);
        let (mut with_c, mut without_c) = (0, 0);
        for (seed, e) in (0..30).zip(&normal) {
            let tests = reece_plates(seed, REECE, 0.02, 0.0);
            let c_drawn = REECE.3 * (1.0 + 0.1 * e);
            let at = |sd: f64| {
                let f = ReeceFixed {
                    c_pa: c_drawn,
                    c_std_err_pa: sd,
                    ..fixed(0.0)
                };
                let fit =
                    fit_plate_reece(SoilState::Natural, &tests, f, &LmOptions::default()).unwrap();
                let (lo, hi) = fit.analysis.estimates[0].ci95.unwrap();
                usize::from(lo <= REECE.0 && REECE.0 <= hi)
            };
            with_c += at(0.1 * REECE.3);
            without_c += at(0.0);
        }
        assert!(with_c >= 24, "with c's error: {with_c}/30");
        assert!(without_c < with_c, "without: {without_c}, with: {with_c}");
    }

    #[test]
    fn reece_at_n_one_is_bekker_with_kc_c_kc_prime_and_kphi_rho_g_kphi_prime() {
        // At n = 1 p = (c·k′c/b + ρ·g·k′φ)·z: Bekker's kc = c·k′c, kphi = ρ·g·k′φ.
        let truth = (200.0, 420.0, 1.0, 170.0, 1650.0, 9.81);
        let tests = reece_plates(3, truth, 0.0, 0.0);
        let reece = fit_plate_reece(
            SoilState::Natural,
            &tests,
            fixed(0.0),
            &LmOptions::default(),
        )
        .unwrap();
        let bekker = fit_plate(SoilState::Natural, &tests, &LmOptions::default()).unwrap();
        let (r, b) = (
            |n: &str| reece.value(n).unwrap(),
            |n: &str| bekker.value(n).unwrap(),
        );
        let gamma = truth.4 * truth.5;
        assert!(
            (truth.3 * r("kc_prime") / b("kc") - 1.0).abs() < 1e-6,
            "{} vs {}",
            truth.3 * r("kc_prime"),
            b("kc")
        );
        assert!((gamma * r("kphi_prime") / b("kphi") - 1.0).abs() < 1e-6);
        assert!((r("n") - 1.0).abs() < 1e-7 && (b("n") - 1.0).abs() < 1e-7);
        assert!((r("kc_prime") / truth.0 - 1.0).abs() < 1e-6);
    }

    #[test]
    fn reece_without_cohesion_holds_kc_prime_at_zero() {
        let truth = (0.0, 420.0, 0.9, 0.0, 1650.0, 9.81);
        let f = ReeceFixed {
            c_pa: 0.0,
            ..fixed(0.0)
        };
        let fit = fit_plate_reece(
            SoilState::Natural,
            &reece_plates(5, truth, 0.02, 0.0),
            f,
            &LmOptions::default(),
        )
        .unwrap();
        let names: Vec<&str> = fit
            .analysis
            .estimates
            .iter()
            .map(|e| e.name.as_str())
            .collect();
        assert_eq!(names, ["kc_prime", "kphi_prime", "n"]);
        // Held by construction: no standard error, and no "at a bound" or "not identifiable"
        // warning for it; the replicate plates give the two-stage intervals through the origin.
        let kc = &fit.analysis.estimates[0];
        assert_eq!((kc.value, kc.std_err, kc.at_bound), (0.0, None, false));
        assert!(
            matches!(
                fit.interval_method,
                IntervalMethod::BetweenTests { tests: 8, .. }
            ),
            "{:?}",
            fit.interval_method
        );
        assert_eq!(fit.analysis.covariance.len(), 3);
        assert_eq!(fit.analysis.covariance[0], vec![0.0; 3]);
        assert!((fit.value("kphi_prime").unwrap() / 420.0 - 1.0).abs() < 0.02);
        assert!((fit.value("n").unwrap() - 0.9).abs() < 0.02);
        assert!(fit.analysis.estimates[1].std_err.is_some_and(|s| s > 0.0));
    }

    #[test]
    fn kc_prime_carries_the_error_of_c_and_its_product_keeps_the_plates() {
        let tests = reece_plates(7, REECE, 0.02, 0.05);
        let lm = LmOptions::default();
        let sharp = fit_plate_reece(SoilState::Natural, &tests, fixed(0.0), &lm).unwrap();
        let sc = 0.1 * REECE.3;
        let blurred = fit_plate_reece(SoilState::Natural, &tests, fixed(sc), &lm).unwrap();
        let se = |f: &ProblemFit, j: usize| f.analysis.estimates[j].std_err.unwrap();
        let kcp = sharp.value("kc_prime").unwrap();
        assert_eq!(kcp, blurred.value("kc_prime").unwrap());
        // var k′c = var A/c² + k′c²·(sc/c)².
        let want = (se(&sharp, 0).powi(2) + (kcp * sc / REECE.3).powi(2)).sqrt();
        assert!((se(&blurred, 0) / want - 1.0).abs() < 1e-9);
        assert_eq!(se(&sharp, 1), se(&blurred, 1));
        // The added error is independent of the plates: k′c's covariances with k′φ and n stay,
        // its correlations shrink by the growth of its standard error.
        let grow = se(&blurred, 0) / se(&sharp, 0);
        for j in [1, 2] {
            assert_eq!(
                blurred.analysis.covariance[0][j],
                sharp.analysis.covariance[0][j]
            );
            let (a, b) = (
                blurred.analysis.correlation[0][j],
                sharp.analysis.correlation[0][j],
            );
            assert!((a * grow - b).abs() < 1e-12, "{a} {b} {grow}");
        }
        // The joint covariance of (k′c, c, φ), with a shear fit whose c and φ correlate by
        // −0.95, is positive semi-definite: its leading minors are not negative.
        let (sphi, rho) = (1.5, -0.95);
        let shear = [[sc * sc, rho * sc * sphi], [rho * sc * sphi, sphi * sphi]];
        let v = se(&blurred, 0).powi(2);
        let k_c = reece_c_covariance(kcp, REECE.3, shear[0][0]);
        let k_phi = reece_c_covariance(kcp, REECE.3, shear[0][1]);
        let m = [
            [v, k_c, k_phi],
            [k_c, shear[0][0], shear[0][1]],
            [k_phi, shear[1][0], shear[1][1]],
        ];
        let d2 = m[0][0] * m[1][1] - m[0][1] * m[1][0];
        let d3 = m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1])
            - m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0])
            + m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0]);
        let scale = m[0][0] * m[1][1] * m[2][2];
        assert!(d2 >= 0.0 && d3 >= -1e-12 * scale, "minors {d2} {d3}");
        let (lo, hi) = blurred.analysis.estimates[0].ci95.unwrap();
        let (lo0, hi0) = sharp.analysis.estimates[0].ci95.unwrap();
        assert!(lo <= lo0 && hi > hi0, "{lo0}..{hi0} widened to {lo}..{hi}");
        // With the covariance of k′c and c, A = c·k′c has the plates' variance again:
        // var A = k′c²·var c + c²·var k′c + 2·c·k′c·cov.
        let cov = reece_c_covariance(kcp, REECE.3, sc * sc);
        let var_a = kcp * kcp * sc * sc
            + REECE.3.powi(2) * se(&blurred, 0).powi(2)
            + 2.0 * REECE.3 * kcp * cov;
        assert!((var_a / (REECE.3 * se(&sharp, 0)).powi(2) - 1.0).abs() < 1e-9);
    }
}
