//! Extreme eigenvalues of `W` on a grid (the measured bounds stored with a synthesised
//! metric) and the outer search on `λ` of theory.md §4.3 ("Outer loop": a line search or
//! bisection on `λ` under a condition-number cap).

use nalgebra::{DMatrix, DVector};
use serde::{Deserialize, Serialize};

use super::basis::Basis;
use super::metric::Metric;
use super::sampling::Grid;
use super::synthesis::{Synthesis, SynthesisSettings, SynthesisStatus, synthesize};
use crate::error::Result;
use crate::numerics::Bounds;
use crate::system::ControlAffineSystem;

/// The smallest and largest eigenvalue of `W` over a grid.
pub fn eigen_extremes(metric: &Metric, grid: &Grid) -> (f64, f64) {
    let n = metric.state_dim();
    let mut ws = metric.workspace();
    let mut w = DMatrix::zeros(n, n);
    let mut x = DVector::zeros(n);
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for s in 0..grid.len() {
        grid.state(s, &mut x);
        metric.eval(x.as_slice(), &mut ws, &mut w, None);
        let eig = w.clone().symmetric_eigenvalues();
        lo = lo.min(eig.min());
        hi = hi.max(eig.max());
    }
    (lo, hi)
}

/// One step of the outer search: the λ tried, what the SDP said and the condition bound.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LambdaTrial {
    /// The rate tried.
    pub lambda: f64,
    /// The SDP's outcome.
    pub status: SynthesisStatus,
    /// `w̄/w̲` of the measured bounds, when solved.
    pub condition: Option<f64>,
}

/// Outer search on `λ` (theory.md §4.3, "Outer loop"): bisection for the largest
/// `λ ∈ [lo, hi]` whose SDP is feasible under `settings.condition_cap` (needed: without a
/// cap the car is feasible at every `λ`). Returns the best solved synthesis (if any) and the
/// trials.
pub fn search_lambda(
    system: &dyn ControlAffineSystem,
    basis: &Basis,
    domain: &Bounds,
    settings: &SynthesisSettings,
    range: (f64, f64),
    bisections: usize,
) -> Result<(Option<Synthesis>, Vec<LambdaTrial>)> {
    let mut trials = Vec::new();
    let mut best: Option<Synthesis> = None;
    let run = |lambda: f64,
               trials: &mut Vec<LambdaTrial>,
               best: &mut Option<Synthesis>|
     -> Result<bool> {
        let s = synthesize(
            system,
            basis,
            domain,
            &SynthesisSettings {
                lambda,
                ..settings.clone()
            },
        )?;
        let condition = s.metric.as_ref().map(|m| m.w_bounds().1 / m.w_bounds().0);
        trials.push(LambdaTrial {
            lambda,
            status: s.status,
            condition,
        });
        let ok = s.status == SynthesisStatus::Solved;
        if ok {
            *best = Some(s);
        }
        Ok(ok)
    };
    let (mut lo, mut hi) = range;
    if run(hi, &mut trials, &mut best)? {
        return Ok((best, trials));
    }
    if !run(lo, &mut trials, &mut best)? {
        return Ok((None, trials));
    }
    for _ in 0..bisections {
        let mid = 0.5 * (lo + hi);
        if run(mid, &mut trials, &mut best)? {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    // Successes only raise `lo`, so `best` holds the largest feasible λ found.
    Ok((best, trials))
}
