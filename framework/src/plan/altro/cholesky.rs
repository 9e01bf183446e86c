//! Column and vector solves with a factor of [`crate::numerics::small_cholesky`], for the
//! `m × m` matrix `Q_uu + ρI` of the backward pass (theory.md §8.1): a failed factorisation is the
//! signal to raise the regularisation `ρ`.

use nalgebra::{DMatrix, DVector};

use crate::numerics::small_cholesky_solve;

/// Solves `LLᵀ y = b` in place for column `col` of `b`.
pub(super) fn cholesky_solve_column(l: &DMatrix<f64>, b: &mut DMatrix<f64>, col: usize) {
    let n = b.nrows();
    small_cholesky_solve(l, &mut b.as_mut_slice()[col * n..(col + 1) * n]);
}

/// Solves `LLᵀ y = b` in place for a vector `b`.
pub(super) fn cholesky_solve_vector(l: &DMatrix<f64>, b: &mut DVector<f64>) {
    small_cholesky_solve(l, b.as_mut_slice());
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::numerics::small_cholesky;

    /// `LLᵀ` reproduces an SPD matrix, the solves invert it, and an indefinite one fails.
    #[test]
    fn factorises_solves_and_rejects_indefinite_matrices() {
        let a = DMatrix::from_row_slice(3, 3, &[4.0, 1.0, 0.5, 1.0, 3.0, 0.2, 0.5, 0.2, 2.0]);
        let mut l = a.clone();
        assert!(small_cholesky(&mut l));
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
        assert!(!small_cholesky(&mut indefinite));
    }
}
