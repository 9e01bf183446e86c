//! The tube conditions of theory.md §6.3 [DER] and the uniform ultimate bound.
//!
//! * filter: `ζ_ω = (Δ_ΘB/√α̲)[Δ_h̃/(ω − λ) + Δ_ḣ̃/(λω)] < ε`, `ω > λ`;
//! * projection law: `ζ_Γ = (Δ_ΘB/(λ√α̲))((2ω + ‖A_m‖)Δ_B† + Δ_Ḃ†) x̄_Γ < ρ_a`,
//!   `x̄_Γ = √(θ_m/(λ_min(P)Γ))`, `θ_m = μ̄² + 2(λ_max(P)/λ_min(Q)) μ̄ Δ_ḣ̃`,
//!   `μ̄ = θ_max + Δ_h̃` (§5.6);
//! * piecewise-constant law: `ζ_Ts = (Δ_ΘB/√α̲)[T_sΔ_h̃ + (1 − e^{−ωT_s})Δ_h̃/(ω − λ) + ē_Ts/λ] < ρ_a`,
//!   `ē_Ts = ‖B†‖‖B‖[(1 − e^{−a_sT_s})Δ_h̃ + 2T_sΔ_ḣ̃]` (§5.3);
//! * UUB: `δ̂(ω, T) = e^{−λT}(√(E₀/α̲) + Δ_ΘBΔ_h̃/(√α̲(ω − λ))) + Δ_ΘBΔ_ḣ̃/(√α̲λω) + ρ_a`,
//!   `E₀ ≤ ᾱ r₀²`;
//!
//! with `Δ_ḣ̃ = Δ_∂h̃ Δ_ẋ` (`Δ_ẋ` over the GP's input coordinates, see
//! [`TubeConstants::state_rate`]). The bound on the adaptive input, `θ_max`, is the projection
//! radius `√(1 + ε_θ)Δ_h̃` for the projection law and `Δ_h̃ + ē_Ts` for the piecewise-constant
//! law (`‖u_a‖ ≤ ‖C‖_L1 sup‖μ̂‖`, `‖C‖_L1 = 1`); the latter is solved in closed form since
//! `ē_Ts` depends on `θ_max` through `Δ_ẋ`.

use serde::{Deserialize, Serialize};

use super::constants::TubeConstants;
use crate::error::{Error, Result};

/// The adaptation law and the predictor as the conditions see them.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "law", rename_all = "snake_case")]
pub enum LawParameters {
    /// Projection law, `A_m = −a_sI`, `Q = I` (so `P = I/(2a_s)`).
    Projection {
        /// `Γ`.
        rate: f64,
        /// `ε_θ` of the projection operator.
        epsilon_theta: f64,
        /// `a_s`.
        a_s: f64,
    },
    /// Piecewise-constant law with sample period `T_s`, `A_m = −a_sI`.
    PiecewiseConstant {
        /// `T_s`.
        sample_period: f64,
        /// `a_s`.
        a_s: f64,
    },
}

/// The quantities derived from the constants for one law.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Derived {
    /// Bound on `‖u_a‖` (and on `‖μ̂‖`).
    pub theta_max: f64,
    /// `Δ_ẋ`.
    pub state_rate: f64,
    /// `Δ_ḣ̃ = Δ_∂h̃ Δ_ẋ`.
    pub h_tilde_rate: f64,
    /// `ē_Ts` (piecewise-constant law) or `x̄_Γ` (projection law).
    pub adaptation_error: f64,
}

/// Evaluates `θ_max`, `Δ_ẋ`, `Δ_ḣ̃` and the law's error term.
pub fn derive(c: &TubeConstants, law: &LawParameters) -> Result<Derived> {
    match *law {
        LawParameters::Projection {
            rate,
            epsilon_theta,
            a_s,
        } => {
            let theta_max = (1.0 + epsilon_theta).sqrt() * c.h_tilde;
            let state_rate = c.state_rate(theta_max);
            let h_tilde_rate = c.h_tilde_jacobian * state_rate;
            // A_m = −a_s I, Q = I: P = I/(2a_s), λ_min(P) = λ_max(P) = 1/(2a_s), λ_min(Q) = 1.
            let p = 1.0 / (2.0 * a_s);
            let mu_bar = theta_max + c.h_tilde;
            let theta_m = mu_bar * mu_bar + 2.0 * p * mu_bar * h_tilde_rate;
            Ok(Derived {
                theta_max,
                state_rate,
                h_tilde_rate,
                adaptation_error: (theta_m / (p * rate)).sqrt(),
            })
        }
        LawParameters::PiecewiseConstant {
            sample_period: ts,
            a_s,
        } => {
            // θ = Δ + ē, ē = k[(1 − e^{−a_sT})Δ + 2TΔ_∂ Δ_ẋ(θ)], k = ‖B†‖‖B‖, with
            // Δ_ẋ(θ) = Δ_ẋ(0) + ‖B_I E‖θ affine in θ: solved in closed form.
            let k = c.b_pinv * c.b_norm;
            let d = c.h_tilde;
            let lin = 2.0 * k * ts * c.h_tilde_jacobian * c.input_b_dir_norm;
            if lin >= 1.0 {
                return Err(Error::setting(
                    "sample_period",
                    format!(
                        "T_s = {ts} s is too long for the piecewise-constant law: 2‖B†‖‖B‖T_sΔ_∂h̃‖B_I E‖ = {lin:.3} ≥ 1; raise `controller.rate_hz` above {:.4} Hz (keep `simulation.plant_step` a divisor of 1/rate_hz)",
                        lin / ts
                    ),
                ));
            }
            let base = d + k
                * ((1.0 - (-a_s * ts).exp()) * d
                    + 2.0 * ts * c.h_tilde_jacobian * c.state_rate(0.0));
            let theta_max = base / (1.0 - lin);
            let state_rate = c.state_rate(theta_max);
            let h_tilde_rate = c.h_tilde_jacobian * state_rate;
            let e_ts = k * ((1.0 - (-a_s * ts).exp()) * d + 2.0 * ts * h_tilde_rate);
            Ok(Derived {
                theta_max,
                state_rate,
                h_tilde_rate,
                adaptation_error: e_ts,
            })
        }
    }
}

/// `ζ_ω` (∞ for `ω ≤ λ`).
pub fn zeta_omega(c: &TubeConstants, d: &Derived, omega: f64) -> f64 {
    if omega <= c.lambda {
        return f64::INFINITY;
    }
    c.theta_b / c.alpha_lower.sqrt()
        * (c.h_tilde / (omega - c.lambda) + d.h_tilde_rate / (c.lambda * omega))
}

/// The smallest `ω > λ` with `ζ_ω ≤ ε`: the larger root of
/// `εω² − (ελ + A + B)ω + Bλ = 0`, `A = cΔ_h̃`, `B = cΔ_ḣ̃/λ`, `c = Δ_ΘB/√α̲`.
pub fn minimal_bandwidth(c: &TubeConstants, d: &Derived, epsilon: f64) -> f64 {
    let s = c.theta_b / c.alpha_lower.sqrt();
    let (a, b) = (s * c.h_tilde, s * d.h_tilde_rate / c.lambda);
    let p = epsilon * c.lambda + a + b;
    let disc = (p * p - 4.0 * epsilon * b * c.lambda).max(0.0);
    ((p + disc.sqrt()) / (2.0 * epsilon)).max(c.lambda * (1.0 + 1e-12))
}

/// `ζ_Γ` or `ζ_Ts` for the law at bandwidth `ω`.
pub fn zeta_adaptation(c: &TubeConstants, d: &Derived, law: &LawParameters, omega: f64) -> f64 {
    let s = c.theta_b / c.alpha_lower.sqrt();
    match *law {
        LawParameters::Projection { a_s, .. } => {
            s / c.lambda * ((2.0 * omega + a_s) * c.b_pinv + c.b_pinv_rate) * d.adaptation_error
        }
        LawParameters::PiecewiseConstant {
            sample_period: ts, ..
        } => {
            if omega <= c.lambda {
                return f64::INFINITY;
            }
            s * (ts * c.h_tilde
                + (1.0 - (-omega * ts).exp()) * c.h_tilde / (omega - c.lambda)
                + d.adaptation_error / c.lambda)
        }
    }
}

/// The smallest `Γ` with `ζ_Γ ≤ ρ_a` (projection law, §6.3).
pub fn minimal_rate(c: &TubeConstants, law: &LawParameters, omega: f64, rho_a: f64) -> Result<f64> {
    let LawParameters::Projection {
        epsilon_theta, a_s, ..
    } = *law
    else {
        return Err(Error::setting(
            "law",
            "a minimal Γ exists only for the projection law",
        ));
    };
    // ζ_Γ ∝ Γ^{−1/2}: evaluate at Γ = 1 and scale.
    let unit = LawParameters::Projection {
        rate: 1.0,
        epsilon_theta,
        a_s,
    };
    let d = derive(c, &unit)?;
    let z1 = zeta_adaptation(c, &d, &unit, omega);
    Ok((z1 / rho_a).powi(2))
}

/// `δ̂(ω, T)` (theory.md §6.3, UUB) for initial error `r₀`.
pub fn ultimate_bound(
    c: &TubeConstants,
    d: &Derived,
    omega: f64,
    rho_a: f64,
    r0: f64,
    t: f64,
) -> f64 {
    let s = c.theta_b / c.alpha_lower.sqrt();
    let e0 = c.alpha_upper * r0 * r0;
    (-c.lambda * t).exp() * ((e0 / c.alpha_lower).sqrt() + s * c.h_tilde / (omega - c.lambda))
        + s * d.h_tilde_rate / (c.lambda * omega)
        + rho_a
}
