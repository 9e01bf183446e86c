//! The projection operator of the L1 adaptation law (theory.md §5.2; Hovakimyan & Cao 2010,
//! App. B).
//!
//! With the convex `f_p(θ) = ((ε_θ + 1)‖θ‖² − θ_max²)/(ε_θ θ_max²)`,
//! `∇f_p = 2(ε_θ + 1)θ/(ε_θ θ_max²)`:
//! `Proj(θ, y) = y − ∇f_p∇f_pᵀ y f_p(θ)/‖∇f_p‖²` when `f_p(θ) > 0` and `yᵀ∇f_p > 0`, else `y`.
//! It keeps `‖θ‖ ≤ θ_max` invariant and satisfies `(θ − θ*)ᵀ(Proj(θ, y) − y) ≤ 0` for every
//! `‖θ*‖ ≤ θ_max/√(1 + ε_θ)`.

use nalgebra::DVector;

/// `Proj(θ, y)` with bound `θ_max` and tolerance `ε_θ`, written into `out`.
pub fn project(
    theta: &DVector<f64>,
    y: &DVector<f64>,
    theta_max: f64,
    epsilon: f64,
    out: &mut DVector<f64>,
) {
    out.copy_from(y);
    let t2 = theta.norm_squared();
    let fp = ((epsilon + 1.0) * t2 - theta_max * theta_max) / (epsilon * theta_max * theta_max);
    if fp <= 0.0 || t2 == 0.0 {
        return;
    }
    // ∇f_p ∝ θ, so the rank-one correction only needs θ's direction.
    let y_dot_theta = y.dot(theta);
    if y_dot_theta <= 0.0 {
        return;
    }
    out.axpy(-fp * y_dot_theta / t2, theta, 1.0);
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(256))]

        /// `(θ − θ*)ᵀ(Proj(θ, y) − y) ≤ 0` for `‖θ*‖ ≤ θ_max/√(1+ε)`, and the flow never
        /// leaves the ball: at the boundary the projected direction does not point outwards.
        #[test]
        fn projection_properties(
            t in proptest::collection::vec(-2.0f64..2.0, 3),
            y in proptest::collection::vec(-5.0f64..5.0, 3),
            s in proptest::collection::vec(-1.0f64..1.0, 3),
        ) {
            let (theta_max, eps) = (1.5, 0.1);
            let mut theta = DVector::from_vec(t);
            if theta.norm() > theta_max {
                theta *= theta_max / theta.norm();
            }
            let mut star = DVector::from_vec(s);
            if star.norm() > 1e-9 {
                star *= (theta_max / (1.0f64 + eps).sqrt()) / star.norm() * 0.999;
            }
            let y = DVector::from_vec(y);
            let mut p = DVector::zeros(3);
            project(&theta, &y, theta_max, eps, &mut p);
            prop_assert!((&theta - &star).dot(&(&p - &y)) <= 1e-12);
            if (theta.norm() - theta_max).abs() < 1e-12 {
                prop_assert!(p.dot(&theta) <= 1e-9);
            }
        }
    }

    #[test]
    fn inside_the_inner_ball_it_is_the_identity() {
        let theta = DVector::from_vec(vec![0.1, 0.2]);
        let y = DVector::from_vec(vec![3.0, -1.0]);
        let mut p = DVector::zeros(2);
        project(&theta, &y, 1.0, 0.1, &mut p);
        assert_eq!(p, y);
    }
}
