//! The constants of the uniform error bound (Lederer, Umlauft & Hirche 2019, Thm 3.1–3.2;
//! theory.md §3.1–3.5) for one GP output on a box `𝕏 ⊂ ℝᵈ`.
//!
//! * covering number: `log M(τ, 𝕏) = Σ_l log ⌈(b_l − a_l)√d/(2τ)⌉` (§3.2);
//! * `β₁ = 2 log(M/δ₁)`, `β₂ = 2 log(M/δ₂)`, with `δ₁ = δ/(4m)` (values), `δ₂ = δ/(4md)`
//!   (Jacobian entries) and the same shares for probabilistic Lipschitz constants (§3.5);
//! * `L_ν = L_k min(√N‖α‖₂, ‖α‖₁)`, `ω_σ(τ) = √(2τL_k(1 + N‖K̃⁻¹‖σ_f²))`,
//!   `γ = (L_ν + L_g)τ + √β₁ ω_σ(τ)` (§3.1);
//! * Thm 3.2 (square-root form, §3.3): `L̂_l = √(2 log(2d/δ_L)) s_l + 12√(6d) max(s_l, √(r L_l))`,
//!   `L_g = ‖L̂‖`, `s_l = max √k^{∂l}(x, x)`, `L_l = L_{k^{∂l}}`, `r = diam 𝕏`;
//! * Jacobian entry `j` (§3.4): `L_{∂ν,j} = ∇L_K ‖α‖₁`,
//!   `ω_j(τ) = √(2τ(L_{k^{∂j}} + N ∇L_K sup|∂_jk| ‖K̃⁻¹‖))`,
//!   `γ_j = (L_{∂ν,j} + L_{g,j})τ + √β₂ ω_j(τ)`, with `L_{g,j}` from Thm 3.2 on `k^{∂j}`.
//!
//! `‖K̃⁻¹‖` uses the safe bound `1/(σ² + ε)`.

use serde::{Deserialize, Serialize};

use super::output::GpOutput;
use crate::error::{Error, Result};
use crate::kernel::{DerivativeConstants, Kernel};
use crate::numerics::Bounds;

/// Settings of the uniform bound.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BoundSettings {
    /// Total failure probability `δ ∈ (0, 1)` of the joint value-and-Jacobian bound.
    pub delta: f64,
    /// The grid constant `τ > 0` of Thm 3.1 (default `10⁻¹⁰/N²`).
    pub tau: Option<f64>,
    /// A known deterministic Lipschitz constant of every `h_i` (else Thm 3.2).
    pub lipschitz: Option<f64>,
    /// A known deterministic Lipschitz constant of every `∂h_i/∂x_j` (else Thm 3.2).
    pub jacobian_lipschitz: Option<f64>,
}

impl BoundSettings {
    /// `δ` with every other setting at its default.
    pub fn with_delta(delta: f64) -> Self {
        Self {
            delta,
            tau: None,
            lipschitz: None,
            jacobian_lipschitz: None,
        }
    }

    /// Checks the ranges.
    pub fn validate(&self) -> Result<()> {
        if !(self.delta > 0.0 && self.delta < 1.0) {
            return Err(Error::setting(
                "delta",
                format!("expected a probability in (0, 1), got {}", self.delta),
            ));
        }
        if let Some(t) = self.tau
            && !(t.is_finite() && t > 0.0)
        {
            return Err(Error::setting(
                "tau",
                format!("expected a positive grid constant, got {t}"),
            ));
        }
        for (name, v) in [
            ("lipschitz", self.lipschitz),
            ("jacobian_lipschitz", self.jacobian_lipschitz),
        ] {
            if let Some(l) = v
                && !(l.is_finite() && l >= 0.0)
            {
                return Err(Error::setting(
                    name,
                    format!("expected a non-negative Lipschitz constant, got {l}"),
                ));
            }
        }
        Ok(())
    }
}

/// Every constant of the bound for one output (serialised into the bound's report).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct OutputBoundConstants {
    /// `τ`.
    pub tau: f64,
    /// `log M(τ, 𝕏)`.
    pub log_covering_number: f64,
    /// `δ₁`.
    pub delta_value: f64,
    /// `δ₂`.
    pub delta_entry: f64,
    /// `β₁`.
    pub beta_value: f64,
    /// `β₂`.
    pub beta_entry: f64,
    /// `L_k`.
    pub kernel_lipschitz: f64,
    /// `∇L_K`.
    pub kernel_gradient_lipschitz: f64,
    /// `‖α‖₁`.
    pub alpha_l1: f64,
    /// Bound on `‖K̃⁻¹‖`.
    pub inverse_gram_norm: f64,
    /// `L_ν`.
    pub mean_lipschitz: f64,
    /// `ω_σ(τ)`.
    pub omega_sigma: f64,
    /// `L_g` and whether it came from Thm 3.2.
    pub sample_lipschitz: f64,
    /// Whether `L_g` is probabilistic (Thm 3.2) rather than given.
    pub sample_lipschitz_probabilistic: bool,
    /// `γ`.
    pub gamma: f64,
    /// Per input coordinate `j`: `L_{∂ν,j}`.
    pub mean_gradient_lipschitz: Vec<f64>,
    /// Per `j`: `ω_j(τ)`.
    pub omega_entry: Vec<f64>,
    /// Per `j`: `L_{g,j}`.
    pub entry_sample_lipschitz: Vec<f64>,
    /// Per `j`: `γ_j`.
    pub gamma_entry: Vec<f64>,
    /// Per `j`: prior std of `∂_j g` (`σ_f/ℓ_j` for SE), the prior-only bound of `σ_{N,j}`.
    pub entry_prior_std: Vec<f64>,
    /// Prior std `σ_f`.
    pub prior_std: f64,
}

/// `log M(τ, 𝕏)` for a box (§3.2), computed in logs.
pub fn log_covering_number(domain: &Bounds, tau: f64) -> f64 {
    let d = domain.dim() as f64;
    (0..domain.dim())
        .map(|l| {
            ((domain.upper[l] - domain.lower[l]) * d.sqrt() / (2.0 * tau))
                .ceil()
                .max(1.0)
                .ln()
        })
        .sum()
}

/// Thm 3.2 (square-root form): `‖L̂‖` from per-coordinate prior stds `s_l` and derivative
/// Lipschitz constants `L_l`, diameter `r` and failure probability `δ_L`.
pub fn probabilistic_lipschitz(
    stds: &[f64],
    lipschitz: &[f64],
    diameter: f64,
    delta_l: f64,
) -> f64 {
    let d = stds.len() as f64;
    let a = (2.0 * (2.0 * d / delta_l).ln()).sqrt();
    let b = 12.0 * (6.0 * d).sqrt();
    stds.iter()
        .zip(lipschitz)
        .map(|(s, l)| {
            let li = a * s + b * s.max((diameter * l).sqrt());
            li * li
        })
        .sum::<f64>()
        .sqrt()
}

/// The kernel's derivative constants on `domain`, which the Jacobian bound needs.
fn derivative_constants(kernel: &dyn Kernel, domain: &Bounds) -> Result<DerivativeConstants> {
    kernel.derivative_constants(domain).ok_or_else(|| {
        Error::setting(
            "kernel",
            format!(
                "the `{}` kernel provides no derivative constants; the Jacobian bound needs them",
                kernel.name()
            ),
        )
    })
}

/// The constants for one output `gp` on `domain` (in the GP's input coordinates), with `m`
/// outputs sharing the failure probability.
pub fn output_constants(
    gp: &GpOutput,
    domain: &Bounds,
    m: usize,
    settings: &BoundSettings,
) -> Result<OutputBoundConstants> {
    settings.validate()?;
    let d = gp.input_dim();
    if domain.dim() != d || !domain.is_compact() {
        return Err(Error::setting(
            "box",
            format!("expected a compact box of dimension {d} (the GP's inputs), got {domain:?}"),
        ));
    }
    let kernel = gp.kernel();
    let deriv = derivative_constants(kernel, domain)?;
    let n = gp.len() as f64;
    let tau = settings.tau.unwrap_or(1e-10 / n.max(1.0).powi(2));
    let log_m = log_covering_number(domain, tau);
    let m = m.max(1) as f64;
    let delta_value = settings.delta / (4.0 * m);
    let delta_entry = settings.delta / (4.0 * m * d as f64);
    let beta_value = 2.0 * (log_m - delta_value.ln());
    let beta_entry = 2.0 * (log_m - delta_entry.ln());
    let lip = kernel.lipschitz(domain);
    let alpha = gp.alpha();
    let alpha_l1 = alpha.iter().map(|a| a.abs()).sum::<f64>();
    let inv = gp.inverse_gram_norm_bound();
    let s2 = kernel.prior_variance();
    let mean_lipschitz = lip.value * (n.sqrt() * alpha.norm()).min(alpha_l1);
    let omega_sigma = (2.0 * tau * lip.value * (1.0 + n * inv * s2)).sqrt();
    let diameter = (&domain.upper - &domain.lower).norm();
    let (sample_lipschitz, probabilistic) = match settings.lipschitz {
        Some(l) => (l, false),
        None => (
            probabilistic_lipschitz(
                &deriv.derivative_std_max,
                &deriv.derivative_lipschitz,
                diameter,
                delta_value,
            ),
            true,
        ),
    };
    let gamma = (mean_lipschitz + sample_lipschitz) * tau + beta_value.sqrt() * omega_sigma;
    let entries = EntryConstants::of(
        (&deriv, d),
        (lip.gradient, alpha_l1),
        (tau, n, inv),
        (beta_entry, delta_entry),
        diameter,
        settings.jacobian_lipschitz,
    );
    Ok(OutputBoundConstants {
        tau,
        log_covering_number: log_m,
        delta_value,
        delta_entry,
        beta_value,
        beta_entry,
        kernel_lipschitz: lip.value,
        kernel_gradient_lipschitz: lip.gradient,
        alpha_l1,
        inverse_gram_norm: inv,
        mean_lipschitz,
        omega_sigma,
        sample_lipschitz,
        sample_lipschitz_probabilistic: probabilistic,
        gamma,
        mean_gradient_lipschitz: entries.mean_gradient_lipschitz,
        omega_entry: entries.omega,
        entry_sample_lipschitz: entries.sample_lipschitz,
        gamma_entry: entries.gamma,
        entry_prior_std: deriv.derivative_std_max.clone(),
        prior_std: s2.sqrt(),
    })
}

/// The per-input constants of the Jacobian-entry bound `|∂_jν − ∂_jν̂| ≤ √β_e σ_j + γ_j`:
/// for each input `j`, `L_∂ν = L_∇k ‖α‖₁`, `ω_j = √(2τ(L_∂j + N L_∇k sup|∂_jk| ‖K⁻¹‖))`,
/// the sample-path Lipschitz constant `L_g` (given, or Thm 3.2 from the second-derivative
/// stds and Lipschitz constants) and `γ_j = (L_∂ν + L_g)τ + √β_e ω_j`.
struct EntryConstants {
    mean_gradient_lipschitz: Vec<f64>,
    omega: Vec<f64>,
    sample_lipschitz: Vec<f64>,
    gamma: Vec<f64>,
}

impl EntryConstants {
    fn of(
        (deriv, d): (&DerivativeConstants, usize),
        (lip_gradient, alpha_l1): (f64, f64),
        (tau, n, inv): (f64, f64, f64),
        (beta_entry, delta_entry): (f64, f64),
        diameter: f64,
        jacobian_lipschitz: Option<f64>,
    ) -> Self {
        let mut out = Self {
            mean_gradient_lipschitz: Vec::with_capacity(d),
            omega: Vec::with_capacity(d),
            sample_lipschitz: Vec::with_capacity(d),
            gamma: Vec::with_capacity(d),
        };
        for j in 0..d {
            let l_dnu = lip_gradient * alpha_l1;
            let w = (2.0
                * tau
                * (deriv.derivative_lipschitz[j]
                    + n * lip_gradient * deriv.gradient_abs_max[j] * inv))
                .sqrt();
            let l_g = match jacobian_lipschitz {
                Some(l) => l,
                None => {
                    let stds: Vec<f64> = (0..d)
                        .map(|l| deriv.second_derivative_std_max[(l, j)])
                        .collect();
                    let lips: Vec<f64> = (0..d)
                        .map(|l| deriv.second_derivative_lipschitz[(l, j)])
                        .collect();
                    probabilistic_lipschitz(&stds, &lips, diameter, delta_entry)
                }
            };
            out.mean_gradient_lipschitz.push(l_dnu);
            out.omega.push(w);
            out.sample_lipschitz.push(l_g);
            out.gamma.push((l_dnu + l_g) * tau + beta_entry.sqrt() * w);
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn covering_number_of_a_box_counts_cells() {
        // [0, 1]² with τ = 0.5/√2·... : side s = 2τ/√d.
        let b = Bounds::from_slices(&[0.0, 0.0], &[1.0, 2.0]).unwrap();
        let tau = 0.1;
        let expect = ((1.0 * 2f64.sqrt() / 0.2).ceil() * (2.0 * 2f64.sqrt() / 0.2).ceil()).ln();
        assert!((log_covering_number(&b, tau) - expect).abs() < 1e-12);
        // In logs, a tiny τ does not overflow.
        assert!(log_covering_number(&b, 1e-300).is_finite());
    }

    #[test]
    fn probabilistic_lipschitz_grows_with_confidence_and_size() {
        let a = probabilistic_lipschitz(&[1.0], &[2.0], 1.0, 0.1);
        assert!(probabilistic_lipschitz(&[1.0], &[2.0], 1.0, 0.01) > a);
        assert!(probabilistic_lipschitz(&[1.0], &[2.0], 4.0, 0.1) > a);
        // One coordinate: the closed form.
        let expect = (2.0 * (2.0f64 / 0.1).ln()).sqrt() + 12.0 * 6f64.sqrt() * 2f64.sqrt();
        assert!((a - expect).abs() < 1e-12);
    }
}
