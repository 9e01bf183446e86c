//! BIT* as a [`Planner`] (`type = "bit_star"` in a world file). With `end_at_rest` the edge
//! into the goal is steered to the goal position at rest (theory.md §8.4).

use std::sync::Arc;
use std::time::Instant;

use nalgebra::DMatrix;
use serde::{Deserialize, Serialize};

use super::search::{SearchParams, search};
use super::steer::Steering;
use super::tree::Tree;
use crate::error::{Error, Result};
use crate::limits;
use crate::plan::TubeShape;
use crate::plan::altro::{AltroPlanner, AltroSettings, rest_excluded_at_goal};
use crate::plan::graph::SearchGraph;
use crate::plan::observer::PlanObserver;
use crate::plan::preflight::preflight;
use crate::plan::problem::{
    Plan, PlanStats, PlanStatus, Planner, PlannerWork, PlanningProblem, ProblemSettings,
};
use crate::plan::verify::{VerifySettings, verify};
use crate::trajectory::Trajectory;

/// BIT*'s options.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct BitStarSettings {
    /// Samples per batch (`m`).
    pub batch_size: usize,
    /// Largest number of batches (the iteration budget; the time budget also applies).
    pub max_batches: usize,
    /// `η` of the connection radius.
    pub rewire_factor: f64,
    /// Cap on the connection radius (m): longer edges are slow and rarely solve.
    pub max_edge_length: f64,
    /// Nominal speed `v_nom` (m/s) of the edge duration `T_e = max(T_min, ‖Δp‖/v_nom)`.
    pub nominal_speed: f64,
    /// Shortest edge duration `T_min` (s).
    pub min_edge_duration: f64,
    /// `w_u` of the edge cost `T_e + w_u ∫‖u − u_trim‖² dt`.
    pub effort_weight: f64,
    /// Stop at the first solution instead of using the whole budget.
    pub stop_at_first_solution: bool,
    /// The steering solver's options.
    pub steering: AltroSettings,
}

impl Default for BitStarSettings {
    fn default() -> Self {
        Self {
            batch_size: 50,
            max_batches: 20,
            rewire_factor: 1.1,
            max_edge_length: 1.0,
            nominal_speed: 0.3,
            min_edge_duration: 1.0,
            effort_weight: 0.01,
            stop_at_first_solution: false,
            steering: AltroSettings::default(),
        }
    }
}

impl BitStarSettings {
    /// Checks every option, naming the first bad one.
    pub fn validate(&self) -> Result<()> {
        if self.batch_size == 0 {
            return Err(Error::setting(
                "batch_size",
                "expected at least 1 sample per batch",
            ));
        }
        if self.max_batches == 0 {
            return Err(Error::setting("max_batches", "expected at least 1 batch"));
        }
        for (name, v) in [
            ("rewire_factor", self.rewire_factor),
            ("max_edge_length", self.max_edge_length),
            ("nominal_speed", self.nominal_speed),
            ("min_edge_duration", self.min_edge_duration),
        ] {
            if !(v.is_finite() && v > 0.0 && v <= limits::MAX_MAGNITUDE) {
                return Err(Error::setting(
                    name,
                    format!(
                        "expected a number in (0, {}], got {}",
                        limits::num(limits::MAX_MAGNITUDE),
                        limits::num(v)
                    ),
                ));
            }
        }
        if !(self.effort_weight.is_finite()
            && self.effort_weight >= 0.0
            && self.effort_weight <= limits::MAX_MAGNITUDE)
        {
            return Err(Error::setting(
                "effort_weight",
                format!(
                    "expected a number in [0, {}], got {}",
                    limits::num(limits::MAX_MAGNITUDE),
                    limits::num(self.effort_weight)
                ),
            ));
        }
        self.steering
            .validate()
            .map_err(|e| crate::plan::altro::prefix("steering", e))
    }
}

/// The BIT* planner.
#[derive(Debug, Clone)]
pub struct BitStarPlanner {
    settings: BitStarSettings,
    problem: Option<ProblemSettings>,
    end_at_rest: bool,
    tube_shape: TubeShape,
    observers: Vec<Arc<dyn PlanObserver>>,
}

impl BitStarPlanner {
    /// A planner with these settings (checked).
    pub fn new(settings: BitStarSettings) -> Result<Self> {
        settings.validate()?;
        Ok(Self {
            settings,
            problem: None,
            end_at_rest: false,
            tube_shape: TubeShape::default(),
            observers: Vec::new(),
        })
    }

    /// Whether the plan must end at rest: the edge into the goal is steered to the goal
    /// position with its last knot an equilibrium of the problem's model,
    /// `f(x_N) + B(x_N)(u_N + ν(x_N)) = 0`, under a terminal input `u_N` within the input
    /// bounds, which the plan holds after its end (theory.md §8.4). A problem whose bounds
    /// exclude rest at the goal is then [`PlanStatus::Infeasible`] before any search.
    #[must_use = "a builder returns the changed value"]
    pub fn with_end_at_rest(mut self, end_at_rest: bool) -> Self {
        self.end_at_rest = end_at_rest;
        self
    }

    /// With an observer of every batch and improvement.
    #[must_use = "a builder returns the changed value"]
    pub fn with_observer(mut self, observer: Arc<dyn PlanObserver>) -> Self {
        self.observers.push(observer);
        self
    }

    /// Which of a certificate's tubes an experiment hands it (`[planner] tube`, default
    /// decaying; theory.md §8.3).
    #[must_use = "a builder returns the changed value"]
    pub fn with_tube_shape(mut self, shape: TubeShape) -> Self {
        self.tube_shape = shape;
        self
    }

    /// With the problem settings a world file gave.
    pub fn with_problem_settings(mut self, problem: ProblemSettings) -> Result<Self> {
        problem.validate()?;
        self.problem = Some(problem);
        Ok(self)
    }

    /// The settings.
    pub fn settings(&self) -> &BitStarSettings {
        &self.settings
    }
}

impl Planner for BitStarPlanner {
    fn name(&self) -> &str {
        "bit_star"
    }

    fn problem_settings(&self) -> Option<&ProblemSettings> {
        self.problem.as_ref()
    }

    fn tube_shape(&self) -> TubeShape {
        self.tube_shape
    }

    /// The longest edge the steering solves, `max(max_edge_length / nominal_speed,
    /// min_edge_duration)`, at the problem's time step; the batches and their size.
    fn work(&self) -> PlannerWork {
        let s = &self.settings;
        let longest = (s.max_edge_length / s.nominal_speed).max(s.min_edge_duration);
        let step = self.problem.as_ref().map_or(0.1, |p| p.time_step);
        PlannerWork {
            knots: (longest / step).ceil() + 1.0,
            duration: 0.0,
            batches: s.max_batches,
            batch_size: s.batch_size,
        }
    }

    fn end_at_rest(&self) -> bool {
        self.end_at_rest
    }

    fn plan(&self, problem: &PlanningProblem<'_>) -> Result<Plan> {
        let started = Instant::now();
        if let Some(reason) = preflight(problem) {
            return Plan::infeasible(problem, reason);
        }
        if self.end_at_rest
            && let Some(reason) = rest_excluded_at_goal(problem)
        {
            return Plan::infeasible(problem, format!("end_at_rest: {reason}"));
        }
        let s = &self.settings;
        let solver = AltroPlanner::new(s.steering.clone())?.solver(problem)?;
        let mut steer = Steering::new(
            problem,
            solver,
            s.nominal_speed,
            s.min_edge_duration,
            s.effort_weight,
        );
        let mut tree = self.tree(problem);
        if self.end_at_rest {
            steer.end_at_rest(tree.goal, problem.goal.position);
        }
        let outcome = search(
            problem,
            &mut tree,
            &mut steer,
            &self.search_params(),
            started + problem.time_budget,
            &self.observers,
        );
        let position = problem.model.system().position_coordinates();
        let graph = graph_of(&tree, position);
        let stats = |cost: f64, violation: f64| PlanStats {
            cost,
            constraint_violation: violation,
            iterations: outcome.batches,
            solve_time: started.elapsed().as_secs_f64(),
        };
        if !tree.nodes[tree.goal].in_tree {
            let mut plan = Plan::infeasible(
                problem,
                format!(
                    "no path to the goal after {} batches ({} of {} edges steered)",
                    outcome.batches, steer.accepted, steer.attempts
                ),
            )?;
            plan.status = PlanStatus::MaxIterations;
            plan.stats = stats(f64::INFINITY, f64::INFINITY);
            plan.graph = Some(graph);
            return Ok(plan);
        }
        let mut plan = self.best_path(problem, &tree)?;
        plan.stats = stats(tree.nodes[tree.goal].g, 0.0);
        plan.graph = Some(graph);
        plan.detail = plan.detail.or(outcome
            .first_solution_time
            .map(|t| format!("first solution after {t:.3} s")));
        Ok(plan)
    }
}

impl BitStarPlanner {
    /// The tree with its start and goal: the goal state is the start's with the goal's
    /// position.
    fn tree(&self, problem: &PlanningProblem<'_>) -> Tree {
        let s = &self.settings;
        let system = problem.model.system();
        let [ix, iy] = system.position_coordinates();
        let mut goal_state = problem.start.clone();
        goal_state[ix] = problem.goal.position.x;
        goal_state[iy] = problem.goal.position.y;
        Tree::new(
            problem.start.clone(),
            system.position(&problem.start),
            goal_state,
            problem.goal.position,
            s.nominal_speed,
            s.min_edge_duration,
        )
    }

    fn search_params(&self) -> SearchParams {
        let s = &self.settings;
        SearchParams {
            batch_size: s.batch_size,
            max_batches: s.max_batches,
            rewire_factor: s.rewire_factor,
            max_edge_length: s.max_edge_length,
            stop_at_first_solution: s.stop_at_first_solution,
            sample_margin: s.steering.safety_margin,
        }
    }

    /// The concatenated best path to the goal and its verification (statistics, graph and
    /// the search's detail are the caller's).
    fn best_path(&self, problem: &PlanningProblem<'_>, tree: &Tree) -> Result<Plan> {
        let system = problem.model.system();
        let trajectory = concatenate(tree, tree.goal, system.angle_coordinates())?;
        let settings = VerifySettings {
            require_rest: self.end_at_rest,
            ..VerifySettings::default()
        };
        let verification = verify(problem, &trajectory, &settings);
        let (status, detail) = if verification.passed {
            (PlanStatus::Solved, None)
        } else {
            (
                PlanStatus::FailedVerification,
                Some(verification.describe()),
            )
        };
        Ok(Plan {
            status,
            trajectory,
            stats: PlanStats {
                cost: 0.0,
                constraint_violation: 0.0,
                iterations: 0,
                solve_time: 0.0,
            },
            verification: Some(verification),
            graph: None,
            detail,
        })
    }
}

/// The edges of the best path, end to end (each edge's last knot is the next one's first).
fn concatenate(tree: &Tree, goal: usize, angles: &[usize]) -> Result<Trajectory> {
    let path = tree.path_to(goal);
    let edges: Vec<_> = path[1..]
        .iter()
        .filter_map(|&i| tree.nodes[i].edge.as_ref())
        .collect();
    let n = tree.nodes[goal].state.len();
    let m = edges[0].inputs.nrows();
    let knots: usize = edges.iter().map(|e| e.inputs.ncols()).sum::<usize>() + 1;
    let mut states = DMatrix::zeros(n, knots);
    let mut inputs = DMatrix::zeros(m, knots);
    let mut times = Vec::with_capacity(knots);
    let (mut t, mut col) = (0.0, 0);
    for e in &edges {
        for k in 0..e.inputs.ncols() {
            states.set_column(col, &e.states.column(k));
            inputs.set_column(col, &e.inputs.column(k));
            times.push(t + k as f64 * e.time_step);
            col += 1;
        }
        t += e.inputs.ncols() as f64 * e.time_step;
    }
    let last = edges[edges.len() - 1];
    states.set_column(col, &last.states.column(last.inputs.ncols()));
    match &last.terminal_input {
        Some(u_n) => inputs.set_column(col, u_n),
        None => inputs.set_column(col, &last.inputs.column(last.inputs.ncols() - 1)),
    }
    times.push(t);
    Trajectory::new(times, states, inputs, angles.to_vec())
}

fn graph_of(tree: &Tree, [ix, iy]: [usize; 2]) -> SearchGraph {
    let mut g = SearchGraph::default();
    for node in tree.nodes.iter().filter(|n| !n.removed) {
        let p = [node.position.x, node.position.y];
        if node.in_tree {
            g.vertices.push(p);
        } else {
            g.samples.push(p);
        }
        if let Some(e) = &node.edge {
            g.edges.push(
                (0..e.states.ncols())
                    .map(|k| [e.states[(ix, k)], e.states[(iy, k)]])
                    .collect(),
            );
        }
    }
    g
}
