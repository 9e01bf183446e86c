//! Planning with tubes (theory.md §8): the [`Planner`] trait, the planning problem and the plan;
//! ALTRO (§8.1) and kinodynamic BIT* with ALTRO steering (§8.2), both keeping the tube of
//! §8.3 clear — constant, or decaying in time ([`TubeProfile`], [`StateTube`], [`TubeShape`]) —
//! optionally ending at rest (§8.4, [`rest`]), and the independent [`verify()`] every plan
//! passes before it is called solved.
//!
//! # Implementing a planner
//!
//! A planner turns a [`PlanningProblem`] into a [`Plan`]; it reports non-convergence through
//! [`PlanStatus`] and leaves the final word to [`verify()`]. A planner that drives the Dubins
//! car straight ahead at its start speed (`θ = 0`, `u = 0` keep `ẋ = v`):
//!
//! ```
//! use std::sync::Arc;
//! use std::time::Duration;
//!
//! use cl1::plan::{GoalRegion, Plan, PlanStats, PlanStatus, Planner, PlanningProblem,
//!                 TubeProfile, VerifySettings, verify};
//! use cl1::{ControlAffineSystem, LearnedModel, Region, Result, Trajectory, World};
//! use nalgebra::{DMatrix, DVector, Point2};
//!
//! #[derive(Debug)]
//! struct StraightAhead;
//!
//! impl Planner for StraightAhead {
//!     fn name(&self) -> &str {
//!         "straight_ahead"
//!     }
//!     fn plan(&self, problem: &PlanningProblem<'_>) -> Result<Plan> {
//!         let k = (problem.horizon / problem.time_step).round() as usize + 1;
//!         let v = problem.start[3];
//!         let times: Vec<f64> = (0..k).map(|i| i as f64 * problem.time_step).collect();
//!         let states = DMatrix::from_fn(4, k, |r, c| match r {
//!             0 => problem.start[0] + v * times[c],
//!             r => problem.start[r],
//!         });
//!         let trajectory = Trajectory::new(times, states, DMatrix::zeros(2, k), vec![2])?;
//!         let check = verify(problem, &trajectory, &VerifySettings::default());
//!         Ok(Plan {
//!             status: if check.passed { PlanStatus::Solved } else { PlanStatus::FailedVerification },
//!             trajectory,
//!             stats: PlanStats { cost: 0.0, constraint_violation: 0.0, iterations: 1, solve_time: 0.0 },
//!             verification: Some(check),
//!             graph: None,
//!             detail: None,
//!         })
//!     }
//! }
//!
//! let car: Arc<dyn ControlAffineSystem> =
//!     Arc::new(cl1_systems::DubinsCar::new(Default::default())?);
//! let model = LearnedModel::nominal(Arc::clone(&car));
//! let world = World::new(Region { min: [-1.0, -2.0], max: [10.0, 2.0] }, vec![])?;
//! let problem = PlanningProblem {
//!     model: &model,
//!     world: &world,
//!     start: DVector::from_vec(vec![0.0, 0.0, 0.0, 1.5]),
//!     goal: GoalRegion { position: Point2::new(6.0, 0.0), radius: 0.5 },
//!     tube: TubeProfile::Constant(0.1),
//!     vehicle_radius: car.vehicle_radius(),
//!     state_bounds: car.state_bounds(),
//!     state_tube: None,
//!     input_bounds: car.input_bounds(),
//!     horizon: 4.0,
//!     time_step: 0.1,
//!     time_budget: Duration::from_secs(1),
//!     seed: 0,
//! };
//! let plan = StraightAhead.plan(&problem)?;
//! // 1.5 m/s for 4 s ends at x = 6: inside the goal, clear of the (absent) obstacles.
//! assert_eq!(plan.status, PlanStatus::Solved, "{:?}", plan.verification);
//! # Ok::<(), cl1::Error>(())
//! ```

pub mod altro;
pub mod bit_star;
mod graph;
mod knot_tube;
mod observer;
mod preflight;
mod problem;
pub mod rest;
mod state_tube;
mod tube_shape;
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
pub use rest::{REST_TOLERANCE, RestPoint, nearest_rest, rest_excluded};
pub use state_tube::StateTube;
pub use tube_shape::TubeShape;
pub use verify::{Verification, VerificationFailure, VerifySettings, verify};
