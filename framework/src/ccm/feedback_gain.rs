//! A rigorous bound on the min-norm CCM feedback `k = u − u_d` (`law.rs`) for a constant `B`,
//! from a differential feedback that meets the contraction condition at every point of the
//! geodesic (the construction behind Manchester & Slotine's Theorem 1; see
//! `docs/theory.md`, "The feedback bound").
//!
//! **Why a differential feedback bounds the law.** Along the geodesic `γ` from `x_d` to `x`
//! (energy `E`, constant speed `γ_sᵀMγ_s = E`), let `u(s) = u_d + ∫₀ˢ δu` with any
//! `δu(s) = K(γ(s))γ_s(s)` and `V(s) = f̄(γ(s)) + Bu(s)`. The first variation gives
//! `a + bᵀk_int = 2⟨γ_s, V⟩|₀¹ + 2λE = ∫₀¹ [γ_sᵀ(L_{V}M)γ_s + 2γ_sᵀMBδu] ds + 2λE` with
//! `k_int = u(1) − u_d`, so if the integrand is `≤ −2λγ_sᵀMγ_s` everywhere, `k_int` satisfies
//! the law's constraint `bᵀk ≤ −a`, and the law's minimum-norm `k` has `‖k‖ ≤ ‖k_int‖`.
//!
//! **The differential feedback.** In the dual variable `η = Mδx` the integrand condition
//! reads `ηᵀ(−∂_X W + ∂X·W + W·∂Xᵀ + 2λW)η + 2ηᵀBδu ≤ 0` for `X = f + Bν + Bu`. With
//! `D_j = ∂_{b_j}W` and the weak Killing condition `B⊥ᵀD_jB⊥ = 0` (checked on the
//! coefficients by the certificate), `D_j = BY_j + Y_jᵀBᵀ` for
//! `Y_j = B†D_j(I − ½P)`, `P = BB†`. The choice
//!
//! `δu = −½ρBᵀη − (∂ν/∂x)δx + Σ_j (u_j + ν_j) Y_j η`
//!
//! cancels the learned Jacobian and every input- and mean-dependent Killing term, leaving the
//! *strong* nominal condition `F(x) − ρBBᵀ ⪯ 0` with `F = −∂_f W + AW + WAᵀ + 2λW`,
//! `A = ∂f/∂x`, which [`differential_gain`] proves by branch and bound (Finsler's lemma:
//! some finite `ρ` exists wherever C1 holds strictly on a compact set).
//!
//! **The nominal part, pointwise minimal.** The first term need not be `−½ρBᵀη`: any `δu₀`
//! with `ηᵀF̃η + 2ηᵀBδu₀ ≤ 0` will do, and the smallest is
//! `‖δu₀‖ = (ηᵀF̃η)₊ / (2‖Bᵀη‖)` (`F̃ = F` here). In the metric's units (`ηᵀWη = 1`, so that
//! `‖M^{1/2}γ_s‖ = √E` scales it) its supremum `κ = sup_x sup_η (ηᵀF̃η)₊/(2‖Bᵀη‖)` is bounded by
//! weak duality: for every multiplier `ρ_k ≥ 0` with `μ_k ≥ sup_x λ_max(F − ρ_kBBᵀ)`,
//! `ηᵀFη ≤ ρ_k r² + μ̂_k` with `r = ‖Bᵀη‖ ≤ c_B` and `μ̂_k = μ_k ᾱ` (`μ_k ≥ 0`) or `μ_k α̲`
//! (`μ_k < 0`), so `κ ≤ sup_{0 < r ≤ c_B} min_k (μ̂_k + ρ_k r²)/(2r)` ([`differential_gain`]).
//! `½ρc_B` is the single-multiplier case; the family is never worse and usually much better.
//!
//! **The bound.** With `c_B = sup‖BᵀM^{1/2}‖`, `c_ν = sup‖∂ν/∂x‖_F / √α̲` (`‖γ_s‖ ≤ √(E/α̲)`)
//! and `c_Y = ‖B†‖√ᾱ (Σ_j sup‖D_j‖²)^{1/2}` (`‖Y_jM^{1/2}‖ ≤ ‖B†‖‖D_j‖‖I − ½P‖‖M^{1/2}‖`,
//! `‖I − ½P‖ = 1`), `g(s) = ‖u(s) − u_d‖` obeys
//! `g′ ≤ √E [κ + c_ν + c_Y(U_d + N_ν + g)]` for `‖u_d‖ ≤ U_d`, `‖ν‖ ≤ N_ν`, and by
//! Grönwall
//!
//! `‖k‖ ≤ g(1) ≤ (a₀/c_Y)(e^{c_Y√E} − 1)`,   `a₀ = κ + c_ν + c_Y(U_d + N_ν)`
//!
//! (`a₀√E` when `c_Y = 0`), monotone in `√E ≤ D̄`. It assumes an exact geodesic, as the law
//! does, and that the tube around the plan lies in the set on which the condition is proven.

use nalgebra::{DMatrix, DVector};

use super::metric::Metric;
use super::rigorous_c1::{Target, sup_contraction};
use crate::error::Result;
use crate::numerics::Bounds;
use crate::numerics::branch_and_bound::SearchSettings;
use crate::system::ControlAffineSystem;

/// The constants of the rigorous feedback bound (see the module docs).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FeedbackGain {
    /// The smallest `ρ` of the family with `sup λ_max(F − ρBBᵀ) < 0` proven on the set.
    pub multiplier: f64,
    /// `c_B = sup_x ‖B(x)ᵀM(x)^{1/2}‖`.
    pub b_metric: f64,
    /// `κ`, the bound of the pointwise minimal differential feedback per unit `√E`
    /// ([`differential_gain`]; `≤ ½ρc_B`).
    pub differential: f64,
    /// `c_Y = ‖B†‖ √ᾱ (Σ_j sup‖∂_{b_j}W‖²)^{1/2}` (0 when `W` does not vary along `B`).
    pub killing: f64,
    /// `α̲`, the lower bound of `M`.
    pub alpha_lower: f64,
    /// Cells the multiplier searches evaluated, in all.
    pub cells: usize,
}

impl FeedbackGain {
    /// `Δ_{u_fb}` at Riemannian distance `≤ distance`, for a plan input `‖u_d‖ ≤ input`, a
    /// learned mean `‖ν‖ ≤ mean` and `‖∂ν/∂x‖_F ≤ mean_jacobian`: the Grönwall bound above.
    pub fn bound(&self, distance: f64, input: f64, mean: f64, mean_jacobian: f64) -> f64 {
        let a0 = self.differential
            + mean_jacobian / self.alpha_lower.sqrt()
            + self.killing * (input + mean);
        let growth = self.killing * distance;
        if growth == 0.0 {
            a0 * distance
        } else {
            a0 / self.killing * growth.exp_m1()
        }
    }
}

/// A multiplier's supremum: an upper bound within 5 % (or 10⁻³) of it ...
const FAMILY: SearchSettings = SearchSettings {
    rel_tol: 0.05,
    abs_tol: 1e-3,
    max_cells: 50_000,
};

/// ... and, when it may be negative, a proof: done once the bound is within 90 % of the
/// best (negative) value found.
const PROOF: SearchSettings = SearchSettings {
    rel_tol: 0.9,
    abs_tol: 1e-12,
    max_cells: 200_000,
};

/// Intervals of the rigorous scan over `r ∈ (0, c_B]`, geometric from `10⁻⁶c_B`.
const SCAN: usize = 3000;

/// What [`differential_gain`] found.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DifferentialGain {
    /// `κ` (see the module docs).
    pub kappa: f64,
    /// The smallest multiplier of the family with a proven negative supremum.
    pub multiplier: f64,
    /// Cells the searches evaluated, in all.
    pub cells: usize,
}

/// `κ ≥ sup_x sup_η (ηᵀFη)₊ / (2‖Bᵀη‖)` for `ηᵀWη = 1` (see the module docs), from the
/// multipliers `0` and `s·2^j` (`j = −6, …, 10`, `s = μ₀/‖BBᵀ‖` the scale at which the
/// multiplier term matches the bound `μ₀` for `ρ = 0`). Each term
/// `t_k(r) = (μ̂_k + ρ_k r²)/(2r)` is convex in `r > 0` when `μ̂_k ≥ 0` and increasing when
/// `μ̂_k < 0`, so on an interval its maximum is at an end:
/// `sup_{[r_i, r_{i+1}]} min_k t_k ≤ min_k max(t_k(r_i), t_k(r_{i+1}))`; on `(0, r_0]` only
/// the terms with `μ̂_k < 0` are bounded, by their value at `r_0`. `None` outside the class
/// of `rigorous_c1.rs` or when no multiplier of the family has a proven negative supremum
/// (C1 is then not proven either).
pub fn differential_gain(
    metric: &Metric,
    system: &dyn ControlAffineSystem,
    set: &Bounds,
    b_metric: f64,
) -> Result<Option<DifferentialGain>> {
    let (n, m) = (system.state_dim(), system.input_dim());
    let mut b = DMatrix::zeros(n, m);
    system.b(&DVector::zeros(n), &mut b);
    let bbt = (&b * b.transpose()).norm();
    let (alpha_lower, alpha_upper) = (metric.alpha_lower(), metric.alpha_upper());
    let mut cells = 0;
    let mut sup = |rho: f64| -> Result<Option<f64>> {
        let target = Target::Multiplier(rho);
        let Some(r) = sup_contraction(metric, system, set, target, &FAMILY)? else {
            return Ok(None);
        };
        cells += r.cells;
        let mut upper = r.upper;
        if r.found < 0.0
            && upper >= 0.0
            && let Some(proof) = sup_contraction(metric, system, set, target, &PROOF)?
        {
            cells += proof.cells;
            upper = upper.min(proof.upper);
        }
        Ok(Some(upper))
    };
    let Some(mu0) = sup(0.0)? else {
        return Ok(None);
    };
    let mut terms = vec![(0.0, mu0)];
    if mu0 > 0.0 && bbt > 0.0 {
        let scale = mu0 / bbt;
        for j in -6..=10 {
            let rho = scale * 2f64.powi(j);
            let Some(mu) = sup(rho)? else {
                return Ok(None);
            };
            terms.push((rho, mu));
        }
    }
    let Some(multiplier) = terms
        .iter()
        .filter(|t| t.1 < 0.0)
        .map(|t| t.0)
        .reduce(f64::min)
    else {
        return Ok(None);
    };
    // μ̂ in the metric's units: ‖η‖² ≤ ᾱ and ≥ α̲ for ηᵀWη = 1.
    let terms: Vec<(f64, f64)> = terms
        .into_iter()
        .map(|(rho, mu)| (rho, mu * if mu >= 0.0 { alpha_upper } else { alpha_lower }))
        .collect();
    let term = |r: f64, (rho, mu): (f64, f64)| (mu + rho * r * r) / (2.0 * r);
    let r0 = b_metric * 1e-6;
    let mut kappa = terms
        .iter()
        .filter(|t| t.1 < 0.0)
        .map(|&t| term(r0, t))
        .fold(f64::INFINITY, f64::min);
    let ratio = 1e6f64.powf(1.0 / SCAN as f64);
    let mut r = r0;
    for i in 0..SCAN {
        let next = if i + 1 == SCAN { b_metric } else { r * ratio };
        let bound = terms
            .iter()
            .map(|&t| term(r, t).max(term(next, t)))
            .fold(f64::INFINITY, f64::min);
        kappa = kappa.max(bound);
        r = next;
    }
    Ok(Some(DifferentialGain {
        kappa: kappa.max(0.0) * (1.0 + super::ROUNDING_MARGIN),
        multiplier,
        cells,
    }))
}

/// The Killing search: within 1 % of the supremum, at most 10⁶ cells.
const KILLING: SearchSettings = SearchSettings {
    rel_tol: 0.01,
    abs_tol: 1e-12,
    max_cells: 1_000_000,
};

/// `c_Y ≥ sup_x ‖Ỹ(x)M(x)^{1/2}‖` with `Ỹ = [Y_1; …; Y_m]` stacked, `Y_j = B†D_j(I − ½P)`,
/// `D_j = ∂_{b_j}W` (so `‖Σ_j c_jY_jMγ_s‖ ≤ ‖c‖ c_Y √E`), by branch and bound over the
/// metric's coordinates in `set`, with the cells spent. `‖ỸM^{1/2}‖² = λ_max(G)`,
/// `G = ỸMỸᵀ`; on a cell of centre `c`,
///
/// * `‖D_j(x) − D_j(c)‖ ≤ Σ_k Σ_l |B_{i_l j}| (Σ_q H_klq h_q) ‖W_k‖` (the basis' second
///   derivative bounds), so `‖Ỹ(x) − Ỹ(c)‖ ≤ δ_Y = ‖B†‖ (Σ_j ‖D_j(x) − D_j(c)‖²)^{1/2}`;
/// * `‖M(x) − M(c)‖ ≤ δ_M = Δ_W / (w̲ λ_min(W(c)))` (as in `metric_bounds.rs`);
/// * `‖G(x) − G(c)‖ ≤ (‖Ỹ(c)‖ + δ_Y)² δ_M + (2‖Ỹ(c)‖δ_Y + δ_Y²)‖M(c)‖`.
///
/// `Some(0)` when `W` does not vary along any input column; `None` when `B` is not of full
/// column rank or a coordinate of the metric has no finite range in the set.
pub fn killing_gain(
    metric: &Metric,
    system: &dyn ControlAffineSystem,
    set: &Bounds,
) -> Result<Option<(f64, usize)>> {
    let (n, m) = (system.state_dim(), system.input_dim());
    let mut b = DMatrix::zeros(n, m);
    system.b(&DVector::zeros(n), &mut b);
    let Ok(b_pinv) = b.clone().pseudo_inverse(1e-12) else {
        return Ok(None);
    };
    let sigma_min = b.singular_values().min();
    if !(sigma_min > 0.0) {
        return Ok(None);
    }
    let b_pinv_norm = 1.0 / sigma_min;
    let coords = metric.coordinates().to_vec();
    if !coords.iter().any(|&i| b.row(i).amax() > 0.0) {
        return Ok(Some((0.0, 0)));
    }
    let basis = metric.basis();
    let exponents = basis.exponents();
    let p = coords.len();
    let Some(domain) = killing_domain(metric, set)? else {
        return Ok(None);
    };
    let norms: Vec<f64> = metric
        .coefficients()
        .iter()
        .map(|w| w.clone().symmetric_eigen().eigenvalues.amax())
        .collect();
    let w_lower = metric.w_bounds().0;
    // I − ½P, P = BB†.
    let keep = DMatrix::identity(n, n) - (&b * &b_pinv) * 0.5;
    let mut ws = metric.workspace();
    let mut w = DMatrix::zeros(n, n);
    let mut dw = vec![DMatrix::zeros(n, n); p];
    let mut x = DVector::zeros(n);
    let (mut dev, mut hess) = (vec![0.0; basis.len()], vec![0.0; basis.len() * p * p]);
    let mut y = DMatrix::zeros(m * m, n);
    let r = crate::numerics::branch_and_bound::maximize(&domain, &KILLING, |centre, half| {
        for (j, &i) in coords.iter().enumerate() {
            x[i] = centre[j];
        }
        metric.eval(x.as_slice(), &mut ws, &mut w, Some(&mut dw));
        let mut d_spread_sq = 0.0;
        for j in 0..m {
            let mut d = DMatrix::zeros(n, n);
            for (l, &i) in coords.iter().enumerate() {
                if b[(i, j)] != 0.0 {
                    d += &dw[l] * b[(i, j)];
                }
            }
            y.view_mut((j * m, 0), (m, n))
                .copy_from(&(&b_pinv * d * &keep));
            basis.hessian_bounds(centre, half, &exponents, &mut hess);
            let spread = column_spread(&norms, &coords, &b, j, &hess, half);
            d_spread_sq += spread * spread;
        }
        let delta_y = b_pinv_norm * d_spread_sq.sqrt();
        let eig = w.clone().symmetric_eigen().eigenvalues;
        let (w_min, w_max) = (eig.min(), eig.max());
        let Some(mc) = w.clone().try_inverse() else {
            return (f64::INFINITY, f64::INFINITY);
        };
        basis.deviation_bounds(centre, half, &exponents, &mut dev);
        let delta_w: f64 = dev.iter().zip(&norms).map(|(d, wk)| d * wk).sum();
        let delta_m = delta_w / (w_lower * w_min);
        let g = &y * &mc * y.transpose();
        let value = g.symmetric_eigen().eigenvalues.max().max(0.0);
        let yc = y.norm();
        let spread =
            (yc + delta_y).powi(2) * delta_m + (2.0 * yc * delta_y + delta_y * delta_y) / w_min;
        let margin = super::ROUNDING_MARGIN * (value + spread + yc * yc / w_max);
        (value.sqrt(), (value + spread + margin).sqrt())
    })?;
    Ok(Some((r.upper, r.cells)))
}

/// The search box of [`killing_gain`]: the metric's coordinates in `set`, clipped to the
/// metric's box in every non-periodic one; `None` when a coordinate has no finite range.
fn killing_domain(metric: &Metric, set: &Bounds) -> Result<Option<Bounds>> {
    let coords = metric.coordinates();
    let domain_w = metric.domain();
    let p = coords.len();
    let (mut lower, mut upper) = (vec![0.0; p], vec![0.0; p]);
    for (j, &i) in coords.iter().enumerate() {
        let (mut lo, mut hi) = (set.lower[i], set.upper[i]);
        if !metric.basis().is_periodic(j) {
            lo = lo.max(domain_w.lower[i]);
            hi = hi.min(domain_w.upper[i]);
        }
        if !(lo <= hi && lo.is_finite() && hi.is_finite()) {
            return Ok(None);
        }
        (lower[j], upper[j]) = (lo, hi);
    }
    Ok(Some(Bounds::from_slices(&lower, &upper)?))
}

/// `Σ_k Σ_l |B_{i_l j}| (Σ_q H_klq h_q) ‖W_k‖ ≥ ‖D_j(x) − D_j(c)‖` on the cell of
/// half-widths `half`, from the basis' second-derivative bounds `hess` (`H_klq` at
/// `(k·p + l)·p + q`).
fn column_spread(
    norms: &[f64],
    coords: &[usize],
    b: &DMatrix<f64>,
    j: usize,
    hess: &[f64],
    half: &[f64],
) -> f64 {
    let p = coords.len();
    norms
        .iter()
        .enumerate()
        .map(|(k, wk)| {
            let along: f64 = coords
                .iter()
                .enumerate()
                .filter(|&(_, &i)| b[(i, j)] != 0.0)
                .map(|(l, &i)| {
                    let h: f64 = (0..p).map(|q| hess[(k * p + l) * p + q] * half[q]).sum();
                    b[(i, j)].abs() * h
                })
                .sum();
            if along == 0.0 { 0.0 } else { along * wk }
        })
        .sum()
}

/// The rigorous feedback constants of `metric` for `system` on `set`; `None` when the system
/// is outside the class (constant `B`, a drift that encloses its Jacobian and does not move
/// the metric's coordinates) or the strong condition cannot be proven.
pub fn rigorous_feedback_gain(
    metric: &Metric,
    system: &dyn ControlAffineSystem,
    set: &Bounds,
) -> Result<Option<FeedbackGain>> {
    let (n, m) = (system.state_dim(), system.input_dim());
    let zero = DVector::zeros(n);
    let mut b = DMatrix::zeros(n, m);
    system.b(&zero, &mut b);
    let Ok(bound) = super::sup_m_quadratic(metric, &b) else {
        return Ok(None);
    };
    let b_metric = bound.value.max(0.0).sqrt();
    let Some(differential) = differential_gain(metric, system, set, b_metric)? else {
        return Ok(None);
    };
    let Some((killing, killing_cells)) = killing_gain(metric, system, set)? else {
        return Ok(None);
    };
    Ok(Some(FeedbackGain {
        multiplier: differential.multiplier,
        b_metric,
        differential: differential.kappa,
        killing,
        alpha_lower: metric.alpha_lower(),
        cells: differential.cells + killing_cells,
    }))
}
