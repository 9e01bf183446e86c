//! Every number of `certificate.json` says how it was obtained: `{value, method, rigorous}`
//! per constant, a per-entry `rigorous` that is true only when every constant is, and the
//! same flag in `cl1 run`'s results; `--suprema sampled` labels everything it samples.
//! A piecewise-constant certificate covers the sampled-data loop as it runs (theory.md §6.8:
//! predictor hold, feedback hold and filter delay counted); every entry and the command line
//! name the steps not yet proven and what the probability is over (issue 29).

mod common;

use common::{certify, cl1};
use serde_json::Value;

/// The steps no certificate counts yet, as `certificate.json` names them and as the command
/// line prints them (pinned here: a change of wording must be deliberate).
const UNCOUNTED: [(&str, &str); 2] = [
    ("reference_between_knots", "reference between knots"),
    ("rounding", "rounding margins"),
];

/// The sampled-data terms a piecewise-constant certificate counts.
const COUNTED: [(&str, &str); 3] = [
    ("predictor_hold", "predictor hold"),
    ("feedback_hold", "feedback hold"),
    ("filter_delay", "filter delay"),
];

/// The held feedback's rate constants: sampled on every piecewise-constant certificate (no
/// proven Lipschitz constant of the min-norm law, theory.md §6.8).
const FEEDBACK_RATES: [&str; 3] = ["feedback_input_gain", "feedback_rate", "feedback_self_gain"];

/// Every certificate entry of a piecewise-constant world says it covers the sampled-data loop,
/// what it does not count yet and what its probability is over, beside `rigorous`; its
/// sampled-data terms are recorded.
fn assert_scope(doc: &Value) {
    let names: Vec<&str> = UNCOUNTED.iter().map(|(n, _)| *n).collect();
    for c in doc["certificates"].as_array().unwrap() {
        assert!(c["rigorous"].is_boolean(), "{c}");
        assert_eq!(c["covers"], "sampled_data", "{c}");
        assert_eq!(c["uncounted"], serde_json::json!(names), "{c}");
        let p = c["probability"].as_str().unwrap();
        for needle in ["GP model of h", "known hyperparameters", "Assumption 4"] {
            assert!(p.contains(needle), "{p}");
        }
        assert_eq!(c["rigorous_means"], cl1::certify::RIGOROUS_MEANS);
        let terms = &c["derived"]["sampled_data"];
        for name in [
            "predictor_hold",
            "feedback_hold",
            "uncertainty_hold",
            "filter_lag",
        ] {
            let v = terms[name].as_f64().unwrap_or(f64::NAN);
            assert!(v.is_finite() && v >= 0.0, "{name}: {terms}");
        }
    }
    // The library's constants are the ones pinned here.
    assert_eq!(cl1::certify::UNCOUNTED.to_vec(), UNCOUNTED.to_vec());
    assert_eq!(cl1::certify::SAMPLED_DATA_TERMS.to_vec(), COUNTED.to_vec());
}

/// The terminal's rigour lines: the first as `first` begins, then the probability's meaning,
/// and a second naming the counted sampled-data terms and every step not yet proven.
fn assert_rigour_lines(stdout: &str, first: &str) {
    let at = stdout
        .find(first)
        .unwrap_or_else(|| panic!("no `{first}` in {stdout}"));
    let mut lines = stdout[at..].lines();
    let (one, two) = (lines.next().unwrap(), lines.next().unwrap_or_default());
    assert!(
        one.ends_with(
            "probability 1 − δ under the GP model of h with known hyperparameters (Assumption 4)"
        ),
        "{one}"
    );
    assert!(
        two.trim_start().starts_with(
            "covering the sampled-data loop (predictor hold, feedback hold, filter delay counted, theory.md §6.8); not yet proven: "
        ),
        "{two}"
    );
    for (_, words) in UNCOUNTED {
        assert!(two.contains(words), "`{words}` not in {two}");
    }
    // The old wording is gone: "rigorous" alone claims more than the proof covers.
    assert!(!stdout.contains("certificate: rigorous"), "{stdout}");
}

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
        // the coefficients), and with it the strong condition behind the feedback bound; the
        // car's drift is enclosed, so the predictor hold's constants are proven. Only the held
        // feedback's rates are sampled.
        assert_eq!(constants["lambda"]["method"], "branch_and_bound");
        assert_eq!(constants["u_feedback"]["method"], "derived", "{c}");
        assert_eq!(
            constants["pinv_drift_jacobian"]["method"],
            "branch_and_bound"
        );
        assert_eq!(constants["theta_b_full"]["rigorous"], true, "{c}");
        assert!(!all_rigorous, "{c}");
        assert_eq!(c["rigorous"], false);
        let names: Vec<&str> = listed.iter().map(|v| v.as_str().unwrap()).collect();
        let expected: Vec<String> = FEEDBACK_RATES
            .iter()
            .map(|n| format!("{n} (sampled)"))
            .collect();
        assert_eq!(names, expected, "{listed:?}");
    }
    let prior = &doc["certificates"][0]["constants"];
    assert_eq!(prior["drift_norm"]["method"], "derived", "{prior}");
    assert_eq!(prior["drift_norm"]["rigorous"], true);
    assert!(stdout.contains("sampled?"), "{stdout}");
    assert_scope(&doc);
    assert_rigour_lines(
        &stdout,
        "certificate: not rigorous; sampled: feedback_input_gain (sampled), feedback_rate (sampled), feedback_self_gain (sampled); ",
    );
}

#[test]
fn sampled_suprema_are_labelled_and_never_above_the_rigorous_ones() {
    let (rig, rig_stdout) = certify(&["worlds/quadrotor_bugtrap.toml"]);
    let (smp, _) = certify(&["worlds/quadrotor_bugtrap.toml", "--suprema", "sampled"]);
    // Not rigorous: what is sampled, then the same clauses as a proven certificate's.
    assert_scope(&rig);
    assert_scope(&smp);
    assert_rigour_lines(
        &rig_stdout,
        "certificate: not rigorous; sampled: feedback_input_gain (sampled), feedback_rate (sampled), feedback_self_gain (sampled), lambda (sampled_verification), u_feedback (sampled); ",
    );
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
