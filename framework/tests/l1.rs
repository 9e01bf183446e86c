//! The L1 augmentation in closed loop on a double integrator with a constant matched
//! disturbance `h = c`: the estimate converges to `h` within the piecewise-constant law's
//! error bound (theory.md §5.3), the adaptive input removes the steady-state offset a PD law
//! alone leaves (`c/k_p`), and the projection law with a large `Γ` stays bounded and
//! converges (no stiffness blow-up).

use std::sync::Arc;

use cl1::l1::{L1Augmentation, Law, StatePredictor};
use cl1::sim::{Controller, SimSettings, Simulator};
use cl1::{Bounds, ControlAffineSystem, FirstOrderLowPass, LearnedModel, Result, Uncertainty};
use nalgebra::{DMatrix, DVector};

#[derive(Debug)]
struct DoubleIntegrator;

impl ControlAffineSystem for DoubleIntegrator {
    fn name(&self) -> &str {
        "double_integrator"
    }
    fn state_dim(&self) -> usize {
        2
    }
    fn input_dim(&self) -> usize {
        1
    }
    fn f(&self, x: &DVector<f64>, out: &mut DVector<f64>) {
        out[0] = x[1];
        out[1] = 0.0;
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

/// `u = −k_p p − k_d v + u_a`, logging `μ̂` after every sample.
struct PdWithL1 {
    l1: Option<L1Augmentation>,
    /// Propagate with the state measured at both ends of the interval (as `Cl1Controller`
    /// does), or with the first one held.
    interpolate: bool,
    model: LearnedModel,
    dt: f64,
    estimates: Vec<f64>,
    last_x: DVector<f64>,
    last_u: DVector<f64>,
    started: bool,
}

impl Controller for PdWithL1 {
    fn reset(&mut self, _t0: f64, x0: &DVector<f64>) {
        if let Some(l1) = &mut self.l1 {
            l1.reset(x0);
        }
        self.started = false;
    }
    fn control(&mut self, _t: f64, x: &DVector<f64>, u: &mut DVector<f64>) -> Result<()> {
        let mut ua = 0.0;
        if let Some(l1) = &mut self.l1 {
            if self.started && self.interpolate {
                l1.propagate_between(&self.last_x, x, &self.last_u, &self.model, self.dt);
            } else if self.started {
                l1.propagate(&self.last_x, &self.last_u, &self.model, self.dt);
            }
            ua = l1.adapt(x, &self.model, self.dt)[0];
            self.estimates.push(l1.estimate()[0]);
        }
        u[0] = -4.0 * x[0] - 3.0 * x[1] + ua;
        self.last_x.copy_from(x);
        self.last_u.copy_from(u);
        self.started = true;
        Ok(())
    }
}

fn run(law: Option<Law>, c: f64) -> (cl1::sim::SimRecord, Vec<f64>) {
    run_with(law, c, true)
}

fn run_with(law: Option<Law>, c: f64, interpolate: bool) -> (cl1::sim::SimRecord, Vec<f64>) {
    let system: Arc<dyn ControlAffineSystem> = Arc::new(DoubleIntegrator);
    let dt = 1e-3;
    let l1 = law.map(|law| {
        L1Augmentation::new(
            StatePredictor::diagonal(10.0, 2).unwrap(),
            law,
            Box::new(FirstOrderLowPass::new(40.0).unwrap()),
            1,
        )
        .unwrap()
    });
    let mut ctrl = PdWithL1 {
        l1,
        interpolate,
        model: LearnedModel::nominal(system.clone()),
        dt,
        estimates: vec![],
        last_x: DVector::zeros(2),
        last_u: DVector::zeros(1),
        started: false,
    };
    let settings = SimSettings {
        plant_step: 2.5e-4,
        control_period: dt,
        duration: 4.0,
        seed: 0,
        measurement_noise_std: 0.0,
        saturate_inputs: false,
    };
    let mut sim = Simulator::new(system, Some(Arc::new(Push(c))), settings).unwrap();
    let rec = sim
        .run(&DVector::from_vec(vec![1.0, 0.0]), &mut ctrl, &mut ())
        .unwrap();
    (rec, ctrl.estimates)
}

#[test]
fn piecewise_constant_law_tracks_a_constant_disturbance_within_its_bound() {
    let c = 0.5;
    let (rec, est) = run(Some(Law::PiecewiseConstant), c);
    // §5.3 with ‖B†‖‖B‖ = 1 and ḣ = 0: ‖μ̂ − h‖ ≤ (1 − e^{−a_sT})Δ after the first sample
    // interval; the sampled predictor adds an O(T) discretisation term (allowed: 2·10⁻³·Δ
    // per the plant's motion over a step, here taken as 1e-3 absolute).
    let bound = (1.0 - (-10.0f64 * 1e-3).exp()) * c + 1e-3;
    let worst = est
        .iter()
        .skip(2)
        .map(|m| (m - c).abs())
        .fold(0.0, f64::max);
    assert!(
        worst <= bound,
        "worst |μ̂ − h| = {worst:.2e} > bound {bound:.2e}"
    );
    // The adaptive input removes the PD law's steady-state offset c/k_p = 0.125.
    let p_end = rec.states[(0, rec.times.len() - 1)];
    assert!(
        p_end.abs() < 5e-3,
        "with L1 the position settles at {p_end}"
    );
    let (pd, _) = run(None, c);
    let p_pd = pd.states[(0, pd.times.len() - 1)];
    assert!(
        (p_pd - c / 4.0).abs() < 5e-3,
        "PD alone settles at c/k_p: {p_pd}"
    );
}

#[test]
fn projection_law_with_a_large_rate_is_bounded_and_converges() {
    let c = -0.4;
    let theta_max = (1.1f64).sqrt() * 0.5;
    let (rec, est) = run(
        Some(Law::Projection {
            rate: 1e5,
            theta_max,
            epsilon: 0.1,
        }),
        c,
    );
    assert!(
        est.iter().all(|m| m.abs() <= theta_max + 1e-12),
        "the estimate stays in the projection ball"
    );
    let tail = &est[est.len() - 500..];
    assert!(
        tail.iter().all(|m| (m - c).abs() < 2e-2),
        "μ̂ → h: last {:?}",
        tail.last()
    );
    assert!(rec.states.iter().all(|v| v.is_finite()));
    assert!(rec.states[(0, rec.times.len() - 1)].abs() < 2e-2);
}

/// Regression (issue #21, the cart-pole at Γ = 1.3·10¹¹): the projection law's explicit
/// sub-steps left the ball at its edge, where Proj's inward correction grows with `‖μ̂‖²`
/// beyond what the sub-step resolves, and `μ̂` became NaN within one control period. With a
/// disturbance outside the ball (`|c| = 0.6 > θ_max ≈ 0.524`) the estimate now rides the
/// ball's edge: finite, never beyond `θ_max`, and at it once it has converged.
#[test]
fn issue_21_the_projection_law_at_a_huge_rate_stays_in_its_ball() {
    let c = 0.6;
    let theta_max = (1.1f64).sqrt() * 0.5;
    let (rec, est) = run(
        Some(Law::Projection {
            rate: 1.3e11,
            theta_max,
            epsilon: 0.1,
        }),
        c,
    );
    assert!(
        est.iter()
            .all(|m| m.is_finite() && m.abs() <= theta_max + 1e-12)
    );
    assert!(rec.states.iter().all(|v| v.is_finite()));
    let tail = &est[est.len() - 500..];
    assert!(
        tail.iter().all(|m| (m - theta_max).abs() < 1e-9),
        "μ̂ on the edge towards h: last {:?}",
        tail.last()
    );
}

/// Regression (issue #21): against the measurement held over the control period, the
/// predictor error grows by `s ẋ` over the period whatever `μ̂` does, and a large `Γ` turns
/// that artefact into the estimate (on the cart-pole it chattered across the ball and tripled
/// the tracking error of the CCM law alone). Compared with the state interpolated between the
/// two measurements, the estimate follows `h` while the system moves.
#[test]
fn issue_21_the_projection_law_compares_the_predictor_with_the_interpolated_state() {
    let c = -0.4;
    let law = Some(Law::Projection {
        rate: 1.3e11,
        theta_max: (1.1f64).sqrt() * 0.5,
        epsilon: 0.1,
    });
    // While the double integrator returns from p = 1 (the first second), after the filter's
    // and the predictor's transients (0.2 s).
    let worst = |est: &[f64]| {
        est[200..1000]
            .iter()
            .map(|m| (m - c).abs())
            .fold(0.0, f64::max)
    };
    let (_, interpolated) = run_with(law, c, true);
    let (_, held) = run_with(law, c, false);
    let (good, bad) = (worst(&interpolated), worst(&held));
    eprintln!("worst |μ̂ − h| while moving: interpolated {good:.2e}, held {bad:.2e}");
    assert!(good < 1e-2, "interpolated: {good}");
    assert!(bad > 10.0 * good, "held {bad} vs interpolated {good}");
}
