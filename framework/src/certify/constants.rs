//! The constants of the tube conditions (math.md §6.2), all suprema over the tube set
//! `𝕏_ρ` (the planning box enlarged by `ρ`).

use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};

/// Every constant §6.3 needs, evaluated on `𝕏_ρ`.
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
    /// `sup ‖f̄(x)‖` on `𝕏_ρ`.
    pub drift_norm: f64,
    /// `Δ_h̃ = Δ_{h−ν}` (math.md §3).
    pub h_tilde: f64,
    /// `Δ_∂h̃ = Δ_{∂(h−ν)}`.
    pub h_tilde_jacobian: f64,
    /// `Δ_{u_d} ≥ ‖u_d‖` along the plan.
    pub u_d: f64,
    /// `Δ_{u_fb} ≥ ‖u_c − u_d‖` (math.md §4.8, with `d̄ = √ᾱ ρ`).
    pub u_feedback: f64,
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
            ("h_tilde", self.h_tilde),
            ("h_tilde_jacobian", self.h_tilde_jacobian),
            ("u_d", self.u_d),
            ("u_feedback", self.u_feedback),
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

    /// `Δ_ẋ = sup‖f̄‖ + sup‖B‖(Δ_{u_d} + Δ_{u_fb} + θ_max + Δ_h̃)` for an adaptive input bounded
    /// by `theta_max`.
    pub fn state_rate(&self, theta_max: f64) -> f64 {
        self.drift_norm + self.b_norm * (self.u_d + self.u_feedback + theta_max + self.h_tilde)
    }
}
