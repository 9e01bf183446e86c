//! The first-order low-pass filter `C(s) = ω/(s + ω) I_m` (theory.md §5.4).
//!
//! State form `u̇_f = −ω u_f + ω μ̂`, discretised exactly under zero-order hold:
//! `u_f[k+1] = e^{−ωT} u_f[k] + (1 − e^{−ωT}) μ̂[k]`, unconditionally stable for any `ωT`.
//! Norms: `‖C‖_L1 = 1` (impulse response `ω e^{−ωt} > 0`), `‖(1 − C)/s‖_L1 = 1/ω`
//! (impulse response `e^{−ωt}`), `‖s C‖_L1 ≤ 2ω` (`ω δ(t) − ω² e^{−ωt}`).

use nalgebra::DVector;
use serde::{Deserialize, Serialize};

use super::filter::{Filter, FilterNorms};
use crate::error::{Error, Result};

/// `C(s) = ω/(s + ω)` per channel.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FirstOrderLowPass {
    bandwidth: f64,
    #[serde(skip)]
    state: DVector<f64>,
}

impl FirstOrderLowPass {
    /// A filter of bandwidth `ω > 0` rad/s.
    pub fn new(bandwidth: f64) -> Result<Self> {
        if !(bandwidth.is_finite() && bandwidth > 0.0) {
            return Err(Error::setting(
                "bandwidth",
                format!("expected a positive bandwidth in rad/s, got {bandwidth}"),
            ));
        }
        Ok(Self {
            bandwidth,
            state: DVector::zeros(0),
        })
    }

    /// The current output `u_f`.
    pub fn state(&self) -> &DVector<f64> {
        &self.state
    }
}

impl Filter for FirstOrderLowPass {
    fn name(&self) -> &str {
        "first_order"
    }

    fn reset(&mut self, channels: usize) {
        self.state = DVector::zeros(channels);
    }

    fn step(&mut self, input: &DVector<f64>, dt: f64, output: &mut DVector<f64>) {
        if self.state.len() != input.len() {
            self.reset(input.len());
        }
        let decay = (-self.bandwidth * dt).exp();
        // u_f ← e^{−ωT} u_f + (1 − e^{−ωT}) μ̂
        self.state.axpy(1.0 - decay, input, decay);
        output.copy_from(&self.state);
    }

    fn bandwidth(&self) -> f64 {
        self.bandwidth
    }

    fn norms(&self) -> FilterNorms {
        FilterNorms {
            c: 1.0,
            one_minus_c_over_s: 1.0 / self.bandwidth,
            s_c: 2.0 * self.bandwidth,
        }
    }

    fn box_clone(&self) -> Box<dyn Filter> {
        let mut f = self.clone();
        f.state = DVector::zeros(0);
        Box::new(f)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The exact discretisation reproduces the continuous step response `1 − e^{−ωt}` at the
    /// sample times for any step, including `ωT ≫ 1` where forward Euler diverges.
    #[test]
    fn step_response_is_exact_at_the_samples() {
        for &(omega, dt) in &[(20.0, 1e-3), (20.0, 0.3), (500.0, 0.01)] {
            let mut f = FirstOrderLowPass::new(omega).unwrap();
            f.reset(2);
            let input = DVector::from_vec(vec![1.0, -2.0]);
            let mut out = DVector::zeros(2);
            for k in 1..=50 {
                f.step(&input, dt, &mut out);
                let exact = 1.0 - (-omega * dt * k as f64).exp();
                assert!((out[0] - exact).abs() < 1e-12);
                assert!((out[1] + 2.0 * exact).abs() < 1e-12);
            }
        }
    }

    /// `‖(1 − C)/s‖_L1 = 1/ω`: the integral of the impulse response `e^{−ωt}` by quadrature.
    #[test]
    fn one_minus_c_over_s_norm_matches_quadrature() {
        let omega = 7.5;
        let f = FirstOrderLowPass::new(omega).unwrap();
        let dt = 1e-5;
        let integral: f64 = (0..400_000)
            .map(|k| (-omega * (k as f64 + 0.5) * dt).exp() * dt)
            .sum();
        assert!((integral - f.norms().one_minus_c_over_s).abs() < 1e-6);
    }

    #[test]
    fn non_positive_bandwidth_is_an_error() {
        assert!(FirstOrderLowPass::new(0.0).is_err());
        assert!(FirstOrderLowPass::new(f64::INFINITY).is_err());
    }
}
