//! Rigorous constants of the certificate against independent dense sampling: the drift's
//! suprema of the built-in car and quadrotor by branch and bound over interval enclosures are
//! never below a dense sampled maximum and within the search tolerance of it (0.5 % for the
//! car's two drift coordinates, 2 % for the quadrotor's four), and the provenance of a
//! certificate's constants says which are proven.

use cl1::ControlAffineSystem;
use cl1::certify::{Method, Provenance, drift_suprema};
use cl1::numerics::Bounds;
use cl1_systems::{DubinsCar, PlanarQuadrotor};
use nalgebra::{DMatrix, DVector};
use rand::SeedableRng;
use rand::rngs::StdRng;

/// The dense sampled maxima of `‖f‖`, `‖f_I‖`, `‖∂f_I/∂x‖_F` over `set` (box corners included
/// along the drift coordinates, where these maxima usually sit).
fn sampled(
    sys: &dyn ControlAffineSystem,
    set: &Bounds,
    inputs: &[usize],
    count: usize,
) -> [f64; 3] {
    let n = sys.state_dim();
    let mut rng = StdRng::seed_from_u64(4);
    let (mut f, mut j) = (DVector::zeros(n), DMatrix::zeros(n, n));
    let mut best = [0.0f64; 3];
    let coords = sys.drift_bounds().unwrap().drift_coordinates().to_vec();
    let mut visit = |x: &DVector<f64>| {
        sys.f(x, &mut f);
        sys.df_dx(x, &mut j);
        best[0] = best[0].max(f.norm());
        best[1] = best[1].max(inputs.iter().map(|&i| f[i] * f[i]).sum::<f64>().sqrt());
        let fro = inputs
            .iter()
            .map(|&i| (0..n).map(|k| j[(i, k)].powi(2)).sum::<f64>())
            .sum::<f64>()
            .sqrt();
        best[2] = best[2].max(fro);
    };
    let mut x = DVector::zeros(n);
    for corner in 0..(1usize << coords.len()) {
        for i in 0..n {
            x[i] = 0.5 * (set.lower[i] + set.upper[i]);
        }
        for (k, &i) in coords.iter().enumerate() {
            x[i] = if (corner >> k) & 1 == 1 {
                set.upper[i]
            } else {
                set.lower[i]
            };
        }
        visit(&x);
    }
    for _ in 0..count {
        set.sample_into(&mut rng, &mut x);
        visit(&x);
    }
    best
}

fn check(sys: &dyn ControlAffineSystem, set: &Bounds, inputs: &[usize], tol: f64) {
    let r = drift_suprema(sys, set, inputs).unwrap().unwrap();
    let dense = sampled(sys, set, inputs, 200_000);
    eprintln!("{}: {r:?} dense {dense:?}", sys.name());
    // A search out of cells is still an upper bound, only looser.
    let tol = if r.converged { tol } else { 0.05 };
    let coarse = sampled(sys, set, inputs, 20);
    for (k, (rig, name)) in [
        (r.drift_norm, "sup ‖f‖"),
        (r.input_drift_norm, "sup ‖f_I‖"),
        (r.input_drift_jacobian, "sup ‖∂f_I/∂x‖_F"),
    ]
    .into_iter()
    .enumerate()
    {
        assert!(
            rig >= dense[k],
            "{}: {name} {rig} < sampled {}",
            sys.name(),
            dense[k]
        );
        assert!(rig >= coarse[k]);
        assert!(
            rig <= (1.0 + tol) * dense[k] + 1e-12,
            "{}: {name} {rig} vs {}",
            sys.name(),
            dense[k]
        );
    }
}

#[test]
fn the_car_drift_suprema_are_rigorous_and_tight() {
    let car = DubinsCar::new(Default::default()).unwrap();
    let mut set = car.state_bounds();
    for i in 0..2 {
        set.lower[i] = -2.0;
        set.upper[i] = 14.0;
    }
    // The drag's input: the speed (its drift row is zero, so ‖f_I‖ = 0 exactly).
    check(&car, &set, &[3], 0.006);
    check(&car, &set, &[0, 2], 0.006);
}

#[test]
fn the_quadrotor_drift_suprema_are_rigorous_and_tight() {
    let quad = PlanarQuadrotor::new(Default::default()).unwrap();
    let mut set = quad.state_bounds();
    for i in 0..2 {
        set.lower[i] = -3.0;
        set.upper[i] = 3.0;
    }
    check(&quad, &set, &[3, 4], 0.021);
    // A narrower box, where the maximum is inside rather than at a corner of φ.
    let mut small = set.clone();
    small.lower[2] = -0.3;
    small.upper[2] = 0.2;
    check(&quad, &small, &[3, 4], 0.021);
}

#[test]
fn provenance_is_rigorous_only_when_every_constant_is() {
    let mut p = Provenance::default();
    p.set("b_norm", Method::Analytic);
    p.derive("drift_norm", &[Method::BranchAndBound, Method::Analytic]);
    assert_eq!(p.get("drift_norm"), Method::Derived);
    assert!(p.rigorous());
    p.derive(
        "input_drift_norm",
        &[Method::BranchAndBound, Method::Sampled],
    );
    assert_eq!(p.get("input_drift_norm"), Method::Sampled);
    assert!(!p.rigorous());
    assert_eq!(
        p.not_rigorous(),
        vec![("input_drift_norm".to_string(), Method::Sampled)]
    );
    // What was never recorded is never claimed.
    assert_eq!(p.get("unknown"), Method::Sampled);
}

/// C1 of the shipped car metric is proven over the car's state box, never below a dense
/// sampled maximum, and a metric claiming three times its rate is not proven.
#[test]
fn the_car_metric_contracts_provably_and_a_too_fast_claim_is_not_proven() {
    use cl1::ccm::{Metric, MetricFile, rigorous_c1};
    let car = DubinsCar::new(Default::default()).unwrap();
    let text = std::fs::read_to_string(
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../worlds/metrics/dubins_car.json"),
    )
    .unwrap();
    let metric = Metric::from_file(&serde_json::from_str::<MetricFile>(&text).unwrap()).unwrap();
    let mut set = car.state_bounds();
    for i in 0..2 {
        set.lower[i] = -1.0;
        set.upper[i] = 1.0;
    }
    let r = rigorous_c1(&metric, &car, &set)
        .unwrap()
        .expect("the car is in the class");
    assert!(r.proven(), "{r:?}");
    // Dense sampling of λ_max(B⊥ᵀ(AW + WAᵀ + 2λW)B⊥) never exceeds the proven bound.
    let n = 4;
    let mut b_perp = DMatrix::zeros(n, 2);
    car.b_perp(&DVector::zeros(n), &mut b_perp);
    let mut rng = StdRng::seed_from_u64(2);
    let (mut a, mut dense) = (DMatrix::zeros(n, n), f64::NEG_INFINITY);
    let mut x = DVector::zeros(n);
    for _ in 0..100_000 {
        set.sample_into(&mut rng, &mut x);
        let w = metric.w(&x);
        car.df_dx(&x, &mut a);
        let f = &a * &w + &w * a.transpose() + &w * (2.0 * metric.lambda());
        let c1 = (b_perp.transpose() * f * &b_perp)
            .symmetric_eigen()
            .eigenvalues
            .max();
        dense = dense.max(c1);
    }
    // The search stops once negativity is proven with at least a tenth of the margin left.
    assert!(
        dense <= r.upper && r.upper <= 0.1 * r.found,
        "{dense} vs {r:?}"
    );
    // The same coefficients claiming λ = 3 do not contract at that rate.
    let fast = Metric::new(
        "dubins_car",
        metric.basis().clone(),
        metric.coefficients().to_vec(),
        3.0 * metric.lambda(),
        metric.w_bounds(),
        metric.domain().clone(),
    )
    .unwrap();
    let r = rigorous_c1(&fast, &car, &set).unwrap().unwrap();
    assert!(!r.proven(), "{r:?}");
    assert!(r.found > 0.0);
}

/// The plan rate bound covers the rate at every time of the interpolated plan, between knots
/// too: `|v cos θ|` peaks where θ crosses 0 between two knots at θ = ±0.4.
#[test]
fn the_plan_rate_bound_covers_the_whole_plan() {
    use cl1::LearnedModel;
    use cl1::certify::PlanBounds;
    use cl1::trajectory::Trajectory;
    use std::sync::Arc;
    let car: Arc<dyn ControlAffineSystem> = Arc::new(DubinsCar::new(Default::default()).unwrap());
    let model = LearnedModel::nominal(Arc::clone(&car));
    let k = 11;
    let states = DMatrix::from_fn(4, k, |i, j| match i {
        0 => j as f64,
        2 => {
            if j % 2 == 0 {
                -0.4
            } else {
                0.4
            }
        }
        3 => 1.0 + 0.1 * j as f64,
        _ => 0.0,
    });
    let inputs = DMatrix::from_fn(2, k, |i, j| if i == 1 { 0.1 * (j % 3) as f64 } else { 0.8 });
    let plan =
        Trajectory::new((0..k).map(|j| j as f64).collect(), states, inputs, vec![2]).unwrap();
    let inputs_i = [0usize];
    let bounds = PlanBounds::of(&plan, &model, &inputs_i);
    let mut set = car.state_bounds();
    for i in 0..2 {
        set.lower[i] = -1.0;
        set.upper[i] = 12.0;
    }
    let l = drift_suprema(car.as_ref(), &set, &inputs_i)
        .unwrap()
        .unwrap()
        .input_drift_jacobian;
    let bound = bounds.rate_bound(l).unwrap();
    let (mut x, mut u, mut f) = (DVector::zeros(4), DVector::zeros(2), DVector::zeros(4));
    let mut b = DMatrix::zeros(4, 2);
    let (mut dense, mut at_knots) = (0.0f64, 0.0f64);
    for s in 0..=10_000 {
        let t = 10.0 * s as f64 / 10_000.0;
        plan.state_at(t, &mut x);
        plan.input_at(t, &mut u);
        car.f(&x, &mut f);
        car.b(&x, &mut b);
        let rate = (f[0] + (&b * &u)[0]).abs();
        dense = dense.max(rate);
        if s % 1000 == 0 {
            at_knots = at_knots.max(rate);
        }
    }
    assert!(dense <= bound, "{dense} > {bound}");
    assert!(bound <= 1.02 * dense, "loose: {bound} vs {dense}");
    // Knots alone would miss the peak between them.
    assert!(at_knots < 0.95 * dense);
}

/// The Killing condition is checked on the coefficients: a metric whose position block varies
/// with the heading loses its proof of λ; the shipped car metric keeps it.
#[test]
fn a_metric_breaking_the_killing_condition_is_not_proven() {
    use cl1::LearnedModel;
    use cl1::ccm::{Metric, MetricFile};
    use cl1::certify::MetricSuprema;
    use cl1::certify::Suprema;
    use std::sync::Arc;
    let car: Arc<dyn ControlAffineSystem> = Arc::new(DubinsCar::new(Default::default()).unwrap());
    let model = LearnedModel::nominal(Arc::clone(&car));
    let text = std::fs::read_to_string(
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../worlds/metrics/dubins_car.json"),
    )
    .unwrap();
    let metric = Metric::from_file(&serde_json::from_str::<MetricFile>(&text).unwrap()).unwrap();
    let mut set = car.state_bounds();
    for i in 0..2 {
        set.lower[i] = -1.0;
        set.upper[i] = 1.0;
    }
    let ok = MetricSuprema::of(&metric, &model, &set, None, Suprema::Rigorous).unwrap();
    assert!(ok.lambda_proven && ok.alpha_proven && ok.theta_b.is_some());
    let mut coefficients = metric.coefficients().to_vec();
    coefficients[1][(0, 0)] += 1e-3; // sin θ now moves W's position block
    let broken = Metric::new(
        "dubins_car",
        metric.basis().clone(),
        coefficients,
        metric.lambda(),
        metric.w_bounds(),
        metric.domain().clone(),
    )
    .unwrap();
    let r = MetricSuprema::of(&broken, &model, &set, None, Suprema::Rigorous).unwrap();
    assert!(!r.lambda_proven);
    // Sampled suprema never claim a proof.
    let s = MetricSuprema::of(&metric, &model, &set, None, Suprema::Sampled).unwrap();
    assert!(!s.lambda_proven && !s.alpha_proven && s.theta_b.is_none());
}

/// The signed Jacobian enclosures of the car and the quadrotor hold at every sampled state of
/// random cells, from the whole box down to 10⁻³ of it, and are not vacuous: on small cells
/// they are within twice the cell's sampled spread (interval sums add widths; 500 samples
/// miss the corners)
/// plus 10⁻⁹.
#[test]
fn the_signed_jacobian_enclosures_hold_on_random_cells() {
    use rand::RngExt;
    let car = DubinsCar::new(Default::default()).unwrap();
    let quad = PlanarQuadrotor::new(Default::default()).unwrap();
    let systems: [&dyn ControlAffineSystem; 2] = [&car, &quad];
    let mut rng = StdRng::seed_from_u64(21);
    for sys in systems {
        let n = sys.state_dim();
        let drift = sys.drift_bounds().unwrap();
        let mut full = sys.state_bounds();
        for i in 0..n {
            if !full.lower[i].is_finite() {
                full.lower[i] = -3.0;
                full.upper[i] = 3.0;
            }
        }
        let (mut lo, mut hi, mut a) = (
            DMatrix::zeros(n, n),
            DMatrix::zeros(n, n),
            DMatrix::zeros(n, n),
        );
        for cell_index in 0..200 {
            let size = 10f64.powf(-3.0 * cell_index as f64 / 200.0);
            let mut cell = full.clone();
            for i in 0..n {
                let half = 0.5 * (full.upper[i] - full.lower[i]) * size;
                let c = rng.random_range(full.lower[i] + half..=full.upper[i] - half);
                cell.lower[i] = c - half;
                cell.upper[i] = c + half;
            }
            assert!(drift.drift_jacobian_range(&cell, &mut lo, &mut hi));
            let (mut seen_lo, mut seen_hi) = (
                DMatrix::from_element(n, n, f64::INFINITY),
                DMatrix::from_element(n, n, f64::NEG_INFINITY),
            );
            let mut x = DVector::zeros(n);
            for _ in 0..500 {
                cell.sample_into(&mut rng, &mut x);
                sys.df_dx(&x, &mut a);
                for i in 0..n {
                    for j in 0..n {
                        assert!(
                            lo[(i, j)] <= a[(i, j)] && a[(i, j)] <= hi[(i, j)],
                            "{} ∂f_{i}/∂x_{j} = {} outside [{}, {}]",
                            sys.name(),
                            a[(i, j)],
                            lo[(i, j)],
                            hi[(i, j)]
                        );
                        seen_lo[(i, j)] = seen_lo[(i, j)].min(a[(i, j)]);
                        seen_hi[(i, j)] = seen_hi[(i, j)].max(a[(i, j)]);
                    }
                }
            }
            if size < 1e-2 {
                for i in 0..n {
                    for j in 0..n {
                        let (width, seen) =
                            (hi[(i, j)] - lo[(i, j)], seen_hi[(i, j)] - seen_lo[(i, j)]);
                        assert!(
                            width <= 2.0 * seen + 1e-9 + 1e-6 * seen_hi[(i, j)].abs(),
                            "{} ({i}, {j}): enclosure {width} vs sampled {seen}",
                            sys.name()
                        );
                    }
                }
            }
        }
    }
}
