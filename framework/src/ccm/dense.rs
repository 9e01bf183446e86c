//! Allocation-free small dense kernels for the control step: Cholesky `W = LLᵀ` of an `n × n`
//! metric and the solve `M v = W⁻¹ v` by forward and back substitution (theory.md §9, "Cost per
//! control step": one factorisation per quadrature node).

use nalgebra::DMatrix;

pub use crate::numerics::{small_cholesky as cholesky, small_cholesky_solve as cholesky_solve};

/// `dst += a · src` for matrices of equal shape.
pub fn add_scaled(dst: &mut DMatrix<f64>, a: f64, src: &DMatrix<f64>) {
    for (d, s) in dst.as_mut_slice().iter_mut().zip(src.as_slice()) {
        *d += a * s;
    }
}

/// `vᵀ A v` for a square `a`.
pub fn quadratic_form(a: &DMatrix<f64>, v: &[f64]) -> f64 {
    let n = a.nrows();
    let mut total = 0.0;
    for c in 0..n {
        let mut col = 0.0;
        for r in 0..n {
            col += a[(r, c)] * v[r];
        }
        total += col * v[c];
    }
    total
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::DVector;

    #[test]
    fn solve_inverts_a_random_spd_matrix() {
        let b = DMatrix::from_fn(5, 5, |i, j| ((i * 3 + j * 7) % 5) as f64 - 2.0);
        let a = &b * b.transpose() + DMatrix::identity(5, 5);
        let mut l = a.clone();
        assert!(cholesky(&mut l));
        let rhs = DVector::from_fn(5, |i, _| i as f64 - 1.5);
        let mut y = rhs.clone();
        cholesky_solve(&l, y.as_mut_slice());
        assert!((&a * &y - &rhs).amax() < 1e-12);
        assert!((quadratic_form(&a, rhs.as_slice()) - rhs.dot(&(&a * &rhs))).abs() < 1e-12);
        let mut bad = DMatrix::identity(2, 2);
        bad[(1, 1)] = -1.0;
        assert!(!cholesky(&mut bad));
    }
}
