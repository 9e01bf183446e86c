//! Kinodynamic BIT* with ALTRO steering (math.md §8.2).
mod planner;
pub use planner::{BitStarPlanner, BitStarSettings};
