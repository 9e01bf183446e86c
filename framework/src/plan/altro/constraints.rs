//! The constraints of the tube-aware trajectory problem (math.md §8.1, §8.3), each a scalar
//! `c(x) ≤ 0` (or `= 0`) with a sparse gradient, evaluated without allocation.
//!
//! * Obstacles, inflated by `ι_k = ρ(t_k) + r_vehicle + margin` at knot `k`:
//!   discs natively, `(r_j + ι_k)² − ‖p_k − o_j‖² ≤ 0`; every other shape (boxes, polygons,
//!   walls) through the signed clearance `c_j(p)` of each shape on its own,
//!   `ι_k − c_j(p_k) ≤ 0` with gradient `−∇c_j(p_k)` (the distance to a convex set is C¹
//!   outside it; a wall's is smooth away from its own medial axis).
//! * Tightened state bounds `l_i − x_i ≤ 0`, `x_i − u_i ≤ 0` for the finite entries, and the
//!   world's rectangle for the position shrunk by `ι_k`.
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
    /// The clearance of one non-disc obstacle (index into `others`).
    Clearance(usize),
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
    /// One world per non-disc shape (queried through rapier), so that each clearance is the
    /// distance to one convex piece (or one wall) and stays smooth where pieces meet.
    others: Vec<World>,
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
        let mut others = Vec::new();
        for s in world.obstacles() {
            match s {
                Shape::Circle { center, radius } => state.push(StateConstraint::Disc {
                    center: *center,
                    radius: *radius,
                }),
                other => {
                    state.push(StateConstraint::Clearance(others.len()));
                    others.push(World::new(*world.bounds(), vec![other.clone()])?);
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
            others,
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

    /// Evaluates state constraint `i` at `x` with inflation `inflation`: value and gradient.
    pub fn state(&self, i: usize, x: &DVector<f64>, inflation: f64) -> (f64, Gradient) {
        let [ix, iy] = self.position;
        match self.state[i] {
            StateConstraint::Lower(j, b) => (b - x[j], Gradient::Axis(j, -1.0)),
            StateConstraint::Upper(j, b) => (x[j] - b, Gradient::Axis(j, 1.0)),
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
            StateConstraint::Clearance(w) => {
                let p = Point2::new(x[ix], x[iy]);
                match self.others[w].nearest_obstacle(&p) {
                    Some(n) => (
                        inflation - n.clearance,
                        Gradient::Position([-n.gradient.x, -n.gradient.y]),
                    ),
                    None => (-1.0, Gradient::Position([0.0, 0.0])),
                }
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
