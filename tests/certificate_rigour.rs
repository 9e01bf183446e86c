//! Every number of `certificate.json` says how it was obtained: `{value, method, rigorous}`
//! per constant, a per-entry `rigorous` that is true only when every constant is, and the
//! same flag in `cl1 run`'s results; `--suprema sampled` labels everything it samples.

mod common;

use common::{certify, cl1};

#[test]
fn every_constant_carries_its_method_and_the_flag_follows_them() {
    let (doc, stdout) = certify(&["worlds/dubins_forest.toml"]);
    for c in doc["certificates"].as_array().unwrap() {
        let constants = c["constants"].as_object().unwrap();
        let mut all_rigorous = true;
        for (name, k) in constants {
            assert!(k["value"].is_number(), "{name}: {k}");
            let method = k["method"].as_str().unwrap();
            let rigorous = k["rigorous"].as_bool().unwrap();
            assert_eq!(
                rigorous,
                !matches!(
                    method,
                    "sampled" | "sampled_local_ascent" | "sampled_verification" | "plan_knots"
                ),
                "{name}: {k}"
            );
            all_rigorous &= rigorous;
        }
        // A constant input matrix is exact; the car encloses its drift.
        assert_eq!(constants["b_norm"]["method"], "analytic");
        assert_eq!(constants["b_pinv"]["method"], "analytic");
        assert_eq!(constants["rho"]["method"], "given");
        assert_eq!(constants["u_d"]["method"], "plan");
        let listed = c["sampled_constants"].as_array().unwrap();
        assert_eq!(c["rigorous"], listed.is_empty(), "{c}");
        // The car's contraction condition is proven (C1 by branch and bound, Killing exact in
        // the coefficients), and with it the strong condition behind the feedback bound: every
        // constant of the forest is proven.
        assert_eq!(constants["lambda"]["method"], "branch_and_bound");
        assert_eq!(constants["u_feedback"]["method"], "derived", "{c}");
        assert!(all_rigorous, "{c}");
        assert_eq!(c["rigorous"], true);
        assert!(listed.is_empty(), "{listed:?}");
    }
    let prior = &doc["certificates"][0]["constants"];
    assert_eq!(prior["drift_norm"]["method"], "derived", "{prior}");
    assert_eq!(prior["drift_norm"]["rigorous"], true);
    assert!(stdout.contains("sampled?"), "{stdout}");
    assert!(stdout.contains("certificate: rigorous"), "{stdout}");
}

#[test]
fn sampled_suprema_are_labelled_and_never_above_the_rigorous_ones() {
    let (rig, _) = certify(&["worlds/quadrotor_bugtrap.toml"]);
    let (smp, _) = certify(&["worlds/quadrotor_bugtrap.toml", "--suprema", "sampled"]);
    for (r, s) in rig["certificates"]
        .as_array()
        .unwrap()
        .iter()
        .zip(smp["certificates"].as_array().unwrap())
    {
        for name in ["drift_norm", "input_drift_norm", "input_drift_lipschitz"] {
            let (a, b) = (&r["constants"][name], &s["constants"][name]);
            assert_eq!(b["method"], "sampled_local_ascent");
            assert!(
                a["value"].as_f64().unwrap() >= b["value"].as_f64().unwrap(),
                "{name}: rigorous {a} below sampled {b}"
            );
        }
        assert_eq!(s["rigorous"], false);
        // The quadrotor's drift moves its metric's coordinates: C1 stays verified on samples.
        assert_eq!(r["constants"]["lambda"]["method"], "sampled_verification");
    }
    let bad = cl1(&[
        "certify",
        "worlds/dubins_forest.toml",
        "--suprema",
        "sometimes",
    ]);
    assert_eq!(bad.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&bad.stderr).contains("--suprema"));
}
