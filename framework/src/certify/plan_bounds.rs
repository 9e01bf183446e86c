//! What the certificate assumes about the plan (seed Assumption 1): `Δ_{u_d} ≥ ‖u_d(t)‖` and
//! the rate of the uncertainty's input coordinates along the plan,
//! `Δ_{ẋ_d} ≥ ‖(f̄(x_d) + B u_d)_I‖`, which lets `Δ_ẋ` keep the cancellation between drift
//! and input (a hovering quadrotor's `−g cos φ + (u₁ + u₂)/m ≈ 0`) instead of bounding
//! `‖f̄_I‖` and `‖B_I u_d‖` apart (math.md §6.2 [DER, sharpened]).

use nalgebra::{DMatrix, DVector};
use serde::{Deserialize, Serialize};

use crate::learned::LearnedModel;
use crate::trajectory::Trajectory;

/// Bounds a plan must respect for the certificate to apply.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct PlanBounds {
    /// `Δ_{u_d}`.
    pub input_norm: f64,
    /// `Δ_{ẋ_d}` over the coordinates `I` (`None`: not assumed; the general form is used).
    pub input_rate: Option<f64>,
}

impl PlanBounds {
    /// Only an input bound.
    pub fn input(input_norm: f64) -> Self {
        Self {
            input_norm,
            input_rate: None,
        }
    }

    /// The bounds of `plan` on `model`: `max_k ‖u_d,k‖` and `max_k ‖(f̄(x_d,k) + Bu_d,k)_I‖`.
    pub fn of(plan: &Trajectory, model: &LearnedModel, inputs: &[usize]) -> Self {
        let (n, m) = (plan.state_dim(), plan.input_dim());
        let (mut b, mut nu, mut dx) = (DMatrix::zeros(n, m), DVector::zeros(m), DVector::zeros(n));
        let (mut x, mut u) = (DVector::zeros(n), DVector::zeros(m));
        let mut rate = 0.0f64;
        for k in 0..plan.len() {
            x.copy_from(&plan.states().column(k));
            u.copy_from(&plan.inputs().column(k));
            model.dynamics(&x, &u, &mut b, &mut nu, &mut dx);
            rate = rate.max(inputs.iter().map(|&i| dx[i] * dx[i]).sum::<f64>().sqrt());
        }
        Self {
            input_norm: plan.max_input_norm(),
            input_rate: Some(rate),
        }
    }

    /// Both bounds scaled by `factor` (a margin).
    pub fn scaled(self, factor: f64) -> Self {
        Self {
            input_norm: factor * self.input_norm,
            input_rate: self.input_rate.map(|r| factor * r),
        }
    }

    /// Whether `self` respects `assumed`.
    pub fn within(&self, assumed: &PlanBounds) -> bool {
        self.input_norm <= assumed.input_norm
            && match (self.input_rate, assumed.input_rate) {
                (_, None) => true,
                (Some(r), Some(a)) => r <= a,
                (None, Some(_)) => false,
            }
    }

    /// The componentwise maximum.
    pub fn max(self, other: PlanBounds) -> Self {
        Self {
            input_norm: self.input_norm.max(other.input_norm),
            input_rate: match (self.input_rate, other.input_rate) {
                (Some(a), Some(b)) => Some(a.max(b)),
                (a, b) => a.or(b),
            },
        }
    }
}
