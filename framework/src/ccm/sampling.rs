//! Sample grids over a box: the sampled states of the SDP (theory.md §4.3, "Samples") and the
//! denser verification grid.
//!
//! A grid takes `points[i]` equally spaced values in coordinate `i` (both ends included); one
//! point means the midpoint of a finite interval, or `0` clamped into a half- or fully
//! unbounded one (coordinates the dynamics and the metric ignore, like positions). A
//! coordinate sampled at more than one point must be bounded.

use nalgebra::DVector;

use crate::error::{Error, Result};
use crate::numerics::Bounds;

/// A tensor-product grid over a box.
#[derive(Debug, Clone, PartialEq)]
pub struct Grid {
    values: Vec<Vec<f64>>,
}

impl Grid {
    /// `points[i]` values in coordinate `i` of `domain`.
    pub fn new(domain: &Bounds, points: &[usize]) -> Result<Self> {
        if points.len() != domain.dim() {
            return Err(Error::Dimension {
                what: "grid points per coordinate".into(),
                expected: domain.dim(),
                got: points.len(),
            });
        }
        let mut values = Vec::with_capacity(points.len());
        for (i, &p) in points.iter().enumerate() {
            let (lo, hi) = (domain.lower[i], domain.upper[i]);
            let axis = match p {
                0 => {
                    return Err(Error::setting(
                        "samples",
                        format!("coordinate {i}: need at least one point"),
                    ));
                }
                1 if lo.is_finite() && hi.is_finite() => vec![0.5 * (lo + hi)],
                1 => vec![0.0f64.clamp(lo, hi)],
                _ if !(lo.is_finite() && hi.is_finite()) => {
                    return Err(Error::setting(
                        "box",
                        format!("coordinate {i} is sampled at {p} points but is unbounded"),
                    ));
                }
                _ => (0..p)
                    .map(|k| lo + (hi - lo) * k as f64 / (p - 1) as f64)
                    .collect(),
            };
            values.push(axis);
        }
        Ok(Self { values })
    }

    /// Number of grid states.
    pub fn len(&self) -> usize {
        self.values.iter().map(Vec::len).product()
    }

    /// Whether the grid is empty (never, once built).
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Writes state number `index` (first coordinate fastest) into `x`.
    pub fn state(&self, mut index: usize, x: &mut DVector<f64>) {
        for (i, axis) in self.values.iter().enumerate() {
            x[i] = axis[index % axis.len()];
            index /= axis.len();
        }
    }

    /// Every grid state (allocates).
    pub fn states(&self) -> Vec<DVector<f64>> {
        let n = self.values.len();
        (0..self.len())
            .map(|k| {
                let mut x = DVector::zeros(n);
                self.state(k, &mut x);
                x
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn grid_covers_the_ends_and_fixes_unbounded_coordinates() {
        let b = Bounds::from_slices(&[f64::NEG_INFINITY, -1.0, 2.0], &[f64::INFINITY, 1.0, 4.0])
            .unwrap();
        let g = Grid::new(&b, &[1, 3, 1]).unwrap();
        assert_eq!(g.len(), 3);
        let s = g.states();
        assert_eq!(s[0].as_slice(), &[0.0, -1.0, 3.0]);
        assert_eq!(s[2].as_slice(), &[0.0, 1.0, 3.0]);
        assert!(Grid::new(&b, &[2, 3, 1]).is_err());
    }
}
