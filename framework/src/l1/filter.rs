//! The `Filter` trait: the strictly proper low-pass filter `C(s)` of the L1 augmentation,
//! `u_a = −C(s) μ̂` (math.md §5.4), with `C(0) = I`.
//!
//! A filter is a small state machine advanced once per control step. The certificate needs
//! three of its norms (math.md §5.4, §6): `‖C‖_L1`, `‖(1 − C(s))/s‖_L1` and `‖s C(s)‖_L1`.
//! Lifecycle: [`Filter::reset`] at the start of every run (state to zero, the channel
//! count fixed), then [`Filter::step`] at every control step.

use std::fmt::Debug;

use nalgebra::DVector;
use serde::{Deserialize, Serialize};

/// The `𝓛₁` norms of a filter that enter the tube conditions (math.md §5.4).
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
