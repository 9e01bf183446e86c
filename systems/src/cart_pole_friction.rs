//! The cart-pole's true uncertainty: viscous friction on both channels (theory.md §7.4).
//!
//! For the state `x = (p, θ, v, ω)` the matched term acting on the inputs `(a, α)` is
//!
//! ```text
//! h(x) = (−c_v v, −c_ω ω)ᵀ,   ∂h/∂x = [0 0 −c_v 0; 0 0 0 −c_ω],
//! ```
//!
//! so `‖h‖ ≤ √((c_v v_max)² + (c_ω ω_max)²)` and `‖∂h/∂x‖ = max(c_v, c_ω)` on the state
//! bounds (0.5 and 0.2 with the defaults `c_v = 0.2`, `c_ω = 0.1`, `v_max = 2`, `ω_max = 3`).

use cl1::{Error, Result, Uncertainty};
use nalgebra::{DMatrix, DVector};
use serde::{Deserialize, Serialize};

use crate::buffer::{zeroed_matrix, zeroed_vector};
use crate::checks;

/// Parameters of [`CartPoleFriction`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct CartPoleFrictionParams {
    /// Cart friction `c_v` in 1/s (default 0.2).
    pub cart: f64,
    /// Pivot friction `c_ω` in 1/s (default 0.1).
    pub pivot: f64,
}

impl Default for CartPoleFrictionParams {
    fn default() -> Self {
        Self {
            cart: 0.2,
            pivot: 0.1,
        }
    }
}

impl CartPoleFrictionParams {
    /// Checks that both coefficients are finite and non-negative.
    pub fn validate(&self) -> Result<()> {
        checks::non_negative("cart", self.cart)?;
        checks::non_negative("pivot", self.pivot)
    }
}

/// `h(x) = (−c_v v, −c_ω ω)` for the cart-pole.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "CartPoleFrictionParams", into = "CartPoleFrictionParams")]
pub struct CartPoleFriction {
    params: CartPoleFrictionParams,
}

impl CartPoleFriction {
    /// A friction term; fails when [`CartPoleFrictionParams::validate`] does.
    pub fn new(params: CartPoleFrictionParams) -> Result<Self> {
        params.validate()?;
        Ok(Self { params })
    }
}

impl TryFrom<CartPoleFrictionParams> for CartPoleFriction {
    type Error = Error;

    fn try_from(params: CartPoleFrictionParams) -> Result<Self> {
        Self::new(params)
    }
}

impl From<CartPoleFriction> for CartPoleFrictionParams {
    fn from(h: CartPoleFriction) -> Self {
        h.params
    }
}

impl Uncertainty for CartPoleFriction {
    fn name(&self) -> &str {
        "cart_pole_friction"
    }

    fn state_dim(&self) -> usize {
        4
    }

    fn input_dim(&self) -> usize {
        2
    }

    fn h(&self, x: &DVector<f64>, out: &mut DVector<f64>) {
        zeroed_vector(out, 2);
        out[0] = -self.params.cart * x[2];
        out[1] = -self.params.pivot * x[3];
    }

    fn dh_dx(&self, _x: &DVector<f64>, out: &mut DMatrix<f64>) {
        zeroed_matrix(out, 2, 4);
        out[(0, 2)] = -self.params.cart;
        out[(1, 3)] = -self.params.pivot;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;
    use cl1::numerics::central_jacobian;

    #[test]
    fn jacobian_matches_central_differences_and_values_are_linear_friction() {
        let h = CartPoleFriction::default();
        let x = DVector::from_vec(vec![0.4, -0.3, 1.5, -2.0]);
        let (mut a, mut fd, mut v) = (
            DMatrix::zeros(0, 0),
            DMatrix::zeros(0, 0),
            DVector::zeros(0),
        );
        h.dh_dx(&x, &mut a);
        central_jacobian(2, &x, &mut fd, |x, y| h.h(x, y));
        assert_relative_eq!(a, fd, epsilon = 1e-9);
        h.h(&x, &mut v);
        assert_relative_eq!(v, DVector::from_vec(vec![-0.3, 0.2]), epsilon = 1e-15);
    }
}
