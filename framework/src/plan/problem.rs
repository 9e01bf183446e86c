//! What a planner is given and what it returns (theory.md §8, §8.3).
//!
//! The problem carries the *learned* model `f̄ = f + Bν` (never the true `h`), the world, the
//! start, the goal region, the position tube (a constant radius `ρ` or the decaying bound
//! capped by `ρ`), the vehicle radius, state bounds already tightened by the tube (constant, or
//! by `ρ_i(t)` over time: [`StateTube`]), input bounds, the horizon and step, a wall-clock
//! budget and a seed. Obstacles are to be cleared by `r + ρ(t) + r_vehicle`, the state kept in
//! `[l_i + ρ_i(t), u_i − ρ_i(t)]` (theory.md §8.3).

use std::fmt::Debug;
use std::time::Duration;

use nalgebra::{DMatrix, DVector, Point2};
use serde::{Deserialize, Serialize};

use super::graph::SearchGraph;
use super::state_tube::StateTube;
use super::tube_shape::TubeShape;
use super::verify::Verification;
use crate::error::{Error, Result};
use crate::learned::LearnedModel;
use crate::limits;
use crate::numerics::Bounds;
use crate::trajectory::Trajectory;
use crate::world::World;

/// A disc-shaped goal region for the planar position.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct GoalRegion {
    /// Centre of the goal disc.
    pub position: Point2<f64>,
    /// Radius of the goal disc.
    pub radius: f64,
}

impl GoalRegion {
    /// Whether a planar position lies in the goal region.
    pub fn contains(&self, p: &Point2<f64>) -> bool {
        (p - self.position).norm() <= self.radius
    }
}

/// The tube the plan must keep clear of obstacles.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum TubeProfile {
    /// A constant radius `ρ`.
    Constant(f64),
    /// Samples `(t, δ̂(t))` of the decaying ultimate bound, capped by `ρ` (theory.md §8.3).
    Decaying {
        /// The cap `ρ`.
        rho: f64,
        /// `(t, radius)` samples, times increasing; held after the last one.
        samples: Vec<(f64, f64)>,
    },
}

impl TubeProfile {
    /// The radius at time `t` after the start of the plan.
    pub fn radius_at(&self, t: f64) -> f64 {
        match self {
            TubeProfile::Constant(rho) => *rho,
            TubeProfile::Decaying { rho, samples } => {
                interpolate_samples(samples, t).unwrap_or(*rho).min(*rho)
            }
        }
    }

    /// The smallest radius over the whole plan (what a proof of infeasibility may assume).
    pub fn min_radius(&self) -> f64 {
        match self {
            TubeProfile::Constant(rho) => *rho,
            TubeProfile::Decaying { rho, samples } => {
                samples.iter().map(|s| s.1).fold(*rho, f64::min).max(0.0)
            }
        }
    }

    /// The largest radius over the whole plan (`ρ`).
    pub fn max_radius(&self) -> f64 {
        match self {
            TubeProfile::Constant(rho) | TubeProfile::Decaying { rho, .. } => *rho,
        }
    }

    /// The largest radius over `[t0, t1]` (`t1 = ∞`: from `t0` on), exactly as
    /// [`radius_at`](Self::radius_at) reads the samples: linear between samples, so the
    /// maximum is at an end of the interval or at a sample inside it. For the decreasing
    /// decaying tubes it is the radius at `t0`; `ρ` for a constant tube.
    pub fn max_over(&self, t0: f64, t1: f64) -> f64 {
        match self {
            TubeProfile::Constant(rho) => *rho,
            TubeProfile::Decaying { rho, samples } => {
                let ends = self.radius_at(t0).max(self.radius_at(t1));
                let lo = samples.partition_point(|&(s, _)| s <= t0);
                let hi = samples.partition_point(|&(s, _)| s < t1).max(lo);
                samples[lo..hi]
                    .iter()
                    .fold(ends, |m, &(_, r)| m.max(r))
                    .min(*rho)
            }
        }
    }

    /// Whether the radius is the same at every time (a constant tube): a plan's clearance
    /// then does not depend on when it passes.
    pub fn is_constant(&self) -> bool {
        matches!(self, TubeProfile::Constant(_))
    }
}

/// Piecewise-linear interpolation of `(t, value)` samples (times increasing), held before the
/// first and after the last; `None` without samples.
pub fn interpolate_samples(samples: &[(f64, f64)], t: f64) -> Option<f64> {
    let k = samples.partition_point(|&(s, _)| s <= t);
    match k {
        _ if samples.is_empty() => None,
        0 => Some(samples[0].1),
        k if k >= samples.len() => Some(samples[samples.len() - 1].1),
        k => {
            let ((t0, r0), (t1, r1)) = (samples[k - 1], samples[k]);
            Some(r0 + (r1 - r0) * (t - t0) / (t1 - t0))
        }
    }
}

/// Everything a planner needs.
#[derive(Debug, Clone)]
pub struct PlanningProblem<'a> {
    /// The learned model `f̄ = f + Bν` (nominal when nothing is learned yet).
    pub model: &'a LearnedModel,
    /// Obstacles and bounds.
    pub world: &'a World,
    /// Initial state `x_d(0)`.
    pub start: DVector<f64>,
    /// Where the planar position must end.
    pub goal: GoalRegion,
    /// The tube to keep clear of obstacles.
    pub tube: TubeProfile,
    /// Radius of the vehicle's disc.
    pub vehicle_radius: f64,
    /// State bounds, already tightened by the tube: with a [`state_tube`](Self::state_tube),
    /// the tightest of its bounds over time.
    pub state_bounds: Bounds,
    /// The state bounds' tightening over time, `ρ_i(t)` per coordinate (theory.md §8.3);
    /// `None`: `state_bounds` hold at every time ([`PlanningProblem::with_state_margins`]).
    pub state_tube: Option<StateTube>,
    /// Input bounds, already tightened by the feedback and adaptive margins.
    pub input_bounds: Bounds,
    /// Planning horizon (s).
    pub horizon: f64,
    /// Discretisation step (s).
    pub time_step: f64,
    /// Wall-clock budget.
    pub time_budget: Duration,
    /// Seed of every random choice the planner makes.
    pub seed: u64,
}

impl<'a> PlanningProblem<'a> {
    /// The problem of going from `start` to `goal` in `world` with `model`: the model's state
    /// bounds tightened by the tube's largest radius `ρ` in every coordinate and its input
    /// bounds as the model gives them (theory.md §8.3), the settings' horizon, step and budget,
    /// and `seed` for the planner's random choices. A certified tube replaces both tightenings
    /// with its own margins through [`PlanningProblem::with_margins`].
    pub fn new(
        model: &'a LearnedModel,
        world: &'a World,
        start: DVector<f64>,
        goal: GoalRegion,
        tube: TubeProfile,
        settings: &ProblemSettings,
        seed: u64,
    ) -> Result<Self> {
        let system = model.system();
        let rho = tube.max_radius();
        let state_bounds = system
            .state_bounds()
            .tightened(&DVector::from_element(system.state_dim(), rho))
            .map_err(|_| {
                Error::setting(
                    "rho",
                    format!("a tube of radius {rho} leaves no admissible state inside the model's bounds"),
                )
            })?;
        Ok(Self {
            model,
            world,
            start,
            goal,
            tube,
            vehicle_radius: system.vehicle_radius(),
            state_bounds,
            state_tube: None,
            input_bounds: system.input_bounds(),
            horizon: settings.horizon,
            time_step: settings.time_step,
            time_budget: Duration::try_from_secs_f64(settings.time_budget).map_err(|_| {
                Error::setting(
                    "time_budget",
                    format!(
                        "expected a finite number of seconds > 0, got {}",
                        limits::num(settings.time_budget)
                    ),
                )
            })?,
            seed,
        })
    }
}

/// How a certified tube enters the planner's bounds beyond the obstacle radius: a margin per
/// state coordinate (`|x_i − x_d,i| ≤ margin_i` in the tube) and per input channel (the share
/// of the actuator range the feedback and the adaptive input may take), so that `x_d ± margins`
/// stays inside the state bounds and `u_d + u_fb + u_a` inside the input bounds.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TubeMargins {
    /// Per state coordinate.
    pub state: Vec<f64>,
    /// Per input channel.
    pub input: Vec<f64>,
}

impl<'a> PlanningProblem<'a> {
    /// The model's state bounds tightened by `margins.state` and its input bounds by
    /// `margins.input` (replacing the tightening of [`PlanningProblem::new`]).
    pub fn with_margins(mut self, margins: &TubeMargins) -> Result<Self> {
        let system = self.model.system();
        let (n, m) = (system.state_dim(), system.input_dim());
        if margins.state.len() != n || margins.input.len() != m {
            return Err(Error::Dimension {
                what: "tube margins (state + input)".into(),
                expected: n + m,
                got: margins.state.len() + margins.input.len(),
            });
        }
        self.state_bounds = system
            .state_bounds()
            .tightened(&DVector::from_column_slice(&margins.state))
            .map_err(|_| {
                let b = system.state_bounds();
                Error::setting(
                    "rho_coordinates",
                    format!(
                        "the tube's coordinate margins {} leave no admissible state inside the model's bounds {}",
                        list(&margins.state),
                        ranges(b.lower.as_slice(), b.upper.as_slice())
                    ),
                )
            })?;
        self.input_bounds = system
            .input_bounds()
            .tightened(&DVector::from_column_slice(&margins.input))
            .map_err(|_| {
                let b = system.input_bounds();
                Error::setting(
                    "input_margins",
                    format!(
                        "the feedback and adaptive shares {} leave no admissible input inside the actuator limits {}",
                        list(&margins.input),
                        ranges(b.lower.as_slice(), b.upper.as_slice())
                    ),
                )
            })?;
        Ok(self)
    }
}

/// `[0.236, 0.714]`: margins to three significant digits.
fn list(values: &[f64]) -> String {
    let items: Vec<String> = values.iter().map(|v| format!("{v:.3}")).collect();
    format!("[{}]", items.join(", "))
}

/// `[−15, 15] × [−3, 3]`: a box, one interval per coordinate.
fn ranges(lower: &[f64], upper: &[f64]) -> String {
    lower
        .iter()
        .zip(upper)
        .map(|(l, u)| format!("[{l}, {u}]"))
        .collect::<Vec<_>>()
        .join(" × ")
}

/// How a planner finished.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
#[non_exhaustive]
pub enum PlanStatus {
    /// Converged, and the plan passed verification.
    Solved,
    /// Stopped at the iteration or time limit; the trajectory is the best found.
    MaxIterations,
    /// No admissible trajectory was found (or none exists: see [`Plan::detail`]).
    Infeasible,
    /// The planner converged, but the independent check of [`crate::plan::verify()`] found
    /// a collision, a bound or a dynamics defect; [`Plan::verification`] says where.
    FailedVerification,
}

impl PlanStatus {
    /// Whether the plan may be tracked.
    pub fn is_solved(self) -> bool {
        self == PlanStatus::Solved
    }

    /// The status as written in files (its serde name).
    pub fn as_str(self) -> &'static str {
        match self {
            PlanStatus::Solved => "solved",
            PlanStatus::MaxIterations => "max_iterations",
            PlanStatus::Infeasible => "infeasible",
            PlanStatus::FailedVerification => "failed_verification",
        }
    }
}

/// Solver statistics of a plan.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PlanStats {
    /// Objective value.
    pub cost: f64,
    /// Largest constraint violation.
    pub constraint_violation: f64,
    /// Iterations (inner iterations for ALTRO, batches for BIT*).
    pub iterations: usize,
    /// Wall-clock time spent (s).
    pub solve_time: f64,
}

/// A planner's result: a status, the reference trajectory and statistics.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Plan {
    /// How the planner finished.
    pub status: PlanStatus,
    /// `(x_d, u_d)`.
    pub trajectory: Trajectory,
    /// Solver statistics.
    pub stats: PlanStats,
    /// The independent check of the trajectory (absent when there was nothing to check).
    pub verification: Option<Verification>,
    /// The search graph (BIT*), for figures.
    pub graph: Option<SearchGraph>,
    /// Why the plan is infeasible or unverified, in words.
    pub detail: Option<String>,
}

impl Plan {
    /// A plan that did not start: status [`PlanStatus::Infeasible`], the start held.
    pub fn infeasible(problem: &PlanningProblem<'_>, detail: String) -> Result<Self> {
        let system = problem.model.system();
        let n = system.state_dim();
        let trajectory = Trajectory::new(
            vec![0.0],
            DMatrix::from_column_slice(n, 1, problem.start.as_slice()),
            DMatrix::from_column_slice(system.input_dim(), 1, system.trim_input().as_slice()),
            system.angle_coordinates().to_vec(),
        )?;
        Ok(Self {
            status: PlanStatus::Infeasible,
            trajectory,
            stats: PlanStats {
                cost: f64::INFINITY,
                constraint_violation: f64::INFINITY,
                iterations: 0,
                solve_time: 0.0,
            },
            verification: None,
            graph: None,
            detail: Some(detail),
        })
    }
}

/// The problem-level settings a world file gives a planner: horizon, step, budget and the
/// tube radius used until a certificate supplies one.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ProblemSettings {
    /// Planning horizon (s) (ALTRO: the fixed duration; BIT*: unused).
    pub horizon: f64,
    /// Discretisation step (s).
    pub time_step: f64,
    /// Wall-clock budget (s).
    pub time_budget: f64,
    /// Tube radius `ρ` (m) when no certificate gives one (`cl1 plan --rho` overrides it).
    pub tube_radius: f64,
}

/// The settings of a planner that does not state its own: 10 s at 0.1 s, 10 s of wall
/// clock, `ρ = 0.25` m.
impl Default for ProblemSettings {
    fn default() -> Self {
        Self {
            horizon: 10.0,
            time_step: 0.1,
            time_budget: 10.0,
            tube_radius: 0.25,
        }
    }
}

impl ProblemSettings {
    /// The knot count `horizon / time_step` (rounded as the solver rounds it).
    pub fn knots(&self) -> f64 {
        (self.horizon / self.time_step).round().max(1.0) + 1.0
    }

    /// Checks the values, naming the first bad field: finite and positive, a budget of at
    /// most [`limits::MAX_TIME_BUDGET`].
    pub fn validate(&self) -> Result<()> {
        for (name, v) in [
            ("horizon", self.horizon),
            ("time_step", self.time_step),
            ("time_budget", self.time_budget),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err(Error::setting(
                    name,
                    format!("expected a finite number > 0 (s), got {}", limits::num(v)),
                ));
            }
        }
        if self.time_budget > limits::MAX_TIME_BUDGET {
            return Err(Error::setting(
                "time_budget",
                format!(
                    "expected at most {} s of wall clock, got {}",
                    limits::num(limits::MAX_TIME_BUDGET),
                    limits::num(self.time_budget)
                ),
            ));
        }
        if self.time_step > self.horizon {
            return Err(Error::setting(
                "time_step",
                format!(
                    "expected a step ≤ the horizon {} s, got {}",
                    limits::num(self.horizon),
                    limits::num(self.time_step)
                ),
            ));
        }
        if !(self.tube_radius.is_finite()
            && self.tube_radius >= 0.0
            && self.tube_radius <= limits::MAX_MAGNITUDE)
        {
            return Err(Error::setting(
                "tube_radius",
                format!(
                    "expected a radius in [0, {}] (m), got {}",
                    limits::num(limits::MAX_MAGNITUDE),
                    limits::num(self.tube_radius)
                ),
            ));
        }
        Ok(())
    }
}

/// A motion planner over the learned model that keeps the tube clear of obstacles.
///
/// One required method; a planner reports non-convergence through [`PlanStatus`], and
/// returns an error only for a malformed problem.
pub trait Planner: Send + Sync + Debug {
    /// The registered name (the world file's `type`).
    fn name(&self) -> &str;
    /// Plans from `problem.start` to `problem.goal`.
    fn plan(&self, problem: &PlanningProblem<'_>) -> Result<Plan>;
    /// The horizon, step, budget and default tube radius the world file chose, if any.
    fn problem_settings(&self) -> Option<&ProblemSettings> {
        None
    }
    /// Which of a certificate's tubes an experiment hands it (`[planner] tube`; theory.md
    /// §8.3). By default the decaying ones.
    fn tube_shape(&self) -> TubeShape {
        TubeShape::Decaying
    }
    /// Whether its plans end at rest: the last knot an equilibrium of the planner's model
    /// under the input held after the end, `f(x_N) + B(x_N)(u_N + ν(x_N)) = 0` (`end_at_rest`;
    /// theory.md §8.4). By default: no.
    fn end_at_rest(&self) -> bool {
        false
    }
    /// The work one [`plan`](Self::plan) call asks for, estimated before it is spent (the
    /// world-file layer refuses it beyond its limits). By default: the fixed horizon's knots.
    fn work(&self) -> PlannerWork {
        PlannerWork {
            knots: self.problem_settings().map_or(0.0, ProblemSettings::knots),
            duration: self.problem_settings().map_or(0.0, |s| s.horizon),
            batches: 0,
            batch_size: 0,
        }
    }
}

/// What a planner will allocate and search, from its settings alone.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlannerWork {
    /// Knots of the longest trajectory it solves for (a fixed horizon, or a sampling
    /// planner's longest steered edge).
    pub knots: f64,
    /// The plan's duration (s) when it is fixed in advance, 0 when the search decides it.
    pub duration: f64,
    /// Sampling batches (0 for a planner that does not sample).
    pub batches: usize,
    /// Samples per batch.
    pub batch_size: usize,
}
