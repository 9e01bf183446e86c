//! ALTRO: augmented-Lagrangian iLQR (Howell, Jackson, Manchester 2019; theory.md §8.1) on the
//! RK4-discretised learned model, with the tube's obstacle and bound constraints (§8.3).
//!
//! ```text
//! min  ½(x_N−x_g)ᵀQ_f(x_N−x_g) + Σ_k ½(x_k−x_g)ᵀQ(x_k−x_g) + ½(u_k−u_ref)ᵀR(u_k−u_ref)
//! s.t. x_{k+1} = φ(x_k, u_k),  c_I(x_k, u_k) ≤ 0,  c_E(x_N) = 0
//!      [end_at_rest: f(x_N) + B(x_N)(u_N + ν(x_N)) = 0,  u_N within the input bounds]
//! ```
//!
//! Obstacles are inflated by `ρ(t_k) + r_vehicle` (plus a small safety margin),
//! bounds are the tightened ones of the problem, and the terminal constraint holds the
//! position only (the car need not stop) or the whole state (BIT* edges). With
//! `end_at_rest` (theory.md §8.4) the last knot must also be an equilibrium of the learned
//! model under a terminal input `u_N` that the solver chooses (`equilibrium.rs`), and the plan
//! holds `(x_N, u_N)` after its end.

mod cholesky;
mod constraints;
mod duals;
mod dynamics;
mod equilibrium;
mod expansion;
mod ilqr;
mod planner;
mod settings;
mod solver;

pub use constraints::{ConstraintSet, Gradient, Terminal};
pub use planner::AltroPlanner;
pub(crate) use planner::{prefix, rest_excluded_at_goal};
pub use settings::AltroSettings;
pub use solver::{Altro, AltroOutcome, AltroStatus, Initialization, SolveRequest};
