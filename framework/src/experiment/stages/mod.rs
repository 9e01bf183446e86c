//! The pipeline of an experiment as typed stages, each a function from one value to the next:
//!
//! ```text
//! Experiment ─learn→ Learned ─certify⇄plan→ Planned ─track→ Tracked ─report→ ExperimentResults
//! ```
//!
//! * [`learn()`]: the metric, the frozen hyperparameters and every GP batch ([`Learned`]);
//! * [`certify()`]: the certificates for bounds `Δ_{u_d}`, `Δ_{ẋ_d}` assumed of the plans
//!   ([`Certified`]);
//! * [`plan()`]: one plan per mode with its own tube; [`certify_and_plan`] iterates certify ⇄
//!   plan under the [`ConvergenceRule`] until the plans need no more than was assumed
//!   ([`Planned`], with its [`Convergence`]);
//! * [`track()`]: the Monte Carlo runs of every planned mode ([`Tracked`]);
//! * [`report()`]: `results.json` from what the stages produced.

mod certify;
mod learn;
mod plan;
mod remedies;
mod report;
mod track;

use std::time::Instant;

pub use certify::{Certified, certify};
pub use learn::{Learned, learn};
pub use plan::{Convergence, ConvergenceRule, Planned, PlannedMode, certify_and_plan, plan};
pub use report::report;
pub(crate) use track::mode_runs;
pub use track::{Tracked, track};

use super::StageTime;

/// Runs `f`, appending its wall-clock time to `timings` under `name`.
pub(super) fn timed<T>(
    timings: &mut Vec<StageTime>,
    name: &'static str,
    f: impl FnOnce() -> T,
) -> T {
    let start = Instant::now();
    let out = f();
    timings.push(StageTime {
        name,
        seconds: start.elapsed().as_secs_f64(),
    });
    out
}
