//! placeholder
use serde::{Deserialize, Serialize};
/// BIT* settings.
#[derive(Debug, Clone, Default, Serialize, Deserialize)]
pub struct BitStarSettings {}
/// BIT*.
#[derive(Debug, Clone)]
pub struct BitStarPlanner {}
