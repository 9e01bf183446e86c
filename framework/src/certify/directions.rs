//! Tubes per direction [DER, cl1's own; docs/theory.md "Tubes per direction"].
//!
//! Every term of the tube bound (theory.md §6.3: the initial term, `ζ_ω`, `ζ_Γ`/`ζ_Ts`, and the
//! decaying bound `δ̂`) bounds the Riemannian distance `D = √E(x_d, x)` itself; the Euclidean
//! radius is `ρ = D̄/√α̲` with `D̄ = √α̲ ρ`. For a constant-speed geodesic `γ` from `x_d` to `x`,
//! `γ_sᵀ M(γ) γ_s = D²`, and for any direction `c`, by Cauchy–Schwarz in the `M`-inner product,
//!
//! `|cᵀ(x − x_d)| = |∫₀¹ ⟨M^{-1/2}c, M^{1/2}γ_s⟩ ds| ≤ D · sup_y √(cᵀW(y)c)`,
//!
//! and for a selection `P` of coordinates, `‖P(x − x_d)‖ = sup_{‖c‖=1} |cᵀP(x − x_d)| ≤
//! D · sup_y √λ_max(P W(y) Pᵀ)`. So, with `D ≤ √α̲ ρ`,
//!
//! * `ρ_position = κ_P ρ`, `κ_P = min(1, √α̲ · sup √λ_max(P W Pᵀ))` (`P`: the position),
//! * `ρ_i = κ_i ρ`, `κ_i = min(1, √α̲ · sup √W_ii)` (one margin per state coordinate),
//!
//! both `≤ ρ` because `W ⪯ w̄ I = I/α̲`. The supremum is over every state: the metric clamps
//! its non-periodic coordinates into its box (`W` is constant outside it), so the maximum over
//! the box — a full period for a periodic coordinate — is the maximum everywhere, and no
//! assumption on where the geodesic runs is needed beyond the one `α̲`, `ᾱ` already make.
//!
//! The suprema are rigorous upper bounds by branch and bound over the coordinates `W` depends
//! on ([`crate::ccm::sup_diagonal`], [`crate::ccm::sup_block_lambda_max`]: closed-form bounds of
//! the basis functions' change over each cell, refined to 0.5 %), exact with one evaluation for
//! a constant `W`. Only if the search cannot run (a coordinate of `W` without a finite range)
//! does [`TubeDirections::of`] fall back to [`TubeDirections::sampled`], the maximum on a grid
//! with a 2 % margin, which is **sampled**, not proven, and says so in its method. The factors
//! use the metric's stored `α̲`, the one the certificate's `ρ = D̄/√α̲` uses.

use nalgebra::DMatrix;
use serde::{Deserialize, Serialize};

use crate::ccm::Metric;

/// How the directional suprema were obtained.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum DirectionMethod {
    /// `W` is constant: one evaluation is exact.
    Analytic,
    /// The maximum over a grid of the metric's coordinates, times 1.02 (not rigorous).
    SampledGrid,
    /// Rigorous upper bounds by branch and bound over the metric's box.
    BranchAndBound,
}

/// The factors `κ ≤ 1` that turn the Euclidean `ρ` into per-direction radii.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TubeDirections {
    /// The position coordinates `P` selects.
    pub position_coordinates: [usize; 2],
    /// `κ_P = min(1, √α̲ sup √λ_max(P W Pᵀ))`.
    pub position_factor: f64,
    /// `κ_i = min(1, √α̲ sup √W_ii)`, one per state coordinate.
    pub coordinate_factors: Vec<f64>,
    /// How the suprema were taken.
    pub method: DirectionMethod,
}

/// Grid nodes per metric coordinate (the grid has at most `GRID^p ≤ 2·10⁵` nodes).
const GRID: usize = 41;
/// Margin on a gridded maximum.
const MARGIN: f64 = 1.02;

impl TubeDirections {
    /// The factors of `metric` for the position coordinates `position`, from rigorous suprema
    /// (exact for a constant `W`; see the module documentation for the fallback).
    pub fn of(metric: &Metric, position: [usize; 2]) -> Self {
        if metric.is_constant() || metric.coordinates().is_empty() {
            return Self::sampled(metric, position);
        }
        let suprema = || -> crate::error::Result<(f64, Vec<f64>)> {
            let pos = crate::ccm::sup_block_lambda_max(metric, position)?.value;
            let diag = (0..metric.state_dim())
                .map(|i| crate::ccm::sup_diagonal(metric, i).map(|r| r.value))
                .collect::<crate::error::Result<Vec<f64>>>()?;
            Ok((pos, diag))
        };
        match suprema() {
            Ok((pos, diag)) => {
                let scale = metric.alpha_lower().sqrt();
                let factor = |sup_w: f64| (scale * sup_w.max(0.0).sqrt()).min(1.0);
                Self {
                    position_coordinates: position,
                    position_factor: factor(pos),
                    coordinate_factors: diag.iter().map(|&d| factor(d)).collect(),
                    method: DirectionMethod::BranchAndBound,
                }
            }
            Err(_) => Self::sampled(metric, position),
        }
    }

    /// The factors from the maximum on a grid of the metric's coordinates × 1.02 (sampled, not
    /// rigorous), or exact for a constant `W` (method [`DirectionMethod::Analytic`]).
    pub fn sampled(metric: &Metric, position: [usize; 2]) -> Self {
        let n = metric.state_dim();
        let coords = metric.coordinates();
        let domain = metric.domain();
        let mut ws = metric.workspace();
        let mut w = DMatrix::zeros(n, n);
        let mut x = vec![0.0; n];
        let (mut pos_max, mut diag_max) = (0.0f64, vec![0.0f64; n]);
        let mut visit = |x: &[f64]| {
            metric.eval(x, &mut ws, &mut w, None);
            for i in 0..n {
                diag_max[i] = diag_max[i].max(w[(i, i)]);
            }
            let (a, b, c) = (
                w[(position[0], position[0])],
                w[(position[1], position[1])],
                w[(position[0], position[1])],
            );
            // λ_max of the symmetric 2 × 2 block [a c; c b].
            let top = 0.5 * (a + b) + (0.25 * (a - b).powi(2) + c * c).sqrt();
            pos_max = pos_max.max(top);
        };
        let constant = metric.is_constant() || coords.is_empty();
        let method = if constant {
            for &i in coords {
                x[i] = finite_mid(domain.lower[i], domain.upper[i]);
            }
            visit(&x);
            DirectionMethod::Analytic
        } else {
            let p = coords.len();
            let per_axis = if p <= 3 { GRID } else { 11 };
            let ranges: Vec<(f64, f64)> = coords
                .iter()
                .map(|&i| {
                    let (lo, hi) = (domain.lower[i], domain.upper[i]);
                    if lo.is_finite() && hi.is_finite() {
                        (lo, hi)
                    } else {
                        // A periodic coordinate without a finite box: one period.
                        (-std::f64::consts::PI, std::f64::consts::PI)
                    }
                })
                .collect();
            let mut idx = vec![0usize; p];
            'grid: loop {
                for (j, &i) in coords.iter().enumerate() {
                    let (lo, hi) = ranges[j];
                    x[i] = lo + (hi - lo) * idx[j] as f64 / (per_axis - 1) as f64;
                }
                visit(&x);
                for v in idx.iter_mut() {
                    *v += 1;
                    if *v < per_axis {
                        continue 'grid;
                    }
                    *v = 0;
                }
                break;
            }
            DirectionMethod::SampledGrid
        };
        let margin = if constant { 1.0 } else { MARGIN };
        let scale = metric.alpha_lower().sqrt();
        let factor = |sup_w: f64| (scale * (margin * sup_w).max(0.0).sqrt()).min(1.0);
        Self {
            position_coordinates: position,
            position_factor: factor(pos_max),
            coordinate_factors: diag_max.iter().map(|&d| factor(d)).collect(),
            method,
        }
    }

    /// `ρ_position = κ_P ρ`.
    pub fn position(&self, rho: f64) -> f64 {
        self.position_factor * rho
    }

    /// `ρ_i = κ_i ρ` per state coordinate.
    pub fn coordinates(&self, rho: f64) -> Vec<f64> {
        self.coordinate_factors.iter().map(|k| k * rho).collect()
    }
}

fn finite_mid(lo: f64, hi: f64) -> f64 {
    match (lo.is_finite(), hi.is_finite()) {
        (true, true) => 0.5 * (lo + hi),
        (true, false) => lo,
        (false, true) => hi,
        (false, false) => 0.0,
    }
}
