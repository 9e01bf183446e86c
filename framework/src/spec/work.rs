//! The work and memory a checked experiment will take, estimated before any of it is spent,
//! and refused beyond [`crate::limits`].

use super::experiment::Experiment;
use crate::limits::{self, num};
use crate::plan::ProblemSettings;

/// What a run of the experiment will cost, from its validated settings alone.
#[derive(Debug, Clone, PartialEq)]
pub struct WorkEstimate {
    /// Knots of the planned trajectory (ALTRO), or of BIT*'s longest steered edge.
    pub knots: f64,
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

    /// The field and the reason of the first estimate beyond its limit.
    pub fn first_excess(&self) -> Option<(&'static str, String)> {
        if !limits::within(self.knots, limits::MAX_KNOTS) {
            return Some((
                "planner.time_step",
                format!(
                    "{} knots; the limit is {}",
                    num(self.knots),
                    num(limits::MAX_KNOTS)
                ),
            ));
        }
        if !limits::within(self.steps_per_run, limits::MAX_STEPS_PER_RUN) {
            // Name the setting that makes the count large: a long extra time or a short step.
            let field = if self.extra_time > self.plan_duration.max(1.0) {
                "simulation.extra_time"
            } else {
                "simulation.plant_step"
            };
            return Some((
                field,
                format!(
                    "(plan duration + extra_time) / plant_step = {} plant steps per run; the limit is {}",
                    num(self.steps_per_run),
                    num(limits::MAX_STEPS_PER_RUN)
                ),
            ));
        }
        if !limits::within(self.total_steps, limits::MAX_TOTAL_STEPS) {
            return Some((
                "experiment.runs",
                format!(
                    "{} plant steps in all (steps per run × runs × modes); the limit is {}",
                    num(self.total_steps),
                    num(limits::MAX_TOTAL_STEPS)
                ),
            ));
        }
        None
    }
}

impl Experiment {
    /// The settings the planner will use (the defaults without a `[planner]`).
    fn planned_settings(&self) -> (ProblemSettings, bool) {
        match &self.planner {
            Some(p) => (
                p.problem_settings().cloned().unwrap_or_default(),
                p.name() == "bit_star",
            ),
            None => (ProblemSettings::default(), false),
        }
    }

    /// The work this experiment asks for (see [`WorkEstimate`]).
    pub fn work_estimate(&self) -> WorkEstimate {
        let (settings, free_horizon) = self.planned_settings();
        let plan_duration = if free_horizon { 0.0 } else { settings.horizon };
        let knots = if free_horizon { 0.0 } else { settings.knots() };
        let steps_per_run =
            (plan_duration + self.simulation.extra_time) / self.simulation.plant_step;
        let total_steps =
            steps_per_run * self.monte_carlo.runs as f64 * self.monte_carlo.modes.len() as f64;
        let gram_points = self.learning.as_ref().map_or(0, |l| {
            let batch = l.batches.iter().copied().max().unwrap_or(0);
            batch.max(l.fit.map_or(0, |f| f.size))
        });
        WorkEstimate {
            knots,
            steps_per_run,
            plan_duration,
            extra_time: self.simulation.extra_time,
            total_steps,
            gram_points,
            obstacles: self.world.obstacles().len(),
        }
    }
}
