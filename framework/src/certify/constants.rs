//! The constants of the tube conditions (theory.md §6.2): suprema over a set containing every
//! state of the tube — the system's state bounds `𝕏`, since the planner keeps `x_d` inside `𝕏`
//! tightened by the tube's coordinate margins. Most are sampled maxima (see
//! `certify::sampled_constants`), not proven suprema.

use serde::{Deserialize, Serialize};

use super::provenance::Provenance;
use crate::error::{Error, Result};

/// Every constant §6.3 needs, evaluated on the tube set.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TubeConstants {
    /// `α̲`: `α̲ I ⪯ M(x)`.
    pub alpha_lower: f64,
    /// `ᾱ`: `M(x) ⪯ ᾱ I`.
    pub alpha_upper: f64,
    /// Contraction rate `λ` of the CCM.
    pub lambda: f64,
    /// `Δ_ΘB = sup ‖M^{1/2}B‖`.
    pub theta_b: f64,
    /// `Δ_B† = sup ‖B†‖`.
    pub b_pinv: f64,
    /// `Δ_Ḃ† = sup ‖d/dt B†(x(t))‖` (0 for constant `B`).
    pub b_pinv_rate: f64,
    /// `sup ‖B‖`.
    pub b_norm: f64,
    /// `sup ‖f̄(x)‖` on the tube set.
    pub drift_norm: f64,
    /// `sup ‖f̄_I(x)‖`: the drift of the coordinates `I` that `h̃` depends on (the GP's
    /// inputs), on the tube set.
    #[serde(default)]
    pub input_drift_norm: f64,
    /// `sup ‖B_I(x)‖`: the rows of `B` of those coordinates.
    #[serde(default)]
    pub input_b_norm: f64,
    /// `sup ‖B_I(x)E‖` along the uncertainty's directions `E` (`= ‖B_I‖` without them).
    #[serde(default)]
    pub input_b_dir_norm: f64,
    /// `Δ_h̃ = Δ_{h−ν}` (theory.md §3).
    pub h_tilde: f64,
    /// `Δ_∂h̃ = Δ_{∂(h−ν)}`.
    pub h_tilde_jacobian: f64,
    /// `Δ_{u_d} ≥ ‖u_d‖` along the plan.
    pub u_d: f64,
    /// `Δ_{u_fb} ≥ ‖u_c − u_d‖`: the sampled gain `max ‖k‖/√E` times the Riemannian distance
    /// bound `D̄ = √α̲ ρ` of the tube (every term of the tube bound bounds `D = √E`).
    pub u_feedback: f64,
    /// The tube radius `ρ` these constants were evaluated for.
    #[serde(default)]
    pub rho: f64,
    /// `Δ_{ẋ_d} ≥ ‖(f̄(x_d) + Bu_d)_I‖` along the plan, if assumed.
    #[serde(default)]
    pub reference_rate: Option<f64>,
    /// `L_I = sup ‖∂f̄_I/∂x‖`.
    #[serde(default)]
    pub input_drift_lipschitz: f64,
    /// `sup ‖M^{1/2}B‖` over all input directions (`= Δ_ΘB` without directions `E`): the
    /// feedback hold is not along `E` (theory.md §6.8).
    #[serde(default)]
    pub theta_b_full: f64,
    /// `sup ‖B‖` over all input directions (`= ‖B‖` without directions `E`).
    #[serde(default)]
    pub b_full_norm: f64,
    /// `sup ‖∂ν/∂x_I‖` of the learned mean (0 for the nominal model).
    #[serde(default)]
    pub mean_jacobian: f64,
    /// `L_f† = ‖A‖_F ≥ sup ‖B†∂f/∂x‖` of the nominal drift (0 when the drift's actuated rows
    /// are constant), `A ≥ |B†∂f/∂x|` entrywise (theory.md §6.8).
    #[serde(default)]
    pub pinv_drift_jacobian: f64,
    /// `Δ_p⁰ = ‖Av⁰‖`: the predictor hold's rate without the adaptive input, from `A` and the
    /// coordinates' rate bounds `v⁰` (theory.md §6.8; 0 when `A = 0`).
    #[serde(default)]
    pub predictor_hold_base: f64,
    /// `Δ_p¹ = ‖Av¹‖`, `v¹_j = ‖(BE)_{j,:}‖`: the predictor hold's rate per unit of
    /// `‖u_a + h̃‖`.
    #[serde(default)]
    pub predictor_hold_slope: f64,
    /// `Δ_k̇` of the CCM feedback along the loop without the uncertainty's input
    /// (`‖∂_{(ẋ_d, ẋ)} k‖` with `w = 0`), at this `ρ` (theory.md §6.8).
    #[serde(default)]
    pub feedback_rate: f64,
    /// `sup ‖(∂k/∂x) B E‖`: the feedback's rate per unit of `‖u_a + h̃‖`, at this `ρ`.
    #[serde(default)]
    pub feedback_input_gain: f64,
    /// `sup ‖(∂k/∂x) B‖` over all input directions: the feedback's rate per unit of its own
    /// hold error `‖k_k − k(t)‖`, at this `ρ`.
    #[serde(default)]
    pub feedback_self_gain: f64,
    /// How each constant was obtained (by field name).
    #[serde(default)]
    pub provenance: Provenance,
}

impl TubeConstants {
    /// Checks that every constant is finite and non-negative, and `0 < α̲ ≤ ᾱ`, `λ > 0`.
    pub fn validate(&self) -> Result<()> {
        let all = [
            ("alpha_lower", self.alpha_lower),
            ("alpha_upper", self.alpha_upper),
            ("lambda", self.lambda),
            ("theta_b", self.theta_b),
            ("b_pinv", self.b_pinv),
            ("b_pinv_rate", self.b_pinv_rate),
            ("b_norm", self.b_norm),
            ("drift_norm", self.drift_norm),
            ("input_drift_norm", self.input_drift_norm),
            ("input_b_norm", self.input_b_norm),
            ("input_b_dir_norm", self.input_b_dir_norm),
            ("h_tilde", self.h_tilde),
            ("h_tilde_jacobian", self.h_tilde_jacobian),
            ("u_d", self.u_d),
            ("u_feedback", self.u_feedback),
            ("rho", self.rho),
            ("reference_rate", self.reference_rate.unwrap_or(0.0)),
            ("input_drift_lipschitz", self.input_drift_lipschitz),
            ("theta_b_full", self.theta_b_full),
            ("b_full_norm", self.b_full_norm),
            ("mean_jacobian", self.mean_jacobian),
            ("pinv_drift_jacobian", self.pinv_drift_jacobian),
            ("predictor_hold_base", self.predictor_hold_base),
            ("predictor_hold_slope", self.predictor_hold_slope),
            ("feedback_rate", self.feedback_rate),
            ("feedback_input_gain", self.feedback_input_gain),
            ("feedback_self_gain", self.feedback_self_gain),
        ];
        if let Some((name, v)) = all.iter().find(|(_, v)| !(v.is_finite() && *v >= 0.0)) {
            return Err(Error::setting(
                *name,
                format!("tube constant must be finite and ≥ 0, got {v}"),
            ));
        }
        if !(self.alpha_lower > 0.0 && self.alpha_lower <= self.alpha_upper && self.lambda > 0.0) {
            return Err(Error::setting(
                "alpha_lower",
                format!(
                    "need 0 < α̲ ≤ ᾱ and λ > 0, got α̲ = {}, ᾱ = {}, λ = {}",
                    self.alpha_lower, self.alpha_upper, self.lambda
                ),
            ));
        }
        Ok(())
    }

    /// `√(ᾱ/α̲)`: the metric's condition factor on the initial error.
    pub fn condition_factor(&self) -> f64 {
        (self.alpha_upper / self.alpha_lower).sqrt()
    }

    /// `Δ_ẋ`, the rate bound that `Δ_ḣ̃ = Δ_∂h̃ Δ_ẋ` needs, for an adaptive input bounded by
    /// `theta_max` [DER, sharpened]: since `h̃ = h − ν` depends only on the GP's input
    /// coordinates `x_I`, `d/dt h̃ = ∂h̃/∂x_I · ẋ_I`, so only the rate of those coordinates
    /// enters: `Δ_ẋ = sup‖f̄_I‖ + sup‖B_I‖(Δ_{u_d} + Δ_{u_fb}) + sup‖B_I E‖(θ_max + Δ_h̃)`
    /// (`u_a + h̃ ∈ span E`; `E = I` without directions).
    ///
    /// With a plan rate `Δ_{ẋ_d}` the drift and the plan's input are bounded together:
    /// `ẋ_I = (f̄(x_d) + Bu_d)_I + (f̄_I(x) − f̄_I(x_d)) + B_I k + B_I(u_a + h̃)`, so
    /// `Δ_ẋ ≤ Δ_{ẋ_d} + L_I ρ + ‖B_I‖Δ_{u_fb} + ‖B_I E‖(θ_max + Δ_h̃)` (constant `B`); the
    /// smaller of the two forms is used.
    ///
    /// The full-state form `sup‖f̄‖ + sup‖B‖(…)` (theory.md §6.2) is also valid but, for
    /// the planar quadrotor, multiplies every input by `‖B‖ = √2 l/J ≈ 92` although the
    /// drag's inputs `(v_x, v_z)` see only `‖B_I‖ = √2/m ≈ 2.9`; the full form makes the
    /// piecewise-constant law's condition `2‖B†‖‖B‖T_sΔ_∂h̃Δ_B < 1` unsatisfiable at 1 kHz.
    pub fn state_rate(&self, theta_max: f64) -> f64 {
        let general = self.input_drift_norm + self.input_b_norm * (self.u_d + self.u_feedback);
        let along_plan = self.reference_rate.map(|r| {
            r + self.input_drift_lipschitz * self.rho + self.input_b_norm * self.u_feedback
        });
        along_plan.map_or(general, |p| p.min(general))
            + self.input_b_dir_norm * (theta_max + self.h_tilde)
    }

    /// `Δ_p = Δ_p⁰ + Δ_p¹(θ_max + Δ_h̃) + sup‖∂ν/∂x_I‖ Δ_ẋ ≥ sup ‖B† d f̄(x(t))/dt‖` for a
    /// constant `B` (`B†f̄ = B†f + ν`, and `ν` depends on `x_I` only; theory.md §6.8).
    pub fn predictor_hold_rate(&self, theta_max: f64) -> f64 {
        let nominal = if self.pinv_drift_jacobian > 0.0 {
            self.predictor_hold_base + self.predictor_hold_slope * (theta_max + self.h_tilde)
        } else {
            0.0
        };
        nominal + self.mean_jacobian * self.state_rate(theta_max)
    }

    /// `Δ_k̇ = (feedback_rate + feedback_input_gain·W)/(1 − feedback_self_gain·T)` for
    /// `W ≥ ‖u_a + h̃‖` along the loop and period `T` (∞ when `feedback_self_gain·T ≥ 1`): the
    /// held feedback's own error `‖k_k − k(t)‖ ≤ TΔ_k̇` feeds back into the state's rate
    /// (theory.md §6.8).
    pub fn feedback_rate_at(&self, input_error: f64, period: f64) -> f64 {
        let contraction = 1.0 - self.feedback_self_gain * period;
        if contraction.is_nan() || contraction <= 0.0 {
            return f64::INFINITY;
        }
        (self.feedback_rate + self.feedback_input_gain * input_error) / contraction
    }
}
