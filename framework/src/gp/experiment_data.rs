//! Learning for an experiment: the world file's `[learning]` settings applied to data drawn
//! from its `[truth]` (math.md §1.4), giving the GP whose mean `ν` the planner and the
//! controller use. Data sets are nested (the first `N` of one seeded draw), so batch sizes
//! `0 < 25 < 100` share points.

use super::data::Dataset;
use super::fit::{FitSettings, fit_hyperparameters};
use super::multi::{MultiOutputGp, select_rows};
use crate::error::{Error, Result};
use crate::spec::Experiment;

/// The largest batch the experiment asks for (the size of the one seeded draw).
fn pool_size(experiment: &Experiment, n: usize) -> usize {
    experiment
        .learning
        .as_ref()
        .and_then(|l| l.batches.iter().max().copied())
        .unwrap_or(0)
        .max(n)
}

/// The data of the experiment's truth: `pool` samples from its seed, of which the first `n`
/// are returned; with uncertainty directions `E`, the targets are `η = Eᵀy` (`N × q`).
pub fn experiment_dataset(experiment: &Experiment, n: usize) -> Result<Dataset> {
    let truth = experiment.truth.as_ref().ok_or_else(|| {
        Error::setting(
            "truth",
            "learning needs a [truth] section to draw data from",
        )
    })?;
    let learning = experiment
        .learning
        .as_ref()
        .ok_or_else(|| Error::setting("learning", "learning needs a [learning] section"))?;
    let system = experiment.system.as_ref();
    let data = Dataset::from_truth(
        system,
        truth.as_ref(),
        &system.state_bounds(),
        pool_size(experiment, n),
        learning.noise_std,
        experiment.seed,
    )?;
    let mut data = data.first(n);
    if let Some(e) = &learning.directions {
        data.targets = &data.targets * e;
    }
    Ok(data)
}

/// The GP of `n` data points for the experiment: hyperparameters fitted on those points by
/// maximum marginal likelihood when `fit` (and `n ≥ 10`), else the world file's values.
pub fn learn_for_experiment(experiment: &Experiment, n: usize, fit: bool) -> Result<MultiOutputGp> {
    let learning = experiment
        .learning
        .as_ref()
        .ok_or_else(|| Error::setting("learning", "learning needs a [learning] section"))?;
    let data = experiment_dataset(experiment, n)?;
    let attach = |gp: MultiOutputGp| match &learning.directions {
        Some(e) => gp.with_directions(e.clone()),
        None => Ok(gp),
    };
    if !fit || n < 10 {
        return attach(MultiOutputGp::fit(
            learning.kernel.as_ref(),
            learning.noise_std,
            learning.inputs.clone(),
            &data.states,
            &data.targets,
        )?);
    }
    let inputs = select_rows(&data.states, &learning.inputs);
    let outputs = (0..data.targets.ncols())
        .map(|i| {
            let settings = FitSettings {
                restarts: 3,
                seed: experiment.seed.wrapping_add(i as u64),
                fit_noise: false,
                ..FitSettings::default()
            };
            fit_hyperparameters(
                learning.kernel.as_ref(),
                learning.noise_std,
                &inputs,
                &data.targets.column(i).into_owned(),
                &settings,
            )
            .map(|r| r.0)
        })
        .collect::<Result<Vec<_>>>()?;
    attach(MultiOutputGp::from_outputs(
        outputs,
        learning.inputs.clone(),
        experiment.system.state_dim(),
    )?)
}

/// One GP batch of an experiment: the model learned from the first `data_size` samples and
/// the SHA-256 of those samples (recorded in the certificate).
#[derive(Debug, Clone)]
pub struct LearnedBatch {
    /// `N`.
    pub data_size: usize,
    /// The GP (hyperparameters fitted, then frozen).
    pub gp: std::sync::Arc<MultiOutputGp>,
    /// SHA-256 (hex) of the data's states and targets.
    pub data_hash: String,
}

impl LearnedBatch {
    /// Learns batch `n` of the experiment (math.md §1.4, §2.5).
    pub fn learn(experiment: &Experiment, n: usize) -> Result<Self> {
        let gp = learn_for_experiment(experiment, n, true)?;
        let data = experiment_dataset(experiment, n)?;
        let mut bytes = Vec::with_capacity(8 * (data.states.len() + data.targets.len()));
        for v in data.states.iter().chain(data.targets.iter()) {
            bytes.extend_from_slice(&v.to_le_bytes());
        }
        Ok(Self {
            data_size: n,
            gp: std::sync::Arc::new(gp),
            data_hash: crate::io::sha256_hex(&bytes),
        })
    }
}
