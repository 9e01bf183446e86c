//! GP latencies (issue budgets in parentheses): mean + gradient at one point (1-D N = 100
//! ≤ 1 µs, N = 1000 ≤ 8 µs; 4-D N = 1000 ≤ 25 µs), a fit with fixed hyperparameters
//! (N = 2000, 4-D ≤ 0.4 s), a 5-restart hyperparameter fit (N = 500, 4-D ≤ 3 s) and the
//! supremum of the car-drag bound (N = 100 ≤ 100 ms). Seeded data, built outside the timing.

use std::hint::black_box;
use std::time::Duration;

use cl1::gp::{
    BoundSettings, Dataset, FitSettings, GpOutput, MultiOutputGp, SupremumMethod,
    UniformErrorBound, fit_hyperparameters,
};
use cl1::{Bounds, ControlAffineSystem, SquaredExponential};
use criterion::{Criterion, criterion_group, criterion_main};
use nalgebra::{DMatrix, DVector};
use rand::rngs::StdRng;
use rand::{RngExt, SeedableRng};

fn data(d: usize, n: usize) -> (DMatrix<f64>, DVector<f64>) {
    let mut rng = StdRng::seed_from_u64(17);
    let x: DMatrix<f64> = DMatrix::from_fn(d, n, |_, _| rng.random_range(-2.0..2.0));
    let y = DVector::from_fn(n, |k, _| {
        x.column(k)
            .iter()
            .map(|v: &f64| (1.3 * v).sin())
            .sum::<f64>()
            + 0.01 * rng.random_range(-1.0..1.0f64)
    });
    (x, y)
}

fn kernel(d: usize) -> SquaredExponential {
    SquaredExponential::new(1.0, vec![0.8; d]).unwrap()
}

fn mean_and_gradient(c: &mut Criterion) {
    for (d, n) in [(1, 100), (1, 1000), (4, 1000)] {
        let (x, y) = data(d, n);
        let gp = GpOutput::fit(Box::new(kernel(d)), 0.01, x, y).unwrap();
        let z = vec![0.3; d];
        let mut g = vec![0.0; d];
        c.bench_function(&format!("gp_mean_gradient/d{d}_n{n}"), |b| {
            b.iter(|| black_box(gp.mean_and_gradient(black_box(&z), &mut g)))
        });
    }
}

fn fits(c: &mut Criterion) {
    let mut group = c.benchmark_group("gp_fit");
    group
        .sample_size(10)
        .measurement_time(Duration::from_secs(10));
    let (x, y) = data(4, 2000);
    group.bench_function("fixed_hyperparameters/d4_n2000", |b| {
        b.iter(|| {
            black_box(GpOutput::fit(Box::new(kernel(4)), 0.01, x.clone(), y.clone()).unwrap())
        })
    });
    let (x, y) = data(4, 500);
    let settings = FitSettings {
        restarts: 5,
        seed: 1,
        ..FitSettings::default()
    };
    group.bench_function("hyperparameters_5_restarts/d4_n500", |b| {
        b.iter(|| black_box(fit_hyperparameters(&kernel(4), 0.05, &x, &y, &settings).unwrap()))
    });
    group.finish();
}

fn supremum(c: &mut Criterion) {
    let car = cl1_systems::DubinsCar::default();
    let drag = cl1_systems::QuadraticDrag::default();
    let data = Dataset::from_truth(&car, &drag, &car.state_bounds(), 100, 0.01, 7).unwrap();
    let gp = MultiOutputGp::fit(&kernel(1), 0.01, vec![3], &data.states, &data.targets).unwrap();
    let domain = Bounds::from_slices(&[1.0], &[2.0]).unwrap();
    let bound = UniformErrorBound::new(&gp, domain, BoundSettings::with_delta(0.01)).unwrap();
    let mut group = c.benchmark_group("gp_bound_supremum");
    group.sample_size(20);
    group.bench_function("car_drag_n100/sampled_2000", |b| {
        b.iter(|| {
            black_box(
                bound
                    .supremum(&SupremumMethod::Sampled {
                        samples: 2000,
                        seed: 1,
                    })
                    .unwrap(),
            )
        })
    });
    group.bench_function("car_drag_n100/grid_2001", |b| {
        b.iter(|| {
            black_box(
                bound
                    .supremum(&SupremumMethod::Grid {
                        points_per_axis: 2001,
                    })
                    .unwrap(),
            )
        })
    });
    group.finish();
}

criterion_group!(benches, mean_and_gradient, fits, supremum);
criterion_main!(benches);
