//! The augmented-Lagrangian outer loop of ALTRO (theory.md §8.1) and the solver's buffers.
//!
//! `L_A = J + Σ_k [λ_kᵀ c_k + ½ c_kᵀ I_{μ,k} c_k]` is minimised by iLQR (see `ilqr.rs`) for
//! fixed `(λ, μ)`; then `λ_i ← max(0, λ_i + μ_i c_i)` (inequalities), `λ_i ← λ_i + μ_i c_i`
//! (equalities), clamped to `|λ| ≤ λ_max`, and `μ ← min(φ μ, μ_max)`, until the largest
//! violation is below the constraint tolerance. Every buffer is sized once for the largest
//! horizon seen; a solve allocates nothing after its first call at that size.

use std::sync::Arc;
use std::time::Instant;

use nalgebra::{DMatrix, DVector};
use serde::{Deserialize, Serialize};

use super::constraints::{ConstraintSet, Terminal};
use super::dynamics::Discretization;
use super::equilibrium::RestTerm;
use super::settings::AltroSettings;
use crate::learned::LearnedModel;
use crate::plan::observer::{PlanEvent, PlanObserver, notify};

/// How an ALTRO solve ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
#[non_exhaustive]
pub enum AltroStatus {
    /// Every constraint within tolerance and the inner loop converged.
    Solved,
    /// Outer, total-iteration or time limit reached with constraints still violated.
    MaxIterations,
    /// The backward pass or line search could not make progress (regularisation at its cap).
    Stalled,
}

/// Statistics of one solve.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct AltroOutcome {
    /// How it ended.
    pub status: AltroStatus,
    /// The objective `J` (without the augmented-Lagrangian terms).
    pub cost: f64,
    /// Largest constraint violation (`max(c, 0)` or `|c|`).
    pub violation: f64,
    /// Inner (iLQR) iterations.
    pub iterations: usize,
    /// Outer (augmented-Lagrangian) iterations.
    pub outer_iterations: usize,
    /// Wall-clock time (s).
    pub solve_time: f64,
}

/// How the first trajectory is made.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Initialization {
    /// Roll out the trim input from `x₀`.
    Trim,
    /// The straight line from `x₀` to the goal state, made dynamically consistent by slack
    /// controls (the infeasible start).
    StraightLine,
}

/// One two-point problem for [`Altro::solve`].
#[derive(Clone)]
pub struct SolveRequest<'a> {
    /// Initial state (fixed).
    pub x0: &'a DVector<f64>,
    /// What the final state must satisfy.
    pub terminal: &'a Terminal,
    /// Number of intervals `N` (knots `0..=N`).
    pub intervals: usize,
    /// Step `h` (s).
    pub time_step: f64,
    /// Obstacle inflation `ρ(t_k) + r_vehicle` at each knot (the safety margin is added).
    pub inflation: &'a dyn Fn(usize) -> f64,
    /// Initial trajectory.
    pub initialization: Initialization,
    /// Stop after this instant.
    pub deadline: Option<Instant>,
    /// End at rest: the terminal input `u_N` becomes a decision variable within the input
    /// bounds, with the terminal equality `f(x_N) + B(x_N)(u_N + ν(x_N)) = 0` on the model's
    /// `ẋ` (theory.md §8.4; [`Altro::terminal_input`] returns `u_N`).
    pub end_at_rest: bool,
}

/// The ALTRO solver: the model, the constraints, the settings and every buffer.
#[derive(Debug)]
pub struct Altro {
    pub(super) model: LearnedModel,
    pub(super) constraints: ConstraintSet,
    pub(super) settings: AltroSettings,
    pub(super) n: usize,
    pub(super) m: usize,
    /// Control dimension of the current solve (`m`, or `m + n` with slacks).
    pub(super) mc: usize,
    pub(super) intervals: usize,
    pub(super) h: f64,
    pub(super) x_ref: DVector<f64>,
    pub(super) u_ref: DVector<f64>,
    pub(super) terminal_target: DVector<f64>,
    pub(super) terminal_rows: Vec<usize>,
    pub(super) inflation: Vec<f64>,
    /// `w_{k,i}`: how far each state bound lies outside the constraint set's at knot `k`
    /// (`(N+1) × n`, row `k` at `k n`; zero unless [`Altro::solve_widened`]).
    pub(super) widening: Vec<f64>,
    pub(super) x: Vec<DVector<f64>>,
    pub(super) u: Vec<DVector<f64>>,
    pub(super) x_new: Vec<DVector<f64>>,
    pub(super) u_new: Vec<DVector<f64>>,
    pub(super) a: Vec<DMatrix<f64>>,
    pub(super) b: Vec<DMatrix<f64>>,
    pub(super) gain: Vec<DMatrix<f64>>,
    pub(super) feedforward: Vec<DVector<f64>>,
    /// Duals and penalties: state constraints (`(N+1) × p_x`), control constraints
    /// (`N × p_u`), terminal rows.
    pub(super) lam_x: Vec<f64>,
    pub(super) pen_x: Vec<f64>,
    pub(super) lam_u: Vec<f64>,
    pub(super) pen_u: Vec<f64>,
    pub(super) lam_t: Vec<f64>,
    pub(super) pen_t: Vec<f64>,
    pub(super) disc: Discretization,
    pub(super) ws: super::ilqr::Workspace,
    /// Whether the current solve ends at rest, and its terminal input's buffers.
    pub(super) end_at_rest: bool,
    pub(super) rest: RestTerm,
    observers: Vec<Arc<dyn PlanObserver>>,
}

impl Altro {
    /// A solver for `model` under `constraints`.
    pub fn new(model: LearnedModel, constraints: ConstraintSet, settings: AltroSettings) -> Self {
        let n = model.system().state_dim();
        let m = model.system().input_dim();
        let u_ref = model.system().trim_input();
        Self {
            disc: Discretization::new(n, m),
            ws: super::ilqr::Workspace::new(n, m),
            model,
            constraints,
            settings,
            n,
            m,
            mc: m,
            intervals: 0,
            h: 0.0,
            x_ref: DVector::zeros(n),
            u_ref,
            terminal_target: DVector::zeros(n),
            terminal_rows: Vec::new(),
            inflation: Vec::new(),
            widening: Vec::new(),
            x: Vec::new(),
            u: Vec::new(),
            x_new: Vec::new(),
            u_new: Vec::new(),
            a: Vec::new(),
            b: Vec::new(),
            gain: Vec::new(),
            feedforward: Vec::new(),
            lam_x: Vec::new(),
            pen_x: Vec::new(),
            lam_u: Vec::new(),
            pen_u: Vec::new(),
            lam_t: Vec::new(),
            pen_t: Vec::new(),
            end_at_rest: false,
            rest: RestTerm::new(n, m),
            observers: Vec::new(),
        }
    }

    /// Reports each outer iteration to `observer` as well.
    pub fn add_observer(&mut self, observer: Arc<dyn PlanObserver>) {
        self.observers.push(observer);
    }

    /// The settings.
    pub fn settings(&self) -> &AltroSettings {
        &self.settings
    }

    /// The learned model.
    pub fn model(&self) -> &LearnedModel {
        &self.model
    }

    /// The states `x_0..x_N` of the last solve.
    pub fn states(&self) -> &[DVector<f64>] {
        &self.x[..=self.intervals]
    }

    /// The controls `u_0..u_{N−1}` of the last solve (with the slack part, if any, last).
    pub fn controls(&self) -> &[DVector<f64>] {
        &self.u[..self.intervals]
    }

    /// The terminal input `u_N` of the last solve when it ended at rest
    /// ([`SolveRequest::end_at_rest`]): the input to hold after the end.
    pub fn terminal_input(&self) -> Option<&DVector<f64>> {
        self.end_at_rest.then_some(&self.rest.u)
    }

    /// `w_{k,·}`: the widening of each state bound at knot `k`.
    pub(super) fn widening_at(&self, k: usize) -> &[f64] {
        &self.widening[k * self.n..(k + 1) * self.n]
    }

    /// Number of physical inputs `m`.
    pub fn input_dim(&self) -> usize {
        self.m
    }

    /// Number of control constraints per knot of the current solve.
    pub(super) fn control_len(&self) -> usize {
        self.constraints.input_len() + (self.mc - self.m)
    }

    fn resize(&mut self, intervals: usize, mc: usize) {
        let (n, knots) = (self.n, intervals + 1);
        if mc != self.mc || self.x.len() < knots {
            let cap = knots.max(self.x.len());
            self.x = vec![DVector::zeros(n); cap];
            self.x_new = vec![DVector::zeros(n); cap];
            self.u = vec![DVector::zeros(mc); cap];
            self.u_new = vec![DVector::zeros(mc); cap];
            self.a = vec![DMatrix::zeros(n, n); cap];
            self.b = vec![DMatrix::zeros(n, mc); cap];
            self.gain = vec![DMatrix::zeros(mc, n); cap];
            self.feedforward = vec![DVector::zeros(mc); cap];
            self.inflation = vec![0.0; cap];
            self.widening = vec![0.0; cap * n];
            self.mc = mc;
            self.ws = super::ilqr::Workspace::new(n, mc);
        }
        let cap = self.x.len();
        let px = self.constraints.state_len();
        let pu = self.control_len();
        self.lam_x.resize(cap * px, 0.0);
        self.pen_x.resize(cap * px, 0.0);
        self.lam_u.resize(cap * pu, 0.0);
        self.pen_u.resize(cap * pu, 0.0);
        self.intervals = intervals;
    }

    /// Solves one problem; the trajectory is then in [`Altro::states`] and
    /// [`Altro::controls`] (and [`Altro::terminal_input`] when it ends at rest).
    pub fn solve(&mut self, req: &SolveRequest<'_>) -> AltroOutcome {
        self.solve_widened(req, &|_, _| 0.0)
    }

    /// [`Altro::solve`] with the state bounds of knot `k` widened by `widening(k, i) ≥ 0` in
    /// coordinate `i` (`l_i − w ≤ x_i ≤ u_i + w`): a decaying tube's looser bounds later in
    /// the plan (theory.md §8.3), the constraint set holding the tightest.
    pub fn solve_widened(
        &mut self,
        req: &SolveRequest<'_>,
        widening: &dyn Fn(usize, usize) -> f64,
    ) -> AltroOutcome {
        let start = Instant::now();
        self.prepare(req);
        let n = self.n;
        for k in 0..=self.intervals {
            for i in 0..n {
                self.widening[k * n + i] = widening(k, i);
            }
        }
        let mut iterations = 0;
        let mut status = AltroStatus::MaxIterations;
        let mut outer = 0;
        while outer < self.settings.iterations_outer {
            outer += 1;
            let budget = self.settings.iterations.saturating_sub(iterations);
            let inner = self.inner_loop(budget.min(self.settings.iterations_inner), req.deadline);
            iterations += inner.iterations;
            let violation = self.max_violation();
            if !self.observers.is_empty() {
                let event = PlanEvent::AltroOuterIteration {
                    outer,
                    iterations,
                    cost: self.cost_only(),
                    violation,
                };
                notify(&self.observers, event);
            }
            if violation <= self.settings.constraint_tolerance && inner.converged {
                status = AltroStatus::Solved;
                break;
            }
            if inner.stalled {
                status = AltroStatus::Stalled;
                break;
            }
            if iterations >= self.settings.iterations
                || req.deadline.is_some_and(|d| Instant::now() >= d)
            {
                break;
            }
            self.update_duals();
        }
        AltroOutcome {
            status,
            cost: self.cost_only(),
            violation: self.max_violation(),
            iterations,
            outer_iterations: outer,
            solve_time: start.elapsed().as_secs_f64(),
        }
    }

    /// Sizes the buffers for `req`, sets the inflation, the goal of the cost and the terminal
    /// rows, makes the first trajectory and resets every dual and penalty.
    fn prepare(&mut self, req: &SolveRequest<'_>) {
        let slack = req.initialization == Initialization::StraightLine;
        let mc = if slack { self.m + self.n } else { self.m };
        self.resize(req.intervals.max(1), mc);
        let nn = self.intervals;
        self.h = req.time_step;
        for k in 0..=nn {
            self.inflation[k] = (req.inflation)(k) + self.settings.safety_margin;
        }
        // Goal state of the cost and the terminal rows.
        self.x_ref.copy_from(req.x0);
        self.terminal_rows.clear();
        let [ix, iy] = self.constraints.position();
        match req.terminal {
            Terminal::Position(g) => {
                self.x_ref[ix] = g.x;
                self.x_ref[iy] = g.y;
                self.terminal_rows.extend([ix, iy]);
            }
            Terminal::State(xt) => {
                self.x_ref.copy_from(xt);
                self.terminal_rows.extend(0..self.n);
            }
        }
        self.terminal_target.copy_from(&self.x_ref);
        let nt = self.terminal_rows.len();
        self.lam_t.resize(nt, 0.0);
        self.pen_t.resize(nt, 0.0);
        self.initialize(req.x0, req.initialization);
        let mu0 = self.settings.penalty_initial;
        for v in [&mut self.lam_x, &mut self.lam_u, &mut self.lam_t] {
            v.iter_mut().for_each(|l| *l = 0.0);
        }
        for v in [&mut self.pen_x, &mut self.pen_u, &mut self.pen_t] {
            v.iter_mut().for_each(|p| *p = mu0);
        }
        self.end_at_rest = req.end_at_rest;
        if self.end_at_rest {
            self.rest_reset();
        }
    }

    fn initialize(&mut self, x0: &DVector<f64>, init: Initialization) {
        let nn = self.intervals;
        self.x[0].copy_from(x0);
        for k in 0..nn {
            for j in 0..self.m {
                self.u[k][j] = self.u_ref[j];
            }
            match init {
                Initialization::Trim => {
                    let (xk, rest) = self.x.split_at_mut(k + 1);
                    self.disc
                        .step(&self.model, &xk[k], &self.u[k], self.h, &mut rest[0]);
                }
                Initialization::StraightLine => {
                    let s = (k + 1) as f64 / nn as f64;
                    for i in 0..self.n {
                        self.x[k + 1][i] = x0[i] + s * (self.x_ref[i] - x0[i]);
                        self.u[k][self.m + i] = 0.0;
                    }
                    // s_k = x_{k+1} − φ(x_k, u_trim)
                    let mut phi = std::mem::take(&mut self.ws.dx);
                    self.disc
                        .step(&self.model, &self.x[k], &self.u[k], self.h, &mut phi);
                    for i in 0..self.n {
                        self.u[k][self.m + i] = self.x[k + 1][i] - phi[i];
                    }
                    self.ws.dx = phi;
                }
            }
        }
    }
}
