//! The CCM tracking law on the learned model `f̄ = f + Bν` (theory.md §4.7).
//!
//! With the geodesic's tangents `γ_s(1)` at `x`, `γ_s(0)` at `x_d` and energy `E`:
//!
//! ```text
//! b = 2 B(x)ᵀ M(x) γ_s(1),
//! a = 2 γ_s(1)ᵀ M(x)(f̄(x) + B(x)u_d) − 2 γ_s(0)ᵀ M(x_d)(f̄(x_d) + B(x_d)u_d) + 2λE,
//! k = 0 if a ≤ 0,   k = −a b/‖b‖² otherwise   (min ‖k‖² s.t. bᵀk ≤ −a),
//! ```
//!
//! so that `Ė ≤ −2λE` for the learned model (`‖b‖²` is guarded by `10⁻⁸`, theory.md §9). With
//! input bounds the QP `min ‖k‖² s.t. bᵀk ≤ −a, u_min ≤ u_d + k ≤ u_max` is solved by
//! Clarabel and its status returned; when it is infeasible the closed form is clamped into
//! the bounds (the guarantee is void for that step, as with any saturation).
//!
//! The bound on `‖k‖` (theory.md §4.8) is in `feedback_bound.rs`.
//!
//! **With a curve that is not a geodesic** (a solve stopped by the control step's budget,
//! [`GeodesicStatus::Capped`](super::GeodesicStatus); also a poor-quality or fallback curve)
//! the law takes the curve's own end tangents and its energy `E_c ≥ E*` (`E*` the geodesic
//! energy). It stays well defined: `a` and `b` are finite (the descent keeps only finite
//! energies, the fallback is the straight line) and `‖b‖²` is guarded. What it imposes is
//! `2⟨γ_s(1), ẋ⟩_{M(x)} − 2⟨γ_s(0), ẋ_d⟩_{M(x_d)} ≤ −2λE_c` on the learned model. The first
//! variation of the energy of the curve along a variation `V` with `V(0) = ẋ_d`, `V(1) = ẋ`,
//!
//! ```text
//! δE_c[V] = 2⟨γ_s, V⟩_M |₀¹ − 2∫₀¹ ⟨∇_s γ_s, V⟩_M ds,
//! ```
//!
//! has an interior term that vanishes on a geodesic and, on any other curve, is zero for a
//! suitable choice of `V` between the end points. So after a time `dt` the geodesic energy
//! obeys `E*(t + dt) ≤ E_c(γ + dt·V) = (1 − 2λ dt) E_c(t) + o(dt)`: the step contracts the
//! true energy from the curve's energy, an upper bound, rather than from `E*(t)`. The rate
//! `Ė* ≤ −2λE*` that the tube certificate uses then holds up to the gap `E_c − E*`, which
//! the next solves close (the descent is monotone and continues from the kept curve); the
//! certificate does not bound that gap, as it does not bound the gap of a converged numerical
//! geodesic (theory.md §4.8). Capped steps are counted
//! ([`GeodesicStats::capped`](super::GeodesicStats)).

use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettingsBuilder, DefaultSolver, IPSolver, SolverStatus, SupportedConeT,
};
use nalgebra::{DMatrix, DVector};
use serde::{Deserialize, Serialize};

use super::geodesic::GeodesicSolver;
use crate::learned::LearnedModel;
use crate::numerics::Bounds;

/// Status of the bounded-input QP.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
#[non_exhaustive]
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
        let mut a = 2.0 * self.lambda * law_energy(geodesic);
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

    /// The feedback with input bounds `u_min ≤ u_d + k ≤ u_max` (the QP of theory.md §4.7).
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
        let status = solve_bounded_qp(&self.bvec, self.last_a, u_d, bounds, k);
        if status != QpStatus::Solved {
            for j in 0..m {
                k[j] = (u_d[j] + k[j]).clamp(bounds.lower[j], bounds.upper[j]) - u_d[j];
            }
        }
        status
    }
}

/// The energy the law's decrease condition uses: the proven upper bound of the curve's
/// energy ([`GeodesicSolver::energy_bound`]), or the quadrature when no bound was found (a
/// counted solve, [`GeodesicStats::unbounded`](super::GeodesicStats)).
pub(super) fn law_energy(geodesic: &GeodesicSolver) -> f64 {
    let bound = geodesic.energy_bound();
    if bound.is_finite() {
        bound
    } else {
        geodesic.energy()
    }
}

/// `min ‖k‖²` s.t. `bᵀk ≤ −a` (when `a > 0`) and `u_min − u_d ≤ k ≤ u_max − u_d` (finite
/// bounds only), by Clarabel; `k` holds the minimiser when solved and is left unchanged
/// otherwise.
fn solve_bounded_qp(
    bvec: &DVector<f64>,
    a: f64,
    u_d: &DVector<f64>,
    bounds: &Bounds,
    k: &mut DVector<f64>,
) -> QpStatus {
    let m = k.len();
    let mut rows = Vec::new();
    let mut cols = Vec::new();
    let mut vals = Vec::new();
    let mut rhs = Vec::new();
    if a > 0.0 {
        for j in 0..m {
            rows.push(0);
            cols.push(j);
            vals.push(bvec[j]);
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
    let p = CscMatrix::new_from_triplets(m, m, (0..m).collect(), (0..m).collect(), vec![2.0; m]);
    let q = vec![0.0; m];
    let cones = [SupportedConeT::NonnegativeConeT(rhs.len())];
    let settings = DefaultSettingsBuilder::default()
        .verbose(false)
        .build()
        .expect("static settings");
    match DefaultSolver::new(&p, &q, &a_mat, &rhs, &cones, settings) {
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
    }
}
