//! The RK4 discretisation `x_{k+1} = φ(x_k, u_k) (+ s_k)` of the learned model
//! `ẋ = F(x, u) = f(x) + B(x)(u + ν(x))` (theory.md §8.1), and its Jacobians `A_k = ∂φ/∂x`,
//! `B_k = ∂φ/∂u`.
//!
//! With analytic model Jacobians, `F_x = ∂f/∂x + Σ_j (∂B/∂x_j)(u+ν) e_jᵀ + B ∂ν/∂x` and
//! `F_u = B` are chained through the RK4 stages `x₁ = x`, `x₂ = x + h/2 k₁`,
//! `x₃ = x + h/2 k₂`, `x₄ = x + h k₃`:
//! `D₁ = F_x(x₁)`, `D₂ = F_x(x₂)(I + h/2 D₁)`, `D₃ = F_x(x₃)(I + h/2 D₂)`,
//! `D₄ = F_x(x₄)(I + h D₃)`, `A = I + h/6 (D₁ + 2D₂ + 2D₃ + D₄)`, and likewise
//! `E₁ = F_u(x₁)`, `E_{i+1} = F_u(x_{i+1}) + c_i F_x(x_{i+1}) E_i`, `B = h/6 (E₁ + 2E₂ + 2E₃ + E₄)`:
//! the exact derivative of the discrete map. Otherwise central differences of the discrete
//! step. With the infeasible start the control is `(u, s) ∈ ℝ^{m+n}` and the slack `s` adds
//! directly to the next state, so its block of `B_k` is the identity. Preallocated: no call
//! allocates.

use nalgebra::{DMatrix, DVector};

use crate::learned::LearnedModel;
use crate::numerics::{CENTRAL_STEP, Rk4};

/// Buffers of one discrete step and its differentiation.
#[derive(Debug, Clone)]
pub(super) struct Discretization {
    rk4: Rk4,
    b: DMatrix<f64>,
    nu: DVector<f64>,
    u: DVector<f64>,
    xt: DVector<f64>,
    plus: DVector<f64>,
    minus: DVector<f64>,
    m: usize,
    // Analytic chain: stage state and derivative, F_x, F_u, D_i, E_i, products, sums.
    xs: DVector<f64>,
    kv: DVector<f64>,
    w: DVector<f64>,
    fx: DMatrix<f64>,
    fu: DMatrix<f64>,
    dbk: DMatrix<f64>,
    jnu: DMatrix<f64>,
    d: DMatrix<f64>,
    e: DMatrix<f64>,
    td: DMatrix<f64>,
    te: DMatrix<f64>,
    sum_d: DMatrix<f64>,
    sum_e: DMatrix<f64>,
}

impl Discretization {
    pub(super) fn new(n: usize, m: usize) -> Self {
        Self {
            rk4: Rk4::new(n),
            b: DMatrix::zeros(n, m),
            nu: DVector::zeros(m),
            u: DVector::zeros(m),
            xt: DVector::zeros(n),
            plus: DVector::zeros(n),
            minus: DVector::zeros(n),
            m,
            xs: DVector::zeros(n),
            kv: DVector::zeros(n),
            w: DVector::zeros(m),
            fx: DMatrix::zeros(n, n),
            fu: DMatrix::zeros(n, m),
            dbk: DMatrix::zeros(n, m),
            jnu: DMatrix::zeros(m, n),
            d: DMatrix::zeros(n, n),
            e: DMatrix::zeros(n, m),
            td: DMatrix::zeros(n, n),
            te: DMatrix::zeros(n, m),
            sum_d: DMatrix::zeros(n, n),
            sum_e: DMatrix::zeros(n, m),
        }
    }

    /// `F(x_s, u)` into `kv`, `F_x` into `fx` and `F_u = B` into `fu`, at the stage state `xs`.
    fn stage(&mut self, model: &LearnedModel) {
        let sys = model.system();
        let n = self.xs.len();
        sys.df_dx(&self.xs, &mut self.fx);
        sys.b(&self.xs, &mut self.fu);
        self.w.copy_from(&self.u);
        if let Some(mean) = model.mean() {
            mean.mean(&self.xs, &mut self.nu);
            self.w += &self.nu;
            mean.mean_jacobian(&self.xs, &mut self.jnu);
            self.fx.gemm(1.0, &self.fu, &self.jnu, 1.0);
        }
        let constant_b = sys
            .analytic_jacobians()
            .is_some_and(|j| j.input_matrix_is_constant());
        for j in (0..n).filter(|_| !constant_b) {
            sys.db_dx(&self.xs, j, &mut self.dbk);
            for i in 0..n {
                let mut s = 0.0;
                for l in 0..self.m {
                    s += self.dbk[(i, l)] * self.w[l];
                }
                self.fx[(i, j)] += s;
            }
        }
        sys.f(&self.xs, &mut self.kv);
        self.kv.gemv(1.0, &self.fu, &self.w, 1.0);
    }

    /// The continuous model at `(x, u)` (`u` of length `m`): `F(x, u)` into `f`, `F_x` into
    /// `fx` and `F_u = B(x)` into `fu` (the terminal equilibrium of `end_at_rest`).
    pub(super) fn continuous(
        &mut self,
        model: &LearnedModel,
        x: &DVector<f64>,
        u: &DVector<f64>,
        f: &mut DVector<f64>,
        fx: &mut DMatrix<f64>,
        fu: &mut DMatrix<f64>,
    ) {
        self.u.copy_from(u);
        self.xs.copy_from(x);
        self.stage(model);
        f.copy_from(&self.kv);
        fx.copy_from(&self.fx);
        fu.copy_from(&self.fu);
    }

    /// The exact Jacobians of the RK4 step through its stages (see the module doc).
    fn chained_jacobians(
        &mut self,
        model: &LearnedModel,
        x: &DVector<f64>,
        control: &DVector<f64>,
        h: f64,
        a: &mut DMatrix<f64>,
        bk: &mut DMatrix<f64>,
    ) {
        let n = x.len();
        for j in 0..self.m {
            self.u[j] = control[j];
        }
        self.xs.copy_from(x);
        self.stage(model);
        self.d.copy_from(&self.fx);
        self.e.copy_from(&self.fu);
        self.sum_d.copy_from(&self.d);
        self.sum_e.copy_from(&self.e);
        for (c, weight) in [(0.5 * h, 2.0), (0.5 * h, 2.0), (h, 1.0)] {
            // x_{i+1} = x + c k_i
            self.xs.copy_from(x);
            self.xs.axpy(c, &self.kv, 1.0);
            self.stage(model);
            // D_{i+1} = F_x + c F_x D_i,  E_{i+1} = F_u + c F_x E_i
            self.td.copy_from(&self.fx);
            self.td.gemm(c, &self.fx, &self.d, 1.0);
            std::mem::swap(&mut self.d, &mut self.td);
            self.te.copy_from(&self.fu);
            self.te.gemm(c, &self.fx, &self.e, 1.0);
            std::mem::swap(&mut self.e, &mut self.te);
            self.sum_d.zip_apply(&self.d, |s, d| *s += weight * d);
            self.sum_e.zip_apply(&self.e, |s, e| *s += weight * e);
        }
        for i in 0..n {
            for j in 0..n {
                a[(i, j)] = h / 6.0 * self.sum_d[(i, j)] + if i == j { 1.0 } else { 0.0 };
            }
            for j in 0..self.m {
                bk[(i, j)] = h / 6.0 * self.sum_e[(i, j)];
            }
        }
    }

    /// `out = φ(x, u) + s`, where `control = (u, s)` or just `u`.
    pub(super) fn step(
        &mut self,
        model: &LearnedModel,
        x: &DVector<f64>,
        control: &DVector<f64>,
        h: f64,
        out: &mut DVector<f64>,
    ) {
        for j in 0..self.m {
            self.u[j] = control[j];
        }
        out.copy_from(x);
        let (u, b, nu) = (&self.u, &mut self.b, &mut self.nu);
        self.rk4.step(out, h, |x, d| model.dynamics(x, u, b, nu, d));
        for i in self.m..control.len() {
            out[i - self.m] += control[i];
        }
    }

    /// Writes `A = ∂φ/∂x` (`n × n`) and `B = ∂φ/∂(u, s)` (`n × len(control)`).
    pub(super) fn jacobians(
        &mut self,
        model: &LearnedModel,
        x: &DVector<f64>,
        control: &mut DVector<f64>,
        h: f64,
        a: &mut DMatrix<f64>,
        bk: &mut DMatrix<f64>,
    ) {
        let n = x.len();
        if model.system().analytic_jacobians().is_some() {
            self.chained_jacobians(model, x, control, h, a, bk);
            for j in self.m..control.len() {
                for i in 0..n {
                    bk[(i, j)] = if i == j - self.m { 1.0 } else { 0.0 };
                }
            }
            return;
        }
        self.finite_difference_jacobians(model, x, control, h, a, bk);
    }

    /// Central differences of the discrete step (models without analytic Jacobians).
    pub(super) fn finite_difference_jacobians(
        &mut self,
        model: &LearnedModel,
        x: &DVector<f64>,
        control: &mut DVector<f64>,
        h: f64,
        a: &mut DMatrix<f64>,
        bk: &mut DMatrix<f64>,
    ) {
        let n = x.len();
        let mut plus = std::mem::take(&mut self.plus);
        let mut minus = std::mem::take(&mut self.minus);
        let mut xt = std::mem::take(&mut self.xt);
        xt.copy_from(x);
        for j in 0..n {
            let e = CENTRAL_STEP * x[j].abs().max(1.0);
            xt[j] = x[j] + e;
            self.step(model, &xt, control, h, &mut plus);
            xt[j] = x[j] - e;
            self.step(model, &xt, control, h, &mut minus);
            xt[j] = x[j];
            for i in 0..n {
                a[(i, j)] = (plus[i] - minus[i]) / (2.0 * e);
            }
        }
        for j in 0..self.m {
            let uj = control[j];
            let e = CENTRAL_STEP * uj.abs().max(1.0);
            control[j] = uj + e;
            self.step(model, x, control, h, &mut plus);
            control[j] = uj - e;
            self.step(model, x, control, h, &mut minus);
            control[j] = uj;
            for i in 0..n {
                bk[(i, j)] = (plus[i] - minus[i]) / (2.0 * e);
            }
        }
        for j in self.m..control.len() {
            for i in 0..n {
                bk[(i, j)] = if i == j - self.m { 1.0 } else { 0.0 };
            }
        }
        self.plus = plus;
        self.minus = minus;
        self.xt = xt;
    }
}

#[cfg(test)]
mod tests {
    use std::sync::Arc;

    use super::*;
    use crate::numerics::Bounds;
    use crate::system::{AnalyticJacobians, ControlAffineSystem};

    /// A unicycle with input-dependent `B(x)` (so `∂B/∂x ≠ 0`) and analytic Jacobians.
    #[derive(Debug)]
    struct Skewed;

    impl AnalyticJacobians for Skewed {
        fn df_dx(&self, x: &DVector<f64>, out: &mut DMatrix<f64>) {
            out.fill(0.0);
            out[(0, 2)] = -x[3] * x[2].sin();
            out[(0, 3)] = x[2].cos();
            out[(1, 2)] = x[3] * x[2].cos();
            out[(1, 3)] = x[2].sin();
        }
        fn db_dx(&self, x: &DVector<f64>, k: usize, out: &mut DMatrix<f64>) {
            out.fill(0.0);
            if k == 3 {
                out[(2, 0)] = 0.2 * x[3];
            }
        }
    }

    impl ControlAffineSystem for Skewed {
        fn name(&self) -> &str {
            "skewed"
        }
        fn state_dim(&self) -> usize {
            4
        }
        fn input_dim(&self) -> usize {
            2
        }
        fn f(&self, x: &DVector<f64>, out: &mut DVector<f64>) {
            out[0] = x[3] * x[2].cos();
            out[1] = x[3] * x[2].sin();
            out[2] = 0.0;
            out[3] = 0.0;
        }
        fn b(&self, x: &DVector<f64>, out: &mut DMatrix<f64>) {
            out.fill(0.0);
            out[(2, 0)] = 1.0 + 0.1 * x[3] * x[3];
            out[(3, 1)] = 1.0;
        }
        fn state_bounds(&self) -> Bounds {
            Bounds::unbounded(4)
        }
        fn input_bounds(&self) -> Bounds {
            Bounds::unbounded(2)
        }
        fn position_coordinates(&self) -> [usize; 2] {
            [0, 1]
        }
        fn analytic_jacobians(&self) -> Option<&dyn AnalyticJacobians> {
            Some(self)
        }
    }

    /// The chained RK4 Jacobians equal central differences of the discrete step.
    #[test]
    fn chained_jacobians_match_finite_differences_of_the_step() {
        let model = LearnedModel::nominal(Arc::new(Skewed));
        let mut disc = Discretization::new(4, 2);
        let x = DVector::from_vec(vec![0.3, -0.2, 0.7, 1.4]);
        let mut u = DVector::from_vec(vec![2.0, -1.0]);
        let h = 0.1;
        let (mut a, mut b) = (DMatrix::zeros(4, 4), DMatrix::zeros(4, 2));
        let (mut a_fd, mut b_fd) = (DMatrix::zeros(4, 4), DMatrix::zeros(4, 2));
        disc.jacobians(&model, &x, &mut u, h, &mut a, &mut b);
        disc.finite_difference_jacobians(&model, &x, &mut u, h, &mut a_fd, &mut b_fd);
        assert!((&a - &a_fd).amax() < 1e-8, "A {a} vs {a_fd}");
        assert!((&b - &b_fd).amax() < 1e-8, "B {b} vs {b_fd}");
        assert!(
            (&a - DMatrix::identity(4, 4)).amax() > 1e-2,
            "a non-trivial A"
        );
    }

    /// A learned mean `ν(x) = (0.3 sin θ, 0.1 v²)` with its Jacobian.
    #[derive(Debug)]
    struct Lift;

    impl crate::learned::MatchedMean for Lift {
        fn state_dim(&self) -> usize {
            4
        }
        fn input_dim(&self) -> usize {
            2
        }
        fn mean(&self, x: &DVector<f64>, out: &mut DVector<f64>) {
            out[0] = 0.3 * x[2].sin();
            out[1] = 0.1 * x[3] * x[3];
        }
        fn mean_jacobian(&self, x: &DVector<f64>, out: &mut DMatrix<f64>) {
            out.fill(0.0);
            out[(0, 2)] = 0.3 * x[2].cos();
            out[(1, 3)] = 0.2 * x[3];
        }
    }

    /// The continuous model of the terminal equilibrium: `F` equals the model's `ẋ`, and
    /// `F_x`, `F_u` equal central differences of it (state-dependent `B`, learned mean).
    #[test]
    fn continuous_jacobians_match_finite_differences_of_the_model() {
        let model = LearnedModel::with_mean(Arc::new(Skewed), Arc::new(Lift));
        let mut disc = Discretization::new(4, 2);
        let x = DVector::from_vec(vec![0.3, -0.2, 0.7, 1.4]);
        let u = DVector::from_vec(vec![2.0, -1.0]);
        let (mut f, mut fx, mut fu) = (
            DVector::zeros(4),
            DMatrix::zeros(4, 4),
            DMatrix::zeros(4, 2),
        );
        disc.continuous(&model, &x, &u, &mut f, &mut fx, &mut fu);
        let xdot = |x: &DVector<f64>, u: &DVector<f64>| {
            let (mut b, mut nu, mut out) =
                (DMatrix::zeros(4, 2), DVector::zeros(2), DVector::zeros(4));
            model.dynamics(x, u, &mut b, &mut nu, &mut out);
            out
        };
        assert!((&f - xdot(&x, &u)).amax() < 1e-12);
        let e = 1e-6;
        for j in 0..4 {
            let (mut xp, mut xm) = (x.clone(), x.clone());
            xp[j] += e;
            xm[j] -= e;
            let fd = (xdot(&xp, &u) - xdot(&xm, &u)) / (2.0 * e);
            assert!((fd - fx.column(j)).amax() < 1e-7, "F_x column {j}");
        }
        for j in 0..2 {
            let (mut up, mut um) = (u.clone(), u.clone());
            up[j] += e;
            um[j] -= e;
            let fd = (xdot(&x, &up) - xdot(&x, &um)) / (2.0 * e);
            assert!((fd - fu.column(j)).amax() < 1e-7, "F_u column {j}");
        }
    }
}
