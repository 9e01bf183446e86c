//! How `h` is learned: the kernel, the data-set sizes, the noise, `δ`, the inputs the GP
//! sees, known prior bounds, the separate hyperparameter fit and the uncertainty's
//! directions (theory.md §1.4, §3).

use serde::{Deserialize, Serialize};

use crate::kernel::Kernel;

/// The GP learning settings (a world file's `[learning]`, checked).
#[derive(Debug)]
pub struct LearningSettings {
    /// The kernel (initial hyperparameters), one copy per output of `h`.
    pub kernel: Box<dyn Kernel>,
    /// Data-set sizes, in order.
    pub batches: Vec<usize>,
    /// Data noise `σ`.
    pub noise_std: f64,
    /// Failure probability `δ`.
    pub delta: f64,
    /// State coordinates the GP sees.
    pub inputs: Vec<usize>,
    /// Known deterministic bounds on `‖h‖`, `‖∂h/∂x‖`.
    pub prior_bound: Option<PriorBound>,
    /// The separate hyperparameter fit, or `None` for the kernel's given values.
    pub fit: Option<HyperparameterFit>,
    /// `E` (`m × q`, orthonormal columns): `h = Eη`; `None` is `E = I_m`.
    pub directions: Option<nalgebra::DMatrix<f64>>,
}

impl LearningSettings {
    /// The number of GP outputs `q` (components of `η`) for `m` input channels.
    pub fn outputs(&self, m: usize) -> usize {
        self.directions.as_ref().map_or(m, |e| e.ncols())
    }
}

/// Known deterministic bounds (a world file's `[learning.prior_bound]`): `sup ‖h‖ ≤ value`, `sup ‖∂h/∂x‖ ≤ jacobian`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PriorBound {
    /// Bound on `‖h(x)‖`.
    pub value: f64,
    /// Bound on `‖∂h/∂x(x)‖`.
    pub jacobian: f64,
}

/// The separate hyperparameter fit (a world file's `[learning.fit]`): the hyperparameters are fitted once, on `size` samples of the truth drawn
/// with their own `seed`, and frozen before any batch is learned.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct HyperparameterFit {
    /// Points of the separate fitting data set.
    pub size: usize,
    /// Seed of that data set (default: a stream of the experiment seed distinct from the
    /// batches'); it must differ from the experiment's seed.
    #[serde(default)]
    pub seed: Option<u64>,
    /// Starts of the likelihood maximisation.
    #[serde(default = "default_fit_restarts")]
    pub restarts: usize,
    /// Fit the noise `σ` too (default: keep `noise_std`).
    #[serde(default)]
    pub noise: bool,
}

fn default_fit_restarts() -> usize {
    3
}
