//! The CCM tracking law on the learned model `f̄ = f + Bν` (math.md §4.7) and the bound on
//! its feedback (math.md §4.8).
//!
//! With the geodesic's tangents `γ_s(1)` at `x`, `γ_s(0)` at `x_d` and energy `E`:
//!
//! ```text
//! b = 2 B(x)ᵀ M(x) γ_s(1),
//! a = 2 γ_s(1)ᵀ M(x)(f̄(x) + B(x)u_d) − 2 γ_s(0)ᵀ M(x_d)(f̄(x_d) + B(x_d)u_d) + 2λE,
//! k = 0 if a ≤ 0,   k = −a b/‖b‖² otherwise   (min ‖k‖² s.t. bᵀk ≤ −a),
//! ```
//!
//! so that `Ė ≤ −2λE` for the learned model (`‖b‖²` is guarded by `10⁻⁸`, math.md §9). With
//! input bounds the QP `min ‖k‖² s.t. bᵀk ≤ −a, u_min ≤ u_d + k ≤ u_max` is solved by
//! Clarabel and its status returned; when it is infeasible the closed form is clamped into
//! the bounds (the guarantee is void for that step, as with any saturation).
//!
//! Feedback bound (RobustMP `compute_CCM_PVTOL.m`), with `W = LᵀL`,
//! `F = −∂_{f̄}W + ĀW + WĀᵀ + 2λW`, `Ā = ∂f̄/∂x`:
//! `‖k‖ ≤ d̄ · max_x ½λ_max(L⁻ᵀFL⁻¹) / √λ⁺_min(L⁻ᵀBBᵀL⁻¹)`.

use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettingsBuilder, DefaultSolver, IPSolver, SolverStatus, SupportedConeT,
};
use nalgebra::{DMatrix, DVector};
use serde::{Deserialize, Serialize};

use super::dense::add_scaled;
use super::geodesic::GeodesicSolver;
use super::metric::Metric;
use super::sampling::Grid;
use crate::error::Result;
use crate::learned::LearnedModel;
use crate::numerics::Bounds;

/// Status of the bounded-input QP.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum QpStatus {
    /// The constraint was inactive (`a ≤ 0`) and `u_d` is within bounds: `k = 0`, no QP.
    Inactive,
    /// The closed form already satisfied the bounds: no QP needed.
    ClosedForm,
    /// Clarabel solved the QP.
    Solved,
    /// The decrease condition and the bounds cannot hold together; the clamped closed form
    /// was used.
    Infeasible,
    /// Clarabel failed otherwise; the clamped closed form was used.
    Failed,
}

/// The pointwise min-norm CCM law with its workspace.
#[derive(Debug, Clone)]
pub struct CcmLaw {
    model: LearnedModel,
    lambda: f64,
    b: DMatrix<f64>,
    nu: DVector<f64>,
    fx: DVector<f64>,
    fxd: DVector<f64>,
    bvec: DVector<f64>,
    last_a: f64,
}

impl CcmLaw {
    /// The law for `model` with contraction rate `lambda`.
    pub fn new(model: LearnedModel, lambda: f64) -> Self {
        let (n, m) = (model.system().state_dim(), model.system().input_dim());
        Self {
            model,
            lambda,
            b: DMatrix::zeros(n, m),
            nu: DVector::zeros(m),
            fx: DVector::zeros(n),
            fxd: DVector::zeros(n),
            bvec: DVector::zeros(m),
            last_a: 0.0,
        }
    }

    /// `a` of the last call (positive: the feedback was active).
    pub fn last_a(&self) -> f64 {
        self.last_a
    }

    /// Computes `a` and `b` for the solved `geodesic` (does not allocate).
    fn constraint(
        &mut self,
        geodesic: &GeodesicSolver,
        x: &DVector<f64>,
        x_d: &DVector<f64>,
        u_d: &DVector<f64>,
    ) -> f64 {
        self.model
            .dynamics(x_d, u_d, &mut self.b, &mut self.nu, &mut self.fxd);
        self.model
            .dynamics(x, u_d, &mut self.b, &mut self.nu, &mut self.fx);
        let (mu1, mu0) = (geodesic.covector_end(), geodesic.covector_start());
        let mut a = 2.0 * self.lambda * geodesic.energy();
        for i in 0..x.len() {
            a += 2.0 * mu1[i] * self.fx[i] - 2.0 * mu0[i] * self.fxd[i];
        }
        // b = 2 B(x)ᵀ μ(1), with B(x) left in self.b by the second dynamics call.
        for j in 0..self.bvec.len() {
            self.bvec[j] = 2.0 * (0..x.len()).map(|i| self.b[(i, j)] * mu1[i]).sum::<f64>();
        }
        self.last_a = a;
        a
    }

    /// The closed-form min-norm feedback `k` (into `k`, length `m`); does not allocate.
    pub fn min_norm(
        &mut self,
        geodesic: &GeodesicSolver,
        x: &DVector<f64>,
        x_d: &DVector<f64>,
        u_d: &DVector<f64>,
        k: &mut DVector<f64>,
    ) {
        let a = self.constraint(geodesic, x, x_d, u_d);
        let bb = self.bvec.norm_squared();
        if a <= 0.0 || !a.is_finite() || bb == 0.0 {
            k.fill(0.0);
            return;
        }
        let denom = if bb > 1e-8 { bb } else { bb + 1e-8 };
        k.copy_from(&self.bvec);
        *k *= -a / denom;
    }

    /// The feedback with input bounds `u_min ≤ u_d + k ≤ u_max` (the QP of math.md §4.7).
    pub fn bounded(
        &mut self,
        geodesic: &GeodesicSolver,
        x: &DVector<f64>,
        x_d: &DVector<f64>,
        u_d: &DVector<f64>,
        bounds: &Bounds,
        k: &mut DVector<f64>,
    ) -> QpStatus {
        self.min_norm(geodesic, x, x_d, u_d, k);
        let inside = |k: &DVector<f64>| {
            (0..k.len()).all(|j| {
                u_d[j] + k[j] >= bounds.lower[j] - 1e-12 && u_d[j] + k[j] <= bounds.upper[j] + 1e-12
            })
        };
        if inside(k) {
            return if self.last_a <= 0.0 {
                QpStatus::Inactive
            } else {
                QpStatus::ClosedForm
            };
        }
        let m = k.len();
        let a = self.last_a;
        let mut rows = Vec::new();
        let mut cols = Vec::new();
        let mut vals = Vec::new();
        let mut rhs = Vec::new();
        if a > 0.0 {
            for j in 0..m {
                rows.push(0);
                cols.push(j);
                vals.push(self.bvec[j]);
            }
            rhs.push(-a);
        }
        for j in 0..m {
            if bounds.upper[j].is_finite() {
                rows.push(rhs.len());
                cols.push(j);
                vals.push(1.0);
                rhs.push(bounds.upper[j] - u_d[j]);
            }
            if bounds.lower[j].is_finite() {
                rows.push(rhs.len());
                cols.push(j);
                vals.push(-1.0);
                rhs.push(u_d[j] - bounds.lower[j]);
            }
        }
        let a_mat = CscMatrix::new_from_triplets(rhs.len(), m, rows, cols, vals);
        let p =
            CscMatrix::new_from_triplets(m, m, (0..m).collect(), (0..m).collect(), vec![2.0; m]);
        let q = vec![0.0; m];
        let cones = [SupportedConeT::NonnegativeConeT(rhs.len())];
        let settings = DefaultSettingsBuilder::default()
            .verbose(false)
            .build()
            .expect("static settings");
        let status = match DefaultSolver::new(&p, &q, &a_mat, &rhs, &cones, settings) {
            Ok(mut solver) => {
                solver.solve();
                match solver.solution.status {
                    SolverStatus::Solved | SolverStatus::AlmostSolved => {
                        k.copy_from_slice(&solver.solution.x);
                        QpStatus::Solved
                    }
                    SolverStatus::PrimalInfeasible | SolverStatus::AlmostPrimalInfeasible => {
                        QpStatus::Infeasible
                    }
                    _ => QpStatus::Failed,
                }
            }
            Err(_) => QpStatus::Failed,
        };
        if status != QpStatus::Solved {
            for j in 0..m {
                k[j] = (u_d[j] + k[j]).clamp(bounds.lower[j], bounds.upper[j]) - u_d[j];
            }
        }
        status
    }
}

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

/// The feedback bound of math.md §4.8 per unit Riemannian distance, maximised over the grid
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
