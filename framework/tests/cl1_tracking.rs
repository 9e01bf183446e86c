//! The CL1-GP controller on the Dubins car under the unmodelled drag `h = (0, −0.1v²)`
//! (seed §4): tracking a straight line at `v = 1.5`, the CCM law alone falls behind, the L1
//! augmentation removes most of the error and estimates `h̃`, and with the GP mean of 25
//! samples in the model the remaining `h̃` (and the estimate) is near zero.

use std::sync::Arc;

use cl1::ccm::{CcmController, GeodesicSettings, analytic_car_metric};
use cl1::gp::{Dataset, MultiOutputGp};
use cl1::l1::{Cl1Controller, L1Augmentation, Law, StatePredictor};
use cl1::sim::{Controller, SimSettings, Simulator};
use cl1::{
    ControlAffineSystem, FirstOrderLowPass, LearnedModel, Result, SquaredExponential, Trajectory,
};
use cl1_systems::{DubinsCar, QuadraticDrag};
use nalgebra::{DMatrix, DVector};

const DT: f64 = 1e-3;

/// A straight line along x at speed 1.5 with the input that holds it on `model`.
fn reference(model: &LearnedModel) -> Trajectory {
    let k = 61;
    let times: Vec<f64> = (0..k).map(|i| 0.1 * i as f64).collect();
    let states = DMatrix::from_fn(4, k, |r, c| match r {
        0 => 1.5 * times[c],
        3 => 1.5,
        _ => 0.0,
    });
    let mut nu = DVector::zeros(2);
    if let Some(m) = model.mean() {
        m.mean(&DVector::from_vec(vec![0.0, 0.0, 0.0, 1.5]), &mut nu);
    }
    // v̇ = a + ν_a = 0 ⇒ a = −ν_a.
    let inputs = DMatrix::from_fn(2, k, |r, _| if r == 1 { -nu[1] } else { 0.0 });
    Trajectory::new(times, states, inputs, vec![2]).unwrap()
}

/// Records the tracking error and the L1 estimate of `h̃_a` at every sample.
struct Probe {
    inner: Cl1Controller,
    reference: Trajectory,
    errors: Vec<f64>,
    estimates: Vec<f64>,
}

impl Controller for Probe {
    fn reset(&mut self, t0: f64, x0: &DVector<f64>) {
        self.inner.reset(t0, x0);
    }
    fn control(&mut self, t: f64, x: &DVector<f64>, u: &mut DVector<f64>) -> Result<()> {
        self.inner.control(t, x, u)?;
        let mut xd = DVector::zeros(4);
        self.reference.state_at(t, &mut xd);
        self.errors.push((x - xd).norm());
        self.estimates
            .push(self.inner.augmentation().map_or(0.0, |l| l.estimate()[1]));
        Ok(())
    }
}

fn run(model: LearnedModel, adaptive: bool) -> Probe {
    let system = model.system().clone();
    let metric = Arc::new(analytic_car_metric(1.0, 0.5, 1.0, (0.5, 3.0)).unwrap());
    let traj = reference(&model);
    let ccm = CcmController::new(
        metric,
        model.clone(),
        traj.clone(),
        GeodesicSettings::default(),
        None,
    )
    .unwrap();
    let l1 = adaptive.then(|| {
        L1Augmentation::new(
            StatePredictor::diagonal(10.0, 4).unwrap(),
            Law::PiecewiseConstant,
            Box::new(FirstOrderLowPass::new(20.0).unwrap()),
            2,
        )
        .unwrap()
    });
    let mut probe = Probe {
        inner: Cl1Controller::new(ccm, l1, model, DT, Some(system.input_bounds())),
        reference: traj,
        errors: vec![],
        estimates: vec![],
    };
    let settings = SimSettings {
        plant_step: DT,
        control_period: DT,
        duration: 6.0,
        seed: 0,
        measurement_noise_std: 0.0,
        saturate_inputs: true,
    };
    let mut sim =
        Simulator::new(system, Some(Arc::new(QuadraticDrag::default())), settings).unwrap();
    sim.run(
        &DVector::from_vec(vec![0.0, 0.0, 0.0, 1.5]),
        &mut probe,
        &mut (),
    )
    .unwrap();
    probe
}

fn steady_max(v: &[f64]) -> f64 {
    v[v.len() / 2..].iter().copied().fold(0.0, f64::max)
}

#[test]
fn l1_removes_most_of_the_drag_induced_error_and_learning_removes_the_rest() {
    let car: Arc<dyn ControlAffineSystem> = Arc::new(DubinsCar::default());
    let nominal = LearnedModel::nominal(car.clone());
    let ccm = run(nominal.clone(), false);
    let cl1 = run(nominal, true);
    let data = Dataset::from_truth(
        car.as_ref(),
        &QuadraticDrag::default(),
        &car.state_bounds(),
        25,
        0.01,
        3,
    )
    .unwrap();
    let gp = MultiOutputGp::fit(
        &SquaredExponential::new(0.5, vec![1.0]).unwrap(),
        0.01,
        vec![3],
        &data.states,
        &data.targets,
    )
    .unwrap();
    let cl1_gp = run(LearnedModel::with_mean(car, Arc::new(gp)), true);

    let (e_ccm, e_cl1, e_gp) = (
        steady_max(&ccm.errors),
        steady_max(&cl1.errors),
        steady_max(&cl1_gp.errors),
    );
    eprintln!("steady-state max ‖x − x_d‖: ccm {e_ccm:.4}, cl1 {e_cl1:.4}, cl1_gp {e_gp:.4}");
    assert!(
        e_ccm > 0.02,
        "the drag must push the CCM-only tracker off the plan ({e_ccm})"
    );
    assert!(
        e_cl1 < 0.2 * e_ccm,
        "L1 removes most of the error: {e_cl1} vs {e_ccm}"
    );
    assert!(
        e_gp < 0.2 * e_ccm,
        "with the learned mean: {e_gp} vs {e_ccm}"
    );
    // The estimate converges to h̃_a = −0.1 v² ≈ −0.225 without learning, and near 0 with it.
    let last = |v: &[f64]| v[v.len() - 1];
    assert!(
        (last(&cl1.estimates) + 0.225).abs() < 0.02,
        "μ̂_a = {}",
        last(&cl1.estimates)
    );
    assert!(
        last(&cl1_gp.estimates).abs() < 0.02,
        "μ̂_a with the GP = {}",
        last(&cl1_gp.estimates)
    );
}
