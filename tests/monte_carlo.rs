//! Monte Carlo of the certificate: hundreds of seeded runs of the car (600 = 200 per certified
//! mode) and of the quadrotor (300 = 100 per certified mode) tracking a feasible reference in
//! an empty world, initial errors filling the certified `r₀` (every other run at a vertex of
//! the initial-error box, `‖e‖ = r₀`, the rest uniform in it), under the paper's uncertainty
//! and under others that share its prior bounds — zero violations of `ρ`, of `rho_position`
//! and of every coordinate margin, and no saturated input, in `cl1` and `cl1_gp`.

mod common;

use common::{cl1, repo_root, results, run_ok, write};
use serde_json::Value;

/// A shipped world without its obstacles: its `[planner]` table replaced by `planner` (if
/// given) and each line passed through `edit` (`None` keeps it).
fn empty_world(file: &str, planner: Option<&str>, edit: impl Fn(&str) -> Option<String>) -> String {
    let text = std::fs::read_to_string(repo_root().join("worlds").join(file)).unwrap();
    let mut out = String::new();
    let (mut in_obstacles, mut in_planner) = (false, false);
    for line in text.lines() {
        if line.starts_with("obstacles = [") {
            in_obstacles = true;
            out.push_str("obstacles = []\n");
            continue;
        }
        if in_obstacles {
            in_obstacles = line.trim() != "]";
            continue;
        }
        if let Some(p) = planner {
            if line.starts_with("[planner]") {
                in_planner = true;
                out.push_str(p);
                continue;
            }
            if in_planner && !line.starts_with('[') {
                continue;
            }
            in_planner = false;
        }
        out.push_str(&edit(line).unwrap_or_else(|| line.to_string()));
        out.push('\n');
    }
    assert!(out.contains("obstacles = []"));
    out
}

/// The forest's settings without the trees, a shorter reference, a wider initial spread.
fn empty_forest(truth: &str, runs: usize, modes: &str) -> String {
    let out = empty_world("dubins_forest.toml", None, |l| {
        Some(match l {
            l if l.starts_with("name = ") => "name = \"car_monte_carlo\"".to_string(),
            l if l.starts_with("goal = ") => {
                "goal = { position = [6.0, 1.0], radius = 0.3 }".to_string()
            }
            l if l.starts_with("horizon = ") => "horizon = 4.5".to_string(),
            l if l.starts_with("time_step = ") => "time_step = 0.045".to_string(),
            l if l.starts_with("runs = ") => format!("runs = {runs}"),
            l if l.starts_with("modes = ") => format!("modes = {modes}"),
            l if l.starts_with("initial_error = ") => {
                "initial_error = { position = 0.05, theta = 0.05, v = 0.05 }\ninitial_error_draw = \"mixed\""
                    .to_string()
            }
            _ => return None,
        })
    });
    let world = out.replace(
        "[truth]                      # what the simulator uses and the controller never sees\ntype = \"quadratic_drag\"\ncoefficient = 0.1",
        &format!("[truth]\n{truth}"),
    );
    assert!(world.contains(truth), "the truth was not replaced");
    world
}

fn run(world: &str, name: &str) -> Value {
    let dir = tempfile::tempdir().unwrap();
    let path = write(dir.path(), name, world);
    let out = dir.path().join("out");
    let o = cl1(&[
        "run",
        path.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--quiet",
    ]);
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    results(&out)
}

fn assert_all_in_tube(r: &Value, min_runs: usize) {
    for m in r["modes"].as_array().unwrap() {
        let s = &m["summary"];
        assert!(
            s["runs"].as_u64().unwrap() as usize >= min_runs,
            "{}",
            m["label"]
        );
        assert_eq!(s["tube_violations"], 0, "{}: {s}", m["label"]);
        assert_eq!(s["runs_with_position_violations"], 0, "{}: {s}", m["label"]);
        assert_eq!(
            s["runs_with_coordinate_violations"], 0,
            "{}: {s}",
            m["label"]
        );
        assert_eq!(s["saturated_steps"], 0, "{}: {s}", m["label"]);
        assert_eq!(s["runs_with_uub_violations"], 0, "{}: {s}", m["label"]);
        // Nor a decaying tube, in any direction (issue 30): ρ(t), ρ_position(t), every ρ_i(t).
        for key in [
            "runs_with_decaying_violations",
            "runs_with_decaying_position_violations",
            "runs_with_decaying_coordinate_violations",
            "runs_outside_a_decaying_tube",
        ] {
            assert_eq!(s[key], 0, "{key} of {}: {s}", m["label"]);
        }
        assert!(
            s["max_position_error_over_decaying"].as_f64().unwrap() < 1.0,
            "{s}"
        );
        // No run left a tube: the 95 % upper bound on the violation probability is
        // 1 − 0.05^{1/n} (about 3/n).
        assert_eq!(s["runs_outside_a_tube"], 0, "{}: {s}", m["label"]);
        let n = s["runs"].as_f64().unwrap();
        let u = s["violation_rate_upper_95"].as_f64().unwrap();
        assert!((u - (1.0 - 0.05f64.powf(1.0 / n))).abs() < 1e-12, "{s}");
        assert_eq!(s["collisions"], 0, "{}: {s}", m["label"]);
        assert!(s["max_error_over_rho"].as_f64().unwrap() < 1.0);
        assert!(s["max_position_error_over_rho_position"].as_f64().unwrap() < 1.0);

        // The spread is real: the runs start off the plan.
        assert!(s["mean_max_error"].as_f64().unwrap() > 0.001, "{s}");
    }
}

#[test]
fn two_hundred_car_runs_under_the_paper_drag_stay_in_their_tubes() {
    let world = empty_forest(
        "type = \"quadratic_drag\"\ncoefficient = 0.1",
        200,
        "[\"cl1\", \"cl1_gp\"]",
    );
    assert!(world.contains("obstacles = []") && world.contains("runs = 200"));
    let r = run(&world, "drag.toml");
    assert_eq!(r["modes"].as_array().unwrap().len(), 3);
    assert_all_in_tube(&r, 200);
    // Every odd run starts at a vertex of the box around x_d(0) = (0, 0, 0, 1.5):
    // ‖x₀ − x_d(0)‖ = r₀ = 0.1, the largest initial error the certificate covers.
    let start = [0.0, 0.0, 0.0, 1.5];
    for run in r["modes"][0]["runs"]
        .as_array()
        .unwrap()
        .iter()
        .skip(1)
        .step_by(2)
    {
        let x0 = run["x0"].as_array().unwrap();
        for (v, s) in x0.iter().zip(start) {
            assert!(
                ((v.as_f64().unwrap() - s).abs() - 0.05).abs() < 1e-12,
                "{run}"
            );
        }
    }
}

#[test]
fn other_admissible_uncertainties_with_the_prior_bounds_stay_in_the_cl1_tube() {
    // ‖h‖ ≤ 0.625 and ‖∂h/∂x‖ ≤ 0.5 on v ≤ 2.5, as [learning.prior_bound] states:
    // a turn-rate bias with an offset deceleration, and a forward push.
    for (name, truth) in [
        (
            "bias.toml",
            "type = \"speed_polynomial\"\nturn = [0.2]\naccel = [-0.25, -0.05]",
        ),
        (
            "push.toml",
            "type = \"speed_polynomial\"\nturn = [0.0, -0.1]\naccel = [0.0, 0.0, 0.08]",
        ),
    ] {
        let r = run(&empty_forest(truth, 100, "[\"cl1\"]"), name);
        assert_all_in_tube(&r, 100);
    }
}

/// The bug trap's quadrotor (thrust-axis uncertainty, its metric and certificate settings) in
/// an empty room, flying a short ALTRO hop.
fn empty_room_quadrotor(runs: usize) -> String {
    let metrics = repo_root().join("worlds/metrics");
    let out = empty_world(
        "quadrotor_bugtrap.toml",
        Some(
            "[planner]\ntype = \"altro\"\nhorizon = 4.0\ntime_step = 0.05\ntime_budget = 20.0\ntube_radius = 0.3\n\n",
        ),
        |l| {
            Some(match l {
                l if l.starts_with("name = ") => "name = \"quadrotor_monte_carlo\"".to_string(),
                l if l.starts_with("goal = ") => {
                    "goal = { position = [1.5, 0.8], radius = 0.2 }".to_string()
                }
                l if l.starts_with("runs = ") => format!("runs = {runs}"),
                l if l.starts_with("modes = ") => "modes = [\"cl1\", \"cl1_gp\"]".to_string(),
                l if l.starts_with("initial_error = ") => {
                    format!("{l}\ninitial_error_draw = \"mixed\"")
                }
                // The hop's faster plan raises the held feedback's rate: ζ_Ts = 0.187 at 4 kHz
                // (theory.md §6.8), so ρ_a is the smallest multiple of 0.02 above it.
                l if l.starts_with("rho_a = ") => "rho_a = 0.20".to_string(),
                l if l.starts_with("file = \"metrics/") => {
                    l.replace("metrics", metrics.to_str().unwrap())
                }
                _ => return None,
            })
        },
    );
    assert!(out.contains("type = \"altro\""));
    assert!(out.contains("type = \"pvtol_drag_offset\""));
    out
}

#[test]
fn a_hundred_quadrotor_runs_under_drag_and_thrust_offset_stay_in_their_tubes() {
    let r = run(&empty_room_quadrotor(100), "quad.toml");
    assert_eq!(r["modes"].as_array().unwrap().len(), 3);
    assert_all_in_tube(&r, 100);
}

/// The shipped forest, 1000 runs per certified mode (cl1 and both GP batches, 3000 runs) at
/// its ±10 cm spread: none leaves a tube, rises above its decaying bound or saturates, so the
/// one-sided 95 % Clopper–Pearson bound on the violation probability over initial states (for
/// the world's one fixed h) is 1 − 0.05^{1/1000} ≈ 0.003 — not a measurement of δ, which is
/// over the GP model of h (README, **Guarantee**). Only failed runs keep a trace; runs.csv has
/// every run.
#[test]
fn a_thousand_forest_runs_per_certified_mode_stay_in_their_tubes() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("forest");
    let r = run_ok(
        &[
            "worlds/dubins_forest.toml",
            "--modes",
            "cl1,cl1_gp",
            "--runs",
            "1000",
            "--traces",
            "failed",
        ],
        &out,
    );
    assert_eq!(r["modes"].as_array().unwrap().len(), 3);
    assert_all_in_tube(&r, 1000);
    for m in r["modes"].as_array().unwrap() {
        let u = m["summary"]["violation_rate_upper_95"].as_f64().unwrap();
        assert!(u < 0.01, "{}: {u}", m["label"]);
    }
    let table = std::fs::read_to_string(out.join("runs.csv")).unwrap();
    assert_eq!(table.lines().count(), 1 + 3000);
    assert_eq!(std::fs::read_dir(out.join("runs")).unwrap().count(), 0);
}
