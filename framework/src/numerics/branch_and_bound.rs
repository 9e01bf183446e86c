//! A rigorous upper bound of `sup_{x ∈ X} f(x)` over a box `X` by branch and bound.
//!
//! The caller bounds `f` on a cell: given the cell's centre `c` and half-widths `h`, it returns
//! `f(c)` and an upper bound `U ≥ sup_cell f` — for a function with Lipschitz constant `L` on
//! the cell, `U = f(c) + L‖h‖` (every point of the cell lies within `‖h‖` of `c`). The search
//! keeps the cells in a max-heap by `U`, and splits the cell with the largest `U` along its
//! longest side until that `U` is within the tolerance of the best value seen, `f* = max f(c)`.
//! Then `f* ≤ sup f ≤ U_max`: `U_max` is the answer, rigorous whenever each `U` is, and within
//! `max(abs_tol, rel_tol·|f*|)` of the true supremum. With the cell budget spent the current
//! `U_max` is returned (still an upper bound, looser) and [`BranchAndBound::converged`] is
//! false.
//!
//! Hand-written rather than a crate: the interval-arithmetic crates bound expressions, not
//! user-supplied Lipschitz cells, and the search itself is a few dozen lines.

use std::cmp::Ordering;
use std::collections::BinaryHeap;

use crate::error::{Error, Result};
use crate::numerics::Bounds;

/// Tolerances and budget of a search.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SearchSettings {
    /// Stop when `U_max − f* ≤ rel_tol·|f*|` ...
    pub rel_tol: f64,
    /// ... or `≤ abs_tol`.
    pub abs_tol: f64,
    /// Cells evaluated at most.
    pub max_cells: usize,
}

impl Default for SearchSettings {
    /// 1 % relative, 10⁻¹² absolute, 200 000 cells.
    fn default() -> Self {
        Self {
            rel_tol: 0.01,
            abs_tol: 1e-12,
            max_cells: 200_000,
        }
    }
}

/// What a search found.
#[derive(Debug, Clone, PartialEq)]
pub struct BranchAndBound {
    /// A rigorous upper bound of the supremum (when the cell bounds are).
    pub upper: f64,
    /// The best value found, `f* ≤ sup f`.
    pub lower: f64,
    /// Where it was found.
    pub argmax: Vec<f64>,
    /// Cells evaluated.
    pub cells: usize,
    /// Whether the tolerance was met within the budget.
    pub converged: bool,
}

struct Cell {
    upper: f64,
    centre: Vec<f64>,
    half: Vec<f64>,
}

impl PartialEq for Cell {
    fn eq(&self, other: &Self) -> bool {
        self.upper.total_cmp(&other.upper) == Ordering::Equal
    }
}
impl Eq for Cell {}
impl PartialOrd for Cell {
    fn partial_cmp(&self, other: &Self) -> Option<Ordering> {
        Some(self.cmp(other))
    }
}
impl Ord for Cell {
    fn cmp(&self, other: &Self) -> Ordering {
        self.upper.total_cmp(&other.upper)
    }
}

/// Bounds `sup f` over the compact box `domain`; `cell(c, h)` returns `(f(c), U)` with
/// `U ≥ sup f` on the cell of centre `c` and half-widths `h`.
pub fn maximize(
    domain: &Bounds,
    settings: &SearchSettings,
    mut cell: impl FnMut(&[f64], &[f64]) -> (f64, f64),
) -> Result<BranchAndBound> {
    if !domain.is_compact() {
        return Err(Error::setting(
            "domain",
            "branch and bound needs a compact box",
        ));
    }
    let d = domain.dim();
    let centre: Vec<f64> = (0..d)
        .map(|i| 0.5 * (domain.lower[i] + domain.upper[i]))
        .collect();
    let half: Vec<f64> = (0..d)
        .map(|i| 0.5 * (domain.upper[i] - domain.lower[i]))
        .collect();
    let mut heap = BinaryHeap::new();
    let (value, upper) = cell(&centre, &half);
    let (value, upper) = checked(value, upper)?;
    let (mut best, mut argmax) = (value, centre.clone());
    heap.push(Cell {
        upper,
        centre,
        half,
    });
    let mut cells = 1;
    loop {
        let top = heap.peek().expect("the heap is never empty");
        let gap = top.upper - best;
        let converged = gap <= settings.abs_tol.max(settings.rel_tol * best.abs());
        if converged || cells + 2 > settings.max_cells {
            return Ok(BranchAndBound {
                upper: top.upper,
                lower: best,
                argmax,
                cells,
                converged,
            });
        }
        let Cell { centre, half, .. } = heap.pop().expect("peeked");
        let axis = (0..d)
            .max_by(|&a, &b| half[a].total_cmp(&half[b]))
            .expect("a box has a dimension");
        for sign in [-1.0, 1.0] {
            let mut c = centre.clone();
            let mut h = half.clone();
            h[axis] *= 0.5;
            c[axis] += sign * h[axis];
            let (v, u) = cell(&c, &h);
            let (v, u) = checked(v, u)?;
            cells += 1;
            if v > best {
                best = v;
                argmax.clone_from(&c);
            }
            heap.push(Cell {
                upper: u,
                centre: c,
                half: h,
            });
        }
    }
}

/// A cell's `(f(c), U)` with `U` raised to at least `f(c)`; a NaN is an error.
fn checked(v: f64, u: f64) -> Result<(f64, f64)> {
    if v.is_nan() || u.is_nan() {
        return Err(Error::setting(
            "branch_and_bound",
            "a cell bound is NaN (the function or its Lipschitz constant is not finite)",
        ));
    }
    Ok((v, u.max(v)))
}

/// `sqrt(Σ h_i²)`: the radius of a cell of half-widths `h` around its centre.
pub fn cell_radius(half: &[f64]) -> f64 {
    half.iter().map(|v| v * v).sum::<f64>().sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn finds_a_narrow_peak_a_coarse_sample_misses() {
        // f(x) = exp(−((x − 0.7352)/0.002)²) on [0, 1]: |f'| ≤ √(2/e)/0.002.
        let f = |x: f64| (-((x - 0.7352) / 0.002f64).powi(2)).exp();
        let lip = (2.0 / std::f64::consts::E).sqrt() / 0.002;
        let domain = Bounds::from_slices(&[0.0], &[1.0]).unwrap();
        let r = maximize(&domain, &SearchSettings::default(), |c, h| {
            let v = f(c[0]);
            (v, v + lip * cell_radius(h))
        })
        .unwrap();
        assert!(r.converged);
        assert!(r.upper >= 1.0 && r.upper <= 1.01 + 1e-12, "{r:?}");
        assert!((r.argmax[0] - 0.7352).abs() < 0.002);
        // A 101-point grid sees almost nothing of the peak.
        let grid = (0..=100).map(|k| f(k as f64 / 100.0)).fold(0.0, f64::max);
        assert!(grid < 0.5);
    }

    #[test]
    fn a_2d_supremum_within_the_tolerance() {
        let f = |x: &[f64]| (3.0 * x[0]).sin() * (2.0 * x[1]).cos();
        let domain = Bounds::from_slices(&[0.0, -1.0], &[2.0, 1.0]).unwrap();
        let lip = 13f64.sqrt();
        let r = maximize(&domain, &SearchSettings::default(), |c, h| {
            let v = f(c);
            (v, v + lip * cell_radius(h))
        })
        .unwrap();
        assert!(r.converged && r.upper >= 1.0 && r.upper <= 1.0101, "{r:?}");
    }

    #[test]
    fn an_exhausted_budget_is_still_an_upper_bound() {
        let domain = Bounds::from_slices(&[0.0, 0.0], &[1.0, 1.0]).unwrap();
        let settings = SearchSettings {
            max_cells: 9,
            ..SearchSettings::default()
        };
        let r = maximize(&domain, &settings, |c, h| {
            let v = c[0] * c[1];
            (v, v + 2f64.sqrt() * cell_radius(h))
        })
        .unwrap();
        assert!(!r.converged && r.upper >= 1.0);
    }
}
