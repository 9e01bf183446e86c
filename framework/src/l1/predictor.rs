//! The L1 state predictor (theory.md §5.1, the seed's typo fixed):
//! `x̂̇ = f̄(x) + B(x)(u + μ̂) + A_m x̃`, `x̃ = x̂ − x`, `x̂(0) = x₀`, with `A_m` Hurwitz.
//!
//! Sampled-data form [DER]: with the measured `x_k`, `f̄(x_k)`, `B(x_k)`, `u_k`, `μ̂_k` held
//! over `[t_k, t_{k+1})`, the error part is propagated exactly and the drift by the same
//! rectangle rule the plant's increment `x_{k+1} − x_k ≈ T(f̄ + B(u + h̃))` follows:
//! `x̂_{k+1} = x_k + e^{A_mT}(x̂_k − x_k) + T(f̄(x_k) + B(x_k)(u_k + μ̂_k))`.
//! Then `x̃_{k+1} = e^{A_mT}x̃_k + T B(μ̂_k − h̃) + O(T²)`, which the piecewise-constant law
//! of §5.3 cancels up to `(1 − e^{−a_sT})Δ`. Propagating the drift through `Φ(T)` instead
//! (treating `x` as constant inside `A_m x̃`) leaves an `(Φ − T)u` mismatch that the law's
//! `≈ 1/T` gain turns into an estimate error of order `a_sT‖u‖` — measured 4× the bound in
//! the closed-loop test, hence this form. `Φ(T) = A_m⁻¹(e^{A_mT} − I)` and `e^{A_mT}` are
//! cached per step length; stable for any `a_sT`.

use nalgebra::{DMatrix, DVector};

use crate::error::{Error, Result};

/// The predictor state and its cached discretisation.
#[derive(Debug, Clone)]
pub struct StatePredictor {
    a_m: DMatrix<f64>,
    x_hat: DVector<f64>,
    cached_step: f64,
    exp_at: DMatrix<f64>,
    phi: DMatrix<f64>,
    gain: DMatrix<f64>,
    previous: DVector<f64>,
}

impl StatePredictor {
    /// A predictor with a Hurwitz `A_m` (`n × n`).
    pub fn new(a_m: DMatrix<f64>) -> Result<Self> {
        let n = a_m.nrows();
        if a_m.ncols() != n {
            return Err(Error::Dimension {
                what: "A_m (square)".into(),
                expected: n,
                got: a_m.ncols(),
            });
        }
        if let Some(l) = a_m.complex_eigenvalues().iter().find(|l| l.re >= 0.0) {
            return Err(Error::setting(
                "A_m",
                format!("must be Hurwitz; it has the eigenvalue {l}"),
            ));
        }
        Ok(Self {
            x_hat: DVector::zeros(n),
            cached_step: f64::NAN,
            exp_at: DMatrix::identity(n, n),
            phi: DMatrix::zeros(n, n),
            gain: DMatrix::zeros(n, n),
            previous: DVector::zeros(n),
            a_m,
        })
    }

    /// `A_m = −a_s I_n` (theory.md §5.1's recommended choice).
    pub fn diagonal(a_s: f64, n: usize) -> Result<Self> {
        if !(a_s.is_finite() && a_s > 0.0) {
            return Err(Error::setting(
                "a_s",
                format!("expected a positive predictor pole, got {a_s}"),
            ));
        }
        Self::new(DMatrix::identity(n, n) * -a_s)
    }

    /// `A_m`.
    pub fn a_m(&self) -> &DMatrix<f64> {
        &self.a_m
    }

    /// `x̂`.
    pub fn state(&self) -> &DVector<f64> {
        &self.x_hat
    }

    /// `x̂ ← x₀` (so `x̃(0) = 0`).
    pub fn reset(&mut self, x0: &DVector<f64>) {
        self.x_hat.copy_from(x0);
    }

    /// `x̃ = x̂ − x`, written into `out`.
    pub fn error(&self, x: &DVector<f64>, out: &mut DVector<f64>) {
        out.copy_from(&self.x_hat);
        *out -= x;
    }

    /// `e^{A_mT}` and `Φ(T)`, recomputed only when `T` changes.
    pub fn discretisation(&mut self, dt: f64) -> (&DMatrix<f64>, &DMatrix<f64>) {
        if dt != self.cached_step {
            self.exp_at = (&self.a_m * dt).exp();
            let n = self.a_m.nrows();
            // A_m is Hurwitz, hence invertible.
            let inv = self
                .a_m
                .clone()
                .try_inverse()
                .unwrap_or_else(|| DMatrix::zeros(n, n));
            self.phi = inv * (&self.exp_at - DMatrix::identity(n, n));
            self.gain = self
                .phi
                .clone()
                .lu()
                .solve(&self.exp_at)
                .unwrap_or_else(|| DMatrix::zeros(n, n));
            self.cached_step = dt;
        }
        (&self.exp_at, &self.phi)
    }

    /// The piecewise-constant law's gain `Φ(T)⁻¹e^{A_mT}` (theory.md §5.3), cached per `T`.
    pub fn piecewise_gain(&mut self, dt: f64) -> &DMatrix<f64> {
        self.discretisation(dt);
        &self.gain
    }

    /// Propagates `x̂` over `dt` with the measured `x` and `drift = f̄(x) + B(x)(u + μ̂)` held:
    /// `x̂ ← x + e^{A_mT}(x̂ − x) + T·drift`.
    pub fn propagate(&mut self, x: &DVector<f64>, drift: &DVector<f64>, dt: f64) {
        self.discretisation(dt);
        self.previous.copy_from(&self.x_hat);
        self.previous -= x;
        self.x_hat.copy_from(x);
        self.x_hat.gemv(1.0, &self.exp_at, &self.previous, 1.0);
        self.x_hat.axpy(dt, drift, 1.0);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// With `x = x̂` (no error) the predictor advances by the rectangle rule; a pure error
    /// decays exactly as `e^{A_mT}`.
    #[test]
    fn propagation_splits_error_and_drift() {
        let a = DMatrix::from_row_slice(2, 2, &[-3.0, 1.0, 0.0, -2.0]);
        let mut p = StatePredictor::new(a.clone()).unwrap();
        let x = DVector::from_vec(vec![0.5, -1.0]);
        let drift = DVector::from_vec(vec![0.2, 0.4]);
        p.reset(&x);
        p.propagate(&x, &drift, 0.01);
        assert!((p.state() - (&x + &drift * 0.01)).amax() < 1e-15);
        let e0 = DVector::from_vec(vec![1.0, -2.0]);
        p.reset(&(&x + &e0));
        for _ in 0..10 {
            p.propagate(&x, &DVector::zeros(2), 0.01);
        }
        let exact = (&a * 0.1).exp() * &e0;
        assert!((p.state() - &x - exact).amax() < 1e-12);
    }

    #[test]
    fn a_non_hurwitz_matrix_is_rejected() {
        assert!(
            StatePredictor::new(DMatrix::from_row_slice(2, 2, &[0.0, 1.0, -1.0, 0.0])).is_err()
        );
        assert!(StatePredictor::diagonal(-1.0, 3).is_err());
    }
}
