//! What a planner is given and what it returns (math.md §8, §8.3).
//!
//! The problem carries the *learned* model `f̄ = f + Bν` (never the true `h`), the world, the
//! start, the goal region, the tube (a constant radius `ρ` or the decaying ultimate bound
//! capped by `ρ`), the vehicle radius, bounds already tightened by the tube, the horizon and
//! step, a wall-clock budget and a seed. Obstacles are to be cleared by `r + ρ(t) + r_vehicle`.

use std::fmt::Debug;
use std::time::Duration;

use nalgebra::{DVector, Point2};
use serde::{Deserialize, Serialize};

use crate::error::Result;
use crate::learned::LearnedModel;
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
    /// Samples `(t, δ̂(t))` of the decaying ultimate bound, capped by `ρ` (math.md §8.3).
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
                let k = samples.partition_point(|&(s, _)| s <= t);
                let r = match k {
                    0 => samples.first().map_or(*rho, |s| s.1),
                    k if k >= samples.len() => samples.last().map_or(*rho, |s| s.1),
                    k => {
                        let (t0, r0) = samples[k - 1];
                        let (t1, r1) = samples[k];
                        r0 + (r1 - r0) * (t - t0) / (t1 - t0)
                    }
                };
                r.min(*rho)
            }
        }
    }

    /// The largest radius over the whole plan (`ρ`).
    pub fn max_radius(&self) -> f64 {
        match self {
            TubeProfile::Constant(rho) | TubeProfile::Decaying { rho, .. } => *rho,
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
    /// State bounds, already tightened by the tube.
    pub state_bounds: Bounds,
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

/// How a planner finished.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PlanStatus {
    /// Converged, and the plan passed verification.
    Solved,
    /// Stopped at the iteration or time limit; the trajectory is the best found.
    MaxIterations,
    /// No admissible trajectory was found.
    Infeasible,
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
#[derive(Debug, Clone)]
pub struct Plan {
    /// How the planner finished.
    pub status: PlanStatus,
    /// `(x_d, u_d)`.
    pub trajectory: Trajectory,
    /// Solver statistics.
    pub stats: PlanStats,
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
}
