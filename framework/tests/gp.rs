//! The GP posterior against direct dense computations (explicit inverses), finite
//! differences of the mean, and online updates against refits.

use cl1::gp::GpOutput;
use cl1::numerics::central_jacobian;
use cl1::{Kernel, SquaredExponential};
use nalgebra::{DMatrix, DVector};
use rand::rngs::StdRng;
use rand::{RngExt, SeedableRng};

fn data(d: usize, n: usize, seed: u64) -> (DMatrix<f64>, DVector<f64>) {
    let mut rng = StdRng::seed_from_u64(seed);
    let x: DMatrix<f64> = DMatrix::from_fn(d, n, |_, _| rng.random_range(-2.0..2.0));
    let y = DVector::from_fn(n, |k, _| {
        x.column(k).iter().map(|v: &f64| v.sin()).sum::<f64>()
            + 0.01 * rng.random_range(-1.0..1.0f64)
    });
    (x, y)
}

fn kernel(d: usize) -> SquaredExponential {
    SquaredExponential::new(1.2, (0..d).map(|i| 0.7 + 0.2 * i as f64).collect()).unwrap()
}

#[test]
fn posterior_matches_the_dense_formulas() {
    let (d, n) = (2, 30);
    let (x, y) = data(d, n, 3);
    let k = kernel(d);
    let noise = 0.05;
    let gp = GpOutput::fit(Box::new(k.clone()), noise, x.clone(), y.clone()).unwrap();
    assert_eq!(gp.status().jitter, 0.0);
    // Dense reference: K̃⁻¹ by LU inversion.
    let kt = DMatrix::from_fn(n, n, |a, b| {
        k.value(x.column(a).as_slice(), x.column(b).as_slice())
            + if a == b { noise * noise } else { 0.0 }
    });
    let kinv = kt.clone().try_inverse().unwrap();
    let dense_lml = -0.5 * y.dot(&(&kinv * &y))
        - 0.5 * kt.determinant().ln()
        - 0.5 * n as f64 * (2.0 * std::f64::consts::PI).ln();
    assert!(
        (gp.log_marginal_likelihood() - dense_lml).abs() < 1e-8,
        "{} vs {dense_lml}",
        gp.log_marginal_likelihood()
    );
    for probe in [[0.3, -0.4], [1.9, 1.7], [-3.0, 0.0]] {
        let ks = DVector::from_fn(n, |a, _| k.value(&probe, x.column(a).as_slice()));
        let mean = ks.dot(&(&kinv * &y));
        let var = k.value(&probe, &probe) - ks.dot(&(&kinv * &ks));
        let pred = gp.predict(&probe);
        assert!((pred.mean - mean).abs() < 1e-9, "{} vs {mean}", pred.mean);
        assert!((pred.variance - var.max(0.0)).abs() < 1e-9);
        assert!((gp.mean(&probe) - mean).abs() < 1e-9);
        assert!((gp.variance(&probe) - var.max(0.0)).abs() < 1e-9);
        // Mean gradient vs central differences of the mean.
        let mut fd = DMatrix::zeros(0, 0);
        central_jacobian(1, &DVector::from_column_slice(&probe), &mut fd, |p, out| {
            out[0] = gp.mean(p.as_slice())
        });
        let mut g = [0.0; 2];
        gp.mean_and_gradient(&probe, &mut g);
        for j in 0..d {
            assert!((fd[(0, j)] - g[j]).abs() < 1e-7);
            assert!((pred.gradient[j] - g[j]).abs() < 1e-12);
        }
        // Gradient covariance: ∇∇'k(x,x) − Jᵀ K̃⁻¹ J.
        let mut jm = DMatrix::zeros(n, d);
        let mut row = [0.0; 2];
        for a in 0..n {
            k.gradient(&probe, x.column(a).as_slice(), &mut row);
            jm[(a, 0)] = row[0];
            jm[(a, 1)] = row[1];
        }
        let mut prior = DMatrix::zeros(d, d);
        k.cross_hessian(&probe, &probe, &mut prior);
        let cov = prior - jm.transpose() * &kinv * &jm;
        assert!((&pred.gradient_covariance - cov).amax() < 1e-9);
    }
    // Batch predictions agree with single ones.
    let probes = DMatrix::from_column_slice(2, 3, &[0.3, -0.4, 1.9, 1.7, -3.0, 0.0]);
    let (means, vars) = gp.predict_batch(&probes);
    for c in 0..3 {
        let p = gp.predict(probes.column(c).as_slice());
        assert!((means[c] - p.mean).abs() < 1e-12 && (vars[c] - p.variance).abs() < 1e-12);
    }
}

#[test]
fn the_prior_has_zero_mean_and_the_signal_variance() {
    let gp = GpOutput::prior(Box::new(kernel(3)), 0.1).unwrap();
    let p = gp.predict(&[0.1, 0.2, 0.3]);
    assert_eq!(p.mean, 0.0);
    assert!((p.variance - 1.44).abs() < 1e-12);
    assert_eq!(gp.log_marginal_likelihood(), 0.0);
}

#[test]
fn online_updates_equal_a_refit() {
    let (x, y) = data(3, 60, 9);
    let k = kernel(3);
    let mut online = GpOutput::fit(
        Box::new(k.clone()),
        0.02,
        x.columns(0, 20).into_owned(),
        y.rows(0, 20).into_owned(),
    )
    .unwrap();
    online
        .add_points(&x.columns(20, 1).into_owned(), &y.rows(20, 1).into_owned())
        .unwrap();
    online
        .add_points(
            &x.columns(21, 39).into_owned(),
            &y.rows(21, 39).into_owned(),
        )
        .unwrap();
    let batch = GpOutput::fit(Box::new(k), 0.02, x.clone(), y.clone()).unwrap();
    assert!((online.cholesky() - batch.cholesky()).amax() < 1e-9);
    assert!((online.alpha() - batch.alpha()).amax() < 1e-9);
    let probe = [0.5, -0.5, 0.1];
    assert!((online.mean(&probe) - batch.mean(&probe)).abs() < 1e-9);
    assert!((online.variance(&probe) - batch.variance(&probe)).abs() < 1e-9);
    assert!((online.log_marginal_likelihood() - batch.log_marginal_likelihood()).abs() < 1e-9);
}

#[test]
fn duplicated_points_need_and_report_jitter() {
    // Identical inputs with a tiny noise make K̃ numerically singular.
    let x = DMatrix::from_element(1, 50, 0.3);
    let y = DVector::from_element(50, 1.0);
    let gp = GpOutput::fit(Box::new(kernel(1)), 1e-9, x, y).unwrap();
    assert!(
        gp.status().jitter > 0.0 && gp.status().attempts > 1,
        "{:?}",
        gp.status()
    );
    assert!((gp.mean(&[0.3]) - 1.0).abs() < 1e-3);
}

#[test]
fn bad_data_is_an_error_not_a_panic() {
    let k = || Box::new(kernel(2)) as Box<dyn Kernel>;
    assert!(GpOutput::fit(k(), 0.1, DMatrix::zeros(3, 4), DVector::zeros(4)).is_err());
    assert!(GpOutput::fit(k(), 0.1, DMatrix::zeros(2, 4), DVector::zeros(5)).is_err());
    assert!(GpOutput::fit(k(), 0.0, DMatrix::zeros(2, 4), DVector::zeros(4)).is_err());
    let mut x = DMatrix::zeros(2, 4);
    x[(0, 0)] = f64::NAN;
    assert!(GpOutput::fit(k(), 0.1, x, DVector::zeros(4)).is_err());
}
