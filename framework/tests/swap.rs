//! Swapping a new GP and its certificate into a running CL1 controller is one call that
//! never retunes: the same ω and law are required, the projection radius follows the new
//! bound, and a mismatch changes nothing.

mod tube_common;

use std::sync::Arc;

use cl1::ccm::{CcmController, GeodesicSettings, analytic_car_metric};
use cl1::certify::{LawRequest, TubeCertificate, TubeRequest, design, recertify};
use cl1::gp::{Dataset, MultiOutputGp};
use cl1::l1::{Cl1Controller, L1Augmentation, Law, StatePredictor};
use cl1::{ControlAffineSystem, FirstOrderLowPass, LearnedModel, SquaredExponential, Trajectory};
use cl1_systems::{DubinsCar, QuadraticDrag};
use nalgebra::DMatrix;
use tube_common::car_like_constants as constants;

/// The prior design (projection law) and a re-certification with a 10× smaller bound.
fn certificates(omega: Option<f64>) -> (TubeCertificate, TubeCertificate) {
    let request = TubeRequest {
        initial_error: 0.05,
        epsilon: 0.3,
        rho_a: 0.2,
        bandwidth: omega,
        law: LawRequest::Projection {
            rate: None,
            epsilon_theta: 0.1,
            a_s: 10.0,
        },
    };
    let prior = design(&request, &mut constants(0.6)).unwrap();
    let learned = recertify(prior.omega, &prior.law, 0.05, 10.0, &mut constants(0.06)).unwrap();
    let c = |s| TubeCertificate::new(s, 0.01, &[0.0, 1.0], String::new(), String::new()).unwrap();
    (c(prior), c(learned))
}

fn controller(prior: &TubeCertificate) -> (Cl1Controller, Arc<dyn ControlAffineSystem>) {
    let system: Arc<dyn ControlAffineSystem> = Arc::new(DubinsCar::default());
    let model = LearnedModel::nominal(system.clone());
    let metric = Arc::new(analytic_car_metric(1.0, 0.5, 1.0, (0.5, 3.0)).unwrap());
    let reference = Trajectory::new(
        vec![0.0, 1.0],
        DMatrix::from_column_slice(4, 2, &[0.0, 0.0, 0.0, 1.5, 1.5, 0.0, 0.0, 1.5]),
        DMatrix::zeros(2, 2),
        vec![2],
    )
    .unwrap();
    let ccm = CcmController::new(
        metric,
        model.clone(),
        reference,
        GeodesicSettings::default(),
        None,
    )
    .unwrap();
    let cl1::certify::LawParameters::Projection { rate, .. } = prior.solution.law else {
        panic!("a projection-law certificate");
    };
    let l1 = L1Augmentation::new(
        StatePredictor::diagonal(10.0, 4).unwrap(),
        Law::Projection {
            rate,
            theta_max: prior.solution.derived.theta_max,
            epsilon: 0.1,
        },
        Box::new(FirstOrderLowPass::new(prior.solution.omega).unwrap()),
        2,
    )
    .unwrap();
    (Cl1Controller::new(ccm, Some(l1), model, 1e-3, None), system)
}

fn gp_model(system: &Arc<dyn ControlAffineSystem>) -> LearnedModel {
    let drag = QuadraticDrag::default();
    let data =
        Dataset::from_truth(system.as_ref(), &drag, &system.state_bounds(), 25, 0.01, 1).unwrap();
    let k = SquaredExponential::new(0.5, vec![1.0]).unwrap();
    let gp = MultiOutputGp::fit(&k, 0.01, vec![3], &data.states, &data.targets).unwrap();
    LearnedModel::with_mean(system.clone(), Arc::new(gp))
}

fn theta_max(c: &Cl1Controller) -> f64 {
    match c.augmentation().unwrap().law() {
        Law::Projection { theta_max, .. } => theta_max,
        Law::PiecewiseConstant => panic!("projection law expected"),
    }
}

#[test]
fn a_matching_certificate_swaps_the_model_and_the_projection_radius_together() {
    let (prior, learned) = certificates(None);
    let (mut c, system) = controller(&prior);
    assert!(c.model().mean().is_none());
    let before = theta_max(&c);
    c.swap(gp_model(&system), &learned).unwrap();
    assert!(c.model().mean().is_some(), "the CCM law sees the GP mean");
    let after = theta_max(&c);
    assert!(
        after < before,
        "θ_max follows the smaller bound: {after} vs {before}"
    );
    assert!((after - learned.solution.derived.theta_max).abs() < 1e-12);
    assert_eq!(
        c.augmentation().unwrap().filter_bandwidth(),
        prior.solution.omega,
        "ω unchanged"
    );
}

#[test]
fn a_certificate_for_another_bandwidth_is_refused_and_nothing_changes() {
    let (prior, _) = certificates(None);
    let (other, _) = certificates(Some(2.0 * prior.solution.omega));
    let (mut c, system) = controller(&prior);
    let before = theta_max(&c);
    let err = c.swap(gp_model(&system), &other).unwrap_err().to_string();
    assert!(err.contains("never retunes"), "{err}");
    assert!(c.model().mean().is_none(), "the model was not swapped");
    assert_eq!(theta_max(&c), before);
}
