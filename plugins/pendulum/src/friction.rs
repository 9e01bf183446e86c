//! The pendulum's true matched uncertainty: `h(x) = −c ω + e sin θ`, a viscous friction `c`
//! (N·m·s) and a gravity-torque error `e` (N·m; `e = Δm g l` for a mass error `Δm`).
//!
//! On `|ω| ≤ ω_max`: `|h| ≤ c ω_max + |e|` and `‖∂h/∂x‖ = ‖(e cos θ, −c)‖ ≤ √(c² + e²)`.

use cl1::{ControlAffineSystem, Error, Result, Uncertainty};
use nalgebra::{DMatrix, DVector};
use serde::{Deserialize, Serialize};

/// Parameters of [`PendulumFriction`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PendulumFrictionParams {
    /// Viscous friction `c ≥ 0` (N·m·s, default 0.5).
    pub friction: f64,
    /// Gravity-torque error `e` (N·m, default 0).
    pub gravity_error: f64,
}

impl Default for PendulumFrictionParams {
    fn default() -> Self {
        Self {
            friction: 0.5,
            gravity_error: 0.0,
        }
    }
}

/// `h(x) = −c ω + e sin θ` on the pendulum's `x = (θ, ω)`.
#[derive(Debug, Clone, PartialEq)]
pub struct PendulumFriction {
    params: PendulumFrictionParams,
}

impl PendulumFriction {
    /// A friction term with validated parameters (`c ≥ 0`, both finite).
    pub fn new(params: PendulumFrictionParams) -> Result<Self> {
        if !(params.friction.is_finite() && params.friction >= 0.0) {
            return Err(Error::setting(
                "friction",
                format!(
                    "expected a non-negative finite number, got {}",
                    params.friction
                ),
            ));
        }
        if !params.gravity_error.is_finite() {
            return Err(Error::setting(
                "gravity_error",
                format!("expected a finite number, got {}", params.gravity_error),
            ));
        }
        Ok(Self { params })
    }
}

/// The uncertainty is written for `inverted_pendulum` only: an error at the factory's `name`.
pub(crate) fn require_pendulum(system: &dyn ControlAffineSystem) -> Result<()> {
    if system.name() == "inverted_pendulum" {
        Ok(())
    } else {
        Err(Error::setting(
            "name",
            format!(
                "`pendulum_friction` is the uncertainty of `inverted_pendulum`, not of `{}`",
                system.name()
            ),
        ))
    }
}

impl Uncertainty for PendulumFriction {
    fn name(&self) -> &str {
        "pendulum_friction"
    }
    fn state_dim(&self) -> usize {
        2
    }
    fn input_dim(&self) -> usize {
        1
    }
    fn h(&self, x: &DVector<f64>, out: &mut DVector<f64>) {
        out.resize_vertically_mut(1, 0.0);
        out[0] = -self.params.friction * x[1] + self.params.gravity_error * x[0].sin();
    }
    fn dh_dx(&self, x: &DVector<f64>, out: &mut DMatrix<f64>) {
        out.resize_mut(1, 2, 0.0);
        out[(0, 0)] = self.params.gravity_error * x[0].cos();
        out[(0, 1)] = -self.params.friction;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use cl1::numerics::central_jacobian;

    #[test]
    fn analytic_jacobian_matches_central_differences() {
        let h = PendulumFriction::new(PendulumFrictionParams {
            friction: 0.4,
            gravity_error: 0.7,
        })
        .unwrap();
        let x = DVector::from_column_slice(&[0.4, -1.3]);
        let mut analytic = DMatrix::zeros(0, 0);
        h.dh_dx(&x, &mut analytic);
        let mut fd = DMatrix::zeros(0, 0);
        central_jacobian(1, &x, &mut fd, |x, y| h.h(x, y));
        assert!((&analytic - &fd).amax() < 1e-8, "{analytic} vs {fd}");
    }

    #[test]
    fn negative_friction_is_refused() {
        assert!(
            PendulumFriction::new(PendulumFrictionParams {
                friction: -0.1,
                gravity_error: 0.0
            })
            .is_err()
        );
    }
}
