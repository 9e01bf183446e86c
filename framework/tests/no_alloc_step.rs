//! The CL1-GP control step does not allocate (issue 17): a counting global allocator (the test
//! binaries' own, `alloc_common`; the library has none) counts every `alloc`, `alloc_zeroed`, `realloc` and
//! `dealloc` made on the stepping thread while a control call runs.
//!
//! The controllers are built as `cl1 bench` builds them (shipped metrics, a GP of 100 samples
//! of the true uncertainty, the piecewise-constant L1 law, input clamping) plus the bug trap's
//! uncertainty directions and the projection law, and run in closed loop with the simulator.
//! The reference jumps by a fixed offset in the middle of the run, so the counted steps
//! include geodesic solves that spend their evaluation budget (`GeodesicStatus::Capped`, at
//! least one is required) and the warm starts after them. Every step after `reset` is counted:
//! the warm-up is `reset` itself (which solves the first geodesic to convergence).

use std::sync::Arc;

use cl1::ccm::{CcmController, GeodesicSettings, Metric, MetricFile};
use cl1::gp::{Dataset, MultiOutputGp};
use cl1::l1::{Cl1Controller, L1Augmentation, Law, StatePredictor};
use cl1::sim::{Controller, SimSettings, Simulator};
use cl1::{
    ControlAffineSystem, FirstOrderLowPass, LearnedModel, MatchedMean, SquaredExponential,
    Trajectory, Uncertainty,
};
use nalgebra::{DMatrix, DVector};

mod alloc_common;

use alloc_common::allocations_in;

#[test]
fn the_counter_sees_an_allocation() {
    let n = allocations_in(|| {
        let v = std::hint::black_box(vec![1.0f64; 8]);
        drop(v);
    });
    assert_eq!(n, 2, "one allocation and one deallocation");
}

/// Counts the allocator calls of every control call (and of the GP's Jacobian, which the step
/// itself does not need but the certificate's model does, at the same state).
struct Counted {
    inner: Cl1Controller,
    gp: Arc<MultiOutputGp>,
    jacobian: DMatrix<f64>,
    steps: usize,
    allocations: u64,
}

impl Controller for Counted {
    fn reset(&mut self, t0: f64, x0: &DVector<f64>) {
        self.inner.reset(t0, x0);
    }
    fn control(&mut self, t: f64, x: &DVector<f64>, u: &mut DVector<f64>) -> cl1::Result<()> {
        let mut result = Ok(());
        let (inner, gp, jacobian) = (&mut self.inner, &self.gp, &mut self.jacobian);
        self.allocations += allocations_in(|| {
            result = inner.control(t, x, u);
            gp.mean_jacobian(x, jacobian);
        });
        self.steps += 1;
        result
    }
}

struct Case {
    system: Arc<dyn ControlAffineSystem>,
    truth: Arc<dyn Uncertainty>,
    metric: &'static str,
    gp_inputs: Vec<usize>,
    /// `h = Eη` (the bug trap's `directions`), if given.
    directions: Option<DMatrix<f64>>,
    law: Law,
    period: f64,
    start: Vec<f64>,
    error: Vec<f64>,
    velocity: Vec<f64>,
    /// The reference's offset from t = 1 s on.
    jump: Vec<f64>,
}

/// `start + velocity·t`, plus `jump` from `t = 1` on (knots 0.05 s apart, the jump within
/// 10⁻⁴ s), with the input that holds the learned model's trim.
fn reference(case: &Case, model: &LearnedModel) -> Trajectory {
    let n = case.start.len();
    let mut times: Vec<f64> = (0..=20).map(|i| 0.05 * i as f64).collect();
    times.push(1.0001);
    times.extend((1..=20).map(|i| 1.0 + 0.05 * i as f64));
    let states = DMatrix::from_fn(n, times.len(), |r, c| {
        let jump = if c > 20 { case.jump[r] } else { 0.0 };
        case.start[r] + case.velocity[r] * times[c] + jump
    });
    let mut nu = DVector::zeros(case.system.input_dim());
    model
        .mean()
        .unwrap()
        .mean(&DVector::from_column_slice(&case.start), &mut nu);
    let trim = case.system.trim_input() - nu;
    let inputs = DMatrix::from_fn(trim.len(), times.len(), |r, _| trim[r]);
    Trajectory::new(
        times,
        states,
        inputs,
        case.system.angle_coordinates().to_vec(),
    )
    .unwrap()
}

/// Runs `case` for 2 s in closed loop; returns (steps, allocations, capped solves).
fn run(case: &Case) -> (usize, u64, u64) {
    let system = &case.system;
    let (n, m) = (system.state_dim(), system.input_dim());
    let data = Dataset::from_truth(
        system.as_ref(),
        case.truth.as_ref(),
        &system.state_bounds(),
        100,
        0.01,
        1,
    )
    .unwrap();
    let targets = match &case.directions {
        Some(e) => &data.targets * e,
        None => data.targets.clone(),
    };
    let kernel = SquaredExponential::new(0.5, vec![1.0; case.gp_inputs.len()]).unwrap();
    let mut gp = MultiOutputGp::fit(
        &kernel,
        0.01,
        case.gp_inputs.clone(),
        &data.states,
        &targets,
    )
    .unwrap();
    if let Some(e) = &case.directions {
        gp = gp.with_directions(e.clone()).unwrap();
    }
    let gp = Arc::new(gp);
    let model = LearnedModel::with_mean(system.clone(), gp.clone());
    let file: MetricFile = serde_json::from_str(case.metric).unwrap();
    let metric = Arc::new(Metric::from_file(&file).unwrap());
    let ccm = CcmController::new(
        metric,
        model.clone(),
        reference(case, &model),
        GeodesicSettings::default(),
        None,
    )
    .unwrap();
    let mut l1 = L1Augmentation::new(
        StatePredictor::diagonal(10.0, n).unwrap(),
        case.law,
        Box::new(FirstOrderLowPass::new(20.0).unwrap()),
        m,
    )
    .unwrap();
    if let Some(e) = &case.directions {
        l1 = l1.with_directions(e).unwrap();
    }
    let mut counted = Counted {
        inner: Cl1Controller::new(
            ccm,
            Some(l1),
            model,
            case.period,
            Some(system.input_bounds()),
        ),
        gp,
        jacobian: DMatrix::zeros(m, n),
        steps: 0,
        allocations: 0,
    };
    let settings = SimSettings {
        plant_step: case.period,
        control_period: case.period,
        duration: 2.0,
        seed: 0,
        measurement_noise_std: 0.0,
        saturate_inputs: true,
    };
    let mut sim = Simulator::new(system.clone(), Some(case.truth.clone()), settings).unwrap();
    let x0 = DVector::from_iterator(n, case.start.iter().zip(&case.error).map(|(a, e)| a + e));
    sim.run(&x0, &mut counted, &mut ()).unwrap();
    let capped = counted.inner.ccm().geodesic_stats().capped;
    (counted.steps, counted.allocations, capped)
}

fn car(law: Law) -> Case {
    Case {
        system: Arc::new(cl1_systems::DubinsCar::default()),
        truth: Arc::new(cl1_systems::QuadraticDrag::default()),
        metric: include_str!("../../worlds/metrics/dubins_car.json"),
        gp_inputs: vec![3],
        directions: None,
        law,
        period: 1e-3,
        start: vec![0.0, 0.0, 0.0, 1.5],
        error: vec![0.2, -0.2, 0.1, 0.1],
        velocity: vec![1.5, 0.0, 0.0, 0.0],
        jump: vec![0.0, 0.0, 1.5, 0.5],
    }
}

fn assert_no_allocation(label: &str, case: &Case) {
    let (steps, allocations, capped) = run(case);
    eprintln!("{label}: {steps} steps, {allocations} allocator calls, {capped} capped solves");
    assert!(steps >= 2000, "{label}: {steps} steps");
    assert!(
        capped >= 1,
        "{label}: the jump should spend the geodesic's budget at least once"
    );
    assert_eq!(allocations, 0, "{label}: the control step allocated");
    // The counting allocator is sound only without plugin libraries (they free what the host
    // allocates with `System`): nothing in this binary has opened one.
    assert!(
        cl1::plugin::loaded_plugins().is_empty(),
        "{label}: a plugin library was loaded beside the counting allocator"
    );
}

#[test]
fn the_car_step_does_not_allocate() {
    assert_no_allocation("car, piecewise-constant", &car(Law::PiecewiseConstant));
}

#[test]
fn the_car_step_with_the_projection_law_does_not_allocate() {
    let law = Law::Projection {
        rate: 1e4,
        theta_max: 1.0,
        epsilon: 0.1,
    };
    assert_no_allocation("car, projection", &car(law));
}

#[test]
fn the_bug_trap_quadrotor_step_does_not_allocate() {
    let s = std::f64::consts::FRAC_1_SQRT_2;
    let case = Case {
        system: Arc::new(cl1_systems::PlanarQuadrotor::default()),
        truth: Arc::new(cl1_systems::PvtolDragOffset::default()),
        metric: include_str!("../../worlds/metrics/planar_quadrotor_bugtrap.json"),
        gp_inputs: vec![3, 4],
        directions: Some(DMatrix::from_column_slice(2, 1, &[s, s])),
        law: Law::PiecewiseConstant,
        period: 5e-4,
        start: vec![0.0; 6],
        error: vec![0.1, -0.1, 0.05, 0.05, -0.05, 0.0],
        velocity: vec![0.0; 6],
        jump: vec![0.5, -0.5, 0.3, 0.3, -0.3, 0.3],
    };
    assert_no_allocation("bug-trap quadrotor", &case);
}

/// The fixed-rate schedule a robot's loop waits on does not allocate either, in each way of
/// waiting, including a wait that finds the loop behind (skipped periods).
#[test]
fn waiting_for_the_next_period_does_not_allocate() {
    use cl1::pacer::{Pacer, Wait};
    use std::time::Duration;
    let period = Duration::from_micros(500);
    for wait in [
        Wait::Sleep,
        Wait::Spin,
        Wait::SleepThenSpin(Duration::from_micros(100)),
    ] {
        let mut pacer = Pacer::new(period, wait).unwrap();
        let mut skipped = 0;
        let n = allocations_in(|| {
            for k in 0..40 {
                if k == 20 {
                    std::thread::sleep(period * 4);
                }
                skipped += pacer.wait().skipped;
            }
        });
        assert_eq!(n, 0, "{wait:?}: waiting allocated");
        assert!(
            skipped >= 2,
            "{wait:?}: the sleep made the loop skip periods"
        );
    }
    // As in every case here: no plugin library beside the counting allocator.
    assert!(cl1::plugin::loaded_plugins().is_empty());
}
