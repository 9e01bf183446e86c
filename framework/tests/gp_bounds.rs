//! Theorem 3's uniform bounds: statistical coverage on GP prior draws (values and
//! gradients), monotone shrinkage with data on the car's drag, and the ordering of the
//! supremum methods.

use cl1::gp::{BoundSettings, Dataset, GpOutput, MultiOutputGp, SupremumMethod, UniformErrorBound};
use cl1::{Bounds, ControlAffineSystem, Kernel, SquaredExponential};
use nalgebra::{DMatrix, DVector};
use rand::SeedableRng;
use rand::rngs::StdRng;
use rand_distr::{Distribution, StandardNormal};

/// Draws functions from the GP prior on a fine 1-D grid, conditions on noisy samples at a
/// subset of the nodes, and counts the draws where `|g − ν| ≤ scale·Δh` (or the gradient
/// bound) fails anywhere on the grid.
fn coverage_failures(scale: f64, draws: usize, delta: f64) -> (usize, usize) {
    let kernel = SquaredExponential::new(1.0, vec![0.3]).unwrap();
    let noise = 0.1;
    let grid: Vec<f64> = (0..=400).map(|i| i as f64 * 0.005).collect();
    let g = grid.len();
    let cov = DMatrix::from_fn(g, g, |a, b| kernel.value(&[grid[a]], &[grid[b]]));
    let eig = cov.symmetric_eigen();
    let factor =
        &eig.eigenvectors * DMatrix::from_diagonal(&eig.eigenvalues.map(|l| l.max(0.0).sqrt()));
    let data_nodes: Vec<usize> = (0..15).map(|k| 13 + 27 * k).collect();
    let domain = Bounds::from_slices(&[0.0], &[2.0]).unwrap();
    let mut rng = StdRng::seed_from_u64(42);
    let (mut value_failures, mut gradient_failures) = (0, 0);
    for _ in 0..draws {
        let z = DVector::from_fn(g, |_, _| StandardNormal.sample(&mut rng));
        let f = &factor * z;
        let x = DMatrix::from_fn(1, data_nodes.len(), |_, k| grid[data_nodes[k]]);
        let y = DMatrix::from_fn(data_nodes.len(), 1, |k, _| {
            let e: f64 = StandardNormal.sample(&mut rng);
            f[data_nodes[k]] + noise * e
        });
        let gp = MultiOutputGp::fit(&kernel, noise, vec![0], &x, &y).unwrap();
        let bound =
            UniformErrorBound::new(&gp, domain.clone(), BoundSettings::with_delta(delta)).unwrap();
        let out = &gp.outputs()[0];
        let (mut vf, mut gf) = (false, false);
        for a in 1..g - 1 {
            let p = [grid[a]];
            let b = bound.at(&p);
            let mut grad = [0.0];
            let mean = out.mean_and_gradient(&p, &mut grad);
            vf |= (f[a] - mean).abs() > scale * b.value;
            let slope = (f[a + 1] - f[a - 1]) / (grid[a + 1] - grid[a - 1]);
            gf |= (slope - grad[0]).abs() > scale * b.gradient;
        }
        value_failures += vf as usize;
        gradient_failures += gf as usize;
    }
    (value_failures, gradient_failures)
}

fn allowed(delta: f64, draws: usize) -> f64 {
    delta * draws as f64 + 3.0 * (delta * (1.0 - delta) * draws as f64).sqrt()
}

/// The bounds of Thm 3 fail in at most a δ-fraction of prior draws (+3 standard deviations).
#[test]
fn uniform_bounds_cover_prior_draws() {
    let (draws, delta) = (100, 0.1);
    let (v, g) = coverage_failures(1.0, draws, delta);
    assert!(
        (v as f64) <= allowed(delta, draws),
        "value bound failed in {v}/{draws} draws"
    );
    assert!(
        (g as f64) <= allowed(delta, draws),
        "gradient bound failed in {g}/{draws} draws"
    );
}

/// The coverage check has power: a bound 20× too small fails in most draws.
#[test]
fn the_coverage_check_detects_an_overconfident_bound() {
    let (draws, delta) = (40, 0.1);
    let (v, g) = coverage_failures(0.05, draws, delta);
    assert!(
        v as f64 > allowed(delta, draws) && g as f64 > allowed(delta, draws),
        "{v}, {g} of {draws}"
    );
}

fn car_drag_data(n: usize) -> (Dataset, MultiOutputGp) {
    let car = cl1_systems::DubinsCar::default();
    let drag = cl1_systems::QuadraticDrag::default();
    let data = Dataset::from_truth(&car, &drag, &car.state_bounds(), 100, 0.01, 7)
        .unwrap()
        .first(n);
    let kernel = SquaredExponential::new(0.5, vec![1.0]).unwrap();
    let gp = MultiOutputGp::fit(&kernel, 0.01, vec![3], &data.states, &data.targets).unwrap();
    (data, gp)
}

#[test]
fn the_car_drag_data_model_recovers_h() {
    let (data, _) = car_drag_data(100);
    for k in 0..data.len() {
        let v = data.states[(3, k)];
        assert!(data.targets[(k, 0)].abs() < 0.05, "h_ω = 0 up to noise");
        assert!(
            (data.targets[(k, 1)] + 0.1 * v * v).abs() < 0.05,
            "h_a = −0.1 v² up to noise"
        );
    }
}

#[test]
fn the_bound_shrinks_as_data_grow() {
    let domain = Bounds::from_slices(&[1.0], &[2.0]).unwrap();
    let settings = BoundSettings::with_delta(0.01);
    let method = SupremumMethod::Sampled {
        samples: 400,
        seed: 3,
    };
    let sups: Vec<(f64, f64)> = [0, 25, 100]
        .iter()
        .map(|&n| {
            let (_, gp) = car_drag_data(n);
            let r = UniformErrorBound::new(&gp, domain.clone(), settings.clone())
                .unwrap()
                .supremum(&method)
                .unwrap();
            (r.value, r.gradient)
        })
        .collect();
    assert!(
        sups[0].0 > sups[1].0 && sups[1].0 > sups[2].0,
        "value sup {sups:?}"
    );
    assert!(
        sups[0].1 > sups[1].1 && sups[1].1 > sups[2].1,
        "gradient sup {sups:?}"
    );
    // With 100 points the learned drag is much tighter than the prior.
    assert!(sups[2].0 < 0.25 * sups[0].0, "{sups:?}");
    eprintln!("car drag bound sup (N = 0, 25, 100): {sups:?}");
}

#[test]
fn rigorous_suprema_dominate_the_practical_one() {
    let (_, gp) = car_drag_data(25);
    let domain = Bounds::from_slices(&[1.0], &[2.0]).unwrap();
    let b = UniformErrorBound::new(&gp, domain, BoundSettings::with_delta(0.01)).unwrap();
    let prior = b.supremum(&SupremumMethod::Prior).unwrap();
    let grid = b
        .supremum(&SupremumMethod::Grid {
            points_per_axis: 2001,
        })
        .unwrap();
    let sampled = b
        .supremum(&SupremumMethod::Sampled {
            samples: 500,
            seed: 1,
        })
        .unwrap();
    assert!(prior.rigorous && grid.rigorous && !sampled.rigorous);
    assert!(
        prior.value >= grid.value && grid.value >= sampled.value / 1.02 - 1e-12,
        "{} {} {}",
        prior.value,
        grid.value,
        sampled.value
    );
    assert!(prior.gradient >= grid.gradient);
    // Every sampled point's bound is below every supremum.
    for i in 0..=50 {
        let v = 1.0 + i as f64 / 50.0;
        assert!(b.at(&[v]).value <= grid.value + 1e-12);
    }
    assert_eq!(grid.outputs.len(), 2);
    assert!(grid.grid_covering_radius.unwrap() > 0.0);
}

#[test]
fn bad_bound_settings_are_errors() {
    let (_, gp) = car_drag_data(10);
    let domain = Bounds::from_slices(&[1.0], &[2.0]).unwrap();
    assert!(UniformErrorBound::new(&gp, domain.clone(), BoundSettings::with_delta(1.5)).is_err());
    assert!(
        UniformErrorBound::new(
            &gp,
            Bounds::from_slices(&[1.0, 0.0], &[2.0, 1.0]).unwrap(),
            BoundSettings::with_delta(0.1)
        )
        .is_err()
    );
    let _ = GpOutput::prior(
        Box::new(SquaredExponential::new(1.0, vec![1.0]).unwrap()),
        0.1,
    )
    .unwrap();
}
