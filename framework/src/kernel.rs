//! Covariance kernels (theory.md §2.2, §2.4) and the squared-exponential ARD kernel.
//!
//! `k(x, x') = σ_f² exp(−½ dᵀΛ⁻¹d)`, `d = x − x'`, `Λ = diag(ℓ₁², …, ℓ_d²)`. With
//! `w = Λ⁻¹d`: `∇_x k = −w k`, `∇²_x k = (wwᵀ − Λ⁻¹) k`, `∇_x∇_{x'}ᵀ k = (Λ⁻¹ − wwᵀ) k`.
//! Hyperparameters live in log space, `θ = (log σ_f, log ℓ₁, …, log ℓ_d)`:
//! `∂k/∂log σ_f = 2k`, `∂k/∂log ℓ_i = (d_i²/ℓ_i²) k`.
//! Lipschitz constants (theory.md §2.4): `L_K = σ_f² e^{−1/2}/ℓ_min`, `∇L_K = σ_f²/ℓ_min²`.
//!
//! # Implementing a kernel
//!
//! Ten methods are required (value, derivatives, hyperparameters in log space, Lipschitz
//! constants); the derivative-process constants of the Jacobian bound are optional. A kernel
//! `c·k` that scales another by a fixed `c > 0`:
//!
//! ```
//! use cl1::{Bounds, Kernel, KernelLipschitz, Result, SquaredExponential};
//! use nalgebra::{DMatrix, DVector};
//!
//! #[derive(Debug, Clone)]
//! struct Scaled {
//!     c: f64,
//!     inner: SquaredExponential,
//! }
//!
//! impl Kernel for Scaled {
//!     fn name(&self) -> &str {
//!         "scaled_squared_exponential"
//!     }
//!     fn input_dim(&self) -> usize {
//!         self.inner.input_dim()
//!     }
//!     fn value(&self, x: &[f64], y: &[f64]) -> f64 {
//!         self.c * self.inner.value(x, y)
//!     }
//!     fn gradient(&self, x: &[f64], y: &[f64], out: &mut [f64]) {
//!         self.inner.gradient(x, y, out);
//!         out.iter_mut().for_each(|g| *g *= self.c);
//!     }
//!     fn hessian(&self, x: &[f64], y: &[f64], out: &mut DMatrix<f64>) {
//!         self.inner.hessian(x, y, out);
//!         *out *= self.c;
//!     }
//!     fn cross_hessian(&self, x: &[f64], y: &[f64], out: &mut DMatrix<f64>) {
//!         self.inner.cross_hessian(x, y, out);
//!         *out *= self.c;
//!     }
//!     fn prior_variance(&self) -> f64 {
//!         self.c * self.inner.prior_variance()
//!     }
//!     fn log_hyperparameters(&self) -> DVector<f64> {
//!         self.inner.log_hyperparameters()
//!     }
//!     fn set_log_hyperparameters(&mut self, theta: &DVector<f64>) -> Result<()> {
//!         self.inner.set_log_hyperparameters(theta)
//!     }
//!     fn hyperparameter_gradient(&self, x: &[f64], y: &[f64], out: &mut [f64]) {
//!         self.inner.hyperparameter_gradient(x, y, out);
//!         out.iter_mut().for_each(|g| *g *= self.c);
//!     }
//!     fn lipschitz(&self, domain: &Bounds) -> KernelLipschitz {
//!         let l = self.inner.lipschitz(domain);
//!         KernelLipschitz { value: self.c * l.value, gradient: self.c * l.gradient }
//!     }
//!     fn box_clone(&self) -> Box<dyn Kernel> {
//!         Box::new(self.clone())
//!     }
//! }
//!
//! let k = Scaled { c: 3.0, inner: SquaredExponential::new(1.0, vec![0.5, 2.0])? };
//! let (x, y) = ([0.3, -0.2], [0.1, 0.4]);
//! // The gradient agrees with central differences of the value.
//! let mut g = [0.0; 2];
//! k.gradient(&x, &y, &mut g);
//! for i in 0..2 {
//!     let (mut up, mut down) = (x, x);
//!     up[i] += 1e-6;
//!     down[i] -= 1e-6;
//!     let fd = (k.value(&up, &y) - k.value(&down, &y)) / 2e-6;
//!     assert!((g[i] - fd).abs() < 1e-6);
//! }
//! assert_eq!(k.prior_variance(), 3.0);
//! # Ok::<(), cl1::Error>(())
//! ```

use std::fmt::Debug;

use nalgebra::{DMatrix, DVector};
use serde::{Deserialize, Serialize};

use crate::ard::StationaryArd;
use crate::error::{Error, Result};
use crate::numerics::Bounds;

/// Lipschitz constants of a kernel over a domain (theory.md §2.4).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct KernelLipschitz {
    /// `L_K ≥ sup ‖∇_x k(x, x')‖`.
    pub value: f64,
    /// `∇L_K ≥ sup ‖∇²_x k(x, x')‖`.
    pub gradient: f64,
}

/// Constants of the derivative processes of a kernel (theory.md §2.4, §3.3–3.4), needed for the
/// Jacobian error bound. Index `j` is an input coordinate; matrices are indexed `(l, j)`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DerivativeConstants {
    /// `sup |∂k/∂x_j|` (used by the modulus `ω_ij`).
    pub gradient_abs_max: Vec<f64>,
    /// `sup √k^{∂j}(x, x)`: the prior std of `∂_j g`.
    pub derivative_std_max: Vec<f64>,
    /// `L_{k^{∂j}}`: Lipschitz constant of the derivative kernel `k^{∂j}`.
    pub derivative_lipschitz: Vec<f64>,
    /// `(l, j)`: `sup √(∂⁴k/∂x_l∂x'_l∂x_j∂x'_j)`, the prior std of `∂_l∂_j g`.
    pub second_derivative_std_max: DMatrix<f64>,
    /// `(l, j)`: Lipschitz constant of that 4th-order kernel.
    pub second_derivative_lipschitz: DMatrix<f64>,
}

/// A positive-definite covariance function on `ℝᵈ` with the derivatives the GP needs
/// (posterior of the Jacobian, marginal-likelihood gradient, Theorem 3's constants).
pub trait Kernel: Send + Sync + Debug {
    /// The registered name (the world file's `type`).
    fn name(&self) -> &str;
    /// Input dimension `d`.
    fn input_dim(&self) -> usize;
    /// `k(x, y)`.
    fn value(&self, x: &[f64], y: &[f64]) -> f64;
    /// `∇_x k(x, y)`, written into `out` (length `d`).
    fn gradient(&self, x: &[f64], y: &[f64], out: &mut [f64]);
    /// `∇_y k(x, y)`, written into `out`; by symmetry `k(x, y) = k(y, x)` this is the
    /// first-argument gradient at `(y, x)`.
    fn gradient_second(&self, x: &[f64], y: &[f64], out: &mut [f64]) {
        self.gradient(y, x, out);
    }
    /// `∇²_x k(x, y)` (`d × d`).
    fn hessian(&self, x: &[f64], y: &[f64], out: &mut DMatrix<f64>);
    /// The cross-derivative kernel `∇_x ∇_yᵀ k(x, y)` (`d × d`): the covariance of the
    /// gradient process, used for the derivative posterior (theory.md §2.3).
    fn cross_hessian(&self, x: &[f64], y: &[f64], out: &mut DMatrix<f64>);
    /// The prior variance `sup_x k(x, x)`.
    fn prior_variance(&self) -> f64;
    /// Hyperparameters in log space.
    fn log_hyperparameters(&self) -> DVector<f64>;
    /// Replaces the hyperparameters (log space); fails on a wrong length or a non-finite value.
    fn set_log_hyperparameters(&mut self, theta: &DVector<f64>) -> Result<()>;
    /// `∂k(x, y)/∂θ_j` for every log-hyperparameter, written into `out`.
    fn hyperparameter_gradient(&self, x: &[f64], y: &[f64], out: &mut [f64]);
    /// Lipschitz constants of `k` and `∇k` over `domain` (a valid global bound is fine).
    fn lipschitz(&self, domain: &Bounds) -> KernelLipschitz;
    /// The derivative-process constants over `domain`, for kernels with continuous
    /// derivatives up to 4th order (`None` otherwise: the Jacobian bound then needs
    /// user-given Lipschitz constants).
    fn derivative_constants(&self, _domain: &Bounds) -> Option<DerivativeConstants> {
        None
    }
    /// `sup_{x ∈ domain, ‖u‖ = 1} (∂^p_u ∂'^p_u k(x, x))^{1/2}` for `p = order ∈ {1, 2, 3}`:
    /// the largest prior std of a `p`-th directional derivative `∂^p_u g(x)` of
    /// `g ~ GP(0, k)`, for kernels `2p` times continuously differentiable; `None` when not
    /// provided (the rigorous suprema then use the per-coordinate
    /// [`Kernel::derivative_constants`] for `p ≤ 2`, and no third-order bound).
    fn directional_derivative_std(&self, _order: usize, _domain: &Bounds) -> Option<f64> {
        None
    }
    /// `½ tr(W ∂K/∂θ_j)` for every log-hyperparameter `θ_j`, given the inputs (`d × N`), the
    /// noise-free Gram matrix `K` and a symmetric `W` (the marginal-likelihood gradient,
    /// theory.md §2.5), when the kernel has a faster form than the pairwise loop; `None` uses
    /// [`Kernel::hyperparameter_gradient`] pair by pair.
    fn gram_hyperparameter_traces(
        &self,
        _inputs: &DMatrix<f64>,
        _gram: &DMatrix<f64>,
        _w: &DMatrix<f64>,
    ) -> Option<DVector<f64>> {
        None
    }
    /// `k(x, y)` and `∇_x k(x, y)` (into `grad`) in one pass.
    fn value_and_gradient(&self, x: &[f64], y: &[f64], grad: &mut [f64]) -> f64 {
        self.gradient(x, y, grad);
        self.value(x, y)
    }
    /// `Σ_k w_k k(x, p_k)` over the columns `p_k` of `points` (`d × N`), with its gradient
    /// `Σ_k w_k ∇_x k(x, p_k)` written into `grad`: the posterior mean and its gradient
    /// (theory.md §2.1, §2.3). Hot path: implementations must not allocate (this default uses a
    /// stack buffer for `d ≤ 16` and allocates only beyond).
    fn weighted_sum_with_gradient(
        &self,
        x: &[f64],
        points: &DMatrix<f64>,
        weights: &[f64],
        grad: &mut [f64],
    ) -> f64 {
        let d = x.len();
        let mut stack = [0.0; 16];
        let mut heap = Vec::new();
        let g: &mut [f64] = if d <= 16 {
            &mut stack[..d]
        } else {
            heap.resize(d, 0.0);
            &mut heap
        };
        grad.iter_mut().for_each(|v| *v = 0.0);
        let mut sum = 0.0;
        for (k, w) in weights.iter().enumerate() {
            let v = self.value_and_gradient(x, points.column(k).as_slice(), g);
            sum += w * v;
            for i in 0..d {
                grad[i] += w * g[i];
            }
        }
        sum
    }
    /// A boxed copy (kernels are cloned into each output's GP).
    fn box_clone(&self) -> Box<dyn Kernel>;
}

impl Clone for Box<dyn Kernel> {
    fn clone(&self) -> Self {
        self.box_clone()
    }
}

/// The range every hyperparameter of a stationary ARD kernel (and the GP's noise `σ`) must
/// lie in. Outside it the kernel degenerates in floating point: a signal std of `10¹⁵⁵`
/// overflows `σ_f²`, a lengthscale of `10⁻¹⁶⁰` underflows `ℓ²` (so `1/ℓ²` is infinite), and the
/// derivative constants of Theorem 3 (up to `σ_f²/ℓ⁵`) stay finite only well inside:
/// within `[10⁻³⁰, 10³⁰]` they are at most `10²¹⁰`.
pub const HYPERPARAMETER_RANGE: [f64; 2] = [1e-30, 1e30];

/// Whether `v` is a usable hyperparameter: finite and inside [`HYPERPARAMETER_RANGE`].
pub fn in_hyperparameter_range(v: f64) -> bool {
    v.is_finite() && (HYPERPARAMETER_RANGE[0]..=HYPERPARAMETER_RANGE[1]).contains(&v)
}

/// Checks the hyperparameters of a stationary ARD kernel: `σ_f` and every `ℓ_i` positive,
/// finite and inside [`HYPERPARAMETER_RANGE`], at least one lengthscale.
pub fn check_hyperparameters(signal_std: f64, lengthscales: &[f64]) -> Result<()> {
    let [lo, hi] = HYPERPARAMETER_RANGE;
    if !in_hyperparameter_range(signal_std) {
        return Err(Error::setting(
            "signal_std",
            format!(
                "expected a positive number in [{lo:e}, {hi:e}] (outside it the kernel degenerates), got {signal_std:?}"
            ),
        ));
    }
    if lengthscales.is_empty() || !lengthscales.iter().all(|l| in_hyperparameter_range(*l)) {
        return Err(Error::setting(
            "lengthscales",
            format!(
                "expected one positive lengthscale in [{lo:e}, {hi:e}] per input (outside it the kernel degenerates), got {lengthscales:?}"
            ),
        ));
    }
    Ok(())
}

/// `θ = (log σ_f, log ℓ₁, .., log ℓ_d)` of a stationary ARD kernel.
pub fn log_hyperparameters(signal_std: f64, lengthscales: &[f64]) -> DVector<f64> {
    DVector::from_iterator(
        1 + lengthscales.len(),
        std::iter::once(signal_std.ln()).chain(lengthscales.iter().map(|l| l.ln())),
    )
}

/// `(σ_f, ℓ)` from `θ = (log σ_f, log ℓ₁, .., log ℓ_d)`, checking its length `1 + d`
/// (`kernel` names the kernel in the error).
pub fn hyperparameters_from_log(
    theta: &DVector<f64>,
    input_dim: usize,
    kernel: &str,
) -> Result<(f64, Vec<f64>)> {
    if theta.len() != 1 + input_dim {
        return Err(Error::Dimension {
            what: format!("{kernel} log-hyperparameters"),
            expected: 1 + input_dim,
            got: theta.len(),
        });
    }
    Ok((
        theta[0].exp(),
        theta.iter().skip(1).map(|t| t.exp()).collect(),
    ))
}

/// A world file's lengthscales for `input_dim` GP inputs: none (all 1), one shared value, or
/// one per input.
pub fn lengthscales_for(given: Option<&[f64]>, input_dim: usize) -> Result<Vec<f64>> {
    match given {
        None => Ok(vec![1.0; input_dim]),
        Some([l]) => Ok(vec![*l; input_dim]),
        Some(l) if l.len() == input_dim => Ok(l.to_vec()),
        Some(l) => Err(Error::setting(
            "lengthscales",
            format!(
                "expected 1 or {input_dim} lengthscales (one per GP input), got {}",
                l.len()
            ),
        )),
    }
}

/// The squared-exponential kernel with automatic relevance determination (one lengthscale
/// per input coordinate).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SquaredExponential {
    #[serde(flatten)]
    ard: StationaryArd,
}

impl SquaredExponential {
    /// `σ_f` and `ℓ₁..ℓ_d`; all must be positive and finite.
    pub fn new(signal_std: f64, lengthscales: Vec<f64>) -> Result<Self> {
        Ok(Self {
            ard: StationaryArd::new(signal_std, lengthscales)?,
        })
    }

    /// `σ_f`.
    pub fn signal_std(&self) -> f64 {
        self.ard.signal_std()
    }

    /// `ℓ₁..ℓ_d`.
    pub fn lengthscales(&self) -> &[f64] {
        self.ard.lengthscales()
    }

    fn min_lengthscale(&self) -> f64 {
        self.ard.min_lengthscale()
    }
}

impl Kernel for SquaredExponential {
    fn name(&self) -> &str {
        "squared_exponential"
    }

    fn input_dim(&self) -> usize {
        self.ard.input_dim()
    }

    fn value(&self, x: &[f64], y: &[f64]) -> f64 {
        self.ard.prior_variance() * (-0.5 * self.ard.scaled_sq_distance(x, y)).exp()
    }

    fn gradient(&self, x: &[f64], y: &[f64], out: &mut [f64]) {
        let k = self.value(x, y);
        for i in 0..self.input_dim() {
            let l2 = self.ard.lengthscales()[i] * self.ard.lengthscales()[i];
            out[i] = -(x[i] - y[i]) / l2 * k;
        }
    }

    fn hessian(&self, x: &[f64], y: &[f64], out: &mut DMatrix<f64>) {
        let d = self.input_dim();
        let k = self.value(x, y);
        out.resize_mut(d, d, 0.0);
        for i in 0..d {
            let wi = (x[i] - y[i]) / self.ard.lengthscales()[i].powi(2);
            for j in 0..d {
                let wj = (x[j] - y[j]) / self.ard.lengthscales()[j].powi(2);
                let diag = if i == j {
                    1.0 / self.ard.lengthscales()[i].powi(2)
                } else {
                    0.0
                };
                out[(i, j)] = (wi * wj - diag) * k;
            }
        }
    }

    fn cross_hessian(&self, x: &[f64], y: &[f64], out: &mut DMatrix<f64>) {
        self.hessian(x, y, out);
        out.neg_mut();
    }

    fn prior_variance(&self) -> f64 {
        self.ard.prior_variance()
    }

    fn log_hyperparameters(&self) -> DVector<f64> {
        self.ard.log_hyperparameters()
    }

    fn set_log_hyperparameters(&mut self, theta: &DVector<f64>) -> Result<()> {
        self.ard = StationaryArd::from_log(theta, self.input_dim(), "squared-exponential")?;
        Ok(())
    }

    fn hyperparameter_gradient(&self, x: &[f64], y: &[f64], out: &mut [f64]) {
        let k = self.value(x, y);
        out[0] = 2.0 * k;
        for i in 0..self.input_dim() {
            let z = (x[i] - y[i]) / self.ard.lengthscales()[i];
            out[1 + i] = z * z * k;
        }
    }

    fn lipschitz(&self, _domain: &Bounds) -> KernelLipschitz {
        let s2 = self.prior_variance();
        let l = self.min_lengthscale();
        KernelLipschitz {
            value: s2 * (-0.5f64).exp() / l,
            gradient: s2 / (l * l),
        }
    }

    fn derivative_constants(&self, _domain: &Bounds) -> Option<DerivativeConstants> {
        // theory.md §2.4: Hermite maxima max|He_p(z)| e^{−z²/2} for p = 1..5.
        const HE1: f64 = 0.606_530_659_712_633_4;
        const HE3: f64 = 1.380_12;
        const HE5: f64 = 5.783_06;
        let sf = self.ard.signal_std();
        let s2 = sf * sf;
        let l = self.ard.lengthscales();
        let lmin = self.min_lengthscale();
        let d = l.len();
        Some(DerivativeConstants {
            gradient_abs_max: l.iter().map(|lj| s2 * HE1 / lj).collect(),
            derivative_std_max: l.iter().map(|lj| sf / lj).collect(),
            derivative_lipschitz: l.iter().map(|lj| HE3 * s2 / (lj * lj * lmin)).collect(),
            second_derivative_std_max: DMatrix::from_fn(d, d, |a, b| {
                sf * (1.0f64 + if a == b { 2.0 } else { 0.0 }).sqrt() / (l[a] * l[b])
            }),
            second_derivative_lipschitz: DMatrix::from_fn(d, d, |a, b| {
                if a == b {
                    HE5 * s2 / (l[b].powi(4) * lmin)
                } else {
                    HE3 * s2 / (l[a] * l[a] * l[b] * l[b] * lmin)
                }
            }),
        })
    }

    /// Along a unit `u`, `k` is `σ_f² e^{−a s²/2}` in `s = uᵀ(x − x')`, `a = uᵀΛ⁻¹u ≤ ℓ_min⁻²`,
    /// so `Var ∂^p_u g = σ_f² (2p − 1)!! a^p` (`1, 3, 15` for `p = 1, 2, 3`).
    fn directional_derivative_std(&self, order: usize, _domain: &Bounds) -> Option<f64> {
        let double_factorial = match order {
            1 => 1.0,
            2 => 3.0,
            3 => 15.0f64,
            _ => return None,
        };
        Some(
            self.ard.signal_std() * double_factorial.sqrt()
                / self.min_lengthscale().powi(order as i32),
        )
    }

    /// With `M = W ∘ K`, `r = M 1`: `½ tr(W ∂K/∂log σ_f) = Σ_ab M_ab` and
    /// `½ tr(W ∂K/∂log ℓ_i) = (Σ_a x_ai² r_a − x_iᵀ M x_i)/ℓ_i²`, since
    /// `∂K_ab/∂log ℓ_i = K_ab (x_ai − x_bi)²/ℓ_i²`: `O(N²d)` in matrix–vector products.
    fn gram_hyperparameter_traces(
        &self,
        inputs: &DMatrix<f64>,
        gram: &DMatrix<f64>,
        w: &DMatrix<f64>,
    ) -> Option<DVector<f64>> {
        let d = self.input_dim();
        let m = w.component_mul(gram);
        let r = m.column_sum();
        let mut out = DVector::zeros(1 + d);
        out[0] = r.sum();
        for i in 0..d {
            let xi = inputs.row(i).transpose();
            let quad = xi.dot(&(&m * &xi));
            let lin: f64 = xi.iter().zip(r.iter()).map(|(x, ra)| x * x * ra).sum();
            out[1 + i] = (lin - quad) / (self.ard.lengthscales()[i] * self.ard.lengthscales()[i]);
        }
        Some(out)
    }

    fn value_and_gradient(&self, x: &[f64], y: &[f64], grad: &mut [f64]) -> f64 {
        let mut q = 0.0;
        for i in 0..x.len() {
            let w = (x[i] - y[i]) / (self.ard.lengthscales()[i] * self.ard.lengthscales()[i]);
            grad[i] = w;
            q += w * (x[i] - y[i]);
        }
        let k = self.ard.signal_std() * self.ard.signal_std() * (-0.5 * q).exp();
        grad.iter_mut().for_each(|g| *g *= -k);
        k
    }

    fn weighted_sum_with_gradient(
        &self,
        x: &[f64],
        points: &DMatrix<f64>,
        weights: &[f64],
        grad: &mut [f64],
    ) -> f64 {
        // ν = σ_f² Σ_k w_k e^{−q_k/2},  ∇ν = −σ_f² Σ_k w_k e^{−q_k/2} Λ⁻¹(x − p_k).
        let d = x.len();
        let mut inv_l2 = [0.0; 16];
        let big = d > 16;
        let inv_heap: Vec<f64> = if big {
            self.ard
                .lengthscales()
                .iter()
                .map(|l| 1.0 / (l * l))
                .collect()
        } else {
            Vec::new()
        };
        let inv: &[f64] = if big {
            &inv_heap
        } else {
            for (i, l) in self.ard.lengthscales().iter().enumerate() {
                inv_l2[i] = 1.0 / (l * l);
            }
            &inv_l2[..d]
        };
        grad.iter_mut().for_each(|g| *g = 0.0);
        let data = points.as_slice();
        let mut sum = 0.0;
        if d == 1 {
            let (x0, c0) = (x[0], inv[0]);
            let mut g0 = 0.0;
            for (k, w) in weights.iter().enumerate() {
                let r = x0 - data[k];
                let e = w * (-0.5 * r * r * c0).exp();
                sum += e;
                g0 += e * r;
            }
            grad[0] = -g0 * c0;
        } else {
            for (k, w) in weights.iter().enumerate() {
                let p = &data[k * d..(k + 1) * d];
                let mut q = 0.0;
                for i in 0..d {
                    let r = x[i] - p[i];
                    q += r * r * inv[i];
                }
                let e = w * (-0.5 * q).exp();
                sum += e;
                for i in 0..d {
                    grad[i] += e * (x[i] - p[i]);
                }
            }
            for i in 0..d {
                grad[i] *= -inv[i];
            }
        }
        let s2 = self.ard.signal_std() * self.ard.signal_std();
        grad.iter_mut().for_each(|g| *g *= s2);
        sum * s2
    }

    fn box_clone(&self) -> Box<dyn Kernel> {
        Box::new(self.clone())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::numerics::central_jacobian;
    use approx::assert_relative_eq;
    use proptest::prelude::*;

    fn kernel() -> SquaredExponential {
        SquaredExponential::new(1.3, vec![0.7, 1.9, 0.4]).unwrap()
    }

    /// Stamps out one finite-difference test per analytic derivative: `$analytic(k, x, y)`
    /// must match the central-difference Jacobian of `$below(k, x, y)` in the variable `$wrt`.
    macro_rules! fd_test {
        ($name:ident, rows: $rows:expr, wrt: $wrt:ident, below: $below:expr, analytic: $analytic:expr) => {
            proptest! {
                #![proptest_config(ProptestConfig::with_cases(48))]
                #[test]
                fn $name(
                    x in proptest::collection::vec(-1.5f64..1.5, 3),
                    y in proptest::collection::vec(-1.5f64..1.5, 3),
                ) {
                    let k = kernel();
                    let below = $below;
                    let analytic: DMatrix<f64> = $analytic(&k, &x, &y);
                    let mut fd = DMatrix::zeros(0, 0);
                    let (xv, yv) = (DVector::from_column_slice(&x), DVector::from_column_slice(&y));
                    match stringify!($wrt) {
                        "x" => central_jacobian($rows, &xv, &mut fd, |p, out| below(&k, p.as_slice(), &y, out.as_mut_slice())),
                        _ => central_jacobian($rows, &yv, &mut fd, |p, out| below(&k, &x, p.as_slice(), out.as_mut_slice())),
                    }
                    prop_assert!((&fd - &analytic).amax() < 1e-7, "fd {fd} vs analytic {analytic}");
                }
            }
        };
    }

    fn value(k: &SquaredExponential, x: &[f64], y: &[f64], out: &mut [f64]) {
        out[0] = k.value(x, y);
    }
    fn grad(k: &SquaredExponential, x: &[f64], y: &[f64], out: &mut [f64]) {
        k.gradient(x, y, out);
    }
    fn row(v: Vec<f64>) -> DMatrix<f64> {
        DMatrix::from_row_slice(1, v.len(), &v)
    }

    fd_test!(gradient_in_the_first_argument, rows: 1, wrt: x, below: value, analytic: |k: &SquaredExponential, x: &[f64], y: &[f64]| {
        let mut g = vec![0.0; 3];
        k.gradient(x, y, &mut g);
        row(g)
    });
    fd_test!(gradient_in_the_second_argument, rows: 1, wrt: y, below: value, analytic: |k: &SquaredExponential, x: &[f64], y: &[f64]| {
        let mut g = vec![0.0; 3];
        k.gradient_second(x, y, &mut g);
        row(g)
    });
    fd_test!(fused_value_and_gradient, rows: 1, wrt: x, below: value, analytic: |k: &SquaredExponential, x: &[f64], y: &[f64]| {
        let mut g = vec![0.0; 3];
        let v = k.value_and_gradient(x, y, &mut g);
        assert!((v - k.value(x, y)).abs() < 1e-15);
        row(g)
    });
    fd_test!(hessian_in_the_first_argument, rows: 3, wrt: x, below: grad, analytic: |k: &SquaredExponential, x: &[f64], y: &[f64]| {
        let mut h = DMatrix::zeros(3, 3);
        k.hessian(x, y, &mut h);
        h
    });
    fd_test!(cross_derivative_kernel, rows: 3, wrt: y, below: grad, analytic: |k: &SquaredExponential, x: &[f64], y: &[f64]| {
        let mut h = DMatrix::zeros(3, 3);
        k.cross_hessian(x, y, &mut h);
        h
    });
    fd_test!(log_hyperparameter_gradient, rows: 1, wrt: x, below: value, analytic: |k: &SquaredExponential, x: &[f64], y: &[f64]| {
        // ∂k/∂θ against differences in θ (the macro's `x` slot is unused here).
        let theta = k.log_hyperparameters();
        let mut fd = DMatrix::zeros(0, 0);
        central_jacobian(1, &theta, &mut fd, |t, out| {
            let mut kk = k.clone();
            kk.set_log_hyperparameters(t).unwrap();
            out[0] = kk.value(x, y);
        });
        let mut hg = vec![0.0; 4];
        k.hyperparameter_gradient(x, y, &mut hg);
        assert!((0..4).all(|j| (fd[(0, j)] - hg[j]).abs() < 1e-7), "{fd} vs {hg:?}");
        // Return the spatial gradient so the macro's own check also runs.
        let mut g = vec![0.0; 3];
        k.gradient(x, y, &mut g);
        row(g)
    });

    #[test]
    fn lipschitz_constants_bound_sampled_derivatives_and_are_attained() {
        let k = kernel();
        let lip = k.lipschitz(&Bounds::unbounded(3));
        let mut g = vec![0.0; 3];
        let mut h = DMatrix::zeros(3, 3);
        let mut worst = (0.0f64, 0.0f64);
        for i in 0..2000 {
            let t = i as f64 / 2000.0 * 4.0 - 2.0;
            let x = [t, 0.3 * t, -0.5 * t];
            k.gradient(&x, &[0.0; 3], &mut g);
            k.hessian(&x, &[0.0; 3], &mut h);
            worst.0 = worst.0.max(g.iter().map(|v| v * v).sum::<f64>().sqrt());
            let spectral = h.clone().symmetric_eigen().eigenvalues.amax();
            worst.1 = worst.1.max(spectral);
        }
        assert!(worst.0 <= lip.value * (1.0 + 1e-12));
        assert!(worst.1 <= lip.gradient * (1.0 + 1e-12));
        // ∇L_K is attained at d = 0.
        k.hessian(&[0.0; 3], &[0.0; 3], &mut h);
        assert_relative_eq!(
            h.symmetric_eigen().eigenvalues.amax(),
            lip.gradient,
            max_relative = 1e-12
        );
        // L_K is attained at d = ℓ_min e_min (theory.md §2.4).
        k.gradient(&[0.0, 0.0, 0.4], &[0.0; 3], &mut g);
        assert_relative_eq!(g[2].abs(), lip.value, max_relative = 1e-12);
    }

    /// The fused SE paths agree with the generic trait defaults built on `value`/`gradient`.
    #[test]
    fn fused_sums_agree_with_the_generic_definition() {
        #[derive(Debug, Clone)]
        struct Plain(SquaredExponential);
        impl Kernel for Plain {
            fn name(&self) -> &str {
                "plain"
            }
            fn input_dim(&self) -> usize {
                self.0.input_dim()
            }
            fn value(&self, x: &[f64], y: &[f64]) -> f64 {
                self.0.value(x, y)
            }
            fn gradient(&self, x: &[f64], y: &[f64], out: &mut [f64]) {
                self.0.gradient(x, y, out)
            }
            fn hessian(&self, x: &[f64], y: &[f64], out: &mut DMatrix<f64>) {
                self.0.hessian(x, y, out)
            }
            fn cross_hessian(&self, x: &[f64], y: &[f64], out: &mut DMatrix<f64>) {
                self.0.cross_hessian(x, y, out)
            }
            fn prior_variance(&self) -> f64 {
                self.0.prior_variance()
            }
            fn log_hyperparameters(&self) -> DVector<f64> {
                self.0.log_hyperparameters()
            }
            fn set_log_hyperparameters(&mut self, t: &DVector<f64>) -> Result<()> {
                self.0.set_log_hyperparameters(t)
            }
            fn hyperparameter_gradient(&self, x: &[f64], y: &[f64], out: &mut [f64]) {
                self.0.hyperparameter_gradient(x, y, out)
            }
            fn lipschitz(&self, d: &Bounds) -> KernelLipschitz {
                self.0.lipschitz(d)
            }
            fn box_clone(&self) -> Box<dyn Kernel> {
                Box::new(self.clone())
            }
        }
        for d in [1usize, 3] {
            let se = SquaredExponential::new(0.8, (0..d).map(|i| 0.5 + 0.3 * i as f64).collect())
                .unwrap();
            let plain = Plain(se.clone());
            let points =
                DMatrix::from_fn(d, 40, |i, k| ((i * 17 + k * 7) % 23) as f64 / 11.0 - 1.0);
            let weights: Vec<f64> = (0..40).map(|k| ((k * 5) % 9) as f64 - 4.0).collect();
            let x: Vec<f64> = (0..d).map(|i| 0.2 - 0.1 * i as f64).collect();
            let (mut g1, mut g2) = (vec![0.0; d], vec![0.0; d]);
            let a = se.weighted_sum_with_gradient(&x, &points, &weights, &mut g1);
            let b = plain.weighted_sum_with_gradient(&x, &points, &weights, &mut g2);
            assert!((a - b).abs() < 1e-12);
            assert!(g1.iter().zip(&g2).all(|(p, q)| (p - q).abs() < 1e-12));
        }
    }

    /// The derivative constants bound sampled derivative-kernel values and slopes.
    #[test]
    fn derivative_constants_bound_the_derivative_kernels() {
        let k = kernel();
        let c = k.derivative_constants(&Bounds::unbounded(3)).unwrap();
        let mut h = DMatrix::zeros(3, 3);
        for j in 0..3 {
            // k^{∂j}(x, x) = cross_hessian diagonal at x = x'.
            k.cross_hessian(&[0.3, 0.1, -0.2], &[0.3, 0.1, -0.2], &mut h);
            assert_relative_eq!(
                h[(j, j)].sqrt(),
                c.derivative_std_max[j],
                max_relative = 1e-12
            );
            // Slope of k^{∂j}(x, 0) along coordinate j, by differences, stays below L.
            let kd = |t: f64| {
                let mut x = [0.0; 3];
                x[j] = t;
                let mut m = DMatrix::zeros(3, 3);
                k.cross_hessian(&x, &[0.0; 3], &mut m);
                m[(j, j)]
            };
            let worst = (0..400)
                .map(|i| {
                    let t = -3.0 + 6.0 * i as f64 / 400.0;
                    ((kd(t + 1e-5) - kd(t - 1e-5)) / 2e-5).abs()
                })
                .fold(0.0, f64::max);
            assert!(
                worst <= c.derivative_lipschitz[j] * (1.0 + 1e-6),
                "{worst} > {}",
                c.derivative_lipschitz[j]
            );
        }
    }

    /// The directional derivative stds: attained along the shortest lengthscale, above every
    /// per-coordinate one, and `Var g''' = 15σ_f²/ℓ⁶` in 1-D by a 6th-order difference of
    /// `k(s, 0)` (`∂³_s∂'³_s k(s, s) = −∂⁶_s k(s, 0)` at `s = 0`).
    #[test]
    fn directional_derivative_stds_bound_the_coordinate_ones() {
        let k = kernel();
        let b = Bounds::unbounded(3);
        let c = k.derivative_constants(&b).unwrap();
        let d1 = k.directional_derivative_std(1, &b).unwrap();
        let d2 = k.directional_derivative_std(2, &b).unwrap();
        assert!(k.directional_derivative_std(4, &b).is_none());
        let mut h = DMatrix::zeros(3, 3);
        k.cross_hessian(&[0.1, 0.2, 0.3], &[0.1, 0.2, 0.3], &mut h);
        assert_relative_eq!(
            h.symmetric_eigen().eigenvalues.amax().sqrt(),
            d1,
            max_relative = 1e-12
        );
        for j in 0..3 {
            assert!(c.derivative_std_max[j] <= d1 * (1.0 + 1e-12));
            assert!(c.second_derivative_std_max[(j, j)] <= d2 * (1.0 + 1e-12));
        }
        let one = SquaredExponential::new(1.3, vec![0.7]).unwrap();
        let step = 0.02;
        let coeffs = [1.0, -6.0, 15.0, -20.0, 15.0, -6.0, 1.0];
        let sixth: f64 = coeffs
            .iter()
            .enumerate()
            .map(|(i, w)| w * one.value(&[(i as f64 - 3.0) * step], &[0.0]))
            .sum::<f64>()
            / step.powi(6);
        let d3 = one
            .directional_derivative_std(3, &Bounds::unbounded(1))
            .unwrap();
        assert_relative_eq!((-sixth).sqrt(), d3, max_relative = 1e-3);
    }

    #[test]
    fn bad_hyperparameters_are_rejected() {
        assert!(SquaredExponential::new(-1.0, vec![1.0]).is_err());
        assert!(SquaredExponential::new(1.0, vec![]).is_err());
        assert!(SquaredExponential::new(1.0, vec![f64::NAN]).is_err());
        let mut k = kernel();
        assert!(k.set_log_hyperparameters(&DVector::zeros(2)).is_err());
    }
}
