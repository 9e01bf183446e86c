//! Riemannian energy and minimising geodesics by Chebyshev pseudospectral optimisation
//! (theory.md §4.6; Leung & Manchester 2017; RobustMP's `Geodesic_Opt`).
//!
//! The curve `γ(t) = Σ_{k=0}^{D} c_k T_k(t)`, `t = 2s − 1`, has `γ_s = 2Σ c_k T_k'(t)` and
//! discrete energy `E(c) = ½ Σ_j w_j γ_s(t_j)ᵀ M(γ(t_j)) γ_s(t_j)` on the `K + 1 = 2D + 1`
//! Clenshaw–Curtis nodes. The end points `γ(−1) = x_d`, `γ(1) = x` are eliminated:
//! `c_0 = (x + x_d)/2 − Σ_{k≥2 even} c_k`, `c_1 = (x − x_d)/2 − Σ_{k≥3 odd} c_k`, leaving an
//! unconstrained problem in `c_2..c_D` with gradient (`μ_j = M(γ_j)γ_{s,j}`,
//! `∂M/∂x_i = −M ∂W/∂x_i M`)
//!
//! ```text
//! ∂E/∂c_{i,k} = Σ_j w_j [2T_k'(t_j)(μ_j)_i − ½ μ_jᵀ ∂_iW(γ_j) μ_j T_k(t_j)],
//! ∂E/∂c_k|free = ∂E/∂c_k − 1[k even] ∂E/∂c_0 − 1[k odd] ∂E/∂c_1,
//! ```
//!
//! minimised by BFGS with Armijo backtracking (`geodesic_bfgs.rs`; initial inverse Hessian
//! `diag(1/k⁴)`), warm-started from the previous control step (coefficients and
//! inverse-Hessian estimate). The straight line `c_2.. = 0` is the initial guess and, for a
//! constant metric, the exact answer `E = (x − x_d)ᵀM(x − x_d)`.
//!
//! Quality check (Leung & Manchester eq. 11): `err = √(Σ_j w_j(γ_sᵀMγ_s − E)²)/E`. A solve
//! that converges with `err` above the tolerance is [`GeodesicStatus::PoorQuality`] (the
//! curve is kept: its energy is still an upper bound of the true one). A solve that does not
//! converge and fails the check, or meets a non-finite energy, falls back to the straight line
//! ([`GeodesicStatus::Fallback`], counted; theory.md §9). Angle coordinates of `x` are shifted
//! so that `|θ − θ_d| ≤ π` first. A solve does not allocate.
//!
//! **Bounded solves.** [`GeodesicSolver::solve_within`] stops after a budget of `b` energy
//! evaluations (`b + 1` at worst), so its cost is at most `(b + 1)·t_E` with `t_E` the cost
//! of one evaluation (`2D + 1` metric evaluations, Cholesky factorisations and `∂W` terms).
//! A solve stopped by the budget is [`GeodesicStatus::Capped`]: the descent is monotone, so
//! the kept curve joins `x_d` to `x` with energy `E_c` between the geodesic energy `E*` and
//! the warm start's, and the next solve continues from it (no fallback to a cold start). What
//! the CCM law still guarantees with such a curve is stated in `law.rs`.

use nalgebra::DMatrix;
use serde::{Deserialize, Serialize};

use super::chebyshev::{chebyshev_values, clenshaw_curtis};
use super::energy_bound::EnergyBound;
use super::metric::{Metric, MetricWorkspace};
use crate::error::{Error, Result};
use crate::numerics::{Bounds, wrap_angle};

/// Settings of the geodesic solver.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct GeodesicSettings {
    /// Chebyshev degree `D ≥ 2` (RobustMP: 3).
    pub degree: usize,
    /// BFGS iteration limit per solve.
    pub max_iterations: usize,
    /// Stop when `‖∇E‖∞ ≤ gradient_tolerance · √E`.
    pub gradient_tolerance: f64,
    /// Accept the curve when the quality measure is below this (theory.md §4.6: `10⁻³`).
    pub quality_tolerance: f64,
    /// Energy evaluations a control step's solve may spend
    /// ([`CcmController::control`](super::CcmController) through
    /// [`GeodesicSolver::solve_within`]; `b + 1` at worst). Offline solves
    /// ([`GeodesicSolver::solve`]) have no budget.
    #[serde(default = "default_step_evaluations")]
    pub step_evaluations: usize,
}

/// The default budget of a control step's geodesic solve: 8 evaluations. A warm-started
/// step needs 2 (the warm start and one BFGS step) in all but a few percent of the steps of
/// the shipped systems; after a reset (solved to convergence, not in the step) or a jump of
/// the reference, the descent continues over the following steps.
pub const DEFAULT_STEP_EVALUATIONS: usize = 8;

fn default_step_evaluations() -> usize {
    DEFAULT_STEP_EVALUATIONS
}

impl Default for GeodesicSettings {
    fn default() -> Self {
        Self {
            degree: 3,
            max_iterations: 100,
            gradient_tolerance: 1e-6,
            quality_tolerance: 1e-3,
            step_evaluations: DEFAULT_STEP_EVALUATIONS,
        }
    }
}

/// Outcome of one solve.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum GeodesicStatus {
    /// Constant metric: the straight line, exact.
    Straight,
    /// Converged and passed the quality check.
    Converged,
    /// Converged, but the speed is not constant enough (degree too low for this pair).
    PoorQuality,
    /// Failed, or the curve's energy could not be bounded or the curve was not shown to stay
    /// in the proven set ([`GeodesicStats::proof_fallbacks`]): the straight line is used
    /// instead.
    Fallback,
    /// The evaluation budget of [`GeodesicSolver::solve_within`] ran out before the gradient
    /// test passed: the best curve found is kept (energy at most the warm start's, at least
    /// the geodesic's) and stays the warm start. [`GeodesicSolver::quality`] tells whether
    /// it already passes the quality check.
    Capped,
}

/// Counters over the solver's lifetime.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(default)]
pub struct GeodesicStats {
    /// Solves.
    pub solves: u64,
    /// Solves that converged and passed the quality check (or were exact).
    pub good: u64,
    /// Solves with [`GeodesicStatus::PoorQuality`].
    pub poor_quality: u64,
    /// Solves with [`GeodesicStatus::Fallback`].
    pub fallbacks: u64,
    /// Solves with [`GeodesicStatus::Capped`] (stopped by the evaluation budget).
    pub capped: u64,
    /// Of those, the ones whose curve failed the quality check (not yet a geodesic by the
    /// solver's own criterion; the others only missed the gradient test).
    pub capped_poor_quality: u64,
    /// BFGS iterations in total.
    pub iterations: u64,
    /// Energy evaluations in total.
    pub evaluations: u64,
    /// Solves whose law energy is not proven: no bound of the curve's energy was found
    /// ([`GeodesicSolver::energy_bound`] infinite: no lower matrix positive definite on some
    /// piece, even at the finest subdivision) and no proven set gave `ᾱ‖x − x_d‖²` for the
    /// straight line; the law then uses the quadrature, which is not shown to be an upper
    /// bound. Zero while a proven set is given and both end points lie in it (inside its
    /// faces by more than the enclosures' 10⁻¹² relative widening).
    pub unbounded: u64,
    /// Solves whose final curve (after a [`proof_fallbacks`](Self::proof_fallbacks) one, the
    /// straight line) was not shown to stay in the proven set
    /// ([`GeodesicSolver::set_proven_set`]; theory.md §4.7, "Where the curve runs"): an end
    /// point lies outside it. Zero when no set is given.
    pub outside_proven_set: u64,
    /// Solves whose descended curve was replaced by the straight line because its energy
    /// could not be bounded or it was not shown to stay in the proven set (theory.md §4.7,
    /// "Where the curve runs"). Only with a proven set.
    #[serde(default)]
    pub proof_fallbacks: u64,
    /// Of the solves on the straight line, those whose law energy is `ᾱ‖x − x_d‖²` (the line
    /// lies in the proven set, where `M ⪯ ᾱI`) because the piecewise bound failed for it too.
    #[serde(default)]
    pub alpha_bounds: u64,
    /// The largest `E_bound/E_quadrature − 1` over the solves, in parts per 10⁹ (rounded up;
    /// saturating): how far above the descent's quadrature the energy the law uses was.
    pub bound_excess_ppb_max: u64,
}

/// The set on which a certificate's constants are proven (its tube set 𝕏) and the bound
/// `M ⪯ ᾱI` there: what [`GeodesicSolver::set_proven_set`] keeps the law's curves in.
#[derive(Debug, Clone, PartialEq)]
pub struct ProvenSet {
    /// The box (angle coordinates are not checked).
    pub bounds: Bounds,
    /// `ᾱ ≥ sup λ_max(M)` over the box.
    pub alpha_upper: f64,
}

/// The geodesic solver with its preallocated workspace.
#[derive(Debug, Clone)]
pub struct GeodesicSolver {
    pub(super) settings: GeodesicSettings,
    pub(super) n: usize,
    pub(super) angles: Vec<usize>,
    pub(super) weights: Vec<f64>,
    pub(super) t_tab: Vec<f64>, // (K+1) × (D+1): T_k(t_j) at [j*(D+1) + k]
    pub(super) dt_tab: Vec<f64>, // T_k'(t_j)
    pub(super) x_start: Vec<f64>,
    pub(super) x_end: Vec<f64>,
    pub(super) coeffs: Vec<f64>, // (D+1) × n: c_k at [k*n..]
    pub(super) z: Vec<f64>,
    pub(super) z_trial: Vec<f64>,
    pub(super) grad: Vec<f64>,
    pub(super) grad_trial: Vec<f64>,
    pub(super) full_grad: Vec<f64>,
    pub(super) direction: Vec<f64>,
    pub(super) hy: Vec<f64>,
    pub(super) h_inv: DMatrix<f64>,
    pub(super) gamma: Vec<f64>,
    pub(super) gamma_s: Vec<f64>, // (K+1) × n
    pub(super) mu: Vec<f64>,      // (K+1) × n
    pub(super) speed: Vec<f64>,   // γ_sᵀ M γ_s per node
    pub(super) w: DMatrix<f64>,
    pub(super) dw: Vec<DMatrix<f64>>,
    pub(super) ws: MetricWorkspace,
    pub(super) energy: f64,
    pub(super) bound: EnergyBound,
    pub(super) energy_bound: f64,
    pub(super) proven: Option<ProvenSet>,
    pub(super) inside: Option<bool>,
    pub(super) warm: bool,
    pub(super) status: GeodesicStatus,
    pub(super) stats: GeodesicStats,
}

impl GeodesicSolver {
    /// A solver for `metric`; `angles` are the state's angle coordinates.
    pub fn new(metric: &Metric, angles: &[usize], settings: GeodesicSettings) -> Self {
        let d = settings.degree.max(2);
        let settings = GeodesicSettings {
            degree: d,
            ..settings
        };
        let n = metric.state_dim();
        let k = 2 * d;
        let (nodes, weights) = clenshaw_curtis(k);
        let mut t_tab = vec![0.0; (k + 1) * (d + 1)];
        let mut dt_tab = vec![0.0; (k + 1) * (d + 1)];
        for (j, &t) in nodes.iter().enumerate() {
            let r = j * (d + 1);
            chebyshev_values(d, t, &mut t_tab[r..r + d + 1], &mut dt_tab[r..r + d + 1]);
        }
        let nf = n * (d - 1);
        Self {
            n,
            angles: angles.to_vec(),
            weights,
            t_tab,
            dt_tab,
            x_start: vec![0.0; n],
            x_end: vec![0.0; n],
            coeffs: vec![0.0; (d + 1) * n],
            z: vec![0.0; nf],
            z_trial: vec![0.0; nf],
            grad: vec![0.0; nf],
            grad_trial: vec![0.0; nf],
            full_grad: vec![0.0; (d + 1) * n],
            direction: vec![0.0; nf],
            hy: vec![0.0; nf],
            h_inv: DMatrix::identity(nf, nf),
            gamma: vec![0.0; n],
            gamma_s: vec![0.0; (k + 1) * n],
            mu: vec![0.0; (k + 1) * n],
            speed: vec![0.0; k + 1],
            w: DMatrix::zeros(n, n),
            dw: vec![DMatrix::zeros(n, n); metric.coordinates().len()],
            ws: metric.workspace(),
            energy: 0.0,
            bound: EnergyBound::new(metric, d),
            energy_bound: 0.0,
            proven: None,
            inside: None,
            warm: false,
            status: GeodesicStatus::Straight,
            stats: GeodesicStats::default(),
            settings,
        }
    }

    /// Forgets the warm start (a new run).
    pub fn reset(&mut self) {
        self.warm = false;
    }

    pub(super) fn nodes(&self) -> usize {
        self.weights.len()
    }

    /// Solves for the geodesic from `x_d` to `x` (both of length `n`), to convergence: at
    /// most `max_iterations` BFGS iterations, with no budget of evaluations (offline use:
    /// certificates, tests, the controller's [`reset`](crate::sim::Controller::reset)).
    pub fn solve(&mut self, metric: &Metric, x_d: &[f64], x: &[f64]) -> GeodesicStatus {
        self.solve_within(metric, x_d, x, usize::MAX)
    }

    /// Solves for the geodesic from `x_d` to `x` with at most `evaluations` energy
    /// evaluations (`b + 1` in the worst case, see `geodesic_bfgs.rs`), the control step's
    /// bounded solve. When the budget runs out first the status is
    /// [`GeodesicStatus::Capped`]: the curve found so far is kept, as the result and as the
    /// next warm start. Its energy is at most the warm start's and at least the geodesic's.
    pub fn solve_within(
        &mut self,
        metric: &Metric,
        x_d: &[f64],
        x: &[f64],
        evaluations: usize,
    ) -> GeodesicStatus {
        let n = self.n;
        self.x_start.copy_from_slice(&x_d[..n]);
        self.x_end.copy_from_slice(&x[..n]);
        for &a in &self.angles {
            self.x_end[a] = x_d[a] + wrap_angle(x[a] - x_d[a]);
        }
        self.stats.solves += 1;
        if metric.is_constant() {
            self.z.fill(0.0);
            self.energy = self.evaluate(metric, false, false);
            self.stats.evaluations += 1;
            self.status = GeodesicStatus::Straight;
            self.stats.good += 1;
            self.bound_curve(metric);
            return self.status;
        }
        if !self.warm {
            self.z.fill(0.0);
            self.reset_inverse_hessian(1.0);
        }
        let descent = self.descend(metric, evaluations.max(1));
        let mut e = descent.energy;
        self.stats.iterations += descent.iterations as u64;
        self.stats.evaluations += descent.evaluations as u64;
        let quality_ok = e.is_finite() && self.quality_of(e) <= self.settings.quality_tolerance;
        self.status = if descent.capped && e.is_finite() {
            GeodesicStatus::Capped
        } else if quality_ok {
            GeodesicStatus::Converged
        } else if e.is_finite() && descent.converged {
            GeodesicStatus::PoorQuality
        } else {
            GeodesicStatus::Fallback
        };
        match self.status {
            GeodesicStatus::Fallback => {
                self.z.fill(0.0);
                self.reset_inverse_hessian(1.0);
                e = self.evaluate(metric, false, false);
                self.stats.evaluations += 1;
                self.warm = false;
                self.stats.fallbacks += 1;
            }
            GeodesicStatus::PoorQuality => {
                self.warm = true;
                self.stats.poor_quality += 1;
            }
            GeodesicStatus::Capped => {
                self.warm = true;
                self.stats.capped += 1;
                self.stats.capped_poor_quality += u64::from(!quality_ok);
            }
            _ => {
                self.warm = true;
                self.stats.good += 1;
            }
        }
        self.energy = e;
        self.bound_curve(metric);
        self.status
    }

    /// Bounds the energy of the solve's final curve from above (`energy_bound.rs`), keeps
    /// `max(bound, quadrature)`, checks the curve against the proven set and counts. With a
    /// proven set, a curve that is not shown to stay in it or whose energy has no bound is
    /// replaced by the straight line (theory.md §4.7, "Where the curve runs"), whose energy is
    /// at most `ᾱ‖x − x_d‖²` where the piecewise bound fails for it too.
    fn bound_curve(&mut self, metric: &Metric) {
        self.bound_this_curve(metric);
        if let Some(alpha_upper) = self.proven.as_ref().map(|p| p.alpha_upper) {
            let proven = self.energy_bound.is_finite() && self.inside == Some(true);
            if !proven && self.z.iter().any(|&z| z != 0.0) {
                self.z.fill(0.0);
                self.reset_inverse_hessian(1.0);
                self.energy = self.evaluate(metric, false, false);
                self.stats.evaluations += 1;
                self.warm = false;
                self.status = GeodesicStatus::Fallback;
                self.stats.proof_fallbacks += 1;
                self.bound_this_curve(metric);
            }
            if !self.energy_bound.is_finite() && self.inside == Some(true) {
                let chord: f64 = (0..self.n)
                    .map(|i| (self.x_end[i] - self.x_start[i]).powi(2))
                    .sum();
                self.energy_bound = (alpha_upper * chord).max(self.energy);
                self.stats.alpha_bounds += 1;
            }
        }
        if !self.energy_bound.is_finite() {
            self.stats.unbounded += 1;
        } else if self.energy > 0.0 {
            let ppb = ((self.energy_bound / self.energy - 1.0) * 1e9).ceil();
            // `as` saturates: a huge ratio records u64::MAX.
            self.stats.bound_excess_ppb_max = self.stats.bound_excess_ppb_max.max(ppb as u64);
        }
        if self.inside == Some(false) {
            self.stats.outside_proven_set += 1;
        }
    }

    /// The energy bound of the current curve (`+∞` when none is found) and whether it lies
    /// in the proven set.
    fn bound_this_curve(&mut self, metric: &Metric) {
        self.load_coefficients(false);
        let bound = self.bound.compute(metric, &self.coeffs);
        self.energy_bound = if bound.is_finite() && self.energy.is_finite() {
            bound.max(self.energy)
        } else {
            f64::INFINITY
        };
        self.inside = self
            .proven
            .as_ref()
            .map(|set| self.bound.inside(&set.bounds, &self.angles));
    }

    /// The set on which the certificate's constants are proven, with `ᾱ` there (theory.md
    /// §4.7, "Where the curve runs"): every later solve checks that its curve stays in it
    /// (angle coordinates excepted, and the unbounded sides of the set), replaces a curve
    /// that is not shown to, or whose energy has no bound, by the straight line, and counts
    /// ([`GeodesicStats::proof_fallbacks`], [`GeodesicStats::outside_proven_set`]). `None`
    /// stops the check.
    pub fn set_proven_set(&mut self, set: Option<ProvenSet>) -> Result<()> {
        if let Some(p) = &set {
            if p.bounds.dim() != self.n {
                return Err(Error::Dimension {
                    what: "the geodesic's proven set".into(),
                    expected: self.n,
                    got: p.bounds.dim(),
                });
            }
            if !(p.alpha_upper.is_finite() && p.alpha_upper > 0.0) {
                return Err(Error::setting(
                    "alpha_upper",
                    format!(
                        "the proven set's ᾱ must be a positive number, got {}",
                        p.alpha_upper
                    ),
                ));
            }
        }
        self.proven = set;
        Ok(())
    }

    /// The quadrature energy of the last solve's curve, the `2D + 1`-node Clenshaw–Curtis
    /// sum that the descent minimises (theory.md §4.6). It approximates the curve's energy
    /// `E_c ≥ E(x_d, x)` from either side; [`energy_bound`](Self::energy_bound) bounds it.
    pub fn energy(&self) -> f64 {
        self.energy
    }
    /// A proven upper bound of the energy of the last solve's curve, so of the Riemannian
    /// energy `E(x_d, x)` (theory.md §4.6, "Energy bound"): `max(Ê, energy())` with `Ê` the
    /// piecewise chord bound of `energy_bound.rs`. `+∞` when no bound could be found (counted
    /// in [`GeodesicStats::unbounded`]). The CCM law uses it (theory.md §4.7).
    pub fn energy_bound(&self) -> f64 {
        self.energy_bound
    }
    /// Whether the last solve's curve was shown to stay in the proven set (`None` without
    /// one; [`set_proven_set`](Self::set_proven_set)).
    pub fn inside_proven_set(&self) -> Option<bool> {
        self.inside
    }
    /// Pieces the last energy bound used (`energy_bound.rs`: 4, doubled on failure).
    pub fn bound_pieces(&self) -> usize {
        self.bound.pieces()
    }
    /// The status of the last solve.
    pub fn status(&self) -> GeodesicStatus {
        self.status
    }
    /// The quality measure of the last solve (0 for a straight line in a constant metric).
    pub fn quality(&self) -> f64 {
        self.quality_of(self.energy)
    }
    /// Lifetime counters.
    pub fn stats(&self) -> GeodesicStats {
        self.stats
    }
    /// `γ_s(1)`, the tangent at the end point `x`.
    pub fn tangent_end(&self) -> &[f64] {
        &self.gamma_s[..self.n]
    }
    /// `γ_s(0)`, the tangent at the start `x_d`.
    pub fn tangent_start(&self) -> &[f64] {
        let k = self.nodes() - 1;
        &self.gamma_s[k * self.n..(k + 1) * self.n]
    }
    /// `M(x)γ_s(1)`.
    pub fn covector_end(&self) -> &[f64] {
        &self.mu[..self.n]
    }
    /// `M(x_d)γ_s(0)`.
    pub fn covector_start(&self) -> &[f64] {
        let k = self.nodes() - 1;
        &self.mu[k * self.n..(k + 1) * self.n]
    }
    /// The Chebyshev coefficients `c_0, …, c_D` of the last solve's curve
    /// `γ(t) = Σ_k c_k T_k(t)`, `t = 2s − 1` (`c_k` at `[k·n..(k + 1)·n]`).
    pub fn coefficients(&self) -> &[f64] {
        &self.coeffs
    }
    /// The Chebyshev degree `D` of the curve.
    pub fn degree(&self) -> usize {
        self.settings.degree
    }
    /// The end point after angle wrapping.
    pub fn end_point(&self) -> &[f64] {
        &self.x_end
    }
    /// The curve at `s ∈ [0, 1]` (allocates; for tests and plots).
    pub fn curve_at(&self, s: f64) -> Vec<f64> {
        let d = self.settings.degree;
        let (mut tv, mut dv) = (vec![0.0; d + 1], vec![0.0; d + 1]);
        chebyshev_values(d, 2.0 * s - 1.0, &mut tv, &mut dv);
        (0..self.n)
            .map(|i| (0..=d).map(|k| self.coeffs[k * self.n + i] * tv[k]).sum())
            .collect()
    }
    /// The straight-line energy `∫₀¹ (x − x_d)ᵀ M(x_d + s(x − x_d)) (x − x_d) ds` by the same
    /// quadrature (an upper bound of `E`; allocates).
    pub fn straight_line_energy(&self, metric: &Metric, x_d: &[f64], x: &[f64]) -> f64 {
        let mut other = self.clone();
        other.warm = false;
        let n = self.n;
        other.x_start.copy_from_slice(&x_d[..n]);
        other.x_end.copy_from_slice(&x[..n]);
        for &a in &self.angles {
            other.x_end[a] = x_d[a] + wrap_angle(x[a] - x_d[a]);
        }
        other.z.fill(0.0);
        other.evaluate(metric, false, false)
    }
}
