//! BIT*'s steering function (theory.md §8.2): the two-point boundary-value problem between two
//! states solved by ALTRO with the fixed duration `T_e = max(T_min, ‖Δp‖/v_nom)`, the edge
//! accepted only if ALTRO reports *solved* and the edge passes the independent check (tube
//! clearance `ρ + r_vehicle` at sub-steps of `h/10`, bounds, dynamics). Its cost is
//! `T_e + w_u ∫‖u − u_trim‖² dt`, never below the admissible heuristic `ĉ = T_e`.

use std::collections::HashMap;
use std::time::Instant;

use nalgebra::{DMatrix, DVector};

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
            attempts: 0,
            accepted: 0,
            altro_iterations: 0,
        }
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
            let edge = self.solve(from, to, distance, deadline);
            self.cache.insert(ids, edge);
        }
        self.cache.get(&ids).and_then(|e| e.as_ref())
    }

    fn solve(
        &mut self,
        from: &DVector<f64>,
        to: &DVector<f64>,
        distance: f64,
        deadline: Option<Instant>,
    ) -> Option<Edge> {
        self.attempts += 1;
        let p = self.problem;
        let h = p.time_step;
        let duration = self.duration(distance);
        let intervals = (duration / h).ceil().max(1.0) as usize;
        let h = duration / intervals as f64;
        let terminal = Terminal::State(to.clone());
        let (rho, r_v) = (p.tube.max_radius(), p.vehicle_radius);
        let inflation = move |_k: usize| rho + r_v;
        let outcome = self.solver.solve(&SolveRequest {
            x0: from,
            terminal: &terminal,
            intervals,
            time_step: h,
            inflation: &inflation,
            initialization: Initialization::Trim,
            deadline,
        });
        self.altro_iterations += outcome.iterations;
        if outcome.status != AltroStatus::Solved {
            return None;
        }
        let (xs, us) = (self.solver.states(), self.solver.controls());
        let (n, m) = (from.len(), self.solver.input_dim());
        let states = DMatrix::from_fn(n, intervals + 1, |i, j| xs[j][i]);
        let inputs = DMatrix::from_fn(m, intervals, |i, j| us[j][i]);
        let system = p.model.system();
        let held = DMatrix::from_fn(m, intervals + 1, |i, j| inputs[(i, j.min(intervals - 1))]);
        let times = (0..=intervals).map(|k| k as f64 * h).collect();
        let traj = Trajectory::new(
            times,
            states.clone(),
            held,
            system.angle_coordinates().to_vec(),
        )
        .ok()?;
        if !verify(p, &traj, &self.verify).passed {
            return None;
        }
        let trim = system.trim_input();
        let effort: f64 = (0..intervals)
            .map(|k| {
                (0..m)
                    .map(|i| (inputs[(i, k)] - trim[i]).powi(2))
                    .sum::<f64>()
                    * h
            })
            .sum();
        self.accepted += 1;
        Some(Edge {
            states,
            inputs,
            time_step: h,
            cost: duration + self.effort_weight * effort,
        })
    }
}
