//! One GP output: the exact posterior of a zero-mean GP `g ~ GP(0, k)` from noisy samples
//! `y_k = g(x_k) + κ_k`, `κ_k ~ N(0, σ²)` (theory.md §2.1, §2.3).
//!
//! With `K̃ = K(X, X) + (σ² + ε) I = LLᵀ`, `α = L⁻ᵀL⁻¹y`, `k_* = K(X, x_*)`, `v = L⁻¹k_*`:
//! `ν(x_*) = k_*ᵀα`, `σ²_N(x_*) = k(x_*, x_*) − vᵀv` (clamped at 0),
//! `∇ν(x_*) = Jᵀα` with `J_{k,:} = ∇_x k(x_*, x_k)ᵀ`, and the gradient covariance
//! `Σ_∇(x_*) = ∇_x∇_{x'}ᵀk(x_*, x_*) − VᵀV`, `V = L⁻¹J`.
//! The jitter `ε` is 0 unless the factorisation fails; it then starts at `10⁻⁸σ_f²` and
//! grows ×10 up to `10⁻⁴σ_f²` (theory.md §9), and the status records it.

use nalgebra::{DMatrix, DVector};
use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};
use crate::kernel::Kernel;
use crate::numerics::lapack;

/// How the Gram matrix was factorised (a status, not an error).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct CholeskyStatus {
    /// Jitter added to the diagonal beyond `σ²` (0 when none was needed).
    pub jitter: f64,
    /// Factorisations attempted.
    pub attempts: u32,
}

/// The posterior at one point.
#[derive(Debug, Clone, PartialEq)]
pub struct Prediction {
    /// `ν(x)`.
    pub mean: f64,
    /// `σ²_N(x) ≥ 0`.
    pub variance: f64,
    /// `∇ν(x)`.
    pub gradient: DVector<f64>,
    /// `Σ_∇(x)`: posterior covariance of `∇g(x)`.
    pub gradient_covariance: DMatrix<f64>,
}

/// One output of a GP, conditioned on data.
#[derive(Debug, Clone)]
pub struct GpOutput {
    kernel: Box<dyn Kernel>,
    noise_std: f64,
    /// `d × N`, one column per data point.
    inputs: DMatrix<f64>,
    targets: DVector<f64>,
    /// Lower Cholesky factor of `K̃`.
    chol: DMatrix<f64>,
    alpha: DVector<f64>,
    status: CholeskyStatus,
}

/// The Gram matrix `K(X, X) + s I` (`X` is `d × N`).
pub(crate) fn gram(kernel: &dyn Kernel, inputs: &DMatrix<f64>, diagonal: f64) -> DMatrix<f64> {
    let n = inputs.ncols();
    let mut k = DMatrix::zeros(n, n);
    for j in 0..n {
        let xj = inputs.column(j);
        for i in j..n {
            let v = kernel.value(inputs.column(i).as_slice(), xj.as_slice());
            k[(i, j)] = v;
            k[(j, i)] = v;
        }
        k[(j, j)] += diagonal;
    }
    k
}

/// Factorises `K̃ = gram + (σ² + ε) I`, escalating the jitter `ε` on failure.
pub(crate) fn jittered_cholesky(
    kernel: &dyn Kernel,
    inputs: &DMatrix<f64>,
    noise_var: f64,
) -> Result<(DMatrix<f64>, CholeskyStatus)> {
    factor_with_jitter(gram(kernel, inputs, noise_var), kernel.prior_variance())
}

/// Factorises `base + ε I` (with `base` already holding the noise on its diagonal), with
/// `ε = 0, 10⁻⁸σ_f², 10⁻⁷σ_f², …, 10⁻⁴σ_f²` until it succeeds.
pub(crate) fn factor_with_jitter(
    base: DMatrix<f64>,
    prior_variance: f64,
) -> Result<(DMatrix<f64>, CholeskyStatus)> {
    // One N × N buffer (0.8 GB at N = 10⁴): `dpotrf` reads and writes only the lower
    // triangle, so after a failed attempt the strict upper triangle still holds the matrix
    // and the lower one is restored from it.
    let s2 = prior_variance;
    let n = base.nrows();
    let diagonal: Vec<f64> = (0..n).map(|i| base[(i, i)]).collect();
    let mut a = base;
    let mut jitter = 0.0;
    let mut attempts = 0;
    loop {
        attempts += 1;
        for (i, d) in diagonal.iter().enumerate() {
            a[(i, i)] = d + jitter;
        }
        if lapack::cholesky_in_place(&mut a).is_ok() {
            return Ok((a, CholeskyStatus { jitter, attempts }));
        }
        for j in 0..n {
            for i in j + 1..n {
                a[(i, j)] = a[(j, i)];
            }
        }
        jitter = if jitter == 0.0 {
            1e-8 * s2
        } else {
            jitter * 10.0
        };
        if jitter > 1e-4 * s2 * (1.0 + 1e-9) {
            return Err(Error::NotPositiveDefinite {
                what: format!("the {n}×{n} GP Gram matrix"),
                jitter: jitter / 10.0,
            });
        }
    }
}

/// `α = L⁻ᵀL⁻¹y`.
pub(crate) fn solve_alpha(chol: &DMatrix<f64>, y: &DVector<f64>) -> DVector<f64> {
    let mut a = y.clone();
    lapack::solve_lower_vector_in_place(chol, a.as_mut_slice());
    lapack::solve_lower_transpose_vector_in_place(chol, a.as_mut_slice());
    a
}

/// One target per input point, and every number finite.
pub(crate) fn check_shapes_and_finite(inputs: &DMatrix<f64>, targets: &DVector<f64>) -> Result<()> {
    if inputs.ncols() != targets.len() {
        return Err(Error::Dimension {
            what: "GP targets (one per input point)".into(),
            expected: inputs.ncols(),
            got: targets.len(),
        });
    }
    if inputs.iter().chain(targets.iter()).any(|v| !v.is_finite()) {
        return Err(Error::setting(
            "data",
            "GP inputs and targets must be finite",
        ));
    }
    Ok(())
}

fn check_data(
    kernel: &dyn Kernel,
    noise_std: f64,
    inputs: &DMatrix<f64>,
    targets: &DVector<f64>,
) -> Result<()> {
    if !crate::kernel::in_hyperparameter_range(noise_std) {
        let [lo, hi] = crate::kernel::HYPERPARAMETER_RANGE;
        return Err(Error::setting(
            "noise_std",
            format!(
                "expected a positive noise standard deviation in [{lo:e}, {hi:e}], got {}",
                crate::limits::num(noise_std)
            ),
        ));
    }
    if inputs.nrows() != kernel.input_dim() {
        return Err(Error::Dimension {
            what: format!("GP inputs for the `{}` kernel", kernel.name()),
            expected: kernel.input_dim(),
            got: inputs.nrows(),
        });
    }
    check_shapes_and_finite(inputs, targets)?;
    if !targets.norm_squared().is_finite() {
        let largest = targets.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        return Err(Error::setting(
            "targets",
            format!(
                "their sum of squares overflows (largest |y| = {largest:e}): the GP's likelihood cannot be computed; rescale the targets"
            ),
        ));
    }
    Ok(())
}

impl GpOutput {
    /// Conditions the GP on `inputs` (`d × N`) and `targets` (`N`) with fixed hyperparameters.
    pub fn fit(
        kernel: Box<dyn Kernel>,
        noise_std: f64,
        inputs: DMatrix<f64>,
        targets: DVector<f64>,
    ) -> Result<Self> {
        check_data(kernel.as_ref(), noise_std, &inputs, &targets)?;
        let (chol, status) = jittered_cholesky(kernel.as_ref(), &inputs, noise_std * noise_std)?;
        let alpha = solve_alpha(&chol, &targets);
        Ok(Self {
            kernel,
            noise_std,
            inputs,
            targets,
            chol,
            alpha,
            status,
        })
    }

    /// The prior (no data): `ν = 0`, `σ_N = σ_f`.
    pub fn prior(kernel: Box<dyn Kernel>, noise_std: f64) -> Result<Self> {
        let d = kernel.input_dim();
        Self::fit(kernel, noise_std, DMatrix::zeros(d, 0), DVector::zeros(0))
    }

    /// Number of data points `N`.
    pub fn len(&self) -> usize {
        self.targets.len()
    }

    /// Whether the GP has no data.
    pub fn is_empty(&self) -> bool {
        self.targets.is_empty()
    }

    /// Input dimension `d`.
    pub fn input_dim(&self) -> usize {
        self.inputs.nrows()
    }

    /// The kernel.
    pub fn kernel(&self) -> &dyn Kernel {
        self.kernel.as_ref()
    }

    /// The noise standard deviation `σ`.
    pub fn noise_std(&self) -> f64 {
        self.noise_std
    }

    /// The data inputs (`d × N`).
    pub fn inputs(&self) -> &DMatrix<f64> {
        &self.inputs
    }

    /// The data targets.
    pub fn targets(&self) -> &DVector<f64> {
        &self.targets
    }

    /// `α = K̃⁻¹y`.
    pub fn alpha(&self) -> &DVector<f64> {
        &self.alpha
    }

    /// The Cholesky factor `L` of `K̃`.
    pub fn cholesky(&self) -> &DMatrix<f64> {
        &self.chol
    }

    /// How the Gram matrix was factorised.
    pub fn status(&self) -> CholeskyStatus {
        self.status
    }

    /// `‖K̃⁻¹‖ ≤ 1/(σ² + ε)`: the safe bound of theory.md §3.1 (`K` is positive semidefinite).
    pub fn inverse_gram_norm_bound(&self) -> f64 {
        1.0 / (self.noise_std * self.noise_std + self.status.jitter)
    }

    /// `log p(y | X, θ) = −½ yᵀα − Σ log L_ii − (N/2) log 2π` (theory.md §2.5).
    pub fn log_marginal_likelihood(&self) -> f64 {
        let n = self.len() as f64;
        -0.5 * self.targets.dot(&self.alpha)
            - (0..self.len()).map(|i| self.chol[(i, i)].ln()).sum::<f64>()
            - 0.5 * n * (2.0 * std::f64::consts::PI).ln()
    }

    /// `ν(x)`.
    pub fn mean(&self, x: &[f64]) -> f64 {
        let mut g = [0.0; 16];
        if x.len() <= 16 {
            self.mean_and_gradient(x, &mut g[..x.len()])
        } else {
            self.mean_and_gradient(x, &mut vec![0.0; x.len()])
        }
    }

    /// `ν(x)` and `∇ν(x)` (into `grad`). Hot path: does not allocate.
    pub fn mean_and_gradient(&self, x: &[f64], grad: &mut [f64]) -> f64 {
        self.kernel
            .weighted_sum_with_gradient(x, &self.inputs, self.alpha.as_slice(), grad)
    }

    /// `σ²_N(x)`, clamped at 0.
    pub fn variance(&self, x: &[f64]) -> f64 {
        let mut v: Vec<f64> = (0..self.len())
            .map(|k| self.kernel.value(x, self.inputs.column(k).as_slice()))
            .collect();
        lapack::solve_lower_vector_in_place(&self.chol, &mut v);
        (self.kernel.value(x, x) - v.iter().map(|a| a * a).sum::<f64>()).max(0.0)
    }

    /// The full posterior at `x`: mean, variance, mean gradient and gradient covariance.
    pub fn predict(&self, x: &[f64]) -> Prediction {
        let (n, d) = (self.len(), self.input_dim());
        // Columns 0..d of `rhs` hold J (N × d); column d holds k_*.
        let mut rhs = DMatrix::zeros(n, d + 1);
        let mut g = vec![0.0; d];
        for k in 0..n {
            let v = self
                .kernel
                .value_and_gradient(x, self.inputs.column(k).as_slice(), &mut g);
            rhs[(k, d)] = v;
            for j in 0..d {
                rhs[(k, j)] = g[j];
            }
        }
        let mean = rhs.column(d).dot(&self.alpha);
        let gradient = rhs.columns(0, d).transpose() * &self.alpha;
        lapack::solve_lower_in_place(&self.chol, &mut rhs);
        let v = rhs.column(d);
        let variance = (self.kernel.value(x, x) - v.dot(&v)).max(0.0);
        let vj = rhs.columns(0, d);
        let mut prior = DMatrix::zeros(d, d);
        self.kernel.cross_hessian(x, x, &mut prior);
        let gradient_covariance = prior - vj.transpose() * vj;
        Prediction {
            mean,
            variance,
            gradient,
            gradient_covariance,
        }
    }

    /// Means and variances at the columns of `points` (`d × M`), with one blocked solve.
    pub fn predict_batch(&self, points: &DMatrix<f64>) -> (DVector<f64>, DVector<f64>) {
        let (n, m) = (self.len(), points.ncols());
        let mut ks = DMatrix::zeros(n, m);
        for c in 0..m {
            for k in 0..n {
                ks[(k, c)] = self.kernel.value(
                    points.column(c).as_slice(),
                    self.inputs.column(k).as_slice(),
                );
            }
        }
        let means = ks.transpose() * &self.alpha;
        lapack::solve_lower_in_place(&self.chol, &mut ks);
        let vars = DVector::from_fn(m, |c, _| {
            let p = points.column(c);
            (self.kernel.value(p.as_slice(), p.as_slice()) - ks.column(c).norm_squared()).max(0.0)
        });
        (means, vars)
    }

    /// Replaces the data and factor (used by the online update).
    pub(crate) fn replace(
        &mut self,
        inputs: DMatrix<f64>,
        targets: DVector<f64>,
        chol: DMatrix<f64>,
        status: CholeskyStatus,
    ) {
        self.alpha = solve_alpha(&chol, &targets);
        self.inputs = inputs;
        self.targets = targets;
        self.chol = chol;
        self.status = status;
    }
}
