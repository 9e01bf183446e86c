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
//! minimised by BFGS with Armijo backtracking (initial inverse Hessian `diag(1/k⁴)`), warm-started from the previous control step
//! (coefficients and inverse-Hessian estimate). The straight line `c_2.. = 0` is the initial
//! guess and, for a constant metric, the exact answer `E = (x − x_d)ᵀM(x − x_d)`.
//!
//! Quality check (Leung & Manchester eq. 11): `err = √(Σ_j w_j(γ_sᵀMγ_s − E)²)/E`. A solve
//! that converges with `err` above the tolerance is [`GeodesicStatus::PoorQuality`] (the
//! curve is kept: its energy is still an upper bound of the true one). A solve that does not
//! converge and fails the check, or meets a non-finite energy, falls back to the straight line
//! ([`GeodesicStatus::Fallback`], counted; theory.md §9). Angle coordinates of `x` are shifted
//! so that `|θ − θ_d| ≤ π` first. A solve does not allocate.

use nalgebra::DMatrix;
use serde::{Deserialize, Serialize};

use super::chebyshev::{chebyshev_values, clenshaw_curtis};
use super::metric::{Metric, MetricWorkspace};
use crate::numerics::wrap_angle;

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
}

impl Default for GeodesicSettings {
    fn default() -> Self {
        Self {
            degree: 3,
            max_iterations: 100,
            gradient_tolerance: 1e-6,
            quality_tolerance: 1e-3,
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
    /// Failed; the straight line is used instead.
    Fallback,
}

/// Counters over the solver's lifetime.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct GeodesicStats {
    /// Solves.
    pub solves: u64,
    /// Solves that converged and passed the quality check (or were exact).
    pub good: u64,
    /// Solves with [`GeodesicStatus::PoorQuality`].
    pub poor_quality: u64,
    /// Solves with [`GeodesicStatus::Fallback`].
    pub fallbacks: u64,
    /// BFGS iterations in total.
    pub iterations: u64,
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

    /// Solves for the geodesic from `x_d` to `x` (both of length `n`).
    pub fn solve(&mut self, metric: &Metric, x_d: &[f64], x: &[f64]) -> GeodesicStatus {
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
            self.status = GeodesicStatus::Straight;
            self.stats.good += 1;
            return self.status;
        }
        if !self.warm {
            self.z.fill(0.0);
            self.reset_inverse_hessian(1.0);
        }
        let fresh = !self.warm;
        let mut e = self.evaluate(metric, false, true);
        self.grad.copy_from_slice(&self.grad_trial);
        let mut converged = false;
        let mut iterations = 0;
        let nf = self.z.len();
        while e.is_finite() && iterations < self.settings.max_iterations {
            let gmax = self.grad.iter().fold(0.0f64, |m, g| m.max(g.abs()));
            if gmax <= self.settings.gradient_tolerance * e.sqrt() + 1e-300 {
                converged = true;
                break;
            }
            iterations += 1;
            // p = −H g (reset H if it is not a descent direction).
            let mut slope = 0.0;
            for r in 0..nf {
                let mut s = 0.0;
                for c in 0..nf {
                    s += self.h_inv[(r, c)] * self.grad[c];
                }
                self.direction[r] = -s;
                slope -= s * self.grad[r];
            }
            if !(slope < 0.0) {
                self.reset_inverse_hessian(1.0);
                slope = 0.0;
                for r in 0..nf {
                    self.direction[r] = -self.h_inv[(r, r)] * self.grad[r];
                    slope += self.direction[r] * self.grad[r];
                }
            }
            let mut alpha = 1.0;
            let mut accepted = false;
            for _ in 0..40 {
                for r in 0..nf {
                    self.z_trial[r] = self.z[r] + alpha * self.direction[r];
                }
                let et = self.evaluate(metric, true, true);
                if et <= e + 1e-4 * alpha * slope {
                    accepted = true;
                    // BFGS update with s = z_trial − z, y = g_trial − g.
                    let (mut sy, mut yy) = (0.0, 0.0);
                    for r in 0..nf {
                        let s = self.z_trial[r] - self.z[r];
                        let y = self.grad_trial[r] - self.grad[r];
                        sy += s * y;
                        yy += y * y;
                    }
                    if sy > 1e-14 * yy.max(1e-300) && sy > 0.0 {
                        if fresh && iterations == 1 {
                            self.reset_inverse_hessian(1.0);
                            let ydy: f64 = (0..nf)
                                .map(|r| {
                                    self.h_inv[(r, r)] * (self.grad_trial[r] - self.grad[r]).powi(2)
                                })
                                .sum();
                            self.reset_inverse_hessian(sy / ydy);
                        }
                        let rho = 1.0 / sy;
                        for r in 0..nf {
                            let mut s = 0.0;
                            for c in 0..nf {
                                s += self.h_inv[(r, c)] * (self.grad_trial[c] - self.grad[c]);
                            }
                            self.hy[r] = s;
                        }
                        let yhy: f64 = (0..nf)
                            .map(|r| (self.grad_trial[r] - self.grad[r]) * self.hy[r])
                            .sum();
                        let factor = rho * rho * yhy + rho;
                        for r in 0..nf {
                            let sr = self.z_trial[r] - self.z[r];
                            for c in 0..nf {
                                let sc = self.z_trial[c] - self.z[c];
                                self.h_inv[(r, c)] +=
                                    factor * sr * sc - rho * (self.hy[r] * sc + sr * self.hy[c]);
                            }
                        }
                    }
                    self.z.copy_from_slice(&self.z_trial);
                    self.grad.copy_from_slice(&self.grad_trial);
                    e = et;
                    break;
                }
                alpha *= 0.5;
            }
            if !accepted {
                // No decrease along the direction: stationary to rounding, or a bad H.
                e = self.evaluate(metric, false, true);
                let gmax = self.grad.iter().fold(0.0f64, |m, g| m.max(g.abs()));
                converged = gmax <= 1e3 * self.settings.gradient_tolerance * e.sqrt();
                break;
            }
        }
        self.stats.iterations += iterations as u64;
        let quality_ok = e.is_finite() && self.quality_of(e) <= self.settings.quality_tolerance;
        self.status = if quality_ok {
            GeodesicStatus::Converged
        } else if e.is_finite() && converged {
            GeodesicStatus::PoorQuality
        } else {
            GeodesicStatus::Fallback
        };
        match self.status {
            GeodesicStatus::Fallback => {
                self.z.fill(0.0);
                self.reset_inverse_hessian(1.0);
                e = self.evaluate(metric, false, false);
                self.warm = false;
                self.stats.fallbacks += 1;
            }
            GeodesicStatus::PoorQuality => {
                self.warm = true;
                self.stats.poor_quality += 1;
            }
            _ => {
                self.warm = true;
                self.stats.good += 1;
            }
        }
        self.energy = e;
        self.status
    }

    /// The Riemannian energy `E` of the last solve (`d = √E`).
    pub fn energy(&self) -> f64 {
        self.energy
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
