//! BIT*'s steering function (theory.md §8.2): the two-point boundary-value problem between two
//! states solved by ALTRO with the fixed duration `T_e = max(T_min, ‖Δp‖/v_nom)`, the edge
//! accepted only if ALTRO reports *solved* and the edge passes the independent check (tube
//! clearance `ρ + r_vehicle` at sub-steps of `h/10`, bounds, dynamics). Its cost is
//! `T_e + w_u ∫‖u − u_trim‖² dt`, never below the admissible heuristic `ĉ = T_e`. A plan that
//! ends at rest (theory.md §8.4) steers its edges into the goal to the goal position, the other
//! coordinates free, with the last knot an equilibrium of the model under a terminal input.

use std::collections::HashMap;
use std::time::Instant;

use nalgebra::{DMatrix, DVector, Point2};

use crate::plan::altro::{Altro, AltroStatus, Initialization, SolveRequest, Terminal};
use crate::plan::problem::PlanningProblem;
use crate::plan::verify::{VerifySettings, verify};
use crate::trajectory::Trajectory;

/// A steered edge.
#[derive(Debug, Clone)]
pub(super) struct Edge {
    /// States at the knots (`n × (N+1)`).
    pub states: DMatrix<f64>,
    /// Held inputs (`m × N`).
    pub inputs: DMatrix<f64>,
    /// Knot spacing (s).
    pub time_step: f64,
    /// `T_e + w_u ∫‖u − u_trim‖² dt`.
    pub cost: f64,
    /// The terminal input `u_N` of an edge that ends at rest, held after its end.
    pub terminal_input: Option<DVector<f64>>,
}

/// The steering solver with its cache of solved and rejected edges.
pub(super) struct Steering<'p, 'a> {
    pub problem: &'p PlanningProblem<'a>,
    pub solver: Altro,
    pub nominal_speed: f64,
    pub min_duration: f64,
    pub effort_weight: f64,
    cache: HashMap<(usize, usize), Option<Edge>>,
    verify: VerifySettings,
    /// With `end_at_rest`: the goal's node id and position.
    rest_goal: Option<(usize, Point2<f64>)>,
    /// Edges attempted and accepted.
    pub attempts: usize,
    pub accepted: usize,
    pub altro_iterations: usize,
}

impl<'p, 'a> Steering<'p, 'a> {
    pub fn new(
        problem: &'p PlanningProblem<'a>,
        solver: Altro,
        nominal_speed: f64,
        min_duration: f64,
        effort_weight: f64,
    ) -> Self {
        Self {
            problem,
            solver,
            nominal_speed,
            min_duration,
            effort_weight,
            cache: HashMap::new(),
            verify: VerifySettings {
                require_goal: false,
                ..VerifySettings::default()
            },
            rest_goal: None,
            attempts: 0,
            accepted: 0,
            altro_iterations: 0,
        }
    }

    /// Edges into node `goal` end at `position` at rest (theory.md §8.4).
    pub fn end_at_rest(&mut self, goal: usize, position: Point2<f64>) {
        self.rest_goal = Some((goal, position));
    }

    /// The fixed duration of an edge of planar length `d`.
    pub fn duration(&self, d: f64) -> f64 {
        (d / self.nominal_speed).max(self.min_duration)
    }

    /// The edge `from → to` (ids for the cache), solved once.
    pub fn edge(
        &mut self,
        ids: (usize, usize),
        from: &DVector<f64>,
        to: &DVector<f64>,
        distance: f64,
        deadline: Option<Instant>,
    ) -> Option<&Edge> {
        if !self.cache.contains_key(&ids) {
            let (terminal, rest) = match self.rest_goal {
                Some((goal, position)) if ids.1 == goal => (Terminal::Position(position), true),
                _ => (Terminal::State(to.clone()), false),
            };
            let edge = self.solve(from, (&terminal, rest), distance, deadline);
            self.cache.insert(ids, edge);
        }
        self.cache.get(&ids).and_then(|e| e.as_ref())
    }

    /// The edge from `from` to `terminal` (at rest if `rest`), `None` unless ALTRO solves it
    /// and it passes verification.
    fn solve(
        &mut self,
        from: &DVector<f64>,
        (terminal, rest): (&Terminal, bool),
        distance: f64,
        deadline: Option<Instant>,
    ) -> Option<Edge> {
        self.attempts += 1;
        let p = self.problem;
        let duration = self.duration(distance);
        let intervals = (duration / p.time_step).ceil().max(1.0) as usize;
        let h = duration / intervals as f64;
        let (rho, r_v) = (p.tube.max_radius(), p.vehicle_radius);
        let inflation = move |_k: usize| rho + r_v;
        let outcome = self.solver.solve(&SolveRequest {
            x0: from,
            terminal,
            intervals,
            time_step: h,
            inflation: &inflation,
            initialization: Initialization::Trim,
            deadline,
            end_at_rest: rest,
        });
        self.altro_iterations += outcome.iterations;
        if outcome.status != AltroStatus::Solved {
            return None;
        }
        let (xs, us) = (self.solver.states(), self.solver.controls());
        let (n, m) = (from.len(), self.solver.input_dim());
        let states = DMatrix::from_fn(n, intervals + 1, |i, j| xs[j][i]);
        let inputs = DMatrix::from_fn(m, intervals, |i, j| us[j][i]);
        let terminal_input = self.solver.terminal_input().cloned();
        let system = p.model.system();
        let held = DMatrix::from_fn(m, intervals + 1, |i, j| match &terminal_input {
            Some(u_n) if j == intervals => u_n[i],
            _ => inputs[(i, j.min(intervals - 1))],
        });
        let times = (0..=intervals).map(|k| k as f64 * h).collect();
        let traj = Trajectory::new(
            times,
            states.clone(),
            held,
            system.angle_coordinates().to_vec(),
        )
        .ok()?;
        let settings = VerifySettings {
            require_rest: rest,
            ..self.verify.clone()
        };
        if !verify(p, &traj, &settings).passed {
            return None;
        }
        let cost = duration + self.effort_weight * self.effort(&inputs, h);
        self.accepted += 1;
        Some(Edge {
            states,
            inputs,
            time_step: h,
            cost,
            terminal_input,
        })
    }

    /// `∫‖u − u_trim‖² dt` of held inputs at step `h`.
    fn effort(&self, inputs: &DMatrix<f64>, h: f64) -> f64 {
        let trim = self.problem.model.system().trim_input();
        (0..inputs.ncols())
            .map(|k| {
                (0..inputs.nrows())
                    .map(|i| (inputs[(i, k)] - trim[i]).powi(2))
                    .sum::<f64>()
                    * h
            })
            .sum()
    }
}
