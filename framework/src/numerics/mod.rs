//! Small numerical building blocks shared by every stage: boxes, finite differences, angles,
//! the RK4 step.

mod angles;
mod bounds;
pub mod branch_and_bound;
mod finite_diff;
mod interval;
pub mod lapack;
mod projected_lbfgs;
mod rk4;
mod small_cholesky;

pub use angles::{wrap_angle, wrap_angles};
pub use bounds::Bounds;
pub use finite_diff::{CENTRAL_STEP, central_jacobian, central_matrix_derivative};
pub use interval::Interval;
pub use projected_lbfgs::{BoxMinimum, ProjectedLbfgsSettings, Termination, minimize_in_box};
pub use rk4::Rk4;
pub use small_cholesky::{small_cholesky, small_cholesky_solve};
