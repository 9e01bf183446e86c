//! # cl1-matern — an example cl1 plugin: the Matérn 5/2 kernel
//!
//! [`Matern52`] (`matern52`) implements everything [`cl1::Kernel`] asks for — value,
//! gradients, Hessian and cross-derivative kernel, log-hyperparameter gradient, and the
//! Lipschitz and derivative-process constants of Theorem 3 — so the GP, its Jacobian posterior
//! and the uniform error bounds work with it as with the built-in squared exponential.
//! Matérn 5/2 sample paths are twice differentiable (the squared exponential's are smooth),
//! a common choice for friction-like unknowns.
//!
//! World file:
//!
//! ```toml
//! [[plugins]]
//! name = "matern"
//! path = "../target/release/libcl1_matern"
//!
//! [learning.kernel]
//! type = "plugin"
//! plugin = "matern"
//! name = "matern52"
//! params = { signal_std = 1.0, lengthscales = [1.0] }
//! ```
#![warn(missing_docs)]

mod constants;
mod kernel;

pub use kernel::{Matern52, Matern52Params};

use cl1::plugin::{Registrar, parse_params};

/// Registers the `matern52` kernel.
pub fn register(registrar: &mut Registrar) {
    registrar.kernel("matern52", |params, input_dim| {
        let p: Matern52Params = parse_params(params)?;
        Ok(Box::new(Matern52::from_params(&p, input_dim)?))
    });
}

cl1::export_plugin!("cl1_matern", register);
