//! Finite-difference checks of every analytic derivative, and sampled checks that the
//! Lipschitz and derivative-process constants bound what they claim to bound.

use super::*;
use cl1::Error;
use cl1::gp::{BoundSettings, GpOutput, output_constants};
use cl1::numerics::central_jacobian;
use proptest::prelude::*;

fn kernel() -> Matern52 {
    Matern52::new(1.3, vec![0.7, 1.9, 0.4]).unwrap()
}

fn row(v: Vec<f64>) -> DMatrix<f64> {
    DMatrix::from_row_slice(1, v.len(), &v)
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    #[test]
    fn gradients_match_differences_of_the_value(
        x in proptest::collection::vec(-1.5f64..1.5, 3),
        y in proptest::collection::vec(-1.5f64..1.5, 3),
    ) {
        let k = kernel();
        let (xv, yv) = (DVector::from_column_slice(&x), DVector::from_column_slice(&y));
        let mut fd = DMatrix::zeros(0, 0);
        central_jacobian(1, &xv, &mut fd, |p, out| out[0] = k.value(p.as_slice(), &y));
        let mut g = vec![0.0; 3];
        let v = k.value_and_gradient(&x, &y, &mut g);
        prop_assert!((v - k.value(&x, &y)).abs() < 1e-15);
        prop_assert!((&fd - row(g.clone())).amax() < 1e-7, "{fd} vs {g:?}");
        central_jacobian(1, &yv, &mut fd, |p, out| out[0] = k.value(&x, p.as_slice()));
        k.gradient_second(&x, &y, &mut g);
        prop_assert!((&fd - row(g.clone())).amax() < 1e-7, "{fd} vs {g:?}");
    }

    #[test]
    fn hessians_match_differences_of_the_gradient(
        x in proptest::collection::vec(-1.5f64..1.5, 3),
        y in proptest::collection::vec(-1.5f64..1.5, 3),
    ) {
        let k = kernel();
        let (xv, yv) = (DVector::from_column_slice(&x), DVector::from_column_slice(&y));
        let mut fd = DMatrix::zeros(0, 0);
        let mut h = DMatrix::zeros(3, 3);
        central_jacobian(3, &xv, &mut fd, |p, out| k.gradient(p.as_slice(), &y, out.as_mut_slice()));
        k.hessian(&x, &y, &mut h);
        prop_assert!((&fd - &h).amax() < 1e-6, "{fd} vs {h}");
        central_jacobian(3, &yv, &mut fd, |p, out| k.gradient(&x, p.as_slice(), out.as_mut_slice()));
        k.cross_hessian(&x, &y, &mut h);
        prop_assert!((&fd - &h).amax() < 1e-6, "{fd} vs {h}");
    }

    #[test]
    fn log_hyperparameter_gradient_matches_differences(
        x in proptest::collection::vec(-1.5f64..1.5, 3),
        y in proptest::collection::vec(-1.5f64..1.5, 3),
    ) {
        let k = kernel();
        let theta = k.log_hyperparameters();
        let mut fd = DMatrix::zeros(0, 0);
        central_jacobian(1, &theta, &mut fd, |t, out| {
            let mut kk = k.clone();
            kk.set_log_hyperparameters(t).unwrap();
            out[0] = kk.value(&x, &y);
        });
        let mut g = vec![0.0; 4];
        k.hyperparameter_gradient(&x, &y, &mut g);
        prop_assert!((&fd - row(g.clone())).amax() < 1e-7, "{fd} vs {g:?}");
    }
}

#[test]
fn the_hessian_is_continuous_at_zero_distance() {
    let k = kernel();
    let x = [0.2, -0.1, 0.3];
    let mut h0 = DMatrix::zeros(3, 3);
    k.hessian(&x, &x, &mut h0);
    for (i, l) in k.lengthscales().iter().enumerate() {
        assert!((h0[(i, i)] + 5.0 / 3.0 * 1.69 / (l * l)).abs() < 1e-12);
    }
    let mut h = DMatrix::zeros(3, 3);
    k.hessian(&x, &[0.2 + 1e-7, -0.1, 0.3 - 1e-7], &mut h);
    assert!((&h - &h0).amax() < 1e-5);
}

#[test]
fn lipschitz_constants_bound_sampled_derivatives_and_are_attained() {
    let k = kernel();
    let lip = k.lipschitz(&Bounds::unbounded(3));
    let mut g = vec![0.0; 3];
    let mut h = DMatrix::zeros(3, 3);
    let (mut worst_g, mut worst_h) = (0.0f64, 0.0f64);
    for i in 0..4000 {
        let t = i as f64 / 4000.0 * 6.0 - 3.0;
        for x in [[t, 0.3 * t, -0.5 * t], [0.0, 0.0, t], [t, 0.0, 0.0]] {
            k.gradient(&x, &[0.0; 3], &mut g);
            k.hessian(&x, &[0.0; 3], &mut h);
            worst_g = worst_g.max(g.iter().map(|v| v * v).sum::<f64>().sqrt());
            worst_h = worst_h.max(h.clone().symmetric_eigen().eigenvalues.amax());
        }
    }
    assert!(
        worst_g <= lip.value * (1.0 + 1e-12),
        "{worst_g} > {}",
        lip.value
    );
    assert!(
        worst_h <= lip.gradient * (1.0 + 1e-12),
        "{worst_h} > {}",
        lip.gradient
    );
    // Along the shortest lengthscale both are attained (to the sampling resolution).
    assert!(worst_g >= 0.999 * lip.value, "{worst_g} vs {}", lip.value);
    assert!(
        worst_h >= 0.999 * lip.gradient,
        "{worst_h} vs {}",
        lip.gradient
    );
}

/// `t ↦ k^{∂j}(x(t), 0)` and `t ↦ ∂⁴k/∂x_l∂x'_l∂x_j∂x'_j (x(t), 0)` along a line: their sampled
/// slopes stay below the constants, and the diagonal values equal the stated prior stds².
#[test]
fn derivative_constants_bound_the_derivative_kernels() {
    let k = Matern52::new(0.9, vec![0.6, 1.1]).unwrap();
    let c = k.derivative_constants(&Bounds::unbounded(2)).unwrap();
    let mut h = DMatrix::zeros(2, 2);
    // k^{∂j}(x, x).
    k.cross_hessian(&[0.3, 0.1], &[0.3, 0.1], &mut h);
    for j in 0..2 {
        assert!((h[(j, j)].sqrt() - c.derivative_std_max[j]).abs() < 1e-12);
    }
    let dir = |t: f64, a: f64| [t * a.cos(), t * a.sin()];
    let cross = |x: [f64; 2], j: usize| {
        let mut m = DMatrix::zeros(2, 2);
        k.cross_hessian(&x, &[0.0, 0.0], &mut m);
        m[(j, j)]
    };
    // ∂⁴k/∂x_l²∂x_j² (= the 4th-order kernel at (x, 0)) by a second difference of H_jj along l.
    let fourth = |x: [f64; 2], l: usize, j: usize| {
        let e = 2e-4;
        let mut xp = x;
        xp[l] += e;
        let mut xm = x;
        xm[l] -= e;
        -(cross(xp, j) - 2.0 * cross(x, j) + cross(xm, j)) / (e * e)
    };
    for j in 0..2 {
        for angle in [0.0, 0.4, 1.1, std::f64::consts::FRAC_PI_2, 2.5] {
            let slope = (1..600)
                .map(|i| {
                    let t = -3.0 + 6.0 * i as f64 / 600.0;
                    let (a, b) = (dir(t + 1e-5, angle), dir(t - 1e-5, angle));
                    ((cross(a, j) - cross(b, j)) / 2e-5).abs()
                })
                .fold(0.0, f64::max);
            assert!(
                slope <= c.derivative_lipschitz[j] * (1.0 + 1e-6),
                "k^∂{j} slope {slope} > {}",
                c.derivative_lipschitz[j]
            );
        }
        for l in 0..2 {
            let at_zero = fourth([0.0, 0.0], l, j);
            let expect = c.second_derivative_std_max[(l, j)].powi(2);
            assert!(
                (at_zero - expect).abs() < 2e-3 * expect,
                "({l},{j}): {at_zero} vs {expect}"
            );
            for angle in [0.0, 0.7, std::f64::consts::FRAC_PI_2, 2.2] {
                let slope = (1..300)
                    .map(|i| {
                        let t = -2.0 + 4.0 * i as f64 / 300.0 + 1e-3;
                        let h = 1e-2;
                        ((fourth(dir(t + h, angle), l, j) - fourth(dir(t - h, angle), l, j))
                            / (2.0 * h))
                            .abs()
                    })
                    .fold(0.0, f64::max);
                assert!(
                    slope <= c.second_derivative_lipschitz[(l, j)] * 1.02,
                    "4th-order ({l},{j}) slope {slope} > {}",
                    c.second_derivative_lipschitz[(l, j)]
                );
            }
        }
    }
}

/// The GP's Theorem-3 constants (value and Jacobian) are finite with this kernel.
#[test]
fn the_gp_bound_constants_work_with_the_kernel() {
    let k = Matern52::new(0.5, vec![0.8]).unwrap();
    let inputs = DMatrix::from_fn(1, 20, |_, i| -2.0 + 4.0 * i as f64 / 19.0);
    let targets = DVector::from_fn(20, |i, _| -0.5 * inputs[(0, i)]);
    let gp = GpOutput::fit(Box::new(k), 0.01, inputs, targets).unwrap();
    let domain = Bounds::from_slices(&[-2.0], &[2.0]).unwrap();
    let c = output_constants(&gp, &domain, 1, &BoundSettings::with_delta(0.01)).unwrap();
    assert!(c.gamma.is_finite() && c.gamma > 0.0);
    assert!(c.gamma_entry.iter().all(|g| g.is_finite() && *g > 0.0));
    // The posterior mean fits the linear data closely inside the box.
    assert!((gp.mean(&[0.5]) + 0.25).abs() < 0.02, "{}", gp.mean(&[0.5]));
}

#[test]
fn bad_hyperparameters_name_their_key() {
    assert!(
        matches!(Matern52::new(-1.0, vec![1.0]), Err(Error::InvalidSetting { ref name, .. }) if name == "signal_std")
    );
    assert!(Matern52::new(1.0, vec![]).is_err());
    let p = Matern52Params {
        signal_std: 1.0,
        lengthscales: Some(vec![1.0, 2.0]),
    };
    assert!(
        matches!(Matern52::from_params(&p, 3), Err(Error::InvalidSetting { ref name, .. }) if name == "lengthscales")
    );
    assert_eq!(
        Matern52::from_params(&p, 2).unwrap().lengthscales(),
        &[1.0, 2.0]
    );
}
