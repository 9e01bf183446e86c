//! Tube certification (theory.md §6): the closed-form bandwidth meets its condition with
//! equality, the minimal Γ likewise, learning shrinks ρ with ω and Γ fixed, the UUB decays to
//! its limit, and impossible requests are errors with the numbers.

mod tube_common;

use cl1::Error;
use cl1::certify::{
    LawParameters, LawRequest, TubeCertificate, TubeRequest, derive, design, minimal_bandwidth,
    minimal_rate, recertify, ultimate_bound, zeta_adaptation, zeta_omega,
};
use tube_common::car_like_constants as constants;

fn projection() -> LawRequest {
    LawRequest::Projection {
        rate: None,
        epsilon_theta: 0.1,
        a_s: 10.0,
    }
}

#[test]
fn minimal_bandwidth_and_rate_meet_their_conditions_with_equality() {
    let c = constants(0.4)(0.5).unwrap();
    let law = LawParameters::Projection {
        rate: 1.0,
        epsilon_theta: 0.1,
        a_s: 10.0,
    };
    let d = derive(&c, &law).unwrap();
    let eps = 0.05;
    let w = minimal_bandwidth(&c, &d, &law, eps);
    assert!((zeta_omega(&c, &d, &law, w) - eps).abs() < 1e-12 * (1.0 + eps));
    assert!(
        zeta_omega(&c, &d, &law, 0.99 * w) > eps && zeta_omega(&c, &d, &law, 1.01 * w) < eps,
        "ζ_ω decreases in ω"
    );
    let rho_a = 0.02;
    let g = minimal_rate(&c, &law, w, rho_a).unwrap();
    let at = LawParameters::Projection {
        rate: g,
        epsilon_theta: 0.1,
        a_s: 10.0,
    };
    let z = zeta_adaptation(&c, &derive(&c, &at).unwrap(), &at, w);
    assert!((z - rho_a).abs() < 1e-12, "ζ_Γ(Γ_min) = ρ_a: {z}");
}

#[test]
fn design_then_learning_shrinks_the_tube_without_retuning() {
    let request = TubeRequest {
        initial_error: 0.3,
        epsilon: 0.1,
        rho_a: 0.05,
        bandwidth: None,
        law: projection(),
    };
    let prior = design(&request, &mut constants(0.625)).unwrap();
    assert!(
        (prior.rho - (2.0 * 0.3 + 0.1 + 0.05)).abs() < 1e-12,
        "ρ = √(ᾱ/α̲) r₀ + ε + ρ_a"
    );
    assert!(prior.zeta_omega <= prior.epsilon && prior.zeta_adaptation <= prior.rho_a);
    assert!(prior.omega > prior.constants.lambda);
    // Re-certify with the learned (smaller) bound, ω and Γ unchanged.
    let learned = recertify(prior.omega, &prior.law, 0.3, 5.0, &mut constants(0.06)).unwrap();
    assert_eq!(learned.omega, prior.omega);
    assert_eq!(learned.law, prior.law);
    assert!(
        learned.rho < prior.rho,
        "learning shrinks ρ: {} → {}",
        prior.rho,
        learned.rho
    );
    // The fixed point is consistent: the constants were evaluated at the returned ρ.
    let c = constants(0.06)(learned.rho).unwrap();
    let d = derive(&c, &learned.law).unwrap();
    assert!((zeta_omega(&c, &d, &learned.law, learned.omega) - learned.zeta_omega).abs() < 1e-8);
    // Re-certifying the prior bound itself gives a tube no larger than the design.
    let same = recertify(prior.omega, &prior.law, 0.3, 5.0, &mut constants(0.625)).unwrap();
    assert!(same.rho <= prior.rho + 1e-9);
}

#[test]
fn the_ultimate_bound_decays_to_its_limit_and_the_certificate_samples_it() {
    let request = TubeRequest {
        initial_error: 0.3,
        epsilon: 0.1,
        rho_a: 0.05,
        bandwidth: None,
        law: projection(),
    };
    let sol = design(&request, &mut constants(0.2)).unwrap();
    let times: Vec<f64> = (0..=100).map(|k| 0.1 * k as f64).collect();
    let cert = TubeCertificate::new(sol.clone(), 0.01, &times, "m".into(), "d".into()).unwrap();
    assert!(
        cert.uub.windows(2).all(|w| w[1].1 <= w[0].1 + 1e-15),
        "δ̂ is non-increasing"
    );
    assert!(cert.uub.iter().all(|&(_, r)| r <= cert.rho));
    let d = derive(&sol.constants, &sol.law).unwrap();
    let limit = ultimate_bound(&sol.constants, &d, &sol.law, sol.omega, sol.rho_a, 0.3, 1e6);
    assert!((cert.uub.last().unwrap().1 - limit).abs() < 1e-3 * limit.max(1e-9) + 5e-5);
    assert!(limit < cert.rho);
    assert!((cert.radius_at(0.05) - 0.5 * (cert.uub[0].1 + cert.uub[1].1)).abs() < 1e-12);
    let json = serde_json::to_string(&cert).unwrap();
    assert!(json.contains("\"rho\"") && json.contains("[DER]"));
}

#[test]
fn piecewise_constant_law_is_checked_at_its_sample_period() {
    let ok = TubeRequest {
        initial_error: 0.3,
        epsilon: 0.1,
        rho_a: 0.05,
        bandwidth: None,
        law: LawRequest::PiecewiseConstant {
            sample_period: 1e-3,
            a_s: 10.0,
        },
    };
    let sol = design(&ok, &mut constants(0.4)).unwrap();
    assert!(sol.zeta_adaptation <= 0.05);
    // A much longer sample period cannot meet ρ_a: a clear error with the numbers.
    let slow = TubeRequest {
        law: LawRequest::PiecewiseConstant {
            sample_period: 0.2,
            a_s: 10.0,
        },
        ..ok
    };
    // (At T = 0.2 s the sampled filter's floor already misses ε: ζ_ω ≥ sΔ_h̃(e^{λT} − 1)/λ.)
    match design(&slow, &mut constants(0.4)) {
        Err(Error::Infeasible { details, .. }) => assert!(
            (details.contains("ζ_Ts") && details.contains("ρ_a"))
                || (details.contains("ζ_ω") && details.contains("ε")),
            "{details}"
        ),
        other => panic!("expected Infeasible, got {other:?}"),
    }
}

#[test]
fn impossible_requests_are_errors_with_the_numbers() {
    let given = TubeRequest {
        initial_error: 0.3,
        epsilon: 0.1,
        rho_a: 0.05,
        bandwidth: Some(1.5),
        law: projection(),
    };
    match design(&given, &mut constants(0.625)) {
        Err(e @ Error::Infeasible { .. }) => {
            let msg = e.to_string();
            assert!(
                msg.contains("ω = 1.5") && msg.contains("smallest admissible ω"),
                "{msg}"
            );
            assert!(e.is_bad_input());
        }
        other => panic!("expected Infeasible, got {other:?}"),
    }
    let low_rate = TubeRequest {
        law: LawRequest::Projection {
            rate: Some(1.0),
            epsilon_theta: 0.1,
            a_s: 10.0,
        },
        bandwidth: None,
        ..given
    };
    assert!(matches!(
        design(&low_rate, &mut constants(0.625)),
        Err(Error::Infeasible { .. })
    ));
    // ω fixed below λ: no tube.
    let law = LawParameters::Projection {
        rate: 1e6,
        epsilon_theta: 0.1,
        a_s: 10.0,
    };
    assert!(recertify(0.5, &law, 0.3, 5.0, &mut constants(0.1)).is_err());
}

#[test]
fn the_state_rate_takes_the_tighter_of_the_general_and_the_along_plan_forms() {
    let mut c = constants(0.4)(0.3).unwrap();
    c.input_drift_norm = 9.81;
    c.input_b_norm = 2.0;
    c.input_b_dir_norm = 1.5;
    c.input_drift_lipschitz = 10.0;
    let theta = 0.2;
    let general = 9.81 + 2.0 * (c.u_d + c.u_feedback) + 1.5 * (theta + c.h_tilde);
    assert!((c.state_rate(theta) - general).abs() < 1e-12);
    // A hovering plan: drift and input cancel, ‖ẋ_d,I‖ = 0.5.
    c.reference_rate = Some(0.5);
    let along = 0.5 + 10.0 * c.rho + 2.0 * c.u_feedback + 1.5 * (theta + c.h_tilde);
    assert!(along < general);
    assert!((c.state_rate(theta) - along).abs() < 1e-12);
    // A plan rate above the general bound is never used.
    c.reference_rate = Some(1e3);
    assert!((c.state_rate(theta) - general).abs() < 1e-12);
}

#[test]
fn the_piecewise_constant_theta_max_solves_its_fixed_point() {
    let mut c = constants(0.4)(0.3).unwrap();
    c.reference_rate = Some(0.7);
    c.input_drift_lipschitz = 4.0;
    let (ts, a_s) = (2e-3, 10.0);
    let law = LawParameters::PiecewiseConstant {
        sample_period: ts,
        a_s,
    };
    c.pinv_drift_jacobian = 2.0;
    c.predictor_hold_base = 3.0;
    c.predictor_hold_slope = 0.5;
    let d = derive(&c, &law).unwrap();
    // θ = Δ + ē(θ) with (theory.md §6.8, y = a_sT, gT = y/(e^y − 1), |c₀| = gT − e^{−y})
    // ē = [(1 − e^{−y})Δ + (T/2)Δ_∂h̃Δ_ẋ(θ) + gT(T/2)Δ_p(θ)]/(1 − |c₀|),
    // Δ_p(θ) = Δ_p⁰ + Δ_p¹(θ + Δ) + sup‖∂ν‖Δ_ẋ(θ).
    let y = a_s * ts;
    let gt = y / (y.exp() - 1.0);
    let c0 = gt - (-y).exp();
    let theta = d.theta_max;
    let p = 3.0 + 0.5 * (theta + c.h_tilde) + c.mean_jacobian * c.state_rate(theta);
    let e = ((1.0 - (-y).exp()) * c.h_tilde
        + 0.5 * ts * c.h_tilde_jacobian * c.state_rate(theta)
        + gt * 0.5 * ts * p)
        / (1.0 - c0);
    assert!(
        (theta - (c.h_tilde + e)).abs() < 1e-12,
        "{theta} vs {}",
        c.h_tilde + e
    );
    assert!((d.adaptation_error - e).abs() < 1e-12);
    let held = d.sampled_data.unwrap();
    assert!((held.predictor_hold - gt * 0.5 * ts * p / (1.0 - c0)).abs() < 1e-15);
}
