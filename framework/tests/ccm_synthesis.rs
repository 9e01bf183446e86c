//! Synthesis and verification of contraction metrics (theory.md §4.3–4.4): the analytic car
//! metric passes verification (oracle), a synthesised car metric passes too, a deliberately
//! broken metric fails, infeasibility is a status, and the quadrotor SDP solves.

use std::f64::consts::PI;

use cl1::ccm::{
    Basis, SynthesisSettings, SynthesisStatus, VerifySettings, analytic_car_metric, synthesize,
    verify,
};
use cl1::numerics::Bounds;
use cl1_systems::{DubinsCar, PlanarQuadrotor};

fn car_box(v: (f64, f64)) -> Bounds {
    let inf = f64::INFINITY;
    Bounds::from_slices(&[-inf, -inf, -PI, v.0], &[inf, inf, PI, v.1]).unwrap()
}

#[test]
fn analytic_car_metric_passes_verification() {
    let car = DubinsCar::default();
    let metric = analytic_car_metric(1.0, 0.5, 1.0, (1.0, 2.0)).unwrap();
    let report = verify(&car, &metric, &VerifySettings::uniform(&metric, 41, 500)).unwrap();
    assert!(report.passed, "{report:?}");
    // B⊥ᵀ(…)B⊥ = −2κ I exactly (theory.md §4.4).
    assert!((report.worst_c1 + 1.0).abs() < 1e-9, "{}", report.worst_c1);
    assert!(report.killing_residual < 1e-12);
    assert!(report.w_min >= 0.25 - 1e-12 && report.w_max <= 4.0 + 1e-12);
}

#[test]
fn a_metric_claiming_a_faster_rate_fails_verification() {
    // The analytic metric contracts at λ + κ = 1.5 at best; claiming λ = 2 must fail C1.
    let car = DubinsCar::default();
    let good = analytic_car_metric(1.0, 0.5, 1.0, (1.0, 2.0)).unwrap();
    let file = good.to_file(None);
    let mut bad = file.clone();
    bad.lambda = 2.0;
    let bad = cl1::ccm::Metric::from_file(&bad).unwrap();
    let report = verify(&car, &bad, &VerifySettings::uniform(&bad, 11, 0)).unwrap();
    assert!(!report.passed);
    assert!((report.worst_c1 - 1.0).abs() < 1e-9, "{}", report.worst_c1);
}

#[test]
fn synthesised_car_metric_passes_verification() {
    let car = DubinsCar::default();
    let domain = car_box((0.5, 3.0));
    let basis = Basis::CarTrig {
        heading: 2,
        speed: 3,
    };
    let settings = SynthesisSettings {
        lambda: 1.0,
        epsilon: 0.05,
        condition_cap: None,
        points: SynthesisSettings::default_points(&basis, &domain, 13, 3),
        max_iterations: 200,
        regularization: 0.0,
    };
    let s = synthesize(&car, &basis, &domain, &settings).unwrap();
    eprintln!(
        "car: {} samples, {} variables, {:.2} s, {}, bounds {:?}",
        s.samples,
        s.variables,
        s.seconds,
        s.solver_status,
        s.metric.as_ref().map(|m| m.w_bounds())
    );
    assert_eq!(s.status, SynthesisStatus::Solved, "{}", s.solver_status);
    let metric = s.metric.unwrap();
    let report = verify(
        &car,
        &metric,
        &VerifySettings::denser_than(&settings.points, 4, 1000),
    )
    .unwrap();
    eprintln!("{report:?}");
    assert!(report.passed, "{:?}", report.failures);
}

#[test]
fn infeasible_sdp_is_a_status_not_an_error() {
    // A constant metric cannot contract the car over the full heading range (theory.md §4.4).
    let car = DubinsCar::default();
    let domain = car_box((1.0, 2.0));
    let basis = Basis::Constant;
    let settings = SynthesisSettings {
        lambda: 1.0,
        epsilon: 0.05,
        condition_cap: Some(1e4),
        points: vec![1, 1, 9, 3],
        max_iterations: 200,
        regularization: 0.0,
    };
    let s = synthesize(&car, &basis, &domain, &settings).unwrap();
    assert_eq!(s.status, SynthesisStatus::Infeasible, "{}", s.solver_status);
    assert!(s.metric.is_none());
}

#[test]
fn quadrotor_metric_synthesises_and_passes_verification() {
    let quad = PlanarQuadrotor::default();
    let inf = f64::INFINITY;
    let domain = Bounds::from_slices(
        &[-inf, -inf, -PI / 3.0, -2.5, -1.5, -PI / 2.0],
        &[inf, inf, PI / 3.0, 2.5, 1.5, PI / 2.0],
    )
    .unwrap();
    let basis = Basis::Polynomial {
        coordinates: vec![2, 3],
        degree: 4,
    };
    // ε is large because C1's entries scale with w̄·g (w̄ ~ 500, g = 9.81): a relative margin
    // of ~1e-3 is what keeps C1 negative between the 9 × 9 samples of (φ, v_x).
    let settings = SynthesisSettings {
        lambda: 0.8,
        epsilon: 5.0,
        condition_cap: None,
        points: SynthesisSettings::default_points(&basis, &domain, 9, 2),
        max_iterations: 200,
        regularization: 0.01,
    };
    let s = synthesize(&quad, &basis, &domain, &settings).unwrap();
    eprintln!(
        "quad: {} samples, {} variables, {:.2} s, {} iters, {}, bounds {:?}",
        s.samples,
        s.variables,
        s.seconds,
        s.iterations,
        s.solver_status,
        s.metric.as_ref().map(|m| m.w_bounds())
    );
    assert_eq!(s.status, SynthesisStatus::Solved, "{}", s.solver_status);
    let metric = s.metric.unwrap();
    let report = verify(
        &quad,
        &metric,
        &VerifySettings::denser_than(&settings.points, 3, 500),
    )
    .unwrap();
    eprintln!("{report:?}");
    assert!(report.passed, "{:?}", report.failures);
}

#[test]
fn lambda_search_finds_the_largest_feasible_rate_under_a_condition_cap() {
    let car = DubinsCar::default();
    let domain = car_box((1.0, 2.0));
    let basis = Basis::CarTrig {
        heading: 2,
        speed: 3,
    };
    let settings = SynthesisSettings {
        lambda: 1.0,
        epsilon: 0.05,
        condition_cap: Some(20.0),
        points: SynthesisSettings::default_points(&basis, &domain, 9, 3),
        max_iterations: 200,
        regularization: 0.0,
    };
    let (best, trials) =
        cl1::ccm::search_lambda(&car, &basis, &domain, &settings, (0.2, 4.0), 5).unwrap();
    let best = best.expect("feasible at λ = 0.2");
    let found = best.settings.lambda;
    eprintln!("{trials:?}");
    assert!(
        trials
            .iter()
            .any(|t| t.status == SynthesisStatus::Infeasible),
        "the cap must bind somewhere in the range"
    );
    // Every trial above the found λ is infeasible, every trial at or below it feasible.
    for t in &trials {
        assert_eq!(
            t.status == SynthesisStatus::Solved,
            t.lambda <= found,
            "{t:?} vs {found}"
        );
    }
    assert!(found > 0.2 && found < 4.0);
    let report = verify(
        &car,
        best.metric.as_ref().unwrap(),
        &VerifySettings::denser_than(&settings.points, 4, 200),
    )
    .unwrap();
    assert!(report.worst_c1 < 0.0, "{:?}", report.failures);
}
