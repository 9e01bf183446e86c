//! ALTRO as a [`Planner`] (`type = "altro"` in a world file): one solve over the whole
//! horizon to a position-only goal (at rest with `end_at_rest`, theory.md §8.4), each knot
//! constrained by the tube at its own time (`KnotTube`, theory.md §8.3), then the
//! independent verification.

use std::sync::Arc;
use std::time::Instant;

use nalgebra::DMatrix;

use super::constraints::{ConstraintSet, Terminal};
use super::settings::AltroSettings;
use super::solver::{Altro, AltroOutcome, AltroStatus, Initialization, SolveRequest};
use crate::error::Result;
use crate::plan::TubeShape;
use crate::plan::knot_tube::KnotTube;
use crate::plan::observer::PlanObserver;
use crate::plan::preflight::preflight;
use crate::plan::problem::{
    Plan, PlanStats, PlanStatus, Planner, PlanningProblem, ProblemSettings,
};
use crate::plan::rest::rest_excluded;
use crate::plan::verify::{Verification, VerifySettings, verify};
use crate::trajectory::Trajectory;

/// The ALTRO planner.
#[derive(Debug, Clone)]
pub struct AltroPlanner {
    settings: AltroSettings,
    problem: Option<ProblemSettings>,
    verify: VerifySettings,
    end_at_rest: bool,
    tube_shape: TubeShape,
    observers: Vec<Arc<dyn PlanObserver>>,
}

impl AltroPlanner {
    /// A planner with these solver settings (checked).
    pub fn new(settings: AltroSettings) -> Result<Self> {
        settings.validate()?;
        Ok(Self {
            settings,
            problem: None,
            verify: VerifySettings::default(),
            end_at_rest: false,
            tube_shape: TubeShape::default(),
            observers: Vec::new(),
        })
    }

    /// Whether the plan must end at rest: the last knot an equilibrium of the problem's model,
    /// `f(x_N) + B(x_N)(u_N + ν(x_N)) = 0`, under a terminal input `u_N` within the input
    /// bounds, which the plan holds after its end (theory.md §8.4). A problem whose bounds
    /// exclude rest at the goal is then [`PlanStatus::Infeasible`] before any solve.
    #[must_use = "a builder returns the changed value"]
    pub fn with_end_at_rest(mut self, end_at_rest: bool) -> Self {
        self.end_at_rest = end_at_rest;
        self.verify.require_rest = end_at_rest;
        self
    }

    /// With an observer of every outer iteration.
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

    /// The solver settings.
    pub fn settings(&self) -> &AltroSettings {
        &self.settings
    }

    /// Builds the solver for `problem` (constraints of its world and bounds).
    pub fn solver(&self, problem: &PlanningProblem<'_>) -> Result<Altro> {
        let system = problem.model.system();
        let constraints = ConstraintSet::new(
            problem.world,
            &problem.state_bounds,
            &problem.input_bounds,
            system.position_coordinates(),
        )?;
        Ok(Altro::new(
            problem.model.clone(),
            constraints,
            self.settings.clone(),
        ))
    }
}

/// The trajectory of a solve: knots `k h`; at the final knot the terminal input `u_N` of a
/// solve that ended at rest, otherwise the last input repeated.
pub(crate) fn trajectory_of(
    solver: &Altro,
    h: f64,
    t0: f64,
    angles: &[usize],
) -> Result<Trajectory> {
    let (xs, us) = (solver.states(), solver.controls());
    let (n, m, k) = (xs[0].len(), solver.input_dim(), xs.len());
    let states = DMatrix::from_fn(n, k, |i, j| xs[j][i]);
    let last = |j: usize| match solver.terminal_input() {
        Some(u_n) if j + 1 == k => u_n,
        _ => &us[j.min(us.len() - 1)],
    };
    let inputs = DMatrix::from_fn(m, k, |i, j| last(j)[i]);
    let times = (0..k).map(|j| t0 + j as f64 * h).collect();
    Trajectory::new(times, states, inputs, angles.to_vec())
}

impl Planner for AltroPlanner {
    fn name(&self) -> &str {
        "altro"
    }

    fn problem_settings(&self) -> Option<&ProblemSettings> {
        self.problem.as_ref()
    }

    fn tube_shape(&self) -> TubeShape {
        self.tube_shape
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
        let mut solver = self.solver(problem)?;
        for o in &self.observers {
            solver.add_observer(Arc::clone(o));
        }
        let h = problem.time_step;
        let intervals = ((problem.horizon / h).round() as usize).max(1);
        let terminal = Terminal::Position(problem.goal.position);
        let knots = KnotTube::new(problem, 0.0, h, intervals);
        let inflation = |k: usize| knots.inflation(k);
        let initialization = if self.settings.infeasible_start {
            Initialization::StraightLine
        } else {
            Initialization::Trim
        };
        let request = SolveRequest {
            x0: &problem.start,
            terminal: &terminal,
            intervals,
            time_step: h,
            inflation: &inflation,
            initialization,
            deadline: Some(started + problem.time_budget),
            end_at_rest: self.end_at_rest,
        };
        let outcome = knots.solve(&mut solver, &request);
        let system = problem.model.system();
        let trajectory = trajectory_of(&solver, h, 0.0, system.angle_coordinates())?;
        let verification = verify(problem, &trajectory, &self.verify);
        let (status, detail) = status_of(&outcome, &verification);
        Ok(Plan {
            status,
            trajectory,
            stats: PlanStats {
                cost: outcome.cost,
                constraint_violation: outcome.violation,
                iterations: outcome.iterations,
                solve_time: started.elapsed().as_secs_f64(),
            },
            verification: Some(verification),
            graph: None,
            detail,
        })
    }
}

/// The plan's status and detail from the solver's outcome and the verification.
fn status_of(outcome: &AltroOutcome, verification: &Verification) -> (PlanStatus, Option<String>) {
    match outcome.status {
        AltroStatus::Solved if verification.passed => (PlanStatus::Solved, None),
        AltroStatus::Solved => (
            PlanStatus::FailedVerification,
            Some(verification.describe()),
        ),
        s => (
            PlanStatus::MaxIterations,
            Some(format!(
                "ALTRO stopped ({s:?}) with constraint violation {:.3e}{}",
                outcome.violation,
                if verification.passed {
                    String::new()
                } else {
                    format!("; {}", verification.describe())
                }
            )),
        ),
    }
}

/// `Some(reason)` when no state at the goal centre within the problem's (tightened) state
/// bounds is at rest under an input within its input bounds ([`crate::plan::rest`]).
pub(crate) fn rest_excluded_at_goal(problem: &PlanningProblem<'_>) -> Option<String> {
    rest_excluded(
        problem.model,
        problem.goal.position,
        &problem.state_bounds,
        &problem.input_bounds,
        &problem.start,
    )
}

/// An [`crate::Error::InvalidSetting`] re-anchored under `section`.
pub(crate) fn prefix(section: &str, e: crate::Error) -> crate::Error {
    match e {
        crate::Error::InvalidSetting { name, reason } => {
            crate::Error::setting(format!("{section}.{name}"), reason)
        }
        other => other,
    }
}
