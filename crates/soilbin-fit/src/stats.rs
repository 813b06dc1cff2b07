//! lmfit-style statistics from the Jacobian at the solution: covariance s²(JᵀJ)⁻¹ over the free,
//! identifiable parameters, standard errors, Student-t 95 % intervals, correlations, at-bound
//! and identifiability flags, and the fit statistics (χ², AIC, AICc, BIC, R²).

use crate::linalg::{Mat, gram, sym_eigen};
use crate::lm::VarBound;
use soilbin_model::fit_record::SolverStatus;

/// One fitted coefficient.
#[derive(Debug, Clone, PartialEq)]
pub struct Estimate {
    pub name: String,
    pub value: f64,
    /// Standard error from the Jacobian (None at a bound or when not identifiable).
    pub std_err: Option<f64>,
    /// 95 % interval value ± t·std_err.
    pub ci95: Option<(f64, f64)>,
    pub at_bound: bool,
    pub identifiable: bool,
    /// Set when `ci95` is one-sided (at a bound, or on an active linear constraint).
    pub one_sided: Option<soilbin_model::fit_record::OneSided>,
}

/// Statistics of one least-squares problem.
#[derive(Debug, Clone, PartialEq)]
pub struct FitStats {
    pub points: usize,
    pub parameters: usize,
    pub residual_norm: f64,
    pub reduced_chi2: f64,
    pub aic: f64,
    pub aicc: f64,
    pub bic: f64,
    pub r2: f64,
    pub status: SolverStatus,
    pub iterations: u32,
}

/// What [`analyze`] finds.
#[derive(Debug, Clone, PartialEq)]
pub struct Analysis {
    pub estimates: Vec<Estimate>,
    /// Full covariance (k × k); rows and columns of parameters without a standard error are 0.
    pub covariance: Mat,
    /// Correlation (k × k); 0 where not available, 1 on the diagonal of estimated parameters.
    pub correlation: Mat,
    pub stats: FitStats,
}

/// Relative eigenvalue below which a direction of the scaled JᵀJ counts as not identifiable.
pub const RCOND: f64 = 1e-10;

/// Two-sided 97.5 % quantile of Student's t with `dof` degrees of freedom (Cornish-Fisher
/// expansion around the normal quantile, better than 2e-3 for dof > 5; tabulated below).
pub fn t975(dof: usize) -> f64 {
    student_t(
        dof,
        1.959_963_984_540_054,
        [
            12.706_204_736,
            4.302_652_73,
            3.182_446_305,
            2.776_445_105,
            2.570_581_836,
        ],
    )
}

/// Student's t quantile for `dof` degrees of freedom: `table` for 1–5, above that the
/// Cornish-Fisher expansion around the normal quantile `z` of the same probability.
fn student_t(dof: usize, z: f64, table: [f64; 5]) -> f64 {
    if dof == 0 {
        return f64::INFINITY;
    }
    if dof <= 5 {
        return table[dof - 1];
    }
    let v = dof as f64;
    let z3 = z.powi(3);
    let z5 = z.powi(5);
    let z7 = z.powi(7);
    z + (z3 + z) / (4.0 * v)
        + (5.0 * z5 + 16.0 * z3 + 3.0 * z) / (96.0 * v * v)
        + (3.0 * z7 + 19.0 * z5 + 17.0 * z3 - 15.0 * z) / (384.0 * v * v * v)
}

/// One-sided 95 % quantile of Student's t with `dof` degrees of freedom (tabulated to 5,
/// Cornish-Fisher above, as [`t975`]).
pub fn t95(dof: usize) -> f64 {
    student_t(
        dof,
        1.644_853_626_951_472,
        [
            6.313_751_515,
            2.919_985_580,
            2.353_363_435,
            2.131_846_786,
            2.015_048_373,
        ],
    )
}

/// Shorten the intervals of the estimates on an active linear constraint aᵀθ ≤ u (or ≥ l) on
/// the side the constraint blocks. The estimate cannot cross the constraint, but it can move
/// along it: with d = Σa, a parameter with dⱼ > 0 moves toward the constraint as it increases,
/// so at an active upper side its upper end becomes value + t₀.₉₅·√(Σⱼⱼ − dⱼ²/aᵀΣa) (its sd
/// along the constraint surface) while its lower end stays value − t·se; dⱼ < 0 shortens the
/// lower end instead; the reverse at an active lower side. For a one-parameter row this ends
/// at the value, as at a bound. An estimate already one-sided (at a bound), without a standard
/// error or with dⱼ = 0 is left as it is.
pub fn constrain_intervals(
    estimates: &mut [Estimate],
    rows: &[crate::qp::Row],
    x: &[f64],
    dof: usize,
    covariance: &[Vec<f64>],
) {
    use soilbin_model::fit_record::OneSided;
    let t = t95(dof);
    let k = estimates.len();
    for r in rows {
        let (at_lower, at_upper) = crate::qp::row_activity(r, x);
        if !at_upper && !at_lower {
            continue;
        }
        let a: Vec<f64> = (0..k)
            .map(|j| r.coefs.get(j).copied().unwrap_or(0.0))
            .collect();
        let cov = |i: usize, j: usize| {
            covariance
                .get(i)
                .and_then(|r| r.get(j))
                .copied()
                .unwrap_or(0.0)
        };
        let d: Vec<f64> = (0..k)
            .map(|i| (0..k).map(|j| cov(i, j) * a[j]).sum())
            .collect();
        let q: f64 = (0..k).map(|i| a[i] * d[i]).sum();
        if !(q > 0.0 && q.is_finite()) {
            continue;
        }
        let name = r.name.split(" at ").next().unwrap_or(&r.name).to_string();
        for (j, e) in estimates.iter_mut().enumerate() {
            let (Some(se), None) = (e.std_err, &e.one_sided) else {
                continue;
            };
            if a[j] == 0.0 || d[j] == 0.0 {
                continue;
            }
            let along = (cov(j, j) - d[j] * d[j] / q).max(0.0).sqrt();
            let (lo, hi) = e.ci95.unwrap_or((e.value - t * se, e.value + t * se));
            // Blocked above: moving up moves toward the active upper side (d > 0), or toward
            // the active lower side from above (d < 0).
            if (d[j] > 0.0) == at_upper {
                e.ci95 = Some((lo, (e.value + t * along).min(hi)));
                e.one_sided = Some(OneSided::BlockedAbove(name.clone()));
            } else {
                e.ci95 = Some(((e.value - t * along).max(lo), hi));
                e.one_sided = Some(OneSided::BlockedBelow(name.clone()));
            }
        }
    }
}

/// Quantile of the standard normal distribution at probability `p` in (0, 1) (Acklam's
/// rational approximation: relative error below 1.2e-9); ±∞ at 0 and 1, NaN outside.
pub fn normal_quantile(p: f64) -> f64 {
    if !(0.0..=1.0).contains(&p) {
        return f64::NAN;
    }
    if p == 0.0 {
        return f64::NEG_INFINITY;
    }
    if p == 1.0 {
        return f64::INFINITY;
    }
    const A: [f64; 6] = [
        -3.969_683_028_665_376e1,
        2.209_460_984_245_205e2,
        -2.759_285_104_469_687e2,
        1.383_577_518_672_69e2,
        -3.066_479_806_614_716e1,
        2.506_628_277_459_239,
    ];
    const B: [f64; 5] = [
        -5.447_609_879_822_406e1,
        1.615_858_368_580_409e2,
        -1.556_989_798_598_866e2,
        6.680_131_188_771_972e1,
        -1.328_068_155_288_572e1,
    ];
    const C: [f64; 6] = [
        -7.784_894_002_430_293e-3,
        -3.223_964_580_411_365e-1,
        -2.400_758_277_161_838,
        -2.549_732_539_343_734,
        4.374_664_141_464_968,
        2.938_163_982_698_783,
    ];
    const D: [f64; 4] = [
        7.784_695_709_041_462e-3,
        3.224_671_290_700_398e-1,
        2.445_134_137_142_996,
        3.754_408_661_907_416,
    ];
    let low = 0.02425;
    if p < low {
        let q = (-2.0 * p.ln()).sqrt();
        (((((C[0] * q + C[1]) * q + C[2]) * q + C[3]) * q + C[4]) * q + C[5])
            / ((((D[0] * q + D[1]) * q + D[2]) * q + D[3]) * q + 1.0)
    } else if p <= 1.0 - low {
        let q = p - 0.5;
        let r = q * q;
        (((((A[0] * r + A[1]) * r + A[2]) * r + A[3]) * r + A[4]) * r + A[5]) * q
            / (((((B[0] * r + B[1]) * r + B[2]) * r + B[3]) * r + B[4]) * r + 1.0)
    } else {
        let q = (-2.0 * (1.0 - p).ln()).sqrt();
        -(((((C[0] * q + C[1]) * q + C[2]) * q + C[3]) * q + C[4]) * q + C[5])
            / ((((D[0] * q + D[1]) * q + D[2]) * q + D[3]) * q + 1.0)
    }
}

/// ln Γ(x) for x > 0 (Lanczos, g = 7, nine terms: relative error below 1e-13).
pub fn ln_gamma(x: f64) -> f64 {
    const G: [f64; 9] = [
        0.999_999_999_999_809_9,
        676.520_368_121_885_1,
        -1_259.139_216_722_402_8,
        771.323_428_777_653_1,
        -176.615_029_162_140_6,
        12.507_343_278_686_905,
        -0.138_571_095_265_720_12,
        9.984_369_578_019_572e-6,
        1.505_632_735_149_311_6e-7,
    ];
    if x < 0.5 {
        // Reflection: Γ(x)Γ(1 − x) = π / sin(πx).
        return (std::f64::consts::PI / (std::f64::consts::PI * x).sin()).ln() - ln_gamma(1.0 - x);
    }
    let x = x - 1.0;
    let t = x + 7.5;
    let sum: f64 = G[0] + (1..9).map(|i| G[i] / (x + i as f64)).sum::<f64>();
    0.5 * (2.0 * std::f64::consts::PI).ln() + (x + 0.5) * t.ln() - t + sum.ln()
}

/// P(χ²_dof > x): the regularized upper incomplete gamma Q(dof/2, x/2), by its series below
/// a + 1 and Lentz's continued fraction above (Numerical Recipes §6.2); 1 at x ≤ 0 or NaN
/// (no evidence), 0 at x = ∞.
pub fn chi2_sf(x: f64, dof: usize) -> f64 {
    if x.is_nan() || x <= 0.0 || dof == 0 {
        return 1.0;
    }
    if x == f64::INFINITY {
        return 0.0;
    }
    let a = dof as f64 / 2.0;
    let x = x / 2.0;
    let lead = -x + a * x.ln() - ln_gamma(a);
    if x < a + 1.0 {
        let (mut term, mut sum, mut ap) = (1.0 / a, 1.0 / a, a);
        for _ in 0..500 {
            ap += 1.0;
            term *= x / ap;
            sum += term;
            if term.abs() < sum.abs() * 1e-15 {
                break;
            }
        }
        (1.0 - sum * lead.exp()).clamp(0.0, 1.0)
    } else {
        let tiny = 1e-300;
        let mut b = x + 1.0 - a;
        let mut c = 1.0 / tiny;
        let mut d = 1.0 / b;
        let mut h = d;
        for i in 1..500 {
            let an = -(i as f64) * (i as f64 - a);
            b += 2.0;
            d = an * d + b;
            if d.abs() < tiny {
                d = tiny;
            }
            c = b + an / c;
            if c.abs() < tiny {
                c = tiny;
            }
            d = 1.0 / d;
            let del = d * c;
            h *= del;
            if (del - 1.0).abs() < 1e-15 {
                break;
            }
        }
        (lead.exp() * h).clamp(0.0, 1.0)
    }
}

/// The interval value ± t·se, cut to the parameter's bounds (a value outside them is not a
/// model the constructors accept).
pub fn interval(value: f64, se: f64, t: f64, b: &VarBound) -> (f64, f64) {
    ((value - t * se).max(b.lower), (value + t * se).min(b.upper))
}

/// Whether `x` sits on (or within a relative 1e-6 of) a bound.
pub fn at_bound(x: f64, b: &VarBound) -> bool {
    let tol = 1e-6 * x.abs().max((b.upper - b.lower).abs().min(1.0)).max(1e-12);
    (b.lower.is_finite() && x - b.lower <= tol) || (b.upper.is_finite() && b.upper - x <= tol)
}

/// Statistics of a solution: `jacobian` and `residuals` at `x`; `sst` the total sum of squares
/// of the (weighted) observations around their means, for R².
#[allow(clippy::too_many_arguments)]
pub fn analyze(
    names: &[String],
    x: &[f64],
    bounds: &[VarBound],
    jacobian: &[Vec<f64>],
    residuals: &[f64],
    sst: f64,
    status: SolverStatus,
    iterations: u32,
) -> Analysis {
    analyze_with_priors(
        names,
        x,
        bounds,
        jacobian,
        residuals,
        residuals.len(),
        sst,
        status,
        iterations,
    )
}

/// [`analyze`] of a problem whose first `data_rows` residuals are data and the rest prior
/// rows (a Gaussian prior on a parameter as a pseudo-observation): the covariance comes from
/// every row (the posterior's), the statistics (points, χ², AIC, AICc, BIC, R²) from the data
/// rows only, so they compare with those of a problem without priors.
#[allow(clippy::too_many_arguments)]
pub fn analyze_with_priors(
    names: &[String],
    x: &[f64],
    bounds: &[VarBound],
    jacobian: &[Vec<f64>],
    residuals: &[f64],
    data_rows: usize,
    sst: f64,
    status: SolverStatus,
    iterations: u32,
) -> Analysis {
    let k = x.len();
    let data_rows = data_rows.min(residuals.len());
    let m = data_rows;
    let ssr: f64 = residuals[..data_rows].iter().map(|r| r * r).sum();
    let at: Vec<bool> = (0..k).map(|j| at_bound(x[j], &bounds[j])).collect();

    // Identifiability over the parameters off their bounds: scaled JᵀJ eigen-directions.
    let free: Vec<usize> = (0..k).filter(|&j| !at[j]).collect();
    let full = gram(jacobian, k);
    let norms: Vec<f64> = (0..k).map(|j| full[j][j].sqrt()).collect();
    let mut identifiable = vec![true; k];
    let mut keep: Vec<usize> = Vec::new();
    for &j in &free {
        if norms[j] > 0.0 && norms[j].is_finite() {
            keep.push(j);
        } else {
            identifiable[j] = false;
        }
    }
    // Drop the parameters that dominate near-null directions, one at a time.
    loop {
        if keep.is_empty() {
            break;
        }
        let sub: Mat = keep
            .iter()
            .map(|&a| {
                keep.iter()
                    .map(|&b| full[a][b] / (norms[a] * norms[b]))
                    .collect()
            })
            .collect();
        let (w, v) = sym_eigen(&sub);
        let wmax = w[0].max(f64::MIN_POSITIVE);
        let last = w.len() - 1;
        if w[last] > RCOND * wmax {
            break;
        }
        // The parameter with the largest weight in the weakest direction.
        let worst = (0..keep.len())
            .max_by(|&a, &b| v[a][last].abs().total_cmp(&v[b][last].abs()))
            .unwrap_or(0);
        identifiable[keep[worst]] = false;
        keep.remove(worst);
    }

    let dof = m.saturating_sub(free.len());
    let s2 = if dof > 0 { ssr / dof as f64 } else { f64::NAN };
    let mut cov = vec![vec![0.0; k]; k];
    if !keep.is_empty() && s2.is_finite() {
        let sub: Mat = keep
            .iter()
            .map(|&a| {
                keep.iter()
                    .map(|&b| full[a][b] / (norms[a] * norms[b]))
                    .collect()
            })
            .collect();
        let (w, v) = sym_eigen(&sub);
        for (ia, &a) in keep.iter().enumerate() {
            for (ib, &b) in keep.iter().enumerate() {
                let mut s = 0.0;
                for kk in 0..w.len() {
                    if w[kk] > 0.0 {
                        s += v[ia][kk] * v[ib][kk] / w[kk];
                    }
                }
                cov[a][b] = s2 * s / (norms[a] * norms[b]);
            }
        }
    }
    let t = t975(dof);
    let mut estimates: Vec<Estimate> = (0..k)
        .map(|j| {
            let has = keep.contains(&j) && cov[j][j] > 0.0 && cov[j][j].is_finite();
            let se = has.then(|| cov[j][j].sqrt());
            Estimate {
                name: names[j].clone(),
                value: x[j],
                std_err: se,
                ci95: se.map(|se| interval(x[j], se, t, &bounds[j])),
                at_bound: at[j],
                identifiable: !at[j] && identifiable[j] || at[j] && norms[j] > 0.0,
                one_sided: None,
            }
        })
        .collect();
    // A value at a bound: a one-sided interval from the bound, its se from the Jacobian with
    // that bound released (the free parameters and it), when the design informs it.
    if s2.is_finite() {
        let t1 = t95(dof);
        for j in 0..k {
            if !(at[j] && norms[j] > 0.0 && norms[j].is_finite()) {
                continue;
            }
            let mut set = keep.clone();
            set.push(j);
            let sub: Mat = set
                .iter()
                .map(|&a| {
                    set.iter()
                        .map(|&b| full[a][b] / (norms[a] * norms[b]))
                        .collect()
                })
                .collect();
            let (w, v) = sym_eigen(&sub);
            let wmax = w[0].max(f64::MIN_POSITIVE);
            if w[w.len() - 1] <= RCOND * wmax {
                continue; // released, it is not identifiable: no interval
            }
            let last = set.len() - 1;
            let var: f64 = (0..w.len())
                .map(|kk| v[last][kk] * v[last][kk] / w[kk])
                .sum();
            let se = (s2 * var).sqrt() / norms[j];
            if !(se.is_finite() && se > 0.0) {
                continue;
            }
            let b = &bounds[j];
            let at_lower = b.lower.is_finite() && (x[j] - b.lower).abs() <= (b.upper - x[j]).abs();
            let e = &mut estimates[j];
            if at_lower {
                e.ci95 = Some((x[j], (x[j] + t1 * se).min(b.upper)));
                e.one_sided = Some(soilbin_model::fit_record::OneSided::AtLowerBound);
            } else {
                e.ci95 = Some(((x[j] - t1 * se).max(b.lower), x[j]));
                e.one_sided = Some(soilbin_model::fit_record::OneSided::AtUpperBound);
            }
        }
    }
    let mut corr = vec![vec![0.0; k]; k];
    for a in 0..k {
        for b in 0..k {
            if estimates[a].std_err.is_some() && estimates[b].std_err.is_some() {
                corr[a][b] = cov[a][b] / (cov[a][a] * cov[b][b]).sqrt();
            }
        }
    }
    let kf = free.len();
    let mf = m as f64;
    let kf_f = kf as f64;
    let ll = if ssr > 0.0 && m > 0 {
        mf * (ssr / mf).ln()
    } else {
        f64::NEG_INFINITY
    };
    let aic = ll + 2.0 * kf_f;
    let aicc = if m > kf + 1 {
        aic + 2.0 * kf_f * (kf_f + 1.0) / (mf - kf_f - 1.0)
    } else {
        f64::INFINITY
    };
    let bic = ll + kf_f * mf.max(1.0).ln();
    let stats = FitStats {
        points: m,
        parameters: kf,
        residual_norm: ssr.sqrt(),
        reduced_chi2: s2,
        aic,
        aicc,
        bic,
        r2: if sst > 0.0 { 1.0 - ssr / sst } else { f64::NAN },
        status,
        iterations,
    };
    Analysis {
        estimates,
        covariance: cov,
        correlation: corr,
        stats,
    }
}

/// Total sum of squares of `y` around the mean of each group (`group[i]` labels y[i]).
pub fn grouped_sst(y: &[f64], group: &[usize]) -> f64 {
    let g = group.iter().copied().max().map_or(0, |g| g + 1);
    let mut sum = vec![0.0; g];
    let mut cnt = vec![0usize; g];
    for (&v, &gi) in y.iter().zip(group) {
        sum[gi] += v;
        cnt[gi] += 1;
    }
    y.iter()
        .zip(group)
        .map(|(&v, &gi)| {
            let mean = sum[gi] / cnt[gi] as f64;
            (v - mean) * (v - mean)
        })
        .sum()
}

#[cfg(test)]
mod normal_quantile_tests {
    use super::normal_quantile;

    #[test]
    fn normal_quantiles_match_the_tables() {
        // Abramowitz & Stegun table 26.1 / any statistics table.
        for (p, z) in [
            (0.975, 1.959_963_984_540_054),
            (0.95, 1.644_853_626_951_472),
            (0.995, 2.575_829_303_548_901),
            (0.5, 0.0),
            (0.025, -1.959_963_984_540_054),
            (0.001, -3.090_232_306_167_813),
        ] {
            let q = normal_quantile(p);
            assert!((q - z).abs() < 1e-6, "p = {p}: {q} vs {z}");
        }
        assert!(normal_quantile(1.5).is_nan());
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn t_quantile_matches_tables() {
        // Tabulated t(0.975): 6 → 2.447, 10 → 2.228, 30 → 2.042, 120 → 1.980.
        for (dof, t) in [(6, 2.447), (10, 2.228), (30, 2.042), (120, 1.980)] {
            assert!((t975(dof) - t).abs() < 2e-3, "{dof}: {}", t975(dof));
        }
    }

    #[test]
    fn straight_line_errors_match_the_textbook_formula() {
        // y = a + b t: se(b) = s / √Σ(t − t̄)², se(a) = s √(1/n + t̄²/Σ(t − t̄)²).
        let t: Vec<f64> = (0..12).map(|i| i as f64).collect();
        let noise = [
            0.3, -0.2, 0.1, 0.05, -0.4, 0.2, 0.0, -0.1, 0.25, -0.15, 0.1, -0.05,
        ];
        let y: Vec<f64> = t
            .iter()
            .zip(noise)
            .map(|(t, e)| 1.0 + 2.0 * t + e)
            .collect();
        let n = t.len() as f64;
        let tm = t.iter().sum::<f64>() / n;
        let ym = y.iter().sum::<f64>() / n;
        let sxx: f64 = t.iter().map(|t| (t - tm) * (t - tm)).sum();
        let sxy: f64 = t.iter().zip(&y).map(|(t, y)| (t - tm) * (y - ym)).sum();
        let b = sxy / sxx;
        let a = ym - b * tm;
        let r: Vec<f64> = t.iter().zip(&y).map(|(t, y)| a + b * t - y).collect();
        let s2 = r.iter().map(|r| r * r).sum::<f64>() / (n - 2.0);
        let j: Mat = t.iter().map(|&t| vec![1.0, t]).collect();
        let names = vec!["a".to_string(), "b".to_string()];
        let free = [VarBound::closed(f64::NEG_INFINITY, f64::INFINITY); 2];
        let sst = grouped_sst(&y, &[0; 12]);
        let an = analyze(&names, &[a, b], &free, &j, &r, sst, SolverStatus::Solved, 1);
        let se_b = (s2 / sxx).sqrt();
        let se_a = (s2 * (1.0 / n + tm * tm / sxx)).sqrt();
        assert!((an.estimates[1].std_err.unwrap() - se_b).abs() < 1e-9 * se_b);
        assert!((an.estimates[0].std_err.unwrap() - se_a).abs() < 1e-9 * se_a);
        let corr = -tm / (tm * tm + sxx / n).sqrt();
        assert!((an.correlation[0][1] - corr).abs() < 1e-9);
        assert_eq!(an.stats.points, 12);
        assert_eq!(an.stats.parameters, 2);
        assert!(an.stats.r2 > 0.99 && an.stats.r2 < 1.0);
        // BIC penalizes more than AIC for n = 12 > e².
        assert!(an.stats.bic > an.stats.aic && an.stats.aicc > an.stats.aic);
    }

    #[test]
    fn collinear_columns_are_flagged_not_identifiable() {
        // Second and third columns identical: only their sum is determined.
        let j: Mat = (0..10).map(|i| vec![1.0, i as f64, i as f64]).collect();
        let r: Vec<f64> = (0..10).map(|i| 0.1 * ((i % 3) as f64 - 1.0)).collect();
        let names: Vec<String> = ["a", "b", "c"].iter().map(|s| s.to_string()).collect();
        let free = [VarBound::closed(f64::NEG_INFINITY, f64::INFINITY); 3];
        let an = analyze(
            &names,
            &[0.0, 1.0, 1.0],
            &free,
            &j,
            &r,
            1.0,
            SolverStatus::Solved,
            1,
        );
        let bad: Vec<bool> = an.estimates.iter().map(|e| e.identifiable).collect();
        assert!(bad[0]);
        assert_eq!(bad.iter().filter(|b| !**b).count(), 1, "{bad:?}");
        // A zero column is not identifiable either.
        let j: Mat = (0..10).map(|i| vec![1.0, i as f64, 0.0]).collect();
        let an = analyze(
            &names,
            &[0.0, 1.0, 1.0],
            &free,
            &j,
            &r,
            1.0,
            SolverStatus::Solved,
            1,
        );
        assert!(!an.estimates[2].identifiable && an.estimates[2].std_err.is_none());
        assert!(an.estimates[1].std_err.is_some());
    }

    #[test]
    fn a_value_at_a_bound_gets_a_one_sided_interval_from_it() {
        use soilbin_model::fit_record::OneSided;
        // y = a + b·x with b held at its upper bound 1 and a free; the released se of b is the
        // ordinary least-squares se of the slope at these residuals: s/√Σ(x − x̄)².
        let xs: Vec<f64> = (0..10).map(f64::from).collect();
        let j: Mat = xs.iter().map(|&x| vec![1.0, x]).collect();
        let r: Vec<f64> = (0..10)
            .map(|i| if i % 2 == 0 { 0.1 } else { -0.1 })
            .collect();
        let names: Vec<String> = ["a", "b"].iter().map(|s| s.to_string()).collect();
        let b = [
            VarBound::closed(f64::NEG_INFINITY, f64::INFINITY),
            VarBound::closed(-1.0, 1.0),
        ];
        let an = analyze(
            &names,
            &[0.5, 1.0],
            &b,
            &j,
            &r,
            1.0,
            SolverStatus::Solved,
            1,
        );
        let e = &an.estimates[1];
        assert!(e.at_bound && e.std_err.is_none());
        assert_eq!(e.one_sided, Some(OneSided::AtUpperBound));
        let s2 = 0.1f64 * 0.1 * 10.0 / 9.0; // one free parameter: 9 degrees of freedom
        let sxx: f64 = xs.iter().map(|x| (x - 4.5) * (x - 4.5)).sum();
        let se = (s2 / sxx).sqrt();
        let (lo, hi) = e.ci95.unwrap();
        assert_eq!(hi, 1.0);
        assert!((lo - (1.0 - t95(9) * se)).abs() < 1e-12, "{lo}");
        // t95 against the tabulated one-sided quantile (9 dof: 1.833113).
        assert!((t95(9) - 1.833_113).abs() < 2e-3);
        assert!((t95(1000) - 1.646_379).abs() < 1e-4);
    }

    #[test]
    fn an_active_constraint_shortens_its_parameters_intervals_on_the_blocked_side() {
        use soilbin_model::fit_record::OneSided;
        let mk = |name: &str, v: f64| Estimate {
            name: name.into(),
            value: v,
            std_err: Some(0.1),
            ci95: Some((v - 0.2, v + 0.2)),
            at_bound: false,
            identifiable: true,
            one_sided: None,
        };
        let rows = vec![crate::qp::Row {
            name: "a0 + a1 <= 1".into(),
            coefs: vec![1.0, 1.0, 0.0],
            lower: 0.0,
            upper: 1.0,
        }];
        let t = t95(20);
        // Independent a0, a1 (Σ = 0.01 I): along a0 + a1 = 1 each moves with sd
        // √(0.01 − 0.01²/0.02) = 0.1/√2, so the upper ends shorten to value + t·0.0707.
        let cov = vec![
            vec![0.01, 0.0, 0.0],
            vec![0.0, 0.01, 0.0],
            vec![0.0, 0.0, 0.01],
        ];
        let mut est = vec![mk("a0", 0.3), mk("a1", 0.7), mk("c", 2.0)];
        constrain_intervals(&mut est, &rows, &[0.3, 0.7, 2.0], 20, &cov);
        let along = 0.1 / 2f64.sqrt();
        let (lo, hi) = est[0].ci95.unwrap();
        assert!((lo - 0.1).abs() < 1e-12 && (hi - (0.3 + t * along)).abs() < 1e-12);
        assert_eq!(
            est[0].one_sided,
            Some(OneSided::BlockedAbove("a0 + a1 <= 1".into()))
        );
        assert!((est[1].ci95.unwrap().1 - (0.7 + t * along)).abs() < 1e-12);
        // A feasible truth along the constraint (a0 = 0.35, a1 = 0.65) stays inside both.
        assert!(est[0].ci95.unwrap().1 > 0.35 && est[1].ci95.unwrap().0 < 0.65);
        // Not in the constraint: untouched.
        assert_eq!(est[2].ci95, Some((1.8, 2.2)));
        assert_eq!(est[2].one_sided, None);
        // Strongly anti-correlated a0, a1 (d₀ < 0): a0's lower end is the one that shortens.
        let cov = vec![
            vec![0.01, -0.015, 0.0],
            vec![-0.015, 0.04, 0.0],
            vec![0.0, 0.0, 0.01],
        ];
        let mut est = vec![mk("a0", 0.3), mk("a1", 0.7), mk("c", 2.0)];
        constrain_intervals(&mut est, &rows, &[0.3, 0.7, 2.0], 20, &cov);
        assert_eq!(
            est[0].one_sided,
            Some(OneSided::BlockedBelow("a0 + a1 <= 1".into()))
        );
        assert_eq!(est[0].ci95.unwrap().1, 0.5);
        // A row at its upper bound with one parameter ends at the value.
        let one = vec![crate::qp::Row {
            name: "b <= 1".into(),
            coefs: vec![1.0],
            lower: f64::NEG_INFINITY,
            upper: 1.0,
        }];
        let mut est = vec![mk("b", 1.0)];
        constrain_intervals(&mut est, &one, &[1.0], 20, &[vec![0.01]]);
        let (lo, hi) = est[0].ci95.unwrap();
        assert!((lo - 0.8).abs() < 1e-12 && hi == 1.0, "{lo} {hi}");
        // Inactive: untouched.
        let mut est = vec![mk("a0", 0.2), mk("a1", 0.3)];
        constrain_intervals(&mut est, &rows[..], &[0.2, 0.3, 0.0], 20, &cov);
        assert!(est.iter().all(|e| e.one_sided.is_none()));
    }

    #[test]
    fn parameter_at_its_bound_is_flagged_and_gets_no_symmetric_interval() {
        let j: Mat = (0..10).map(|i| vec![1.0, i as f64]).collect();
        let r = vec![0.01; 10];
        let names: Vec<String> = ["a", "b"].iter().map(|s| s.to_string()).collect();
        let b = [
            VarBound::closed(0.0, 1.0),
            VarBound::closed(f64::NEG_INFINITY, f64::INFINITY),
        ];
        let an = analyze(
            &names,
            &[1.0, 2.0],
            &b,
            &j,
            &r,
            1.0,
            SolverStatus::Solved,
            1,
        );
        assert!(an.estimates[0].at_bound && an.estimates[0].std_err.is_none());
        // a = 1 sits on its upper bound: a one-sided interval up to it.
        assert_eq!(an.estimates[0].ci95.map(|c| c.1), Some(1.0));
        assert_eq!(
            an.estimates[0].one_sided,
            Some(soilbin_model::fit_record::OneSided::AtUpperBound)
        );
        assert!(!an.estimates[1].at_bound && an.estimates[1].ci95.is_some());
        assert_eq!(an.stats.parameters, 1);
        // An interval never leaves the bounds.
        let b = VarBound::closed(0.0, 1.0);
        assert_eq!(interval(0.05, 0.1, 2.0, &b), (0.0, 0.25));
        assert_eq!(interval(0.95, 0.1, 2.0, &b).1, 1.0);
    }

    #[test]
    fn chi2_tail_matches_published_critical_values() {
        // (x, dof, P(χ² > x)) from standard tables; dof 2 has the closed form exp(−x/2).
        for (x, dof, p) in [
            (3.841_458_8, 1, 0.05),
            (10.827_566, 1, 0.001),
            (5.991_464_5, 2, 0.05),
            (13.815_511, 2, 0.001),
            (7.814_727_9, 3, 0.05),
            (18.307_038, 10, 0.05),
            (0.454_936_4, 1, 0.5),
        ] {
            let got = chi2_sf(x, dof);
            assert!(
                (got - p).abs() < 1e-6 * p.max(1e-3),
                "χ²({dof}) > {x}: {got} vs {p}"
            );
        }
        for x in [0.1, 1.0, 4.0, 30.0] {
            assert!((chi2_sf(x, 2) - (-x / 2.0f64).exp()).abs() < 1e-12);
        }
        assert_eq!(chi2_sf(0.0, 3), 1.0);
        assert_eq!(chi2_sf(f64::INFINITY, 3), 0.0);
        assert_eq!(chi2_sf(f64::NAN, 1), 1.0);
        assert!(chi2_sf(2000.0, 1) < 1e-300);
        assert!((ln_gamma(5.0) - 24f64.ln()).abs() < 1e-12);
        assert!((ln_gamma(0.5) - std::f64::consts::PI.sqrt().ln()).abs() < 1e-12);
    }
}
