//! Latency of the CCM control step's parts (theory.md §4.6–4.7): the warm-started D = 3
//! geodesic for the car and the quadrotor (shipped metrics), and the min-norm law given a
//! solved geodesic. Each geodesic iteration moves the state a little along a fixed seeded
//! path, as consecutive control steps do, so the solver warm-starts from the previous one.

use std::hint::black_box;
use std::path::Path;
use std::sync::Arc;

use cl1::ccm::{CcmLaw, GeodesicSettings, GeodesicSolver, Metric};
use cl1::{ControlAffineSystem, LearnedModel};
use criterion::{Criterion, criterion_group, criterion_main};
use nalgebra::DVector;
use rand::rngs::StdRng;
use rand::{RngExt, SeedableRng};

fn load(name: &str) -> Metric {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join(format!("../worlds/metrics/{name}.json"));
    Metric::load(&path).expect("shipped metric").0
}

/// A slowly moving sequence of (x_d, x) pairs: error shrinking and rotating.
fn pairs(xd: &[f64], spread: &[f64], count: usize) -> Vec<(Vec<f64>, Vec<f64>)> {
    let mut rng = StdRng::seed_from_u64(1);
    let e0: Vec<f64> = spread.iter().map(|s| rng.random_range(-*s..*s)).collect();
    (0..count)
        .map(|k| {
            let t = k as f64 * 1e-3;
            let x: Vec<f64> = xd
                .iter()
                .zip(&e0)
                .enumerate()
                .map(|(i, (a, e))| {
                    a + e * (-0.5 * t).exp() * (1.0 + 0.1 * (3.0 * t + i as f64).sin())
                })
                .collect();
            (xd.to_vec(), x)
        })
        .collect()
}

/// A model, the reference state and the spread of the initial error.
type Case = (
    &'static str,
    Arc<dyn ControlAffineSystem>,
    Vec<f64>,
    Vec<f64>,
);

fn geodesic(c: &mut Criterion) {
    let cases: Vec<Case> = vec![
        (
            "dubins_car",
            Arc::new(cl1_systems::DubinsCar::default()),
            vec![0.0, 0.0, 0.3, 1.5],
            vec![0.3, 0.3, 0.2, 0.2],
        ),
        (
            "planar_quadrotor",
            Arc::new(cl1_systems::PlanarQuadrotor::default()),
            vec![0.0, 0.0, 0.1, 0.5, 0.1, 0.0],
            vec![0.3, 0.3, 0.15, 0.2, 0.2, 0.2],
        ),
    ];
    for (name, system, xd, spread) in cases {
        let metric = load(name);
        let seq = pairs(&xd, &spread, 4000);
        let mut solver = GeodesicSolver::new(
            &metric,
            system.angle_coordinates(),
            GeodesicSettings::default(),
        );
        let mut k = 0usize;
        c.bench_function(&format!("geodesic_warm_d3/{name}"), |b| {
            b.iter(|| {
                let (xd, x) = &seq[k % seq.len()];
                if k.is_multiple_of(seq.len()) {
                    solver.reset();
                }
                k += 1;
                black_box(solver.solve(&metric, xd, x))
            })
        });
        eprintln!("{name}: {:?}", solver.stats());

        let model = LearnedModel::nominal(system.clone());
        let mut law = CcmLaw::new(model, metric.lambda());
        let (xd, x) = &seq[10];
        solver.reset();
        solver.solve(&metric, xd, x);
        let (xd, x) = (
            DVector::from_column_slice(xd),
            DVector::from_column_slice(x),
        );
        let u_d = system.trim_input();
        let mut kv = DVector::zeros(system.input_dim());
        c.bench_function(&format!("min_norm_law/{name}"), |b| {
            b.iter(|| {
                law.min_norm(&solver, &x, &xd, &u_d, &mut kv);
                black_box(kv[0])
            })
        });
    }
}

criterion_group!(benches, geodesic);
criterion_main!(benches);
