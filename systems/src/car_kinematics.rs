//! The drift the car-like models share (theory.md §7.1, §7.5): for `x = (p_x, p_y, θ, v)`,
//!
//! ```text
//! f(x) = (v cos θ, v sin θ, 0, 0)ᵀ,   ∂f/∂x rows (0, 0, −v sin θ, cos θ), (0, 0, v cos θ, sin θ), 0, 0,
//! ```
//!
//! its interval enclosures over a box of `(θ, v)`, the state bounds and the car-trig synthesis
//! preset. [`crate::DubinsCar`] and [`crate::KinematicBicycle`] differ only in how the
//! steering input enters.

use std::f64::consts::PI;

use cl1::ccm::{Basis, PresetChoice, SynthesisPreset};
use cl1::numerics::Interval;
use cl1::{Bounds, Result};
use nalgebra::{DMatrix, DVector};

use crate::buffer::{write_ranges, zeroed_matrix, zeroed_vector};

/// The state dimension, 4.
const N: usize = 4;

/// `f(x) = (v cos θ, v sin θ, 0, 0)`.
pub(crate) fn drift(x: &DVector<f64>, out: &mut DVector<f64>) {
    let (theta, v) = (x[2], x[3]);
    zeroed_vector(out, N);
    out[0] = v * theta.cos();
    out[1] = v * theta.sin();
}

/// `∂f/∂x`.
pub(crate) fn drift_jacobian(x: &DVector<f64>, out: &mut DMatrix<f64>) {
    let (theta, v) = (x[2], x[3]);
    let (s, c) = theta.sin_cos();
    zeroed_matrix(out, N, N);
    out[(0, 2)] = -v * s;
    out[(0, 3)] = c;
    out[(1, 2)] = v * c;
    out[(1, 3)] = s;
}

/// `(p_x, p_y)` unbounded, `θ ∈ [−π, π]`, `v ∈ [v_min, v_max]`.
pub(crate) fn state_bounds(v_min: f64, v_max: f64) -> Bounds {
    Bounds {
        lower: DVector::from_column_slice(&[f64::NEG_INFINITY, f64::NEG_INFINITY, -PI, v_min]),
        upper: DVector::from_column_slice(&[f64::INFINITY, f64::INFINITY, PI, v_max]),
    }
}

/// `(θ, v)` of a cell as intervals.
fn angle_speed(cell: &Bounds) -> (Interval, Interval) {
    (
        Interval::new(cell.lower[2], cell.upper[2]),
        Interval::new(cell.lower[3], cell.upper[3]),
    )
}

/// [`cl1::DriftBounds::drift_range`]: `f` enclosed over `cell`.
pub(crate) fn drift_range(cell: &Bounds, range: &mut [Interval]) {
    let (theta, v) = angle_speed(cell);
    range[0] = v * theta.cos();
    range[1] = v * theta.sin();
    range[2] = Interval::point(0.0);
    range[3] = Interval::point(0.0);
}

/// [`cl1::DriftBounds::drift_jacobian_abs`]: `|∂f/∂x|` bounded over `cell`.
pub(crate) fn drift_jacobian_abs(cell: &Bounds, out: &mut DMatrix<f64>) {
    let (theta, v) = angle_speed(cell);
    let (s, c) = (theta.sin(), theta.cos());
    zeroed_matrix(out, N, N);
    out[(0, 2)] = (v * s).abs_max();
    out[(0, 3)] = c.abs_max();
    out[(1, 2)] = (v * c).abs_max();
    out[(1, 3)] = s.abs_max();
}

/// [`cl1::DriftBounds::drift_jacobian_range`]: `∂f/∂x` enclosed entrywise over `cell`.
pub(crate) fn drift_jacobian_range(cell: &Bounds, lo: &mut DMatrix<f64>, hi: &mut DMatrix<f64>) {
    let (theta, v) = angle_speed(cell);
    let (s, c) = (theta.sin(), theta.cos());
    write_ranges(
        lo,
        hi,
        N,
        &[
            ((0, 2), -(v * s)),
            ((0, 3), c),
            ((1, 2), v * c),
            ((1, 3), s),
        ],
    );
}

/// Car trig in `(θ, v)` over `θ ∈ [−π, π]`, `v ∈ [0.5, 3]` (containing the planner's box
/// with room for the tube), `λ = 1`, `ε = 0.05`, 13 × 13 samples.
pub(crate) fn synthesis_preset() -> Result<SynthesisPreset> {
    let inf = f64::INFINITY;
    Bounds::from_slices(&[-inf, -inf, -PI, 0.5], &[inf, inf, PI, 3.0]).and_then(|domain| {
        SynthesisPreset::new(PresetChoice {
            basis: Basis::CarTrig {
                heading: 2,
                speed: 3,
            },
            domain,
            lambda: 1.0,
            epsilon: 0.05,
            samples: 13,
            other_samples: 3,
            regularization: 0.0,
        })
    })
}
