//! Small dense Cholesky factorisation and solves on preallocated buffers, for the `m × m`
//! matrix `Q_uu + ρI` of the backward pass (math.md §8.1): a failed factorisation is the
//! signal to raise the regularisation `ρ`.

use nalgebra::{DMatrix, DVector};

/// In-place Cholesky `LLᵀ` of a small SPD matrix (lower triangle); false if not PD.
pub(super) fn cholesky(a: &mut DMatrix<f64>) -> bool {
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

/// Solves `LLᵀ y = b` in place for one column `b` of `cols`.
pub(super) fn cholesky_solve_column(l: &DMatrix<f64>, b: &mut DMatrix<f64>, col: usize) {
    let n = l.nrows();
    for i in 0..n {
        let mut s = b[(i, col)];
        for k in 0..i {
            s -= l[(i, k)] * b[(k, col)];
        }
        b[(i, col)] = s / l[(i, i)];
    }
    for i in (0..n).rev() {
        let mut s = b[(i, col)];
        for k in i + 1..n {
            s -= l[(k, i)] * b[(k, col)];
        }
        b[(i, col)] = s / l[(i, i)];
    }
}

/// Solves `LLᵀ y = b` in place for a vector `b`.
pub(super) fn cholesky_solve_vector(l: &DMatrix<f64>, b: &mut DVector<f64>) {
    let n = l.nrows();
    for i in 0..n {
        let mut s = b[i];
        for k in 0..i {
            s -= l[(i, k)] * b[k];
        }
        b[i] = s / l[(i, i)];
    }
    for i in (0..n).rev() {
        let mut s = b[i];
        for k in i + 1..n {
            s -= l[(k, i)] * b[k];
        }
        b[i] = s / l[(i, i)];
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `LLᵀ` reproduces an SPD matrix, the solves invert it, and an indefinite one fails.
    #[test]
    fn factorises_solves_and_rejects_indefinite_matrices() {
        let a = DMatrix::from_row_slice(3, 3, &[4.0, 1.0, 0.5, 1.0, 3.0, 0.2, 0.5, 0.2, 2.0]);
        let mut l = a.clone();
        assert!(cholesky(&mut l));
        let lower = l.lower_triangle();
        assert!((&lower * lower.transpose() - &a).amax() < 1e-12);
        let mut b = DVector::from_vec(vec![1.0, -2.0, 0.5]);
        let rhs = b.clone();
        cholesky_solve_vector(&l, &mut b);
        assert!((&a * &b - &rhs).amax() < 1e-12);
        let mut cols = DMatrix::from_row_slice(3, 2, &[1.0, 0.0, 0.0, 1.0, 2.0, -1.0]);
        let rhs = cols.clone();
        for c in 0..2 {
            cholesky_solve_column(&l, &mut cols, c);
        }
        assert!((&a * &cols - &rhs).amax() < 1e-12);
        let mut indefinite = DMatrix::from_row_slice(2, 2, &[1.0, 2.0, 2.0, 1.0]);
        assert!(!cholesky(&mut indefinite));
    }
}
