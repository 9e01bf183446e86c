//! BIT*'s steering function (theory.md §8.2): the two-point boundary-value problem between two
//! states solved by ALTRO with the fixed duration `T_e = max(T_min, ‖Δp‖/v_nom)`, departing at
//! the arrival time `t_v` of its tree vertex, each knot `t_v + k h` constrained by the tube at
//! its own time (theory.md §8.3), the edge accepted only if ALTRO reports *solved* and the edge
//! passes the independent check at those times (tube clearance `ρ(t) + r_vehicle` at sub-steps
//! of `h/10`, bounds, dynamics). Its cost is
//! `T_e + w_u ∫‖u − u_trim‖² dt`, never below the admissible heuristic `ĉ = T_e`. A plan that
//! ends at rest (theory.md §8.4) steers its edges into the goal to the goal position, the other
//! coordinates free, with the last knot an equilibrium of the model under a terminal input.

use std::collections::HashMap;
use std::time::Instant;

use nalgebra::{DMatrix, DVector, Point2};

use crate::plan::altro::{Altro, AltroStatus, Initialization, SolveRequest, Terminal};
use crate::plan::knot_tube::KnotTube;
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
    /// The departure time it was steered and checked at (s since the plan's start).
    pub start_time: f64,
}

impl Edge {
    /// `N h`, the edge's duration (the arrival time's increment, as the plan concatenates it).
    pub fn duration(&self) -> f64 {
        self.inputs.ncols() as f64 * self.time_step
    }
}

/// An edge's cache key: its end nodes and, when the tube depends on time, its departure time.
type EdgeKey = (usize, usize, u64);

/// The steering solver with its cache of solved and rejected edges.
pub(super) struct Steering<'p, 'a> {
    pub problem: &'p PlanningProblem<'a>,
    pub solver: Altro,
    pub nominal_speed: f64,
    pub min_duration: f64,
    pub effort_weight: f64,
    cache: HashMap<EdgeKey, Option<Edge>>,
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

    /// The edge `from → to` (ids for the cache) departing at `start_time`, solved once (once
    /// per departure time when the tube depends on time).
    pub fn edge(
        &mut self,
        ids: (usize, usize),
        (from, to): (&DVector<f64>, &DVector<f64>),
        distance: f64,
        start_time: f64,
        deadline: Option<Instant>,
    ) -> Option<&Edge> {
        let at = if self.problem.is_time_varying() {
            start_time.to_bits()
        } else {
            0
        };
        let key = (ids.0, ids.1, at);
        if !self.cache.contains_key(&key) {
            let (terminal, rest) = match self.rest_goal {
                Some((goal, position)) if ids.1 == goal => (Terminal::Position(position), true),
                _ => (Terminal::State(to.clone()), false),
            };
            let edge = self.solve(from, (&terminal, rest), distance, start_time, deadline);
            self.cache.insert(key, edge);
        }
        self.cache.get(&key).and_then(|e| e.as_ref())
    }

    /// The edge from `from` to `terminal` (at rest if `rest`) departing at `start_time`, its
    /// knots constrained by the tube at their own times; `None` unless ALTRO solves it and it
    /// passes verification.
    fn solve(
        &mut self,
        from: &DVector<f64>,
        (terminal, rest): (&Terminal, bool),
        distance: f64,
        start_time: f64,
        deadline: Option<Instant>,
    ) -> Option<Edge> {
        self.attempts += 1;
        let p = self.problem;
        let duration = self.duration(distance);
        let intervals = (duration / p.time_step).ceil().max(1.0) as usize;
        let h = duration / intervals as f64;
        let knots = KnotTube::new(p, start_time, h, intervals);
        let inflation = |k: usize| knots.inflation(k);
        let request = SolveRequest {
            x0: from,
            terminal,
            intervals,
            time_step: h,
            inflation: &inflation,
            initialization: Initialization::Trim,
            deadline,
            end_at_rest: rest,
        };
        let outcome = knots.solve(&mut self.solver, &request);
        self.altro_iterations += outcome.iterations;
        if outcome.status != AltroStatus::Solved {
            return None;
        }
        let (xs, us) = (self.solver.states(), self.solver.controls());
        let (n, m) = (from.len(), self.solver.input_dim());
        let edge = Edge {
            states: DMatrix::from_fn(n, intervals + 1, |i, j| xs[j][i]),
            inputs: DMatrix::from_fn(m, intervals, |i, j| us[j][i]),
            time_step: h,
            cost: 0.0,
            terminal_input: self.solver.terminal_input().cloned(),
            start_time,
        };
        if !self.passes(&edge, start_time) {
            return None;
        }
        let cost = duration + self.effort_weight * self.effort(&edge.inputs, h);
        self.accepted += 1;
        Some(Edge { cost, ..edge })
    }

    /// Whether `edge`, departing at `start_time` (its knots at `start_time + k h`, as the plan
    /// concatenates them), passes the verification of theory.md §8.3 (at rest at its end when
    /// it has a terminal input).
    pub fn passes(&self, edge: &Edge, start_time: f64) -> bool {
        let p = self.problem;
        let (m, intervals) = (edge.inputs.nrows(), edge.inputs.ncols());
        let held = DMatrix::from_fn(m, intervals + 1, |i, j| match &edge.terminal_input {
            Some(u_n) if j == intervals => u_n[i],
            _ => edge.inputs[(i, j.min(intervals - 1))],
        });
        // A check that does not depend on time is made at the edge's own clock, as before
        // departure times were tracked.
        let t0 = if p.is_time_varying() { start_time } else { 0.0 };
        let times = (0..=intervals)
            .map(|k| t0 + k as f64 * edge.time_step)
            .collect();
        let angles = p.model.system().angle_coordinates().to_vec();
        let Ok(traj) = Trajectory::new(times, edge.states.clone(), held, angles) else {
            return false;
        };
        let settings = VerifySettings {
            require_rest: edge.terminal_input.is_some(),
            ..self.verify.clone()
        };
        verify(p, &traj, &settings).passed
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
