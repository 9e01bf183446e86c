//! Planning with tubes (math.md §8): the [`Planner`] trait, the planning problem and the plan.
//! ALTRO and BIT* implement it in the planning stage.

mod problem;

pub use problem::{GoalRegion, Plan, PlanStats, PlanStatus, Planner, PlanningProblem, TubeProfile};
