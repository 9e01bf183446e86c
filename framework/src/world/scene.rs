//! The rapier2d side of the world: obstacles as standalone colliders indexed by a bounding
//! volume hierarchy, queried through rapier's `QueryPipeline`.
//!
//! This is the only module that sees rapier's (glam) math types; everything it returns is
//! nalgebra. Walls become one capsule per segment (radius = thickness/2), polygons convex
//! hulls, boxes rotated cuboids, circles balls.
//!
//! The obstacles never move and never collide with one another, so no collision pipeline runs:
//! the hierarchy is built once from the colliders' bounding boxes (binned SAH, `O(n log n)`),
//! and nothing enumerates overlapping pairs (which the consecutive capsules of a dense wall
//! have by the million: a broad phase over them is quadratic in time and memory).

use nalgebra::Point2;
use rapier2d::parry::partitioning::{Bvh, BvhBuildStrategy};
use rapier2d::parry::query::DefaultQueryDispatcher;
use rapier2d::prelude::*;

use super::shape::Shape;

/// The colliders with their hierarchy, ready for queries.
pub(super) struct Scene {
    bodies: RigidBodySet,
    colliders: ColliderSet,
    bvh: Bvh,
    /// Which obstacle (index into the world's list) each collider came from, by the
    /// collider's index.
    owners: Vec<usize>,
}

impl std::fmt::Debug for Scene {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Scene")
            .field("colliders", &self.colliders.len())
            .finish()
    }
}

fn v(x: f64, y: f64) -> Vector {
    Vector::new(x, y)
}

/// The colliders of one validated shape.
fn colliders_of(shape: &Shape) -> Vec<Collider> {
    match shape {
        Shape::Circle { center, radius } => vec![
            ColliderBuilder::ball(*radius)
                .translation(v(center[0], center[1]))
                .build(),
        ],
        Shape::Box {
            center,
            half_extents,
            angle,
        } => vec![
            ColliderBuilder::cuboid(half_extents[0], half_extents[1])
                .translation(v(center[0], center[1]))
                .rotation(*angle)
                .build(),
        ],
        Shape::Polygon { vertices } => {
            let pts: Vec<Vector> = vertices.iter().map(|p| v(p[0], p[1])).collect();
            // Validation guarantees a non-degenerate convex polygon, so the hull exists.
            ColliderBuilder::convex_hull(&pts)
                .map(|b| b.build())
                .into_iter()
                .collect()
        }
        Shape::Wall { points, thickness } => points
            .windows(2)
            .map(|w| {
                ColliderBuilder::capsule_from_endpoints(
                    v(w[0][0], w[0][1]),
                    v(w[1][0], w[1][1]),
                    0.5 * thickness,
                )
                .build()
            })
            .collect(),
    }
}

/// The index a collider has in its set (and in the hierarchy's leaves).
fn index(h: ColliderHandle) -> usize {
    h.into_raw_parts().0 as usize
}

impl Scene {
    /// Builds the colliders of every shape and the hierarchy over their bounding boxes.
    pub(super) fn new(shapes: &[Shape]) -> Self {
        let bodies = RigidBodySet::new();
        let mut colliders = ColliderSet::new();
        let mut owners = Vec::new();
        for (i, s) in shapes.iter().enumerate() {
            for c in colliders_of(s) {
                let h = colliders.insert(c);
                let k = index(h);
                if owners.len() <= k {
                    owners.resize(k + 1, usize::MAX);
                }
                owners[k] = i;
            }
        }
        let bvh = Bvh::from_iter(
            BvhBuildStrategy::Binned,
            colliders.iter().map(|(h, c)| (index(h), c.compute_aabb())),
        );
        Self {
            bodies,
            colliders,
            bvh,
            owners,
        }
    }

    fn owner(&self, h: ColliderHandle) -> usize {
        self.owners.get(index(h)).copied().unwrap_or(usize::MAX)
    }

    fn query_pipeline(&self) -> QueryPipeline<'_> {
        QueryPipeline {
            dispatcher: &DefaultQueryDispatcher,
            bvh: &self.bvh,
            bodies: &self.bodies,
            colliders: &self.colliders,
            filter: QueryFilter::default(),
        }
    }

    /// The nearest obstacle-surface point to `p`, its signed distance (negative inside) and
    /// the obstacle's index; `None` when there are no obstacles.
    ///
    /// Outside every obstacle the distance is rapier's exact point projection onto the
    /// union. Inside, it is minus the largest depth among the colliders containing `p`
    /// (exact for one obstacle, a lower bound on the depth into overlapping ones), and always
    /// strictly negative: a point on a ball's centre or a capsule's axis, where the projection
    /// has no direction, is projected from a point beside it.
    pub(super) fn nearest(&self, p: Point2<f64>) -> Option<(Point2<f64>, f64, usize)> {
        let qp = self.query_pipeline();
        let pv = v(p.x, p.y);
        let mut deepest: Option<(Point2<f64>, f64, usize)> = None;
        for (h, co) in qp.intersect_point(pv) {
            let (q, depth) = inside_projection(co, p);
            if deepest.is_none_or(|(_, d, _)| -depth < d) {
                deepest = Some((q, -depth, self.owner(h)));
            }
        }
        if deepest.is_some() {
            return deepest;
        }
        let (h, proj) = qp.project_point(pv, Real::MAX, true)?;
        let q = Point2::new(proj.point.x, proj.point.y);
        Some((q, (q - p).norm(), self.owner(h)))
    }
}

/// The boundary point of `co` nearest to `p` (inside it) and the depth of `p`, positive.
fn inside_projection(co: &Collider, p: Point2<f64>) -> (Point2<f64>, f64) {
    let project = |x: Point2<f64>| {
        let proj = co.shape().project_point(co.position(), v(x.x, x.y), false);
        Point2::new(proj.point.x, proj.point.y)
    };
    let q = project(p);
    let depth = (q - p).norm();
    if q.x.is_finite() && q.y.is_finite() && depth > 0.0 {
        return (q, depth);
    }
    // No direction at `p` (a ball's centre, a capsule's axis): project a point beside it,
    // within rounding of `p`, and measure the depth from `p` itself.
    let eps = 1e-9 * p.x.abs().max(p.y.abs()).max(1.0);
    for (dx, dy) in [(1.0, 0.0), (0.0, 1.0), (-1.0, 0.0), (0.0, -1.0)] {
        let q = project(Point2::new(p.x + dx * eps, p.y + dy * eps));
        let depth = (q - p).norm();
        if q.x.is_finite() && q.y.is_finite() && depth > 0.0 {
            return (q, depth);
        }
    }
    (p, f64::MIN_POSITIVE)
}
