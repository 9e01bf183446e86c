//! Shared fixtures of the certification tests: synthetic tube constants.

use cl1::certify::TubeConstants;

/// Car-like constants; `h_tilde` and the feedback bound grow mildly with ρ (bigger 𝕏_ρ).
pub fn car_like_constants(h_tilde: f64) -> impl FnMut(f64) -> cl1::Result<TubeConstants> {
    move |rho| {
        Ok(TubeConstants {
            alpha_lower: 0.5,
            alpha_upper: 2.0,
            lambda: 1.0,
            theta_b: 1.2,
            b_pinv: 1.0,
            b_pinv_rate: 0.0,
            b_norm: 1.0,
            drift_norm: 2.5,
            input_drift_norm: 0.0,
            input_b_norm: 1.0,
            input_b_dir_norm: 1.0,
            h_tilde: h_tilde * (1.0 + 0.1 * rho),
            h_tilde_jacobian: 0.5 * h_tilde,
            u_d: 2.0,
            u_feedback: 3.0 * rho,
            rho,
            reference_rate: None,
            input_drift_lipschitz: 0.0,
            theta_b_full: 1.2,
            b_full_norm: 1.0,
            mean_jacobian: 0.0,
            pinv_drift_jacobian: 0.0,
            feedback_rate: 0.5 * rho,
            feedback_input_gain: 1.0,
            feedback_self_gain: 0.0,
            predictor_hold_base: 0.0,
            predictor_hold_slope: 0.0,
            provenance: Default::default(),
        })
    }
}
