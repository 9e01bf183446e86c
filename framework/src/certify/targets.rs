//! The certificate's targets `ε`, `ρ_a` and how its suprema are taken (theory.md §6.4).

use serde::{Deserialize, Serialize};

/// The certificate's targets (a world file's `[certificate]`): the targets of the prior-only design (theory.md §6.4 step 2). The filter
/// bandwidth `ω` is the world's `[controller.l1.filter]` one, checked against `ε`; the
/// learned batches are then re-certified with `ω` and `T_s`/`Γ` fixed (step 8).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CertificateTargets {
    /// Target `ε` of the filter condition `ζ_ω ≤ ε` (m, default 0.3).
    #[serde(default = "default_epsilon")]
    pub epsilon: f64,
    /// Target `ρ_a` of the adaptation condition `ζ_Γ` / `ζ_Ts ≤ ρ_a` (m, default 0.15).
    #[serde(default = "default_rho_a")]
    pub rho_a: f64,
    /// How the certificate's suprema are taken: `rigorous` (default: branch and bound with
    /// proven cell bounds wherever the system, the metric and the kernel allow, sampled and
    /// labelled elsewhere) or `sampled` (seeded random samples throughout, for comparison).
    #[serde(default)]
    pub suprema: Suprema,
}

/// How the certificate's suprema are taken.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Suprema {
    /// Proven bounds wherever available.
    #[default]
    Rigorous,
    /// Sampled maxima throughout.
    Sampled,
}

fn default_epsilon() -> f64 {
    0.3
}
fn default_rho_a() -> f64 {
    0.15
}

impl Default for CertificateTargets {
    fn default() -> Self {
        Self {
            epsilon: default_epsilon(),
            rho_a: default_rho_a(),
            suprema: Suprema::Rigorous,
        }
    }
}
