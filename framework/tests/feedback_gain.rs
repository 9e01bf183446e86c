//! The rigorous bound on the CCM feedback (`ccm::FeedbackGain`) against the law itself: on
//! the shipped car metric, the min-norm feedback of `CcmLaw` at random pairs and plan inputs
//! never exceeds the bound; its two searched constants are never below dense sampling (the
//! pointwise minimal differential feedback `κ`, the Killing factor `c_Y`) and `κ` is never
//! above the single-multiplier form `½ρc_B`.

use std::sync::Arc;

use cl1::ccm::{
    CcmLaw, GeodesicSettings, GeodesicSolver, Metric, MetricFile, killing_gain,
    rigorous_feedback_gain,
};
use cl1::numerics::Bounds;
use cl1::{ControlAffineSystem, LearnedModel};
use cl1_systems::DubinsCar;
use nalgebra::{DMatrix, DVector};
use rand::rngs::StdRng;
use rand::{RngExt, SeedableRng};

fn car_and_metric() -> (DubinsCar, Metric, Bounds) {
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
    (car, metric, set)
}

/// `M(x)^{1/2}`-normalised quantities at one state: `(F̂, B̂)` with `F̂ = W^{-½}FW^{-½}`,
/// `F = AW + WAᵀ + 2λW` (the car's drift leaves `W`'s coordinates alone) and `B̂ = W^{-½}B`.
fn normalised(car: &DubinsCar, metric: &Metric, x: &DVector<f64>) -> (DMatrix<f64>, DMatrix<f64>) {
    let n = 4;
    let w = metric.w(x);
    let mut a = DMatrix::zeros(n, n);
    car.df_dx(x, &mut a);
    let f = &a * &w + &w * a.transpose() + &w * (2.0 * metric.lambda());
    let e = w.symmetric_eigen();
    let inv_sqrt = &e.eigenvectors
        * DMatrix::from_diagonal(&e.eigenvalues.map(|v| 1.0 / v.sqrt()))
        * e.eigenvectors.transpose();
    let mut b = DMatrix::zeros(n, 2);
    car.b(x, &mut b);
    (&inv_sqrt * f * &inv_sqrt, inv_sqrt * b)
}

/// The law's `‖k‖` at 1500 random pairs up to ±0.15 apart (inside the set, with room for the
/// geodesic) and plan inputs `‖u_d‖ ≤ 4` is never above `FeedbackGain::bound(√E, ‖u_d‖, 0, 0)`;
/// the largest ratio is reported so the bound's slack is visible.
#[test]
fn the_feedback_bound_covers_the_min_norm_law() {
    let (car, metric, set) = car_and_metric();
    let gain = rigorous_feedback_gain(&metric, &car, &set)
        .unwrap()
        .expect("the car metric's strong condition is proven");
    let system: Arc<dyn ControlAffineSystem> = Arc::new(car.clone());
    let model = LearnedModel::nominal(Arc::clone(&system));
    let mut law = CcmLaw::new(model, metric.lambda());
    let mut geo = GeodesicSolver::new(
        &metric,
        car.angle_coordinates(),
        GeodesicSettings::default(),
    );
    let mut rng = StdRng::seed_from_u64(11);
    let (mut k, mut worst) = (DVector::zeros(2), 0.0f64);
    let radius = 0.15;
    for _ in 0..1500 {
        let x_d = DVector::from_fn(4, |i, _| {
            rng.random_range(set.lower[i] + radius..set.upper[i] - radius)
        });
        let x = &x_d + DVector::from_fn(4, |_, _| rng.random_range(-radius..radius));
        let u_d = DVector::from_fn(2, |_, _| rng.random_range(-2.8..2.8));
        geo.reset();
        geo.solve(&metric, x_d.as_slice(), x.as_slice());
        let e = geo.energy();
        if !(e > 0.0 && e.is_finite()) {
            continue;
        }
        law.min_norm(&geo, &x, &x_d, &u_d, &mut k);
        let bound = gain.bound(e.sqrt(), u_d.norm(), 0.0, 0.0);
        assert!(
            k.norm() <= bound,
            "‖k‖ = {} above the bound {bound} at x_d = {x_d}, x = {x}, u_d = {u_d}",
            k.norm()
        );
        worst = worst.max(k.norm() / bound);
    }
    eprintln!("largest ‖k‖ / bound over the pairs: {worst:.3}");
    // The bound is not vacuous: the law comes within a factor 20 of it somewhere.
    assert!(worst > 0.05, "largest ‖k‖/bound {worst}");
}

/// `κ ≥ sup_x sup_ξ (ξᵀF̂ξ)₊ / (2‖B̂ᵀξ‖)` on dense samples (states × directions refined by
/// a local ascent on the unit sphere), and never above `½ρc_B`.
#[test]
fn the_differential_gain_is_sound_and_no_worse_than_one_multiplier() {
    let (car, metric, set) = car_and_metric();
    let gain = rigorous_feedback_gain(&metric, &car, &set)
        .unwrap()
        .unwrap();
    assert!(gain.differential <= 0.5 * gain.multiplier * gain.b_metric);
    let mut rng = StdRng::seed_from_u64(12);
    let ratio = |f: &DMatrix<f64>, b: &DMatrix<f64>, xi: &DVector<f64>| {
        let xi = xi.normalize();
        let q = (xi.transpose() * f * &xi)[0];
        if q <= 0.0 {
            0.0
        } else {
            q / (2.0 * (b.transpose() * &xi).norm())
        }
    };
    let mut dense = 0.0f64;
    let mut x = DVector::zeros(4);
    for _ in 0..3000 {
        set.sample_into(&mut rng, &mut x);
        let (f, b) = normalised(&car, &metric, &x);
        let mut best = DVector::from_fn(4, |_, _| rng.random_range(-1.0..1.0));
        let mut value = ratio(&f, &b, &best);
        for _ in 0..60 {
            let trial = &best + DVector::from_fn(4, |_, _| rng.random_range(-0.2..0.2));
            let v = ratio(&f, &b, &trial);
            if v > value {
                (best, value) = (trial, v);
            }
        }
        dense = dense.max(value);
    }
    eprintln!("κ: sampled {dense:.4}, proven {:.4}", gain.differential);
    assert!(
        dense <= gain.differential && gain.differential <= 1.5 * dense,
        "sampled κ {dense} vs proven {}",
        gain.differential
    );
}

/// `c_Y ≥ sup_x ‖ỸM^{1/2}‖` on a dense grid of the metric's coordinates `(θ, v)`, and within
/// the search's 1 % plus the grid's spacing of it.
#[test]
fn the_killing_factor_covers_a_dense_grid() {
    let (car, metric, set) = car_and_metric();
    let (c_y, _) = killing_gain(&metric, &car, &set).unwrap().unwrap();
    let mut b = DMatrix::zeros(4, 2);
    car.b(&DVector::zeros(4), &mut b);
    let b_pinv = b.clone().pseudo_inverse(1e-12).unwrap();
    let keep = DMatrix::identity(4, 4) - (&b * &b_pinv) * 0.5;
    let coords = metric.coordinates().to_vec();
    let mut ws = metric.workspace();
    let (mut w, mut dw) = (
        DMatrix::zeros(4, 4),
        vec![DMatrix::zeros(4, 4); coords.len()],
    );
    let mut dense = 0.0f64;
    let steps = 400;
    for i in 0..=steps {
        for j in 0..=steps {
            let mut x = DVector::zeros(4);
            for (axis, t) in [(coords[0], i), (coords[1], j)] {
                let (lo, hi) = (
                    set.lower[axis].max(metric.domain().lower[axis]),
                    set.upper[axis].min(metric.domain().upper[axis]),
                );
                x[axis] = lo + (hi - lo) * t as f64 / steps as f64;
            }
            metric.eval(x.as_slice(), &mut ws, &mut w, Some(&mut dw));
            let mut y = DMatrix::zeros(4, 4);
            for col in 0..2 {
                let mut d = DMatrix::zeros(4, 4);
                for (l, &s) in coords.iter().enumerate() {
                    d += &dw[l] * b[(s, col)];
                }
                y.view_mut((2 * col, 0), (2, 4))
                    .copy_from(&(&b_pinv * d * &keep));
            }
            let m = w.clone().try_inverse().unwrap();
            let g = &y * m * y.transpose();
            dense = dense.max(g.symmetric_eigenvalues().max().sqrt());
        }
    }
    eprintln!("c_Y: dense {dense:.4}, proven {c_y:.4}");
    assert!(
        dense <= c_y && c_y <= 1.03 * dense,
        "dense ‖ỸM^½‖ {dense} vs proven {c_y}"
    );
}
