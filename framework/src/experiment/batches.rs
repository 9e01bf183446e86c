//! Learning for an experiment: the world file's `[learning]` settings applied to data drawn
//! from its `[truth]` (theory.md §1.4), giving the GP whose mean `ν` the planner and the
//! controller use.
//!
//! The uniform error bound (Theorem 3) holds for hyperparameters that do not depend on the
//! data it is computed from. So the hyperparameters are settled **once, before any batch**
//! ([`FrozenHyperparameters`]): either the kernel's values as the world file gives them, or a
//! maximum-likelihood fit on a separate data set of `[learning.fit]` (its own size and seed,
//! drawn independently of the batches). Every batch is then conditioned on its own data with
//! those values unchanged. Batch data sets are nested (the first `N` of one seeded draw), so
//! batch sizes `0 < 25 < 100` share points.

use serde::{Deserialize, Serialize};

use super::Experiment;
use crate::error::{Error, Result};
use crate::gp::{
    Dataset, FitSettings, LearningSettings, MultiOutputGp, fit_hyperparameters, select_rows,
};
use crate::kernel::Kernel;

/// The largest batch the experiment asks for (the size of the one seeded draw).
fn pool_size(experiment: &Experiment, n: usize) -> usize {
    experiment
        .learning
        .as_ref()
        .and_then(|l| l.batches.iter().max().copied())
        .unwrap_or(0)
        .max(n)
}

fn learning(experiment: &Experiment) -> Result<&LearningSettings> {
    experiment
        .learning
        .as_ref()
        .ok_or_else(|| Error::setting("learning", "learning needs a [learning] section"))
}

/// `count` samples of the experiment's truth drawn with `seed`; with uncertainty directions
/// `E` the targets are `η = Eᵀy` (`N × q`).
fn truth_samples(experiment: &Experiment, count: usize, seed: u64) -> Result<Dataset> {
    let truth = experiment.truth.as_ref().ok_or_else(|| {
        Error::setting(
            "truth",
            "learning needs a [truth] section to draw data from",
        )
    })?;
    let learning = learning(experiment)?;
    let system = experiment.system.as_ref();
    let mut data = Dataset::from_truth(
        system,
        truth.as_ref(),
        &system.state_bounds(),
        count,
        learning.noise_std,
        seed,
    )?;
    if let Some(e) = &learning.directions {
        data.targets = &data.targets * e;
    }
    Ok(data)
}

/// The data of batch `n`: the first `n` of one draw of `max(batches)` samples with the
/// experiment's seed.
pub fn experiment_dataset(experiment: &Experiment, n: usize) -> Result<Dataset> {
    Ok(truth_samples(experiment, pool_size(experiment, n), experiment.seed)?.first(n))
}

/// The seed of the fitting data set when `[learning.fit]` names none: a SplitMix64 stream of
/// the experiment seed, distinct from it (so from the batches' draw).
pub fn default_fit_seed(seed: u64) -> u64 {
    let mut z = seed ^ 0x6669_745F_6461_7461; // "fit_data"
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^= z >> 31;
    if z == seed { z.wrapping_add(1) } else { z }
}

/// The hyperparameters of one GP output as recorded in `certificate.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct OutputHyperparameters {
    /// The kernel's registered name.
    pub kernel: String,
    /// Its log-hyperparameters (for the stationary kernels: `log σ_f`, then `log ℓ_j`).
    pub log_hyperparameters: Vec<f64>,
    /// The noise standard deviation `σ`.
    pub noise_std: f64,
    /// The log marginal likelihood on the fitting data (fits only).
    pub log_marginal_likelihood: Option<f64>,
}

/// Where the frozen hyperparameters came from, as recorded in `certificate.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct HyperparameterRecord {
    /// `"given"` (the world file's values) or `"fit"` (a separate data set).
    pub source: String,
    /// Points of the fitting data set.
    pub fit_size: Option<usize>,
    /// Its seed (never the batches').
    pub fit_seed: Option<u64>,
    /// SHA-256 of its states and targets.
    pub fit_data_hash: Option<String>,
    /// One entry per GP output.
    pub outputs: Vec<OutputHyperparameters>,
}

/// Hyperparameters settled before any batch: one kernel and noise per GP output.
#[derive(Debug)]
pub struct FrozenHyperparameters {
    kernels: Vec<Box<dyn Kernel>>,
    noise_stds: Vec<f64>,
    record: HyperparameterRecord,
}

impl Clone for FrozenHyperparameters {
    fn clone(&self) -> Self {
        Self {
            kernels: self.kernels.iter().map(|k| k.box_clone()).collect(),
            noise_stds: self.noise_stds.clone(),
            record: self.record.clone(),
        }
    }
}

fn data_hash(data: &Dataset) -> String {
    let mut bytes = Vec::with_capacity(8 * (data.states.len() + data.targets.len()));
    for v in data.states.iter().chain(data.targets.iter()) {
        bytes.extend_from_slice(&v.to_le_bytes());
    }
    crate::io::sha256_hex(&bytes)
}

impl FrozenHyperparameters {
    /// The experiment's hyperparameters: the given kernel for every output, or the fit of
    /// `[learning.fit]` on its own data set (theory.md §2.5), never on a batch.
    pub fn for_experiment(experiment: &Experiment) -> Result<Self> {
        let learning = learning(experiment)?;
        let q = learning.outputs(experiment.system.input_dim());
        let Some(fit) = learning.fit else {
            let kernels: Vec<_> = (0..q).map(|_| learning.kernel.box_clone()).collect();
            let outputs = kernels
                .iter()
                .map(|k| OutputHyperparameters {
                    kernel: k.name().to_string(),
                    log_hyperparameters: k.log_hyperparameters().iter().copied().collect(),
                    noise_std: learning.noise_std,
                    log_marginal_likelihood: None,
                })
                .collect();
            return Ok(Self {
                kernels,
                noise_stds: vec![learning.noise_std; q],
                record: HyperparameterRecord {
                    source: "given".into(),
                    fit_size: None,
                    fit_seed: None,
                    fit_data_hash: None,
                    outputs,
                },
            });
        };
        let seed = fit
            .seed
            .unwrap_or_else(|| default_fit_seed(experiment.seed));
        if seed == experiment.seed {
            return Err(Error::setting(
                "learning.fit.seed",
                format!(
                    "the fitting data must be independent of the batches, but its seed is the experiment's ({seed})"
                ),
            ));
        }
        let data = truth_samples(experiment, fit.size, seed)?;
        let inputs = select_rows(&data.states, &learning.inputs);
        let (mut kernels, mut noise_stds, mut outputs) = (vec![], vec![], vec![]);
        for i in 0..data.targets.ncols() {
            let settings = FitSettings {
                restarts: fit.restarts,
                seed: seed.wrapping_add(i as u64),
                fit_noise: fit.noise,
                ..FitSettings::default()
            };
            let (gp, report) = fit_hyperparameters(
                learning.kernel.as_ref(),
                learning.noise_std,
                &inputs,
                &data.targets.column(i).into_owned(),
                &settings,
            )?;
            outputs.push(OutputHyperparameters {
                kernel: gp.kernel().name().to_string(),
                log_hyperparameters: gp.kernel().log_hyperparameters().iter().copied().collect(),
                noise_std: gp.noise_std(),
                log_marginal_likelihood: Some(report.log_marginal_likelihood),
            });
            kernels.push(gp.kernel().box_clone());
            noise_stds.push(gp.noise_std());
        }
        Ok(Self {
            kernels,
            noise_stds,
            record: HyperparameterRecord {
                source: "fit".into(),
                fit_size: Some(fit.size),
                fit_seed: Some(seed),
                fit_data_hash: Some(data_hash(&data)),
                outputs,
            },
        })
    }

    /// Where they came from and their values.
    pub fn record(&self) -> &HyperparameterRecord {
        &self.record
    }

    /// The GP conditioned on `data` with these hyperparameters (no refit).
    pub fn condition(&self, experiment: &Experiment, data: &Dataset) -> Result<MultiOutputGp> {
        let learning = learning(experiment)?;
        let gp = MultiOutputGp::fit_each(
            self.kernels.iter().map(|k| k.box_clone()).collect(),
            self.noise_stds.clone(),
            learning.inputs.clone(),
            &data.states,
            &data.targets,
        )?;
        match &learning.directions {
            Some(e) => gp.with_directions(e.clone()),
            None => Ok(gp),
        }
    }
}

/// The GP of `n` data points for the experiment, with the hyperparameters frozen before it
/// ([`FrozenHyperparameters::for_experiment`]).
pub fn learn_for_experiment(experiment: &Experiment, n: usize) -> Result<MultiOutputGp> {
    let frozen = FrozenHyperparameters::for_experiment(experiment)?;
    frozen.condition(experiment, &experiment_dataset(experiment, n)?)
}

/// One GP batch of an experiment: the model conditioned on the first `data_size` samples
/// with the frozen hyperparameters, and the SHA-256 of those samples.
#[derive(Debug, Clone)]
pub struct LearnedBatch {
    /// `N`.
    pub data_size: usize,
    /// The GP (hyperparameters frozen before any batch).
    pub gp: std::sync::Arc<MultiOutputGp>,
    /// SHA-256 (hex) of the data's states and targets.
    pub data_hash: String,
}

impl LearnedBatch {
    /// Learns batch `n` of the experiment with `frozen` hyperparameters (theory.md §1.4).
    pub fn learn(
        experiment: &Experiment,
        frozen: &FrozenHyperparameters,
        n: usize,
    ) -> Result<Self> {
        let data = experiment_dataset(experiment, n)?;
        Ok(Self {
            data_size: n,
            gp: std::sync::Arc::new(frozen.condition(experiment, &data)?),
            data_hash: data_hash(&data),
        })
    }
}
