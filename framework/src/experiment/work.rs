//! The work and memory a checked experiment will take, estimated before any of it is spent,
//! and refused beyond [`crate::limits`].

use super::Experiment;
use crate::limits::{self, Limits, num};
use crate::plan::{PlannerWork, ProblemSettings};

/// What a run of the experiment will cost, from its validated settings alone.
#[derive(Debug, Clone, PartialEq)]
pub struct WorkEstimate {
    /// Knots of the planned trajectory (ALTRO), or of BIT*'s longest steered edge.
    pub knots: f64,
    /// Sampling batches of the planner (BIT*; 0 for ALTRO).
    pub batches: usize,
    /// Samples per batch.
    pub batch_size: usize,
    /// Plant steps of one simulated run: `(plan duration + extra_time) / plant_step` (for a
    /// planner without a fixed horizon, BIT*, `extra_time` only; the run checks the rest).
    pub steps_per_run: f64,
    /// The plan's duration (s) in that count.
    pub plan_duration: f64,
    /// `simulation.extra_time` (s) in that count.
    pub extra_time: f64,
    /// Plant steps of the whole experiment: steps per run × runs × modes.
    pub total_steps: f64,
    /// The largest GP data set (points): a batch or the hyperparameter fit.
    pub gram_points: usize,
    /// Obstacles in the world.
    pub obstacles: usize,
}

impl WorkEstimate {
    /// The Gram matrix of the largest data set, in MB.
    pub fn gram_megabytes(&self) -> f64 {
        limits::gram_megabytes(self.gram_points)
    }

    /// The field and the reason of the first estimate beyond its limit in `limits`: the
    /// planner's, then the simulation's and the learning's.
    pub fn first_excess(&self, limits: &Limits) -> Option<(&'static str, String)> {
        self.planner_excess(limits)
            .or_else(|| self.simulation_excess(limits))
    }

    /// Knots, BIT* batches and batch size beyond their limits.
    fn planner_excess(&self, limits: &Limits) -> Option<(&'static str, String)> {
        if !limits::within(self.knots, limits.max_knots) {
            return Some((
                "planner.time_step",
                beyond_limit(
                    if self.batches > 0 {
                        format!("the longest steered edge has {} knots", num(self.knots))
                    } else {
                        format!("horizon / time_step gives {} knots", num(self.knots))
                    },
                    num(limits.max_knots),
                    "max_knots",
                ),
            ));
        }
        if self.batches > limits.max_bit_batches {
            return Some((
                "planner.search.max_batches",
                beyond_limit(
                    format!("{} batches", self.batches),
                    limits.max_bit_batches.to_string(),
                    "max_bit_batches",
                ),
            ));
        }
        if self.batch_size > limits.max_bit_batch_size {
            return Some((
                "planner.search.batch_size",
                beyond_limit(
                    format!("{} samples per batch", self.batch_size),
                    limits.max_bit_batch_size.to_string(),
                    "max_bit_batch_size",
                ),
            ));
        }
        None
    }

    /// Plant steps per run and in all, and the largest Gram matrix, beyond their limits.
    fn simulation_excess(&self, limits: &Limits) -> Option<(&'static str, String)> {
        if !limits::within(self.steps_per_run, limits.max_steps_per_run) {
            // Name the setting that makes the count large: a long extra time or a short step.
            let field = if self.extra_time > self.plan_duration.max(1.0) {
                "simulation.extra_time"
            } else {
                "simulation.plant_step"
            };
            return Some((
                field,
                beyond_limit(
                    format!(
                        "(plan duration + extra_time) / plant_step = {} plant steps per run",
                        num(self.steps_per_run)
                    ),
                    num(limits.max_steps_per_run),
                    "max_steps_per_run",
                ),
            ));
        }
        if !limits::within(self.total_steps, limits.max_total_steps) {
            return Some((
                "experiment.runs",
                beyond_limit(
                    format!(
                        "{} plant steps in all (steps per run × runs × modes)",
                        num(self.total_steps)
                    ),
                    num(limits.max_total_steps),
                    "max_total_steps",
                ),
            ));
        }
        if self.gram_points > limits.max_gram_points {
            return Some((
                "learning.batches",
                beyond_limit(
                    format!(
                        "a data set of {} points needs a {} MB Gram matrix",
                        self.gram_points,
                        num(self.gram_megabytes())
                    ),
                    format!("{} points", limits.max_gram_points),
                    "max_gram_points",
                ),
            ));
        }
        None
    }
}

impl Experiment {
    /// The work this experiment asks for (see [`WorkEstimate`]).
    pub fn work_estimate(&self) -> WorkEstimate {
        let planner = self.planner.as_ref().map_or(
            PlannerWork {
                knots: ProblemSettings::default().knots(),
                duration: ProblemSettings::default().horizon,
                batches: 0,
                batch_size: 0,
            },
            |p| p.work(),
        );
        let steps_per_run =
            (planner.duration + self.simulation.extra_time) / self.simulation.plant_step;
        let total_steps =
            steps_per_run * self.monte_carlo.runs as f64 * self.monte_carlo.modes.len() as f64;
        let gram_points = self.learning.as_ref().map_or(0, |l| {
            let batch = l.batches.iter().copied().max().unwrap_or(0);
            batch.max(l.fit.map_or(0, |f| f.size))
        });
        WorkEstimate {
            knots: planner.knots,
            batches: planner.batches,
            batch_size: planner.batch_size,
            steps_per_run,
            plan_duration: planner.duration,
            extra_time: self.simulation.extra_time,
            total_steps,
            gram_points,
            obstacles: self.world.obstacles().len(),
        }
    }
}

/// "`what`; the limit is `limit` (how to raise `key`)".
fn beyond_limit(what: String, limit: String, key: &str) -> String {
    format!("{what}; the limit is {limit} ({})", Limits::raise_hint(key))
}
