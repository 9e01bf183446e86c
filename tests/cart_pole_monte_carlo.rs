//! Monte Carlo of the natural cart-pole (state-dependent `B(θ)`, issue #21): the shipped
//! `worlds/cart_pole.toml` certifies every mode, plans, and each of its three certified modes
//! (`cl1` and `cl1_gp` at N = 25 and 100, the projection law) keeps 60 seeded runs inside
//! their tubes — `ρ`, `rho_position`, every coordinate margin and the decaying bound — without
//! saturating, from initial errors filling the certified `r₀` (every other run at a vertex of
//! the initial-error box). 60 runs without a violation put the one-sided 95 % Clopper–Pearson
//! bound on a mode's violation probability at `1 − 0.05^{1/60} ≈ 0.049`; the 180 runs of the
//! three modes together at 0.017.
//!
//! What this world needed to get there (each pinned here): the planner's first guess is the
//! straight line (the trim rollout tips the pole on the learned model), the plan ends at rest
//! of the learned model (`end_at_rest`), so the runs go on for `extra_time` = 2 s after it
//! inside the same tubes, and the projection law's sub-steps keep `μ̂` in
//! its ball and compare the predictor with the measured state interpolated over the control
//! period (framework/tests/l1.rs pins both).

mod common;

use common::{repo_root, results, write};

/// Runs per mode: enough for a Clopper–Pearson bound below 5 % per mode, about 40 s of
/// release tracking on the 2-core CI machine (the projection law's sub-steps at Γ = 1.3·10¹¹
/// make a cart-pole run ~0.2 s of CPU).
const RUNS: usize = 60;

/// The shipped world, `runs = RUNS`, with initial errors drawn half at the vertices of the
/// box (`initial_error_draw = "mixed"`, `‖e‖ = r₀`, the largest error the certificate covers).
fn world() -> String {
    let text = std::fs::read_to_string(repo_root().join("worlds/cart_pole.toml")).unwrap();
    let mut out = String::new();
    for line in text.lines() {
        if line.starts_with("runs = ") {
            out.push_str(&format!("runs = {RUNS}\n"));
        } else if line.starts_with("file = \"metrics/") {
            // The metric beside the shipped world, from the temporary copy.
            let metric = repo_root().join("worlds/metrics/cart_pole.json");
            out.push_str(&format!("file = {:?}\n", metric.display().to_string()));
        } else if line.starts_with("initial_error = ") {
            out.push_str(line);
            out.push_str("\ninitial_error_draw = \"mixed\"\n");
        } else {
            out.push_str(line);
            out.push('\n');
        }
    }
    assert!(out.contains(&format!("runs = {RUNS}")) && out.contains("initial_error_draw"));
    assert!(
        out.contains("worlds/metrics/cart_pole.json\""),
        "the metric line moved"
    );
    out
}

#[test]
fn sixty_cart_pole_runs_per_certified_mode_stay_in_their_tubes() {
    let dir = tempfile::tempdir().unwrap();
    let path = write(dir.path(), "cart_pole.toml", &world());
    let out = dir.path().join("out");
    let started = std::time::Instant::now();
    let o = common::cl1(&[
        "run",
        path.to_str().unwrap(),
        "--modes",
        "cl1,cl1_gp",
        "--traces",
        "failed",
        "--out",
        out.to_str().unwrap(),
        "--quiet",
    ]);
    eprintln!(
        "cart-pole Monte Carlo: {} runs in {:.1} s",
        3 * RUNS,
        started.elapsed().as_secs_f64()
    );
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    );
    let r = results(&out);
    let modes = r["modes"].as_array().unwrap();
    let labels: Vec<&str> = modes.iter().map(|m| m["label"].as_str().unwrap()).collect();
    assert_eq!(labels, ["cl1", "cl1_gp_n25", "cl1_gp_n100"]);
    for m in modes {
        let (label, s) = (&m["label"], &m["summary"]);
        assert_eq!(m["certified"], true, "{label}");
        assert_eq!(s["runs"], RUNS, "{label}");
        assert_eq!(s["reached_goal"], RUNS, "{label}: {s}");
        for key in [
            "tube_violations",
            "runs_with_tube_violations",
            "runs_with_position_violations",
            "runs_with_coordinate_violations",
            "runs_with_uub_violations",
            "runs_outside_a_tube",
            "saturated_steps",
            "guarantee_void",
            "collisions",
        ] {
            assert_eq!(s[key], 0, "{label}: {key} in {s}");
        }
        assert!(s["max_error_over_rho"].as_f64().unwrap() < 1.0, "{s}");
        assert!(
            s["max_position_error_over_rho_position"].as_f64().unwrap() < 1.0,
            "{s}"
        );
        // No violation in RUNS runs: the 95 % upper bound is 1 − 0.05^{1/RUNS}, below 5 %.
        let u = s["violation_rate_upper_95"].as_f64().unwrap();
        assert!(
            (u - (1.0 - 0.05f64.powf(1.0 / RUNS as f64))).abs() < 1e-12,
            "{s}"
        );
        assert!(u < 0.05, "{label}: {u}");
        // The runs start off the plan (the spread is real).
        assert!(s["mean_max_error"].as_f64().unwrap() > 1e-3, "{s}");
    }
    // Every odd run starts at a vertex of the box around x_d(0) = 0 in (θ, ω): |e_i| = 0.02.
    for run in modes[0]["runs"]
        .as_array()
        .unwrap()
        .iter()
        .skip(1)
        .step_by(2)
    {
        let x0: Vec<f64> = run["x0"]
            .as_array()
            .unwrap()
            .iter()
            .map(|v| v.as_f64().unwrap())
            .collect();
        assert_eq!((x0[0], x0[2]), (0.0, 0.0), "p and v start on the plan");
        assert!(
            (x0[1].abs() - 0.02).abs() < 1e-12 && (x0[3].abs() - 0.02).abs() < 1e-12,
            "{x0:?}"
        );
    }
    // The figures name the cart-pole's coordinates (p [m], θ [rad]), not x [m] / y [m], and
    // call its tube what it is: ρ bounds ‖x − x_d‖, and the (p, θ) tube has no length unit.
    let tracks = std::fs::read_to_string(out.join("tracks.svg")).unwrap();
    let lines = |text: &str, line: &str| text.lines().filter(|l| *l == line).count();
    assert_eq!(lines(&tracks, "p [m]"), 3, "one x axis per panel");
    assert_eq!(lines(&tracks, "theta [rad]"), 3);
    assert_eq!(lines(&tracks, "x [m]") + lines(&tracks, "y [m]"), 0);
    assert!(
        tracks.contains("cl1: ρ = 0.207 on ‖x − x_d‖, (p, theta) tube 0.111"),
        "{}",
        tracks
            .lines()
            .filter(|l| l.contains("ρ"))
            .collect::<Vec<_>>()
            .join("\n")
    );
}
