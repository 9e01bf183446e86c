//! Rigorous suprema of the posterior mean of a multi-output GP over a box of its inputs:
//! `sup ‖ν‖` and `sup ‖∂ν/∂x‖_F`, by branch and bound
//! ([`crate::numerics::branch_and_bound::maximize`]) on the combined functions
//! `‖μ(x)‖ = (Σ_i μ_i(x)²)^{1/2}` and `‖∇μ(x)‖_F = (Σ_i ‖∇μ_i(x)‖²)^{1/2}`. With directions
//! `ν = Eμ`, `E` orthonormal, `‖ν‖ = ‖μ‖` and `‖∂ν‖_F = ‖∂μ‖_F`; the columns of `∂ν/∂x` of
//! state coordinates the GP does not see are zero.
//!
//! Constants per output `μ_i = Σ_k α_k k(·, x_k)` [DER]:
//!
//! * `‖∇μ_i‖ ≤ L_i = min(‖α‖₁ L_K, ‖μ_i‖_H t₁)` and `‖∇²μ_i‖ ≤ M_i = min(‖α‖₁ ∇L_K,
//!   ‖μ_i‖_H t₂)`, with `L_K ≥ sup‖∇k‖`, `∇L_K ≥ sup‖∇²k‖` ([`crate::kernel::KernelLipschitz`])
//!   and `t_p ≥ sup_u std ∂^p_u g`, the kernel's directional constant or, from the prior
//!   derivative stds `s_j`, `S_lj` ([`crate::kernel::DerivativeConstants`]), `t₁ ≤ ‖s‖`,
//!   `t₂ ≤ ‖S‖₂`: in the kernel's RKHS `H`,
//!   `|∂_u μ(x)| = |⟨μ, ∂_u k(·, x)⟩_H| ≤ ‖μ‖_H (∂_u∂'_u k(x, x))^{1/2} ≤ ‖μ‖_H t₁` and
//!   `|∂²_u μ(x)| ≤ ‖μ‖_H (∂²_u∂'²_u k(x, x))^{1/2} ≤ ‖μ‖_H t₂` (`∇²μ` is symmetric, so its
//!   norm is `sup_u |∂²_u μ|`), where
//!   `‖μ‖²_H = αᵀKα = yᵀα − (σ² + ε)‖α‖²` (`K̃ = K + (σ² + ε)I`). The RKHS bound does not grow
//!   with `‖α‖₁` (large when the noise is small); the smaller of the two is taken.
//! * Value, on a cell of centre `c`, half-widths `h`, radius `r`: by Taylor,
//!   `μ(x) = μ(c) + J(c)(x − c) + R` with `|R_i| ≤ ½M_i r²`, so
//!   `‖μ(x)‖ ≤ max_{vertices δ} ‖μ(c) + J(c)δ‖ + ½‖M‖ r²` (a convex function's maximum on a
//!   box is at a vertex; `d ≤ 10`), and `‖μ(x)‖ ≤ ‖μ(c)‖ + ‖L‖ r`; the smaller is the bound.
//! * Jacobian: `‖∇μ(x) − ∇μ(c)‖_F ≤ ‖M‖ r` (row by row), so `‖∇μ(x)‖_F ≤ ‖∇μ(c)‖_F + ‖M‖ r`;
//!   and, for kernels with a third-order directional constant `t₃ ≥ sup_u std ∂³_u g`
//!   ([`crate::kernel::Kernel::directional_derivative_std`]), by Taylor with
//!   `T_i = ‖μ_i‖_H t₃ ≥ sup_u |∂³_u μ_i|` (which bounds the symmetric 3-tensor `D³μ_i`,
//!   Banach's polarisation), `‖∇μ(x)‖_F ≤ max_{vertices δ} ‖∇μ(c) + (∇²μ_i(c)δ)_i‖_F + ½‖T‖ r²`.
//!
//! A kernel whose constants are not finite falls back to seeded samples (not rigorous).

use nalgebra::{DMatrix, DVector};
use rand::SeedableRng;
use rand::rngs::StdRng;
use serde::Serialize;

use super::multi::MultiOutputGp;
use super::output::GpOutput;
use crate::error::{Error, Result};
use crate::numerics::Bounds;
use crate::numerics::branch_and_bound::{SearchSettings, cell_radius, maximize};

/// `sup ‖ν‖` and `sup ‖∂ν/∂x‖_F` over a box, and how they were obtained.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct MeanSuprema {
    /// Upper bound of `sup ‖ν‖` (rigorous) or its sampled maximum.
    pub value: f64,
    /// Upper bound of `sup ‖∂ν/∂x‖_F` (rigorous) or its sampled maximum.
    pub jacobian: f64,
    /// Whether both are proven upper bounds.
    pub rigorous: bool,
    /// `branch_and_bound` or `sampled`.
    pub method: &'static str,
    /// Branch and bound: whether both searches met the tolerance within the budget (an
    /// unconverged search is still an upper bound). Sampled: `false`.
    pub converged: bool,
    /// Cells (branch and bound) or points (sampled) evaluated.
    pub cells: usize,
}

/// Settings of [`mean_suprema`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MeanSupremumSettings {
    /// Tolerance and budget of each of the two searches.
    pub search: SearchSettings,
    /// Samples of the fallback for kernels without finite constants.
    pub fallback_samples: usize,
    /// Seed of the fallback.
    pub seed: u64,
}

impl Default for MeanSupremumSettings {
    /// The default search (1 %, 200 000 cells); 2000 fallback samples, seed 0.
    fn default() -> Self {
        Self {
            search: SearchSettings::default(),
            fallback_samples: 2000,
            seed: 0,
        }
    }
}

/// `(L_i, M_i, T_i)` of the module documentation for one output (`T_i = ∞` without a
/// third-order constant); `None` if `L_i` or `M_i` is not finite.
fn output_constants(o: &GpOutput, domain: &Bounds) -> Option<(f64, f64, f64)> {
    let kernel = o.kernel();
    let lip = kernel.lipschitz(domain);
    let alpha = o.alpha();
    let a1: f64 = alpha.iter().map(|a| a.abs()).sum();
    // ‖μ‖²_H = αᵀKα = yᵀα − (σ² + ε)‖α‖², with a relative margin for rounding.
    let quad = o.targets().dot(alpha).max(0.0);
    let noise = 1.0 / o.inverse_gram_norm_bound();
    let h = ((quad - noise * alpha.norm_squared()).max(0.0) + 1e-9 * quad).sqrt();
    let directional = |p: usize| {
        kernel
            .directional_derivative_std(p, domain)
            .unwrap_or(f64::INFINITY)
    };
    let (mut s1, mut s2) = (directional(1), directional(2));
    if let Some(deriv) = kernel.derivative_constants(domain) {
        let s = deriv.derivative_std_max.iter().map(|v| v * v).sum::<f64>();
        s1 = s1.min(s.sqrt());
        s2 = s2.min(
            deriv
                .second_derivative_std_max
                .clone()
                .singular_values()
                .max(),
        );
    }
    // `min` ignores a NaN operand; the products are `NaN` only for `h = 0` and an infinite
    // constant, when the other bound (`‖α‖₁ = 0`) is exact.
    let l = (a1 * lip.value).min(h * s1);
    let m = (a1 * lip.gradient).min(h * s2);
    let t = h * directional(3);
    (l.is_finite() && m.is_finite() && l >= 0.0 && m >= 0.0).then_some((
        l,
        m,
        if t.is_finite() { t } else { f64::INFINITY },
    ))
}

/// `sup ‖ν‖` and `sup ‖∂ν/∂x‖_F` over `domain` (the GP's input coordinates) by branch and
/// bound (module documentation); kernels without finite constants fall back to
/// [`sampled_mean_suprema`] with `settings.fallback_samples` and `settings.seed`.
pub fn mean_suprema(
    gp: &MultiOutputGp,
    domain: &Bounds,
    settings: &MeanSupremumSettings,
) -> Result<MeanSuprema> {
    let d = check_domain(gp, domain)?;
    let constants: Option<Vec<(f64, f64, f64)>> = gp
        .outputs()
        .iter()
        .map(|o| output_constants(o, domain))
        .collect();
    let Some(constants) = constants else {
        return sampled_mean_suprema(gp, domain, settings.fallback_samples, settings.seed);
    };
    let norm =
        |f: fn(&(f64, f64, f64)) -> f64| constants.iter().map(|c| f(c) * f(c)).sum::<f64>().sqrt();
    let (l_norm, m_norm, t_norm) = (norm(|c| c.0), norm(|c| c.1), norm(|c| c.2));
    let q = gp.outputs().len();
    let mut mu = vec![0.0; q];
    let mut jac = DMatrix::zeros(q, d);
    let mut grad = vec![0.0; d];
    let mut eval = |z: &[f64], mu: &mut [f64], jac: &mut DMatrix<f64>| {
        for (i, o) in gp.outputs().iter().enumerate() {
            mu[i] = o.mean_and_gradient(z, &mut grad);
            for j in 0..d {
                jac[(i, j)] = grad[j];
            }
        }
    };
    let vertices = d <= 10;
    let second_order_jacobian = vertices && t_norm.is_finite();
    let mut shifted = vec![0.0; q];
    let value = maximize(domain, &settings.search, |c, h| {
        eval(c, &mut mu, &mut jac);
        let v = mu.iter().map(|m| m * m).sum::<f64>().sqrt();
        let r = cell_radius(h);
        let mut bound = v + l_norm * r;
        if vertices {
            let worst = largest_linearised_value(&mu, &jac, h, &mut shifted);
            bound = bound.min(worst + 0.5 * m_norm * r * r);
        }
        (v, bound)
    })?;
    // Hessians of every output at a cell's centre (second-order Jacobian bound).
    let mut hess: Vec<DMatrix<f64>> = vec![DMatrix::zeros(d, d); q];
    let mut one = DMatrix::zeros(d, d);
    let mut moved = DMatrix::zeros(q, d);
    let jacobian = maximize(domain, &settings.search, |c, h| {
        eval(c, &mut mu, &mut jac);
        let v = jac.norm();
        let r = cell_radius(h);
        let mut bound = v + m_norm * r;
        if second_order_jacobian {
            for (o, hi) in gp.outputs().iter().zip(hess.iter_mut()) {
                mean_hessian(o, c, hi, &mut one);
            }
            let worst = largest_linearised_jacobian(&jac, &hess, h, &mut moved);
            bound = bound.min(worst + 0.5 * t_norm * r * r);
        }
        (v, bound)
    })?;
    Ok(MeanSuprema {
        value: value.upper,
        jacobian: jacobian.upper,
        rigorous: true,
        method: "branch_and_bound",
        converged: value.converged && jacobian.converged,
        cells: value.cells + jacobian.cells,
    })
}

/// `max_v ‖μ(c) + J(c)(v − c)‖` over the cell's vertices `v = c ± h` (`shifted`: a buffer
/// of `μ`'s length); the linearisation's maximum is at a vertex (convexity of the norm).
fn largest_linearised_value(mu: &[f64], jac: &DMatrix<f64>, h: &[f64], shifted: &mut [f64]) -> f64 {
    let d = h.len();
    let mut worst = 0.0f64;
    for k in 0..(1usize << d) {
        shifted.copy_from_slice(mu);
        for j in 0..d {
            let step = if (k >> j) & 1 == 1 { h[j] } else { -h[j] };
            for (i, s) in shifted.iter_mut().enumerate() {
                *s += jac[(i, j)] * step;
            }
        }
        worst = worst.max(shifted.iter().map(|s| s * s).sum::<f64>());
    }
    worst.sqrt()
}

/// `max_v ‖J(c) + ∇²μ(c)·(v − c)‖_F` over the cell's vertices (`hess[i]`: output `i`'s
/// Hessian at `c`; `moved`: a buffer of `J`'s shape).
fn largest_linearised_jacobian(
    jac: &DMatrix<f64>,
    hess: &[DMatrix<f64>],
    h: &[f64],
    moved: &mut DMatrix<f64>,
) -> f64 {
    let d = h.len();
    let mut worst = 0.0f64;
    for k in 0..(1usize << d) {
        moved.copy_from(jac);
        for l in 0..d {
            let step = if (k >> l) & 1 == 1 { h[l] } else { -h[l] };
            for (i, hi) in hess.iter().enumerate() {
                for j in 0..d {
                    moved[(i, j)] += hi[(j, l)] * step;
                }
            }
        }
        worst = worst.max(moved.norm_squared());
    }
    worst.sqrt()
}

/// `∇²μ(z) = Σ_k α_k ∇²_z k(z, x_k)` into `out` (`one`: a `d × d` buffer).
fn mean_hessian(o: &GpOutput, z: &[f64], out: &mut DMatrix<f64>, one: &mut DMatrix<f64>) {
    out.fill(0.0);
    let kernel = o.kernel();
    for (k, a) in o.alpha().iter().enumerate() {
        kernel.hessian(z, o.inputs().column(k).as_slice(), one);
        *out += &*one * *a;
    }
}

fn check_domain(gp: &MultiOutputGp, domain: &Bounds) -> Result<usize> {
    let d = gp.input_coordinates().len();
    if domain.dim() != d || !domain.is_compact() {
        return Err(Error::setting(
            "box",
            format!("expected a compact box of dimension {d} (the GP's inputs), got {domain:?}"),
        ));
    }
    Ok(d)
}

/// `sup ‖ν‖` and `sup ‖∂ν/∂x‖_F` over `domain` by the box's corners and `samples` seeded
/// uniform samples (not rigorous).
pub fn sampled_mean_suprema(
    gp: &MultiOutputGp,
    domain: &Bounds,
    samples: usize,
    seed: u64,
) -> Result<MeanSuprema> {
    let d = check_domain(gp, domain)?;
    let mut rng = StdRng::seed_from_u64(seed ^ 0x6D65_616E); // "mean"
    let mut z = DVector::zeros(d);
    let mut grad = vec![0.0; d];
    let (mut value, mut jac) = (0.0f64, 0.0f64);
    let mut points = 0;
    let mut visit = |z: &[f64]| {
        let (mut v2, mut j2) = (0.0, 0.0);
        for o in gp.outputs() {
            let m = o.mean_and_gradient(z, &mut grad);
            v2 += m * m;
            j2 += grad.iter().map(|g| g * g).sum::<f64>();
        }
        value = value.max(v2.sqrt());
        jac = jac.max(j2.sqrt());
        points += 1;
    };
    for k in 0..(1usize << d.min(10)) {
        for l in 0..d {
            z[l] = if (k >> l) & 1 == 1 {
                domain.upper[l]
            } else {
                domain.lower[l]
            };
        }
        visit(z.as_slice());
    }
    for _ in 0..samples {
        domain.sample_into(&mut rng, &mut z);
        visit(z.as_slice());
    }
    Ok(MeanSuprema {
        value,
        jacobian: jac,
        rigorous: false,
        method: "sampled",
        converged: false,
        cells: points,
    })
}
