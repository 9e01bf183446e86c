//! The uniform error bounds of Theorem 3 (math.md §3.5–3.6) for a multi-output GP:
//!
//! `Δh(x, τ) = (Σ_i (√β₁ σ_{N,i}(x) + γ_i)²)^{1/2}`,
//! `∇Δh(x, τ) = (Σ_{i,j} (√β₂ σ_{N,ij}(x) + γ_ij)²)^{1/2}` (Frobenius, hence spectral),
//! holding jointly on the box with probability `≥ 1 − δ`, and their suprema by three methods:
//!
//! * `prior` (rigorous, ignores the data): `σ_{N,i} ≤ σ_f`, `σ_{N,ij} ≤ σ_f/ℓ_j`;
//! * `grid` (rigorous): on a grid of covering radius `τ_G`,
//!   `sup σ_N ≤ (max_G σ²_N + ω_σ(τ_G)²)^{1/2}`, since `|σ²(x) − σ²(x')| ≤ ω_σ(τ_G)²` when
//!   `‖x − x'‖ ≤ τ_G` (the inequality behind §3.1's `ω_σ`; this is tighter than
//!   `max_G σ_N + ω_σ(τ_G)` of §3.6 because `√(a² + b²) ≤ a + b`); likewise for `σ_{N,ij}`;
//! * `sampled` (practical, not rigorous): the maximum over uniform samples refined by a
//!   compass search, times a safety factor 1.02.
//!
//! Bounds are taken per output and per entry, then combined; this is an upper bound of the
//! supremum of the combination.

use nalgebra::{DMatrix, DVector};
use rand::rngs::StdRng;
use rand::{RngExt, SeedableRng};
use serde::{Deserialize, Serialize};

use super::bound_constants::{BoundSettings, OutputBoundConstants, output_constants};
use super::multi::MultiOutputGp;
use super::output::GpOutput;
use crate::error::{Error, Result};
use crate::numerics::Bounds;

/// How to take the supremum over the box.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "method", rename_all = "snake_case")]
pub enum SupremumMethod {
    /// Prior stds (rigorous, data-free).
    Prior,
    /// A grid with `points_per_axis` nodes per input coordinate (rigorous).
    Grid {
        /// Nodes per axis (≥ 2).
        points_per_axis: usize,
    },
    /// Uniform samples plus local ascent (not rigorous).
    Sampled {
        /// Number of samples.
        samples: usize,
        /// Seed of the samples.
        seed: u64,
    },
}

impl SupremumMethod {
    /// The method's name in reports.
    pub fn name(&self) -> &'static str {
        match self {
            SupremumMethod::Prior => "prior",
            SupremumMethod::Grid { .. } => "grid",
            SupremumMethod::Sampled { .. } => "sampled",
        }
    }

    /// Whether the supremum is a proven upper bound.
    pub fn rigorous(&self) -> bool {
        !matches!(self, SupremumMethod::Sampled { .. })
    }
}

/// The bound at one point.
#[derive(Debug, Clone, PartialEq)]
pub struct PointBound {
    /// `Δh(x, τ)`.
    pub value: f64,
    /// `∇Δh(x, τ)`.
    pub gradient: f64,
    /// `√β₁ σ_{N,i}(x) + γ_i` per output.
    pub outputs: DVector<f64>,
    /// `√β₂ σ_{N,ij}(x) + γ_ij`, `m × d`.
    pub entries: DMatrix<f64>,
}

/// The supremum for one output.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct OutputSupremum {
    /// Upper bound on `sup σ_{N,i}`.
    pub std: f64,
    /// Upper bounds on `sup σ_{N,ij}` per input coordinate.
    pub entry_std: Vec<f64>,
    /// `sup (√β₁ σ_{N,i} + γ_i)`.
    pub value: f64,
    /// `(Σ_j sup(√β₂ σ_{N,ij} + γ_ij)²)^{1/2}`.
    pub gradient: f64,
    /// Every constant that went into it.
    pub constants: OutputBoundConstants,
}

/// Suprema of the bounds over the box: what the certificate consumes.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BoundReport {
    /// `prior`, `grid` or `sampled`.
    pub method: String,
    /// Whether the suprema are proven.
    pub rigorous: bool,
    /// `δ`.
    pub delta: f64,
    /// `τ` (of the first output; all share the data size).
    pub tau: f64,
    /// The box's lower corner (GP input coordinates).
    pub box_lower: Vec<f64>,
    /// The box's upper corner.
    pub box_upper: Vec<f64>,
    /// Grid covering radius `τ_G` (grid method).
    pub grid_covering_radius: Option<f64>,
    /// `Δ_{h−ν} ≥ sup Δh`.
    pub value: f64,
    /// `Δ_{∂(h−ν)} ≥ sup ∇Δh`.
    pub gradient: f64,
    /// Per-output suprema and constants.
    pub outputs: Vec<OutputSupremum>,
}

/// Theorem 3's bounds for a fitted multi-output GP on a box of its input coordinates.
#[derive(Debug)]
pub struct UniformErrorBound<'a> {
    gp: &'a MultiOutputGp,
    domain: Bounds,
    settings: BoundSettings,
    constants: Vec<OutputBoundConstants>,
}

/// `σ²_N(z)` and the diagonal of `Σ_∇(z)`.
fn variances(gp: &GpOutput, z: &[f64]) -> (f64, Vec<f64>) {
    let p = gp.predict(z);
    (
        p.variance,
        (0..z.len())
            .map(|j| p.gradient_covariance[(j, j)].max(0.0))
            .collect(),
    )
}

/// Lipschitz constants of `σ²_N` and of each `σ²_{N,j}` on the box [DER]:
/// `∇σ² = −2Jᵀ K̃⁻¹k_*` with `‖J‖ ≤ √N L_k` and `‖K̃⁻¹k_*‖ ≤ ‖L⁻¹‖‖L⁻¹k_*‖ ≤ σ_f/√(σ² + ε)`
/// (because `‖L⁻¹k_*‖² = k(x,x) − σ²_N ≤ σ_f²`), so `L_{σ²} ≤ 2√N L_k σ_f/√(σ² + ε)`; likewise
/// `L_{σ²_j} ≤ 2√N ∇L_K s_j/√(σ² + ε)` with `s_j` the prior std of `∂_j g` (stationary kernel:
/// the prior terms have zero gradient). Smaller than `ω²/τ` by about `√N σ_f/σ`.
fn variance_lipschitz(gp: &GpOutput, c: &OutputBoundConstants) -> (f64, Vec<f64>) {
    let n = gp.len() as f64;
    let inv_sqrt = c.inverse_gram_norm.sqrt();
    let value = 2.0 * n.sqrt() * c.kernel_lipschitz * c.prior_std * inv_sqrt;
    let entries = c
        .entry_prior_std
        .iter()
        .map(|s| 2.0 * n.sqrt() * c.kernel_gradient_lipschitz * s * inv_sqrt)
        .collect();
    (value, entries)
}

impl<'a> UniformErrorBound<'a> {
    /// Computes every constant (math.md §3.7 steps 1–4).
    pub fn new(gp: &'a MultiOutputGp, domain: Bounds, settings: BoundSettings) -> Result<Self> {
        let m = gp.outputs().len();
        let constants = gp
            .outputs()
            .iter()
            .map(|o| output_constants(o, &domain, m, &settings))
            .collect::<Result<Vec<_>>>()?;
        Ok(Self {
            gp,
            domain,
            settings,
            constants,
        })
    }

    /// The constants per output.
    pub fn constants(&self) -> &[OutputBoundConstants] {
        &self.constants
    }

    /// `Δh(z, τ)` and `∇Δh(z, τ)` at a point `z` of the GP's input space.
    pub fn at(&self, z: &[f64]) -> PointBound {
        let m = self.constants.len();
        let d = z.len();
        let mut outputs = DVector::zeros(m);
        let mut entries = DMatrix::zeros(m, d);
        for (i, (o, c)) in self.gp.outputs().iter().zip(&self.constants).enumerate() {
            let (var, evar) = variances(o, z);
            outputs[i] = c.beta_value.sqrt() * var.sqrt() + c.gamma;
            for j in 0..d {
                entries[(i, j)] = c.beta_entry.sqrt() * evar[j].sqrt() + c.gamma_entry[j];
            }
        }
        PointBound {
            value: outputs.norm(),
            gradient: entries.norm(),
            outputs,
            entries,
        }
    }

    /// The suprema over the box by `method` (math.md §3.6).
    pub fn supremum(&self, method: &SupremumMethod) -> Result<BoundReport> {
        let d = self.domain.dim();
        let mut covering = None;
        let mut outputs = Vec::new();
        for (o, c) in self.gp.outputs().iter().zip(&self.constants) {
            let (std, entry_std) = match method {
                SupremumMethod::Prior => (c.prior_std, c.entry_prior_std.clone()),
                SupremumMethod::Grid { points_per_axis } => {
                    let (max_var, max_evar, radius) = self.grid_maxima(o, *points_per_axis)?;
                    covering = Some(radius);
                    // Modulus of σ² over τ_G: the smaller of ω(τ_G)² = ω(τ)² τ_G/τ and the
                    // Lipschitz bound L_{σ²} τ_G (see `variance_lipschitz`).
                    let scale = radius / c.tau;
                    let (lv, le) = variance_lipschitz(o, c);
                    let std = (max_var + (c.omega_sigma.powi(2) * scale).min(lv * radius))
                        .sqrt()
                        .min(c.prior_std);
                    let entry = (0..d)
                        .map(|j| {
                            let modulus = (c.omega_entry[j].powi(2) * scale).min(le[j] * radius);
                            (max_evar[j] + modulus).sqrt().min(c.entry_prior_std[j])
                        })
                        .collect();
                    (std, entry)
                }
                SupremumMethod::Sampled { samples, seed } => {
                    let (max_var, max_evar) = self.sampled_maxima(o, *samples, *seed)?;
                    let f = 1.02;
                    (
                        (f * max_var.sqrt()).min(c.prior_std),
                        (0..d)
                            .map(|j| (f * max_evar[j].sqrt()).min(c.entry_prior_std[j]))
                            .collect(),
                    )
                }
            };
            let value = c.beta_value.sqrt() * std + c.gamma;
            let gradient = (0..d)
                .map(|j| (c.beta_entry.sqrt() * entry_std[j] + c.gamma_entry[j]).powi(2))
                .sum::<f64>()
                .sqrt();
            outputs.push(OutputSupremum {
                std,
                entry_std,
                value,
                gradient,
                constants: c.clone(),
            });
        }
        Ok(BoundReport {
            method: method.name().to_string(),
            rigorous: method.rigorous(),
            delta: self.settings.delta,
            tau: self.constants.first().map_or(0.0, |c| c.tau),
            box_lower: self.domain.lower.iter().copied().collect(),
            box_upper: self.domain.upper.iter().copied().collect(),
            grid_covering_radius: covering,
            value: outputs
                .iter()
                .map(|o| o.value * o.value)
                .sum::<f64>()
                .sqrt(),
            gradient: outputs
                .iter()
                .map(|o| o.gradient * o.gradient)
                .sum::<f64>()
                .sqrt(),
            outputs,
        })
    }

    fn grid_maxima(&self, gp: &GpOutput, p: usize) -> Result<(f64, Vec<f64>, f64)> {
        let d = self.domain.dim();
        if p < 2 {
            return Err(Error::setting(
                "points_per_axis",
                format!("a grid needs at least 2 nodes per axis, got {p}"),
            ));
        }
        let total = (p as f64).powi(d as i32);
        if total > 5e6 {
            return Err(Error::setting(
                "points_per_axis",
                format!("{p}^{d} grid nodes is too many (limit 5·10⁶)"),
            ));
        }
        let h: Vec<f64> = (0..d)
            .map(|l| (self.domain.upper[l] - self.domain.lower[l]) / (p - 1) as f64)
            .collect();
        let radius = 0.5 * h.iter().map(|v| v * v).sum::<f64>().sqrt();
        let mut idx = vec![0usize; d];
        let mut z = vec![0.0; d];
        let (mut max_var, mut max_evar) = (0.0f64, vec![0.0f64; d]);
        loop {
            for l in 0..d {
                z[l] = self.domain.lower[l] + idx[l] as f64 * h[l];
            }
            let (v, ev) = variances(gp, &z);
            max_var = max_var.max(v);
            for j in 0..d {
                max_evar[j] = max_evar[j].max(ev[j]);
            }
            let mut l = 0;
            while l < d {
                idx[l] += 1;
                if idx[l] < p {
                    break;
                }
                idx[l] = 0;
                l += 1;
            }
            if l == d {
                break;
            }
        }
        Ok((max_var, max_evar, radius))
    }

    fn sampled_maxima(&self, gp: &GpOutput, samples: usize, seed: u64) -> Result<(f64, Vec<f64>)> {
        let d = self.domain.dim();
        if samples == 0 {
            return Err(Error::setting("samples", "expected at least one sample"));
        }
        let mut rng = StdRng::seed_from_u64(seed);
        // Quantity 0 is σ², quantity 1 + j is Σ_∇,jj; keep the best point of each.
        let mut best: Vec<(f64, Vec<f64>)> = vec![(-1.0, vec![0.0; d]); d + 1];
        let mut z = vec![0.0; d];
        for _ in 0..samples {
            for (l, zl) in z.iter_mut().enumerate() {
                *zl = rng.random_range(self.domain.lower[l]..=self.domain.upper[l]);
            }
            let (v, ev) = variances(gp, &z);
            for (q, val) in std::iter::once(v).chain(ev).enumerate() {
                if val > best[q].0 {
                    best[q] = (val, z.clone());
                }
            }
        }
        let mut out = Vec::with_capacity(d + 1);
        for (q, (val, start)) in best.into_iter().enumerate() {
            out.push(self.compass_ascent(gp, q, val, start));
        }
        Ok((out[0], out[1..].to_vec()))
    }

    /// Compass search maximising quantity `q` from `start` inside the box.
    fn compass_ascent(&self, gp: &GpOutput, q: usize, mut best: f64, mut z: Vec<f64>) -> f64 {
        let d = z.len();
        let eval = |z: &[f64]| {
            let (v, ev) = variances(gp, z);
            if q == 0 { v } else { ev[q - 1] }
        };
        let mut step: Vec<f64> = (0..d)
            .map(|l| 0.05 * (self.domain.upper[l] - self.domain.lower[l]))
            .collect();
        for _ in 0..200 {
            let mut improved = false;
            for l in 0..d {
                for sign in [1.0, -1.0] {
                    let mut c = z.clone();
                    c[l] =
                        (c[l] + sign * step[l]).clamp(self.domain.lower[l], self.domain.upper[l]);
                    let v = eval(&c);
                    if v > best {
                        best = v;
                        z = c;
                        improved = true;
                    }
                }
            }
            if !improved {
                step.iter_mut().for_each(|s| *s *= 0.5);
                if step
                    .iter()
                    .zip(0..d)
                    .all(|(s, l)| *s < 1e-7 * (self.domain.upper[l] - self.domain.lower[l]))
                {
                    break;
                }
            }
        }
        best.max(0.0)
    }
}
