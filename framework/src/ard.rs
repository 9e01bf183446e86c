//! The hyperparameters every stationary kernel with automatic relevance determination shares
//! — a signal standard deviation `σ_f` and one lengthscale `ℓ_i` per input — and the scaled
//! distance `r² = Σ_i ((x_i − y_i)/ℓ_i)²` such a kernel is a function of. The squared
//! exponential and the Matérn 5/2 plugin both hold one.

use nalgebra::DVector;
use serde::{Deserialize, Serialize};

use crate::error::Result;
use crate::kernel::{check_hyperparameters, hyperparameters_from_log, log_hyperparameters};

/// `σ_f` and `ℓ₁..ℓ_d`, checked positive and inside
/// [`crate::kernel::HYPERPARAMETER_RANGE`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StationaryArd {
    signal_std: f64,
    lengthscales: Vec<f64>,
}

impl StationaryArd {
    /// Checked hyperparameters.
    pub fn new(signal_std: f64, lengthscales: Vec<f64>) -> Result<Self> {
        check_hyperparameters(signal_std, &lengthscales)?;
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

    /// `d`.
    pub fn input_dim(&self) -> usize {
        self.lengthscales.len()
    }

    /// `min_i ℓ_i`.
    pub fn min_lengthscale(&self) -> f64 {
        self.lengthscales
            .iter()
            .copied()
            .fold(f64::INFINITY, f64::min)
    }

    /// `σ_f²`, the prior variance `k(x, x)`.
    pub fn prior_variance(&self) -> f64 {
        self.signal_std * self.signal_std
    }

    /// `r² = Σ_i ((x_i − y_i)/ℓ_i)²`.
    pub fn scaled_sq_distance(&self, x: &[f64], y: &[f64]) -> f64 {
        let mut q = 0.0;
        for ((a, b), l) in x.iter().zip(y).zip(&self.lengthscales) {
            let z = (a - b) / l;
            q += z * z;
        }
        q
    }

    /// `(x_i − y_i)/ℓ_i²`, the factor every ARD derivative carries.
    pub fn weighted_difference(&self, i: usize, x: &[f64], y: &[f64]) -> f64 {
        (x[i] - y[i]) / (self.lengthscales[i] * self.lengthscales[i])
    }

    /// `θ = (log σ_f, log ℓ₁, .., log ℓ_d)`.
    pub fn log_hyperparameters(&self) -> DVector<f64> {
        log_hyperparameters(self.signal_std, &self.lengthscales)
    }

    /// The hyperparameters of `θ = (log σ_f, log ℓ₁, .., log ℓ_d)` (checked; `kernel` names
    /// the kernel in errors).
    pub fn from_log(theta: &DVector<f64>, input_dim: usize, kernel: &str) -> Result<Self> {
        let (signal_std, lengthscales) = hyperparameters_from_log(theta, input_dim, kernel)?;
        Self::new(signal_std, lengthscales)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn distances_logs_and_checks() {
        let a = StationaryArd::new(2.0, vec![0.5, 4.0]).unwrap();
        assert_eq!(a.scaled_sq_distance(&[1.0, 4.0], &[0.0, 0.0]), 4.0 + 1.0);
        assert_eq!(a.weighted_difference(0, &[1.0, 0.0], &[0.0, 0.0]), 4.0);
        assert_eq!((a.min_lengthscale(), a.prior_variance()), (0.5, 4.0));
        let back = StationaryArd::from_log(&a.log_hyperparameters(), 2, "test").unwrap();
        assert!((back.signal_std() - 2.0).abs() < 1e-12);
        assert!(StationaryArd::new(-1.0, vec![1.0]).is_err());
        assert!(StationaryArd::new(1.0, vec![]).is_err());
        assert!(StationaryArd::from_log(&a.log_hyperparameters(), 3, "test").is_err());
    }
}
