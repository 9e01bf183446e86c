//! The rapier2d side of the world: obstacles as standalone colliders indexed by the broad
//! phase, queried through rapier's `QueryPipeline`.
//!
//! This is the only module that sees rapier's (glam) math types; everything it returns is
//! nalgebra. Walls become one capsule per segment (radius = thickness/2), polygons convex
//! hulls, boxes rotated cuboids, circles balls.

use nalgebra::Point2;
use rapier2d::prelude::*;

use super::shape::Shape;

/// The collider set with its broad phase, ready for queries.
pub(super) struct Scene {
    bodies: RigidBodySet,
    colliders: ColliderSet,
    broad_phase: BroadPhaseBvh,
    narrow_phase: NarrowPhase,
    /// Which obstacle (index into the world's list) each collider came from.
    owners: Vec<(ColliderHandle, usize)>,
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

impl Scene {
    /// Builds the colliders of every shape and indexes them (one collision-pipeline update,
    /// without which rapier's queries see nothing).
    pub(super) fn new(shapes: &[Shape]) -> Self {
        let mut bodies = RigidBodySet::new();
        let mut colliders = ColliderSet::new();
        let mut owners = Vec::new();
        for (i, s) in shapes.iter().enumerate() {
            for c in colliders_of(s) {
                owners.push((colliders.insert(c), i));
            }
        }
        let mut broad_phase = BroadPhaseBvh::new();
        let mut narrow_phase = NarrowPhase::new();
        CollisionPipeline::new().step(
            IntegrationParameters::default().prediction_distance(),
            &mut IslandManager::new(),
            &mut broad_phase,
            &mut narrow_phase,
            &mut bodies,
            &mut colliders,
            &(),
            &(),
        );
        Self {
            bodies,
            colliders,
            broad_phase,
            narrow_phase,
            owners,
        }
    }

    fn owner(&self, h: ColliderHandle) -> usize {
        self.owners
            .iter()
            .find(|(c, _)| *c == h)
            .map_or(usize::MAX, |(_, i)| *i)
    }

    /// The nearest obstacle-surface point to `p`, its signed distance (negative inside) and
    /// the obstacle's index; `None` when there are no obstacles.
    ///
    /// Outside every obstacle the distance is rapier's exact point projection onto the
    /// union. Inside, it is minus the largest depth among the colliders containing `p`
    /// (exact for one obstacle, a lower bound on the depth into overlapping ones).
    pub(super) fn nearest(&self, p: Point2<f64>) -> Option<(Point2<f64>, f64, usize)> {
        let qp = self.broad_phase.as_query_pipeline(
            self.narrow_phase.query_dispatcher(),
            &self.bodies,
            &self.colliders,
            QueryFilter::default(),
        );
        let pv = v(p.x, p.y);
        let mut deepest: Option<(Point2<f64>, f64, usize)> = None;
        for (h, co) in qp.intersect_point(pv) {
            let proj = co.shape().project_point(co.position(), pv, false);
            let q = Point2::new(proj.point.x, proj.point.y);
            let depth = (q - p).norm();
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
