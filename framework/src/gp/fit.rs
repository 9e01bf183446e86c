//! Hyperparameter fitting: maximise the log marginal likelihood (theory.md §2.5) over
//! `θ = (log σ_f, log ℓ₁..log ℓ_d, log σ)` (the kernel's log-hyperparameters, then `log σ`
//! when the noise is fitted) inside a box, by a projected L-BFGS from several starts.
//!
//! `max_θ log p(y | X, θ)` s.t. `θ ∈ [θ_lo, θ_hi]` is solved as `min −log p` with
//! [`minimize_in_box`](crate::numerics::minimize_in_box): the box is enforced by projection,
//! so the gradient `∂ log p/∂θ` (Rasmussen & Williams eq. 5.9) is used as it is, also on the
//! faces (issue 15: the logistic change of variables used before flattened it there by
//! `s(1 − s) → 0`, and L-BFGS stopped on the faces as "converged"). The step test is on the
//! relative change of the original parameters `σ_f, ℓ_i, σ`; the gradient test is on
//! `∂ log p/∂ log p_i = p_i ∂ log p/∂p_i`, the change per relative change of each parameter.
//! The box and the starts are in [`super::fit_box`]. A point where the Gram matrix cannot be
//! factorised even with jitter, or the likelihood is not finite, counts as `−∞`.
//!
//! The guarantee of §3 assumes hyperparameters that do not depend on the data the bound is
//! computed from: an experiment fits them once, on a data set of its own (`[learning.fit]`,
//! see `gp::FrozenHyperparameters`), and conditions every batch with them unchanged.

use nalgebra::{DMatrix, DVector};
use serde::{Deserialize, Serialize};

use super::fit_box::{FitBox, StartOrigin, data_start};
use super::likelihood::log_marginal_likelihood_with_gradient;
use super::output::GpOutput;
use crate::error::{Error, Result};
use crate::kernel::Kernel;
use crate::numerics::{BoxMinimum, ProjectedLbfgsSettings, Termination, minimize_in_box};

/// Settings of a hyperparameter fit.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FitSettings {
    /// Starts of the optimiser: the data-driven one, then the given hyperparameters, then
    /// Latin hypercube samples of the box.
    pub restarts: usize,
    /// Seed of the random starts.
    pub seed: u64,
    /// Iterations per start.
    pub max_iterations: u64,
    /// Fit the noise `σ` too (otherwise it stays at the given value).
    pub fit_noise: bool,
}

impl Default for FitSettings {
    fn default() -> Self {
        Self {
            restarts: 5,
            seed: 0,
            max_iterations: 200,
            fit_noise: true,
        }
    }
}

/// One start of a fit and where it ended.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FitStart {
    /// Where the start came from.
    pub origin: StartOrigin,
    /// The start, projected into the box (log space).
    pub initial_log_hyperparameters: Vec<f64>,
    /// The end point (log space); the start when it could not be evaluated.
    pub log_hyperparameters: Vec<f64>,
    /// `log p(y | X, θ)` at the end point; `None` when the start could not be evaluated.
    pub log_marginal_likelihood: Option<f64>,
    /// Accepted steps.
    pub iterations: usize,
    /// Likelihood evaluations.
    pub evaluations: usize,
    /// Why it stopped; `None` when the start could not be evaluated.
    pub termination: Option<Termination>,
}

/// What a fit found.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FitReport {
    /// The best log marginal likelihood.
    pub log_marginal_likelihood: f64,
    /// The best log-hyperparameters (kernel's, then `log σ` when fitted).
    pub log_hyperparameters: Vec<f64>,
    /// Starts that could be evaluated.
    pub successful_starts: usize,
    /// Objective evaluations over all starts.
    pub evaluations: usize,
    /// The box searched (log space).
    pub bounds: FitBox,
    /// Every start, in order.
    pub starts: Vec<FitStart>,
}

/// `−log p` and its gradient at `θ`, or `None` where it cannot be evaluated.
fn negative_lml(
    kernel: &dyn Kernel,
    fixed_noise: Option<f64>,
    inputs: &DMatrix<f64>,
    targets: &DVector<f64>,
    theta: &[f64],
) -> Option<(f64, Vec<f64>)> {
    let p = kernel.log_hyperparameters().len();
    let mut k = kernel.box_clone();
    k.set_log_hyperparameters(&DVector::from_column_slice(&theta[..p]))
        .ok()?;
    let noise = fixed_noise.unwrap_or_else(|| theta[p].exp());
    let (lml, grad) =
        log_marginal_likelihood_with_gradient(k.as_ref(), noise, inputs, targets).ok()?;
    let entries = if fixed_noise.is_some() { p } else { p + 1 };
    Some((-lml, grad.iter().take(entries).map(|g| -g).collect()))
}

fn check_fit_data(
    inputs: &DMatrix<f64>,
    targets: &DVector<f64>,
    settings: &FitSettings,
) -> Result<()> {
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
    super::output::check_shapes_and_finite(inputs, targets)
}

/// The starts in order: the data-driven one, the kernel's given hyperparameters (from two
/// restarts on), then `restarts − 2` Latin-hypercube points of the box.
fn fit_starts(
    inputs: &DMatrix<f64>,
    targets: &DVector<f64>,
    settings: &FitSettings,
    bounds: &FitBox,
    given: Vec<f64>,
) -> Vec<(StartOrigin, Vec<f64>)> {
    let mut starts = vec![(
        StartOrigin::Data,
        data_start(inputs, targets, settings.fit_noise),
    )];
    if settings.restarts >= 2 {
        starts.push((StartOrigin::Given, given));
    }
    let random = settings.restarts.saturating_sub(2);
    starts.extend(
        bounds
            .latin_hypercube(random, settings.seed)
            .into_iter()
            .map(|t| (StartOrigin::Random, t)),
    );
    starts
}

impl FitStart {
    /// The report of one start from `theta0`: the optimiser's result, or (`None`: the Gram
    /// matrix was not positive definite there) the start itself, unevaluated.
    fn from_search(origin: StartOrigin, theta0: Vec<f64>, found: Option<BoxMinimum>) -> Self {
        match found {
            Some(m) => FitStart {
                origin,
                initial_log_hyperparameters: theta0,
                log_hyperparameters: m.x,
                log_marginal_likelihood: Some(-m.cost),
                iterations: m.iterations,
                evaluations: m.evaluations,
                termination: Some(m.termination),
            },
            None => FitStart {
                origin,
                log_hyperparameters: theta0.clone(),
                initial_log_hyperparameters: theta0,
                log_marginal_likelihood: None,
                iterations: 0,
                evaluations: 1,
                termination: None,
            },
        }
    }
}

/// Fits the hyperparameters of `kernel` (and of `σ` when `settings.fit_noise`) to the data by
/// maximising the log marginal likelihood, and returns the conditioned GP with the report of
/// every start.
pub fn fit_hyperparameters(
    kernel: &dyn Kernel,
    noise_std: f64,
    inputs: &DMatrix<f64>,
    targets: &DVector<f64>,
    settings: &FitSettings,
) -> Result<(GpOutput, FitReport)> {
    check_fit_data(inputs, targets, settings)?;
    let bounds = FitBox::for_data(inputs, targets, settings.fit_noise)?;
    let fixed_noise = (!settings.fit_noise).then_some(noise_std);
    let mut given: Vec<f64> = kernel.log_hyperparameters().iter().copied().collect();
    if settings.fit_noise {
        given.push(noise_std.ln());
    }
    if given.len() != bounds.lower.len() {
        return Err(Error::Dimension {
            what: format!("log-hyperparameters of the `{}` kernel", kernel.name()),
            expected: bounds.lower.len() - usize::from(settings.fit_noise),
            got: given.len() - usize::from(settings.fit_noise),
        });
    }
    let starts = fit_starts(inputs, targets, settings, &bounds, given);
    let optimiser = ProjectedLbfgsSettings {
        max_iterations: settings.max_iterations as usize,
        log_variables: true,
        ..ProjectedLbfgsSettings::default()
    };
    // Starts run one after the other: each factorisation already uses every core through
    // OpenBLAS, and running starts in parallel oversubscribes them (measured 1.7× slower).
    let runs: Vec<FitStart> = starts
        .into_iter()
        .map(|(origin, theta)| {
            let theta0 = bounds.project(&theta);
            let f = |t: &[f64]| negative_lml(kernel, fixed_noise, inputs, targets, t);
            let found = minimize_in_box(f, &theta0, &bounds.lower, &bounds.upper, &optimiser);
            FitStart::from_search(origin, theta0, found)
        })
        .collect();
    let best = runs
        .iter()
        .filter_map(|r| r.log_marginal_likelihood.map(|l| (l, r)))
        .max_by(|a, b| a.0.total_cmp(&b.0))
        .map(|(_, r)| r.log_hyperparameters.clone());
    let Some(theta) = best else {
        return Err(Error::setting(
            "fit",
            format!(
                "no start could be evaluated: the {n}×{n} Gram matrix was never positive definite at any of the {} starts",
                runs.len(),
                n = targets.len()
            ),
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
        successful_starts: runs.iter().filter(|r| r.termination.is_some()).count(),
        evaluations: runs.iter().map(|r| r.evaluations).sum(),
        bounds,
        starts: runs,
    };
    Ok((gp, report))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::kernel::SquaredExponential;

    /// Issue 15: a start on a face of the box used to stay there (the logistic map's gradient
    /// vanishes on the faces). From the upper corner of `σ_f` and `σ`, the fit now reaches the
    /// optimum that the data-driven start finds.
    #[test]
    fn issue_15_a_start_on_a_face_leaves_it() {
        let x = DMatrix::from_fn(1, 40, |_, k| k as f64 / 4.0);
        let y = DVector::from_fn(40, |k, _| {
            (k as f64 / 4.0).sin() + 0.05 * ((k * 37 % 11) as f64 / 11.0 - 0.5)
        });
        let bounds = FitBox::for_data(&x, &y, true).unwrap();
        let kernel = SquaredExponential::new(bounds.upper[0].exp(), vec![1.0]).unwrap();
        let noise = bounds.upper[2].exp();
        let settings = FitSettings {
            restarts: 2,
            ..FitSettings::default()
        };
        let (_, report) = fit_hyperparameters(&kernel, noise, &x, &y, &settings).unwrap();
        let [data, face] = [&report.starts[0], &report.starts[1]];
        assert_eq!(face.origin, StartOrigin::Given);
        assert_eq!(face.initial_log_hyperparameters[0], bounds.upper[0]);
        assert_eq!(face.initial_log_hyperparameters[2], bounds.upper[2]);
        let (a, b) = (
            data.log_marginal_likelihood.unwrap(),
            face.log_marginal_likelihood.unwrap(),
        );
        assert!(
            (a - b).abs() < 1e-4 * a.abs(),
            "data start {a}, face start {b}"
        );
        // Far inside the box: σ_f ≈ 1 (the sine's amplitude), σ well below it.
        assert!(face.log_hyperparameters[0].abs() < 0.7, "{face:?}");
        assert!(face.log_hyperparameters[2] < -2.0, "{face:?}");
        assert_eq!(report.starts.len(), 2);
    }
}
