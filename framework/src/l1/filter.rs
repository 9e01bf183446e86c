//! The `Filter` trait: the strictly proper low-pass filter `C(s)` of the L1 augmentation,
//! `u_a = −C(s) μ̂` (theory.md §5.4), with `C(0) = I`.
//!
//! A filter is a small state machine advanced once per control step. The certificate needs
//! three of its norms (theory.md §5.4, §6): `‖C‖_L1`, `‖(1 − C(s))/s‖_L1` and `‖s C(s)‖_L1`.
//! Lifecycle: [`Filter::reset`] at the start of every run (state to zero, the channel
//! count fixed), then [`Filter::step`] at every control step.
//!
//! # Implementing a filter
//!
//! A cascade of two first-order sections `C(s) = (ω/(s + ω))²`, discretised exactly under a
//! zero-order hold. Its impulse response is positive, so `‖C‖_L1 = C(0) = 1`; `(1 − C)/s`
//! has the positive-impulse-response form `(s + 2ω)/(s + ω)²` with `L1` norm `2/ω`; and
//! `‖sC‖_L1 = 2ω/e`, the total variation of the impulse response `ω² t e^{−ωt}` of `C`
//! (twice its peak `ω/e`).
//!
//! ```
//! use cl1::l1::{Filter, FilterNorms};
//! use nalgebra::DVector;
//!
//! #[derive(Debug, Clone)]
//! struct SecondOrder {
//!     omega: f64,
//!     first: DVector<f64>,
//!     second: DVector<f64>,
//! }
//!
//! impl Filter for SecondOrder {
//!     fn name(&self) -> &str {
//!         "second_order"
//!     }
//!     fn reset(&mut self, channels: usize) {
//!         self.first = DVector::zeros(channels);
//!         self.second = DVector::zeros(channels);
//!     }
//!     fn step(&mut self, input: &DVector<f64>, dt: f64, output: &mut DVector<f64>) {
//!         // Each section: y ← e^{−ωdt} y + (1 − e^{−ωdt}) u (exact for a held input).
//!         let a = (-self.omega * dt).exp();
//!         for i in 0..input.len() {
//!             self.first[i] = a * self.first[i] + (1.0 - a) * input[i];
//!             self.second[i] = a * self.second[i] + (1.0 - a) * self.first[i];
//!             output[i] = self.second[i];
//!         }
//!     }
//!     fn bandwidth(&self) -> f64 {
//!         self.omega
//!     }
//!     fn norms(&self) -> FilterNorms {
//!         FilterNorms {
//!             c: 1.0,
//!             one_minus_c_over_s: 2.0 / self.omega,
//!             s_c: 2.0 * self.omega / std::f64::consts::E,
//!         }
//!     }
//!     fn box_clone(&self) -> Box<dyn Filter> {
//!         Box::new(self.clone())
//!     }
//! }
//!
//! let mut c = SecondOrder { omega: 50.0, first: DVector::zeros(0), second: DVector::zeros(0) };
//! c.reset(1);
//! let (u, mut y) = (DVector::from_element(1, 1.0), DVector::zeros(1));
//! for _ in 0..2000 {
//!     c.step(&u, 1e-3, &mut y);
//! }
//! // C(0) = 1: a held step input passes through after 2 s ≫ 2/ω.
//! assert!((y[0] - 1.0).abs() < 1e-9);
//! ```

use std::fmt::Debug;

use nalgebra::DVector;
use serde::{Deserialize, Serialize};

/// The `𝓛₁` norms of a filter that enter the tube conditions (theory.md §5.4).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct FilterNorms {
    /// `‖C(s)‖_L1` (1 for a filter with a positive impulse response and `C(0) = 1`).
    pub c: f64,
    /// `‖(1 − C(s))/s‖_L1`.
    pub one_minus_c_over_s: f64,
    /// An upper bound on `‖s C(s)‖_L1`.
    pub s_c: f64,
}

/// A low-pass filter `C(s)` applied channel-wise to the adaptive estimate.
pub trait Filter: Send + Sync + Debug {
    /// The registered name (the world file's `type`).
    fn name(&self) -> &str;
    /// Zeroes the state and sets the number of channels.
    fn reset(&mut self, channels: usize);
    /// Advances the filter by `dt` with the input held constant over the step (zero-order
    /// hold) and writes the new output. Must not allocate.
    fn step(&mut self, input: &DVector<f64>, dt: f64, output: &mut DVector<f64>);
    /// The bandwidth `ω` (rad/s).
    fn bandwidth(&self) -> f64;
    /// The norms the certificate needs.
    fn norms(&self) -> FilterNorms;
    /// A fresh copy with the same parameters (each simulated run owns its filter).
    fn box_clone(&self) -> Box<dyn Filter>;
}

impl Clone for Box<dyn Filter> {
    fn clone(&self) -> Self {
        self.box_clone()
    }
}
