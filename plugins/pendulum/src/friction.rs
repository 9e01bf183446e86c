//! The pendulum's true matched uncertainty: `h(x) = −c ω + e sin θ`, a viscous friction `c`
//! (N·m·s) and a gravity-torque error `e` (N·m). The error is given either as a torque
//! (`gravity_error = e`) or as the mass error `Δm` (kg) it comes from, `e = Δm g l`, with the
//! pendulum's own `g` and `l` read from the system ([`ControlAffineSystem::parameters`]), so
//! the truth's table does not repeat them.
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
    /// Gravity-torque error `e` (N·m). Excludes `mass_error`; neither: `e = 0`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub gravity_error: Option<f64>,
    /// Mass error `Δm` (kg) of the pendulum's point mass: `e = Δm g l` with the system's `g`
    /// and `l`. Excludes `gravity_error`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub mass_error: Option<f64>,
}

impl Default for PendulumFrictionParams {
    fn default() -> Self {
        Self {
            friction: 0.5,
            gravity_error: None,
            mass_error: None,
        }
    }
}

/// The pendulum parameters a mass error is converted with (read from the system).
#[derive(Deserialize)]
struct Lever {
    gravity: f64,
    length: f64,
}

/// `h(x) = −c ω + e sin θ` on the pendulum's `x = (θ, ω)`.
#[derive(Debug, Clone, PartialEq)]
pub struct PendulumFriction {
    friction: f64,
    gravity_error: f64,
}

impl PendulumFriction {
    /// A friction term with validated parameters (`c ≥ 0`, all finite, at most one of
    /// `gravity_error` and `mass_error`) for `system`, whose `gravity` and `length` convert a
    /// `mass_error` (read only then).
    pub fn new(params: PendulumFrictionParams, system: &dyn ControlAffineSystem) -> Result<Self> {
        if !(params.friction.is_finite() && params.friction >= 0.0) {
            return Err(Error::setting(
                "friction",
                format!(
                    "expected a non-negative finite number, got {}",
                    params.friction
                ),
            ));
        }
        for (name, v) in [
            ("gravity_error", params.gravity_error),
            ("mass_error", params.mass_error),
        ] {
            if let Some(v) = v.filter(|v| !v.is_finite()) {
                return Err(Error::setting(
                    name,
                    format!("expected a finite number, got {v}"),
                ));
            }
        }
        let gravity_error = match (params.gravity_error, params.mass_error) {
            (Some(_), Some(_)) => {
                return Err(Error::setting(
                    "mass_error",
                    "give the gravity error once: `gravity_error` (N·m) or `mass_error` (kg, \
                     e = Δm g l with the pendulum's g and l), not both",
                ));
            }
            (Some(e), None) => e,
            (None, Some(dm)) => {
                let p: Lever = cl1::system::read_parameters(system, "pendulum_friction")?;
                dm * p.gravity * p.length
            }
            (None, None) => 0.0,
        };
        Ok(Self {
            friction: params.friction,
            gravity_error,
        })
    }

    /// The gravity-torque error `e` in N·m.
    pub fn gravity_error(&self) -> f64 {
        self.gravity_error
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
        out[0] = -self.friction * x[1] + self.gravity_error * x[0].sin();
    }
    fn dh_dx(&self, x: &DVector<f64>, out: &mut DMatrix<f64>) {
        out.resize_mut(1, 2, 0.0);
        out[(0, 0)] = self.gravity_error * x[0].cos();
        out[(0, 1)] = -self.friction;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{InvertedPendulum, InvertedPendulumParams};
    use cl1::numerics::central_jacobian;

    fn pendulum(length: f64) -> InvertedPendulum {
        InvertedPendulum::new(InvertedPendulumParams {
            length,
            ..Default::default()
        })
        .unwrap()
    }

    #[test]
    fn analytic_jacobian_matches_central_differences() {
        let h = PendulumFriction::new(
            PendulumFrictionParams {
                friction: 0.4,
                gravity_error: Some(0.7),
                mass_error: None,
            },
            &pendulum(1.0),
        )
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
        let p = PendulumFrictionParams {
            friction: -0.1,
            ..Default::default()
        };
        assert!(PendulumFriction::new(p, &pendulum(1.0)).is_err());
    }

    /// A mass error is converted with the system's `g` and `l`: the same `h(x)` as the torque
    /// `Δm g l` repeated by hand, following the pendulum's length; both forms at once are an
    /// error naming `mass_error`.
    #[test]
    fn a_mass_error_reads_g_and_l_from_the_system() {
        let (dm, friction) = (0.25, 0.5);
        for length in [1.0, 0.6] {
            let system = pendulum(length);
            let by_hand = PendulumFriction::new(
                PendulumFrictionParams {
                    friction,
                    gravity_error: Some(dm * 9.81 * length),
                    mass_error: None,
                },
                &system,
            )
            .unwrap();
            let from_system = PendulumFriction::new(
                PendulumFrictionParams {
                    friction,
                    gravity_error: None,
                    mass_error: Some(dm),
                },
                &system,
            )
            .unwrap();
            for x in [[0.4, -1.3], [-0.9, 2.0], [0.0, 0.0]] {
                let x = DVector::from_column_slice(&x);
                let (mut a, mut b) = (DVector::zeros(0), DVector::zeros(0));
                by_hand.h(&x, &mut a);
                from_system.h(&x, &mut b);
                assert_eq!(a, b, "l = {length}, x = {x}");
            }
        }
        let both = PendulumFrictionParams {
            friction,
            gravity_error: Some(0.4),
            mass_error: Some(dm),
        };
        match PendulumFriction::new(both, &pendulum(1.0)) {
            Err(Error::InvalidSetting { name, reason }) => {
                assert_eq!(name, "mass_error");
                assert!(reason.contains("not both"), "{reason}");
            }
            other => panic!("expected an error at mass_error, got {other:?}"),
        }
    }
}
