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
    /// `Δ_{ẋ_d}` over the coordinates `I` at the knots (`None`: not assumed; the general form
    /// is used): `max_k max(‖g_k(x_k)‖, ‖g_k(x_{k+1})‖)`, `g_k(x) = (f̄(x) + Bu_{d,k})_I`.
    pub input_rate: Option<f64>,
    /// `max_k ‖P_D(x_{k+1} − x_k)‖` (angles wrapped) over the coordinates `D` the learned drift
    /// depends on (the system's drift coordinates and the GP's inputs; every coordinate when
    /// the system does not name them): between knots the plan's state is within half of it
    /// of a knot in those coordinates, so `Δ_{ẋ_d} + L_I·max_step/2` bounds the rate on the
    /// whole plan (the input is held between knots, and `∂f̄_I/∂x` vanishes elsewhere).
    #[serde(default)]
    pub max_step: Option<f64>,
}

impl PlanBounds {
    /// Only an input bound.
    pub fn input(input_norm: f64) -> Self {
        Self {
            input_norm,
            input_rate: None,
            max_step: None,
        }
    }

    /// The bounds of `plan` on `model`: `max_k ‖u_d,k‖` (exact: the input is held between
    /// knots), the rate at the knots with the held input at both ends of each interval, and
    /// the largest step between knots.
    pub fn of(plan: &Trajectory, model: &LearnedModel, inputs: &[usize]) -> Self {
        let (n, m) = (plan.state_dim(), plan.input_dim());
        let (mut b, mut nu, mut dx) = (DMatrix::zeros(n, m), DVector::zeros(m), DVector::zeros(n));
        let (mut x, mut u) = (DVector::zeros(n), DVector::zeros(m));
        let (mut rate, mut step) = (0.0f64, 0.0f64);
        let angles = model.system().angle_coordinates();
        let depends: Vec<usize> = match model.system().drift_bounds() {
            Some(d) => (0..n)
                .filter(|i| d.drift_coordinates().contains(i) || inputs.contains(i))
                .collect(),
            None => (0..n).collect(),
        };
        for k in 0..plan.len() {
            u.copy_from(&plan.inputs().column(k));
            for j in [k, k + 1] {
                if j >= plan.len() {
                    continue;
                }
                x.copy_from(&plan.states().column(j));
                model.dynamics(&x, &u, &mut b, &mut nu, &mut dx);
                rate = rate.max(inputs.iter().map(|&i| dx[i] * dx[i]).sum::<f64>().sqrt());
            }
            if k + 1 < plan.len() {
                let d2: f64 = depends
                    .iter()
                    .map(|&i| {
                        let mut d = plan.states()[(i, k + 1)] - plan.states()[(i, k)];
                        if angles.contains(&i) {
                            d = crate::numerics::wrap_angle(d);
                        }
                        d * d
                    })
                    .sum();
                step = step.max(d2.sqrt());
            }
        }
        Self {
            input_norm: plan.max_input_norm(),
            input_rate: Some(rate),
            max_step: Some(step),
        }
    }

    /// Both bounds scaled by `factor` (a margin).
    pub fn scaled(self, factor: f64) -> Self {
        Self {
            input_norm: factor * self.input_norm,
            input_rate: self.input_rate.map(|r| factor * r),
            max_step: self.max_step.map(|s| factor * s),
        }
    }

    /// Whether `self` respects `assumed`.
    pub fn within(&self, assumed: &PlanBounds) -> bool {
        let le = |mine: Option<f64>, theirs: Option<f64>| match (mine, theirs) {
            (_, None) => true,
            (Some(r), Some(a)) => r <= a,
            (None, Some(_)) => false,
        };
        self.input_norm <= assumed.input_norm
            && le(self.input_rate, assumed.input_rate)
            && le(self.max_step, assumed.max_step)
    }

    /// The componentwise maximum.
    pub fn max(self, other: PlanBounds) -> Self {
        Self {
            input_norm: self.input_norm.max(other.input_norm),
            input_rate: match (self.input_rate, other.input_rate) {
                (Some(a), Some(b)) => Some(a.max(b)),
                (a, b) => a.or(b),
            },
            max_step: match (self.max_step, other.max_step) {
                (Some(a), Some(b)) => Some(a.max(b)),
                (a, b) => a.or(b),
            },
        }
    }
}
