//! Bounds on the CCM feedback `k = u − u_d` (theory.md §4.8), used for `Δ_ẋ` in the tube
//! (theory.md §6).
//!
//! * [`feedback_gain_bound`] (RobustMP `compute_CCM_PVTOL.m`): with `W = LᵀL`,
//!   `F = −∂_{f̄}W + ĀW + WĀᵀ + 2λW` and `Ā = ∂f̄/∂x`,
//!   `‖k‖ ≤ d̄ · max_x ½λ_max(L⁻ᵀFL⁻¹) / √λ⁺_min(L⁻ᵀBBᵀL⁻¹)` for Riemannian distance `≤ d̄`.
//!   It follows from `a ≈ ηᵀFη`, `b = 2Bᵀη` (`η = Mδ`, `ξ = Lη`, `‖ξ‖ = d`) *if*
//!   `‖Bᵀη‖ ≥ √λ⁺_min ‖ξ‖`, which holds only for `ξ` in the range of `L⁻ᵀB`: it is a
//!   first-order estimate, not a certificate (C1's strict negativity on the kernel is what
//!   keeps the true ratio finite). Hence the sampled alternative:
//! * [`sampled_feedback_bound`] (theory.md §4.8, "Alternative"): the largest `‖k‖/d` over
//!   random pairs `(x_d, x)` with `‖x − x_d‖∞ ≤ radius`, times a safety factor chosen by the
//!   caller.

use nalgebra::{DMatrix, DVector};
use rand::rngs::StdRng;
use rand::{RngExt, SeedableRng};

use super::dense::add_scaled;
use super::geodesic::{GeodesicSettings, GeodesicSolver};
use super::law::CcmLaw;
use super::metric::Metric;
use super::sampling::Grid;
use crate::error::Result;
use crate::learned::LearnedModel;

/// `Ā = ∂f̄/∂x = ∂f/∂x + B ∂ν/∂x + Σ_j ν_j ∂b_j/∂x` (allocates).
pub fn learned_jacobian(model: &LearnedModel, x: &DVector<f64>) -> DMatrix<f64> {
    let sys = model.system();
    let (n, m) = (sys.state_dim(), sys.input_dim());
    let mut a = DMatrix::zeros(n, n);
    sys.df_dx(x, &mut a);
    if let Some(mean) = model.mean() {
        let mut b = DMatrix::zeros(n, m);
        sys.b(x, &mut b);
        let mut dnu = DMatrix::zeros(m, n);
        mean.mean_jacobian(x, &mut dnu);
        a += &b * dnu;
        let mut nu = DVector::zeros(m);
        mean.mean(x, &mut nu);
        let mut db = DMatrix::zeros(n, m);
        for i in 0..n {
            sys.db_dx(x, i, &mut db);
            let col = &db * &nu;
            for r in 0..n {
                a[(r, i)] += col[r];
            }
        }
    }
    a
}

/// The feedback bound of theory.md §4.8 per unit Riemannian distance, maximised over the grid
/// states: multiply by `d̄` for `max ‖k‖`.
pub fn feedback_gain_bound(metric: &Metric, model: &LearnedModel, grid: &Grid) -> Result<f64> {
    let sys = model.system();
    let (n, m) = (sys.state_dim(), sys.input_dim());
    let mut ws = metric.workspace();
    let mut w = DMatrix::zeros(n, n);
    let mut dw = vec![DMatrix::zeros(n, n); metric.coordinates().len()];
    let (mut fbar, mut b, mut nu) = (DVector::zeros(n), DMatrix::zeros(n, m), DVector::zeros(m));
    let mut x = DVector::zeros(n);
    let mut worst: f64 = 0.0;
    let zero = DVector::zeros(m);
    for s in 0..grid.len() {
        grid.state(s, &mut x);
        metric.eval(x.as_slice(), &mut ws, &mut w, Some(&mut dw));
        model.dynamics(&x, &zero, &mut b, &mut nu, &mut fbar);
        let a = learned_jacobian(model, &x);
        let mut f = DMatrix::zeros(n, n);
        for (j, &i) in metric.coordinates().iter().enumerate() {
            add_scaled(&mut f, -fbar[i], &dw[j]);
        }
        let aw = &a * &w;
        f += &aw + aw.transpose() + 2.0 * metric.lambda() * &w;
        let Some(chol) = w.clone().cholesky() else {
            continue;
        };
        // W = L_c L_cᵀ, so L = L_cᵀ and L⁻ᵀ(·)L⁻¹ = L_c⁻¹(·)L_c⁻ᵀ.
        let lc_inv = chol
            .l()
            .try_inverse()
            .unwrap_or_else(|| DMatrix::identity(n, n));
        let hf = &lc_inv * f * lc_inv.transpose();
        let hb = &lc_inv * &b * b.transpose() * lc_inv.transpose();
        let top = 0.5 * hf.symmetric_eigenvalues().max();
        let eig = hb.symmetric_eigenvalues();
        let scale = eig.max().max(1e-300);
        let min_pos = eig
            .iter()
            .copied()
            .filter(|&e| e > 1e-10 * scale)
            .fold(f64::INFINITY, f64::min);
        if top > 0.0 && min_pos.is_finite() {
            worst = worst.max(top / min_pos.sqrt());
        }
    }
    Ok(worst)
}

/// The largest `‖k‖/√E` of the min-norm law over `pairs` random pairs: `x_d` uniform on the
/// grid's box (its unbounded coordinates at the grid's value), `x = x_d + e` with
/// `e` uniform in `±radius` per coordinate; `u_d = 0`. Allocates; for certification.
pub fn sampled_feedback_bound(
    metric: &Metric,
    model: &LearnedModel,
    domain: &crate::numerics::Bounds,
    radius: f64,
    pairs: usize,
    seed: u64,
) -> f64 {
    let sys = model.system().clone();
    let (n, m) = (sys.state_dim(), sys.input_dim());
    let mut law = CcmLaw::new(model.clone(), metric.lambda());
    let mut geo = GeodesicSolver::new(metric, sys.angle_coordinates(), GeodesicSettings::default());
    let mut rng = StdRng::seed_from_u64(seed);
    let (u_d, mut k) = (DVector::zeros(m), DVector::zeros(m));
    let mut worst: f64 = 0.0;
    for _ in 0..pairs {
        let x_d = DVector::from_fn(n, |i, _| {
            let (lo, hi) = (domain.lower[i], domain.upper[i]);
            if lo.is_finite() && hi.is_finite() && hi > lo {
                rng.random_range(lo..hi)
            } else {
                0.0f64.clamp(lo, hi)
            }
        });
        let x = &x_d + DVector::from_fn(n, |_, _| rng.random_range(-radius..radius));
        geo.reset();
        geo.solve(metric, x_d.as_slice(), x.as_slice());
        let e = geo.energy();
        if !(e > 0.0 && e.is_finite()) {
            continue;
        }
        law.min_norm(&geo, &x, &x_d, &u_d, &mut k);
        worst = worst.max(k.norm() / e.sqrt());
    }
    worst
}
