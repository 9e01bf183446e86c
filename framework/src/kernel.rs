//! Covariance kernels (math.md §2.2, §2.4) and the squared-exponential ARD kernel.
//!
//! `k(x, x') = σ_f² exp(−½ dᵀΛ⁻¹d)`, `d = x − x'`, `Λ = diag(ℓ₁², …, ℓ_d²)`. With
//! `w = Λ⁻¹d`: `∇_x k = −w k`, `∇²_x k = (wwᵀ − Λ⁻¹) k`, `∇_x∇_{x'}ᵀ k = (Λ⁻¹ − wwᵀ) k`.
//! Hyperparameters live in log space, `θ = (log σ_f, log ℓ₁, …, log ℓ_d)`:
//! `∂k/∂log σ_f = 2k`, `∂k/∂log ℓ_i = (d_i²/ℓ_i²) k`.
//! Lipschitz constants (math.md §2.4): `L_K = σ_f² e^{−1/2}/ℓ_min`, `∇L_K = σ_f²/ℓ_min²`.

use std::fmt::Debug;

use nalgebra::{DMatrix, DVector};
use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};
use crate::numerics::Bounds;

/// Lipschitz constants of a kernel over a domain (math.md §2.4).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct KernelLipschitz {
    /// `L_K ≥ sup ‖∇_x k(x, x')‖`.
    pub value: f64,
    /// `∇L_K ≥ sup ‖∇²_x k(x, x')‖`.
    pub gradient: f64,
}

/// A positive-definite covariance function on `ℝᵈ` with the derivatives the GP needs
/// (posterior of the Jacobian, marginal-likelihood gradient, Theorem 3's constants).
pub trait Kernel: Send + Sync + Debug {
    /// The registered name (the world file's `type`).
    fn name(&self) -> &str;
    /// Input dimension `d`.
    fn input_dim(&self) -> usize;
    /// `k(x, y)`.
    fn value(&self, x: &[f64], y: &[f64]) -> f64;
    /// `∇_x k(x, y)`, written into `out` (length `d`).
    fn gradient(&self, x: &[f64], y: &[f64], out: &mut [f64]);
    /// `∇²_x k(x, y)` (`d × d`).
    fn hessian(&self, x: &[f64], y: &[f64], out: &mut DMatrix<f64>);
    /// The cross-derivative kernel `∇_x ∇_yᵀ k(x, y)` (`d × d`): the covariance of the
    /// gradient process, used for the derivative posterior (math.md §2.3).
    fn cross_hessian(&self, x: &[f64], y: &[f64], out: &mut DMatrix<f64>);
    /// The prior variance `sup_x k(x, x)`.
    fn prior_variance(&self) -> f64;
    /// Hyperparameters in log space.
    fn log_hyperparameters(&self) -> DVector<f64>;
    /// Replaces the hyperparameters (log space); fails on a wrong length or a non-finite value.
    fn set_log_hyperparameters(&mut self, theta: &DVector<f64>) -> Result<()>;
    /// `∂k(x, y)/∂θ_j` for every log-hyperparameter, written into `out`.
    fn hyperparameter_gradient(&self, x: &[f64], y: &[f64], out: &mut [f64]);
    /// Lipschitz constants of `k` and `∇k` over `domain` (a valid global bound is fine).
    fn lipschitz(&self, domain: &Bounds) -> KernelLipschitz;
    /// A boxed copy (kernels are cloned into each output's GP).
    fn box_clone(&self) -> Box<dyn Kernel>;
}

impl Clone for Box<dyn Kernel> {
    fn clone(&self) -> Self {
        self.box_clone()
    }
}

/// The squared-exponential kernel with automatic relevance determination (one lengthscale
/// per input coordinate).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SquaredExponential {
    signal_std: f64,
    lengthscales: Vec<f64>,
}

impl SquaredExponential {
    /// `σ_f` and `ℓ₁..ℓ_d`; all must be positive and finite.
    pub fn new(signal_std: f64, lengthscales: Vec<f64>) -> Result<Self> {
        if !(signal_std.is_finite() && signal_std > 0.0) {
            return Err(Error::setting(
                "signal_std",
                format!("expected a positive number, got {signal_std}"),
            ));
        }
        if lengthscales.is_empty() || lengthscales.iter().any(|l| !(l.is_finite() && *l > 0.0)) {
            return Err(Error::setting(
                "lengthscales",
                format!("expected one positive lengthscale per input, got {lengthscales:?}"),
            ));
        }
        Ok(Self {
            signal_std,
            lengthscales,
        })
    }

    /// `σ_f`.
    pub fn signal_std(&self) -> f64 {
        self.signal_std
    }

    /// `ℓ₁..ℓ_d`.
    pub fn lengthscales(&self) -> &[f64] {
        &self.lengthscales
    }

    fn min_lengthscale(&self) -> f64 {
        self.lengthscales
            .iter()
            .copied()
            .fold(f64::INFINITY, f64::min)
    }
}

impl Kernel for SquaredExponential {
    fn name(&self) -> &str {
        "squared_exponential"
    }

    fn input_dim(&self) -> usize {
        self.lengthscales.len()
    }

    fn value(&self, x: &[f64], y: &[f64]) -> f64 {
        let mut q = 0.0;
        for ((a, b), l) in x.iter().zip(y).zip(&self.lengthscales) {
            let z = (a - b) / l;
            q += z * z;
        }
        self.signal_std * self.signal_std * (-0.5 * q).exp()
    }

    fn gradient(&self, x: &[f64], y: &[f64], out: &mut [f64]) {
        let k = self.value(x, y);
        for i in 0..self.input_dim() {
            let l2 = self.lengthscales[i] * self.lengthscales[i];
            out[i] = -(x[i] - y[i]) / l2 * k;
        }
    }

    fn hessian(&self, x: &[f64], y: &[f64], out: &mut DMatrix<f64>) {
        let d = self.input_dim();
        let k = self.value(x, y);
        out.resize_mut(d, d, 0.0);
        for i in 0..d {
            let wi = (x[i] - y[i]) / self.lengthscales[i].powi(2);
            for j in 0..d {
                let wj = (x[j] - y[j]) / self.lengthscales[j].powi(2);
                let diag = if i == j {
                    1.0 / self.lengthscales[i].powi(2)
                } else {
                    0.0
                };
                out[(i, j)] = (wi * wj - diag) * k;
            }
        }
    }

    fn cross_hessian(&self, x: &[f64], y: &[f64], out: &mut DMatrix<f64>) {
        self.hessian(x, y, out);
        out.neg_mut();
    }

    fn prior_variance(&self) -> f64 {
        self.signal_std * self.signal_std
    }

    fn log_hyperparameters(&self) -> DVector<f64> {
        DVector::from_iterator(
            1 + self.input_dim(),
            std::iter::once(self.signal_std.ln()).chain(self.lengthscales.iter().map(|l| l.ln())),
        )
    }

    fn set_log_hyperparameters(&mut self, theta: &DVector<f64>) -> Result<()> {
        if theta.len() != 1 + self.input_dim() {
            return Err(Error::Dimension {
                what: "squared-exponential log-hyperparameters".into(),
                expected: 1 + self.input_dim(),
                got: theta.len(),
            });
        }
        let candidate = Self::new(
            theta[0].exp(),
            theta.iter().skip(1).map(|t| t.exp()).collect(),
        )?;
        *self = candidate;
        Ok(())
    }

    fn hyperparameter_gradient(&self, x: &[f64], y: &[f64], out: &mut [f64]) {
        let k = self.value(x, y);
        out[0] = 2.0 * k;
        for i in 0..self.input_dim() {
            let z = (x[i] - y[i]) / self.lengthscales[i];
            out[1 + i] = z * z * k;
        }
    }

    fn lipschitz(&self, _domain: &Bounds) -> KernelLipschitz {
        let s2 = self.prior_variance();
        let l = self.min_lengthscale();
        KernelLipschitz {
            value: s2 * (-0.5f64).exp() / l,
            gradient: s2 / (l * l),
        }
    }

    fn box_clone(&self) -> Box<dyn Kernel> {
        Box::new(self.clone())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::numerics::central_jacobian;
    use approx::assert_relative_eq;
    use proptest::prelude::*;

    fn kernel() -> SquaredExponential {
        SquaredExponential::new(1.3, vec![0.7, 1.9, 0.4]).unwrap()
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(64))]

        /// Every analytic derivative against central differences of the one below it.
        #[test]
        fn derivatives_match_central_differences(
            x in proptest::collection::vec(-1.5f64..1.5, 3),
            y in proptest::collection::vec(-1.5f64..1.5, 3),
        ) {
            let k = kernel();
            let xv = DVector::from_column_slice(&x);
            let mut fd = DMatrix::zeros(0, 0);
            central_jacobian(1, &xv, &mut fd, |x, out| out[0] = k.value(x.as_slice(), &y));
            let mut g = vec![0.0; 3];
            k.gradient(&x, &y, &mut g);
            for i in 0..3 { prop_assert!((fd[(0, i)] - g[i]).abs() < 1e-7); }

            let mut hess = DMatrix::zeros(3, 3);
            k.hessian(&x, &y, &mut hess);
            central_jacobian(3, &xv, &mut fd, |x, out| k.gradient(x.as_slice(), &y, out.as_mut_slice()));
            prop_assert!((&fd - &hess).amax() < 1e-7);

            let yv = DVector::from_column_slice(&y);
            let mut cross = DMatrix::zeros(3, 3);
            k.cross_hessian(&x, &y, &mut cross);
            // ∂/∂y of ∇_x k(x, y): row i = ∂(∇_x k)_i/∂y_j.
            central_jacobian(3, &yv, &mut fd, |y, out| k.gradient(&x, y.as_slice(), out.as_mut_slice()));
            prop_assert!((&fd - &cross).amax() < 1e-7);

            let theta = k.log_hyperparameters();
            let mut hg = vec![0.0; 4];
            k.hyperparameter_gradient(&x, &y, &mut hg);
            central_jacobian(1, &theta, &mut fd, |t, out| {
                let mut kk = k.clone();
                kk.set_log_hyperparameters(t).unwrap();
                out[0] = kk.value(&x, &y);
            });
            for j in 0..4 { prop_assert!((fd[(0, j)] - hg[j]).abs() < 1e-7); }
        }
    }

    #[test]
    fn lipschitz_constants_bound_sampled_derivatives_and_are_attained() {
        let k = kernel();
        let lip = k.lipschitz(&Bounds::unbounded(3));
        let mut g = vec![0.0; 3];
        let mut h = DMatrix::zeros(3, 3);
        let mut worst = (0.0f64, 0.0f64);
        for i in 0..2000 {
            let t = i as f64 / 2000.0 * 4.0 - 2.0;
            let x = [t, 0.3 * t, -0.5 * t];
            k.gradient(&x, &[0.0; 3], &mut g);
            k.hessian(&x, &[0.0; 3], &mut h);
            worst.0 = worst.0.max(g.iter().map(|v| v * v).sum::<f64>().sqrt());
            let spectral = h.clone().symmetric_eigen().eigenvalues.amax();
            worst.1 = worst.1.max(spectral);
        }
        assert!(worst.0 <= lip.value * (1.0 + 1e-12));
        assert!(worst.1 <= lip.gradient * (1.0 + 1e-12));
        // ∇L_K is attained at d = 0.
        k.hessian(&[0.0; 3], &[0.0; 3], &mut h);
        assert_relative_eq!(
            h.symmetric_eigen().eigenvalues.amax(),
            lip.gradient,
            max_relative = 1e-12
        );
        // L_K is attained at d = ℓ_min e_min (math.md §2.4).
        k.gradient(&[0.0, 0.0, 0.4], &[0.0; 3], &mut g);
        assert_relative_eq!(g[2].abs(), lip.value, max_relative = 1e-12);
    }

    #[test]
    fn bad_hyperparameters_are_rejected() {
        assert!(SquaredExponential::new(-1.0, vec![1.0]).is_err());
        assert!(SquaredExponential::new(1.0, vec![]).is_err());
        assert!(SquaredExponential::new(1.0, vec![f64::NAN]).is_err());
        let mut k = kernel();
        assert!(k.set_log_hyperparameters(&DVector::zeros(2)).is_err());
    }
}
