//! Small statistics and linear algebra of the discovery: means, Welch's t, Spearman's rank
//! correlation, Gram-Schmidt and principal angles between two column spaces.

/// Mean of `v` (NaN when empty).
pub fn mean(v: &[f64]) -> f64 {
    v.iter().sum::<f64>() / v.len() as f64
}

/// Sample variance (n − 1), 0 for fewer than two values.
pub fn variance(v: &[f64]) -> f64 {
    if v.len() < 2 {
        return 0.0;
    }
    let m = mean(v);
    v.iter().map(|x| (x - m) * (x - m)).sum::<f64>() / (v.len() - 1) as f64
}

/// Welch's t of mean(a) − mean(b); 0 when either side has fewer than two values or both
/// spreads vanish with equal means. A difference with no spread at all is given a large but
/// finite t (1e6), so sorting and JSON stay well defined.
pub fn welch_t(a: &[f64], b: &[f64]) -> f64 {
    if a.len() < 2 || b.len() < 2 {
        return 0.0;
    }
    let d = mean(a) - mean(b);
    let se2 = variance(a) / a.len() as f64 + variance(b) / b.len() as f64;
    if se2 > 0.0 {
        d / se2.sqrt()
    } else if d == 0.0 {
        0.0
    } else {
        1e6 * d.signum()
    }
}

/// Ranks (1-based, ties get their mean rank).
fn ranks(v: &[f64]) -> Vec<f64> {
    let mut idx: Vec<usize> = (0..v.len()).collect();
    idx.sort_by(|&a, &b| v[a].total_cmp(&v[b]));
    let mut r = vec![0.0; v.len()];
    let mut i = 0;
    while i < idx.len() {
        let mut j = i;
        while j + 1 < idx.len() && v[idx[j + 1]] == v[idx[i]] {
            j += 1;
        }
        let rank = 0.5 * (i + j) as f64 + 1.0;
        for &k in &idx[i..=j] {
            r[k] = rank;
        }
        i = j + 1;
    }
    r
}

/// Pearson correlation; 0 when either side has no spread.
pub fn pearson(x: &[f64], y: &[f64]) -> f64 {
    let (mx, my) = (mean(x), mean(y));
    let (mut sxy, mut sxx, mut syy) = (0.0, 0.0, 0.0);
    for (a, b) in x.iter().zip(y) {
        sxy += (a - mx) * (b - my);
        sxx += (a - mx) * (a - mx);
        syy += (b - my) * (b - my);
    }
    if sxx > 0.0 && syy > 0.0 {
        sxy / (sxx * syy).sqrt()
    } else {
        0.0
    }
}

/// Spearman's rank correlation ρ.
pub fn spearman(x: &[f64], y: &[f64]) -> f64 {
    pearson(&ranks(x), &ranks(y))
}

/// t of a correlation r on n pairs: r·√((n − 2)/(1 − r²)) (large but finite at |r| = 1).
pub fn correlation_t(r: f64, n: usize) -> f64 {
    if n < 3 {
        return 0.0;
    }
    let d = (1.0 - r * r).max(1e-12);
    r * ((n - 2) as f64 / d).sqrt()
}

pub use soilbin_fit::linalg::{max_principal_cos, orthonormal_basis, project_out};

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;

    #[test]
    fn spearman_is_one_for_monotone_and_handles_ties() {
        let x = [1.0, 2.0, 3.0, 4.0, 5.0];
        let y = [1.0, 8.0, 27.0, 64.0, 125.0];
        assert!((spearman(&x, &y) - 1.0).abs() < 1e-12);
        assert!((spearman(&x, &[5.0, 4.0, 3.0, 2.0, 1.0]) + 1.0).abs() < 1e-12);
        assert_eq!(ranks(&[2.0, 1.0, 2.0]), vec![2.5, 1.0, 2.5]);
    }

    #[test]
    fn welch_t_matches_a_hand_computation() {
        // a: mean 2, var 1; b: mean 0, var 1; se = sqrt(1/3 + 1/3).
        let t = welch_t(&[1.0, 2.0, 3.0], &[-1.0, 0.0, 1.0]);
        assert!((t - 2.0 / (2.0f64 / 3.0).sqrt()).abs() < 1e-12);
        assert_eq!(welch_t(&[1.0], &[0.0, 1.0]), 0.0);
    }

    #[test]
    fn principal_angle_of_planes_and_lines() {
        let e = |i: usize| {
            let mut v = vec![0.0; 3];
            v[i] = 1.0;
            v
        };
        // The x-y plane and the line at 45° between y and z: cos = cos 45°.
        let line = orthonormal_basis(&[vec![0.0, 1.0, 1.0]], 1e-9);
        let c = max_principal_cos(&[e(0), e(1)], &line);
        assert!((c - std::f64::consts::FRAC_1_SQRT_2).abs() < 1e-10, "{c}");
        assert!((max_principal_cos(&[e(0)], &[e(0), e(2)]) - 1.0).abs() < 1e-12);
        assert!(max_principal_cos(&[e(0)], &[e(2)]).abs() < 1e-12);
        // Projecting out removes the shared part.
        let (rest, frac) = project_out(&[vec![1.0, 1.0, 0.0]], &[e(0)]);
        assert_eq!(rest[0], vec![0.0, 1.0, 0.0]);
        assert!((frac[0] - std::f64::consts::FRAC_1_SQRT_2).abs() < 1e-12);
        assert_eq!(
            orthonormal_basis(&[e(0), vec![2.0, 0.0, 0.0]], 1e-9).len(),
            1
        );
    }
}
