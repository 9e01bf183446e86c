//! Online updates: adding `P` points to a GP with `N` points in `O(N²P + P³)` by a block
//! Cholesky update instead of an `O((N+P)³)` refactorisation.
//!
//! With `K̃_new = [[K̃, B], [Bᵀ, C]]`, `K̃ = LLᵀ`:
//! `L₂₁ = (L⁻¹B)ᵀ`, `L₂₂ = chol(C − L₂₁L₂₁ᵀ)`, and `L_new = [[L, 0], [L₂₁, L₂₂]]`.
//! The same diagonal (`σ² + ε`) is used for the new points, so the result equals a refit
//! with that jitter; if the Schur complement is not positive definite the GP is refitted
//! from scratch (with the jitter escalation of [`GpOutput::fit`]).

use nalgebra::{DMatrix, DVector};

use super::output::{GpOutput, jittered_cholesky};
use crate::error::{Error, Result};
use crate::numerics::lapack;

impl GpOutput {
    /// Adds the points `inputs` (`d × P`) with `targets` (`P`).
    pub fn add_points(&mut self, inputs: &DMatrix<f64>, targets: &DVector<f64>) -> Result<()> {
        let (n, p, d) = (self.len(), inputs.ncols(), self.input_dim());
        if inputs.nrows() != d || targets.len() != p {
            return Err(Error::Dimension {
                what: "added GP points (inputs d × P, targets P)".into(),
                expected: d * p,
                got: inputs.nrows() * targets.len(),
            });
        }
        if inputs.iter().chain(targets.iter()).any(|v| !v.is_finite()) {
            return Err(Error::setting(
                "data",
                "GP inputs and targets must be finite",
            ));
        }
        if p == 0 {
            return Ok(());
        }
        let mut all_inputs = DMatrix::zeros(d, n + p);
        all_inputs.columns_mut(0, n).copy_from(self.inputs());
        all_inputs.columns_mut(n, p).copy_from(inputs);
        let mut all_targets = DVector::zeros(n + p);
        all_targets.rows_mut(0, n).copy_from(self.targets());
        all_targets.rows_mut(n, p).copy_from(targets);

        let status = self.status();
        let diag = self.noise_std() * self.noise_std() + status.jitter;
        let kernel = self.kernel();
        // B = K(X, X_new) (N × P); C = K(X_new, X_new) + diag I.
        let mut b = DMatrix::from_fn(n, p, |i, j| {
            kernel.value(
                self.inputs().column(i).as_slice(),
                inputs.column(j).as_slice(),
            )
        });
        let mut schur = super::output::gram(kernel, inputs, diag);
        lapack::solve_lower_in_place(self.cholesky(), &mut b); // b ← L⁻¹B = L₂₁ᵀ
        schur -= b.transpose() * &b;
        if lapack::cholesky_in_place(&mut schur).is_err() {
            let (chol, status) =
                jittered_cholesky(kernel, &all_inputs, self.noise_std() * self.noise_std())?;
            self.replace(all_inputs, all_targets, chol, status);
            return Ok(());
        }
        let mut chol = DMatrix::zeros(n + p, n + p);
        chol.view_mut((0, 0), (n, n)).copy_from(self.cholesky());
        chol.view_mut((n, 0), (p, n)).copy_from(&b.transpose());
        chol.view_mut((n, n), (p, p)).copy_from(&schur);
        self.replace(all_inputs, all_targets, chol, status);
        Ok(())
    }
}
