//! The log marginal likelihood and its gradient in log-hyperparameters (theory.md §2.5,
//! Rasmussen & Williams eq. 5.8–5.9).
//!
//! `log p(y|X,θ) = −½ yᵀα − Σ log L_ii − (N/2) log 2π`,
//! `∂ log p/∂θ_j = ½ tr((ααᵀ − K̃⁻¹) ∂K̃/∂θ_j)`, with `∂K̃/∂log σ_f = 2K`,
//! `∂K̃_ab/∂log ℓ_i = K_ab (x_ai − x_bi)²/ℓ_i²` and `∂K̃/∂log σ = 2σ²I`.
//! The parameter vector is the kernel's log-hyperparameters followed by `log σ`.

use nalgebra::{DMatrix, DVector};

use super::output::{factor_with_jitter, gram, solve_alpha};
use crate::error::Result;
use crate::kernel::Kernel;
use crate::numerics::lapack;

/// `log p(y | X, θ)` and its gradient for `kernel` (its current hyperparameters) and noise
/// `σ = noise_std`; the last gradient entry is `∂/∂ log σ`.
pub fn log_marginal_likelihood_with_gradient(
    kernel: &dyn Kernel,
    noise_std: f64,
    inputs: &DMatrix<f64>,
    targets: &DVector<f64>,
) -> Result<(f64, DVector<f64>)> {
    let n = targets.len();
    let noise_var = noise_std * noise_std;
    let k = gram(kernel, inputs, 0.0);
    let mut k_noisy = k.clone();
    for i in 0..n {
        k_noisy[(i, i)] += noise_var;
    }
    let (chol, _) = factor_with_jitter(k_noisy, kernel.prior_variance())?;
    let alpha = solve_alpha(&chol, targets);
    let lml = -0.5 * targets.dot(&alpha)
        - (0..n).map(|i| chol[(i, i)].ln()).sum::<f64>()
        - 0.5 * n as f64 * (2.0 * std::f64::consts::PI).ln();
    // W = ααᵀ − K̃⁻¹ (symmetric).
    let mut w = lapack::cholesky_inverse(&chol);
    w.neg_mut();
    w.ger(1.0, &alpha, &alpha, 1.0);
    let p = kernel.log_hyperparameters().len();
    let mut grad = DVector::zeros(p + 1);
    match kernel.gram_hyperparameter_traces(inputs, &k, &w) {
        Some(traces) => grad.rows_mut(0, p).copy_from(&traces),
        None => {
            let mut dk = vec![0.0; p];
            for b in 0..n {
                let xb = inputs.column(b);
                for a in b..n {
                    kernel.hyperparameter_gradient(
                        inputs.column(a).as_slice(),
                        xb.as_slice(),
                        &mut dk,
                    );
                    let weight = if a == b { 0.5 * w[(a, b)] } else { w[(a, b)] };
                    for j in 0..p {
                        grad[j] += weight * dk[j];
                    }
                }
            }
        }
    }
    grad[p] = noise_var * w.trace();
    Ok((lml, grad))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::kernel::SquaredExponential;
    use crate::numerics::central_jacobian;

    /// The analytic gradient of the log marginal likelihood against central differences.
    #[test]
    fn gradient_matches_central_differences() {
        let inputs = DMatrix::from_fn(2, 15, |i, k| ((i * 13 + k * 7) % 17) as f64 / 8.0 - 1.0);
        let targets = DVector::from_fn(15, |k, _| (k as f64 * 0.7).sin() + 0.1 * k as f64);
        let kernel = SquaredExponential::new(0.9, vec![0.6, 1.3]).unwrap();
        let noise = 0.15;
        let (_, grad) =
            log_marginal_likelihood_with_gradient(&kernel, noise, &inputs, &targets).unwrap();
        let mut theta = kernel.log_hyperparameters();
        theta = theta.push(noise.ln());
        let mut fd = DMatrix::zeros(0, 0);
        central_jacobian(1, &theta, &mut fd, |t, out| {
            let mut k = kernel.clone();
            k.set_log_hyperparameters(&t.rows(0, 3).into_owned())
                .unwrap();
            out[0] = log_marginal_likelihood_with_gradient(&k, t[3].exp(), &inputs, &targets)
                .unwrap()
                .0;
        });
        for j in 0..4 {
            assert!(
                (fd[(0, j)] - grad[j]).abs() < 1e-6 * (1.0 + grad[j].abs()),
                "θ_{j}: fd {} vs {}",
                fd[(0, j)],
                grad[j]
            );
        }
    }
}
