//! Allocation-free Cholesky factorisation and solves for the small (`n ≤ ~10`) SPD matrices of
//! the control step and the planner: the metric `W(x)` at each geodesic quadrature node
//! (theory.md §4.6, §9) and `Q_uu + ρI` in ALTRO's backward pass (theory.md §8.1). The large GP
//! Gram matrices go through LAPACK instead ([`super::lapack`]).

use nalgebra::DMatrix;

/// Factors the symmetric positive definite `a` into its lower Cholesky factor in place (the
/// strict upper triangle is neither read nor written). Returns `false` when a pivot is not
/// positive and finite (the matrix is not numerically positive definite).
pub fn small_cholesky(a: &mut DMatrix<f64>) -> bool {
    let n = a.nrows();
    for j in 0..n {
        let mut d = a[(j, j)];
        for k in 0..j {
            d -= a[(j, k)] * a[(j, k)];
        }
        if !(d > 0.0 && d.is_finite()) {
            return false;
        }
        let d = d.sqrt();
        a[(j, j)] = d;
        for i in j + 1..n {
            let mut s = a[(i, j)];
            for k in 0..j {
                s -= a[(i, k)] * a[(j, k)];
            }
            a[(i, j)] = s / d;
        }
    }
    true
}

/// Solves `LLᵀ y = v` in place, with `l` from [`small_cholesky`].
pub fn small_cholesky_solve(l: &DMatrix<f64>, v: &mut [f64]) {
    let n = l.nrows();
    for i in 0..n {
        let mut s = v[i];
        for k in 0..i {
            s -= l[(i, k)] * v[k];
        }
        v[i] = s / l[(i, i)];
    }
    for i in (0..n).rev() {
        let mut s = v[i];
        for k in i + 1..n {
            s -= l[(k, i)] * v[k];
        }
        v[i] = s / l[(i, i)];
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn factorises_solves_and_rejects_indefinite_matrices() {
        let a = DMatrix::from_row_slice(3, 3, &[4.0, 1.0, 0.5, 1.0, 3.0, 0.2, 0.5, 0.2, 2.0]);
        let mut l = a.clone();
        assert!(small_cholesky(&mut l));
        let lower = l.lower_triangle();
        assert!((&lower * lower.transpose() - &a).amax() < 1e-12);
        let mut v = [1.0, -2.0, 0.5];
        small_cholesky_solve(&l, &mut v);
        let back = &a * nalgebra::DVector::from_column_slice(&v);
        assert!(
            (back[0] - 1.0).abs() < 1e-12
                && (back[1] + 2.0).abs() < 1e-12
                && (back[2] - 0.5).abs() < 1e-12
        );
        let mut bad = DMatrix::from_row_slice(2, 2, &[1.0, 2.0, 2.0, 1.0]);
        assert!(!small_cholesky(&mut bad));
        let mut nan = DMatrix::from_row_slice(1, 1, &[f64::NAN]);
        assert!(!small_cholesky(&mut nan));
    }
}
