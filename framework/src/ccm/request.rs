//! What a user asks of the metric: synthesise one (basis, rate `λ`, condition cap) or load
//! one from a file. Plain settings, read from a world file's `[metric]` or built in code.

use std::path::PathBuf;

use serde::{Deserialize, Serialize};

/// The basis of the dual metric `W(x) = Σ φ_k(x) W_k` (theory.md §4).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum BasisKind {
    /// A constant metric.
    Constant,
    /// Monomials of the non-actuated coordinates up to `degree`.
    Polynomial,
    /// The car's trigonometric/rational basis (theory.md §4.4).
    CarTrig,
}

/// What to synthesise: the basis, the rate and the conditioning cap (a world file's
/// `[metric.synthesize]`).
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SynthesisRequest {
    /// The basis.
    pub basis: BasisKind,
    /// Contraction rate `λ > 0`.
    pub lambda: f64,
    /// Polynomial degree (for `basis = "polynomial"`; default 2).
    #[serde(default = "default_degree")]
    pub degree: u32,
    /// Cap on the condition number `w̄/w̲` of `W` (the tube's initial-error factor is
    /// `√(ᾱ/α̲)`); default: the system preset's.
    #[serde(default)]
    pub condition_cap: Option<f64>,
}

fn default_degree() -> u32 {
    2
}

/// Where the metric comes from.
#[derive(Debug, Clone)]
pub enum MetricSource {
    /// Synthesise it (issue: contraction metrics).
    Synthesize(SynthesisRequest),
    /// Load it from this file (a world file's path is resolved relative to it).
    File(PathBuf),
}
