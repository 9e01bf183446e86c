//! Rigorous suprema of the model's drift over the tube set, for systems that enclose their
//! drift ([`DriftBounds`]): branch and bound over cells of the coordinates `f` depends on,
//! each cell bounded by interval arithmetic, for
//!
//! * `sup ‖f_S(x)‖` over a set of rows `S` (all rows, or the GP's input coordinates `I`), and
//! * `sup ‖∂f_I/∂x (x)‖_F` (Frobenius, hence spectral).
//!
//! The learned drift `f̄ = f + Bν` (constant `B`, `ν ∈ span E`) is then bounded by the triangle
//! inequality: `sup ‖f̄_S‖ ≤ sup ‖f_S‖ + ‖B_S E‖ sup ‖μ‖` and
//! `sup ‖∂f̄_I/∂x‖ ≤ sup ‖∂f_I/∂x‖_F + ‖B_I E‖ sup ‖∂μ/∂x‖_F` — rigorous when the mean's
//! suprema are.

use nalgebra::{DMatrix, DVector};

use crate::error::{Error, Result};
use crate::numerics::branch_and_bound::{SearchSettings, cell_radius, maximize};
use crate::numerics::{Bounds, Interval};
use crate::system::{ControlAffineSystem, DriftBounds};

/// What [`drift_suprema`] found.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DriftSuprema {
    /// `sup ‖f(x)‖`.
    pub drift_norm: f64,
    /// `sup ‖f_I(x)‖`.
    pub input_drift_norm: f64,
    /// `sup ‖∂f_I/∂x‖_F`.
    pub input_drift_jacobian: f64,
    /// Whether every search met its tolerance (otherwise the values are looser, still upper
    /// bounds).
    pub converged: bool,
}

/// The search settings: 0.5 % relative for up to two drift coordinates, 2 % above (a ridge
/// of maxima in `d` dimensions needs about `tol^{1−d}` first-order cells), at most 400 000
/// cells.
fn settings(dim: usize) -> SearchSettings {
    SearchSettings {
        rel_tol: if dim <= 2 { 0.005 } else { 0.02 },
        abs_tol: 1e-12,
        max_cells: 400_000,
    }
}

/// Rigorous `sup ‖f‖`, `sup ‖f_I‖` and `sup ‖∂f_I/∂x‖_F` over the compact box `set` for a
/// system with [`ControlAffineSystem::drift_bounds`]; `None` when it has none.
pub fn drift_suprema(
    system: &dyn ControlAffineSystem,
    set: &Bounds,
    inputs: &[usize],
) -> Result<Option<DriftSuprema>> {
    let Some(bounds) = system.drift_bounds() else {
        return Ok(None);
    };
    let n = system.state_dim();
    let coords: Vec<usize> = bounds.drift_coordinates().to_vec();
    if coords.iter().any(|&i| i >= n) {
        return Err(Error::setting(
            "drift_coordinates",
            format!("a drift coordinate is out of range for n = {n}: {coords:?}"),
        ));
    }
    if !set.is_compact() {
        return Err(Error::setting(
            "system",
            "rigorous drift bounds need compact state bounds",
        ));
    }
    let all: Vec<usize> = (0..n).collect();
    let (value, c1) = sup_norm(system, bounds, set, &coords, &all)?;
    let (input_value, c2) = if inputs.is_empty() {
        (0.0, true)
    } else {
        sup_norm(system, bounds, set, &coords, inputs)?
    };
    let (jacobian, c3) = if inputs.is_empty() {
        (0.0, true)
    } else {
        sup_jacobian(system, bounds, set, &coords, inputs)?
    };
    Ok(Some(DriftSuprema {
        drift_norm: value,
        input_drift_norm: input_value,
        input_drift_jacobian: jacobian,
        converged: c1 && c2 && c3,
    }))
}

/// The full cell (the set's own range outside `coords`) of a search cell over `coords`.
fn full_cell(
    set: &Bounds,
    coords: &[usize],
    centre: &[f64],
    half: &[f64],
) -> (Bounds, DVector<f64>) {
    let mut lo = set.lower.clone();
    let mut hi = set.upper.clone();
    let mut mid = DVector::from_fn(set.dim(), |i, _| 0.5 * (set.lower[i] + set.upper[i]));
    for (k, &i) in coords.iter().enumerate() {
        lo[i] = centre[k] - half[k];
        hi[i] = centre[k] + half[k];
        mid[i] = centre[k];
    }
    (
        Bounds {
            lower: lo,
            upper: hi,
        },
        mid,
    )
}

fn search_domain(set: &Bounds, coords: &[usize]) -> Result<Bounds> {
    let lo: Vec<f64> = coords.iter().map(|&i| set.lower[i]).collect();
    let hi: Vec<f64> = coords.iter().map(|&i| set.upper[i]).collect();
    Bounds::from_slices(&lo, &hi)
}

/// Branch and bound over `coords` of `set`, `cell(full_cell, centre_state, half)` giving the
/// value at the centre and an upper bound on the cell: the supremum's upper bound and whether
/// the search converged.
fn search(
    set: &Bounds,
    coords: &[usize],
    mut cell: impl FnMut(&Bounds, &DVector<f64>, &[f64]) -> (f64, f64),
) -> Result<(f64, bool)> {
    let r = maximize(
        &search_domain(set, coords)?,
        &settings(coords.len()),
        |c, h| {
            let (full, mid) = full_cell(set, coords, c, h);
            cell(&full, &mid, h)
        },
    )?;
    Ok((r.upper, r.converged))
}

/// `(Σ_{i ∈ rows, j ∈ cols} m_ij²)^{1/2}`.
fn rows_frobenius(
    m: &DMatrix<f64>,
    rows: &[usize],
    cols: impl Iterator<Item = usize> + Clone,
) -> f64 {
    rows.iter()
        .map(|&i| cols.clone().map(|j| m[(i, j)] * m[(i, j)]).sum::<f64>())
        .sum::<f64>()
        .sqrt()
}

fn sup_norm(
    system: &dyn ControlAffineSystem,
    bounds: &dyn DriftBounds,
    set: &Bounds,
    coords: &[usize],
    rows: &[usize],
) -> Result<(f64, bool)> {
    let n = system.state_dim();
    let mut range = vec![Interval::point(0.0); n];
    let mut abs = DMatrix::zeros(n, n);
    let mut f = DVector::zeros(n);
    search(set, coords, |cell, mid, h| {
        bounds.drift_range(cell, &mut range);
        bounds.drift_jacobian_abs(cell, &mut abs);
        system.f(mid, &mut f);
        let value = rows.iter().map(|&i| f[i] * f[i]).sum::<f64>().sqrt();
        // Two enclosures, the smaller wins: the interval range of each row, and the mean value
        // form ‖f_S(x)‖ ≤ ‖f_S(c)‖ + sup_cell ‖∂f_S/∂x‖_F · ‖x − c‖.
        let by_range = rows
            .iter()
            .map(|&i| range[i].abs_max().powi(2))
            .sum::<f64>()
            .sqrt();
        let jac = rows_frobenius(&abs, rows, coords.iter().copied());
        (value, by_range.min(value + jac * cell_radius(h)))
    })
}

fn sup_jacobian(
    system: &dyn ControlAffineSystem,
    bounds: &dyn DriftBounds,
    set: &Bounds,
    coords: &[usize],
    rows: &[usize],
) -> Result<(f64, bool)> {
    let n = system.state_dim();
    let mut abs = DMatrix::zeros(n, n);
    let mut jac = DMatrix::zeros(n, n);
    search(set, coords, |cell, mid, _| {
        bounds.drift_jacobian_abs(cell, &mut abs);
        system.df_dx(mid, &mut jac);
        (
            rows_frobenius(&jac, rows, 0..n),
            rows_frobenius(&abs, rows, 0..n),
        )
    })
}
