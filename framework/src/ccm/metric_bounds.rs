//! Rigorous bounds of the metric's quantities over its box by branch and bound
//! ([`crate::numerics::branch_and_bound`]), from the closed-form deviation bounds of the basis
//! functions (`basis_bounds.rs`).
//!
//! The search runs over the coordinates `W` depends on ([`Metric::coordinates`]): the box for
//! a clamped coordinate (outside it `W` is constant in that coordinate, so the box's extremum
//! is the extremum over every state) and one full period for a periodic one (the car's
//! heading, whatever its box). A coordinate without a finite range is refused. Cells lie
//! inside the box, so no clamping happens in them. On a cell of centre `c` with deviations
//! `|φ_k(x) − φ_k(c)| ≤ d_k`,
//!
//! `‖W(x) − W(c)‖ ≤ Σ_k d_k ‖W_k‖ =: Δ_W`,
//!
//! and Weyl's inequality gives the first-order per-cell bounds
//!
//! * `λ_max(W(x)) ≤ λ_max(W(c)) + Δ_W` ([`w_upper_bound`]),
//! * `λ_min(W(x)) ≥ λ_min(W(c)) − Δ_W` ([`w_lower_bound`], maximising `−λ_min`),
//! * `W_ii(x) ≤ W_ii(c) + Σ_k d_k |W_k,ii|` ([`sup_diagonal`]),
//! * `λ_max(P W(x) Pᵀ) ≤ λ_max(P W(c) Pᵀ) + Σ_k d_k ‖P W_k Pᵀ‖` ([`sup_block_lambda_max`]),
//! * for `M = W⁻¹`: `M(x) − M(c) = M(x)(W(c) − W(x))M(c)`, so
//!   `‖M(x) − M(c)‖ ≤ Δ_W / (w̲ λ_min(W(c)))` with `w̲` the rigorous lower bound, and
//!   `λ_max(bᵀM(x)b) ≤ λ_max(bᵀM(c)b) + ‖b‖² Δ_W / (w̲ λ_min(W(c)))` ([`sup_m_quadratic`]);
//!   sharper, `‖M(c)b‖ ≤ √(g(c)/λ_min(W(c)))` and `‖M(x)b‖ ≤ √(g(x)/w̲)` for
//!   `g = λ_max(bᵀMb)`, so `g(x) ≤ g(c) + γ√g(x)`, `γ = Δ_W √(g(c)/(λ_min(W(c)) w̲))`, solved
//!   for `g(x)` (without it, `‖b‖²` — 8500 for the quadrotor's `B`, against `sup g ≈ 93` — makes
//!   the bound useless).
//!
//! A first-order bound leaves a gap `O(h)` on a cell of half-width `h`, and where the extremum
//! is nearly attained along a whole curve — the SDP presses `λ_min(W)` onto its floor along
//! curves of the shipped metrics — the search then exhausts its 200 000 cells (for the
//! shipped metrics, ending 2 % and 30 % below the true `inf λ_min`). So each bound is
//! the smaller of the first-order one and a second-order one: with the Taylor remainders
//! `|φ_k(x) − φ_k(c) − ∇φ_k(c)·δ| ≤ ρ_k`, `δ = z − c`,
//!
//! `W(x) = A(δ) + R`,   `A(δ) = W(c) + Σ_j δ_j ∂W/∂z_j(c)`,   `‖R‖ ≤ Σ_k ρ_k ‖W_k‖`,
//!
//! and every quantity above is a convex function of `W` (`λ_max`, `−λ_min`, an entry,
//! `λ_max(P·Pᵀ)`, and `λ_max(bᵀ·⁻¹b)` on positive definite matrices, `A ↦ A⁻¹` being operator
//! convex), so over the cell its value at `A(δ)` is largest at one of the `2^p` vertices
//! `δ = ±h`; the remainder adds `Σ_k ρ_k weight_k` (for `M`: `g ≤ V + γ₂√g` with `V` the
//! vertex maximum, `γ₂ = ‖R‖ √(V/((w̲ − ‖R‖) w̲))`, when `‖R‖ < w̲/2`). The gap is then
//! `O(h²)`: a few thousand cells for the shipped metrics.
//!
//! The search refines until the bound is within [`SEARCH`]'s `rel_tol` (0.5 %) of the best
//! value found at a cell centre; [`RigorousBound::converged`] is false when the cell budget ran
//! out first (the value is still a rigorous bound, only looser). A constant metric is exact
//! with one evaluation.
//!
//! Rounding: everything is `f64`. Each cell bound adds
//! `10⁻⁹ · Σ_k (|φ_k(c)| + Σ_j |∂_jφ_k(c)| h_j + d_k) ‖W_k‖` ([`ROUNDING_MARGIN`]), a bound
//! on the magnitude of every term summed into `W(c)`, the vertices and the bound, far above the
//! `O(n K ε)` error of the sums and of a symmetric eigenvalue (`ε ≈ 1.1·10⁻¹⁶`); for `M` the
//! relative margin is `max(10⁻⁹, 10⁻¹³ κ)` with `κ` a bound of the condition number of the
//! matrices factored (Cholesky solves lose `O(κ ε)`).
//! The result is rigorous up to that modelling of floating point, not an interval-arithmetic
//! proof.

use nalgebra::DMatrix;

use super::dense::add_scaled;
use super::metric::Metric;
use crate::error::{Error, Result};
use crate::numerics::Bounds;
use crate::numerics::branch_and_bound::{SearchSettings, maximize};

/// Settings of every search here: 0.5 % relative tolerance, 10⁻¹² absolute, 200 000 cells.
pub const SEARCH: SearchSettings = SearchSettings {
    rel_tol: 0.005,
    abs_tol: 1e-12,
    max_cells: 200_000,
};

/// Relative rounding margin of a cell bound (see the module documentation).
pub const ROUNDING_MARGIN: f64 = 1e-9;

/// A rigorous bound of a supremum (or infimum) over the metric's box.
#[derive(Debug, Clone, PartialEq)]
pub struct RigorousBound {
    /// The bound: `≥ sup` for a supremum, `≤ inf` for an infimum.
    pub value: f64,
    /// The extreme value attained at a cell centre (`≤ sup`, resp. `≥ inf`): the true
    /// extremum lies between `attained` and `value`.
    pub attained: f64,
    /// A state where `attained` is attained (coordinates `W` ignores are 0).
    pub at: Vec<f64>,
    /// Cells evaluated (1 for a constant metric).
    pub cells: usize,
    /// Whether the relative tolerance was met within the cell budget.
    pub converged: bool,
}

/// `sup_x λ_max(W(x))`: a rigorous `w̄`.
pub fn w_upper_bound(metric: &Metric) -> Result<RigorousBound> {
    w_upper_bound_with(metric, &SEARCH)
}

/// [`w_upper_bound`] with other search settings.
pub fn w_upper_bound_with(metric: &Metric, settings: &SearchSettings) -> Result<RigorousBound> {
    let norms = coefficient_norms(metric);
    search(metric, settings, false, |c| {
        c.convex_bound(&norms, |w| w.clone().symmetric_eigenvalues().max())
    })
}

/// `inf_x λ_min(W(x))`: a rigorous `w̲` (may be `≤ 0` for a metric that is not positive
/// definite on its box).
pub fn w_lower_bound(metric: &Metric) -> Result<RigorousBound> {
    w_lower_bound_with(metric, &SEARCH)
}

/// [`w_lower_bound`] with other search settings.
pub fn w_lower_bound_with(metric: &Metric, settings: &SearchSettings) -> Result<RigorousBound> {
    let norms = coefficient_norms(metric);
    search(metric, settings, true, |c| {
        c.convex_bound(&norms, |w| -w.clone().symmetric_eigenvalues().min())
    })
}

/// `sup_x W_ii(x)`.
pub fn sup_diagonal(metric: &Metric, i: usize) -> Result<RigorousBound> {
    check_index(metric, i)?;
    let weights: Vec<f64> = metric
        .coefficients
        .iter()
        .map(|w| w[(i, i)].abs())
        .collect();
    search(metric, &SEARCH, false, |c| {
        c.convex_bound(&weights, |w| w[(i, i)])
    })
}

/// `sup_x λ_max(P W(x) Pᵀ)` for the selection `P` of the coordinates `coords`.
pub fn sup_block_lambda_max(metric: &Metric, coords: [usize; 2]) -> Result<RigorousBound> {
    let [a, b] = coords;
    check_index(metric, a)?;
    check_index(metric, b)?;
    if a == b {
        return sup_diagonal(metric, a);
    }
    // The eigenvalues of the symmetric 2 × 2 block [p r; r q] are mid ± rad.
    let block = move |w: &DMatrix<f64>| {
        let (p, q, r) = (w[(a, a)], w[(b, b)], w[(a, b)]);
        (0.5 * (p + q), (0.25 * (p - q).powi(2) + r * r).sqrt())
    };
    let weights: Vec<f64> = metric
        .coefficients
        .iter()
        .map(|w| {
            let (mid, rad) = block(w);
            (mid + rad).abs().max((mid - rad).abs())
        })
        .collect();
    search(metric, &SEARCH, false, |c| {
        c.convex_bound(&weights, |w| {
            let (mid, rad) = block(w);
            mid + rad
        })
    })
}

/// `sup_x λ_max(bᵀ M(x) b) = sup_x ‖M(x)^{1/2} b‖²` with `M = W⁻¹` and `b` of `n` rows.
/// Needs a positive rigorous `w̲` (found first by [`w_lower_bound`]); fails otherwise.
pub fn sup_m_quadratic(metric: &Metric, b: &DMatrix<f64>) -> Result<RigorousBound> {
    let n = metric.state_dim();
    if b.nrows() != n || b.ncols() == 0 {
        return Err(Error::Dimension {
            what: "the matrix b of sup λ_max(bᵀMb) (rows = states, at least one column)".into(),
            expected: n,
            got: b.nrows(),
        });
    }
    let lower = w_lower_bound(metric)?;
    let w_low = lower.value;
    if !(w_low > 0.0) {
        return Err(Error::setting(
            "metric",
            format!(
                "sup λ_max(bᵀMb) needs W positive definite on the box: the rigorous lower \
                 bound of λ_min(W) is {w_low:.6e} ≤ 0 (λ_min = {:.6e} at {:?})",
                lower.attained, lower.at
            ),
        ));
    }
    let b_norm2 = b.clone().singular_values().max().powi(2);
    let norms = coefficient_norms(metric);
    let mut failure = None;
    // λ_max(bᵀA⁻¹b) = σ_max(L⁻¹b)² with A = LLᵀ; None if A is not positive definite.
    let quadratic = |a: &DMatrix<f64>| -> Option<f64> {
        let lb = a.clone().cholesky()?.l().solve_lower_triangular(b)?;
        Some(lb.singular_values().max().powi(2))
    };
    let result = search(metric, &SEARCH, false, |c| {
        let eig = c.w.clone().symmetric_eigenvalues();
        let (bottom, top) = (eig.min(), eig.max());
        let Some(v) = quadratic(c.w) else {
            // NaN stops the search at once; the error below names the state.
            failure.get_or_insert(c.x.clone());
            return (f64::NAN, f64::NAN);
        };
        let delta_w = c.first_order(&norms);
        // First order: ‖M(x) − M(c)‖ ≤ Δ_W / (w̲ λ_min(W(c))), so
        // g(x) ≤ g(c) + ‖b‖² Δ_W / (w̲ λ_min(W(c))); and, sharper, with
        // bᵀ(M(x) − M(c))b = −(M(c)b)ᵀ(W(x) − W(c))(M(x)b), ‖M(c)b‖ ≤ √(g(c)/λ_min(W(c))) and
        // ‖M(x)b‖ ≤ √(g(x)/w̲): g(x) ≤ g(c) + γ √g(x), γ = Δ_W √(g(c)/(λ_min(W(c)) w̲)).
        let bottom_safe = (bottom - ROUNDING_MARGIN * top).max(w_low);
        let plain = v + b_norm2 * delta_w / (w_low * bottom_safe);
        let mut upper = plain.min(fixed_point(v, delta_w * (v / (bottom_safe * w_low)).sqrt()));
        let mut smallest = bottom_safe;
        // Second order: W(x) = A(δ) + R with λ_min(A(δ)) ≥ w̲ − ‖R‖ =: a̲ > 0; g_A(δ) =
        // λ_max(bᵀA(δ)⁻¹b) is convex in δ (A ↦ A⁻¹ is operator convex), so g_A ≤ V, its
        // largest vertex value, on the cell, and as above g(x) ≤ V + γ₂ √g(x),
        // γ₂ = ‖R‖ √(V/(a̲ w̲)).
        let r_norm = c.remainder(&norms);
        if r_norm < 0.5 * w_low
            && let Some(vertex_max) = c.vertex_max(|a| quadratic(a).unwrap_or(f64::INFINITY))
            && vertex_max.is_finite()
        {
            let a_low = w_low - r_norm;
            let gamma = r_norm * (vertex_max / (a_low * w_low)).sqrt();
            upper = upper.min(fixed_point(vertex_max, gamma));
            smallest = smallest.min(a_low);
        }
        // Cholesky solves lose O(κ ε) relatively, κ ≤ (λ_max + Δ_W) / smallest eigenvalue;
        // an error e of the summed W moves g by at most about e·g/λ_min (as above).
        let relative = ROUNDING_MARGIN.max(1e-13 * (top + delta_w) / smallest);
        let summed = c.rounding() * upper.abs() / smallest;
        (v, upper + relative * upper.abs() + summed)
    });
    match failure {
        Some(x) => Err(Error::setting(
            "metric",
            format!("W is not positive definite at {x:?} (Cholesky failed)"),
        )),
        None => result,
    }
}

/// The largest `g` with `g ≤ v + γ √g`: `((γ + √(γ² + 4v))/2)²`.
fn fixed_point(v: f64, gamma: f64) -> f64 {
    let root = 0.5 * (gamma + (gamma * gamma + 4.0 * v.max(0.0)).sqrt());
    root * root
}

/// `(α̲, ᾱ, converged) = (1/w̄, 1/w̲, both searches converged)` from the rigorous bounds of
/// `W`: bounds of `M = W⁻¹` that certification can use in place of the metric's stored
/// (grid-measured) ones. Fails when the rigorous `w̲` is not positive.
pub fn rigorous_alpha(metric: &Metric) -> Result<(f64, f64, bool)> {
    let upper = w_upper_bound(metric)?;
    let lower = w_lower_bound(metric)?;
    if !(lower.value > 0.0) {
        return Err(Error::setting(
            "metric",
            format!(
                "no rigorous α̅: the rigorous lower bound of λ_min(W) is {:.6e} ≤ 0",
                lower.value
            ),
        ));
    }
    Ok((
        1.0 / upper.value,
        1.0 / lower.value,
        upper.converged && lower.converged,
    ))
}

fn check_index(metric: &Metric, i: usize) -> Result<()> {
    if i >= metric.state_dim() {
        return Err(Error::Dimension {
            what: format!("state coordinate {i}"),
            expected: metric.state_dim(),
            got: i + 1,
        });
    }
    Ok(())
}

/// Coordinates above which the second-order bound (`2^p` vertices) is skipped.
const MAX_VERTEX_DIM: usize = 6;

/// What a cell bound sees: the centre, `W(c)`, `D_j = ∂W/∂z_j(c)`, and per basis function
/// `φ_k(c)`, `∇φ_k(c)`, the deviation bound `d_k` and the Taylor remainder bound `ρ_k`.
struct CellView<'a> {
    x: &'a Vec<f64>,
    half: &'a [f64],
    w: &'a DMatrix<f64>,
    grads: &'a [DMatrix<f64>],
    phi: &'a [f64],
    dphi: &'a [f64],
    dev: &'a [f64],
    rem: &'a [f64],
    norms: &'a [f64],
}

impl CellView<'_> {
    /// `Σ_k d_k weight_k`: with `N(Σ a_k W_k) ≤ Σ |a_k| weight_k`, a bound of
    /// `N(W(x) − W(c))` on the cell.
    fn first_order(&self, weights: &[f64]) -> f64 {
        self.dev.iter().zip(weights).map(|(d, w)| d * w).sum()
    }

    /// `(f(W(c)), U)` with `U ≥ sup_cell f(W(x))` for `f` convex on symmetric matrices and
    /// 1-Lipschitz in a seminorm `N` with `N(W_k) ≤ weights[k]`: `λ_max`, `−λ_min` (Weyl,
    /// `N = ‖·‖`), `λ_max(P·Pᵀ)` (`N = ‖P·Pᵀ‖`), an entry.
    ///
    /// `U` is the smaller of the first-order bound `f(W(c)) + Σ_k d_k weight_k` and the
    /// second-order one: `W(x) = A(δ) + R` with `A(δ) = W(c) + Σ_j δ_j D_j` affine in
    /// `δ = z − c` and `N(R) ≤ Σ_k ρ_k weight_k`; `f ∘ A` is convex, so its maximum over the
    /// cell is at one of the `2^p` vertices `δ = ±h`. Both carry the rounding margin.
    fn convex_bound(&self, weights: &[f64], f: impl Fn(&DMatrix<f64>) -> f64) -> (f64, f64) {
        let value = f(self.w);
        let mut upper = value + self.first_order(weights);
        if let Some(vertex_max) = self.vertex_max(f) {
            upper = upper.min(vertex_max + self.remainder(weights));
        }
        (value, upper + self.rounding())
    }

    /// `Σ_k ρ_k weight_k`: a bound of `N(R)` for the Taylor remainder `R` on the cell.
    fn remainder(&self, weights: &[f64]) -> f64 {
        self.rem.iter().zip(weights).map(|(r, w)| r * w).sum()
    }

    /// `max_s f(W(c) + Σ_j s_j h_j D_j)` over the `2^p` sign vectors `s`, or `None` above
    /// [`MAX_VERTEX_DIM`] coordinates.
    fn vertex_max(&self, mut f: impl FnMut(&DMatrix<f64>) -> f64) -> Option<f64> {
        let p = self.half.len();
        if p > MAX_VERTEX_DIM {
            return None;
        }
        let mut best = f64::NEG_INFINITY;
        let mut a = self.w.clone();
        for s in 0..(1usize << p) {
            a.copy_from(self.w);
            for (j, d) in self.grads.iter().enumerate() {
                let step = if (s >> j) & 1 == 1 {
                    self.half[j]
                } else {
                    -self.half[j]
                };
                add_scaled(&mut a, step, d);
            }
            best = best.max(f(&a));
        }
        Some(best)
    }

    /// `10⁻⁹ Σ_k (|φ_k(c)| + Σ_j |∂_jφ_k(c)| h_j + d_k) ‖W_k‖`: the rounding margin, relative
    /// to the magnitude of every term summed into `W(c)`, the vertices and the bounds.
    fn rounding(&self) -> f64 {
        let p = self.half.len();
        let mut scale = 0.0;
        for (k, norm) in self.norms.iter().enumerate() {
            let mut size = self.phi[k].abs() + self.dev[k];
            for j in 0..p {
                size += self.dphi[k * p + j].abs() * self.half[j];
            }
            scale += size * norm;
        }
        ROUNDING_MARGIN * scale
    }
}

/// `‖W_k‖` for every coefficient.
fn coefficient_norms(metric: &Metric) -> Vec<f64> {
    metric.coefficients.iter().map(symmetric_norm).collect()
}

/// Spectral norm of a symmetric matrix.
fn symmetric_norm(w: &DMatrix<f64>) -> f64 {
    let eig = w.clone().symmetric_eigenvalues();
    eig.max().abs().max(eig.min().abs())
}

/// The search box over [`Metric::coordinates`].
fn search_domain(metric: &Metric) -> Result<Bounds> {
    let domain = metric.domain();
    let (mut lo, mut hi) = (Vec::new(), Vec::new());
    for (j, &i) in metric.coordinates().iter().enumerate() {
        let (a, b) = match metric.basis.period(j) {
            Some(period) => (-0.5 * period, 0.5 * period),
            None => (domain.lower[i], domain.upper[i]),
        };
        if !(a.is_finite() && b.is_finite()) {
            return Err(Error::setting(
                "box",
                format!(
                    "a rigorous bound of the metric needs a finite box in x{i}, which W \
                     depends on; got [{a}, {b}]"
                ),
            ));
        }
        lo.push(a);
        hi.push(b);
    }
    Bounds::from_slices(&lo, &hi)
}

/// The buffers of one cell: the point `x` (the cell's centre in the metric's coordinates,
/// zeros elsewhere), `W(c)`, `D_j`, `φ(c)`, `∂φ(c)`, the deviation and remainder bounds, and
/// the coefficient norms.
struct CellBuffers {
    exponents: Vec<u32>,
    norms: Vec<f64>,
    w: DMatrix<f64>,
    grads: Vec<DMatrix<f64>>,
    x: Vec<f64>,
    phi: Vec<f64>,
    dphi: Vec<f64>,
    powers: Vec<f64>,
    dev: Vec<f64>,
    rem: Vec<f64>,
}

impl CellBuffers {
    fn new(metric: &Metric) -> Self {
        let n = metric.state_dim();
        let basis = &metric.basis;
        let p = metric.coordinates().len();
        let k = basis.len();
        Self {
            exponents: basis.exponents(),
            norms: coefficient_norms(metric),
            w: DMatrix::zeros(n, n),
            grads: vec![DMatrix::zeros(n, n); p],
            x: vec![0.0; n],
            phi: vec![0.0; k],
            dphi: vec![0.0; k * p.max(1)],
            powers: vec![0.0; basis.scratch_len()],
            dev: vec![0.0; k],
            rem: vec![0.0; k],
        }
    }

    /// W(c) = Σ φ_k(c) W_k and D_j = Σ_k ∂_jφ_k(c) W_k at `z` (the metric's coordinates),
    /// without clamping: every cell lies in the box (a periodic coordinate is never clamped).
    fn load(&mut self, metric: &Metric, z: &[f64]) {
        let p = z.len();
        for (j, &i) in metric.coordinates().iter().enumerate() {
            self.x[i] = z[j];
        }
        metric.basis.eval(
            z,
            &self.exponents,
            &mut self.powers,
            &mut self.phi,
            &mut self.dphi,
        );
        self.w.fill(0.0);
        for g in self.grads.iter_mut() {
            g.fill(0.0);
        }
        for (q, wk) in metric.coefficients.iter().enumerate() {
            if self.phi[q] != 0.0 {
                add_scaled(&mut self.w, self.phi[q], wk);
            }
            for (j, g) in self.grads.iter_mut().enumerate() {
                let d = self.dphi[q * p + j];
                if d != 0.0 {
                    add_scaled(g, d, wk);
                }
            }
        }
    }

    /// The cell of half-widths `half` around the loaded centre.
    fn view<'a>(&'a self, half: &'a [f64]) -> CellView<'a> {
        CellView {
            x: &self.x,
            half,
            w: &self.w,
            grads: &self.grads,
            phi: &self.phi,
            dphi: &self.dphi,
            dev: &self.dev,
            rem: &self.rem,
            norms: &self.norms,
        }
    }
}

/// Runs the search of `cell` (returning `(f(c), U)`), or one evaluation for a constant metric;
/// `negate` marks a search of `−f` whose result is an infimum of `f`.
fn search(
    metric: &Metric,
    settings: &SearchSettings,
    negate: bool,
    mut cell: impl FnMut(&CellView<'_>) -> (f64, f64),
) -> Result<RigorousBound> {
    let sign = if negate { -1.0 } else { 1.0 };
    let mut buffers = CellBuffers::new(metric);
    if metric.is_constant() {
        return Ok(constant_metric_bound(metric, &mut buffers, sign, cell));
    }
    let coords = metric.coordinates();
    let domain = search_domain(metric)?;
    let r = maximize(&domain, settings, |centre, half| {
        buffers.load(metric, centre);
        let exponents = &buffers.exponents;
        metric
            .basis
            .deviation_bounds(centre, half, exponents, &mut buffers.dev);
        metric
            .basis
            .remainder_bounds(centre, half, exponents, &mut buffers.rem);
        cell(&buffers.view(half))
    })?;
    let mut at = vec![0.0; metric.state_dim()];
    for (j, &i) in coords.iter().enumerate() {
        at[i] = r.argmax[j];
    }
    Ok(RigorousBound {
        value: sign * r.upper,
        attained: sign * r.lower,
        at,
        cells: r.cells,
        converged: r.converged,
    })
}

/// A constant metric (constant `φ`): one evaluation at the box's midpoint (a finite end, or 0,
/// in an unbounded coordinate), zero deviation, exact.
fn constant_metric_bound(
    metric: &Metric,
    buffers: &mut CellBuffers,
    sign: f64,
    mut cell: impl FnMut(&CellView<'_>) -> (f64, f64),
) -> RigorousBound {
    let z: Vec<f64> = metric
        .coordinates()
        .iter()
        .map(|&i| {
            let (a, b) = (metric.domain.lower[i], metric.domain.upper[i]);
            if a.is_finite() && b.is_finite() {
                0.5 * (a + b)
            } else if a.is_finite() {
                a
            } else if b.is_finite() {
                b
            } else {
                0.0
            }
        })
        .collect();
    buffers.load(metric, &z);
    let half = vec![0.0; z.len()];
    let (v, _) = cell(&buffers.view(&half));
    RigorousBound {
        value: sign * v,
        attained: sign * v,
        at: buffers.x.clone(),
        cells: 1,
        converged: true,
    }
}
