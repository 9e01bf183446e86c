//! Stage 1, learn: the metric, then the hyperparameters (settled once, never from a batch's
//! data: theory.md §3), then every GP batch of `[learning]` with `N > 0`.

use std::sync::Arc;

use super::super::{Experiment, FrozenHyperparameters, LearnedBatch, Progress, StageTime};
use super::timed;
use crate::ccm::{Metric, metric_for_world};
use crate::error::{Error, Result};

/// What the certificate needs besides the plans: the metric and the learned batches.
#[derive(Debug)]
pub struct Learned {
    /// The contraction metric (synthesised or loaded).
    pub metric: Arc<Metric>,
    /// The hyperparameters every batch uses.
    pub hyperparameters: FrozenHyperparameters,
    /// One GP per data-set size `N > 0`, in the order of `[learning].batches`.
    pub batches: Vec<LearnedBatch>,
}

impl Learned {
    /// The data-set sizes of the batches.
    pub fn sizes(&self) -> Vec<usize> {
        self.batches.iter().map(|b| b.data_size).collect()
    }

    /// The batch learned from `n` points, if any.
    pub fn batch(&self, n: usize) -> Option<&LearnedBatch> {
        self.batches.iter().find(|b| b.data_size == n)
    }
}

/// Learns everything the experiment's certificates need.
pub fn learn(
    experiment: &Experiment,
    progress: &dyn Progress,
    timings: &mut Vec<StageTime>,
) -> Result<Learned> {
    let source = experiment.metric.as_ref().ok_or_else(|| {
        Error::setting("metric", "running an experiment needs a [metric] section")
    })?;
    let learning = experiment.learning.as_ref().ok_or_else(|| {
        Error::setting(
            "learning",
            "running an experiment needs a [learning] section",
        )
    })?;

    progress.begin("metric", 1);
    let metric = timed(timings, "metric", || {
        metric_for_world(experiment.system.as_ref(), source)
    })?;
    progress.end();

    let sizes: Vec<usize> = learning
        .batches
        .iter()
        .copied()
        .filter(|&n| n > 0)
        .collect();
    progress.begin("learning", sizes.len() as u64 + 1);
    let learned = timed(timings, "learning", || {
        let hyperparameters = FrozenHyperparameters::for_experiment(experiment)?;
        progress.advance();
        let batches = sizes
            .iter()
            .map(|&n| {
                let b = LearnedBatch::learn(experiment, &hyperparameters, n);
                progress.advance();
                b
            })
            .collect::<Result<Vec<_>>>()?;
        Ok::<_, Error>(Learned {
            metric: Arc::new(metric.0),
            hyperparameters,
            batches,
        })
    });
    progress.end();
    learned
}
