//! `cl1 plan WORLD [--rho R] --out DIR`: the outputs, their atomic directory, the exit
//! status (0 solved, 1 not solved with outputs written, 2 bad input) and the planner's
//! world-file errors with line and field.

mod common;

use common::{VALID_WORLD, cl1, write};

fn stderr(out: &std::process::Output) -> String {
    String::from_utf8_lossy(&out.stderr).to_string()
}

#[test]
fn planning_the_forest_writes_csv_json_and_svg_and_exits_0() {
    let dir = tempfile::tempdir().unwrap();
    let out_dir = dir.path().join("forest");
    let out = cl1(&[
        "plan",
        "worlds/dubins_forest.toml",
        "--out",
        out_dir.to_str().unwrap(),
    ]);
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    let csv = std::fs::read_to_string(out_dir.join("plan.csv")).unwrap();
    let mut lines = csv.lines();
    assert_eq!(lines.next(), Some("t,x_0,x_1,x_2,x_3,u_0,u_1"));
    let rows: Vec<Vec<f64>> = lines
        .map(|l| l.split(',').map(|v| v.parse().unwrap()).collect())
        .collect();
    assert_eq!(rows.len(), 101);
    assert!(rows.iter().all(|r| r.len() == 7));
    assert_eq!(rows[0][..5], [0.0, 0.0, 0.0, 0.0, 1.5]);
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out_dir.join("plan.json")).unwrap()).unwrap();
    assert_eq!(json["status"], "solved");
    assert_eq!(json["planner"], "altro");
    assert_eq!(json["rho"], 0.25);
    for key in [
        "cost",
        "duration",
        "path_length",
        "min_clearance_minus_rho",
        "iterations",
        "time",
    ] {
        assert!(json[key].is_number(), "{key}: {json}");
    }
    assert!(json["min_clearance_minus_rho"].as_f64().unwrap() >= 0.1);
    assert!((json["duration"].as_f64().unwrap() - 8.0).abs() < 1e-9);
    let svg = std::fs::read_to_string(out_dir.join("plan.svg")).unwrap();
    assert!(svg.starts_with("<svg") && svg.contains("planned path"));
    // Only the renamed directory is left next to it.
    let names: Vec<_> = std::fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name().into_string().unwrap())
        .collect();
    assert_eq!(names, ["forest"]);
    // Planning again replaces the directory.
    let again = cl1(&[
        "plan",
        "worlds/dubins_forest.toml",
        "--rho",
        "0.2",
        "--out",
        out_dir.to_str().unwrap(),
    ]);
    assert_eq!(again.status.code(), Some(0), "{}", stderr(&again));
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out_dir.join("plan.json")).unwrap()).unwrap();
    assert_eq!(json["rho"], 0.2);
}

#[test]
fn planning_the_bug_trap_draws_the_search_graph() {
    let dir = tempfile::tempdir().unwrap();
    let out_dir = dir.path().join("trap");
    let out = cl1(&[
        "plan",
        "worlds/quadrotor_bugtrap.toml",
        "--out",
        out_dir.to_str().unwrap(),
    ]);
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    let csv = std::fs::read_to_string(out_dir.join("plan.csv")).unwrap();
    assert!(csv.starts_with("t,x_0,x_1,x_2,x_3,x_4,x_5,u_0,u_1\n"));
    let svg = std::fs::read_to_string(out_dir.join("plan.svg")).unwrap();
    assert!(svg.contains("search tree"));
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out_dir.join("plan.json")).unwrap()).unwrap();
    assert_eq!(
        (json["status"].as_str(), json["planner"].as_str()),
        (Some("solved"), Some("bit_star"))
    );
}

#[test]
fn an_infeasible_plan_exits_1_and_still_writes_its_outputs() {
    let dir = tempfile::tempdir().unwrap();
    let out_dir = dir.path().join("too_wide");
    // ρ + r_vehicle = 0.85 m exceeds the start's 0.75 m clearance inside the trap.
    let out = cl1(&[
        "plan",
        "worlds/quadrotor_bugtrap.toml",
        "--rho",
        "0.6",
        "--out",
        out_dir.to_str().unwrap(),
    ]);
    assert_eq!(out.status.code(), Some(1), "{}", stderr(&out));
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out_dir.join("plan.json")).unwrap()).unwrap();
    assert_eq!(json["status"], "infeasible");
    assert!(json["detail"].as_str().unwrap().contains("start"), "{json}");
    assert!(out_dir.join("plan.csv").exists() && out_dir.join("plan.svg").exists());
}

#[test]
fn bad_plan_arguments_exit_2_and_write_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let out_dir = dir.path().join("out");
    let o = out_dir.to_str().unwrap();
    let negative = cl1(&[
        "plan",
        "worlds/dubins_forest.toml",
        "--rho",
        "-0.1",
        "--out",
        o,
    ]);
    assert_eq!(negative.status.code(), Some(2));
    assert!(stderr(&negative).contains("--rho"), "{}", stderr(&negative));
    // A tube wider than the speed range leaves no admissible state.
    let wide = cl1(&[
        "plan",
        "worlds/dubins_forest.toml",
        "--rho",
        "0.6",
        "--out",
        o,
    ]);
    assert_eq!(wide.status.code(), Some(2), "{}", stderr(&wide));
    let world = write(dir.path(), "no_planner.toml", VALID_WORLD);
    let none = cl1(&["plan", world.to_str().unwrap(), "--out", o]);
    assert_eq!(none.status.code(), Some(2));
    assert!(stderr(&none).contains("[planner]"), "{}", stderr(&none));
    assert!(!out_dir.exists());
}

#[test]
fn planner_settings_errors_name_the_line_and_field() {
    let dir = tempfile::tempdir().unwrap();
    let cases = [
        (
            "type = \"altro\"\nhorizon = 8.0\ntime_step = -0.1\n",
            "planner.time_step",
        ),
        (
            "type = \"altro\"\nhorizon = 8.0\ntime_step = 0.1\nsolver = { penalty_scaling = 0.5 }\n",
            "planner.solver.penalty_scaling",
        ),
        (
            "type = \"altro\"\nhorizon = 8.0\ntime_step = 0.1\nknots = 3\n",
            "knots",
        ),
        (
            "type = \"bit_star\"\ntime_step = 0.1\nsearch = { batch_size = 0 }\n",
            "planner.search.batch_size",
        ),
        (
            "type = \"altro\"\nhorizon = 8.0\ntime_step = 0.1\nend_at_rest = \"yes\"\n",
            "field `planner.end_at_rest`: expected `true` or `false`, got a string \"yes\"",
        ),
        (
            "type = \"bit_star\"\ntime_step = 0.1\nend_at_rest = 2\n",
            "field `planner.end_at_rest`: expected `true` or `false`, got an integer 2",
        ),
        (
            // The car's default v ≥ 1 leaves it no rest.
            "type = \"altro\"\nhorizon = 8.0\ntime_step = 0.1\nend_at_rest = true\n",
            "the state bounds exclude rest",
        ),
        ("type = \"rrt\"\n", "altro"),
    ];
    for (section, needle) in cases {
        let text = format!("{VALID_WORLD}\n[planner]\n{section}");
        let world = write(dir.path(), "bad.toml", &text);
        let out = cl1(&["check", world.to_str().unwrap()]);
        let err = stderr(&out);
        assert_eq!(out.status.code(), Some(2), "{section}: {err}");
        assert!(err.contains(needle), "expected `{needle}` in: {err}");
        assert!(err.contains("bad.toml:"), "a line number: {err}");
        if let Some(at) = text.find("end_at_rest") {
            let line = text[..at].lines().count() + 1;
            assert!(
                err.contains(&format!("bad.toml:{line}:")),
                "line {line} of end_at_rest: {err}"
            );
        }
    }
}

/// `end_at_rest = true` for a car that may stop (`v_min = −1`): the plan's last row is at
/// rest (`v = ω = a = 0`), which the reference holds after the end.
#[test]
fn planning_to_rest_ends_with_the_car_stopped() {
    let dir = tempfile::tempdir().unwrap();
    // The disc moved 0.1 m off the straight line: centred on it, ALTRO's first iterate (the
    // straight rollout) sits on the saddle of the symmetric problem, rest or no rest.
    let system = VALID_WORLD
        .replace(
            "type = \"dubins_car\"\n",
            "type = \"dubins_car\"\nv_min = -1.0\n",
        )
        .replace(
            "center = [3.0, 0.0], radius = 0.5",
            "center = [3.0, 0.1], radius = 0.5",
        );
    assert!(system.contains("v_min = -1.0") && system.contains("center = [3.0, 0.1]"));
    let text = format!(
        "{system}\n[planner]\ntype = \"altro\"\nhorizon = 6.0\ntime_step = 0.1\nend_at_rest = true\n"
    );
    let world = write(dir.path(), "rest.toml", &text);
    let out_dir = dir.path().join("rest");
    let out = cl1(&[
        "plan",
        world.to_str().unwrap(),
        "--out",
        out_dir.to_str().unwrap(),
    ]);
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    let csv = std::fs::read_to_string(out_dir.join("plan.csv")).unwrap();
    let last: Vec<f64> = csv
        .lines()
        .last()
        .unwrap()
        .split(',')
        .map(|v| v.parse().unwrap())
        .collect();
    // t, p_x, p_y, θ, v, ω, a
    assert!((last[0] - 6.0).abs() < 1e-9, "{last:?}");
    assert!(
        (last[1] - 6.0).abs() < 1e-3 && last[2].abs() < 1e-3,
        "{last:?}"
    );
    for (name, i) in [("v", 4), ("ω", 5), ("a", 6)] {
        assert!(last[i].abs() < 1e-3, "{name} = {} at the end", last[i]);
    }
}

/// With `--data-size N` the plan is made on the learned model `f + Bν`: the car's learned
/// drag ν_a ≈ −0.1 v² means the planned acceleration input carries about +0.1 v² more than
/// the nominal plan needs to hold its speed profile.
#[test]
fn planning_on_the_learned_mean_compensates_the_drag() {
    let dir = tempfile::tempdir().unwrap();
    let learned_dir = dir.path().join("learned");
    let out = cl1(&[
        "plan",
        "worlds/dubins_forest.toml",
        "--data-size",
        "25",
        "--out",
        learned_dir.to_str().unwrap(),
    ]);
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(learned_dir.join("plan.json")).unwrap())
            .unwrap();
    assert_eq!(json["data_size"], 25);
    assert_eq!(json["status"], "solved");
    // Along the plan, v̇ = a + ν_a(v) with ν_a ≈ −0.1 v²: re-derive v̇ from the states and
    // check that the inputs exceed it by the learned drag.
    let csv = std::fs::read_to_string(learned_dir.join("plan.csv")).unwrap();
    let rows: Vec<Vec<f64>> = csv
        .lines()
        .skip(1)
        .map(|l| l.split(',').map(|v| v.parse().unwrap()).collect())
        .collect();
    let mut worst: f64 = 0.0;
    for w in rows.windows(2).take(rows.len() - 2) {
        let (dt, v0, v1, a) = (w[1][0] - w[0][0], w[0][4], w[1][4], w[0][6]);
        let vdot = (v1 - v0) / dt;
        let drag = -0.1 * (0.5 * (v0 + v1)).powi(2);
        worst = worst.max((vdot - (a + drag)).abs());
    }
    assert!(
        worst < 0.02,
        "the plan's speed obeys a + ν(v) with the learned drag (worst {worst})"
    );
}
