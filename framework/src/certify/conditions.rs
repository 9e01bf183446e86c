//! The tube conditions of theory.md §6.3 [DER] and the uniform ultimate bound.
//!
//! * filter: `ζ_ω = (Δ_ΘB/√α̲)[Δ_h̃/(ω − λ) + Δ_ḣ̃/(λω)] < ε`, `ω > λ`;
//! * projection law: `ζ_Γ = (Δ_ΘB/(λ√α̲))((2ω + ‖A_m‖)Δ_B† + Δ_Ḃ†) x̄_Γ < ρ_a`,
//!   `x̄_Γ = √(θ_m/(λ_min(P)Γ))`, `θ_m = μ̄² + 2(λ_max(P)/λ_min(Q)) μ̄ Δ_ḣ̃`,
//!   `μ̄ = θ_max + Δ_h̃` (§5.6);
//! * piecewise-constant law, for the sampled-data loop as it runs (§6.8, [`super::sampled_data`]):
//!   `ζ_ω = s[Δ_h̃F_T + Δ_ḣ̃T/(λ(e^{ωT} − 1))]`,
//!   `ζ_Ts = s[ē/λ + Δ_ḣ̃H_T] + s_full Δ_k̇ H_T`, `s = Δ_ΘB/√α̲`, `s_full = Δ_ΘB,full/√α̲`,
//!   `ē = [(1 − e^{−a_sT})Δ_h̃ + (T/2)Δ_ḣ̃ + gT(T/2)Δ_p]/(1 − |c₀|)`;
//! * UUB: `δ̂(ω, t) = e^{−λt}(√(E₀/α̲) + s·Δ_h̃·F) + s·Δ_ḣ̃·L/λ + ρ_a`, `E₀ ≤ ᾱ r₀²`, with
//!   `F = 1/(ω − λ)`, `L = 1/ω` (projection law) or `F = F_T`, `L = T/(e^{ωT} − 1)`
//!   (piecewise-constant law);
//!
//! with `Δ_ḣ̃ = Δ_∂h̃ Δ_ẋ` (`Δ_ẋ` over the GP's input coordinates, see
//! [`TubeConstants::state_rate`]). The bound on the adaptive input, `θ_max`, is the projection
//! radius `√(1 + ε_θ)Δ_h̃` for the projection law and `Δ_h̃ + ē` for the piecewise-constant
//! law (`‖u_a‖ ≤ sup‖μ̂‖`); the latter is solved in closed form since `ē` is affine in `θ_max`
//! through `Δ_ẋ` and `Δ_p`.

use serde::{Deserialize, Serialize};

use super::constants::TubeConstants;
use super::sampled_data::{
    SampledDataTerms, estimation_error, filter_lag, filter_transient, hold_factor,
};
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
    /// `ē` (piecewise-constant law) or `x̄_Γ` (projection law).
    pub adaptation_error: f64,
    /// The sampled-data terms of the piecewise-constant law (theory.md §6.8); `None` for the
    /// projection law, whose sampled integration is not counted.
    #[serde(default)]
    pub sampled_data: Option<SampledDataTerms>,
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
                sampled_data: None,
            })
        }
        LawParameters::PiecewiseConstant {
            sample_period: ts,
            a_s,
        } => piecewise_constant(c, ts, a_s),
    }
}

/// `θ_max = Δ_h̃ + ē(θ_max)` for the piecewise-constant law (theory.md §6.8): `ē` is affine
/// in `θ` (through `Δ_ẋ(θ)` and `Δ_p(θ)`), so `θ = (Δ_h̃ + ē(0))/(1 − σ)` with
/// `σ = ē(1) − ē(0) < 1`; otherwise `T` is too long and the certificate is refused.
fn piecewise_constant(c: &TubeConstants, ts: f64, a_s: f64) -> Result<Derived> {
    let error_at = |theta: f64| {
        estimation_error(
            a_s,
            ts,
            c.h_tilde,
            c.h_tilde_jacobian * c.state_rate(theta),
            c.predictor_hold_rate(theta),
        )
    };
    let e0 = error_at(0.0).0;
    let slope = error_at(1.0).0 - e0;
    if slope.is_nan() || slope >= 1.0 {
        return Err(Error::setting(
            "sample_period",
            format!(
                "T_s = {ts} s is too long for the piecewise-constant law: the estimation error grows by {slope:.3} ≥ 1 per unit of the adaptive input (theory.md §6.8); raise `controller.rate_hz` (keep `simulation.plant_step` a divisor of 1/rate_hz)"
            ),
        ));
    }
    let theta_max = (c.h_tilde + e0) / (1.0 - slope);
    let state_rate = c.state_rate(theta_max);
    let h_tilde_rate = c.h_tilde_jacobian * state_rate;
    let (e_ts, predictor_hold) = error_at(theta_max);
    let hold = hold_factor(c.lambda, ts);
    let scale = c.theta_b / c.alpha_lower.sqrt();
    Ok(Derived {
        theta_max,
        state_rate,
        h_tilde_rate,
        adaptation_error: e_ts,
        sampled_data: Some(SampledDataTerms {
            period: ts,
            predictor_hold_rate: c.predictor_hold_rate(theta_max),
            predictor_hold,
            filter_transient: f64::NAN,
            filter_lag: f64::NAN,
            hold_factor: hold,
            // Both depend on ω: filled in by `with_filter`.
            feedback_rate: f64::NAN,
            feedback_hold: f64::NAN,
            uncertainty_hold: scale * h_tilde_rate * hold,
        }),
    })
}

/// The filter's factors `(F, L)` of the bound (`F` multiplies `Δ_h̃` in the transient, `L`
/// the rate `Δ_ḣ̃` in the floor, both before `Δ_ΘB/√α̲`): `1/(ω − λ)` and `1/ω` in continuous
/// time, `F_T` and `T/(e^{ωT} − 1)` for the piecewise-constant law at period `T` (§6.8).
pub fn filter_factors(c: &TubeConstants, law: &LawParameters, omega: f64) -> (f64, f64) {
    if omega <= c.lambda {
        return (f64::INFINITY, f64::INFINITY);
    }
    match *law {
        LawParameters::Projection { .. } => (1.0 / (omega - c.lambda), 1.0 / omega),
        LawParameters::PiecewiseConstant { sample_period, .. } => (
            filter_transient(c.lambda, omega, sample_period),
            filter_lag(omega, sample_period),
        ),
    }
}

/// The derived quantities with the filter's factors at `ω` filled in (what a certificate
/// records).
pub fn with_filter(c: &TubeConstants, d: &Derived, law: &LawParameters, omega: f64) -> Derived {
    let mut d = *d;
    let held = feedback_hold(c, &d, omega);
    if let Some(s) = d.sampled_data.as_mut() {
        (s.filter_transient, s.filter_lag) = filter_factors(c, law, omega);
        (s.feedback_rate, s.feedback_hold) = held.unwrap_or((f64::NAN, f64::NAN));
    }
    d
}

/// `(Δ_k̇, s_full Δ_k̇ H_T)` of the held feedback at bandwidth `ω` (theory.md §6.8), with
/// `W = Δ_h̃ + ē + TΔ_ḣ̃/(1 − e^{−ωT}) ≥ ‖u_a + h̃‖` along the loop (`‖η_k‖` plus `h̃`'s motion
/// inside the period); `None` for a law without sampled-data terms.
fn feedback_hold(c: &TubeConstants, d: &Derived, omega: f64) -> Option<(f64, f64)> {
    let s = d.sampled_data?;
    let t = s.period;
    let w = c.h_tilde + d.adaptation_error + t * d.h_tilde_rate / -(-omega * t).exp_m1();
    let rate = c.feedback_rate_at(w, t);
    Some((
        rate,
        c.theta_b_full / c.alpha_lower.sqrt() * rate * s.hold_factor,
    ))
}

/// `ζ_ω` (∞ for `ω ≤ λ`): `(Δ_ΘB/√α̲)[Δ_h̃F + Δ_ḣ̃L/λ]` with the law's [`filter_factors`].
pub fn zeta_omega(c: &TubeConstants, d: &Derived, law: &LawParameters, omega: f64) -> f64 {
    let (f, l) = filter_factors(c, law, omega);
    if !f.is_finite() {
        return f64::INFINITY;
    }
    c.theta_b / c.alpha_lower.sqrt() * (c.h_tilde * f + d.h_tilde_rate * l / c.lambda)
}

/// The smallest `ω > λ` with `ζ_ω ≤ ε`. In continuous time the larger root of
/// `εω² − (ελ + A + B)ω + Bλ = 0`, `A = cΔ_h̃`, `B = cΔ_ḣ̃/λ`, `c = Δ_ΘB/√α̲`. The sampled-data
/// `ζ_ω` of the piecewise-constant law is decreasing in `ω` and at least the continuous one's
/// value at the same `ω` minus nothing it can gain back, so the search bisects upward from the
/// continuous root; `∞` when even `ω → ∞` leaves `ζ_ω > ε` (its floor `cΔ_h̃(e^{λT} − 1)/λ`).
pub fn minimal_bandwidth(c: &TubeConstants, d: &Derived, law: &LawParameters, epsilon: f64) -> f64 {
    let s = c.theta_b / c.alpha_lower.sqrt();
    let (a, b) = (s * c.h_tilde, s * d.h_tilde_rate / c.lambda);
    let p = epsilon * c.lambda + a + b;
    let disc = (p * p - 4.0 * epsilon * b * c.lambda).max(0.0);
    let continuous = ((p + disc.sqrt()) / (2.0 * epsilon)).max(c.lambda * (1.0 + 1e-12));
    if matches!(law, LawParameters::Projection { .. }) {
        return continuous;
    }
    let fits = |w: f64| zeta_omega(c, d, law, w) <= epsilon;
    let mut lo = c.lambda * (1.0 + 1e-12);
    let mut hi = continuous;
    while !fits(hi) {
        lo = hi;
        hi *= 2.0;
        if hi > 1e12 {
            return f64::INFINITY;
        }
    }
    for _ in 0..100 {
        let mid = 0.5 * (lo + hi);
        if fits(mid) {
            hi = mid;
        } else {
            lo = mid;
        }
        if hi - lo <= 1e-12 * hi {
            break;
        }
    }
    hi
}

/// `ζ_Γ` or `ζ_Ts` for the law at bandwidth `ω`.
pub fn zeta_adaptation(c: &TubeConstants, d: &Derived, law: &LawParameters, omega: f64) -> f64 {
    let s = c.theta_b / c.alpha_lower.sqrt();
    match *law {
        LawParameters::Projection { a_s, .. } => {
            s / c.lambda * ((2.0 * omega + a_s) * c.b_pinv + c.b_pinv_rate) * d.adaptation_error
        }
        LawParameters::PiecewiseConstant { .. } => {
            if omega <= c.lambda {
                return f64::INFINITY;
            }
            let feedback = feedback_hold(c, d, omega).map_or(0.0, |(_, hold)| hold);
            let hold = d.sampled_data.map_or(0.0, |t| t.uncertainty_hold);
            s * d.adaptation_error / c.lambda + feedback + hold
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

/// The decaying bound's coefficients `(a, b)` of `δ̂(t) = a e^{−λt} + b` (theory.md §6.3 UUB,
/// §6.8): `a = √(ᾱ/α̲) r₀ + sΔ_h̃F`, `b = sΔ_ḣ̃L/λ + ρ_a` with the law's [`filter_factors`].
pub fn decaying_coefficients(
    c: &TubeConstants,
    d: &Derived,
    law: &LawParameters,
    omega: f64,
    rho_a: f64,
    r0: f64,
) -> (f64, f64) {
    let s = c.theta_b / c.alpha_lower.sqrt();
    let (f, l) = filter_factors(c, law, omega);
    (
        c.condition_factor() * r0 + s * c.h_tilde * f,
        s * d.h_tilde_rate * l / c.lambda + rho_a,
    )
}

/// `δ̂(ω, t) = a e^{−λt} + b` ([`decaying_coefficients`]) for initial error `r₀`.
pub fn ultimate_bound(
    c: &TubeConstants,
    d: &Derived,
    law: &LawParameters,
    omega: f64,
    rho_a: f64,
    r0: f64,
    t: f64,
) -> f64 {
    let (a, b) = decaying_coefficients(c, d, law, omega, rho_a, r0);
    (-c.lambda * t).exp() * a + b
}
