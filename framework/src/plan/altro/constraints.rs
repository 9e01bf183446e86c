//! The constraints of the tube-aware trajectory problem (theory.md §8.1, §8.3), each a scalar
//! `c(x) ≤ 0` (or `= 0`) with a sparse gradient, evaluated without allocation.
//!
//! * Obstacles, inflated by `ι_k = ρ(t_k) + r_vehicle + margin` at knot `k`:
//!   discs natively, `(r_j + ι_k)² − ‖p_k − o_j‖² ≤ 0`; every other shape (boxes, polygons,
//!   walls) through the signed distance `c_j(p)` of each convex piece on its own (a box or
//!   polygon; each segment of a wall is a capsule), `ι_k − c_j(p_k) ≤ 0` with gradient
//!   `−∇c_j(p_k)`: the distance to a convex set is C¹ outside it, so splitting the union
//!   into pieces keeps every constraint smooth. The pieces' distances are computed in closed
//!   form here (the same geometry as the world's rapier colliders, which the independent
//!   verification queries instead).
//! * Tightened state bounds `l_i − w_{k,i} − x_i ≤ 0`, `x_i − u_i − w_{k,i} ≤ 0` for the finite
//!   entries, `l`, `u` the tightest bounds and `w_{k,i} ≥ 0` how much a decaying tube loosens
//!   them at knot `k` (0 for a constant tube), and the world's rectangle for the position
//!   shrunk by `ι_k`.
//! * Tightened input bounds on `u_k`; with the infeasible start, the slack controls `s_k = 0`.
//! * The terminal constraint `x_N − x_goal = 0`, on the position only (the car cannot stop)
//!   or on the whole state (BIT*'s two-point boundary-value problems).

use nalgebra::{DVector, Point2};

use crate::error::Result;
use crate::numerics::Bounds;
use crate::world::{Region, Shape, World};

/// The gradient of a scalar constraint: one axis, or the two position coordinates.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Gradient {
    /// `∂c/∂x_i = value`, every other entry zero.
    Axis(usize, f64),
    /// `∂c/∂(p_x, p_y)`, every other entry zero.
    Position([f64; 2]),
}

/// One state constraint (evaluated at every knot after the first).
#[derive(Debug, Clone, PartialEq)]
enum StateConstraint {
    Lower(usize, f64),
    Upper(usize, f64),
    /// Position bound of the world, shrunk by the inflation: `(axis 0/1, bound, sign)`.
    Region(usize, f64, f64),
    Disc {
        center: [f64; 2],
        radius: f64,
    },
    /// The signed distance to one convex piece (index into `pieces`).
    Piece(usize),
}

/// A convex piece of a non-disc obstacle.
#[derive(Debug, Clone, PartialEq)]
enum Piece {
    /// A convex polygon: vertices counter-clockwise and each edge's outward unit normal.
    Polygon(Vec<[f64; 2]>, Vec<[f64; 2]>),
    /// The points within `radius` of the segment `a b`.
    Capsule {
        a: [f64; 2],
        b: [f64; 2],
        radius: f64,
    },
}

/// The nearest point to `p` on the segment `a b`.
fn nearest_on_segment(p: [f64; 2], a: [f64; 2], b: [f64; 2]) -> [f64; 2] {
    let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
    let len2 = dx * dx + dy * dy;
    let t = if len2 > 0.0 {
        (((p[0] - a[0]) * dx + (p[1] - a[1]) * dy) / len2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    [a[0] + t * dx, a[1] + t * dy]
}

/// `(p − q)/‖p − q‖` and `‖p − q‖`.
fn away(p: [f64; 2], q: [f64; 2]) -> ([f64; 2], f64) {
    let (dx, dy) = (p[0] - q[0], p[1] - q[1]);
    let d = (dx * dx + dy * dy).sqrt();
    if d > 0.0 {
        ([dx / d, dy / d], d)
    } else {
        ([0.0, 0.0], 0.0)
    }
}

impl Piece {
    /// Signed distance (negative inside) and its gradient.
    fn signed_distance(&self, p: [f64; 2]) -> (f64, [f64; 2]) {
        match self {
            Piece::Capsule { a, b, radius } => {
                let (g, d) = away(p, nearest_on_segment(p, *a, *b));
                (d - radius, g)
            }
            Piece::Polygon(v, normals) => {
                let k = v.len();
                // Largest signed distance to an edge's line.
                let (mut best, mut normal) = (f64::NEG_INFINITY, [0.0, 0.0]);
                for (a, &n) in v.iter().zip(normals) {
                    let s = n[0] * (p[0] - a[0]) + n[1] * (p[1] - a[1]);
                    if s > best {
                        best = s;
                        normal = n;
                    }
                }
                if best <= 0.0 {
                    return (best, normal);
                }
                let mut out = (f64::INFINITY, [0.0, 0.0]);
                for i in 0..k {
                    let (g, d) = away(p, nearest_on_segment(p, v[i], v[(i + 1) % k]));
                    if d < out.0 {
                        out = (d, g);
                    }
                }
                out
            }
        }
    }
}

/// One input constraint on `u_k` (the first `m` entries of the solver's control).
#[derive(Debug, Clone, Copy, PartialEq)]
enum InputConstraint {
    Lower(usize, f64),
    Upper(usize, f64),
}

/// What the final state must satisfy.
#[derive(Debug, Clone, PartialEq)]
pub enum Terminal {
    /// The planar position equals this point.
    Position(Point2<f64>),
    /// The whole state equals this one.
    State(DVector<f64>),
}

impl Terminal {
    /// Number of equality rows.
    pub fn len(&self) -> usize {
        match self {
            Terminal::Position(_) => 2,
            Terminal::State(x) => x.len(),
        }
    }

    /// Always false: a terminal constraint has at least two rows.
    pub fn is_empty(&self) -> bool {
        false
    }
}

/// The obstacle and bound constraints of a problem.
#[derive(Debug)]
pub struct ConstraintSet {
    state: Vec<StateConstraint>,
    input: Vec<InputConstraint>,
    /// The convex pieces of the non-disc obstacles.
    pieces: Vec<Piece>,
    position: [usize; 2],
}

impl ConstraintSet {
    /// The constraints of `world` and the (already tightened) bounds.
    pub fn new(
        world: &World,
        state_bounds: &Bounds,
        input_bounds: &Bounds,
        position: [usize; 2],
    ) -> Result<Self> {
        let mut state = Vec::new();
        for i in 0..state_bounds.dim() {
            if state_bounds.lower[i].is_finite() {
                state.push(StateConstraint::Lower(i, state_bounds.lower[i]));
            }
            if state_bounds.upper[i].is_finite() {
                state.push(StateConstraint::Upper(i, state_bounds.upper[i]));
            }
        }
        let Region { min, max } = *world.bounds();
        for axis in 0..2 {
            state.push(StateConstraint::Region(axis, min[axis], -1.0));
            state.push(StateConstraint::Region(axis, max[axis], 1.0));
        }
        let mut pieces = Vec::new();
        for s in world.obstacles() {
            match s {
                Shape::Circle { center, radius } => state.push(StateConstraint::Disc {
                    center: *center,
                    radius: *radius,
                }),
                Shape::Wall { points, thickness } => {
                    for w in points.windows(2) {
                        state.push(StateConstraint::Piece(pieces.len()));
                        pieces.push(Piece::Capsule {
                            a: w[0],
                            b: w[1],
                            radius: 0.5 * thickness,
                        });
                    }
                }
                other => {
                    state.push(StateConstraint::Piece(pieces.len()));
                    let v: Vec<[f64; 2]> = other.outline().iter().map(|p| [p.x, p.y]).collect();
                    let normals = (0..v.len())
                        .map(|i| {
                            let (a, b) = (v[i], v[(i + 1) % v.len()]);
                            let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
                            let len = (dx * dx + dy * dy).sqrt();
                            [dy / len, -dx / len]
                        })
                        .collect();
                    pieces.push(Piece::Polygon(v, normals));
                }
            }
        }
        let mut input = Vec::new();
        for j in 0..input_bounds.dim() {
            if input_bounds.lower[j].is_finite() {
                input.push(InputConstraint::Lower(j, input_bounds.lower[j]));
            }
            if input_bounds.upper[j].is_finite() {
                input.push(InputConstraint::Upper(j, input_bounds.upper[j]));
            }
        }
        Ok(Self {
            state,
            input,
            pieces,
            position,
        })
    }

    /// Number of state constraints per knot.
    pub fn state_len(&self) -> usize {
        self.state.len()
    }

    /// Number of input-bound constraints per knot.
    pub fn input_len(&self) -> usize {
        self.input.len()
    }

    /// Indices of the planar position in the state.
    pub fn position(&self) -> [usize; 2] {
        self.position
    }

    /// Evaluates state constraint `i` at `x` with inflation `inflation` and the state bounds
    /// widened by `widening[j]` in coordinate `j` (a decaying tube's looser bounds at this
    /// knot; none past the slice's end): value and gradient.
    pub fn state(
        &self,
        i: usize,
        x: &DVector<f64>,
        inflation: f64,
        widening: &[f64],
    ) -> (f64, Gradient) {
        let [ix, iy] = self.position;
        let wide = |j: usize| widening.get(j).copied().unwrap_or(0.0);
        match self.state[i] {
            StateConstraint::Lower(j, b) => ((b - wide(j)) - x[j], Gradient::Axis(j, -1.0)),
            StateConstraint::Upper(j, b) => (x[j] - (b + wide(j)), Gradient::Axis(j, 1.0)),
            StateConstraint::Region(axis, b, sign) => {
                let j = self.position[axis];
                (sign * (x[j] - b) + inflation, Gradient::Axis(j, sign))
            }
            StateConstraint::Disc { center, radius } => {
                let (dx, dy) = (x[ix] - center[0], x[iy] - center[1]);
                let r = radius + inflation;
                (
                    r * r - dx * dx - dy * dy,
                    Gradient::Position([-2.0 * dx, -2.0 * dy]),
                )
            }
            StateConstraint::Piece(j) => {
                let (d, g) = self.pieces[j].signed_distance([x[ix], x[iy]]);
                (inflation - d, Gradient::Position([-g[0], -g[1]]))
            }
        }
    }

    /// Evaluates input constraint `i` at `u`.
    pub fn input(&self, i: usize, u: &DVector<f64>) -> (f64, Gradient) {
        match self.input[i] {
            InputConstraint::Lower(j, b) => (b - u[j], Gradient::Axis(j, -1.0)),
            InputConstraint::Upper(j, b) => (u[j] - b, Gradient::Axis(j, 1.0)),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The closed-form distances agree with the world's rapier queries, and every gradient
    /// with central differences of its value.
    #[test]
    fn piece_distances_match_the_world_and_their_gradients() {
        let shapes = vec![
            Shape::Box {
                center: [1.0, 0.5],
                half_extents: [0.4, 0.2],
                angle: 0.5,
            },
            Shape::Polygon {
                vertices: vec![[-2.0, -1.0], [-1.0, -1.2], [-1.5, 0.2]],
            },
            Shape::Wall {
                points: vec![[0.0, 2.0], [2.0, 2.0], [2.0, 3.0]],
                thickness: 0.2,
            },
        ];
        let region = Region {
            min: [-4.0, -4.0],
            max: [4.0, 4.0],
        };
        let set = ConstraintSet::new(
            &World::new(region, shapes.clone()).unwrap(),
            &Bounds::unbounded(2),
            &Bounds::unbounded(1),
            [0, 1],
        )
        .unwrap();
        let first_piece = set.state_len() - set.pieces.len();
        let worlds: Vec<World> = shapes
            .iter()
            .map(|s| World::new(region, vec![s.clone()]).unwrap())
            .collect();
        let owner = [0, 1, 2, 2];
        let mut checked = 0;
        for i in 0..40 {
            let p = Point2::new(-3.0 + 0.15 * i as f64, -1.5 + 0.11 * i as f64);
            for (j, piece) in set.pieces.iter().enumerate() {
                let (d, _) = piece.signed_distance([p.x, p.y]);
                let exact = worlds[owner[j]].clearance(&p);
                if owner[j] != 2 {
                    assert!((d - exact).abs() < 1e-9, "piece {j} at {p}: {d} vs {exact}");
                } else {
                    assert!(
                        d >= exact - 1e-9,
                        "a wall segment is at least the wall's distance"
                    );
                }
                let x = DVector::from_vec(vec![p.x, p.y]);
                let (c, grad) = set.state(first_piece + j, &x, 0.3, &[]);
                assert!((c - (0.3 - d)).abs() < 1e-12);
                let Gradient::Position(gp) = grad else {
                    panic!("a position gradient")
                };
                let e = 1e-6;
                for a in 0..2 {
                    let (mut xp, mut xm) = (x.clone(), x.clone());
                    xp[a] += e;
                    xm[a] -= e;
                    let fd = (set.state(first_piece + j, &xp, 0.3, &[]).0
                        - set.state(first_piece + j, &xm, 0.3, &[]).0)
                        / (2.0 * e);
                    assert!(
                        (fd - gp[a]).abs() < 1e-5,
                        "piece {j} at {p}: ∂{a} {fd} vs {}",
                        gp[a]
                    );
                }
                checked += 1;
            }
        }
        assert_eq!(checked, 160);
    }
}
