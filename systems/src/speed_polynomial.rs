//! A family of admissible car uncertainties: polynomials of the speed in both input
//! channels, `h(x) = (Σ_k d_k v^k, Σ_k c_k v^k)` (turn-rate bias, acceleration bias), so
//! that Monte Carlo tests can draw uncertainties other than the paper's drag that share its
//! bounds `‖h‖ ≤ Δ_h`, `‖∂h/∂x‖ ≤ Δ_∂h` on a speed range.
//!
//! ```text
//! ∂h/∂x = [0 0 0 Σ_k k d_k v^{k−1}; 0 0 0 Σ_k k c_k v^{k−1}].
//! ```

use cl1::{Error, Result, Uncertainty};
use nalgebra::{DMatrix, DVector};
use serde::{Deserialize, Serialize};

use crate::buffer::{zeroed_matrix, zeroed_vector};
use crate::checks;

/// Parameters of [`SpeedPolynomial`]: coefficients in increasing powers of `v`.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SpeedPolynomialParams {
    /// `d_k` of the turn-rate channel `ω` (rad/s per (m/s)^k).
    pub turn: Vec<f64>,
    /// `c_k` of the acceleration channel `a` (m/s² per (m/s)^k).
    pub accel: Vec<f64>,
}

impl SpeedPolynomialParams {
    /// Every coefficient must be finite.
    pub fn validate(&self) -> Result<()> {
        for (name, c) in [("turn", &self.turn), ("accel", &self.accel)] {
            for v in c {
                checks::finite(name, *v)?;
            }
        }
        Ok(())
    }
}

/// `h(x) = (p_turn(v), p_accel(v))` for the Dubins car.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "SpeedPolynomialParams", into = "SpeedPolynomialParams")]
pub struct SpeedPolynomial {
    params: SpeedPolynomialParams,
}

/// `(p(v), p'(v))` by Horner's rule.
fn eval(c: &[f64], v: f64) -> (f64, f64) {
    c.iter()
        .rev()
        .fold((0.0, 0.0), |(p, dp), &ck| (p * v + ck, dp * v + p))
}

impl SpeedPolynomial {
    const SPEED: usize = 3;

    /// The uncertainty with validated parameters.
    pub fn new(params: SpeedPolynomialParams) -> Result<Self> {
        params.validate()?;
        Ok(Self { params })
    }
}

impl TryFrom<SpeedPolynomialParams> for SpeedPolynomial {
    type Error = Error;

    fn try_from(params: SpeedPolynomialParams) -> Result<Self> {
        Self::new(params)
    }
}

impl From<SpeedPolynomial> for SpeedPolynomialParams {
    fn from(p: SpeedPolynomial) -> Self {
        p.params
    }
}

impl Uncertainty for SpeedPolynomial {
    fn name(&self) -> &str {
        "speed_polynomial"
    }

    fn state_dim(&self) -> usize {
        4
    }

    fn input_dim(&self) -> usize {
        2
    }

    fn h(&self, x: &DVector<f64>, out: &mut DVector<f64>) {
        let v = x[Self::SPEED];
        zeroed_vector(out, 2);
        out[0] = eval(&self.params.turn, v).0;
        out[1] = eval(&self.params.accel, v).0;
    }

    fn dh_dx(&self, x: &DVector<f64>, out: &mut DMatrix<f64>) {
        let v = x[Self::SPEED];
        zeroed_matrix(out, 2, 4);
        out[(0, Self::SPEED)] = eval(&self.params.turn, v).1;
        out[(1, Self::SPEED)] = eval(&self.params.accel, v).1;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;
    use cl1::numerics::central_jacobian;

    #[test]
    fn values_and_jacobian_match_the_polynomial_and_finite_differences() {
        let p = SpeedPolynomial::new(SpeedPolynomialParams {
            turn: vec![0.2, -0.1],
            accel: vec![-0.25, 0.0, 0.08],
        })
        .unwrap();
        let x = DVector::from_vec(vec![1.0, -2.0, 0.3, 1.7]);
        let mut h = DVector::zeros(2);
        p.h(&x, &mut h);
        assert_relative_eq!(h[0], 0.2 - 0.1 * 1.7, epsilon = 1e-14);
        assert_relative_eq!(h[1], -0.25 + 0.08 * 1.7 * 1.7, epsilon = 1e-14);
        let mut j = DMatrix::zeros(2, 4);
        p.dh_dx(&x, &mut j);
        let mut fd = DMatrix::zeros(2, 4);
        central_jacobian(2, &x, &mut fd, |x, out| p.h(x, out));
        assert_relative_eq!(j, fd, epsilon = 1e-8);
    }

    #[test]
    fn a_non_finite_coefficient_is_refused() {
        assert!(
            SpeedPolynomial::new(SpeedPolynomialParams {
                turn: vec![f64::NAN],
                accel: vec![],
            })
            .is_err()
        );
    }
}
