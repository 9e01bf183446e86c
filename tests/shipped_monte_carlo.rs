//! Issue #29, deliverable 6(d), and #30, deliverable 8: the shipped bug trap as it is (its
//! obstacles, plans, truth and 4 kHz controller), 300 runs per certified mode, stays in every
//! tube it certifies — `ρ`, `ρ_position`, every `ρ_i`, and
//! the decaying `ρ(t)`, `ρ_position(t)`, `ρ_i(t)` — without a saturated input, a collision or
//! a geodesic the proof does not cover, and each mode's 95 % Clopper–Pearson bound on the
//! probability of leaving a tube is below the certificate's `δ`.
//!
//! `#[ignore]`d: about 25 minutes of one core (run with `--ignored`; `CL1_SHIPPED_RUNS_BUGTRAP`
//! changes the count). The plain test run's `tests/monte_carlo.rs` runs the shipped forest's
//! 1000 runs per certified mode and 100 per mode of the quadrotor on a shorter, obstacle-free
//! hop.

mod common;

use common::{repo_root, run_ok};
use serde_json::Value;

fn runs(var: &str, default: usize) -> usize {
    std::env::var(var)
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(default)
}

/// Runs the shipped `world` with `n` runs of its certified modes and checks every mode.
fn every_certified_run_stays_in_its_tubes(world: &str, n: usize) {
    let dir = tempfile::tempdir().unwrap();
    let path = repo_root().join("worlds").join(world);
    let r = run_ok(
        &[
            path.to_str().unwrap(),
            "--runs",
            &n.to_string(),
            "--modes",
            "cl1,cl1_gp",
            "--traces",
            "failed",
        ],
        &dir.path().join("out"),
    );
    let delta = r["certificates"][0]["delta"].as_f64().unwrap();
    for m in r["modes"].as_array().unwrap() {
        check_mode(m, n, delta);
    }
    assert_eq!(r["certified_failures"].as_array().map_or(1, Vec::len), 0);
    assert_eq!(r["certified_runs_safe"], true);
}

fn check_mode(m: &Value, n: usize, delta: f64) {
    let (label, s) = (&m["label"], &m["summary"]);
    assert_eq!(m["certified"], true, "{label}");
    assert_eq!(s["runs"], n, "{label}");
    for key in [
        "tube_violations",
        "runs_with_position_violations",
        "runs_with_coordinate_violations",
        "runs_outside_a_tube",
        "runs_with_decaying_violations",
        "runs_with_decaying_position_violations",
        "runs_with_decaying_coordinate_violations",
        "runs_outside_a_decaying_tube",
        "saturated_steps",
        "guarantee_void",
        "collisions",
        "geodesic_capped_poor_quality",
        "geodesic_unproven_energy",
        "geodesic_outside_proven_set",
    ] {
        assert_eq!(s[key], 0, "{key} of {label}: {s}");
    }
    assert_eq!(s["reached_goal"], n, "{label}: {s}");
    for key in [
        "max_error_over_rho",
        "max_position_error_over_rho_position",
        "max_error_over_decaying",
        "max_position_error_over_decaying",
    ] {
        let v = s[key].as_f64().unwrap();
        assert!(v < 1.0, "{key} of {label}: {v}");
    }
    for key in [
        "violation_rate_upper_95",
        "decaying_violation_rate_upper_95",
    ] {
        let u = s[key].as_f64().unwrap();
        assert!(u < delta, "{key} of {label}: {u} ≥ δ = {delta}");
    }
    eprintln!(
        "{label}: {n} runs, max ‖e‖/ρ {:.3}, max ‖Pe‖/ρ_position(t) {:.3}, capped steps {}, \
         proof fallbacks {}",
        s["max_error_over_rho"],
        s["max_position_error_over_decaying"],
        s["geodesic_capped"],
        s["geodesic_proof_fallbacks"]
    );
}

#[test]
#[ignore = "900 bug-trap runs (about 1500 s of one core): run with --ignored"]
fn three_hundred_bug_trap_runs_per_certified_mode_stay_in_every_tube() {
    every_certified_run_stays_in_its_tubes(
        "quadrotor_bugtrap.toml",
        runs("CL1_SHIPPED_RUNS_BUGTRAP", 300),
    );
}
