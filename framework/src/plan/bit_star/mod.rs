//! Kinodynamic BIT* with ALTRO steering (Gammell, Srinivasa, Barfoot 2015; theory.md §8.2).
//!
//! Batches of informed samples, a vertex queue keyed by `g_T(v) + ĥ(v)` and an edge queue
//! keyed by `g_T(v) + ĉ(v,x) + ĥ(x)`, pruning by `c_best`, rewiring; every edge is a
//! two-point boundary-value problem solved by ALTRO with a fixed duration and rejected unless
//! solved and clear of the inflated obstacles. The result concatenates the edges of the best
//! path; the search graph is kept for the figure.

mod planner;
mod search;
mod steer;
mod tree;

pub use planner::{BitStarPlanner, BitStarSettings};
