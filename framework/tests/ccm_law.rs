//! The CCM law's pieces (theory.md §4.7–4.8): the min-norm feedback meets `Ė ≤ −2λE` to first
//! order, the bounded QP respects the input bounds and reports its status, the feedback
//! bound of §4.8 dominates sampled feedbacks, and metric files round-trip.

use std::f64::consts::PI;
use std::sync::Arc;

use cl1::ccm::{
    CcmLaw, GeodesicSettings, GeodesicSolver, Grid, Metric, QpStatus, analytic_car_metric,
    feedback_gain_bound,
};
use cl1::numerics::Bounds;
use cl1::{ControlAffineSystem, LearnedModel};
use cl1_systems::DubinsCar;
use nalgebra::DVector;
use rand::rngs::StdRng;
use rand::{RngExt, SeedableRng};

fn setup() -> (Arc<dyn ControlAffineSystem>, Metric) {
    (
        Arc::new(DubinsCar::default()),
        analytic_car_metric(1.0, 0.5, 1.0, (0.5, 3.0)).unwrap(),
    )
}

#[test]
fn min_norm_feedback_makes_the_energy_decay_at_rate_2_lambda() {
    let (car, metric) = setup();
    let model = LearnedModel::nominal(car.clone());
    let mut law = CcmLaw::new(model, metric.lambda());
    let mut geo = GeodesicSolver::new(
        &metric,
        &[2],
        GeodesicSettings {
            degree: 6,
            gradient_tolerance: 1e-10,
            ..Default::default()
        },
    );
    let mut rng = StdRng::seed_from_u64(2);
    let mut active = 0;
    for _ in 0..20 {
        let xd = DVector::from_vec(vec![
            0.0,
            0.0,
            rng.random_range(-PI..PI),
            rng.random_range(1.2..1.8),
        ]);
        let x = &xd + DVector::from_fn(4, |_, _| rng.random_range(-0.2..0.2));
        let u_d = DVector::from_vec(vec![
            rng.random_range(-1.0..1.0),
            rng.random_range(-1.0..1.0),
        ]);
        geo.reset();
        geo.solve(&metric, xd.as_slice(), x.as_slice());
        let e0 = geo.energy();
        let mut k = DVector::zeros(2);
        law.min_norm(&geo, &x, &xd, &u_d, &mut k);
        if law.last_a() > 0.0 {
            active += 1;
        }
        // Ė by a forward step of both the plant (u_d + k) and the reference (u_d).
        let h = 1e-6;
        let (mut dx, mut dxd) = (DVector::zeros(4), DVector::zeros(4));
        car.dynamics(&x, &(&u_d + &k), &mut dx);
        car.dynamics(&xd, &u_d, &mut dxd);
        let (x1, xd1) = (&x + h * dx, &xd + h * dxd);
        geo.solve(&metric, xd1.as_slice(), x1.as_slice());
        let rate = (geo.energy() - e0) / h;
        assert!(
            rate <= -2.0 * metric.lambda() * e0 + 1e-3 * e0,
            "Ė = {rate:.4e} > −2λE = {:.4e}",
            -2.0 * e0
        );
    }
    assert!(active > 0, "some samples must need feedback");
}

#[test]
fn bounded_qp_respects_the_input_bounds_and_reports_its_status() {
    let (car, metric) = setup();
    let mut law = CcmLaw::new(LearnedModel::nominal(car.clone()), metric.lambda());
    let mut geo = GeodesicSolver::new(&metric, &[2], GeodesicSettings::default());
    let xd = DVector::from_vec(vec![0.0, 0.0, 0.0, 1.5]);
    let x = DVector::from_vec(vec![0.0, 0.6, 0.3, 1.5]);
    let u_d = DVector::zeros(2);
    geo.solve(&metric, xd.as_slice(), x.as_slice());
    let mut k_free = DVector::zeros(2);
    law.min_norm(&geo, &x, &xd, &u_d, &mut k_free);
    assert!(
        k_free.amax() > 0.5,
        "the test needs a large feedback: {k_free}"
    );
    // Loose bounds: the closed form is kept.
    let loose = Bounds::from_slices(&[-100.0, -100.0], &[100.0, 100.0]).unwrap();
    let mut k = DVector::zeros(2);
    assert_eq!(
        law.bounded(&geo, &x, &xd, &u_d, &loose, &mut k),
        QpStatus::ClosedForm
    );
    assert!((&k - &k_free).amax() < 1e-12);
    // Bounds that cut one component but leave the decrease feasible: the QP solves.
    let cut = k_free.amax() * 0.6;
    let j = k_free.iamax();
    let mut lo = vec![-100.0, -100.0];
    let mut hi = vec![100.0, 100.0];
    if k_free[j] > 0.0 {
        hi[j] = cut
    } else {
        lo[j] = -cut
    }
    let bounds = Bounds::from_slices(&lo, &hi).unwrap();
    let status = law.bounded(&geo, &x, &xd, &u_d, &bounds, &mut k);
    assert_eq!(status, QpStatus::Solved);
    assert!(bounds.contains(&(&u_d + &k)), "{k}");
    assert!(
        k.norm() >= k_free.norm() - 1e-6,
        "the QP cannot beat the unconstrained minimum"
    );
    // Bounds too tight for the decrease: infeasible, clamped.
    let tight = Bounds::from_slices(&[-1e-3, -1e-3], &[1e-3, 1e-3]).unwrap();
    assert_eq!(
        law.bounded(&geo, &x, &xd, &u_d, &tight, &mut k),
        QpStatus::Infeasible
    );
    assert!(tight.contains(&k));
}

#[test]
fn feedback_bound_dominates_sampled_feedbacks() {
    let (car, metric) = setup();
    let model = LearnedModel::nominal(car.clone());
    let domain = Bounds::from_slices(&[0.0, 0.0, -PI, 1.0], &[0.0, 0.0, PI, 2.0]).unwrap();
    let gain = feedback_gain_bound(
        &metric,
        &model,
        &Grid::new(&domain, &[1, 1, 37, 11]).unwrap(),
    )
    .unwrap();
    assert!(gain.is_finite() && gain > 0.0, "{gain}");
    let mut law = CcmLaw::new(model, metric.lambda());
    let mut geo = GeodesicSolver::new(&metric, &[2], GeodesicSettings::default());
    let mut rng = StdRng::seed_from_u64(9);
    let mut worst: f64 = 0.0;
    for _ in 0..300 {
        let xd = DVector::from_vec(vec![
            0.0,
            0.0,
            rng.random_range(-PI..PI),
            rng.random_range(1.2..1.8),
        ]);
        let x = &xd + DVector::from_fn(4, |_, _| rng.random_range(-0.05..0.05));
        geo.reset();
        geo.solve(&metric, xd.as_slice(), x.as_slice());
        let mut k = DVector::zeros(2);
        law.min_norm(&geo, &x, &xd, &DVector::zeros(2), &mut k);
        worst = worst.max(k.norm() / geo.energy().sqrt());
    }
    let sampled = cl1::ccm::sampled_feedback_bound(
        &metric,
        &LearnedModel::nominal(car.clone()),
        &domain,
        0.05,
        300,
        9,
    );
    eprintln!("‖k‖/d: sampled max {worst:.3} (library {sampled:.3}), bound {gain:.3}");
    assert!(sampled > 0.5 * worst && sampled <= gain * 1.05, "{sampled}");
    assert!(
        worst <= gain * 1.05,
        "sampled ‖k‖/d = {worst} exceeds the bound {gain}"
    );
}

#[test]
fn metric_files_round_trip() {
    let (_, metric) = setup();
    let dir = std::env::temp_dir().join(format!("cl1-metric-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("m.json");
    metric
        .save(&path, Some(serde_json::json!({"note": "test"})))
        .unwrap();
    let (back, file) = Metric::load(&path).unwrap();
    assert_eq!(back, metric);
    assert_eq!(file.synthesis.unwrap()["note"], "test");
    std::fs::remove_dir_all(&dir).unwrap();
}
