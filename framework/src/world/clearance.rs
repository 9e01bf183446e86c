//! Clearance queries: signed clearance of a point, free discs, and path checks.

use nalgebra::{Point2, Vector2};
use serde::{Deserialize, Serialize};

use super::World;

/// The nearest obstacle surface point to a query point.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NearestObstacle {
    /// The nearest point on the obstacle surface.
    pub point: Point2<f64>,
    /// Signed clearance of the query point (negative inside).
    pub clearance: f64,
    /// Index of the obstacle in the world's list.
    pub obstacle: usize,
    /// `∇c(p)`: the unit direction in which the clearance grows fastest.
    pub gradient: Vector2<f64>,
}

/// The outcome of checking a path against a required clearance.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PathCheck {
    /// Whether every point of the path keeps the required clearance.
    pub clear: bool,
    /// The smallest clearance met along the path (at the sampled points).
    pub min_clearance: f64,
    /// Where the smallest clearance was met.
    pub worst_point: [f64; 2],
    /// The first point below the required clearance, with the index of its segment.
    pub first_violation: Option<(usize, [f64; 2])>,
}

impl World {
    /// Signed clearance `c(p)`: distance to the nearest obstacle surface, negative inside an
    /// obstacle, `+∞` in a world without obstacles.
    pub fn clearance(&self, p: &Point2<f64>) -> f64 {
        self.scene.nearest(*p).map_or(f64::INFINITY, |(_, d, _)| d)
    }

    /// The nearest obstacle point, the signed clearance and its gradient (for planner
    /// constraints); `None` in a world without obstacles.
    pub fn nearest_obstacle(&self, p: &Point2<f64>) -> Option<NearestObstacle> {
        let (q, d, i) = self.scene.nearest(*p)?;
        let diff = p - q;
        let norm = diff.norm();
        let gradient = if norm > 0.0 {
            // Outside, c grows away from q; inside (d < 0), towards q.
            if d >= 0.0 { diff / norm } else { -diff / norm }
        } else {
            Vector2::zeros()
        };
        Some(NearestObstacle {
            point: q,
            clearance: d,
            obstacle: i,
            gradient,
        })
    }

    /// Whether a disc of radius `r` centred at `p` touches no obstacle.
    pub fn disc_is_free(&self, p: &Point2<f64>, r: f64) -> bool {
        self.clearance(p) >= r
    }

    /// Checks that the polyline through `points` keeps clearance `≥ required` everywhere,
    /// not only at the points: each segment is walked by sphere tracing, stepping
    /// `max(|c − required|, min_step)`: no point whose verdict differs from the sampled
    /// ones is skipped, up to violations shallower than `min_step`. The reported minimum is
    /// over the sampled points.
    pub fn check_path(&self, points: &[Point2<f64>], required: f64, min_step: f64) -> PathCheck {
        let min_step = min_step.max(1e-9);
        let mut check = PathCheck {
            clear: true,
            min_clearance: f64::INFINITY,
            worst_point: points.first().map_or([0.0; 2], |p| [p.x, p.y]),
            first_violation: None,
        };
        let visit = |seg: usize, p: Point2<f64>, check: &mut PathCheck| -> f64 {
            let c = self.clearance(&p);
            if c < check.min_clearance {
                check.min_clearance = c;
                check.worst_point = [p.x, p.y];
            }
            if c < required && check.first_violation.is_none() {
                check.clear = false;
                check.first_violation = Some((seg, [p.x, p.y]));
            }
            c
        };
        if points.len() == 1 {
            visit(0, points[0], &mut check);
        }
        for (seg, w) in points.windows(2).enumerate() {
            let (a, b) = (w[0], w[1]);
            let length = (b - a).norm();
            let mut s = 0.0;
            loop {
                let p = if length > 0.0 {
                    a + (b - a) * (s / length)
                } else {
                    a
                };
                let c = visit(seg, p, &mut check);
                if s >= length {
                    break;
                }
                // Within |c − required| of p the verdict cannot change (c is 1-Lipschitz).
                s = (s + (c - required).abs().max(min_step)).min(length);
            }
        }
        check
    }
}

#[cfg(test)]
mod tests {
    use super::super::{Region, Shape, World};
    use nalgebra::Point2;

    fn world() -> World {
        World::new(
            Region {
                min: [-10.0, -10.0],
                max: [10.0, 10.0],
            },
            vec![
                Shape::Circle {
                    center: [0.0, 0.0],
                    radius: 1.0,
                },
                Shape::Box {
                    center: [5.0, 0.0],
                    half_extents: [1.0, 0.5],
                    angle: std::f64::consts::FRAC_PI_2,
                },
                Shape::Polygon {
                    vertices: vec![[-6.0, -1.0], [-4.0, -1.0], [-5.0, 1.0]],
                },
                Shape::Wall {
                    points: vec![[-5.0, 5.0], [5.0, 5.0], [5.0, 8.0]],
                    thickness: 0.2,
                },
            ],
        )
        .unwrap()
    }

    #[test]
    fn clearance_matches_analytic_distances() {
        let w = world();
        // Circle: |p| − 1, inside negative.
        assert!((w.clearance(&Point2::new(0.0, -3.0)) - 2.0).abs() < 1e-9);
        assert!((w.clearance(&Point2::new(0.3, 0.0)) + 0.7).abs() < 1e-9);
        // Box rotated by 90°: its half extent along x is now 0.5.
        assert!((w.clearance(&Point2::new(6.5, 0.0)) - 1.0).abs() < 1e-9);
        assert!((w.clearance(&Point2::new(5.0, 2.0)) - 1.0).abs() < 1e-9);
        // Wall: distance to the polyline minus half the thickness.
        assert!((w.clearance(&Point2::new(0.0, 4.0)) - 0.9).abs() < 1e-9);
        assert!((w.clearance(&Point2::new(6.0, 7.0)) - 0.9).abs() < 1e-9);
        // Polygon: below the bottom edge y = −1.
        assert!((w.clearance(&Point2::new(-5.0, -2.5)) - 1.5).abs() < 1e-9);
        assert!(w.clearance(&Point2::new(-5.0, 0.0)) < 0.0);
    }

    #[test]
    fn clearance_is_negative_where_the_projection_has_no_direction() {
        let w = world();
        // The disc's centre, and points on the wall's axis (its segments, a joint).
        for (p, depth, obstacle) in [
            (Point2::new(0.0, 0.0), 1.0, 0),
            (Point2::new(0.0, 5.0), 0.1, 3),
            (Point2::new(5.0, 5.0), 0.1, 3),
        ] {
            let n = w.nearest_obstacle(&p).unwrap();
            assert_eq!(n.obstacle, obstacle, "{p}");
            assert!((n.clearance + depth).abs() < 1e-6, "{p}: {}", n.clearance);
            assert!(n.point.x.is_finite() && n.point.y.is_finite());
        }
    }

    #[test]
    fn many_overlapping_capsules_build_and_answer_quickly() {
        // 20 000 capsules in a 0.2 m square, each overlapping every other.
        let points: Vec<[f64; 2]> = (0..20_001)
            .map(|i| [0.2 * f64::from(i % 2), 0.2 * f64::from(i) / 20_001.0])
            .collect();
        let w = World::new(
            Region {
                min: [-1.0, -1.0],
                max: [1.0, 1.0],
            },
            vec![Shape::Wall {
                points,
                thickness: 0.05,
            }],
        )
        .unwrap();
        assert!((w.clearance(&Point2::new(0.1, 0.9)) - 0.675).abs() < 1e-3);
        assert!(w.clearance(&Point2::new(0.1, 0.1)) < 0.0);
    }

    #[test]
    fn nearest_point_and_gradient_point_away_from_the_obstacle() {
        let w = world();
        let n = w.nearest_obstacle(&Point2::new(0.0, 2.0)).unwrap();
        assert_eq!(n.obstacle, 0);
        assert!((n.point - Point2::new(0.0, 1.0)).norm() < 1e-9);
        assert!((n.gradient.y - 1.0).abs() < 1e-9);
        let inside = w.nearest_obstacle(&Point2::new(0.0, 0.5)).unwrap();
        assert!(inside.clearance < 0.0 && (inside.gradient.y - 1.0).abs() < 1e-9);
        // The gradient agrees with central differences of the clearance.
        let p = Point2::new(2.3, 1.7);
        let g = w.nearest_obstacle(&p).unwrap().gradient;
        let h = 1e-6;
        let gx = (w.clearance(&Point2::new(p.x + h, p.y))
            - w.clearance(&Point2::new(p.x - h, p.y)))
            / (2.0 * h);
        let gy = (w.clearance(&Point2::new(p.x, p.y + h))
            - w.clearance(&Point2::new(p.x, p.y - h)))
            / (2.0 * h);
        assert!((g.x - gx).abs() < 1e-6 && (g.y - gy).abs() < 1e-6);
    }

    #[test]
    fn discs_and_paths() {
        let w = world();
        assert!(w.disc_is_free(&Point2::new(0.0, 2.0), 0.99));
        assert!(!w.disc_is_free(&Point2::new(0.0, 2.0), 1.01));
        // A path whose knots are all clear but which passes through the circle between them.
        let path = [Point2::new(-3.0, 0.0), Point2::new(3.0, 0.0)];
        let check = w.check_path(&path, 0.1, 1e-3);
        assert!(!check.clear);
        assert!(check.min_clearance < 0.0);
        let (seg, p) = check.first_violation.unwrap();
        assert_eq!(seg, 0);
        assert!((p[0] + 1.1).abs() < 2e-3, "first violation at x = {}", p[0]);
        // Grazing the circle at distance 1.5 from its centre: clear for 0.4, not for 0.6.
        let graze = [Point2::new(-3.0, 1.5), Point2::new(3.0, 1.5)];
        assert!(w.check_path(&graze, 0.4, 1e-3).clear);
        let tight = w.check_path(&graze, 0.6, 1e-3);
        assert!(!tight.clear && (tight.min_clearance - 0.5).abs() < 1e-3);
    }

    #[test]
    fn empty_world_is_free_everywhere() {
        let w = World::new(
            Region {
                min: [0.0, 0.0],
                max: [1.0, 1.0],
            },
            vec![],
        )
        .unwrap();
        assert_eq!(w.clearance(&Point2::new(0.5, 0.5)), f64::INFINITY);
        assert!(w.nearest_obstacle(&Point2::new(0.5, 0.5)).is_none());
        assert!(
            w.check_path(&[Point2::new(0.0, 0.0), Point2::new(1.0, 1.0)], 1.0, 1e-3)
                .clear
        );
    }

    #[test]
    fn bad_geometry_is_rejected_with_the_field() {
        let err = World::new(
            Region {
                min: [0.0, 0.0],
                max: [1.0, 1.0],
            },
            vec![Shape::Circle {
                center: [0.0, 0.0],
                radius: 0.0,
            }],
        )
        .unwrap_err();
        assert!(err.to_string().contains("obstacles[0].radius"), "{err}");
        assert!(
            World::new(
                Region {
                    min: [1.0, 0.0],
                    max: [0.0, 1.0]
                },
                vec![]
            )
            .is_err()
        );
    }
}
