//! Hyperparameter fitting: maximise the log marginal likelihood (math.md §2.5) over
//! `θ = (log σ_f, log ℓ₁..log ℓ_d, log σ)` inside a box, with argmin's L-BFGS (More–Thuente
//! line search) and seeded restarts.
//!
//! The box is enforced by a smooth change of variables `θ = lo + (hi − lo)·s(z)`, `s` the
//! logistic function, so L-BFGS runs unconstrained in `z` (chain rule:
//! `∂/∂z = (hi − lo) s(1 − s) ∂/∂θ`). Default box (math.md §2.5): `σ_f ∈ [10⁻³, 10²]·std(y)`,
//! `ℓ_i ∈ [10⁻², 10²]·range_i`, `σ ∈ [10⁻⁴, 1]·std(y)` (floors keep it non-degenerate).
//! The first start is the kernel's current hyperparameters; the others are uniform in the
//! log-box from a seeded generator. The guarantee of §3 assumes hyperparameters that do not
//! depend on the data the bound is computed from: an experiment fits them once, on a data set
//! of its own (`[learning.fit]`, see `gp::FrozenHyperparameters`), and conditions every batch
//! with them unchanged.

use argmin::core::{CostFunction, Executor, Gradient, State};
use argmin::solver::linesearch::MoreThuenteLineSearch;
use argmin::solver::quasinewton::LBFGS;
use nalgebra::{DMatrix, DVector};
use rand::rngs::StdRng;
use rand::{RngExt, SeedableRng};
use serde::{Deserialize, Serialize};

use super::likelihood::log_marginal_likelihood_with_gradient;
use super::output::GpOutput;
use crate::error::{Error, Result};
use crate::kernel::Kernel;

/// Settings of a hyperparameter fit.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FitSettings {
    /// Starts of L-BFGS (the first from the current hyperparameters).
    pub restarts: usize,
    /// Seed of the random starts.
    pub seed: u64,
    /// L-BFGS iterations per start.
    pub max_iterations: u64,
    /// Fit the noise `σ` too (otherwise it stays at the given value).
    pub fit_noise: bool,
}

impl Default for FitSettings {
    fn default() -> Self {
        Self {
            restarts: 5,
            seed: 0,
            max_iterations: 100,
            fit_noise: true,
        }
    }
}

/// What a fit found.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FitReport {
    /// The best log marginal likelihood.
    pub log_marginal_likelihood: f64,
    /// The best log-hyperparameters (kernel's, then `log σ`).
    pub log_hyperparameters: Vec<f64>,
    /// Starts that ran to completion.
    pub successful_starts: usize,
    /// Objective evaluations over all starts.
    pub evaluations: usize,
}

/// Last evaluation `(z, −log p, ∂/∂z)`: argmin asks for the cost and the gradient
/// separately at the same point, and both come from one factorisation.
type Cache = std::sync::Mutex<Option<(Vec<f64>, f64, Vec<f64>)>>;

struct NegativeLml<'a> {
    kernel: &'a dyn Kernel,
    inputs: &'a DMatrix<f64>,
    targets: &'a DVector<f64>,
    lo: Vec<f64>,
    hi: Vec<f64>,
    /// The fixed σ, when the noise is not fitted (then θ has no `log σ` entry).
    fixed_noise: Option<f64>,
    cache: Cache,
    /// Objective evaluations (shared by the clones of one start).
    evaluations: std::sync::Arc<std::sync::atomic::AtomicUsize>,
}

impl Clone for NegativeLml<'_> {
    fn clone(&self) -> Self {
        Self {
            kernel: self.kernel,
            inputs: self.inputs,
            targets: self.targets,
            lo: self.lo.clone(),
            hi: self.hi.clone(),
            fixed_noise: self.fixed_noise,
            cache: Cache::new(None),
            evaluations: self.evaluations.clone(),
        }
    }
}

fn logistic(z: f64) -> f64 {
    1.0 / (1.0 + (-z).exp())
}

impl NegativeLml<'_> {
    fn theta(&self, z: &[f64]) -> Vec<f64> {
        z.iter()
            .enumerate()
            .map(|(i, zi)| self.lo[i] + (self.hi[i] - self.lo[i]) * logistic(*zi))
            .collect()
    }

    fn z_of(&self, theta: &[f64]) -> Vec<f64> {
        theta
            .iter()
            .enumerate()
            .map(|(i, t)| {
                let s = ((t - self.lo[i]) / (self.hi[i] - self.lo[i])).clamp(1e-6, 1.0 - 1e-6);
                (s / (1.0 - s)).ln()
            })
            .collect()
    }

    fn evaluate(&self, z: &[f64]) -> Result<(f64, Vec<f64>)> {
        if let Ok(guard) = self.cache.lock()
            && let Some((cz, c, g)) = guard.as_ref()
            && cz.as_slice() == z
        {
            return Ok((*c, g.clone()));
        }
        let result = self.evaluate_uncached(z)?;
        if let Ok(mut guard) = self.cache.lock() {
            *guard = Some((z.to_vec(), result.0, result.1.clone()));
        }
        Ok(result)
    }

    fn evaluate_uncached(&self, z: &[f64]) -> Result<(f64, Vec<f64>)> {
        self.evaluations
            .fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        let theta = self.theta(z);
        let p = self.kernel.log_hyperparameters().len();
        let mut k = self.kernel.box_clone();
        k.set_log_hyperparameters(&DVector::from_column_slice(&theta[..p]))?;
        let noise = self.fixed_noise.unwrap_or_else(|| theta[p].exp());
        let (lml, grad) =
            log_marginal_likelihood_with_gradient(k.as_ref(), noise, self.inputs, self.targets)?;
        let dz = (0..z.len())
            .map(|i| {
                let s = logistic(z[i]);
                -grad[i] * (self.hi[i] - self.lo[i]) * s * (1.0 - s)
            })
            .collect();
        Ok((-lml, dz))
    }
}

impl CostFunction for NegativeLml<'_> {
    type Param = Vec<f64>;
    type Output = f64;
    fn cost(&self, z: &Vec<f64>) -> std::result::Result<f64, argmin::core::Error> {
        self.evaluate(z)
            .map(|r| r.0)
            .map_err(|e| argmin::core::Error::msg(e.to_string()))
    }
}

impl Gradient for NegativeLml<'_> {
    type Param = Vec<f64>;
    type Gradient = Vec<f64>;
    fn gradient(&self, z: &Vec<f64>) -> std::result::Result<Vec<f64>, argmin::core::Error> {
        self.evaluate(z)
            .map(|r| r.1)
            .map_err(|e| argmin::core::Error::msg(e.to_string()))
    }
}

fn std_dev(y: &DVector<f64>) -> f64 {
    let n = y.len().max(1) as f64;
    let mean = y.sum() / n;
    (y.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / n)
        .sqrt()
        .max(1e-6)
}

/// Fits the hyperparameters of `kernel` (and of `σ` when `settings.fit_noise`) to the data by
/// maximising the log marginal likelihood, and returns the conditioned GP.
pub fn fit_hyperparameters(
    kernel: &dyn Kernel,
    noise_std: f64,
    inputs: &DMatrix<f64>,
    targets: &DVector<f64>,
    settings: &FitSettings,
) -> Result<(GpOutput, FitReport)> {
    if targets.len() < 2 {
        return Err(Error::setting(
            "fit",
            format!(
                "fitting hyperparameters needs at least 2 data points, got {}",
                targets.len()
            ),
        ));
    }
    if settings.restarts == 0 {
        return Err(Error::setting("restarts", "expected at least one start"));
    }
    let sy = std_dev(targets);
    let d = inputs.nrows();
    let mut lo = vec![(1e-3 * sy).ln()];
    let mut hi = vec![(1e2 * sy).ln()];
    for i in 0..d {
        let row = inputs.row(i);
        let range = (row.max() - row.min()).max(1e-3);
        lo.push((1e-2 * range).ln());
        hi.push((1e2 * range).ln());
    }
    let fixed_noise = (!settings.fit_noise).then_some(noise_std);
    if settings.fit_noise {
        lo.push((1e-4 * sy).ln());
        hi.push(sy.ln());
    }
    let problem = NegativeLml {
        kernel,
        inputs,
        targets,
        lo,
        hi,
        fixed_noise,
        cache: Cache::new(None),
        evaluations: Default::default(),
    };
    let mut start = kernel
        .log_hyperparameters()
        .iter()
        .copied()
        .collect::<Vec<_>>();
    if settings.fit_noise {
        start.push(noise_std.ln());
    }
    let mut rng = StdRng::seed_from_u64(settings.seed);
    let starts: Vec<Vec<f64>> = (0..settings.restarts)
        .map(|r| {
            if r == 0 {
                start.clone()
            } else {
                (0..problem.lo.len())
                    .map(|i| rng.random_range(problem.lo[i]..problem.hi[i]))
                    .collect()
            }
        })
        .collect();
    // Starts run one after the other: each factorisation already uses every core through
    // OpenBLAS, and running starts in parallel oversubscribes them (measured 1.7× slower).
    let runs: Vec<Option<(f64, Vec<f64>, usize)>> = starts
        .iter()
        .map(|theta0| {
            let z0 = problem.z_of(theta0);
            let solver = LBFGS::new(MoreThuenteLineSearch::new(), 7)
                .with_tolerance_grad(1e-3)
                .ok()?
                .with_tolerance_cost(1e-5)
                .ok()?;
            let result = Executor::new(problem.clone(), solver)
                .configure(|s| s.param(z0).max_iters(settings.max_iterations))
                .run()
                .ok()?;
            let state = result.state();
            let z = state.get_best_param()?;
            let cost = state.get_best_cost();
            cost.is_finite().then(|| (cost, problem.theta(z), 0))
        })
        .collect();
    let successes = runs.iter().filter(|r| r.is_some()).count();
    let evaluations = problem
        .evaluations
        .load(std::sync::atomic::Ordering::Relaxed);
    let mut best: Option<(f64, Vec<f64>)> = None;
    for (cost, theta, _) in runs.into_iter().flatten() {
        if best.as_ref().is_none_or(|(c, _)| cost < *c) {
            best = Some((cost, theta));
        }
    }
    let Some((_, theta)) = best else {
        return Err(Error::setting(
            "fit",
            "every L-BFGS start failed (the Gram matrix was never positive definite)",
        ));
    };
    let p = kernel.log_hyperparameters().len();
    let mut k = kernel.box_clone();
    k.set_log_hyperparameters(&DVector::from_column_slice(&theta[..p]))?;
    let noise = fixed_noise.unwrap_or_else(|| theta[p].exp());
    let gp = GpOutput::fit(k, noise, inputs.clone(), targets.clone())?;
    let report = FitReport {
        log_marginal_likelihood: gp.log_marginal_likelihood(),
        log_hyperparameters: theta,
        successful_starts: successes,
        evaluations,
    };
    Ok((gp, report))
}
