//! Progress reports of the iterative planners (argmin's `Observe` habit): a
//! planner calls every observer it was given at each outer ALTRO iteration and at each BIT*
//! batch and improvement. Observers see values, never the solver, and cannot change it.

use std::fmt::Debug;

/// One progress report.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub enum PlanEvent {
    /// An augmented-Lagrangian (outer) iteration of ALTRO finished.
    AltroOuterIteration {
        /// Outer iteration (1-based).
        outer: usize,
        /// Inner (iLQR) iterations so far.
        iterations: usize,
        /// The objective `J`.
        cost: f64,
        /// Largest constraint violation.
        violation: f64,
    },
    /// BIT* started a batch.
    BitStarBatch {
        /// Batch number (1-based).
        batch: usize,
        /// Tree vertices.
        vertices: usize,
        /// Unconnected samples.
        samples: usize,
        /// Connection radius (m).
        radius: f64,
        /// Best cost so far (`∞` before the first solution).
        best_cost: f64,
    },
    /// BIT* found a better path to the goal.
    BitStarImproved {
        /// Its cost.
        cost: f64,
        /// Seconds since the search started.
        time: f64,
    },
}

/// Receives [`PlanEvent`]s (a progress bar, a log, a test's recorder).
pub trait PlanObserver: Send + Sync + Debug {
    /// Called with each event, in order.
    fn observe(&self, event: &PlanEvent);
}

/// Sends `event` to every observer.
pub(crate) fn notify(observers: &[std::sync::Arc<dyn PlanObserver>], event: PlanEvent) {
    for o in observers {
        o.observe(&event);
    }
}
