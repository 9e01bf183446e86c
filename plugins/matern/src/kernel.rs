//! The Matérn 5/2 kernel with automatic relevance determination:
//! `k(x, y) = σ_f² (1 + s + s²/3) e^{−s}`, `s = √5 r`, `r² = Σ (x_i − y_i)²/ℓ_i²`.
//!
//! With `w = Λ⁻¹(x − y)`, `φ(r) = −(5/3)σ_f²(1 + s)e^{−s}` and `ψ(r) = (25/3)σ_f² e^{−s}`:
//! `∇_x k = φ w`, `∇²_x k = ψ wwᵀ + φ Λ⁻¹`, `∇_x∇_yᵀ k = −∇²_x k`,
//! `∂k/∂log σ_f = 2k`, `∂k/∂log ℓ_i = −φ (x_i − y_i)²/ℓ_i²`. All are continuous at `r = 0`.

use cl1::ard::StationaryArd;
use cl1::kernel::{DerivativeConstants, lengthscales_for};
use cl1::{Bounds, Kernel, KernelLipschitz, Result};
use nalgebra::{DMatrix, DVector};
use serde::{Deserialize, Serialize};

use crate::constants;

/// The world file's `params` of `matern52`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Matern52Params {
    /// Initial `σ_f` (default 1).
    #[serde(default = "one")]
    pub signal_std: f64,
    /// Initial lengthscales: one per GP input, or one shared value (default 1).
    #[serde(default)]
    pub lengthscales: Option<Vec<f64>>,
}

fn one() -> f64 {
    1.0
}

/// Matérn 5/2 ARD kernel.
#[derive(Debug, Clone, PartialEq)]
pub struct Matern52 {
    ard: StationaryArd,
}

impl Matern52 {
    /// `σ_f` and `ℓ₁..ℓ_d`, all positive and finite.
    pub fn new(signal_std: f64, lengthscales: Vec<f64>) -> Result<Self> {
        Ok(Self {
            ard: StationaryArd::new(signal_std, lengthscales)?,
        })
    }

    /// The kernel of `params` on `input_dim` inputs (one shared lengthscale is repeated).
    pub fn from_params(params: &Matern52Params, input_dim: usize) -> Result<Self> {
        let ls = lengthscales_for(params.lengthscales.as_deref(), input_dim)?;
        Self::new(params.signal_std, ls)
    }

    /// `σ_f`.
    pub fn signal_std(&self) -> f64 {
        self.ard.signal_std()
    }

    /// `ℓ₁..ℓ_d`.
    pub fn lengthscales(&self) -> &[f64] {
        self.ard.lengthscales()
    }

    fn min_lengthscale(&self) -> f64 {
        self.ard.min_lengthscale()
    }

    /// `s = √5 r` of the pair.
    fn scaled_distance(&self, x: &[f64], y: &[f64]) -> f64 {
        (5.0 * self.ard.scaled_sq_distance(x, y)).sqrt()
    }
}

impl Kernel for Matern52 {
    fn name(&self) -> &str {
        "matern52"
    }

    fn input_dim(&self) -> usize {
        self.ard.input_dim()
    }

    fn value(&self, x: &[f64], y: &[f64]) -> f64 {
        let s = self.scaled_distance(x, y);
        self.prior_variance() * (1.0 + s + s * s / 3.0) * (-s).exp()
    }

    fn gradient(&self, x: &[f64], y: &[f64], out: &mut [f64]) {
        self.value_and_gradient(x, y, out);
    }

    fn value_and_gradient(&self, x: &[f64], y: &[f64], grad: &mut [f64]) -> f64 {
        let s = self.scaled_distance(x, y);
        let e = (-s).exp();
        let s2 = self.prior_variance();
        let phi = -5.0 / 3.0 * s2 * (1.0 + s) * e;
        for (i, g) in grad.iter_mut().enumerate().take(x.len()) {
            let l = self.ard.lengthscales()[i];
            *g = phi * (x[i] - y[i]) / (l * l);
        }
        s2 * (1.0 + s + s * s / 3.0) * e
    }

    fn hessian(&self, x: &[f64], y: &[f64], out: &mut DMatrix<f64>) {
        let d = self.input_dim();
        let s = self.scaled_distance(x, y);
        let e = (-s).exp();
        let s2 = self.prior_variance();
        let phi = -5.0 / 3.0 * s2 * (1.0 + s) * e;
        let psi = 25.0 / 3.0 * s2 * e;
        out.resize_mut(d, d, 0.0);
        for i in 0..d {
            let wi = (x[i] - y[i]) / self.ard.lengthscales()[i].powi(2);
            for j in 0..d {
                let wj = (x[j] - y[j]) / self.ard.lengthscales()[j].powi(2);
                let diag = if i == j {
                    phi / self.ard.lengthscales()[i].powi(2)
                } else {
                    0.0
                };
                out[(i, j)] = psi * wi * wj + diag;
            }
        }
    }

    fn cross_hessian(&self, x: &[f64], y: &[f64], out: &mut DMatrix<f64>) {
        self.hessian(x, y, out);
        out.neg_mut();
    }

    fn prior_variance(&self) -> f64 {
        self.ard.prior_variance()
    }

    fn log_hyperparameters(&self) -> DVector<f64> {
        self.ard.log_hyperparameters()
    }

    fn set_log_hyperparameters(&mut self, theta: &DVector<f64>) -> Result<()> {
        self.ard = StationaryArd::from_log(theta, self.input_dim(), "Matérn 5/2")?;
        Ok(())
    }

    fn hyperparameter_gradient(&self, x: &[f64], y: &[f64], out: &mut [f64]) {
        let s = self.scaled_distance(x, y);
        let e = (-s).exp();
        let s2 = self.prior_variance();
        out[0] = 2.0 * s2 * (1.0 + s + s * s / 3.0) * e;
        let minus_phi = 5.0 / 3.0 * s2 * (1.0 + s) * e;
        for i in 0..self.input_dim() {
            let z = (x[i] - y[i]) / self.ard.lengthscales()[i];
            out[1 + i] = minus_phi * z * z;
        }
    }

    fn lipschitz(&self, _domain: &Bounds) -> KernelLipschitz {
        let s2 = self.prior_variance();
        let l = self.min_lengthscale();
        KernelLipschitz {
            value: constants::value_lipschitz() * s2 / l,
            gradient: constants::GRADIENT_LIPSCHITZ * s2 / (l * l),
        }
    }

    fn derivative_constants(&self, _domain: &Bounds) -> Option<DerivativeConstants> {
        let sf = self.ard.signal_std();
        let s2 = sf * sf;
        let l = self.ard.lengthscales();
        let lmin = self.min_lengthscale();
        let d = l.len();
        Some(DerivativeConstants {
            gradient_abs_max: l
                .iter()
                .map(|lj| constants::value_lipschitz() * s2 / lj)
                .collect(),
            derivative_std_max: l
                .iter()
                .map(|lj| sf * constants::GRADIENT_LIPSCHITZ.sqrt() / lj)
                .collect(),
            derivative_lipschitz: l
                .iter()
                .map(|lj| constants::derivative_kernel_lipschitz() * s2 / (lj * lj * lmin))
                .collect(),
            second_derivative_std_max: DMatrix::from_fn(d, d, |a, b| {
                sf * constants::fourth_order_at_zero(a == b).sqrt() / (l[a] * l[b])
            }),
            second_derivative_lipschitz: DMatrix::from_fn(d, d, |a, b| {
                constants::fourth_order_lipschitz(a == b) * s2 / (l[a] * l[a] * l[b] * l[b] * lmin)
            }),
        })
    }

    fn box_clone(&self) -> Box<dyn Kernel> {
        Box::new(self.clone())
    }
}

#[cfg(test)]
mod tests;
