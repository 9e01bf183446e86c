//! The world over rapier2d: obstacles, bounds, and clearance queries (README.md, "World files").
//!
//! The *signed clearance* of a point `p` is `c(p) = dist(p, ∂O)` outside the obstacle union
//! `O` and `−depth` inside it. A disc of radius `r` at `p` is free iff `c(p) ≥ r`; a tube of
//! radius `ρ` around a path of a vehicle of radius `r_v` is free iff `c ≥ ρ + r_v` along the
//! whole path (theory.md §8.3). Since `c` is 1-Lipschitz outside `O`, a path check can step
//! by `c − r` (sphere tracing) and be exact up to its minimum step.

mod clearance;
mod scene;
mod shape;

use nalgebra::Point2;
use serde::{Deserialize, Serialize};

pub use clearance::{NearestObstacle, PathCheck};
pub use shape::{Shape, ShapeIssue, pair};

use crate::error::{Error, Result};
use scene::Scene;

/// The rectangle the experiment lives in.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Region {
    /// Lower-left corner.
    #[serde(deserialize_with = "pair::deserialize")]
    pub min: [f64; 2],
    /// Upper-right corner.
    #[serde(deserialize_with = "pair::deserialize")]
    pub max: [f64; 2],
}

impl Region {
    /// Whether `p` lies inside, at least `margin` from every edge.
    pub fn contains(&self, p: &Point2<f64>, margin: f64) -> bool {
        p.x >= self.min[0] + margin
            && p.x <= self.max[0] - margin
            && p.y >= self.min[1] + margin
            && p.y <= self.max[1] - margin
    }

    /// Width and height.
    pub fn size(&self) -> [f64; 2] {
        [self.max[0] - self.min[0], self.max[1] - self.min[1]]
    }
}

/// Obstacles and bounds, with rapier's collider set and query pipeline behind the queries.
#[derive(Debug)]
pub struct World {
    bounds: Region,
    obstacles: Vec<Shape>,
    scene: Scene,
}

impl World {
    /// A world from its bounds and obstacles; every shape is validated first.
    pub fn new(bounds: Region, obstacles: Vec<Shape>) -> Result<Self> {
        if !(bounds.min.iter().chain(&bounds.max).all(|v| v.is_finite())
            && bounds.min[0] < bounds.max[0]
            && bounds.min[1] < bounds.max[1])
        {
            return Err(Error::setting(
                "bounds",
                format!(
                    "expected finite min < max, got min {:?}, max {:?}",
                    bounds.min, bounds.max
                ),
            ));
        }
        for (i, s) in obstacles.iter().enumerate() {
            s.validate()
                .map_err(|e| Error::setting(format!("obstacles[{i}].{}", e.field), e.message))?;
        }
        let scene = Scene::new(&obstacles);
        Ok(Self {
            bounds,
            obstacles,
            scene,
        })
    }

    /// The bounding rectangle.
    pub fn bounds(&self) -> &Region {
        &self.bounds
    }

    /// The obstacles, in file order.
    pub fn obstacles(&self) -> &[Shape] {
        &self.obstacles
    }
}

impl Clone for World {
    fn clone(&self) -> Self {
        World::new(self.bounds, self.obstacles.clone()).expect("a valid world rebuilds")
    }
}
