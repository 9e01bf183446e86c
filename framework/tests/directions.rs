//! Uncertainty directions `h = Eη` (a quadrotor's drag and thrust offset act along the
//! thrust axis, split evenly over the rotors): the GP models `η` and its mean lies in
//! `span E`, the L1 input is projected onto `span E`, and the certificate's input constants
//! are taken along `E`.

use std::sync::Arc;

use approx::assert_relative_eq;
use cl1::ccm::{Metric, MetricFile};
use cl1::certify::sampled_model_constants;
use cl1::gp::{Dataset, MultiOutputGp};
use cl1::l1::{L1Augmentation, Law, StatePredictor};
use cl1::numerics::central_jacobian;
use cl1::{ControlAffineSystem, FirstOrderLowPass, LearnedModel, MatchedMean, SquaredExponential};
use cl1_systems::{PlanarQuadrotor, PlanarQuadrotorParams, PvtolDragOffset, PvtolDragOffsetParams};
use nalgebra::{DMatrix, DVector};

fn thrust_axis() -> DMatrix<f64> {
    DMatrix::from_column_slice(2, 1, &[1.0, 1.0]) / 2f64.sqrt()
}

fn quad() -> Arc<dyn ControlAffineSystem> {
    Arc::new(PlanarQuadrotor::new(PlanarQuadrotorParams::default()).unwrap())
}

fn gp_along_thrust_axis(system: &dyn ControlAffineSystem) -> MultiOutputGp {
    let truth = PvtolDragOffset::new(PvtolDragOffsetParams::default()).unwrap();
    let data = Dataset::from_truth(system, &truth, &system.state_bounds(), 60, 0.01, 3).unwrap();
    let e = thrust_axis();
    let eta = &data.targets * &e;
    let kernel = SquaredExponential::new(0.5, vec![1.0, 1.0]).unwrap();
    MultiOutputGp::fit(&kernel, 0.01, vec![3, 4], &data.states, &eta)
        .unwrap()
        .with_directions(e)
        .unwrap()
}

#[test]
fn the_gp_mean_lies_along_the_directions_and_its_jacobian_matches_finite_differences() {
    let system = quad();
    let gp = gp_along_thrust_axis(system.as_ref());
    assert_eq!(gp.outputs().len(), 1);
    assert_eq!(gp.input_dim(), 2);
    let x = DVector::from_vec(vec![0.3, -0.2, 0.1, 0.7, -0.4, 0.2]);
    let mut nu = DVector::zeros(2);
    gp.mean(&x, &mut nu);
    assert_relative_eq!(nu[0], nu[1], epsilon = 1e-14);
    // ν matches the truth (h₁ = h₂ = ½(−0.1(v_x² + v_z²) + c_T)) to the GP's accuracy.
    let truth = PvtolDragOffset::new(PvtolDragOffsetParams::default()).unwrap();
    let mut h = DVector::zeros(2);
    cl1::Uncertainty::h(&truth, &x, &mut h);
    assert!((&nu - &h).norm() < 0.05, "ν = {nu}, h = {h}");
    let mut j = DMatrix::zeros(2, 6);
    gp.mean_jacobian(&x, &mut j);
    let mut fd = DMatrix::zeros(2, 6);
    central_jacobian(2, &x, &mut fd, |x, out| gp.mean(x, out));
    assert_relative_eq!(j, fd, epsilon = 1e-6);
}

#[test]
fn non_orthonormal_directions_are_refused() {
    let system = quad();
    let truth = PvtolDragOffset::new(PvtolDragOffsetParams::default()).unwrap();
    let data =
        Dataset::from_truth(system.as_ref(), &truth, &system.state_bounds(), 5, 0.01, 1).unwrap();
    let kernel = SquaredExponential::new(0.5, vec![1.0, 1.0]).unwrap();
    let gp = MultiOutputGp::fit(
        &kernel,
        0.01,
        vec![3, 4],
        &data.states,
        &data.targets.columns(0, 1).into_owned(),
    )
    .unwrap();
    assert!(
        gp.with_directions(DMatrix::from_column_slice(2, 1, &[1.0, 1.0]))
            .is_err()
    );
}

#[test]
fn the_adaptive_input_is_projected_onto_the_directions() {
    let system = quad();
    let model = LearnedModel::nominal(system.clone());
    let mut l1 = L1Augmentation::new(
        StatePredictor::diagonal(10.0, 6).unwrap(),
        Law::PiecewiseConstant,
        Box::new(FirstOrderLowPass::new(50.0).unwrap()),
        2,
    )
    .unwrap()
    .with_directions(&thrust_axis())
    .unwrap();
    let x0 = DVector::from_vec(vec![0.0, 0.0, 0.05, 0.2, -0.1, 0.3]);
    l1.reset(&x0);
    // A differential (pitching) prediction error and a collective one: u_a keeps only the
    // collective part, so u_a,1 = u_a,2 after every step, and it is not zero.
    let u = DVector::from_vec(vec![2.0, 2.6]);
    let dt = 1e-3;
    let mut x = x0.clone();
    for _ in 0..20 {
        l1.propagate(&x, &u, &model, dt);
        x[5] += 0.01;
        x[4] -= 0.002;
        let ua = l1.adapt(&x, &model, dt).clone();
        assert_relative_eq!(ua[0], ua[1], epsilon = 1e-12);
    }
    assert!(l1.adapt(&x, &model, dt).norm() > 1e-6);
}

#[test]
fn the_certificate_constants_along_the_thrust_axis_drop_the_92_gain_of_b() {
    let system = quad();
    let text = std::fs::read_to_string(
        std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../worlds/metrics/planar_quadrotor.json"),
    )
    .unwrap();
    let file: MetricFile = serde_json::from_str(&text).unwrap();
    let metric = Metric::from_file(&file).unwrap();
    let model = LearnedModel::nominal(system.clone());
    let set = {
        let mut b = system.state_bounds();
        for i in 0..2 {
            b.lower[i] = -1.0;
            b.upper[i] = 1.0;
        }
        b
    };
    let full = sampled_model_constants(&metric, &model, &set, &[3, 4], None, 500, 1).unwrap();
    let e = thrust_axis();
    let along = sampled_model_constants(&metric, &model, &set, &[3, 4], Some(&e), 500, 1).unwrap();
    // ‖B‖ = √2 l/J ≈ 92.3 in general, ‖BE‖ = √2/m ≈ 2.91 along the thrust axis.
    let (m, j, l) = (0.486, 0.00383, 0.25);
    assert_relative_eq!(full.b_norm, 2f64.sqrt() * l / j, max_relative = 1e-9);
    assert_relative_eq!(along.b_norm, 2f64.sqrt() / m, max_relative = 1e-9);
    // ‖EᵀB†‖‖BE‖ = (m/√2)(√2/m) = 1: the law's error factor is exact along E.
    assert_relative_eq!(along.b_pinv * along.b_norm, 1.0, max_relative = 1e-9);
    assert!(
        along.theta_b < 0.5 * full.theta_b,
        "{} vs {}",
        along.theta_b,
        full.theta_b
    );
    assert_relative_eq!(along.input_b_dir_norm, 2f64.sqrt() / m, max_relative = 1e-9);
}
