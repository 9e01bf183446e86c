//! The simulator against analytic oracles: exact zero-order-hold recursions, determinism by
//! seed, angle wrapping, and typed errors for diverging runs.

use std::sync::Arc;

use cl1::sim::{Controller, Monitor, SimSettings, Simulator, Verdict};
use cl1::{Bounds, ControlAffineSystem, Error, Result, Uncertainty};
use nalgebra::{DMatrix, DVector};

/// `ṗ = v, v̇ = u` (a double integrator), or with `blow_up` `ṗ = p²` (finite escape time),
/// or with `spin` a heading `θ̇ = 1 + u`.
#[derive(Debug)]
struct Toy {
    kind: &'static str,
}

impl ControlAffineSystem for Toy {
    fn name(&self) -> &str {
        self.kind
    }
    fn state_dim(&self) -> usize {
        2
    }
    fn input_dim(&self) -> usize {
        1
    }
    fn f(&self, x: &DVector<f64>, out: &mut DVector<f64>) {
        match self.kind {
            "blow_up" => {
                out[0] = x[0] * x[0];
                out[1] = 0.0;
            }
            "spin" => {
                out[0] = 1.0;
                out[1] = 0.0;
            }
            _ => {
                out[0] = x[1];
                out[1] = 0.0;
            }
        }
    }
    fn b(&self, _x: &DVector<f64>, out: &mut DMatrix<f64>) {
        out.fill(0.0);
        if self.kind == "spin" {
            out[(0, 0)] = 1.0;
        } else {
            out[(1, 0)] = 1.0;
        }
    }
    fn state_bounds(&self) -> Bounds {
        Bounds::unbounded(2)
    }
    fn input_bounds(&self) -> Bounds {
        Bounds::from_slices(&[-1.0], &[1.0]).unwrap()
    }
    fn position_coordinates(&self) -> [usize; 2] {
        [0, 1]
    }
    fn angle_coordinates(&self) -> &[usize] {
        if self.kind == "spin" { &[0] } else { &[] }
    }
}

/// A constant matched disturbance `h = c`.
#[derive(Debug)]
struct Push(f64);

impl Uncertainty for Push {
    fn name(&self) -> &str {
        "push"
    }
    fn state_dim(&self) -> usize {
        2
    }
    fn input_dim(&self) -> usize {
        1
    }
    fn h(&self, _x: &DVector<f64>, out: &mut DVector<f64>) {
        out[0] = self.0;
    }
}

/// `u = −k_p p − k_d v` on the measured state; counts its calls.
struct Pd {
    calls: usize,
    seen: Vec<f64>,
}

impl Controller for Pd {
    fn reset(&mut self, _t0: f64, _x0: &DVector<f64>) {
        self.calls = 0;
    }
    fn control(&mut self, _t: f64, x: &DVector<f64>, u: &mut DVector<f64>) -> Result<()> {
        self.calls += 1;
        self.seen.push(x[0]);
        u[0] = -2.0 * x[0] - 1.5 * x[1];
        Ok(())
    }
}

fn settings(control_period: f64) -> SimSettings {
    SimSettings {
        plant_step: 1e-3,
        control_period,
        duration: 2.0,
        seed: 0,
        measurement_noise_std: 0.0,
        saturate_inputs: false,
    }
}

/// Under a held input the double integrator's flow is a quadratic polynomial, which RK4
/// integrates exactly, so the run must equal the exact ZOH recursion
/// `p⁺ = p + vT + ½(u + c)T²`, `v⁺ = v + (u + c)T` at the control rate, with the controller
/// called exactly once per period.
#[test]
fn zero_order_hold_matches_the_exact_discretisation() {
    let period = 0.1;
    let c = 0.3;
    let mut sim = Simulator::new(
        Arc::new(Toy { kind: "double" }),
        Some(Arc::new(Push(c))),
        settings(period),
    )
    .unwrap();
    let mut ctrl = Pd {
        calls: 0,
        seen: vec![],
    };
    let x0 = DVector::from_vec(vec![1.0, 0.0]);
    let rec = sim.run(&x0, &mut ctrl, &mut ()).unwrap();
    assert_eq!(ctrl.calls, 21);
    assert_eq!(rec.times.len(), 21);
    assert_eq!(rec.plant_steps, 2000);
    let (mut p, mut v) = (1.0, 0.0);
    for k in 0..rec.times.len() {
        assert!((rec.times[k] - k as f64 * period).abs() < 1e-12);
        assert!(
            (rec.states[(0, k)] - p).abs() < 1e-11,
            "k={k}: {} vs {p}",
            rec.states[(0, k)]
        );
        assert!((rec.states[(1, k)] - v).abs() < 1e-11);
        let u = -2.0 * p - 1.5 * v;
        assert!((rec.inputs[(0, k)] - u).abs() < 1e-11);
        let a = u + c;
        p += v * period + 0.5 * a * period * period;
        v += a * period;
    }
}

#[test]
fn runs_are_deterministic_by_seed() {
    let mut s = settings(0.01);
    s.measurement_noise_std = 0.05;
    let run = |seed: u64| {
        let mut s = s.clone();
        s.seed = seed;
        let mut sim = Simulator::new(Arc::new(Toy { kind: "double" }), None, s).unwrap();
        let mut ctrl = Pd {
            calls: 0,
            seen: vec![],
        };
        let rec = sim
            .run(&DVector::from_vec(vec![1.0, 0.0]), &mut ctrl, &mut ())
            .unwrap();
        (rec, ctrl.seen)
    };
    let (a, seen_a) = run(7);
    let (b, _) = run(7);
    let (c, _) = run(8);
    assert_eq!(a, b, "same seed, same run, bit for bit");
    assert_ne!(a.states, c.states);
    // The controller saw noisy states: the first measurement differs from the true 1.0.
    assert!((seen_a[0] - 1.0).abs() > 0.0);
}

#[test]
fn saturation_clamps_the_applied_input() {
    let mut s = settings(0.01);
    s.saturate_inputs = true;
    let mut sim = Simulator::new(Arc::new(Toy { kind: "double" }), None, s).unwrap();
    let rec = sim
        .run(
            &DVector::from_vec(vec![5.0, 0.0]),
            &mut Pd {
                calls: 0,
                seen: vec![],
            },
            &mut (),
        )
        .unwrap();
    assert_eq!(rec.inputs[(0, 0)], -1.0);
    assert!(rec.inputs.iter().all(|u| (-1.0..=1.0).contains(u)));
}

#[test]
fn angles_are_wrapped_every_step() {
    struct Zero;
    impl Controller for Zero {
        fn reset(&mut self, _: f64, _: &DVector<f64>) {}
        fn control(&mut self, _: f64, _: &DVector<f64>, u: &mut DVector<f64>) -> Result<()> {
            u.fill(0.0);
            Ok(())
        }
    }
    let mut s = settings(0.01);
    s.duration = 10.0;
    let mut sim = Simulator::new(Arc::new(Toy { kind: "spin" }), None, s).unwrap();
    let rec = sim
        .run(&DVector::from_vec(vec![0.0, 0.0]), &mut Zero, &mut ())
        .unwrap();
    for (k, t) in rec.times.iter().enumerate() {
        let theta = rec.states[(0, k)];
        assert!(theta > -std::f64::consts::PI && theta <= std::f64::consts::PI);
        assert!((theta - cl1::numerics::wrap_angle(*t)).abs() < 1e-9);
    }
}

#[test]
fn a_diverging_state_is_a_typed_error_with_its_time() {
    let mut s = settings(0.01);
    s.duration = 3.0;
    // ṗ = p² from p = 1 escapes at t = 1.
    let mut sim = Simulator::new(Arc::new(Toy { kind: "blow_up" }), None, s).unwrap();
    let err = sim
        .run(
            &DVector::from_vec(vec![1.0, 0.0]),
            &mut Pd {
                calls: 0,
                seen: vec![],
            },
            &mut (),
        )
        .unwrap_err();
    match err {
        Error::NonFiniteState { time, .. } => assert!(time > 0.9 && time < 1.1, "t = {time}"),
        other => panic!("expected NonFiniteState, got {other}"),
    }
}

#[test]
fn a_monitor_can_end_the_run() {
    struct StopAt(f64);
    impl Monitor for StopAt {
        fn observe(&mut self, t: f64, _: &DVector<f64>, _: &DVector<f64>) -> Verdict {
            if t >= self.0 {
                Verdict::Stop
            } else {
                Verdict::Continue
            }
        }
    }
    let mut sim = Simulator::new(Arc::new(Toy { kind: "double" }), None, settings(0.1)).unwrap();
    let rec = sim
        .run(
            &DVector::from_vec(vec![1.0, 0.0]),
            &mut Pd {
                calls: 0,
                seen: vec![],
            },
            &mut StopAt(0.5),
        )
        .unwrap();
    assert!(rec.stopped_early);
    assert!((rec.times.last().unwrap() - 0.5).abs() < 1e-12);
}

#[test]
fn bad_settings_and_mismatched_uncertainty_are_errors() {
    assert!(
        settings(0.0105).validate().is_err(),
        "not a multiple of the plant step"
    );
    assert!(settings(-1.0).validate().is_err());
    #[derive(Debug)]
    struct Wide;
    impl Uncertainty for Wide {
        fn name(&self) -> &str {
            "wide"
        }
        fn state_dim(&self) -> usize {
            2
        }
        fn input_dim(&self) -> usize {
            3
        }
        fn h(&self, _: &DVector<f64>, _: &mut DVector<f64>) {}
    }
    assert!(
        Simulator::new(
            Arc::new(Toy { kind: "double" }),
            Some(Arc::new(Wide)),
            settings(0.1)
        )
        .is_err()
    );
}
