//! The terminal equilibrium of a solve that ends at rest (`end_at_rest`, theory.md §8.4).
//!
//! The terminal input `u_N` becomes a decision variable with the terminal equality
//! `c_R(x_N, u_N) = F(x_N, u_N) = f(x_N) + B(x_N)(u_N + ν(x_N)) = 0` (the model's `ẋ`), the
//! input bounds on `u_N` and the cost `½(u_N − u_ref)ᵀR(u_N − u_ref)`. In the backward pass
//! the last knot is a stage without a successor: `Q = ℓ_N` with
//!
//! ```text
//! ℓ_x  += F_xᵀ(λ_R + I_μ c_R),   ℓ_xx += F_xᵀ I_μ F_x,
//! ℓ_u   = R(u_N − u_ref) + F_uᵀ(λ_R + I_μ c_R) + (bounds),   ℓ_uu = R + F_uᵀ I_μ F_u + (bounds),
//! ℓ_ux  = F_uᵀ I_μ F_x,   F_x = ∂f/∂x + Σ_j (∂B/∂x_j)(u + ν)e_jᵀ + B ∂ν/∂x,   F_u = B,
//! ```
//!
//! so `u_N = ū_N + K_N(x_N − x̄_N) + αd_N` in the forward pass, and `P_N`, `p_N` follow from
//! the usual stage formulas. The duals of `c_R` are updated as equalities, those of the bounds
//! as inequalities.

use nalgebra::{DMatrix, DVector};

use super::expansion::{active, add_input};
use super::ilqr::{Workspace, solve_q};
use super::solver::Altro;

/// Buffers and multipliers of the terminal equilibrium.
#[derive(Debug, Clone)]
pub(super) struct RestTerm {
    /// `ū_N` and the line search's trial.
    pub u: DVector<f64>,
    pub u_new: DVector<f64>,
    /// `K_N` (`m × n`) and `d_N`.
    pub gain: DMatrix<f64>,
    pub ff: DVector<f64>,
    /// `c_R = F(x_N, u_N)` of the current trajectory and of the trial.
    pub c: DVector<f64>,
    pub c_new: DVector<f64>,
    /// Duals and penalties of the `n` rows of `c_R`, then of the input bounds on `u_N`.
    pub lam: Vec<f64>,
    pub pen: Vec<f64>,
    pub lam_u: Vec<f64>,
    pub pen_u: Vec<f64>,
    fx: DMatrix<f64>,
    fu: DMatrix<f64>,
    wfx: DMatrix<f64>,
    wfu: DMatrix<f64>,
    f: DVector<f64>,
    w: DVector<f64>,
    b: DMatrix<f64>,
    nu: DVector<f64>,
    /// The expansion and Q-function of the terminal stage (`m` controls).
    pub ws: Workspace,
}

impl RestTerm {
    pub(super) fn new(n: usize, m: usize) -> Self {
        Self {
            u: DVector::zeros(m),
            u_new: DVector::zeros(m),
            gain: DMatrix::zeros(m, n),
            ff: DVector::zeros(m),
            c: DVector::zeros(n),
            c_new: DVector::zeros(n),
            lam: vec![0.0; n],
            pen: vec![0.0; n],
            lam_u: Vec::new(),
            pen_u: Vec::new(),
            fx: DMatrix::zeros(n, n),
            fu: DMatrix::zeros(n, m),
            wfx: DMatrix::zeros(n, n),
            wfu: DMatrix::zeros(n, m),
            f: DVector::zeros(n),
            w: DVector::zeros(n),
            b: DMatrix::zeros(n, m),
            nu: DVector::zeros(m),
            ws: Workspace::new(n, m),
        }
    }
}

impl Altro {
    /// Starts the terminal input at `u_ref` with zero duals and penalties `μ₀`, and evaluates
    /// `c_R` at the first trajectory's last knot.
    pub(super) fn rest_reset(&mut self) {
        let mu0 = self.settings.penalty_initial;
        let pb = self.constraints.input_len();
        let r = &mut self.rest;
        r.u.copy_from(&self.u_ref);
        r.lam.iter_mut().for_each(|l| *l = 0.0);
        r.pen.iter_mut().for_each(|p| *p = mu0);
        r.lam_u.clear();
        r.lam_u.resize(pb, 0.0);
        r.pen_u.clear();
        r.pen_u.resize(pb, mu0);
        self.rest_residual(false);
    }

    /// `c_R` at the current last knot and terminal input, or at the trial's.
    fn rest_residual(&mut self, trial: bool) {
        let nn = self.intervals;
        let r = &mut self.rest;
        let (x, u, c) = if trial {
            (&self.x_new[nn], &r.u_new, &mut r.c_new)
        } else {
            (&self.x[nn], &r.u, &mut r.c)
        };
        self.model.dynamics(x, u, &mut r.b, &mut r.nu, c);
    }

    /// The terminal input's part of `L_A`: its cost, `λᵀc + ½ cᵀI_μc` of `c_R` and of its
    /// bounds, for the current trajectory or the trial.
    pub(super) fn rest_merit(&self, trial: bool) -> f64 {
        let r = &self.rest;
        let (u, c) = if trial {
            (&r.u_new, &r.c_new)
        } else {
            (&r.u, &r.c)
        };
        let mut total = self.rest_input_cost(u);
        for i in 0..c.len() {
            total += r.lam[i] * c[i] + 0.5 * r.pen[i] * c[i] * c[i];
        }
        for i in 0..self.constraints.input_len() {
            let (ci, _) = self.constraints.input(i, u);
            let (l, mu) = (r.lam_u[i], r.pen_u[i]);
            total += l * ci + 0.5 * active(ci, l, mu, false) * ci * ci;
        }
        total
    }

    /// `½(u_N − u_ref)ᵀR(u_N − u_ref)`.
    fn rest_input_cost(&self, u: &DVector<f64>) -> f64 {
        (0..self.m)
            .map(|i| 0.5 * self.settings.input_cost * (u[i] - self.u_ref[i]).powi(2))
            .sum()
    }

    /// The terminal input's part of `J` for the current trajectory.
    pub(super) fn rest_cost(&self) -> f64 {
        self.rest_input_cost(&self.rest.u)
    }

    /// `ℓ` of the last knot with the terminal input (see the module doc), from the state part
    /// already in `self.ws`, into `self.rest.ws`.
    fn rest_expand(&mut self) {
        let nn = self.intervals;
        let r = &mut self.rest;
        self.disc.continuous(
            &self.model,
            &self.x[nn],
            &r.u,
            &mut r.f,
            &mut r.fx,
            &mut r.fu,
        );
        let ws = &mut r.ws;
        ws.lxx.copy_from(&self.ws.lxx);
        ws.lx.copy_from(&self.ws.lx);
        ws.luu.fill(0.0);
        ws.lux.fill(0.0);
        for i in 0..self.m {
            ws.lu[i] = self.settings.input_cost * (r.u[i] - self.u_ref[i]);
            ws.luu[(i, i)] = self.settings.input_cost;
        }
        for i in 0..self.constraints.input_len() {
            let (c, g) = self.constraints.input(i, &r.u);
            let imu = active(c, r.lam_u[i], r.pen_u[i], false);
            add_input(&mut ws.lu, &mut ws.luu, g, r.lam_u[i] + imu * c, imu);
        }
        // Gauss–Newton terms of the n equality rows c_R with weights μ_i.
        for i in 0..r.c.len() {
            r.w[i] = r.lam[i] + r.pen[i] * r.c[i];
        }
        r.wfx.copy_from(&r.fx);
        r.wfu.copy_from(&r.fu);
        for i in 0..r.c.len() {
            r.wfx.row_mut(i).scale_mut(r.pen[i]);
            r.wfu.row_mut(i).scale_mut(r.pen[i]);
        }
        ws.lx.gemv_tr(1.0, &r.fx, &r.w, 1.0);
        ws.lu.gemv_tr(1.0, &r.fu, &r.w, 1.0);
        ws.lxx.gemm_tr(1.0, &r.fx, &r.wfx, 1.0);
        ws.luu.gemm_tr(1.0, &r.fu, &r.wfu, 1.0);
        ws.lux.gemm_tr(1.0, &r.fu, &r.wfx, 1.0);
    }

    /// The terminal stage of the backward pass: `K_N`, `d_N` and the cost-to-go `P_N`, `p_N`
    /// into `self.ws`; `(ΔV₁, ΔV₂)` of the stage, or `None` if its `Q_uu` is not PD.
    pub(super) fn rest_backward(&mut self, reg: f64) -> Option<(f64, f64)> {
        self.rest_expand();
        let r = &mut self.rest;
        r.ws.q_from_l();
        let dv = solve_q(&mut r.ws, &mut r.gain, &mut r.ff, reg)?;
        self.ws.value_from(&self.rest.ws);
        Some(dv)
    }

    /// `u_N = ū_N + K_N(x_N − x̄_N) + αd_N` of the trial and its `c_R`; false if not finite.
    pub(super) fn rest_rollout(&mut self, alpha: f64) -> bool {
        let nn = self.intervals;
        let dx = &mut self.ws.dx;
        dx.copy_from(&self.x_new[nn]);
        *dx -= &self.x[nn];
        let r = &mut self.rest;
        r.u_new.copy_from(&r.u);
        r.u_new.axpy(alpha, &r.ff, 1.0);
        r.u_new.gemv(1.0, &r.gain, dx, 1.0);
        self.rest_residual(true);
        let r = &self.rest;
        r.u_new.iter().chain(r.c_new.iter()).all(|v| v.is_finite())
    }

    /// Makes the trial's terminal input and residual the current ones.
    pub(super) fn rest_accept(&mut self) {
        let r = &mut self.rest;
        std::mem::swap(&mut r.u, &mut r.u_new);
        std::mem::swap(&mut r.c, &mut r.c_new);
    }

    /// The outer loop's dual and penalty update of `c_R` (equalities) and of the bounds on
    /// `u_N` (inequalities).
    pub(super) fn rest_update_duals(&mut self) {
        let s = &self.settings;
        let (lmax, pmax, phi) = (s.dual_max, s.penalty_max, s.penalty_scaling);
        let r = &mut self.rest;
        for i in 0..r.c.len() {
            r.lam[i] = (r.lam[i] + r.pen[i] * r.c[i]).clamp(-lmax, lmax);
            r.pen[i] = (r.pen[i] * phi).min(pmax);
        }
        for i in 0..self.constraints.input_len() {
            let (c, _) = self.constraints.input(i, &r.u);
            r.lam_u[i] = (r.lam_u[i] + r.pen_u[i] * c).clamp(0.0, lmax);
            r.pen_u[i] = (r.pen_u[i] * phi).min(pmax);
        }
    }

    /// The largest violation of `c_R = 0` and of the bounds on `u_N`.
    pub(super) fn rest_violation(&self) -> f64 {
        let r = &self.rest;
        let bounds = (0..self.constraints.input_len())
            .map(|i| self.constraints.input(i, &r.u).0)
            .fold(0.0, f64::max);
        r.c.amax().max(bounds)
    }
}
