//! The rate of the pseudo-inverse along the motion, `d/dt B†(x(t))`, for a state-dependent
//! `B` (theory.md §6.7).
//!
//! For `B` of full column rank, `B† = (BᵀB)⁻¹Bᵀ` has the directional derivative
//!
//! ```text
//! ∂_v B† = −B† (∂_v B) B† + (BᵀB)⁻¹ (∂_v B)ᵀ (I − B B†),    ∂_v B = Σ_k v_k ∂B/∂x_k,
//! ```
//!
//! Along the true motion `ẋ = f̄ + B(u + h̃)`, `d/dt B†(x(t)) = ∂_{f̄}B† + Σ_j (u_j + h̃_j)
//! ∂_{b_j}B†` (`b_j` the columns of `B`); the certificate bounds it with the actuator box and
//! `Δ_h̃` ([`super::pinv_rate_bound`]). When `B` depends only on coordinates it does not
//! actuate (`∂B/∂x_k ≠ 0` only where row k of `B` is zero, as for the cart-pole's `B(θ)`),
//! the input part vanishes and the rate is `∂_{f̄}B†(x)`, a function of the state alone.

use nalgebra::{DMatrix, DVector};

use crate::system::ControlAffineSystem;

/// `∂_v B†(x)` (`m × n`) by the closed form above; `db` is an `n × m` workspace.
pub fn pinv_derivative_along(
    system: &dyn ControlAffineSystem,
    x: &DVector<f64>,
    v: &DVector<f64>,
    db: &mut DMatrix<f64>,
) -> DMatrix<f64> {
    let (n, m) = (system.state_dim(), system.input_dim());
    let mut b = DMatrix::zeros(n, m);
    system.b(x, &mut b);
    let mut pinv = DMatrix::zeros(m, n);
    system.b_pinv(x, &mut pinv);
    let mut dv = DMatrix::zeros(n, m);
    for k in 0..n {
        if v[k] != 0.0 {
            system.db_dx(x, k, db);
            dv += v[k] * &*db;
        }
    }
    // (BᵀB)⁻¹ = B† B†ᵀ for full column rank.
    let gram_inv = &pinv * pinv.transpose();
    let residual = DMatrix::identity(n, n) - &b * &pinv;
    -(&pinv * &dv * &pinv) + gram_inv * dv.transpose() * residual
}

/// The coordinates `B` depends on that it also actuates, at `x`: `k` with
/// `‖∂B/∂x_k‖ > tol` and row k of `B(x)` non-zero. Empty is what [`pinv_derivative_along`]
/// along `f̄` needs to be the whole rate.
pub fn actuated_dependencies(
    system: &dyn ControlAffineSystem,
    x: &DVector<f64>,
    tol: f64,
) -> Vec<usize> {
    let (n, m) = (system.state_dim(), system.input_dim());
    let (mut b, mut db) = (DMatrix::zeros(n, m), DMatrix::zeros(n, m));
    system.b(x, &mut b);
    (0..n)
        .filter(|&k| {
            system.db_dx(x, k, &mut db);
            db.amax() > tol && b.row(k).amax() > 0.0
        })
        .collect()
}
