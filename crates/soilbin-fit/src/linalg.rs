//! Small dense linear algebra for the fit's normal matrices (a few dozen columns at most).

/// A dense matrix stored row by row.
pub type Mat = Vec<Vec<f64>>;

/// JᵀJ of a row-major m × n matrix (full symmetric n × n).
pub fn gram(j: &[Vec<f64>], n: usize) -> Mat {
    let mut g = vec![vec![0.0; n]; n];
    for row in j {
        for a in 0..n {
            let ra = row[a];
            if ra == 0.0 {
                continue;
            }
            for b in a..n {
                g[a][b] += ra * row[b];
            }
        }
    }
    for a in 0..n {
        for b in 0..a {
            g[a][b] = g[b][a];
        }
    }
    g
}

/// Jᵀr.
pub fn gradient(j: &[Vec<f64>], r: &[f64], n: usize) -> Vec<f64> {
    let mut g = vec![0.0; n];
    for (row, &ri) in j.iter().zip(r) {
        for a in 0..n {
            g[a] += row[a] * ri;
        }
    }
    g
}

/// Eigen-decomposition of a symmetric matrix by cyclic Jacobi rotations: (eigenvalues,
/// eigenvectors as columns `v[row][k]`), eigenvalues in descending order.
pub fn sym_eigen(a: &Mat) -> (Vec<f64>, Mat) {
    let n = a.len();
    let mut m = a.clone();
    let mut v = vec![vec![0.0; n]; n];
    for (i, row) in v.iter_mut().enumerate() {
        row[i] = 1.0;
    }
    for _sweep in 0..100 {
        let off: f64 = (0..n)
            .flat_map(|i| (0..n).filter(move |&j| j != i).map(move |j| (i, j)))
            .map(|(i, j)| m[i][j] * m[i][j])
            .sum();
        let diag: f64 = (0..n).map(|i| m[i][i] * m[i][i]).sum();
        if off <= 1e-30 * diag.max(f64::MIN_POSITIVE) {
            break;
        }
        for p in 0..n {
            for q in p + 1..n {
                if m[p][q] == 0.0 {
                    continue;
                }
                let theta = (m[q][q] - m[p][p]) / (2.0 * m[p][q]);
                let t = theta.signum() / (theta.abs() + (theta * theta + 1.0).sqrt());
                let t = if theta == 0.0 { 1.0 } else { t };
                let c = 1.0 / (t * t + 1.0).sqrt();
                let s = t * c;
                for k in 0..n {
                    let mkp = m[k][p];
                    let mkq = m[k][q];
                    m[k][p] = c * mkp - s * mkq;
                    m[k][q] = s * mkp + c * mkq;
                }
                for k in 0..n {
                    let mpk = m[p][k];
                    let mqk = m[q][k];
                    m[p][k] = c * mpk - s * mqk;
                    m[q][k] = s * mpk + c * mqk;
                }
                for row in v.iter_mut() {
                    let vkp = row[p];
                    let vkq = row[q];
                    row[p] = c * vkp - s * vkq;
                    row[q] = s * vkp + c * vkq;
                }
            }
        }
    }
    let mut order: Vec<usize> = (0..n).collect();
    order.sort_by(|&a, &b| m[b][b].total_cmp(&m[a][a]));
    let vals = order.iter().map(|&k| m[k][k]).collect();
    let vecs = (0..n)
        .map(|i| order.iter().map(|&k| v[i][k]).collect())
        .collect();
    (vals, vecs)
}

/// Lower Cholesky factor of a symmetric positive semi-definite matrix (zero columns where a pivot
/// is not positive).
pub fn cholesky(a: &Mat) -> Mat {
    let n = a.len();
    let mut l = vec![vec![0.0; n]; n];
    for j in 0..n {
        let mut d = a[j][j];
        for k in 0..j {
            d -= l[j][k] * l[j][k];
        }
        if d <= 0.0 {
            continue;
        }
        let d = d.sqrt();
        l[j][j] = d;
        for i in j + 1..n {
            let mut s = a[i][j];
            for k in 0..j {
                s -= l[i][k] * l[j][k];
            }
            l[i][j] = s / d;
        }
    }
    l
}

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

fn norm(a: &[f64]) -> f64 {
    dot(a, a).sqrt()
}

/// Orthonormal basis of the span of `cols` by modified Gram-Schmidt (twice, for stability);
/// a column whose remaining norm is below `rel_tol` of its own norm adds nothing.
pub fn orthonormal_basis(cols: &[Vec<f64>], rel_tol: f64) -> Vec<Vec<f64>> {
    let mut basis: Vec<Vec<f64>> = Vec::new();
    for c in cols {
        let n0 = norm(c);
        if n0 == 0.0 || !n0.is_finite() {
            continue;
        }
        let mut v = c.clone();
        for _ in 0..2 {
            for q in &basis {
                let p = dot(&v, q);
                v.iter_mut().zip(q).for_each(|(x, y)| *x -= p * y);
            }
        }
        let n = norm(&v);
        if n > rel_tol * n0 {
            basis.push(v.iter().map(|x| x / n).collect());
        }
    }
    basis
}

/// `cols` with their components along the orthonormal `basis` removed, and the fraction of each
/// column's norm that remains.
pub fn project_out(cols: &[Vec<f64>], basis: &[Vec<f64>]) -> (Vec<Vec<f64>>, Vec<f64>) {
    cols.iter()
        .map(|c| {
            let n0 = norm(c);
            let mut v = c.clone();
            for q in basis {
                let p = dot(&v, q);
                v.iter_mut().zip(q).for_each(|(x, y)| *x -= p * y);
            }
            let frac = if n0 > 0.0 { norm(&v) / n0 } else { 0.0 };
            (v, frac)
        })
        .unzip()
}

/// Cosine of the smallest principal angle between the spans of two orthonormal bases: the
/// largest singular value of QaᵀQb (by power iteration on its Gram matrix; the bases here have
/// one to three columns).
pub fn max_principal_cos(qa: &[Vec<f64>], qb: &[Vec<f64>]) -> f64 {
    if qa.is_empty() || qb.is_empty() {
        return 0.0;
    }
    let m: Vec<Vec<f64>> = qa
        .iter()
        .map(|a| qb.iter().map(|b| dot(a, b)).collect())
        .collect();
    // G = MᵀM (kb × kb), symmetric positive semidefinite.
    let kb = qb.len();
    let g: Vec<Vec<f64>> = (0..kb)
        .map(|i| {
            (0..kb)
                .map(|j| m.iter().map(|row| row[i] * row[j]).sum())
                .collect()
        })
        .collect();
    let mut x = vec![1.0 / (kb as f64).sqrt(); kb];
    let mut lambda = 0.0;
    for _ in 0..200 {
        let y: Vec<f64> = g.iter().map(|row| dot(row, &x)).collect();
        let n = norm(&y);
        if n == 0.0 {
            return 0.0;
        }
        let next = n;
        x = y.iter().map(|v| v / n).collect();
        if (next - lambda).abs() <= 1e-14 * next {
            lambda = next;
            break;
        }
        lambda = next;
    }
    lambda.sqrt().min(1.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn eigen_reconstructs_the_matrix() {
        let a = vec![
            vec![4.0, 1.0, 0.5],
            vec![1.0, 3.0, -0.2],
            vec![0.5, -0.2, 1.0],
        ];
        let (w, v) = sym_eigen(&a);
        assert!(w[0] >= w[1] && w[1] >= w[2]);
        for i in 0..3 {
            for j in 0..3 {
                let r: f64 = (0..3).map(|k| v[i][k] * w[k] * v[j][k]).sum();
                assert!((r - a[i][j]).abs() < 1e-12, "{i},{j}: {r} vs {}", a[i][j]);
            }
        }
        // Trace is the sum of eigenvalues.
        assert!((w.iter().sum::<f64>() - 8.0).abs() < 1e-12);
    }

    #[test]
    fn cholesky_reconstructs_the_matrix() {
        let a = vec![vec![4.0, 2.0], vec![2.0, 3.0]];
        let l = cholesky(&a);
        for i in 0..2 {
            for j in 0..2 {
                let r: f64 = (0..2).map(|k| l[i][k] * l[j][k]).sum();
                assert!((r - a[i][j]).abs() < 1e-12);
            }
        }
    }
}
