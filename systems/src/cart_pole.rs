//! The cart-pole in its natural form, with a state-dependent input matrix (theory.md §7.4).
//!
//! State `x = (p, θ, v, ω)` (cart position, pole angle from upright, their rates), input
//! `u = (a, α)`: the cart's acceleration and a pivot torque per unit pole inertia. The pole's
//! pivot accelerates with the cart, so `a` also turns the pole by `−a cos θ / l`:
//!
//! ```text
//! ẋ = f(x) + B(θ) u,   f(x) = (v, ω, 0, (g/l) sin θ)ᵀ,   B(θ) = [0 0; 0 0; 1 0; −cos θ/l 1].
//! ```
//!
//! * `∂f/∂x` has rows `(0, 0, 1, 0)`, `(0, 0, 0, 1)`, `0`, `(0, (g/l) cos θ, 0, 0)`;
//! * `∂B/∂θ` has the single entry `(sin θ / l)` at row 4, column 1; `∂B/∂x_k = 0` otherwise;
//! * `B† = [0₂ₓ₂ B₂⁻¹]` with `B₂⁻¹ = [1 0; cos θ/l 1]`, and `B⊥ = [I₂; 0₂ₓ₂]`: the range of
//!   `B(θ)` does not move although `B` does (a constant annihilator, theory.md §4.2).
//!
//! The cart position does not enter the dynamics and is unbounded; `|θ| ≤ θ_max`,
//! `|v| ≤ v_max`, `|ω| ≤ ω_max`, `|a| ≤ a_max`, `|α| ≤ α_max`.

use std::f64::consts::PI;

use cl1::ccm::{Basis, PresetChoice, SynthesisPreset};
use cl1::{AnalyticJacobians, Bounds, ControlAffineSystem, Error, Result};
use nalgebra::{DMatrix, DVector};
use serde::{Deserialize, Serialize};

use crate::buffer::{zeroed_matrix, zeroed_vector};
use crate::checks;

/// Parameters of [`CartPole`]; every field has a default.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct CartPoleParams {
    /// Pole length `l` to its centre of percussion, in m (default 0.5).
    pub length: f64,
    /// Gravity `g` in m/s² (default 9.81).
    pub gravity: f64,
    /// Angle limit `θ_max` in rad (default π/3).
    pub theta_max: f64,
    /// Cart speed limit `v_max` in m/s (default 2).
    pub v_max: f64,
    /// Pole rate limit `ω_max` in rad/s (default 3).
    pub omega_max: f64,
    /// Cart acceleration limit `a_max` in m/s² (default 10).
    pub accel_max: f64,
    /// Pivot angular-acceleration limit `α_max` in rad/s² (default 30).
    pub torque_max: f64,
}

impl Default for CartPoleParams {
    fn default() -> Self {
        Self {
            length: 0.5,
            gravity: 9.81,
            theta_max: PI / 3.0,
            v_max: 2.0,
            omega_max: 3.0,
            accel_max: 10.0,
            torque_max: 30.0,
        }
    }
}

impl CartPoleParams {
    /// Checks that every value is finite and positive; the error names the parameter.
    pub fn validate(&self) -> Result<()> {
        checks::positive("length", self.length)?;
        checks::positive("gravity", self.gravity)?;
        checks::positive("theta_max", self.theta_max)?;
        checks::positive("v_max", self.v_max)?;
        checks::positive("omega_max", self.omega_max)?;
        checks::positive("accel_max", self.accel_max)?;
        checks::positive("torque_max", self.torque_max)
    }
}

/// The cart-pole `ṗ = v`, `θ̇ = ω`, `v̇ = a`, `ω̇ = (g/l) sin θ − a cos θ/l + α`.
///
/// Deserialises from [`CartPoleParams`] and validates them; serialises back to them.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "CartPoleParams", into = "CartPoleParams")]
pub struct CartPole {
    params: CartPoleParams,
}

impl CartPole {
    /// State dimension `n = 4`.
    pub const STATE_DIM: usize = 4;
    /// Input dimension `m = 2`.
    pub const INPUT_DIM: usize = 2;

    /// A cart-pole with the given parameters; fails when [`CartPoleParams::validate`] does.
    pub fn new(params: CartPoleParams) -> Result<Self> {
        params.validate()?;
        Ok(Self { params })
    }

    /// The (validated) parameters.
    pub fn params(&self) -> &CartPoleParams {
        &self.params
    }
}

impl TryFrom<CartPoleParams> for CartPole {
    type Error = Error;

    fn try_from(params: CartPoleParams) -> Result<Self> {
        Self::new(params)
    }
}

impl From<CartPole> for CartPoleParams {
    fn from(c: CartPole) -> Self {
        c.params
    }
}

impl ControlAffineSystem for CartPole {
    fn name(&self) -> &str {
        "cart_pole"
    }

    fn state_dim(&self) -> usize {
        Self::STATE_DIM
    }

    fn input_dim(&self) -> usize {
        Self::INPUT_DIM
    }

    fn f(&self, x: &DVector<f64>, out: &mut DVector<f64>) {
        let p = &self.params;
        zeroed_vector(out, Self::STATE_DIM);
        out[0] = x[2];
        out[1] = x[3];
        out[3] = p.gravity / p.length * x[1].sin();
    }

    fn b(&self, x: &DVector<f64>, out: &mut DMatrix<f64>) {
        zeroed_matrix(out, Self::STATE_DIM, Self::INPUT_DIM);
        out[(2, 0)] = 1.0;
        out[(3, 0)] = -x[1].cos() / self.params.length;
        out[(3, 1)] = 1.0;
    }

    fn state_bounds(&self) -> Bounds {
        let p = &self.params;
        let inf = f64::INFINITY;
        Bounds {
            lower: DVector::from_column_slice(&[-inf, -p.theta_max, -p.v_max, -p.omega_max]),
            upper: DVector::from_column_slice(&[inf, p.theta_max, p.v_max, p.omega_max]),
        }
    }

    fn input_bounds(&self) -> Bounds {
        let p = &self.params;
        Bounds {
            lower: DVector::from_column_slice(&[-p.accel_max, -p.torque_max]),
            upper: DVector::from_column_slice(&[p.accel_max, p.torque_max]),
        }
    }

    /// The plane of cart position and pole angle `(p, θ)`.
    fn position_coordinates(&self) -> [usize; 2] {
        [0, 1]
    }

    fn angle_coordinates(&self) -> &[usize] {
        &[1]
    }

    fn state_names(&self) -> Vec<String> {
        ["p", "theta", "v", "omega"].map(String::from).to_vec()
    }

    fn state_units(&self) -> Vec<String> {
        ["m", "rad", "m/s", "rad/s"].map(String::from).to_vec()
    }

    /// [`CartPoleParams`], defaults filled in.
    fn parameters(&self) -> Option<String> {
        cl1::system::publish_parameters(&self.params)
    }

    fn input_names(&self) -> Vec<String> {
        ["a", "alpha"].map(String::from).to_vec()
    }

    fn analytic_jacobians(&self) -> Option<&dyn AnalyticJacobians> {
        Some(self)
    }

    /// A quadratic in `θ` (the only coordinate besides the unactuated rates that `C1` sees)
    /// over the state bounds, `λ = 1` and `ε = 0.05` (the car's preset), 13 samples in `θ`
    /// and 2 in `v`, `ω` (C1 is affine in `ω` through `−ω ∂_θ W`, and `v` does not enter it,
    /// so the corners suffice: theory.md §7.4).
    fn synthesis_preset(&self) -> Option<Result<SynthesisPreset>> {
        Some(SynthesisPreset::new(PresetChoice {
            basis: Basis::Polynomial {
                coordinates: vec![1],
                degree: 2,
            },
            domain: self.state_bounds(),
            lambda: 1.0,
            epsilon: 0.05,
            samples: 13,
            other_samples: 2,
            regularization: 0.0,
        }))
    }

    fn b_pinv(&self, x: &DVector<f64>, out: &mut DMatrix<f64>) {
        zeroed_matrix(out, Self::INPUT_DIM, Self::STATE_DIM);
        out[(0, 2)] = 1.0;
        out[(1, 2)] = x[1].cos() / self.params.length;
        out[(1, 3)] = 1.0;
    }

    fn b_perp(&self, _x: &DVector<f64>, out: &mut DMatrix<f64>) {
        zeroed_matrix(out, Self::STATE_DIM, Self::STATE_DIM - Self::INPUT_DIM);
        out[(0, 0)] = 1.0;
        out[(1, 1)] = 1.0;
    }
}

impl AnalyticJacobians for CartPole {
    fn df_dx(&self, x: &DVector<f64>, out: &mut DMatrix<f64>) {
        let p = &self.params;
        zeroed_matrix(out, Self::STATE_DIM, Self::STATE_DIM);
        out[(0, 2)] = 1.0;
        out[(1, 3)] = 1.0;
        out[(3, 1)] = p.gravity / p.length * x[1].cos();
    }

    fn db_dx(&self, x: &DVector<f64>, k: usize, out: &mut DMatrix<f64>) {
        zeroed_matrix(out, Self::STATE_DIM, Self::INPUT_DIM);
        if k == 1 {
            out[(3, 0)] = x[1].sin() / self.params.length;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;
    use cl1::numerics::{central_jacobian, central_matrix_derivative};

    fn states() -> Vec<DVector<f64>> {
        [
            [0.3, -0.9, 1.2, -2.5],
            [-4.0, 0.0, 0.0, 0.0],
            [1.0, 0.7, -1.9, 2.9],
        ]
        .iter()
        .map(|s| DVector::from_column_slice(s))
        .collect()
    }

    #[test]
    fn jacobians_match_central_differences() {
        let sys = CartPole::default();
        for x in states() {
            let (mut a, mut a_fd) = (DMatrix::zeros(0, 0), DMatrix::zeros(0, 0));
            AnalyticJacobians::df_dx(&sys, &x, &mut a);
            central_jacobian(4, &x, &mut a_fd, |x, y| sys.f(x, y));
            assert_relative_eq!(a, a_fd, epsilon = 1e-7);
            for k in 0..4 {
                let (mut d, mut d_fd) = (DMatrix::zeros(0, 0), DMatrix::zeros(0, 0));
                AnalyticJacobians::db_dx(&sys, &x, k, &mut d);
                central_matrix_derivative(4, 2, &x, k, &mut d_fd, |x, b| sys.b(x, b));
                assert_relative_eq!(d, d_fd, epsilon = 1e-7);
            }
        }
    }

    #[test]
    fn pseudo_inverse_and_annihilator_of_the_state_dependent_b() {
        let sys = CartPole::default();
        for x in states() {
            let (mut b, mut pinv, mut perp) = (
                DMatrix::zeros(0, 0),
                DMatrix::zeros(0, 0),
                DMatrix::zeros(0, 0),
            );
            sys.b(&x, &mut b);
            sys.b_pinv(&x, &mut pinv);
            sys.b_perp(&x, &mut perp);
            assert_relative_eq!(&pinv * &b, DMatrix::identity(2, 2), epsilon = 1e-14);
            assert_relative_eq!(
                pinv.clone(),
                b.clone().pseudo_inverse(1e-14).unwrap(),
                epsilon = 1e-12
            );
            assert!((perp.transpose() * &b).amax() < 1e-15);
        }
        // B really depends on θ: the framework must not take it for constant.
        let (mut b0, mut b1) = (DMatrix::zeros(0, 0), DMatrix::zeros(0, 0));
        sys.b(&DVector::from_vec(vec![0.0, 0.0, 0.0, 0.0]), &mut b0);
        sys.b(&DVector::from_vec(vec![0.0, 0.5, 0.0, 0.0]), &mut b1);
        assert_relative_eq!(
            (b0 - b1)[(3, 0)],
            (0.5f64.cos() - 1.0) / 0.5,
            epsilon = 1e-15
        );
        assert!(!sys.analytic_jacobians().unwrap().input_matrix_is_constant());
    }

    #[test]
    fn rejects_bad_parameters_by_name() {
        let bad = CartPoleParams {
            length: 0.0,
            ..CartPoleParams::default()
        };
        match CartPole::new(bad) {
            Err(Error::InvalidSetting { name, .. }) => assert_eq!(name, "length"),
            other => panic!("expected an InvalidSetting error, got {other:?}"),
        }
    }
}
