//! The sampled-data loop's estimation error (theory.md §6.8) against the loop that runs.
//!
//! A pendulum `θ̇ = ω`, `ω̇ = −a sin θ + u` with **no** uncertainty (plant = model), so the
//! continuous-time argument's estimation error is zero. The piecewise-constant law at period
//! `T`, with its rectangle-rule predictor holding `f̄(x_k)`, still estimates a nonzero `μ̂`:
//! the held drift misses `∫(f̄(x(s)) − f̄(x_k))ds`. §6.8 bounds it by
//! `ē = gT(T/2)Δ_p/(1 − |c₀|)`, `Δ_p ≥ sup‖B† d f̄/dt‖ = a·sup|cos θ · ω| ≤ a·sup|ω|`.
//! The test runs the real augmentation 10⁴ steps at two rates and checks that the bound holds,
//! that it is not vacuous (the largest `|μ̂|` is within a factor 3 of it), and that both scale
//! with `T` (the first-order limit: `T/10` gives a tenth).

use std::sync::Arc;

use cl1::certify::estimation_error;
use cl1::l1::{L1Augmentation, Law, StatePredictor};
use cl1::numerics::Rk4;
use cl1::{Bounds, ControlAffineSystem, FirstOrderLowPass, LearnedModel};
use nalgebra::{DMatrix, DVector};

/// `a` of the pendulum (rad/s²).
const A: f64 = 9.81;

#[derive(Debug)]
struct Pendulum;

impl ControlAffineSystem for Pendulum {
    fn name(&self) -> &str {
        "pendulum"
    }
    fn state_dim(&self) -> usize {
        2
    }
    fn input_dim(&self) -> usize {
        1
    }
    fn f(&self, x: &DVector<f64>, out: &mut DVector<f64>) {
        out[0] = x[1];
        out[1] = -A * x[0].sin();
    }
    fn b(&self, _x: &DVector<f64>, out: &mut DMatrix<f64>) {
        out.fill(0.0);
        out[(1, 0)] = 1.0;
    }
    fn state_bounds(&self) -> Bounds {
        Bounds::unbounded(2)
    }
    fn input_bounds(&self) -> Bounds {
        Bounds::unbounded(1)
    }
    fn position_coordinates(&self) -> [usize; 2] {
        [0, 1]
    }
}

/// `(max_k |μ̂_k|, sup |ω|)` over `steps` periods of length `period` from `θ = 1`, `ω = 0`,
/// with `u = u_a` (the adaptive input, held) and the plant integrated by RK4 at `period/20`.
fn run(period: f64, a_s: f64, steps: usize) -> (f64, f64) {
    let model = LearnedModel::nominal(Arc::new(Pendulum));
    let mut l1 = L1Augmentation::new(
        StatePredictor::diagonal(a_s, 2).unwrap(),
        Law::PiecewiseConstant,
        Box::new(FirstOrderLowPass::new(300.0).unwrap()),
        1,
    )
    .unwrap();
    let mut x = DVector::from_vec(vec![1.0, 0.0]);
    l1.reset(&x);
    l1.prepare(period);
    let (mut rk, mut f, mut u) = (Rk4::new(2), DVector::zeros(2), DVector::zeros(1));
    let (mut worst, mut speed) = (0.0f64, 0.0f64);
    let sub = 20;
    for _ in 0..steps {
        u.copy_from(l1.adapt(&x, &model, period));
        worst = worst.max(l1.estimate()[0].abs());
        l1.propagate(&x, &u, &model, period);
        for _ in 0..sub {
            rk.step(&mut x, period / sub as f64, |x, out| {
                Pendulum.f(x, &mut f);
                out.copy_from(&f);
                out[1] += u[0];
            });
            speed = speed.max(x[1].abs());
        }
    }
    (worst, speed)
}

/// `ē` of §6.8 with `Δ_h̃ = Δ_ḣ̃ = 0` and `Δ_p = a·sup|ω|`.
fn bound(period: f64, a_s: f64, speed: f64) -> f64 {
    estimation_error(a_s, period, 0.0, 0.0, A * speed).0
}

#[test]
fn the_held_predictor_error_is_within_the_sampled_data_bound_at_both_rates() {
    let a_s = 10.0;
    for period in [1e-3, 5e-4] {
        let (worst, speed) = run(period, a_s, 10_000);
        // The swing's speed: energy conservation gives √(2a(1 − cos 1)) = 3.0 rad/s; the
        // adaptive input (the estimated hold error, fed back) adds a little.
        assert!(
            (speed - (2.0 * A * (1.0 - 1f64.cos())).sqrt()).abs() < 0.1,
            "{speed}"
        );
        let e = bound(period, a_s, speed);
        assert!(
            worst <= e,
            "T = {period}: max |μ̂| = {worst:.3e} > ē = {e:.3e}"
        );
        assert!(
            worst >= e / 3.0,
            "T = {period}: ē = {e:.3e} ≫ max |μ̂| = {worst:.3e}"
        );
    }
}

#[test]
fn the_bound_and_the_error_vanish_at_first_order_in_the_period() {
    let a_s = 10.0;
    let (coarse, speed) = run(1e-3, a_s, 2_000);
    let (fine, _) = run(1e-4, a_s, 20_000);
    // The same two seconds at T and T/10: both the error and its bound shrink tenfold.
    let ratio = fine / coarse;
    assert!((ratio - 0.1).abs() < 0.01, "error ratio {ratio}");
    let bound_ratio = bound(1e-4, a_s, speed) / bound(1e-3, a_s, speed);
    assert!(
        (bound_ratio - 0.1).abs() < 1e-3,
        "bound ratio {bound_ratio}"
    );
}
