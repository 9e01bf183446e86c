//! The sampled-data loop as it runs (theory.md §6.8 [DER]): the piecewise-constant law, its
//! rectangle-rule predictor, the exactly discretised first-order filter whose output is applied
//! over the next period, and the CCM feedback held over the period, all at the control period
//! `T`, with `A_m = −a_sI` and a constant `B` of full column rank.
//!
//! With `y = a_sT`, `gT = y/(e^y − 1)` (the law's gain times `T`), `|c₀| = gT − e^{−y} ∈ [0, 1)`
//! and `β = e^{−ωT}`, the factors the tube needs are:
//!
//! * the law's estimation error at the samples,
//!   `ē = [(1 − e^{−y})Δ_h̃ + (T/2)Δ_ḣ̃ + gT·(T/2)Δ_p] / (1 − |c₀|)`, with
//!   `Δ_p ≥ sup‖B† d f̄(x(t))/dt‖` the predictor's hold ([`estimation_error`]);
//! * the filter's transient integral, `∫₀ᵗ e^{−λ(t−s)} β^{⌊s/T⌋} ds ≤ e^{−λt}F_T`,
//!   `F_T = (e^{λT} − 1)/(λ(1 − e^{−(ω−λ)T}))` → `1/(ω − λ)` ([`filter_transient`]);
//! * the filter's lag, `βT/(1 − β) = T/(e^{ωT} − 1)` → `1/ω` ([`filter_lag`]);
//! * the hold of a quantity with rate `≤ r` inside a period,
//!   `∫₀ᵗ e^{−λ(t−s)}(s − t_{k(s)}) ds ≤ H_T = T²/(2(1 − e^{−λT}))` → `T/(2λ)` ([`hold_factor`]).
//!
//! As `T → 0` every factor tends to its continuous-time value and `ē`, `H_T` to zero, so the
//! sampled-data tube tends to the continuous-time one of §6.3.

use serde::{Deserialize, Serialize};

/// The sampled-data terms of a piecewise-constant certificate, as `certificate.json` records
/// them (`derived.sampled_data`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SampledDataTerms {
    /// The control period `T` (s).
    pub period: f64,
    /// `Δ_p ≥ sup‖B† d f̄/dt‖` at `θ_max`: the rate the predictor's held drift misses.
    pub predictor_hold_rate: f64,
    /// `gT·(T/2)Δ_p/(1 − |c₀|)`: the predictor hold's share of `ē`.
    pub predictor_hold: f64,
    /// `F_T`: the filter transient's integral factor.
    pub filter_transient: f64,
    /// `T/(e^{ωT} − 1)`: the filter's lag factor.
    pub filter_lag: f64,
    /// `H_T`: the integral factor of a quantity held over the period.
    pub hold_factor: f64,
    /// `Δ_k̇ ≥ sup‖d/dt k(x_d(t), x(t))‖`: the rate of the CCM feedback along the loop.
    pub feedback_rate: f64,
    /// `(Δ_ΘB,full/√α̲)Δ_k̇ H_T`: the feedback hold's share of `ρ_a`.
    pub feedback_hold: f64,
    /// `(Δ_ΘB/√α̲)Δ_ḣ̃ H_T`: the share of `ρ_a` of `h̃` moving inside a period.
    pub uncertainty_hold: f64,
}

/// `gT = y/(e^y − 1)` and `|c₀| = gT − e^{−y}` for `y = a_sT > 0`.
pub fn law_factors(a_s: f64, period: f64) -> (f64, f64) {
    let y = a_s * period;
    let gt = y / y.exp_m1();
    (gt, (gt - (-y).exp()).max(0.0))
}

/// `ē = [(1 − e^{−y})Δ_h̃ + (T/2)Δ_ḣ̃ + gT(T/2)Δ_p]/(1 − |c₀|)`, with its predictor-hold share.
pub fn estimation_error(
    a_s: f64,
    period: f64,
    h_tilde: f64,
    h_tilde_rate: f64,
    predictor_rate: f64,
) -> (f64, f64) {
    let (gt, c0) = law_factors(a_s, period);
    let keep = 1.0 - c0;
    let hold = gt * 0.5 * period * predictor_rate / keep;
    let rest = (-(-a_s * period).exp_m1() * h_tilde + 0.5 * period * h_tilde_rate) / keep;
    (rest + hold, hold)
}

/// `F_T = (e^{λT} − 1)/(λ(1 − e^{−(ω−λ)T}))` (∞ for `ω ≤ λ`).
pub fn filter_transient(lambda: f64, omega: f64, period: f64) -> f64 {
    if omega <= lambda {
        return f64::INFINITY;
    }
    (lambda * period).exp_m1() / (lambda * -(-(omega - lambda) * period).exp_m1())
}

/// `T/(e^{ωT} − 1)`, the filter's lag (`→ 1/ω`).
pub fn filter_lag(omega: f64, period: f64) -> f64 {
    if omega.is_infinite() {
        return 0.0;
    }
    period / (omega * period).exp_m1()
}

/// `H_T = T²/(2(1 − e^{−λT}))` (`→ T/(2λ)`).
pub fn hold_factor(lambda: f64, period: f64) -> f64 {
    period * period / (2.0 * -(-lambda * period).exp_m1())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Each factor against a brute-force evaluation of the sum or integral it bounds.
    #[test]
    fn factors_bound_the_sums_they_stand_for() {
        let (lambda, omega, t) = (1.3, 40.0, 0.01);
        // ∫₀^τ e^{−λ(τ−s)} β^{⌊s/T⌋} ds ≤ e^{−λτ} F_T for τ on a grid of times.
        let f = filter_transient(lambda, omega, t);
        let beta = (-omega * t).exp();
        for tau in [0.003, 0.05, 0.37, 2.0] {
            let steps = 200_000;
            let h = tau / steps as f64;
            let integral: f64 = (0..steps)
                .map(|i| {
                    let s = (i as f64 + 0.5) * h;
                    (-lambda * (tau - s)).exp() * beta.powi((s / t).floor() as i32) * h
                })
                .sum();
            assert!(
                integral <= (-lambda * tau).exp() * f * (1.0 + 1e-9),
                "{tau}"
            );
        }
        // Σ_k β^{k+1} T = βT/(1 − β).
        let lag: f64 = (1..2000).map(|k| beta.powi(k) * t).sum();
        assert!((lag - filter_lag(omega, t)).abs() < 1e-12);
        // ∫₀^τ e^{−λ(τ−s)}(s − T⌊s/T⌋) ds ≤ H_T.
        let hf = hold_factor(lambda, t);
        let tau = 3.0;
        let steps = 300_000;
        let h = tau / steps as f64;
        let integral: f64 = (0..steps)
            .map(|i| {
                let s = (i as f64 + 0.5) * h;
                (-lambda * (tau - s)).exp() * (s - t * (s / t).floor()) * h
            })
            .sum();
        assert!(integral <= hf && integral > 0.9 * hf, "{integral} vs {hf}");
    }

    /// As `T → 0` the factors tend to their continuous-time values, at first order.
    #[test]
    fn factors_tend_to_the_continuous_time_ones() {
        let (lambda, omega) = (0.8, 300.0);
        for t in [1e-3, 1e-4, 1e-5] {
            let ft = filter_transient(lambda, omega, t);
            assert!((ft * (omega - lambda) - 1.0).abs() < 0.6 * omega * t, "{t}");
            assert!((filter_lag(omega, t) * omega - 1.0).abs() < 0.6 * omega * t);
            assert!((hold_factor(lambda, t) / (t / (2.0 * lambda)) - 1.0).abs() < lambda * t);
            let (gt, c0) = law_factors(10.0, t);
            assert!((1.0 - gt).abs() < 10.0 * t && c0 < 10.0 * t);
        }
    }
}
