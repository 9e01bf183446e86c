//! Axis-aligned boxes `{x : lower ≤ x ≤ upper}`: the compact sets on which the guarantees
//! live (state and input bounds), the synthesis box of a metric, the support of a GP.
//!
//! Infinite entries are allowed and mean "unconstrained in this coordinate" (e.g. the planar
//! position of a car, on which neither the dynamics nor the metric depend).

use nalgebra::DVector;
use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};

/// A box `lower ≤ x ≤ upper`, elementwise.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Bounds {
    /// Lower corner (entries may be `-∞`).
    pub lower: DVector<f64>,
    /// Upper corner (entries may be `+∞`).
    pub upper: DVector<f64>,
}

impl Bounds {
    /// A box from its corners; fails when the lengths differ, an entry is NaN, or
    /// `lower_i > upper_i`.
    pub fn new(lower: DVector<f64>, upper: DVector<f64>) -> Result<Self> {
        if lower.len() != upper.len() {
            return Err(Error::Dimension {
                what: "bounds (upper vs lower)".into(),
                expected: lower.len(),
                got: upper.len(),
            });
        }
        for i in 0..lower.len() {
            if lower[i].is_nan() || upper[i].is_nan() || lower[i] > upper[i] {
                return Err(Error::setting(
                    "bounds",
                    format!(
                        "coordinate {i}: need lower ≤ upper, got [{}, {}]",
                        lower[i], upper[i]
                    ),
                ));
            }
        }
        Ok(Self { lower, upper })
    }

    /// A box from slices (convenience for the built-in models).
    pub fn from_slices(lower: &[f64], upper: &[f64]) -> Result<Self> {
        Self::new(
            DVector::from_column_slice(lower),
            DVector::from_column_slice(upper),
        )
    }

    /// The unbounded box `ℝⁿ`.
    pub fn unbounded(n: usize) -> Self {
        Self {
            lower: DVector::from_element(n, f64::NEG_INFINITY),
            upper: DVector::from_element(n, f64::INFINITY),
        }
    }

    /// Dimension of the box.
    pub fn dim(&self) -> usize {
        self.lower.len()
    }

    /// Whether `x` lies in the box (boundary included).
    pub fn contains(&self, x: &DVector<f64>) -> bool {
        x.len() == self.dim()
            && (0..self.dim()).all(|i| x[i] >= self.lower[i] && x[i] <= self.upper[i])
    }

    /// The first coordinate of `x` outside the box, if any.
    pub fn first_violation(&self, x: &DVector<f64>) -> Option<usize> {
        (0..self.dim().min(x.len())).find(|&i| !(x[i] >= self.lower[i] && x[i] <= self.upper[i]))
    }

    /// Clamp `x` into the box in place.
    pub fn clamp(&self, x: &mut DVector<f64>) {
        for i in 0..self.dim().min(x.len()) {
            x[i] = x[i].clamp(self.lower[i], self.upper[i]);
        }
    }

    /// The box shrunk by `margin_i` on every side of coordinate `i` (tube tightening,
    /// theory.md §8.3). Fails if a coordinate becomes empty.
    pub fn tightened(&self, margin: &DVector<f64>) -> Result<Self> {
        Self::new(&self.lower + margin, &self.upper - margin)
    }

    /// A uniform sample of the box into `out`; coordinates with an infinite or empty range
    /// are set to 0 clamped into the box (e.g. a car's unbounded position).
    pub fn sample_into(&self, rng: &mut impl rand::Rng, out: &mut DVector<f64>) {
        use rand::RngExt;
        for i in 0..self.dim() {
            let (lo, hi) = (self.lower[i], self.upper[i]);
            out[i] = if lo.is_finite() && hi.is_finite() && hi > lo {
                // `lo + u (hi − lo)` would overflow for a range wider than f64::MAX.
                let u: f64 = rng.random_range(0.0..=1.0);
                (lo * (1.0 - u) + hi * u).clamp(lo, hi)
            } else {
                0.0f64.clamp(lo, hi)
            };
        }
    }

    /// Whether every entry is finite (a compact box).
    pub fn is_compact(&self) -> bool {
        self.lower
            .iter()
            .chain(self.upper.iter())
            .all(|v| v.is_finite())
    }
}
