//! The inner loop of ALTRO: iLQR on the augmented Lagrangian (theory.md §8.1).
//!
//! Backward pass from `P_N = ∇²ℓ_N`, `p_N = ∇ℓ_N`:
//! `Q_xx = ℓ_xx + AᵀP′A`, `Q_uu = ℓ_uu + BᵀP′B + ρI`, `Q_ux = ℓ_ux + BᵀP′A`, `Q_x = ℓ_x + Aᵀp′`,
//! `Q_u = ℓ_u + Bᵀp′`; `K = −Q_uu⁻¹Q_ux`, `d = −Q_uu⁻¹Q_u`;
//! `P = Q_xx + KᵀQ_uuK + KᵀQ_ux + Q_uxᵀK`, `p = Q_x + KᵀQ_uu d + KᵀQ_u + Q_uxᵀd`;
//! `ΔV₁ += dᵀQ_u`, `ΔV₂ += ½dᵀQ_uu d`. A failed Cholesky of `Q_uu` multiplies `ρ` by 10 and
//! restarts. Forward pass `u_k = ū_k + K_k(x_k − x̄_k) + αd_k`, `α ∈ {1, ½, …}`, accepted when
//! `z = ΔL_A / (−αΔV₁ − α²ΔV₂)` lies in the line-search interval. The constraint Hessians are
//! the Gauss–Newton terms `I_μ ∇c ∇cᵀ` (constraint curvature dropped); `ℓ_ux` comes only
//! from the optional path term, since every constraint involves either the state or the
//! control of a knot.

use std::time::Instant;

use nalgebra::{DMatrix, DVector};

use super::cholesky::{cholesky_solve_column, cholesky_solve_vector};
use super::solver::Altro;
use crate::numerics::small_cholesky;

/// Buffers of the backward pass.
#[derive(Debug, Clone)]
pub(super) struct Workspace {
    p: DMatrix<f64>,
    p_vec: DVector<f64>,
    pub(super) lxx: DMatrix<f64>,
    pub(super) lx: DVector<f64>,
    pub(super) luu: DMatrix<f64>,
    pub(super) lu: DVector<f64>,
    pub(super) lux: DMatrix<f64>,
    pub(super) gx: DMatrix<f64>,
    pub(super) gu: DMatrix<f64>,
    qxx: DMatrix<f64>,
    qux: DMatrix<f64>,
    quu: DMatrix<f64>,
    chol: DMatrix<f64>,
    qx: DVector<f64>,
    qu: DVector<f64>,
    pa: DMatrix<f64>,
    pb: DMatrix<f64>,
    quu_k: DMatrix<f64>,
    quu_d: DVector<f64>,
    pub(super) dx: DVector<f64>,
}

impl Workspace {
    pub(super) fn new(n: usize, mc: usize) -> Self {
        Self {
            p: DMatrix::zeros(n, n),
            p_vec: DVector::zeros(n),
            lxx: DMatrix::zeros(n, n),
            lx: DVector::zeros(n),
            luu: DMatrix::zeros(mc, mc),
            lu: DVector::zeros(mc),
            lux: DMatrix::zeros(mc, n),
            gx: DMatrix::zeros(2, n),
            gu: DMatrix::zeros(2, mc),
            qxx: DMatrix::zeros(n, n),
            qux: DMatrix::zeros(mc, n),
            quu: DMatrix::zeros(mc, mc),
            chol: DMatrix::zeros(mc, mc),
            qx: DVector::zeros(n),
            qu: DVector::zeros(mc),
            pa: DMatrix::zeros(n, n),
            pb: DMatrix::zeros(n, mc),
            quu_k: DMatrix::zeros(mc, n),
            quu_d: DVector::zeros(mc),
            dx: DVector::zeros(n),
        }
    }
}

/// What one inner loop did.
#[derive(Debug, Clone, Copy)]
pub(super) struct Inner {
    pub iterations: usize,
    pub converged: bool,
    pub stalled: bool,
}

impl Workspace {
    /// `Q = ℓ`: the Q-function of a knot without a successor (the terminal input of a plan
    /// that ends at rest, theory.md §8.4).
    pub(super) fn q_from_l(&mut self) {
        self.qxx.copy_from(&self.lxx);
        self.quu.copy_from(&self.luu);
        self.qux.copy_from(&self.lux);
        self.qx.copy_from(&self.lx);
        self.qu.copy_from(&self.lu);
    }

    /// Takes the cost-to-go `P`, `p` of another workspace.
    pub(super) fn value_from(&mut self, other: &Workspace) {
        self.p.copy_from(&other.p);
        self.p_vec.copy_from(&other.p_vec);
    }
}

/// Solves the Q-function in `ws` with regularisation `reg`: `K = −(Q_uu + ρI)⁻¹Q_ux` into
/// `gain`, `d = −(Q_uu + ρI)⁻¹Q_u` into `ff`, and the cost-to-go
/// `P = Q_xx + KᵀQ_uuK + KᵀQ_ux + Q_uxᵀK`, `p = Q_x + KᵀQ_uu d + KᵀQ_u + Q_uxᵀd` into
/// `ws.p`, `ws.p_vec`; returns `(dᵀQ_u, ½dᵀQ_uu d)`, or `None` if `Q_uu + ρI` is not PD.
pub(super) fn solve_q(
    ws: &mut Workspace,
    gain: &mut DMatrix<f64>,
    ff: &mut DVector<f64>,
    reg: f64,
) -> Option<(f64, f64)> {
    let (n, mc) = (ws.p.nrows(), ws.quu.nrows());
    ws.chol.copy_from(&ws.quu);
    for i in 0..mc {
        ws.chol[(i, i)] += reg;
    }
    if !small_cholesky(&mut ws.chol) {
        return None;
    }
    gain.copy_from(&ws.qux);
    for col in 0..n {
        cholesky_solve_column(&ws.chol, gain, col);
    }
    gain.neg_mut();
    ff.copy_from(&ws.qu);
    cholesky_solve_vector(&ws.chol, ff);
    ff.neg_mut();
    // P = Qxx + KᵀQuuK + KᵀQux + QuxᵀK; p = Qx + KᵀQuu d + KᵀQu + Quxᵀd.
    ws.quu_k.gemm(1.0, &ws.quu, gain, 0.0);
    ws.quu_d.gemv(1.0, &ws.quu, ff, 0.0);
    ws.p.copy_from(&ws.qxx);
    ws.p.gemm_tr(1.0, gain, &ws.quu_k, 1.0);
    ws.p.gemm_tr(1.0, gain, &ws.qux, 1.0);
    ws.p.gemm_tr(1.0, &ws.qux, gain, 1.0);
    for i in 0..n {
        for j in 0..i {
            let v = 0.5 * (ws.p[(i, j)] + ws.p[(j, i)]);
            ws.p[(i, j)] = v;
            ws.p[(j, i)] = v;
        }
    }
    ws.p_vec.copy_from(&ws.qx);
    ws.p_vec.gemv_tr(1.0, gain, &ws.quu_d, 1.0);
    ws.p_vec.gemv_tr(1.0, gain, &ws.qu, 1.0);
    ws.p_vec.gemv_tr(1.0, &ws.qux, ff, 1.0);
    Some((ff.dot(&ws.qu), 0.5 * ff.dot(&ws.quu_d)))
}

impl Altro {
    /// The backward pass with regularisation `reg`; `None` if some `Q_uu` is not PD. With
    /// `end_at_rest` the terminal input `u_N` is solved first (its `Q = ℓ_N`).
    fn backward(&mut self, reg: f64) -> Option<(f64, f64)> {
        let nn = self.intervals;
        self.expand(nn);
        let (mut dv1, mut dv2) = (0.0, 0.0);
        if self.end_at_rest {
            (dv1, dv2) = self.rest_backward(reg)?;
        } else {
            self.ws.p.copy_from(&self.ws.lxx);
            self.ws.p_vec.copy_from(&self.ws.lx);
        }
        for k in (0..nn).rev() {
            self.expand(k);
            let ws = &mut self.ws;
            let (a, b) = (&self.a[k], &self.b[k]);
            ws.pa.gemm(1.0, &ws.p, a, 0.0);
            ws.pb.gemm(1.0, &ws.p, b, 0.0);
            ws.qxx.copy_from(&ws.lxx);
            ws.qxx.gemm_tr(1.0, a, &ws.pa, 1.0);
            ws.quu.copy_from(&ws.luu);
            ws.quu.gemm_tr(1.0, b, &ws.pb, 1.0);
            ws.qux.copy_from(&ws.lux);
            ws.qux.gemm_tr(1.0, b, &ws.pa, 1.0);
            ws.qx.copy_from(&ws.lx);
            ws.qx.gemv_tr(1.0, a, &ws.p_vec, 1.0);
            ws.qu.copy_from(&ws.lu);
            ws.qu.gemv_tr(1.0, b, &ws.p_vec, 1.0);
            let (d1, d2) = solve_q(ws, &mut self.gain[k], &mut self.feedforward[k], reg)?;
            dv1 += d1;
            dv2 += d2;
        }
        Some((dv1, dv2))
    }

    /// Rolls out `u = ū + K(x − x̄) + αd` into `x_new`, `u_new` (and the terminal input with
    /// `end_at_rest`); false if it left the finite numbers.
    fn rollout(&mut self, alpha: f64) -> bool {
        let nn = self.intervals;
        self.x_new[0].copy_from(&self.x[0]);
        for k in 0..nn {
            let dx = &mut self.ws.dx;
            dx.copy_from(&self.x_new[k]);
            *dx -= &self.x[k];
            let un = &mut self.u_new[k];
            un.copy_from(&self.u[k]);
            un.axpy(alpha, &self.feedforward[k], 1.0);
            un.gemv(1.0, &self.gain[k], dx, 1.0);
            let (head, tail) = self.x_new.split_at_mut(k + 1);
            self.disc
                .step(&self.model, &head[k], &self.u_new[k], self.h, &mut tail[0]);
            if !tail[0].iter().all(|v| v.is_finite()) {
                return false;
            }
        }
        !self.end_at_rest || self.rest_rollout(alpha)
    }

    /// `L_A` of the current trajectory, or of the line search's trial.
    fn merit_of(&self, trial: bool) -> f64 {
        let (xs, us) = if trial {
            (&self.x_new, &self.u_new)
        } else {
            (&self.x, &self.u)
        };
        let merit = self.merit(xs, us);
        if self.end_at_rest {
            merit + self.rest_merit(trial)
        } else {
            merit
        }
    }

    /// `A_k`, `B_k` at every interval of the current trajectory.
    fn refresh_jacobians(&mut self) {
        for k in 0..self.intervals {
            let (a, b) = (&mut self.a[k], &mut self.b[k]);
            let mut u = std::mem::take(&mut self.u[k]);
            self.disc
                .jacobians(&self.model, &self.x[k], &mut u, self.h, a, b);
            self.u[k] = u;
        }
    }

    /// The backward pass, raising `reg` (×10, from `ρ_min`) until every `Q_uu` is PD; `None`
    /// once `reg` passes `ρ_max`.
    fn regularized_backward(&mut self, reg: &mut f64) -> Option<(f64, f64)> {
        let [reg_min, reg_max] = self.settings.regularization_bounds;
        loop {
            if let Some(dv) = self.backward(*reg) {
                return Some(dv);
            }
            *reg = (*reg * 10.0).max(reg_min);
            if *reg > reg_max {
                return None;
            }
        }
    }

    /// The step's size relative to the controls (Altro.jl's gradient criterion):
    /// `mean_k max_i |d_{k,i}| / (|u_{k,i}| + 1)`, the terminal input counted with `end_at_rest`.
    fn step_measure(&self) -> f64 {
        let nn = self.intervals;
        let relative = |d: &DVector<f64>, u: &DVector<f64>, len: usize| {
            (0..len)
                .map(|i| d[i].abs() / (u[i].abs() + 1.0))
                .fold(0.0, f64::max)
        };
        let total: f64 = (0..nn)
            .map(|k| relative(&self.feedforward[k], &self.u[k], self.mc))
            .sum();
        if self.end_at_rest {
            (total + relative(&self.rest.ff, &self.rest.u, self.m)) / (nn + 1) as f64
        } else {
            total / nn as f64
        }
    }

    /// Backtracking from `α = 1`: the new merit of the first step whose ratio
    /// `z = ΔL_A / (−αΔV₁ − α²ΔV₂)` lies in the line-search interval (or that decreases `L_A`
    /// when no decrease is predicted); the trial is then in `x_new`, `u_new`.
    fn line_search(&mut self, merit: f64, dv1: f64, dv2: f64) -> Option<f64> {
        let [z_lo, z_hi] = self.settings.line_search_bounds;
        let mut alpha = 1.0;
        for _ in 0..self.settings.iterations_linesearch {
            if self.rollout(alpha) {
                let new = self.merit_of(true);
                let expected = -(alpha * dv1 + alpha * alpha * dv2);
                let actual = merit - new;
                let z = if expected > 0.0 {
                    actual / expected
                } else {
                    -1.0
                };
                if (z_lo..=z_hi).contains(&z) || (expected <= 0.0 && actual > 0.0) {
                    return Some(new);
                }
            }
            alpha *= 0.5;
        }
        None
    }

    /// Makes the line search's trial the current trajectory.
    fn accept_trial(&mut self) {
        std::mem::swap(&mut self.x, &mut self.x_new);
        std::mem::swap(&mut self.u, &mut self.u_new);
        if self.end_at_rest {
            self.rest_accept();
        }
    }

    /// iLQR on `L_A` for at most `max_iterations` iterations.
    pub(super) fn inner_loop(&mut self, max_iterations: usize, deadline: Option<Instant>) -> Inner {
        let [reg_min, reg_max] = self.settings.regularization_bounds;
        let mut reg = 0.0;
        let mut merit = self.merit_of(false);
        let mut out = Inner {
            iterations: 0,
            converged: false,
            stalled: false,
        };
        let mut fresh = true;
        while out.iterations < max_iterations {
            if deadline.is_some_and(|d| Instant::now() >= d) {
                return out;
            }
            out.iterations += 1;
            if fresh {
                self.refresh_jacobians();
            }
            let Some((dv1, dv2)) = self.regularized_backward(&mut reg) else {
                out.stalled = true;
                return out;
            };
            let gradient = self.step_measure();
            if gradient < 1e-12 {
                // Nothing left to improve: the step is numerically zero.
                out.converged = true;
                return out;
            }
            match self.line_search(merit, dv1, dv2) {
                Some(new) => {
                    self.accept_trial();
                    let dj = merit - new;
                    merit = new;
                    reg = if reg > reg_min { reg / 10.0 } else { 0.0 };
                    fresh = true;
                    if dj.abs() < self.settings.cost_tolerance_intermediate
                        && gradient < self.settings.gradient_tolerance_intermediate
                    {
                        out.converged = true;
                        return out;
                    }
                }
                None => {
                    reg = (reg * 10.0).max(reg_min.max(1e-6));
                    fresh = false;
                    if reg > reg_max {
                        out.stalled = true;
                        return out;
                    }
                }
            }
        }
        out
    }
}
