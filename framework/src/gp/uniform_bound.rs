//! The uniform error bounds of Theorem 3 (theory.md §3.5–3.6) for a multi-output GP:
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
//!   compass search, times a safety factor 1.02;
//! * `branch_and_bound` (rigorous): [`crate::numerics::branch_and_bound::maximize`] on
//!   `σ_N` (and on each `σ_{N,ij}`) with cell bounds proven below ([`CellConstants`]), to a
//!   relative tolerance; an exhausted cell budget still gives an upper bound (reported as
//!   not converged).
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
use crate::numerics::branch_and_bound::{SearchSettings, cell_radius, maximize};
use crate::numerics::lapack;

/// How to take the supremum over the box.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "method", rename_all = "snake_case")]
#[non_exhaustive]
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
    /// Branch and bound on `σ_N` and each `σ_{N,ij}` with proven cell bounds (rigorous).
    BranchAndBound {
        /// Relative tolerance of each std supremum (`U − σ* ≤ rel_tol·σ*`).
        rel_tol: f64,
        /// Cells evaluated at most per search (one search per output and per entry).
        max_cells: usize,
    },
}

impl SupremumMethod {
    /// The method's name in reports.
    pub fn name(&self) -> &'static str {
        match self {
            SupremumMethod::Prior => "prior",
            SupremumMethod::Grid { .. } => "grid",
            SupremumMethod::Sampled { .. } => "sampled",
            SupremumMethod::BranchAndBound { .. } => "branch_and_bound",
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
    /// `prior`, `grid`, `sampled` or `branch_and_bound`.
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
    /// Branch and bound: whether every search met its tolerance within the cell budget (a
    /// search that did not still returns an upper bound, only a looser one).
    #[serde(default)]
    pub converged: Option<bool>,
    /// Branch and bound: cells evaluated over every search.
    #[serde(default)]
    pub cells: Option<usize>,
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

/// The results of one output's branch-and-bound searches.
struct SearchedStds {
    std: f64,
    entry_std: Vec<f64>,
    cells: usize,
    converged: bool,
}

/// `σ²_N(z)`, `∇σ²_N(z)` and the diagonal of `Σ_∇(z)`, with buffers reused across points.
struct LocalPosterior<'a> {
    gp: &'a GpOutput,
    /// Columns `0..d`: `J`, then `L⁻¹J`; column `d`: `k_*`, then `L⁻¹k_*`.
    rhs: DMatrix<f64>,
    g: Vec<f64>,
    g2: Vec<f64>,
    prior: DMatrix<f64>,
    var: f64,
    grad_var: Vec<f64>,
    entry_var: Vec<f64>,
}

impl<'a> LocalPosterior<'a> {
    fn new(gp: &'a GpOutput) -> Self {
        let (n, d) = (gp.len(), gp.input_dim());
        Self {
            gp,
            rhs: DMatrix::zeros(n, d + 1),
            g: vec![0.0; d],
            g2: vec![0.0; d],
            prior: DMatrix::zeros(d, d),
            var: 0.0,
            grad_var: vec![0.0; d],
            entry_var: vec![0.0; d],
        }
    }

    /// With `v = L⁻¹k_*`, `V = L⁻¹J`: `σ² = k(z, z) − vᵀv` (clamped at 0),
    /// `∇σ² = ∇_z[k(z, z)] − 2Vᵀv`, `σ²_j = ∂_j∂'_j k(z, z) − ‖V_{:,j}‖²` (clamped at 0).
    fn eval(&mut self, z: &[f64]) {
        let (gp, d) = (self.gp, z.len());
        let kernel = gp.kernel();
        let inputs = gp.inputs();
        for k in 0..gp.len() {
            let v = kernel.value_and_gradient(z, inputs.column(k).as_slice(), &mut self.g);
            self.rhs[(k, d)] = v;
            for j in 0..d {
                self.rhs[(k, j)] = self.g[j];
            }
        }
        lapack::solve_lower_in_place(gp.cholesky(), &mut self.rhs);
        let v = self.rhs.column(d);
        self.var = (kernel.value(z, z) - v.dot(&v)).max(0.0);
        kernel.gradient(z, z, &mut self.g);
        kernel.gradient_second(z, z, &mut self.g2);
        kernel.cross_hessian(z, z, &mut self.prior);
        for j in 0..d {
            let vj = self.rhs.column(j);
            self.grad_var[j] = self.g[j] + self.g2[j] - 2.0 * vj.dot(&v);
            self.entry_var[j] = (self.prior[(j, j)] - vj.dot(&vj)).max(0.0);
        }
    }
}

/// Constants of the branch-and-bound cell bounds of one output [DER]. Write `f = g − ν` for
/// the posterior process (covariance `k_N`, `σ²_N(x) = E f(x)²`), `s_j ≥ std ∂_j g(x)` and
/// `S_lj ≥ std ∂_l∂_j g(x)` the kernel's prior derivative stds
/// ([`crate::kernel::DerivativeConstants`]). Conditioning never increases the variance of a
/// linear functional of `g`, so every posterior std below is at most the prior one.
///
/// * `σ_N` is Lipschitz with `L_σ = sup_u std ∂_u g ≤ ‖s‖` (`std ∂_u g ≤ Σ_j |u_j| s_j`;
///   or the kernel's [`crate::kernel::Kernel::directional_derivative_std`]): by the triangle
///   inequality in `L²`, `|σ_N(x) − σ_N(y)| ≤ (Var_N[g(x) − g(y)])^{1/2}
///   ≤ (Var[g(x) − g(y)])^{1/2} ≤ ‖x − y‖ L_σ`;
/// * likewise `σ_{N,j}` is Lipschitz with `sup_u std ∂_u∂_j g ≤ min(‖S_{:,j}‖, λ₂)`, where
///   `λ₂ = sup_u std ∂²_u g ≤ ‖S‖₂` (`std ∂²_u g ≤ |u|ᵀS|u|`) bounds every mixed
///   `std ∂_a∂_b g` of unit `a, b` too (polarisation of the symmetric `(a, b) ↦ ∂_a∂_b g`);
/// * `∂²_u σ²_N = 2E(∂_u f)² + 2E f ∂²_u f ≤ 2L_σ² + 2σ_N(x)λ₂` (Cauchy–Schwarz), so on a
///   cell of centre `c` and half-widths `h` (radius `r`)
///   `σ²_N ≤ σ²_N(c) + Σ_j |∂_jσ²_N(c)| h_j + (L_σ² + σ̄λ₂) r²` with `σ̄` any bound of `σ_N`
///   on the cell;
/// * the grid method's moduli: `σ²_N(x) ≤ σ²_N(c) + min(ω_σ(τ)² r/τ, L_{σ²} r)` (and per
///   entry with `ω_j`, `L_{σ²_j}`).
///
/// A cell's bound is the smallest of these.
struct CellConstants {
    prior_std: f64,
    std_lipschitz: f64,
    second: f64,
    value_modulus: f64,
    entry_lipschitz: Vec<f64>,
    entry_modulus: Vec<f64>,
}

impl CellConstants {
    fn new(gp: &GpOutput, c: &OutputBoundConstants, domain: &Bounds) -> Result<Self> {
        let kernel = gp.kernel();
        let deriv = kernel.derivative_constants(domain).ok_or_else(|| {
            Error::setting(
                "kernel",
                format!(
                    "the `{}` kernel provides no derivative constants; branch and bound needs them",
                    kernel.name()
                ),
            )
        })?;
        let s = &deriv.derivative_std_max;
        let s_mat = &deriv.second_derivative_std_max;
        let directional = |p: usize| {
            kernel
                .directional_derivative_std(p, domain)
                .unwrap_or(f64::INFINITY)
        };
        let second = s_mat.clone().singular_values().max().min(directional(2));
        let (lv, le) = variance_lipschitz(gp, c);
        Ok(Self {
            prior_std: c.prior_std,
            std_lipschitz: s
                .iter()
                .map(|v| v * v)
                .sum::<f64>()
                .sqrt()
                .min(directional(1)),
            second,
            value_modulus: (c.omega_sigma.powi(2) / c.tau).min(lv),
            entry_lipschitz: (0..s_mat.ncols())
                .map(|j| s_mat.column(j).norm().min(second))
                .collect(),
            entry_modulus: c
                .omega_entry
                .iter()
                .zip(&le)
                .map(|(w, l)| (w * w / c.tau).min(*l))
                .collect(),
        })
    }

    /// `sup σ_N` on a cell of radius `r` from `σ²_N(c)` and `Σ_j |∂_jσ²_N(c)| h_j`.
    fn std_bound(&self, var: f64, slope: f64, r: f64) -> f64 {
        let lipschitz = var.sqrt() + self.std_lipschitz * r;
        let modulus = (var + self.value_modulus * r).sqrt();
        let cap = lipschitz.min(self.prior_std);
        let taylor =
            (var + slope + (self.std_lipschitz.powi(2) + cap * self.second) * r * r).sqrt();
        lipschitz.min(modulus).min(taylor)
    }

    /// `sup σ_{N,j}` on a cell of radius `r` from `σ²_{N,j}(c)`.
    fn entry_std_bound(&self, j: usize, var: f64, r: f64) -> f64 {
        (var.sqrt() + self.entry_lipschitz[j] * r).min((var + self.entry_modulus[j] * r).sqrt())
    }
}

impl<'a> UniformErrorBound<'a> {
    /// Computes every constant (theory.md §3.7 steps 1–4).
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

    /// The suprema over the box by `method` (theory.md §3.6).
    pub fn supremum(&self, method: &SupremumMethod) -> Result<BoundReport> {
        let d = self.domain.dim();
        let mut covering = None;
        let mut search: Option<(bool, usize)> = None;
        let mut outputs = Vec::new();
        for (o, c) in self.gp.outputs().iter().zip(&self.constants) {
            let (std, entry_std) = match method {
                SupremumMethod::BranchAndBound { rel_tol, max_cells } => {
                    let s = self.branch_and_bound_maxima(o, c, *rel_tol, *max_cells)?;
                    let (conv, cells) = search.unwrap_or((true, 0));
                    search = Some((conv && s.converged, cells + s.cells));
                    (
                        s.std.min(c.prior_std),
                        s.entry_std
                            .iter()
                            .zip(&c.entry_prior_std)
                            .map(|(a, b)| a.min(*b))
                            .collect(),
                    )
                }
                SupremumMethod::Prior => (c.prior_std, c.entry_prior_std.clone()),
                SupremumMethod::Grid { points_per_axis } => {
                    let (std, entry, radius) = self.grid_stds(o, c, *points_per_axis)?;
                    covering = Some(radius);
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
            converged: search.map(|s| s.0),
            cells: search.map(|s| s.1),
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

    /// Upper bounds of `sup σ_N` and each `sup σ_{N,j}` for one output from the grid's maxima
    /// plus the modulus of `σ²` over the covering radius `τ_G`: the smaller of
    /// `ω(τ_G)² = ω(τ)² τ_G/τ` and the Lipschitz bound `L_{σ²} τ_G` (see
    /// `variance_lipschitz`), each capped by the prior std; returns `τ_G` too.
    fn grid_stds(
        &self,
        o: &GpOutput,
        c: &OutputBoundConstants,
        points_per_axis: usize,
    ) -> Result<(f64, Vec<f64>, f64)> {
        let (max_var, max_evar, radius) = self.grid_maxima(o, points_per_axis)?;
        let scale = radius / c.tau;
        let (lv, le) = variance_lipschitz(o, c);
        let std = (max_var + (c.omega_sigma.powi(2) * scale).min(lv * radius))
            .sqrt()
            .min(c.prior_std);
        let entry = (0..self.domain.dim())
            .map(|j| {
                let modulus = (c.omega_entry[j].powi(2) * scale).min(le[j] * radius);
                (max_evar[j] + modulus).sqrt().min(c.entry_prior_std[j])
            })
            .collect();
        Ok((std, entry, radius))
    }

    /// Rigorous upper bounds of `sup σ_N` and each `sup σ_{N,j}` for one output by branch and
    /// bound with the cell bounds of [`CellConstants`].
    fn branch_and_bound_maxima(
        &self,
        gp: &GpOutput,
        c: &OutputBoundConstants,
        rel_tol: f64,
        max_cells: usize,
    ) -> Result<SearchedStds> {
        if !(rel_tol.is_finite() && rel_tol >= 0.0) {
            return Err(Error::setting(
                "rel_tol",
                format!("expected a non-negative relative tolerance, got {rel_tol}"),
            ));
        }
        if max_cells == 0 {
            return Err(Error::setting("max_cells", "expected at least one cell"));
        }
        let d = self.domain.dim();
        let k = CellConstants::new(gp, c, &self.domain)?;
        let mut post = LocalPosterior::new(gp);
        let settings = |scale: f64| SearchSettings {
            rel_tol,
            abs_tol: 1e-9 * scale,
            max_cells,
        };
        let value = maximize(&self.domain, &settings(c.prior_std), |centre, half| {
            post.eval(centre);
            let r = cell_radius(half);
            let slope: f64 = post
                .grad_var
                .iter()
                .zip(half)
                .map(|(g, h)| g.abs() * h)
                .sum();
            (post.var.sqrt(), k.std_bound(post.var, slope, r))
        })?;
        let (mut converged, mut cells) = (value.converged, value.cells);
        let mut entry_std = Vec::with_capacity(d);
        for j in 0..d {
            let e = maximize(
                &self.domain,
                &settings(c.entry_prior_std[j]),
                |centre, half| {
                    post.eval(centre);
                    let v = post.entry_var[j];
                    (v.sqrt(), k.entry_std_bound(j, v, cell_radius(half)))
                },
            )?;
            converged &= e.converged;
            cells += e.cells;
            entry_std.push(e.upper);
        }
        Ok(SearchedStds {
            std: value.upper,
            entry_std,
            cells,
            converged,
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
