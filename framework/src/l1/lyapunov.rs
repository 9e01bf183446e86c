//! The Lyapunov equation `A_mᵀP + PA_m = −Q` of the L1 predictor (theory.md §5.5).
//!
//! Solved as the linear system `(I ⊗ A_mᵀ + A_mᵀ ⊗ I) vec(P) = −vec(Q)` by LU (`n ≤ 6` here,
//! so the `n² × n²` system is tiny), then symmetrised. For `A_m = −a_s I`, `Q = qI` the
//! solution is `P = q/(2a_s) I`.

use nalgebra::DMatrix;

use crate::error::{Error, Result};

/// `P` with `A_mᵀP + PA_m = −Q`; fails when `A_m` has eigenvalues `λ_i + λ_j = 0` (then
/// the equation is singular — never for a Hurwitz `A_m`).
pub fn solve_lyapunov(a: &DMatrix<f64>, q: &DMatrix<f64>) -> Result<DMatrix<f64>> {
    let n = a.nrows();
    if a.ncols() != n || q.nrows() != n || q.ncols() != n {
        return Err(Error::Dimension {
            what: "Lyapunov equation (A_m and Q square, same size)".into(),
            expected: n,
            got: q.nrows(),
        });
    }
    let at = a.transpose();
    let eye = DMatrix::<f64>::identity(n, n);
    let system = eye.kronecker(&at) + at.kronecker(&eye);
    let rhs = -DMatrix::from_column_slice(n * n, 1, q.as_slice());
    let sol = system.lu().solve(&rhs).ok_or_else(|| {
        Error::setting(
            "A_m",
            "the Lyapunov equation is singular (A_m is not Hurwitz)",
        )
    })?;
    let p = DMatrix::from_column_slice(n, n, sol.as_slice());
    Ok((&p + p.transpose()) * 0.5)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn closed_form_for_a_scaled_identity() {
        let a = DMatrix::<f64>::identity(4, 4) * -10.0;
        let q = DMatrix::<f64>::identity(4, 4) * 3.0;
        let p = solve_lyapunov(&a, &q).unwrap();
        assert!((p - DMatrix::<f64>::identity(4, 4) * 0.15).amax() < 1e-12);
    }

    #[test]
    fn residual_vanishes_for_a_general_hurwitz_matrix() {
        let a = DMatrix::from_row_slice(3, 3, &[-2.0, 1.0, 0.0, 0.5, -3.0, 0.2, 0.0, -1.0, -1.5]);
        let q = DMatrix::from_row_slice(3, 3, &[2.0, 0.1, 0.0, 0.1, 1.0, 0.0, 0.0, 0.0, 1.5]);
        let p = solve_lyapunov(&a, &q).unwrap();
        assert!((a.transpose() * &p + &p * &a + &q).amax() < 1e-12);
        assert!(
            p.clone().symmetric_eigen().eigenvalues.min() > 0.0,
            "P ≻ 0 for Hurwitz A_m, Q ≻ 0"
        );
    }

    #[test]
    fn a_singular_equation_is_an_error() {
        // λ(A) = {1, −1}: λ₁ + λ₂ = 0.
        let a = DMatrix::from_row_slice(2, 2, &[1.0, 0.0, 0.0, -1.0]);
        assert!(solve_lyapunov(&a, &DMatrix::identity(2, 2)).is_err());
    }
}
