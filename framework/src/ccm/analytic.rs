//! The analytic CCM of the Dubins car (theory.md §4.4), the test oracle of synthesis and
//! verification.
//!
//! For `f = (v cos θ, v sin θ, 0, 0)`, `B = [0; I₂]`, with `c = λ + κ`, `κ > 0`, `β > 0` and
//! `a⁻¹ = [−sin θ/v  cos θ/v; cos θ  sin θ]`:
//!
//! ```text
//! W(θ, v) = ⎡ I₂        −c a⁻ᵀ                  ⎤,    B⊥ᵀ(−∂_f W + AW + WAᵀ + 2λW)B⊥ = −2κ I₂.
//!           ⎣ −c a⁻¹    c² diag(1/v², 1) + β I₂ ⎦
//! ```
//!
//! Every entry lies in the car basis `{1, sin θ, cos θ, 1/v, sin θ/v, cos θ/v, 1/v², v}`, so
//! the metric is a [`Basis::CarTrig`] metric. Its eigenvalues depend on `v` only: `a⁻¹` has
//! singular values `1` and `1/v`, and each singular value `s` gives a `2 × 2` block
//! `[1 −cs; −cs c²s² + β]` with determinant `β` and trace `1 + β + c²s²`. The extreme
//! eigenvalues are those of the largest `s = max(1, 1/v_min)`:
//! `w̄ = (T + √(T² − 4β))/2`, `w̲ = β/w̄` with `T = 1 + β + c²s²`. For `λ = 1`, `κ = 0.5`,
//! `β = 1`, `v ∈ [1, 2]` this is `[0.25, 4]`, as theory.md §4.4 states.

use std::f64::consts::PI;

use nalgebra::{DMatrix, DVector};

use super::basis::Basis;
use super::metric::Metric;
use crate::error::{Error, Result};
use crate::numerics::Bounds;

/// The analytic car metric of theory.md §4.4 on the box `θ ∈ [−π, π]`, `v ∈ [v_min, v_max]`,
/// for the state `(p_x, p_y, θ, v)` of the built-in `dubins_car`.
pub fn analytic_car_metric(
    lambda: f64,
    kappa: f64,
    beta: f64,
    speed: (f64, f64),
) -> Result<Metric> {
    if !(kappa > 0.0 && beta > 0.0) {
        return Err(Error::setting(
            "kappa/beta",
            format!("need κ > 0 and β > 0, got {kappa}, {beta}"),
        ));
    }
    let (v_min, v_max) = speed;
    if !(v_min > 0.0 && v_max >= v_min) {
        return Err(Error::setting(
            "speed",
            format!("need 0 < v_min ≤ v_max, got [{v_min}, {v_max}]"),
        ));
    }
    let c = lambda + kappa;
    let z = || DMatrix::<f64>::zeros(4, 4);
    let mut w = vec![z(); 8];
    // Order: 1, sin θ, cos θ, 1/v, sin θ/v, cos θ/v, 1/v², v.
    let set = |m: &mut DMatrix<f64>, r: usize, col: usize, v: f64| {
        m[(r, col)] = v;
        m[(col, r)] = v;
    };
    set(&mut w[0], 0, 0, 1.0);
    set(&mut w[0], 1, 1, 1.0);
    set(&mut w[0], 2, 2, beta);
    set(&mut w[0], 3, 3, c * c + beta);
    set(&mut w[6], 2, 2, c * c);
    // W_{c⊥} = −c a⁻¹: rows (θ, v), columns (p_x, p_y).
    set(&mut w[4], 2, 0, c); // −c · (−sin θ / v)
    set(&mut w[5], 2, 1, -c); // −c · cos θ / v
    set(&mut w[2], 3, 0, -c); // −c · cos θ
    set(&mut w[1], 3, 1, -c); // −c · sin θ
    let s = (1.0 / v_min).max(1.0);
    let t = 1.0 + beta + c * c * s * s;
    let w_upper = 0.5 * (t + (t * t - 4.0 * beta).sqrt());
    let w_lower = beta / w_upper;
    let inf = f64::INFINITY;
    let domain = Bounds::new(
        DVector::from_column_slice(&[-inf, -inf, -PI, v_min]),
        DVector::from_column_slice(&[inf, inf, PI, v_max]),
    )?;
    Metric::new(
        "dubins_car",
        Basis::CarTrig {
            heading: 2,
            speed: 3,
        },
        w,
        lambda,
        (w_lower, w_upper),
        domain,
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn closed_form_matches_the_block_formula_and_bounds() {
        let metric = analytic_car_metric(1.0, 0.5, 1.0, (1.0, 2.0)).unwrap();
        let (lo, hi) = metric.w_bounds();
        assert!((lo - 0.25).abs() < 1e-12 && (hi - 4.0).abs() < 1e-12);
        let c = 1.5;
        for &(theta, v) in &[(0.3, 1.2), (-2.0, 1.9), (3.0, 1.0)] {
            let x = DVector::from_vec(vec![0.0, 0.0, theta, v]);
            let w = metric.w(&x);
            let (s, co) = theta.sin_cos();
            let a_inv = DMatrix::from_row_slice(2, 2, &[-s / v, co / v, co, s]);
            let mut expected = DMatrix::zeros(4, 4);
            expected.view_mut((0, 0), (2, 2)).fill_with_identity();
            expected.view_mut((2, 0), (2, 2)).copy_from(&(-c * &a_inv));
            expected
                .view_mut((0, 2), (2, 2))
                .copy_from(&(-c * a_inv.transpose()));
            let cc = DMatrix::from_diagonal(&DVector::from_vec(vec![
                c * c / (v * v) + 1.0,
                c * c + 1.0,
            ]));
            expected.view_mut((2, 2), (2, 2)).copy_from(&cc);
            assert!((&w - &expected).amax() < 1e-12);
            let eig = w.symmetric_eigenvalues();
            assert!(eig.min() >= lo - 1e-12 && eig.max() <= hi + 1e-12);
        }
    }
}
