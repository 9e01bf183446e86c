//! Latency of the per-step building blocks: the plant's RK4 step (car and quadrotor with
//! their true uncertainties), the world's signed clearance and a dense path check on the
//! Dubins forest. Inputs are seeded and built outside the timed closure.

use std::hint::black_box;
use std::sync::Arc;

use cl1::numerics::Rk4;
use cl1::spec::Experiment;
use cl1::{ControlAffineSystem, Uncertainty};
use criterion::{BatchSize, Criterion, criterion_group, criterion_main};
use nalgebra::{DMatrix, DVector, Point2};
use rand::rngs::StdRng;
use rand::{RngExt, SeedableRng};

/// A model, its true uncertainty, a state and an input.
type Case = (
    &'static str,
    Arc<dyn ControlAffineSystem>,
    Arc<dyn Uncertainty>,
    Vec<f64>,
    Vec<f64>,
);

fn plant_step(c: &mut Criterion) {
    let cases: Vec<Case> = vec![
        (
            "dubins_car",
            Arc::new(cl1_systems::DubinsCar::default()),
            Arc::new(cl1_systems::QuadraticDrag::default()),
            vec![0.0, 0.0, 0.3, 1.5],
            vec![0.1, 0.2],
        ),
        (
            "planar_quadrotor",
            Arc::new(cl1_systems::PlanarQuadrotor::default()),
            Arc::new(cl1_systems::PvtolDragOffset::default()),
            vec![0.0, 0.0, 0.1, 0.5, 0.2, 0.0],
            vec![2.4, 2.3],
        ),
    ];
    for (name, system, truth, x0, u) in cases {
        let n = system.state_dim();
        let m = system.input_dim();
        let mut rk4 = Rk4::new(n);
        let mut b = DMatrix::zeros(n, m);
        let mut h = DVector::zeros(m);
        let mut w = DVector::zeros(m);
        let u = DVector::from_vec(u);
        let mut x = DVector::from_vec(x0.clone());
        c.bench_function(&format!("plant_rk4_step/{name}"), |bench| {
            bench.iter(|| {
                rk4.step(&mut x, 1e-3, |x, dx| {
                    system.f(x, dx);
                    system.b(x, &mut b);
                    truth.h(x, &mut h);
                    w.copy_from(&u);
                    w += &h;
                    dx.gemv(1.0, &b, &w, 1.0);
                });
                if !x.iter().all(|v| v.is_finite()) {
                    x.copy_from_slice(&x0);
                }
                black_box(&x);
            })
        });
    }
}

fn world_queries(c: &mut Criterion) {
    let _ = cl1_systems::link();
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../worlds/dubins_forest.toml");
    let exp = Experiment::load(path).expect("the shipped forest is valid");
    let world = exp.world;
    let mut rng = StdRng::seed_from_u64(1);
    c.bench_function("world_clearance/dubins_forest", |bench| {
        bench.iter_batched(
            || Point2::new(rng.random_range(-2.0..14.0), rng.random_range(-4.0..4.0)),
            |p| black_box(world.clearance(&p)),
            BatchSize::SmallInput,
        )
    });
    let line: Vec<Point2<f64>> = (0..=120)
        .map(|k| Point2::new(k as f64 * 0.1, 3.2 * (k as f64 * 0.05).sin()))
        .collect();
    c.bench_function("world_check_path/120_segments", |bench| {
        bench.iter(|| black_box(world.check_path(&line, 0.4, 1e-3)))
    });
}

criterion_group!(benches, plant_step, world_queries);
criterion_main!(benches);
