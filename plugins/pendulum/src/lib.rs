//! # cl1-pendulum — an example cl1 plugin: a new robot with its matched uncertainty
//!
//! * [`InvertedPendulum`] (`inverted_pendulum`): `x = (θ, ω)` with `θ` the angle from upright,
//!   `u = τ` a torque,
//!   `θ̇ = ω`, `ω̇ = (g/l) sin θ + τ/(m l²)`, i.e. `f(x) = (ω, (g/l) sin θ)`, `B = (0, 1/(m l²))ᵀ`;
//! * [`PendulumFriction`] (`pendulum_friction`): the true matched term
//!   `h(x) = −c ω + e sin θ` (a viscous friction `c` and a gravity-torque error `e`, given
//!   in N·m or as a mass error `Δm` with `e = Δm g l` from the pendulum's own parameters),
//!   entering as `B (u + h)`.
//!
//! The world sees the phase plane: `position(x) = (θ, ω)`, so a world file's bounds, goal and
//! obstacles are regions of `(θ, ω)` (keep-out sets of the state).
//!
//! Build it with `cargo build --release -p cl1-pendulum` (the same toolchain as `cl1`) and
//! name `target/release/libcl1_pendulum` in a world file's `[[plugins]]`; or link the crate and
//! call [`register`] on a [`cl1::plugin::Registrar`].
#![warn(missing_docs)]

mod friction;
mod pendulum;

pub use friction::{PendulumFriction, PendulumFrictionParams};
pub use pendulum::{InvertedPendulum, InvertedPendulumParams};

use std::sync::Arc;

use cl1::plugin::{Registrar, parse_params};

/// Registers `inverted_pendulum` (system) and `pendulum_friction` (uncertainty).
pub fn register(registrar: &mut Registrar) {
    let log = registrar.logger();
    registrar.system("inverted_pendulum", move |params| {
        let p: InvertedPendulumParams = parse_params(params)?;
        log.debug(&format!(
            "inverted_pendulum: m = {}, l = {}, g = {}",
            p.mass, p.length, p.gravity
        ));
        Ok(Arc::new(InvertedPendulum::new(p)?))
    });
    registrar.uncertainty("pendulum_friction", |params, system| {
        friction::require_pendulum(system)?;
        let p: PendulumFrictionParams = parse_params(params)?;
        Ok(Arc::new(PendulumFriction::new(p, system)?))
    });
}

cl1::export_plugin!("cl1_pendulum", register);
