//! Obstacle geometry: a closed set of shapes (README.md, "World files"; parry's `TypedShape` habit).
//!
//! * `circle`: centre `c`, radius `r > 0`;
//! * `box`: centre, half extents `(h_x, h_y) > 0`, rotation `angle` (rad, counter-clockwise);
//! * `polygon`: a convex polygon, vertices in either orientation, no three collinear in a row;
//! * `wall`: a polyline with a thickness `w > 0`, occupying every point within `w/2` of it
//!   (a chain of capsules: smooth, so the planner's distance constraints stay differentiable).

use nalgebra::{Point2, Vector2};
use serde::{Deserialize, Serialize};

/// One obstacle.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "shape", rename_all = "snake_case", deny_unknown_fields)]
pub enum Shape {
    /// A disc.
    Circle {
        /// Centre.
        #[serde(deserialize_with = "pair::deserialize")]
        center: [f64; 2],
        /// Radius.
        radius: f64,
    },
    /// A rotated rectangle.
    Box {
        /// Centre.
        #[serde(deserialize_with = "pair::deserialize")]
        center: [f64; 2],
        /// Half side lengths along the box's own axes.
        #[serde(deserialize_with = "pair::deserialize")]
        half_extents: [f64; 2],
        /// Rotation (rad, counter-clockwise).
        #[serde(default)]
        angle: f64,
    },
    /// A convex polygon.
    Polygon {
        /// Vertices, in order (clockwise or counter-clockwise).
        #[serde(deserialize_with = "pair::deserialize_list")]
        vertices: Vec<[f64; 2]>,
    },
    /// A thick polyline.
    Wall {
        /// The polyline's points.
        #[serde(deserialize_with = "pair::deserialize_list")]
        points: Vec<[f64; 2]>,
        /// Full thickness.
        thickness: f64,
    },
}

/// Planar points as written, `[x, y]` exactly. serde reads a fixed-size array by taking its
/// first elements, so `[1.0, 2.0, 3.0]` would be read as `[1.0, 2.0]` with the third number
/// silently dropped; these refuse every other length instead.
pub mod pair {
    use std::fmt;

    use serde::de::{self, Deserializer, IgnoredAny, SeqAccess, Visitor};

    struct PairVisitor;

    impl<'de> Visitor<'de> for PairVisitor {
        type Value = [f64; 2];

        fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
            f.write_str("a pair of numbers [x, y]")
        }

        fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<[f64; 2], A::Error> {
            let x = seq
                .next_element()?
                .ok_or_else(|| de::Error::invalid_length(0, &self))?;
            let y = seq
                .next_element()?
                .ok_or_else(|| de::Error::invalid_length(1, &self))?;
            let mut extra = 0;
            while seq.next_element::<IgnoredAny>()?.is_some() {
                extra += 1;
            }
            if extra > 0 {
                return Err(de::Error::invalid_length(2 + extra, &self));
            }
            Ok([x, y])
        }
    }

    /// One pair `[x, y]`, nothing more or less.
    struct Pair([f64; 2]);

    impl<'de> serde::Deserialize<'de> for Pair {
        fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
            d.deserialize_seq(PairVisitor).map(Pair)
        }
    }

    struct ListVisitor;

    impl<'de> Visitor<'de> for ListVisitor {
        type Value = Vec<[f64; 2]>;

        fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
            f.write_str("a list of pairs of numbers [[x, y], …]")
        }

        fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<Vec<[f64; 2]>, A::Error> {
            let mut out = Vec::with_capacity(seq.size_hint().unwrap_or(0).min(1 << 16));
            while let Some(Pair(p)) = seq.next_element()? {
                out.push(p);
            }
            Ok(out)
        }
    }

    /// `[x, y]`, refusing any other length (for `#[serde(deserialize_with)]`).
    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<[f64; 2], D::Error> {
        d.deserialize_seq(PairVisitor)
    }

    /// `[[x, y], …]`, each pair of exactly two numbers (for `#[serde(deserialize_with)]`).
    pub fn deserialize_list<'de, D: Deserializer<'de>>(d: D) -> Result<Vec<[f64; 2]>, D::Error> {
        d.deserialize_seq(ListVisitor)
    }
}

/// What is wrong with a shape: the offending field (relative to the shape) and a message.
#[derive(Debug, Clone, PartialEq)]
pub struct ShapeIssue {
    /// Field name inside the shape (`radius`, `vertices[2]`, ...).
    pub field: String,
    /// What was expected.
    pub message: String,
}

fn issue(field: impl Into<String>, message: impl Into<String>) -> ShapeIssue {
    ShapeIssue {
        field: field.into(),
        message: message.into(),
    }
}

fn check_point(field: &str, p: &[f64; 2]) -> Result<(), ShapeIssue> {
    if p.iter().all(|v| v.is_finite()) {
        Ok(())
    } else {
        Err(issue(
            field,
            format!("expected finite coordinates, got {p:?}"),
        ))
    }
}

fn check_positive(field: &str, what: &str, v: f64) -> Result<(), ShapeIssue> {
    if v.is_finite() && v > 0.0 {
        Ok(())
    } else {
        Err(issue(
            field,
            format!("expected a positive, finite {what}, got {v}"),
        ))
    }
}

impl Shape {
    /// The shape's kind as written in the file.
    pub fn kind(&self) -> &'static str {
        match self {
            Shape::Circle { .. } => "circle",
            Shape::Box { .. } => "box",
            Shape::Polygon { .. } => "polygon",
            Shape::Wall { .. } => "wall",
        }
    }

    /// The points the shape is made of, as `[limits] max_obstacle_points` counts them: a
    /// polygon's vertices, a wall's points, one for a circle or a box.
    pub fn point_count(&self) -> usize {
        match self {
            Shape::Circle { .. } | Shape::Box { .. } => 1,
            Shape::Polygon { vertices } => vertices.len(),
            Shape::Wall { points, .. } => points.len(),
        }
    }

    /// The field [`Shape::point_count`] counts (relative to the shape).
    pub fn points_field(&self) -> &'static str {
        match self {
            Shape::Circle { .. } | Shape::Box { .. } => "shape",
            Shape::Polygon { .. } => "vertices",
            Shape::Wall { .. } => "points",
        }
    }

    /// Checks the geometry: finite coordinates, positive sizes, a convex polygon with at
    /// least three vertices, a wall with at least two distinct points.
    pub fn validate(&self) -> Result<(), ShapeIssue> {
        match self {
            Shape::Circle { center, radius } => {
                check_point("center", center)?;
                check_positive("radius", "radius", *radius)
            }
            Shape::Box {
                center,
                half_extents,
                angle,
            } => {
                check_point("center", center)?;
                check_positive("half_extents", "half extent", half_extents[0])?;
                check_positive("half_extents", "half extent", half_extents[1])?;
                if angle.is_finite() {
                    Ok(())
                } else {
                    Err(issue(
                        "angle",
                        format!("expected a finite angle in radians, got {angle}"),
                    ))
                }
            }
            Shape::Polygon { vertices } => {
                if vertices.len() < 3 {
                    return Err(issue(
                        "vertices",
                        format!(
                            "a polygon needs at least 3 vertices, got {}",
                            vertices.len()
                        ),
                    ));
                }
                for (i, v) in vertices.iter().enumerate() {
                    check_point(&format!("vertices[{i}]"), v)?;
                }
                check_convex(vertices)
            }
            Shape::Wall { points, thickness } => {
                if points.len() < 2 {
                    return Err(issue(
                        "points",
                        format!("a wall needs at least 2 points, got {}", points.len()),
                    ));
                }
                for (i, p) in points.iter().enumerate() {
                    check_point(&format!("points[{i}]"), p)?;
                }
                for i in 1..points.len() {
                    if points[i] == points[i - 1] {
                        return Err(issue(
                            format!("points[{i}]"),
                            "consecutive wall points must differ".to_string(),
                        ));
                    }
                }
                check_positive("thickness", "thickness", *thickness)
            }
        }
    }

    /// The polygon's vertices in counter-clockwise order, or the box's corners.
    pub fn outline(&self) -> Vec<Point2<f64>> {
        match self {
            Shape::Circle { center, radius } => (0..64)
                .map(|k| {
                    let a = k as f64 / 64.0 * std::f64::consts::TAU;
                    Point2::new(center[0] + radius * a.cos(), center[1] + radius * a.sin())
                })
                .collect(),
            Shape::Box {
                center,
                half_extents,
                angle,
            } => {
                let (s, c) = angle.sin_cos();
                [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)]
                    .iter()
                    .map(|(sx, sy)| {
                        let (lx, ly) = (sx * half_extents[0], sy * half_extents[1]);
                        Point2::new(center[0] + c * lx - s * ly, center[1] + s * lx + c * ly)
                    })
                    .collect()
            }
            Shape::Polygon { vertices } => {
                let mut pts: Vec<Point2<f64>> =
                    vertices.iter().map(|v| Point2::new(v[0], v[1])).collect();
                if signed_area(vertices) < 0.0 {
                    pts.reverse();
                }
                pts
            }
            Shape::Wall { points, .. } => points.iter().map(|v| Point2::new(v[0], v[1])).collect(),
        }
    }
}

fn signed_area(v: &[[f64; 2]]) -> f64 {
    let n = v.len();
    0.5 * (0..n)
        .map(|i| {
            let (a, b) = (v[i], v[(i + 1) % n]);
            a[0] * b[1] - b[0] * a[1]
        })
        .sum::<f64>()
}

/// Convex, non-degenerate: every turn has the same strict orientation and the boundary winds
/// once (no star polygons).
fn check_convex(v: &[[f64; 2]]) -> Result<(), ShapeIssue> {
    let n = v.len();
    let area = signed_area(v);
    let scale = v
        .iter()
        .flat_map(|p| p.iter().map(|c| c.abs()))
        .fold(1.0f64, f64::max);
    if area.abs() <= 1e-12 * scale * scale {
        return Err(issue("vertices", "the polygon has zero area"));
    }
    let orientation = area.signum();
    let mut total_turn = 0.0;
    for i in 0..n {
        let a = Vector2::new(v[i][0], v[i][1]);
        let b = Vector2::new(v[(i + 1) % n][0], v[(i + 1) % n][1]);
        let c = Vector2::new(v[(i + 2) % n][0], v[(i + 2) % n][1]);
        let (e1, e2) = (b - a, c - b);
        let cross = e1.x * e2.y - e1.y * e2.x;
        if cross * orientation <= 0.0 {
            return Err(issue(
                format!("vertices[{}]", (i + 1) % n),
                "the polygon must be convex (a strict turn in one direction at every vertex)",
            ));
        }
        total_turn += cross.atan2(e1.dot(&e2)).abs();
    }
    if (total_turn - std::f64::consts::TAU).abs() > 1e-6 {
        return Err(issue(
            "vertices",
            "the polygon winds more than once (self-intersecting)",
        ));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn validation_accepts_good_shapes_and_names_the_bad_field() {
        let square = Shape::Polygon {
            vertices: vec![[0.0, 0.0], [0.0, 1.0], [1.0, 1.0], [1.0, 0.0]],
        };
        assert!(square.validate().is_ok());
        let outline = square.outline();
        assert_eq!(
            outline[0],
            Point2::new(1.0, 0.0),
            "clockwise input is reversed to CCW"
        );

        let concave = Shape::Polygon {
            vertices: vec![[0.0, 0.0], [2.0, 0.0], [1.0, 0.5], [2.0, 2.0], [0.0, 2.0]],
        };
        assert_eq!(concave.validate().unwrap_err().field, "vertices[2]");
        let star = Shape::Polygon {
            vertices: vec![
                [0.0, 1.0],
                [0.59, -0.81],
                [-0.95, 0.31],
                [0.95, 0.31],
                [-0.59, -0.81],
            ],
        };
        assert!(star.validate().is_err());
        let empty = Shape::Polygon { vertices: vec![] };
        assert_eq!(empty.validate().unwrap_err().field, "vertices");
        let neg = Shape::Circle {
            center: [0.0, 0.0],
            radius: -1.0,
        };
        assert_eq!(neg.validate().unwrap_err().field, "radius");
        let nan = Shape::Circle {
            center: [0.0, 0.0],
            radius: f64::NAN,
        };
        assert!(nan.validate().is_err());
        let wall = Shape::Wall {
            points: vec![[0.0, 0.0], [0.0, 0.0]],
            thickness: 0.1,
        };
        assert_eq!(wall.validate().unwrap_err().field, "points[1]");
    }
}
