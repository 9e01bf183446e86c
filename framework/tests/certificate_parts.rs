//! Parts of the certificate checked against independent computations: the prior cap on
//! `h − ν`, the per-direction tube factors (against geodesics of the shipped car metric and an
//! exact constant metric), and hyperparameters frozen across batches.

use std::path::Path;

use approx::assert_relative_eq;
use cl1::SquaredExponential;
use cl1::ccm::{Basis, GeodesicSettings, GeodesicSolver, Metric, MetricFile};
use cl1::certify::{BoundSource, DirectionMethod, TubeDirections, gp_bounds};
use cl1::experiment::{FrozenHyperparameters, LearnedBatch};
use cl1::gp::MultiOutputGp;
use cl1::numerics::Bounds;
use cl1::spec::Experiment;
use nalgebra::{DMatrix, DVector};
use rand::rngs::StdRng;
use rand::{RngExt, SeedableRng};

fn repo(path: &str) -> std::path::PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..").join(path)
}

fn car_metric() -> Metric {
    let text = std::fs::read_to_string(repo("worlds/metrics/dubins_car.json")).unwrap();
    let file: MetricFile = serde_json::from_str(&text).unwrap();
    Metric::from_file(&file).unwrap()
}

/// Regression for the defect "a bound on h used as a bound on h − ν": with data, the prior
/// bound `‖h‖ ≤ B_h` caps `‖h − ν‖` only at `B_h + sup‖ν‖`.
#[test]
fn the_prior_bound_caps_h_minus_nu_at_the_prior_plus_the_mean() {
    // h(v) = 0.5 sin(2v) on [0, 3]: ‖h‖ ≤ 0.5, ‖h'‖ ≤ 1; five noisy points leave the GP's
    // own bound far above the prior's, so the cap binds.
    let xs: [f64; 5] = [0.2, 0.9, 1.5, 2.2, 2.9];
    let states = DMatrix::from_fn(1, xs.len(), |_, j| xs[j]);
    let targets = DMatrix::from_fn(xs.len(), 1, |j, _| 0.5 * (2.0 * xs[j]).sin());
    let kernel = SquaredExponential::new(0.5, vec![0.6]).unwrap();
    let gp = MultiOutputGp::fit(&kernel, 0.01, vec![0], &states, &targets).unwrap();
    let set = Bounds::from_slices(&[0.0], &[3.0]).unwrap();
    let prior = (0.5, 1.0);
    let b = gp_bounds(&gp, &set, Some(prior), 0.01, 3).unwrap();
    // The mean's supremum, independently on a fine grid.
    let (mut sup, mut sup_grad) = (0.0f64, 0.0f64);
    let mut g = [0.0];
    for k in 0..=30_000 {
        let v = 3.0 * k as f64 / 30_000.0;
        let m = gp.outputs()[0].mean_and_gradient(&[v], &mut g);
        sup = sup.max(m.abs());
        sup_grad = sup_grad.max(g[0].abs());
    }
    assert_relative_eq!(b.mean_sup, sup, max_relative = 1e-3);
    assert_relative_eq!(b.mean_jacobian_sup, sup_grad, max_relative = 1e-3);
    assert!(
        b.gp_value > prior.0 + b.mean_sup,
        "the cap must bind here: {b:?}"
    );
    assert_eq!(b.value_source, BoundSource::PriorPlusMean);
    assert_eq!(b.value, prior.0 + b.mean_sup);
    // The old cap (B_h alone) is not a bound on h − ν: it is below sup‖h − ν‖ ≥ … here the
    // capped value exceeds B_h by sup‖ν‖ ≈ 0.5.
    assert!(b.value > prior.0 + 0.4);
    assert_eq!(b.jacobian, b.gp_jacobian.min(prior.1 + b.mean_jacobian_sup));
    // Without data the prior itself is the cap.
    let empty = MultiOutputGp::fit(
        &kernel,
        0.01,
        vec![0],
        &DMatrix::zeros(1, 0),
        &DMatrix::zeros(0, 1),
    )
    .unwrap();
    let b0 = gp_bounds(&empty, &set, Some(prior), 0.01, 3).unwrap();
    assert_eq!((b0.mean_sup, b0.mean_jacobian_sup), (0.0, 0.0));
    assert_eq!(b0.value, b0.gp_value.min(prior.0));
    assert_eq!(b0.jacobian, b0.gp_jacobian.min(prior.1));
}

/// `|x_i − x_d,i| ≤ D·sup√W_ii` and `‖P(x − x_d)‖ ≤ D·sup√λ_max(PWPᵀ)` for the Riemannian
/// length `D ≤ √E` of the geodesic solver's curve, on random pairs with the shipped car metric.
#[test]
fn per_direction_factors_bound_the_error_along_geodesics() {
    let metric = car_metric();
    let dirs = TubeDirections::of(&metric, [0, 1]);
    assert_eq!(dirs.method, DirectionMethod::BranchAndBound);
    assert!(dirs.position_factor > 0.0 && dirs.position_factor <= 1.0);
    assert!(dirs.coordinate_factors.iter().all(|&k| k > 0.0 && k <= 1.0));
    // On this metric the position tube is strictly smaller than the Euclidean one.
    assert!(dirs.position_factor < 0.9, "{dirs:?}");
    let scale = 1.0 / metric.alpha_lower().sqrt();
    let mut geo = GeodesicSolver::new(&metric, &[2], GeodesicSettings::default());
    let mut rng = StdRng::seed_from_u64(5);
    let mut tight = 0.0f64;
    for _ in 0..300 {
        let x_d = [
            rng.random_range(-5.0..5.0),
            rng.random_range(-5.0..5.0),
            rng.random_range(-3.0..3.0),
            rng.random_range(1.0..2.0),
        ];
        let x: Vec<f64> = x_d
            .iter()
            .map(|v| v + rng.random_range(-0.3..0.3))
            .collect();
        geo.reset();
        geo.solve(&metric, &x_d, &x);
        let d = geo.energy().sqrt();
        for i in 0..4 {
            let e = (x[i] - x_d[i]).abs();
            let bound = d * dirs.coordinate_factors[i] * scale;
            assert!(e <= bound * (1.0 + 1e-9), "coordinate {i}: {e} > {bound}");
            tight = tight.max(e / bound);
        }
        let p = ((x[0] - x_d[0]).powi(2) + (x[1] - x_d[1]).powi(2)).sqrt();
        assert!(p <= d * dirs.position_factor * scale * (1.0 + 1e-9));
    }
    // The bound is not vacuous: some pair comes within a factor 2 of it.
    assert!(tight > 0.5, "{tight}");
}

/// For a constant metric the factors are exact: `κ_i = √(α̲ W_ii)`, `κ_P = √(α̲ λ_max(PWPᵀ))`.
#[test]
fn per_direction_factors_of_a_constant_metric_are_exact() {
    let w = DMatrix::from_row_slice(3, 3, &[4.0, 1.0, 0.0, 1.0, 2.0, 0.0, 0.0, 0.0, 0.5]);
    let eig = w.clone().symmetric_eigen().eigenvalues;
    let (lo, hi) = (eig.min(), eig.max());
    let metric = Metric::new(
        "test",
        Basis::Constant,
        vec![w.clone()],
        1.0,
        (lo, hi),
        Bounds::unbounded(3),
    )
    .unwrap();
    let dirs = TubeDirections::of(&metric, [0, 1]);
    assert_eq!(dirs.method, DirectionMethod::Analytic);
    let alpha = 1.0 / hi;
    for i in 0..3 {
        assert_relative_eq!(
            dirs.coordinate_factors[i],
            (alpha * w[(i, i)]).sqrt().min(1.0),
            epsilon = 1e-12
        );
    }
    let block = w.view((0, 0), (2, 2)).into_owned();
    let top = block.symmetric_eigen().eigenvalues.max();
    assert_relative_eq!(dirs.position_factor, (alpha * top).sqrt(), epsilon = 1e-12);
    // The position block holds W's largest eigenvalue here: κ_P = 1 exactly.
    assert_relative_eq!(dirs.position_factor, 1.0, epsilon = 1e-12);
    assert!(dirs.coordinate_factors[2] < 0.4);
}

/// Every batch of an experiment is conditioned with the same hyperparameters, fitted once on a
/// separate data set (never on a batch), and the fit does not change with the batch sizes.
#[test]
fn hyperparameters_are_frozen_before_every_batch() {
    cl1_systems::link();
    let experiment = Experiment::load(repo("worlds/dubins_forest.toml")).unwrap();
    let frozen = FrozenHyperparameters::for_experiment(&experiment).unwrap();
    let record = frozen.record();
    assert_eq!(record.source, "fit");
    assert_ne!(record.fit_seed, Some(experiment.seed));
    let logs = |b: &LearnedBatch| -> Vec<DVector<f64>> {
        b.gp.outputs()
            .iter()
            .map(|o| o.kernel().log_hyperparameters())
            .collect()
    };
    let b25 = LearnedBatch::learn(&experiment, &frozen, 25).unwrap();
    let b100 = LearnedBatch::learn(&experiment, &frozen, 100).unwrap();
    assert_eq!(logs(&b25), logs(&b100));
    let recorded: Vec<f64> = record.outputs[0].log_hyperparameters.clone();
    assert_eq!(logs(&b25)[0].as_slice(), recorded.as_slice());
    assert_eq!((b25.gp.len(), b100.gp.len()), (25, 100));
    // The fit depends on its own data set only: again from scratch, the same values.
    let again = FrozenHyperparameters::for_experiment(&experiment).unwrap();
    assert_eq!(again.record(), record);
    // And it is not the kernel's given values (the fit moved them).
    let given = experiment
        .learning
        .as_ref()
        .unwrap()
        .kernel
        .log_hyperparameters();
    assert_ne!(given.as_slice(), recorded.as_slice());
}
