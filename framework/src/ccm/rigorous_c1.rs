//! A proof of the dual CCM condition C1 over a box, by branch and bound, for the systems
//! where it is within reach of first-order cell bounds: constant `B`, a drift that encloses its
//! Jacobian ([`DriftBounds::drift_jacobian_range`]) and does not move the metric's coordinates
//! (`f_i ≡ 0` for every coordinate `W` depends on, so `∂_f W = Σ_i f_i ∂W/∂x_i ≡ 0` — the
//! Dubins car, whose metric depends on `(θ, v)` and `θ̇ = v̇ = 0` without input).
//!
//! Then `F(x) = A(x)W(x) + W(x)A(x)ᵀ + 2λW(x)`, `A = ∂f/∂x`, and C1 asks
//! `sup_x λ_max(B⊥ᵀ F(x) B⊥) < 0`. On a cell of centre `c`, with `‖W(x) − W(c)‖ ≤ Δ_W`
//! (`Σ_k d_k ‖W_k‖` from the basis deviation bounds) and `‖A(x) − A(c)‖ ≤ Δ_A` (Frobenius of
//! the enclosure of `A − A(c)`),
//!
//! `‖F(x) − F(c)‖ ≤ 2[Δ_A(‖W(c)‖ + Δ_W) + ‖A(c)‖Δ_W] + 2λΔ_W`,
//!
//! and Weyl's inequality bounds `λ_max(B⊥ᵀF(x)B⊥)` on the cell (`B⊥` orthonormal). The search
//! runs over the metric's and the drift's coordinates inside the tube set; the result is a
//! proof of C1 at rate λ when its upper bound is negative. Plain `f64` with the relative
//! margin [`super::ROUNDING_MARGIN`] on every cell bound.

use nalgebra::{DMatrix, DVector};

use super::metric::Metric;
use crate::error::Result;
use crate::numerics::Bounds;
use crate::numerics::branch_and_bound::{SearchSettings, maximize};
use crate::system::ControlAffineSystem;

/// What the search proved.
#[derive(Debug, Clone, PartialEq)]
pub struct RigorousC1 {
    /// A rigorous upper bound of `sup λ_max(B⊥ᵀFB⊥)` over the set (C1 holds when `< 0`).
    pub upper: f64,
    /// The largest value met at a cell centre (`≤ sup`).
    pub found: f64,
    /// Cells evaluated.
    pub cells: usize,
    /// Whether the search met its tolerance.
    pub converged: bool,
}

impl RigorousC1 {
    /// Whether C1 is proven on the set.
    pub fn proven(&self) -> bool {
        self.upper < 0.0
    }
}

/// The search's settings: a negative supremum is proven once the bound is within 90 % of the
/// best value found (so at most a tenth of the margin is given away), at most 2·10⁶ cells.
const SETTINGS: SearchSettings = SearchSettings {
    rel_tol: 0.9,
    abs_tol: 1e-12,
    max_cells: 2_000_000,
};

/// Bounds C1 of `metric` for `system` over the compact `set`; `None` when the system is
/// outside the class above (then C1 stays verified on samples only).
pub fn rigorous_c1(
    metric: &Metric,
    system: &dyn ControlAffineSystem,
    set: &Bounds,
) -> Result<Option<RigorousC1>> {
    sup_contraction(metric, system, set, Target::Kernel, &SETTINGS)
}

/// Which symmetric matrix built from `F(x)` a search bounds the largest eigenvalue of.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) enum Target {
    /// `B⊥ᵀ F B⊥`: the condition C1.
    Kernel,
    /// `F − ρ B Bᵀ` with the multiplier `ρ`: the strong form of Manchester & Slotine's
    /// condition, whose negativity gives the differential feedback `δu = −½ρBᵀMδx`
    /// (see `feedback_gain.rs`).
    Multiplier(f64),
}

/// `sup_x λ_max(target(F(x)))` over `set` by branch and bound (see the module docs); `None`
/// outside the class of systems this module handles.
pub(super) fn sup_contraction(
    metric: &Metric,
    system: &dyn ControlAffineSystem,
    set: &Bounds,
    target: Target,
    settings: &SearchSettings,
) -> Result<Option<RigorousC1>> {
    let n = system.state_dim();
    let Some(drift) = system.drift_bounds() else {
        return Ok(None);
    };
    let Some(coords) = search_coordinates(metric, system, set) else {
        return Ok(None);
    };
    let metric_coords = metric.coordinates().to_vec();
    let (mut lo, mut hi) = (DMatrix::zeros(n, n), DMatrix::zeros(n, n));
    let basis = metric.basis();
    let exponents = basis.exponents();
    let norms: Vec<f64> = metric
        .coefficients()
        .iter()
        .map(|w| w.clone().symmetric_eigen().eigenvalues.amax())
        .collect();
    let m = system.input_dim();
    let mut b_perp = DMatrix::zeros(n, n - m);
    system.b_perp(&DVector::zeros(n), &mut b_perp);
    let mut b = DMatrix::zeros(n, m);
    system.b(&DVector::zeros(n), &mut b);
    let bbt = &b * b.transpose();
    let lambda = metric.lambda();
    let (mut w, mut a) = (DMatrix::zeros(n, n), DMatrix::zeros(n, n));
    let mut ws = metric.workspace();
    let mut x = DVector::from_fn(n, |i, _| 0.5 * (set.lower[i] + set.upper[i]));
    let mut dev = vec![0.0; basis.len()];
    let (mut zc, mut zh) = (
        vec![0.0; metric_coords.len()],
        vec![0.0; metric_coords.len()],
    );
    let domain = Bounds::from_slices(
        &coords.iter().map(|&i| set.lower[i]).collect::<Vec<_>>(),
        &coords.iter().map(|&i| set.upper[i]).collect::<Vec<_>>(),
    )?;
    let r = maximize(&domain, settings, |centre, half| {
        let mut cell = set.clone();
        for (j, &i) in coords.iter().enumerate() {
            x[i] = centre[j];
            cell.lower[i] = centre[j] - half[j];
            cell.upper[i] = centre[j] + half[j];
        }
        for (k, &i) in metric_coords.iter().enumerate() {
            let j = coords
                .iter()
                .position(|&c| c == i)
                .expect("a metric coordinate");
            zc[k] = centre[j];
            zh[k] = half[j];
        }
        metric.eval(x.as_slice(), &mut ws, &mut w, None);
        system.df_dx(&x, &mut a);
        let f = &a * &w + &w * a.transpose() + &w * (2.0 * lambda);
        let (value, size) = target.eval(&f, &b_perp, &bbt);
        basis.deviation_bounds(&zc, &zh, &exponents, &mut dev);
        let dw_dev: f64 = dev.iter().zip(&norms).map(|(d, w)| d * w).sum();
        drift.drift_jacobian_range(&cell, &mut lo, &mut hi);
        let da = enclosure_radius(&a, &lo, &hi);
        let (w_norm, a_norm) = (w.norm(), a.norm());
        let spread = 2.0 * (da * (w_norm + dw_dev) + a_norm * dw_dev) + 2.0 * lambda * dw_dev;
        let margin = super::ROUNDING_MARGIN * (size + spread);
        (value, value + spread + margin)
    })?;
    Ok(Some(RigorousC1 {
        upper: r.upper,
        found: r.lower,
        cells: r.cells,
        converged: r.converged,
    }))
}

/// The coordinates the search runs over (the metric's and the drift's, sorted) when the
/// system and set are in the class of the module docs: drift bounds with a Jacobian
/// enclosure, analytic Jacobians declaring `B` constant, a compact set inside the metric's
/// box in every non-periodic coordinate of `W` (the cell bounds assume `W` unclamped), and
/// `f_i ≡ 0` on the set for every coordinate `W` depends on (`∂_f W ≡ 0`). `None` otherwise.
fn search_coordinates(
    metric: &Metric,
    system: &dyn ControlAffineSystem,
    set: &Bounds,
) -> Option<Vec<usize>> {
    let n = system.state_dim();
    let (drift, jac) = (system.drift_bounds()?, system.analytic_jacobians()?);
    if !jac.input_matrix_is_constant() || !set.is_compact() || metric.state_dim() != n {
        return None;
    }
    let metric_coords = metric.coordinates();
    let domain_w = metric.domain();
    for (j, &i) in metric_coords.iter().enumerate() {
        let inside = set.lower[i] >= domain_w.lower[i] && set.upper[i] <= domain_w.upper[i];
        if !(inside || metric.basis().is_periodic(j)) {
            return None;
        }
    }
    let mut range = vec![crate::numerics::Interval::point(0.0); n];
    drift.drift_range(set, &mut range);
    if metric_coords
        .iter()
        .any(|&i| range[i].lo != 0.0 || range[i].hi != 0.0)
    {
        return None;
    }
    let (mut lo, mut hi) = (DMatrix::zeros(n, n), DMatrix::zeros(n, n));
    if !drift.drift_jacobian_range(set, &mut lo, &mut hi) {
        return None;
    }
    let mut coords: Vec<usize> = metric_coords.to_vec();
    for &i in drift.drift_coordinates() {
        if !coords.contains(&i) {
            coords.push(i);
        }
    }
    coords.sort_unstable();
    Some(coords)
}

impl Target {
    /// `(λ_max(target(F)), s)` with `s` bounding how far the target's largest eigenvalue can
    /// move when `F` does (Weyl: by at most `‖F(x) − F(c)‖`, `B⊥` orthonormal, `BBᵀ`
    /// constant); `s` scales the rounding margin.
    fn eval(self, f: &DMatrix<f64>, b_perp: &DMatrix<f64>, bbt: &DMatrix<f64>) -> (f64, f64) {
        match self {
            Target::Kernel => (
                (b_perp.transpose() * f * b_perp)
                    .symmetric_eigen()
                    .eigenvalues
                    .max(),
                f.norm(),
            ),
            Target::Multiplier(rho) => (
                (f - bbt * rho).symmetric_eigen().eigenvalues.max(),
                f.norm() + rho * bbt.norm(),
            ),
        }
    }
}

/// `Δ_A`: the Frobenius norm of the largest deviation of the enclosure `[lo, hi]` from `a`.
fn enclosure_radius(a: &DMatrix<f64>, lo: &DMatrix<f64>, hi: &DMatrix<f64>) -> f64 {
    let n = a.nrows();
    (0..n)
        .flat_map(|i| (0..a.ncols()).map(move |j| (i, j)))
        .map(|(i, j)| {
            let c = a[(i, j)];
            (hi[(i, j)] - c).abs().max((c - lo[(i, j)]).abs()).powi(2)
        })
        .sum::<f64>()
        .sqrt()
}
