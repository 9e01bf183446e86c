//! Gaussian-process learning of the matched uncertainty (math.md §1.4, §2, §3): one
//! independent GP per component of `h`, with the posterior of the Jacobian, hyperparameter
//! fitting, online updates and the uniform error bounds of Theorem 3.

mod likelihood;
mod output;
mod update;

pub use likelihood::log_marginal_likelihood_with_gradient;
pub use output::{CholeskyStatus, GpOutput, Prediction};
