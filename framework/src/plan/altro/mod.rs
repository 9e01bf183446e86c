//! ALTRO: augmented-Lagrangian iLQR (Howell, Jackson, Manchester 2019; theory.md §8.1) on the
//! RK4-discretised learned model, with the tube's obstacle and bound constraints (§8.3).
//!
//! ```text
//! min  ½(x_N−x_g)ᵀQ_f(x_N−x_g) + Σ_k ½(x_k−x_g)ᵀQ(x_k−x_g) + ½(u_k−u_ref)ᵀR(u_k−u_ref)
//! s.t. x_{k+1} = φ(x_k, u_k),  c_I(x_k, u_k) ≤ 0,  c_E(x_N) = 0
//! ```
//!
//! Obstacles are inflated by `ρ(t_k) + r_vehicle` (plus a small safety margin),
//! bounds are the tightened ones of the problem, and the terminal constraint holds the
//! position only (the car cannot stop) or the whole state (BIT* edges).

mod cholesky;
mod constraints;
mod duals;
mod dynamics;
mod expansion;
mod ilqr;
mod planner;
mod settings;
mod solver;

pub use constraints::{ConstraintSet, Gradient, Terminal};
pub use planner::AltroPlanner;
pub(crate) use planner::prefix;
pub use settings::AltroSettings;
pub use solver::{Altro, AltroOutcome, AltroStatus, Initialization, SolveRequest};
