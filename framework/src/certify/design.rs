//! From constants to a tube (theory.md §6.4 [DER]).
//!
//! * [`design`]: for targets `ε`, `ρ_a` and an initial-error bound `r₀`,
//!   `ρ = √(ᾱ/α̲) r₀ + ε + ρ_a` (a fixed point when the constants depend on `ρ`), then
//!   the smallest bandwidth `ω` with `ζ_ω ≤ ε` and the smallest `Γ` with `ζ_Γ ≤ ρ_a`
//!   (projection law), or the check `ζ_Ts ≤ ρ_a` at the given `T_s` (piecewise-constant law).
//! * [`recertify`]: with `ω` and `Γ`/`T_s` **fixed** by the design (§6.4 step 8), for the
//!   prior and for every GP batch alike: the
//!   smallest `ε = ζ_ω(ρ)`, `ρ_a = ζ_Γ(ρ)` by the fixed-point iteration
//!   `ρ_{k+1} = √(ᾱ/α̲) r₀ + ζ_ω(ρ_k) + ζ_Γ(ρ_k)` from `ρ₀ = √(ᾱ/α̲) r₀`, which increases
//!   monotonically to the smallest consistent `ρ` (the constants that depend on `ρ`,
//!   `Δ_{u_fb} ∝ ρ` and `L_I ρ`, grow with it).
//!
//! Impossible requests are [`Error::Infeasible`] with the numbers.

use serde::{Deserialize, Serialize};

use super::conditions::{
    Derived, LawParameters, derive, minimal_bandwidth, minimal_rate, with_filter, zeta_adaptation,
    zeta_omega,
};
use super::constants::TubeConstants;
use crate::error::{Error, Result};

/// The law to design.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "law", rename_all = "snake_case")]
pub enum LawRequest {
    /// Projection law; `rate: None` chooses `1.1 ×` the minimal `Γ`.
    Projection {
        /// A given `Γ` (checked), or `None`.
        rate: Option<f64>,
        /// `ε_θ`.
        epsilon_theta: f64,
        /// `a_s`.
        a_s: f64,
    },
    /// Piecewise-constant law at the control period.
    PiecewiseConstant {
        /// `T_s`.
        sample_period: f64,
        /// `a_s`.
        a_s: f64,
    },
}

/// What to certify.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct TubeRequest {
    /// `r₀ ≥ ‖x_d(0) − x₀‖`.
    pub initial_error: f64,
    /// Target `ε > 0`.
    pub epsilon: f64,
    /// Target `ρ_a > 0`.
    pub rho_a: f64,
    /// A given bandwidth `ω` (checked), or `None` for `1.001 ×` the minimal one.
    pub bandwidth: Option<f64>,
    /// The law.
    pub law: LawRequest,
}

/// A certified tube and everything that went into it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TubeSolution {
    /// `ρ = ρ_r + ρ_a`.
    pub rho: f64,
    /// `ρ_r = √(ᾱ/α̲) r₀ + ε`.
    pub rho_r: f64,
    /// `ρ_a`.
    pub rho_a: f64,
    /// `ε`.
    pub epsilon: f64,
    /// `r₀`.
    pub initial_error: f64,
    /// Filter bandwidth `ω`.
    pub omega: f64,
    /// The law with its `Γ` or `T_s`.
    pub law: LawParameters,
    /// `ζ_ω` at the solution (`≤ ε`).
    pub zeta_omega: f64,
    /// `ζ_Γ` or `ζ_Ts` at the solution (`≤ ρ_a`).
    pub zeta_adaptation: f64,
    /// `θ_max`, `Δ_ẋ`, `Δ_ḣ̃`, the law's error term.
    pub derived: Derived,
    /// The constants on the tube set.
    pub constants: TubeConstants,
    /// Fixed-point iterations used.
    pub iterations: usize,
}

fn positive(name: &str, v: f64) -> Result<()> {
    if v.is_finite() && v > 0.0 {
        Ok(())
    } else {
        Err(Error::setting(
            name,
            format!("expected a positive number, got {v}"),
        ))
    }
}

/// Designs `ω` and `Γ` (or checks `T_s`) for the requested `ε`, `ρ_a`.
pub fn design(
    request: &TubeRequest,
    constants_at: &mut dyn FnMut(f64) -> Result<TubeConstants>,
) -> Result<TubeSolution> {
    positive("epsilon", request.epsilon)?;
    positive("rho_a", request.rho_a)?;
    if !(request.initial_error.is_finite() && request.initial_error >= 0.0) {
        return Err(Error::setting(
            "initial_error",
            format!(
                "expected a non-negative bound, got {}",
                request.initial_error
            ),
        ));
    }
    let (c, iterations) = tube_fixed_point(request, constants_at)?;
    let law = requested_law(request)?;
    let d = derive(&c, &law)?;
    let (omega, z_omega) = bandwidth(request, &c, &d, &law)?;
    let law = adaptation_rate(request, law, &c, omega)?;
    let d = with_filter(&c, &derive(&c, &law)?, &law, omega);
    let z_adapt = adaptation_error(request, &c, &d, &law, omega)?;
    let rho_r = c.condition_factor() * request.initial_error + request.epsilon;
    Ok(TubeSolution {
        rho: rho_r + request.rho_a,
        rho_r,
        rho_a: request.rho_a,
        epsilon: request.epsilon,
        initial_error: request.initial_error,
        omega,
        law,
        zeta_omega: z_omega,
        zeta_adaptation: z_adapt,
        derived: d,
        constants: c,
        iterations,
    })
}

/// The constants at the tube's own radius: `ρ ← factor(c(ρ))·‖e₀‖ + ε + ρ_a` from
/// `ρ = ε + ρ_a + ‖e₀‖` until it settles (at most 51 evaluations); returns the constants
/// and how many evaluations it took.
fn tube_fixed_point(
    request: &TubeRequest,
    constants_at: &mut dyn FnMut(f64) -> Result<TubeConstants>,
) -> Result<(TubeConstants, usize)> {
    let margin = request.epsilon + request.rho_a;
    let mut rho = margin + request.initial_error;
    let mut c = constants_at(rho)?;
    c.validate()?;
    let mut iterations = 1;
    for _ in 0..50 {
        let next = c.condition_factor() * request.initial_error + margin;
        if (next - rho).abs() <= 1e-12 * (1.0 + rho) {
            break;
        }
        rho = next;
        c = constants_at(rho)?;
        c.validate()?;
        iterations += 1;
    }
    Ok((c, iterations))
}

/// The law as requested, checked (a projection law without a rate gets a placeholder rate
/// of 1 until [`adaptation_rate`] designs it).
fn requested_law(request: &TubeRequest) -> Result<LawParameters> {
    Ok(match request.law {
        LawRequest::Projection {
            rate,
            epsilon_theta,
            a_s,
        } => {
            positive("a_s", a_s)?;
            positive("epsilon_theta", epsilon_theta)?;
            LawParameters::Projection {
                rate: rate.unwrap_or(1.0),
                epsilon_theta,
                a_s,
            }
        }
        LawRequest::PiecewiseConstant { sample_period, a_s } => {
            positive("a_s", a_s)?;
            positive("sample_period", sample_period)?;
            LawParameters::PiecewiseConstant { sample_period, a_s }
        }
    })
}

/// The filter bandwidth (requested, or 1.001 × the smallest with `ζ_ω ≤ ε`) and its `ζ_ω`;
/// infeasible when `ζ_ω > ε`.
fn bandwidth(
    request: &TubeRequest,
    c: &TubeConstants,
    d: &Derived,
    law: &LawParameters,
) -> Result<(f64, f64)> {
    let omega = match request.bandwidth {
        Some(w) => w,
        None => 1.001 * minimal_bandwidth(c, d, law, request.epsilon),
    };
    let z_omega = zeta_omega(c, d, law, omega);
    if z_omega > request.epsilon {
        return Err(Error::Infeasible {
            what: "filter bandwidth".into(),
            details: format!(
                "ω = {omega:.4} rad/s gives ζ_ω = {z_omega:.4e} > ε = {:.4e} (λ = {:.4}, Δ_h̃ = {:.4e}, Δ_ḣ̃ = {:.4e}, Δ_ΘB = {:.4e}); the smallest admissible ω is {:.4}: raise `controller.l1.filter.bandwidth` to at least that, or raise `certificate.epsilon` (`cl1 certify --design` searches both)",
                request.epsilon,
                c.lambda,
                c.h_tilde,
                d.h_tilde_rate,
                c.theta_b,
                minimal_bandwidth(c, d, law, request.epsilon)
            ),
        });
    }
    Ok((omega, z_omega))
}

/// A projection law's `Γ`: requested (at least the smallest admissible for `ρ_a` at `ω`), or
/// 1.1 × the smallest; the piecewise-constant law unchanged.
fn adaptation_rate(
    request: &TubeRequest,
    law: LawParameters,
    c: &TubeConstants,
    omega: f64,
) -> Result<LawParameters> {
    let (
        LawRequest::Projection { rate, .. },
        LawParameters::Projection {
            epsilon_theta, a_s, ..
        },
    ) = (request.law, law)
    else {
        return Ok(law);
    };
    let min_rate = minimal_rate(c, &law, omega, request.rho_a)?;
    let rate = rate.unwrap_or(1.1 * min_rate);
    if rate < min_rate {
        return Err(Error::Infeasible {
            what: "adaptation rate".into(),
            details: format!(
                "Γ = {rate:.4e} < the smallest admissible Γ = {min_rate:.4e} for ρ_a = {:.4e} at ω = {omega:.4}: raise `controller.l1.adaptation_rate` to at least that (or leave it out: the design then takes 1.1 × the smallest), or raise `certificate.rho_a`",
                request.rho_a
            ),
        });
    }
    Ok(LawParameters::Projection {
        rate,
        epsilon_theta,
        a_s,
    })
}

/// `ζ_Γ` or `ζ_Ts` of the law at `ω`; infeasible when above `ρ_a`, naming the settings that
/// move it.
fn adaptation_error(
    request: &TubeRequest,
    c: &TubeConstants,
    d: &Derived,
    law: &LawParameters,
    omega: f64,
) -> Result<f64> {
    let z_adapt = zeta_adaptation(c, d, law, omega);
    if z_adapt <= request.rho_a {
        return Ok(z_adapt);
    }
    let details = match *law {
        LawParameters::PiecewiseConstant { sample_period, .. } => {
            // What a larger ω could still do: ζ_Ts at an unbounded bandwidth.
            let floor = zeta_adaptation(c, d, law, f64::INFINITY);
            let by_bandwidth = if floor < request.rho_a {
                format!(
                    ", or raise `controller.l1.filter.bandwidth` (at this rate ζ_Ts falls to {floor:.4e} as ω grows)"
                )
            } else {
                format!("; no bandwidth helps at this rate (ζ_Ts ≥ {floor:.4e} for every ω)")
            };
            format!(
                "ζ_Ts = {z_adapt:.4e} > ρ_a = {:.4e} at ω = {omega:.4} rad/s, T_s = {sample_period} s: raise `controller.rate_hz` (and keep `simulation.plant_step` a divisor of the control period 1/rate_hz) or raise `certificate.rho_a`{by_bandwidth}; `cl1 certify --design` searches these",
                request.rho_a
            )
        }
        LawParameters::Projection { rate, .. } => format!(
            "ζ_Γ = {z_adapt:.4e} > ρ_a = {:.4e} at ω = {omega:.4} rad/s, Γ = {rate:.4e}: raise `controller.l1.adaptation_rate` or `certificate.rho_a`",
            request.rho_a
        ),
    };
    Err(Error::Infeasible {
        what: "adaptation (sample period)".into(),
        details,
    })
}

/// Recomputes the smallest tube with `ω` and the law fixed (after learning).
pub fn recertify(
    omega: f64,
    law: &LawParameters,
    initial_error: f64,
    rho_cap: f64,
    constants_at: &mut dyn FnMut(f64) -> Result<TubeConstants>,
) -> Result<TubeSolution> {
    let slack = 1.0 + 1e-6;
    let mut c = constants_at(initial_error)?;
    c.validate()?;
    let mut rho = c.condition_factor() * initial_error;
    for iterations in 1..=200 {
        c = constants_at(rho)?;
        c.validate()?;
        let d = derive(&c, law)?;
        let d = with_filter(&c, &d, law, omega);
        let epsilon = zeta_omega(&c, &d, law, omega) * slack;
        let rho_a = zeta_adaptation(&c, &d, law, omega) * slack;
        if !epsilon.is_finite() || !rho_a.is_finite() {
            return Err(Error::Infeasible {
                what: "tube".into(),
                details: format!(
                    "ω = {omega:.4} ≤ λ = {:.4}: the filter condition cannot hold; raise `controller.l1.filter.bandwidth` above λ",
                    c.lambda
                ),
            });
        }
        let rho_r = c.condition_factor() * initial_error + epsilon;
        let next = rho_r + rho_a;
        if next > rho_cap {
            return Err(Error::Infeasible {
                what: "tube".into(),
                details: format!(
                    "the fixed point ρ exceeds the cap {rho_cap:.4} (ρ_r = {rho_r:.4e}, ρ_a = {rho_a:.4e}, Δ_h̃ = {:.4e}) with ω = {omega:.4} fixed: the uncertainty bound grows faster than the tube; raise `controller.l1.filter.bandwidth` or `controller.rate_hz`, or lower `learning.prior_bound` (`cl1 certify --design` searches the first two)",
                    c.h_tilde
                ),
            });
        }
        if (next - rho).abs() <= 1e-7 * (1.0 + next) {
            return Ok(TubeSolution {
                rho: next,
                rho_r,
                rho_a,
                epsilon,
                initial_error,
                omega,
                law: *law,
                zeta_omega: epsilon / slack,
                zeta_adaptation: rho_a / slack,
                derived: d,
                constants: c,
                iterations,
            });
        }
        rho = next;
    }
    Err(Error::Infeasible {
        what: "tube".into(),
        details: format!("the fixed-point iteration for ρ did not settle (last ρ = {rho:.6e})"),
    })
}
