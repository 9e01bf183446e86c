//! The search graph a sampling planner keeps for figures (the paper's Fig. 5 draws BIT*'s).

use serde::{Deserialize, Serialize};

/// Vertices, samples and edges of a search, in the plane.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct SearchGraph {
    /// Positions of the tree's vertices.
    pub vertices: Vec<[f64; 2]>,
    /// Unconnected samples left at the end.
    pub samples: Vec<[f64; 2]>,
    /// Each tree edge as the polyline of its steered trajectory.
    pub edges: Vec<Vec<[f64; 2]>>,
}
