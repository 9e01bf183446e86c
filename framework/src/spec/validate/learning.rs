//! `[learning]`: the GP's inputs, the noise, the data-set sizes within the limits, `δ`, the
//! kernel, the uncertainty's directions, the prior bounds and the separate hyperparameter fit
//! (its data independent of every batch).

use std::collections::BTreeSet;

use nalgebra::{DMatrix, DVector};

use super::Context;
use super::ranges::Range;
use crate::error::Result;
use crate::gp::{HyperparameterFit, LearningSettings};
use crate::limits::{self, Limits, num};
use crate::spec::LearningSection;
use crate::system::ControlAffineSystem;

/// Checks `[learning]` for `system` (`seed` is the experiment's).
pub(super) fn check_learning(
    ctx: &Context<'_>,
    l: &LearningSection,
    system: &dyn ControlAffineSystem,
    lim: &Limits,
    seed: u64,
) -> Result<LearningSettings> {
    let n = system.state_dim();
    let inputs = l.inputs.clone().unwrap_or_else(|| (0..n).collect());
    let unique: BTreeSet<_> = inputs.iter().collect();
    if inputs.is_empty() || unique.len() != inputs.len() || inputs.iter().any(|&i| i >= n) {
        return Err(ctx.err(
            "learning.inputs",
            format!(
                "expected distinct state indices in 0..{n} ({}), got {inputs:?}",
                system.state_names().join(", ")
            ),
        ));
    }
    // The GP's own range (a σ outside it degenerates in floating point): `run` would refuse it
    // at its first batch, unlocated.
    let [lo, hi] = crate::kernel::HYPERPARAMETER_RANGE;
    Range::Closed("a noise standard deviation", lo, hi)
        .check(l.noise_std)
        .map_err(|m| ctx.err("learning.noise_std", m))?;
    if let Some(&big) = l.batches.iter().max()
        && big > lim.max_gram_points
    {
        return Err(ctx.err(
            "learning.batches",
            format!(
                "a batch of {big} points needs a {} MB Gram matrix; the limit is {} points ({})",
                num(limits::gram_megabytes(big)),
                lim.max_gram_points,
                limits::Limits::raise_hint("max_gram_points")
            ),
        ));
    }
    Range::OpenUnit("a probability")
        .check(l.delta)
        .map_err(|m| ctx.err("learning.delta", m))?;
    let kernel = crate::spec::build_kernel(l.kernel.as_ref(), ctx.plugins, inputs.len())
        .map_err(|e| ctx.within("learning.kernel", e))?;
    let directions = match &l.directions {
        None => None,
        Some(rows) => Some(
            orthonormal_directions(rows, system.input_dim())
                .map_err(|reason| ctx.err("learning.directions", reason))?,
        ),
    };
    if let Some(pb) = &l.prior_bound {
        for (field, v) in [("value", pb.value), ("jacobian", pb.jacobian)] {
            Range::Closed("a bound", 0.0, limits::MAX_MAGNITUDE)
                .check(v)
                .map_err(|m| ctx.err(&format!("learning.prior_bound.{field}"), m))?;
        }
    }
    if let Some(fit) = &l.fit {
        check_fit(ctx, fit, lim, seed)?;
    }
    Ok(LearningSettings {
        kernel,
        batches: l.batches.clone(),
        noise_std: l.noise_std,
        delta: l.delta,
        inputs,
        prior_bound: l.prior_bound,
        fit: l.fit,
        directions,
    })
}

/// `[learning.fit]`: a size within `[10, max_gram_points]`, 1 to 100 starts, and a seed
/// other than the experiment's (the fitting data independent of every batch).
fn check_fit(ctx: &Context<'_>, fit: &HyperparameterFit, lim: &Limits, seed: u64) -> Result<()> {
    if !(10..=lim.max_gram_points).contains(&fit.size) {
        return Err(ctx.err(
            "learning.fit.size",
            format!(
                "expected between 10 and {} fitting points, got {} (the upper limit is `[limits] max_gram_points`)",
                lim.max_gram_points,
                fit.size
            ),
        ));
    }
    if !(1..=100).contains(&fit.restarts) {
        return Err(ctx.err(
            "learning.fit.restarts",
            format!("expected between 1 and 100 starts, got {}", fit.restarts),
        ));
    }
    if fit.seed == Some(seed) {
        return Err(ctx.err(
            "learning.fit.seed",
            format!(
                "the fitting data must be independent of the batches: choose a seed other than the experiment's {}",
                seed
            ),
        ));
    }
    Ok(())
}

/// The orthonormal basis `E` (`m × q`) of the given input-space directions (Gram–Schmidt),
/// or why they do not span a `q`-dimensional subspace of `ℝᵐ`.
fn orthonormal_directions(
    rows: &[Vec<f64>],
    m: usize,
) -> std::result::Result<DMatrix<f64>, String> {
    if rows.is_empty() || rows.len() > m {
        return Err(format!(
            "expected 1 to {m} directions of length {m}, got {}",
            rows.len()
        ));
    }
    let mut e = DMatrix::zeros(m, rows.len());
    for (j, r) in rows.iter().enumerate() {
        if r.len() != m || r.iter().any(|v| !v.is_finite()) {
            return Err(format!(
                "direction {j} must have {m} finite components (one per input), got {r:?}"
            ));
        }
        let mut v = DVector::from_column_slice(r);
        for k in 0..j {
            let d = e.column(k).dot(&v);
            v -= e.column(k) * d;
        }
        let norm = v.norm();
        if norm <= 1e-9 * DVector::from_column_slice(r).norm().max(1e-300) {
            return Err(format!(
                "direction {j} is zero or depends on the ones before it: {r:?}"
            ));
        }
        e.set_column(j, &(v / norm));
    }
    Ok(e)
}
