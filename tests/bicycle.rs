//! Issue #31, deliverables 1 and 7: a car-like robot whose steering gain scales with the speed
//! it also actuates (`worlds/bicycle_field.toml`, theory.md §7.5) certifies, with `Δ_Ḃ†`
//! against its closed form, and 100 runs per certified mode stay in every tube.

mod common;

use common::{certify, cl1, repo_root, run_ok, write};
use serde_json::Value;

fn world() -> String {
    repo_root()
        .join("worlds/bicycle_field.toml")
        .to_str()
        .unwrap()
        .to_string()
}

fn constant(entry: &Value, name: &str) -> f64 {
    entry["constants"][name]["value"]
        .as_f64()
        .unwrap_or_else(|| panic!("{name}: {entry}"))
}

#[test]
fn the_bicycle_certifies_with_the_closed_form_rate_of_its_pseudo_inverse() {
    let (cert, _) = certify(&[&world()]);
    let entries = cert["certificates"].as_array().unwrap();
    assert_eq!(entries.len(), 3, "{cert}");
    // Δ_Ḃ† = sup|ν_a|/v² + (a_max + Δ_h̃)/v_min² with a_max = 3, v ∈ [1, 2] (theory.md §7.5).
    for e in entries {
        let rate = constant(e, "b_pinv_rate");
        let h = constant(e, "h_tilde");
        let input_part = 3.0 + h;
        if e["data_size"] == 0 {
            assert!(
                (rate - input_part).abs() <= 1e-9 * input_part,
                "{rate} vs {input_part}"
            );
        } else {
            let mean_sup = e["gp_bound"]["mean_sup"].as_f64().unwrap();
            assert!(rate >= input_part, "{rate} < {input_part}");
            assert!(rate <= input_part + mean_sup * (1.0 + 1e-9), "{rate}: {e}");
        }
        // The projection law, covering the continuous-time loop, says so.
        assert_eq!(e["covers"], "continuous_time", "{e}");
    }
    // ρ falls with data.
    let rho: Vec<f64> = entries.iter().map(|e| e["rho"].as_f64().unwrap()).collect();
    assert!(rho[0] > rho[1] && rho[1] > rho[2], "{rho:?}");
}

#[test]
fn a_hundred_bicycle_runs_per_certified_mode_stay_in_every_tube() {
    let dir = tempfile::tempdir().unwrap();
    let r = run_ok(
        &[
            &world(),
            "--runs",
            "100",
            "--modes",
            "cl1,cl1_gp",
            "--traces",
            "none",
        ],
        &dir.path().join("out"),
    );
    assert_eq!(
        r["certified_runs_safe"], true,
        "{}",
        r["certified_failures"]
    );
    for m in r["modes"].as_array().unwrap() {
        let (label, s) = (&m["label"], &m["summary"]);
        assert_eq!(s["runs"], 100, "{label}");
        for key in [
            "runs_outside_a_tube",
            "runs_outside_a_decaying_tube",
            "saturated_steps",
            "collisions",
            "geodesic_unproven_energy",
            "geodesic_outside_proven_set",
        ] {
            assert_eq!(s[key], 0, "{key} of {label}: {s}");
        }
        assert_eq!(s["reached_goal"], 100, "{label}: {s}");
        assert!(s["max_error_over_rho"].as_f64().unwrap() < 1.0, "{s}");
        // The runs do start off the plan.
        assert!(s["mean_max_error"].as_f64().unwrap() > 0.01, "{s}");
    }
}

#[test]
fn the_piecewise_constant_law_is_refused_by_check_and_certify_alike() {
    let shipped = std::fs::read_to_string(world()).unwrap();
    let text = shipped.replace(
        "law = \"projection\", adaptation_rate = 7.1e10,",
        "law = \"piecewise_constant\",",
    );
    assert_ne!(text, shipped, "the world's l1 line changed");
    let dir = tempfile::tempdir().unwrap();
    let path = write(dir.path(), "bicycle_pc.toml", &text);
    let path = path.to_str().unwrap();
    // `cl1 check` does not list certify or run, and says why as certify does.
    let check = cl1(&["check", path]);
    let summary = String::from_utf8_lossy(&check.stdout).into_owned();
    assert!(
        summary.contains("not certify (") && summary.contains("not run ("),
        "{summary}"
    );
    let certify = cl1(&[
        "certify",
        path,
        "--out",
        dir.path().join("out").to_str().unwrap(),
    ]);
    assert_eq!(certify.status.code(), Some(2));
    let refusal = String::from_utf8_lossy(&certify.stderr).into_owned();
    for words in ["state-dependent input matrix", "law = \"projection\""] {
        assert!(refusal.contains(words), "{refusal}");
        assert!(summary.contains(words), "{summary}");
    }
    assert!(
        !dir.path().join("out").exists(),
        "certify wrote output it refused"
    );
}
