//! Sampled-state SDP synthesis of the dual metric with Clarabel (theory.md §4.2–4.3).
//!
//! Decision variables: the coefficients `W_k` of `W(x) = Σ_k φ_k(x) W_k` and the bounds
//! `w̲, w̄`. For every sample `x_s` of the box
//!
//! ```text
//! −B⊥ᵀ(−Σ_i f_i ∂_i W + A W + W Aᵀ + 2λ W)B⊥ − ε w̲ I ⪰ 0      (C1, with margin ε w̲)
//! W(x_s) − w̲ I ⪰ 0,   w̄ I − W(x_s) ⪰ 0,   w̲ ≥ 1,   [w̄ ≤ c·w̲]   (bounds, condition cap)
//! ```
//!
//! minimising `w̄` (so, with `w̲ ≥ 1` fixing the scale, the condition number bound).
//!
//! The margin is `ε w̲` rather than a fixed `ε`: the constraints are then homogeneous in
//! `(W, w̲, w̄)`, so the margin cannot be made negligible by scaling `W` up (which a condition
//! cap otherwise invites: with a cap the SDP inflates `w̲` to ~40 and a fixed `ε` is lost
//! between the samples). With the usual `w̲ ≈ 1` the two coincide.
//!
//! **Killing condition (C2).** How it is imposed depends on how `B` varies over the samples
//! (`synthesis_layout.rs`). With a constant `B`, or a constant annihilator `B⊥` (the range
//! of `B(x)` does not move, as for the cart-pole's `B(θ)`), each `W_k` is written in the
//! orthonormal frame `Q = [B⊥ B̃]` as `W_k = Q Y_k Qᵀ`; for a basis function that depends on a
//! coordinate `B` moves, the block `B⊥ᵀ W_k B⊥ = (Y_k)_{⊥⊥}` is not a variable (it is zero),
//! so `W⊥` does not depend on those coordinates and C2 holds exactly (theory.md §4.2). With a
//! varying `B⊥(x)`, every `W_k` is free and C2,
//! `B⊥ᵀ(∂_{b_j}W − (∂b_j/∂x)W − W(∂b_j/∂x)ᵀ)B⊥ = 0`, is one matrix equality (Clarabel's
//! zero cone) per sample and input column, with C1 using `B⊥(x_s)`: it then holds at the
//! samples only (theory.md §4.9).
//!
//! **Clarabel form.** See `sdp_form.rs` (theory.md §4.3).
//!
//! After solving, the bounds stored in the metric are *measured* on a grid four times denser
//! than the samples (inflated by 0.5 %): sampled LMIs certify nothing between samples, and
//! [`super::verify`] re-checks everything on a denser grid and random states. The solver
//! status is a value ([`SynthesisStatus`]); infeasibility is a result, not an error.

use std::time::Instant;

use clarabel::algebra::CscMatrix;
use clarabel::solver::{DefaultSettingsBuilder, DefaultSolver, IPSolver, SolverStatus};
use nalgebra::{DMatrix, DVector};
use serde::{Deserialize, Serialize};

use super::basis::Basis;
use super::metric::Metric;
use super::sampling::Grid;
use super::sdp_form::{SdpForm, svec_index};
use super::search::eigen_extremes;
use super::synthesis_layout::{InputFrame, Layout};
use crate::error::{Error, Result};
use crate::numerics::Bounds;
use crate::system::ControlAffineSystem;

/// Settings of one SDP solve.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SynthesisSettings {
    /// Contraction rate `λ > 0`.
    pub lambda: f64,
    /// Margin `ε > 0` of C1, relative to `w̲` (RobustMP: 0.05 absolute).
    pub epsilon: f64,
    /// Optional cap `c` on the condition number: `w̄ ≤ c·w̲`.
    pub condition_cap: Option<f64>,
    /// Samples per state coordinate (see [`Grid`]).
    pub points: Vec<usize>,
    /// Clarabel's iteration limit.
    pub max_iterations: u32,
    /// Weight `η` of the smoothing term `½η Σ_k ‖W_k‖_F²` added to the objective `w̄`
    /// (RobustMP adds `10⁻⁴‖coeffs‖₁`); smoother coefficients keep C1 between the samples.
    pub regularization: f64,
}

impl SynthesisSettings {
    /// Default samples: `per_basis_coordinate` points in each coordinate `W` depends on,
    /// `other` points in every other bounded coordinate (2 suffices where C1 is affine in
    /// the coordinate, e.g. the quadrotor's `v_z, φ̇`: an LMI affine in each such coordinate
    /// holds on a box iff it holds at its corners), one point in unbounded ones.
    pub fn default_points(
        basis: &Basis,
        domain: &Bounds,
        per_basis_coordinate: usize,
        other: usize,
    ) -> Vec<usize> {
        let coords = basis.coordinates();
        (0..domain.dim())
            .map(|i| {
                if coords.contains(&i) {
                    per_basis_coordinate
                } else if domain.lower[i].is_finite() && domain.upper[i].is_finite() {
                    other
                } else {
                    1
                }
            })
            .collect()
    }
}

/// Outcome of the SDP.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
#[non_exhaustive]
pub enum SynthesisStatus {
    /// Solved (to full or reduced accuracy): a metric was produced.
    Solved,
    /// The constraints cannot be met at this `λ`, `ε`, condition cap and basis.
    Infeasible,
    /// The solver stopped without an answer (iterations, numerical trouble).
    Failed,
}

/// The result of [`synthesize`].
#[derive(Debug, Clone)]
pub struct Synthesis {
    /// What happened.
    pub status: SynthesisStatus,
    /// Clarabel's own status.
    pub solver_status: String,
    /// The metric, when solved.
    pub metric: Option<Metric>,
    /// The settings used.
    pub settings: SynthesisSettings,
    /// `(w̲, w̄)` of the SDP solution (at the samples).
    pub sdp_bounds: (f64, f64),
    /// Number of sampled states of C1.
    pub samples: usize,
    /// Number of decision variables.
    pub variables: usize,
    /// Interior-point iterations.
    pub iterations: u32,
    /// Wall-clock seconds (build + solve).
    pub seconds: f64,
    /// How the Killing condition C2 was imposed: `parametrised_constant_b`,
    /// `parametrised_constant_annihilator` (exact, theory.md §4.2) or `sampled_equalities`
    /// (at the samples only, theory.md §4.9).
    pub killing: &'static str,
    /// Whether `∂f/∂x` and `∂B/∂x` were the system's analytic ones or central differences
    /// (no [`crate::AnalyticJacobians`]).
    pub jacobians: &'static str,
}

impl Synthesis {
    /// A JSON record for the metric file's `synthesis` field.
    pub fn record(&self) -> serde_json::Value {
        serde_json::json!({
            "status": self.status,
            "solver_status": self.solver_status,
            "lambda": self.settings.lambda,
            "epsilon": self.settings.epsilon,
            "condition_cap": self.settings.condition_cap,
            "regularization": self.settings.regularization,
            "points": self.settings.points,
            "samples": self.samples,
            "variables": self.variables,
            "iterations": self.iterations,
            "seconds": self.seconds,
            "sdp_w_lower": self.sdp_bounds.0,
            "sdp_w_upper": self.sdp_bounds.1,
            "killing": self.killing,
            "jacobians": self.jacobians,
        })
    }
}

/// Solves the SDP for `system` over `domain` with the given basis and settings.
pub fn synthesize(
    system: &dyn ControlAffineSystem,
    basis: &Basis,
    domain: &Bounds,
    settings: &SynthesisSettings,
) -> Result<Synthesis> {
    let start = Instant::now();
    validate(system, basis, domain, settings)?;
    let n = system.state_dim();
    let coords = basis.coordinates();
    let grid = Grid::new(domain, &settings.points)?;
    let bound_points: Vec<usize> = (0..n)
        .map(|i| {
            if coords.contains(&i) {
                settings.points[i]
            } else {
                1
            }
        })
        .collect();
    let bound_grid = Grid::new(domain, &bound_points)?;
    let layout = Layout::new(system, basis, &grid);
    let mut eval = BasisEval::new(basis);
    let mut form = SdpForm::default();
    add_scale_rows(&mut form, &layout, settings);
    add_c1(&mut form, system, &layout, &mut eval, &grid, settings);
    if layout.frame == InputFrame::Varying {
        add_killing(&mut form, system, &layout, &mut eval, &grid);
    }
    add_bounds(&mut form, &layout, &mut eval, &bound_grid);
    let sol = solve(form, &layout, settings)?;
    let status = match sol.status {
        SolverStatus::Solved | SolverStatus::AlmostSolved => SynthesisStatus::Solved,
        SolverStatus::PrimalInfeasible | SolverStatus::AlmostPrimalInfeasible => {
            SynthesisStatus::Infeasible
        }
        _ => SynthesisStatus::Failed,
    };
    let sdp_bounds = (sol.x[layout.w_lo()], sol.x[layout.w_up()]);
    let metric = if status == SynthesisStatus::Solved {
        Some(remeasured_metric(
            system,
            basis,
            domain,
            settings.lambda,
            &layout,
            &sol.x,
            &bound_points,
            sdp_bounds,
        )?)
    } else {
        None
    };
    Ok(Synthesis {
        status,
        solver_status: format!("{:?}", sol.status),
        metric,
        settings: settings.clone(),
        sdp_bounds,
        samples: grid.len(),
        variables: layout.variables(),
        iterations: sol.iterations,
        seconds: start.elapsed().as_secs_f64(),
        killing: layout.killing_method(),
        jacobians: if system.analytic_jacobians().is_some() {
            "analytic"
        } else {
            "central_differences"
        },
    })
}

/// The range checks of [`synthesize`], in one place: the box's dimension, `λ, ε > 0`, a cap
/// `≥ 1`, basis coordinates inside the state, `m < n`.
fn validate(
    system: &dyn ControlAffineSystem,
    basis: &Basis,
    domain: &Bounds,
    settings: &SynthesisSettings,
) -> Result<()> {
    let (n, m) = (system.state_dim(), system.input_dim());
    if domain.dim() != n {
        return Err(Error::Dimension {
            what: "synthesis box".into(),
            expected: n,
            got: domain.dim(),
        });
    }
    if !(settings.lambda > 0.0 && settings.epsilon > 0.0) {
        return Err(Error::setting(
            "lambda/epsilon",
            format!(
                "need λ > 0 and ε > 0, got {}, {}",
                settings.lambda, settings.epsilon
            ),
        ));
    }
    if let Some(c) = settings.condition_cap
        && !(c >= 1.0)
    {
        return Err(Error::setting(
            "condition_cap",
            format!("need a cap ≥ 1, got {c}"),
        ));
    }
    if let Some(&i) = basis.coordinates().iter().find(|&&i| i >= n) {
        return Err(Error::setting(
            "basis",
            format!("coordinate {i} out of range for state dimension {n}"),
        ));
    }
    if m >= n {
        return Err(Error::setting(
            "system",
            format!(
                "`{}` has m = {m} ≥ n = {n} inputs: C1 has no unactuated direction to impose",
                system.name()
            ),
        ));
    }
    Ok(())
}

/// `φ_k(x)` and `∂φ_k/∂z_j` of the basis at a state, with their buffers.
struct BasisEval<'a> {
    basis: &'a Basis,
    coords: Vec<usize>,
    exps: Vec<u32>,
    powers: Vec<f64>,
    z: Vec<f64>,
    /// `φ_k`.
    phi: Vec<f64>,
    /// `∂φ_k/∂z_j` at `k·np + j` (`z` the basis coordinates).
    dphi: Vec<f64>,
}

impl<'a> BasisEval<'a> {
    fn new(basis: &'a Basis) -> Self {
        let coords = basis.coordinates();
        let np = coords.len();
        Self {
            basis,
            exps: basis.exponents(),
            powers: vec![0.0; basis.scratch_len()],
            z: vec![0.0; np],
            phi: vec![0.0; basis.len()],
            dphi: vec![0.0; basis.len() * np.max(1)],
            coords,
        }
    }

    fn at(&mut self, x: &DVector<f64>) {
        for (j, &i) in self.coords.iter().enumerate() {
            self.z[j] = x[i];
        }
        self.basis.eval(
            &self.z,
            &self.exps,
            &mut self.powers,
            &mut self.phi,
            &mut self.dphi,
        );
    }

    /// `∂_v φ_k = Σ_j v_{coords[j]} ∂φ_k/∂z_j`, the derivative along the vector field `v`.
    fn along(&self, k: usize, v: impl Fn(usize) -> f64) -> f64 {
        let np = self.coords.len();
        (0..np)
            .map(|j| v(self.coords[j]) * self.dphi[k * np + j])
            .sum()
    }
}

/// `w̲ ≥ 1` and, with a cap `c`, `c·w̲ − w̄ ≥ 0` (nonnegative rows).
fn add_scale_rows(form: &mut SdpForm, layout: &Layout, settings: &SynthesisSettings) {
    // w̲ ≥ 1  ⇔  s = −1 − (−w̲) ≥ 0.
    form.push(0, layout.w_lo(), -1.0);
    let mut b = vec![-1.0];
    if let Some(cap) = settings.condition_cap {
        form.push(1, layout.w_lo(), -cap);
        form.push(1, layout.w_up(), 1.0);
        b.push(0.0);
    }
    form.close_nonnegative(&b);
}

/// C1 at every sample: `−B⊥ᵀ(−∂_f W + AW + WAᵀ + 2λW)B⊥ − ε w̲ I ⪰ 0`, with `B⊥ = B⊥(x_s)`.
fn add_c1(
    form: &mut SdpForm,
    system: &dyn ControlAffineSystem,
    layout: &Layout,
    eval: &mut BasisEval,
    grid: &Grid,
    settings: &SynthesisSettings,
) {
    let n = system.state_dim();
    let p = layout.p;
    let (mut x, mut f, mut a) = (DVector::zeros(n), DVector::zeros(n), DMatrix::zeros(n, n));
    let lambda = settings.lambda;
    let mut b_perp = layout.b_perp_at(system, &x);
    let mut contrib = projected(&layout.unit, &b_perp);
    for s in 0..grid.len() {
        grid.state(s, &mut x);
        if layout.frame == InputFrame::Varying {
            b_perp = layout.b_perp_at(system, &x);
            contrib = projected(&layout.unit, &b_perp);
        }
        eval.at(&x);
        system.f(&x, &mut f);
        system.df_dx(&x, &mut a);
        let lie: Vec<f64> = (0..eval.phi.len())
            .map(|k| eval.along(k, |i| f[i]))
            .collect();
        let sym: Vec<DMatrix<f64>> = layout
            .unit
            .iter()
            .map(|u| {
                let h = b_perp.transpose() * &a * u * &b_perp;
                &h + h.transpose()
            })
            .collect();
        let row = form.row();
        for (v, &(k, pi)) in layout.vars.iter().enumerate() {
            if eval.phi[k] == 0.0 && lie[k] == 0.0 {
                continue;
            }
            let g = eval.phi[k] * (&sym[pi] + 2.0 * lambda * &contrib[pi]) - lie[k] * &contrib[pi];
            form.push_svec(&g, 1.0, row, v);
        }
        // Margin ε·w̲ (scale-invariant): s = −Σ x_v G_v − ε w̲ I, so A_{:,w̲} = +ε svec(I).
        for i in 0..p {
            form.push(row + svec_index(i, i), layout.w_lo(), settings.epsilon);
        }
        form.close_psd(p);
    }
}

/// `B⊥ᵀ U B⊥` for every unit matrix `U`.
fn projected(unit: &[DMatrix<f64>], b_perp: &DMatrix<f64>) -> Vec<DMatrix<f64>> {
    unit.iter()
        .map(|u| b_perp.transpose() * u * b_perp)
        .collect()
}

/// C2 at every sample, for every input column `j` (theory.md §4.9):
/// `B⊥ᵀ(∂_{b_j}W − (∂b_j/∂x)W − W(∂b_j/∂x)ᵀ)B⊥ = 0`, with `B⊥ = B⊥(x_s)`.
fn add_killing(
    form: &mut SdpForm,
    system: &dyn ControlAffineSystem,
    layout: &Layout,
    eval: &mut BasisEval,
    grid: &Grid,
) {
    let (n, m) = (system.state_dim(), system.input_dim());
    let p = layout.p;
    let (mut x, mut b, mut db) = (
        DVector::zeros(n),
        DMatrix::zeros(n, m),
        DMatrix::zeros(n, m),
    );
    for s in 0..grid.len() {
        grid.state(s, &mut x);
        eval.at(&x);
        system.b(&x, &mut b);
        let b_perp = layout.b_perp_at(system, &x);
        let jac = input_column_jacobians(system, &x, &mut db);
        for (j, d) in jac.iter().enumerate() {
            let row = form.row();
            for (v, &(k, pi)) in layout.vars.iter().enumerate() {
                let along = eval.along(k, |i| b[(i, j)]);
                let du = d * &layout.unit[pi];
                let g = along * &layout.unit[pi] - eval.phi[k] * (&du + du.transpose());
                form.push_svec(&(b_perp.transpose() * g * &b_perp), 1.0, row, v);
            }
            form.close_zero(p * (p + 1) / 2);
        }
    }
}

/// `∂b_j/∂x` (`n × n`, column i is `∂b_j/∂x_i`) for every input column `j`.
pub(super) fn input_column_jacobians(
    system: &dyn ControlAffineSystem,
    x: &DVector<f64>,
    db: &mut DMatrix<f64>,
) -> Vec<DMatrix<f64>> {
    let (n, m) = (system.state_dim(), system.input_dim());
    let mut out = vec![DMatrix::zeros(n, n); m];
    for i in 0..n {
        system.db_dx(x, i, db);
        for (j, d) in out.iter_mut().enumerate() {
            d.set_column(i, &db.column(j));
        }
    }
    out
}

/// `W(x_s) − w̲ I ⪰ 0` and `w̄ I − W(x_s) ⪰ 0` at every sample of the coordinates `W`
/// depends on.
fn add_bounds(form: &mut SdpForm, layout: &Layout, eval: &mut BasisEval, grid: &Grid) {
    let n = layout.unit.first().map_or(0, |u| u.nrows());
    let identity = DMatrix::<f64>::identity(n, n);
    let mut x = DVector::zeros(n);
    for s in 0..grid.len() {
        grid.state(s, &mut x);
        eval.at(&x);
        for sign in [-1.0, 1.0] {
            // sign −1: s = Σ φ_k S_v − w̲ I; sign +1: s = w̄ I − Σ φ_k S_v.
            let row = form.row();
            for (v, &(k, pi)) in layout.vars.iter().enumerate() {
                if eval.phi[k] != 0.0 {
                    form.push_svec(&(eval.phi[k] * &layout.unit[pi]), sign, row, v);
                }
            }
            let col = if sign < 0.0 {
                layout.w_lo()
            } else {
                layout.w_up()
            };
            form.push_svec(&identity, -sign, row, col);
            form.close_psd(n);
        }
    }
}

/// Runs Clarabel on the assembled form: objective `w̄ + ½η Σ_k ‖W_k‖_F²`.
fn solve(
    form: SdpForm,
    layout: &Layout,
    settings: &SynthesisSettings,
) -> Result<clarabel::solver::DefaultSolution<f64>> {
    let nv = layout.variables();
    let (a_mat, bvec, cones) = form.finish(nv);
    let reg = settings.regularization.max(0.0);
    let p_mat = if reg > 0.0 {
        let d: Vec<usize> = (0..layout.vars.len()).collect();
        // Off-diagonal unit entries count twice in the Frobenius norm (Q is orthonormal).
        let vals: Vec<f64> = layout
            .vars
            .iter()
            .map(|&(_, pi)| {
                let (r, c) = layout.pairs[pi];
                if r == c { reg } else { 2.0 * reg }
            })
            .collect();
        CscMatrix::new_from_triplets(nv, nv, d.clone(), d, vals)
    } else {
        CscMatrix::zeros((nv, nv))
    };
    let mut q = vec![0.0; nv];
    q[layout.w_up()] = 1.0;
    let solver_settings = DefaultSettingsBuilder::default()
        .verbose(false)
        .max_iter(settings.max_iterations)
        .build()
        .map_err(|e| Error::setting("max_iterations", format!("{e:?}")))?;
    // Clarabel's PSD cones call OpenBLAS: one thread unless the user asks for more.
    crate::numerics::lapack::single_threaded_unless_asked();
    let mut solver = DefaultSolver::new(&p_mat, &q, &a_mat, &bvec, &cones, solver_settings)
        .map_err(|e| Error::setting("synthesis", format!("the SDP could not be set up: {e:?}")))?;
    solver.solve();
    Ok(solver.solution)
}

/// The metric of the solution, its bounds measured on a grid four times denser than the
/// bound samples and inflated by 0.5 % (the SDP's own bounds if that measurement is not
/// positive).
#[allow(clippy::too_many_arguments)]
fn remeasured_metric(
    system: &dyn ControlAffineSystem,
    basis: &Basis,
    domain: &Bounds,
    lambda: f64,
    layout: &Layout,
    x: &[f64],
    bound_points: &[usize],
    sdp_bounds: (f64, f64),
) -> Result<Metric> {
    let n = system.state_dim();
    let mut coefficients = vec![DMatrix::zeros(n, n); basis.len()];
    for (v, &(k, pi)) in layout.vars.iter().enumerate() {
        coefficients[k] += x[v] * &layout.unit[pi];
    }
    for w in &mut coefficients {
        let sym = 0.5 * (&*w + w.transpose());
        *w = sym;
    }
    let draft = Metric::new(
        system.name(),
        basis.clone(),
        coefficients,
        lambda,
        (1.0, 1.0),
        domain.clone(),
    )?;
    let dense: Vec<usize> = bound_points
        .iter()
        .map(|&k| if k > 1 { 4 * (k - 1) + 1 } else { 1 })
        .collect();
    let (lo, hi) = eigen_extremes(&draft, &Grid::new(domain, &dense)?);
    if lo > 0.0 {
        draft.with_w_bounds(lo / 1.005, hi * 1.005)
    } else {
        draft.with_w_bounds(
            sdp_bounds.0.max(1e-12),
            sdp_bounds.1.max(sdp_bounds.0.max(1e-12)),
        )
    }
}
