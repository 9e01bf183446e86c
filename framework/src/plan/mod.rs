//! Planning with tubes (math.md §8): the [`Planner`] trait, the planning problem and the plan;
//! ALTRO (§8.1) and kinodynamic BIT* with ALTRO steering (§8.2), both keeping the tube of
//! §8.3 clear, and the independent [`verify()`] every plan passes before it is called solved.

pub mod altro;
pub mod bit_star;
mod graph;
mod observer;
mod preflight;
mod problem;
pub mod verify;

pub use altro::{AltroPlanner, AltroSettings};
pub use bit_star::{BitStarPlanner, BitStarSettings};
pub use graph::SearchGraph;
pub use observer::{PlanEvent, PlanObserver};
pub use preflight::preflight;
pub use problem::{
    GoalRegion, Plan, PlanStats, PlanStatus, Planner, PlannerWork, PlanningProblem,
    ProblemSettings, TubeMargins, TubeProfile, interpolate_samples,
};
pub use verify::{Verification, VerificationFailure, VerifySettings, verify};
