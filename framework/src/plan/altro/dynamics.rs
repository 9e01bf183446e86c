//! The RK4 discretisation `x_{k+1} = φ(x_k, u_k) (+ s_k)` of the learned model
//! `ẋ = f(x) + B(x)(u + ν(x))` (math.md §8.1), and its Jacobians `A_k = ∂φ/∂x`,
//! `B_k = ∂φ/∂u` by central differences of the discrete step. With the infeasible start the
//! control is `(u, s) ∈ ℝ^{m+n}` and the slack `s` adds directly to the next state, so its
//! block of `B_k` is the identity. Preallocated: no call allocates.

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
