//! Every malformed world file gets one message naming the file, the line and column where
//! known, and the field; exit status 2; no panic; nothing written.

mod common;

use common::{VALID_WORLD, cl1, write};

/// Runs `cl1 check` and `cl1 render` on `text`; both must exit 2 with a message containing
/// every needle, and `render` must write nothing.
fn rejects(text: &str, needles: &[&str]) -> String {
    rejects_with(text, &[], needles)
}

/// [`rejects`] with `files` (name, contents) written next to the world file.
fn rejects_with(text: &str, files: &[(&str, &str)], needles: &[&str]) -> String {
    let dir = tempfile::tempdir().unwrap();
    for (name, contents) in files {
        write(dir.path(), name, contents);
    }
    let world = write(dir.path(), "bad.toml", text);
    let out = cl1(&["check", world.to_str().unwrap()]);
    let stderr = String::from_utf8_lossy(&out.stderr).to_string();
    assert_eq!(out.status.code(), Some(2), "stderr: {stderr}");
    assert!(!stderr.contains("panicked"), "{stderr}");
    assert_eq!(stderr.trim().lines().count(), 1, "one message: {stderr}");
    eprintln!("{}", stderr.trim());
    assert!(stderr.contains("bad.toml"), "names the file: {stderr}");
    for n in needles {
        assert!(stderr.contains(n), "expected `{n}` in: {stderr}");
    }
    let figure = dir.path().join("figure.png");
    let render = cl1(&[
        "render",
        world.to_str().unwrap(),
        "--out",
        figure.to_str().unwrap(),
    ]);
    assert_eq!(render.status.code(), Some(2));
    assert_eq!(
        std::fs::read_dir(dir.path()).unwrap().count(),
        1 + files.len(),
        "nothing written besides the world"
    );
    stderr
}

fn replaced(from: &str, to: &str) -> String {
    assert!(VALID_WORLD.contains(from), "fixture lacks `{from}`");
    VALID_WORLD.replacen(from, to, 1)
}

#[test]
fn the_fixture_itself_is_valid() {
    let dir = tempfile::tempdir().unwrap();
    let world = write(dir.path(), "ok.toml", VALID_WORLD);
    let out = cl1(&["check", world.to_str().unwrap()]);
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
}

#[test]
fn toml_syntax_error() {
    rejects(&replaced("seed = 1", "seed = = 1"), &["bad.toml:2:"]);
}

#[test]
fn unknown_field() {
    let msg = rejects(
        &replaced("start = [", "colour = \"red\"\nstart = ["),
        &["bad.toml:13:1", "world.colour", "unknown field"],
    );
    assert!(msg.contains("bounds"), "lists the expected fields: {msg}");
}

#[test]
fn unknown_type_lists_the_known_ones() {
    rejects(
        &replaced("type = \"dubins_car\"", "type = \"unicycle\""),
        &[
            "bad.toml:5:",
            "system.type",
            "unicycle",
            "dubins_car",
            "planar_quadrotor",
        ],
    );
}

#[test]
fn unknown_shape_lists_the_known_ones() {
    rejects(
        &replaced("shape = \"circle\"", "shape = \"ellipse\""),
        &[
            "bad.toml:16:13",
            "world.obstacles[0]",
            "circle",
            "polygon",
            "wall",
        ],
    );
}

#[test]
fn wrong_state_length() {
    rejects(
        &replaced("start = [0.0, 0.0, 0.0, 1.5]", "start = [0.0, 0.0, 0.0]"),
        &["bad.toml:13:9", "world.start", "expected 4 values", "got 3"],
    );
}

#[test]
fn negative_radius() {
    rejects(
        &replaced("radius = 0.5", "radius = -0.5"),
        &["bad.toml:16:53", "world.obstacles[0].radius", "-0.5"],
    );
}

#[test]
fn non_finite_radius() {
    rejects(
        &replaced("radius = 0.5", "radius = nan"),
        &["world.obstacles[0].radius", "NaN"],
    );
    rejects(
        &replaced("radius = 0.5", "radius = inf"),
        &["world.obstacles[0].radius", "inf"],
    );
}

#[test]
fn empty_polygon() {
    rejects(
        &replaced(
            "vertices = [[4.0, -2.0], [5.0, -2.0], [4.5, -1.2]]",
            "vertices = []",
        ),
        &[
            "bad.toml:18:35",
            "world.obstacles[2].vertices",
            "at least 3 vertices",
        ],
    );
}

#[test]
fn non_convex_polygon() {
    rejects(
        &replaced(
            "vertices = [[4.0, -2.0], [5.0, -2.0], [4.5, -1.2]]",
            "vertices = [[4.0, -2.0], [5.0, -2.0], [4.5, -1.8], [4.5, -1.0]]",
        ),
        &["world.obstacles[2].vertices[", "convex"],
    );
}

#[test]
fn start_inside_an_obstacle() {
    rejects(
        &replaced(
            "center = [3.0, 0.0], radius = 0.5",
            "center = [0.2, 0.0], radius = 0.5",
        ),
        &["bad.toml:13:", "world.start", "inside obstacle 0"],
    );
}

#[test]
fn goal_outside_the_bounds() {
    rejects(
        &replaced("position = [6.0, 0.0]", "position = [9.0, 0.0]"),
        &[
            "bad.toml:14:",
            "world.goal.position",
            "outside world.bounds",
        ],
    );
}

#[test]
fn start_outside_the_state_bounds() {
    rejects(
        &replaced(
            "start = [0.0, 0.0, 0.0, 1.5]",
            "start = [0.0, 0.0, 0.0, 5.0]",
        ),
        &["world.start", "v = 5", "state bounds"],
    );
}

#[test]
fn bad_component_parameter_points_at_its_key() {
    rejects(
        &replaced("coefficient = 0.1", "coefficient = -0.1"),
        &["truth.coefficient"],
    );
}

#[test]
fn unknown_component_parameter_points_at_its_key() {
    rejects(
        &replaced(
            "type = \"dubins_car\"",
            "type = \"dubins_car\"\nv_maxx = 3.0",
        ),
        &["bad.toml:6:", "system.v_maxx", "unknown field", "v_max"],
    );
}

#[test]
fn unknown_initial_error_state_lists_the_states() {
    rejects(
        &replaced("runs = 2", "runs = 2\ninitial_error = { speed = 0.2 }"),
        &["experiment.initial_error.speed", "p_x, p_y, theta, v"],
    );
}

#[test]
fn zero_runs_and_missing_sections() {
    rejects(&replaced("runs = 2", "runs = 0"), &["experiment.runs"]);
    rejects(
        &replaced("modes = [\"ccm\"]", "modes = [\"cl1_gp\"]"),
        &["experiment.modes", "[learning]"],
    );
}

#[test]
fn bad_uncertainty_directions_and_certificate_targets() {
    let learning = |d: &str| {
        replaced(
            "[experiment]",
            &format!(
                "[learning]\nkernel = {{ type = \"squared_exponential\" }}\ndirections = {d}\n\n[experiment]"
            ),
        )
    };
    rejects(
        &learning("[[1.0, 1.0, 0.0]]"),
        &["learning.directions", "2 finite components"],
    );
    rejects(
        &learning("[[1.0, 1.0], [2.0, 2.0]]"),
        &["learning.directions", "depends on"],
    );
    rejects(&learning("[[0.0, 0.0]]"), &["learning.directions", "zero"]);
    rejects(
        &replaced(
            "[experiment]",
            "[certificate]\nepsilon = -0.1\n\n[experiment]",
        ),
        &["certificate.epsilon", "positive"],
    );
}

#[test]
fn missing_world_file() {
    let out = cl1(&["check", "/nonexistent/world.toml"]);
    assert_eq!(out.status.code(), Some(2));
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        stderr.contains("/nonexistent/world.toml") && stderr.contains("cannot read"),
        "{stderr}"
    );
}

#[test]
fn render_refuses_an_unknown_figure_format() {
    let dir = tempfile::tempdir().unwrap();
    let world = write(dir.path(), "ok.toml", VALID_WORLD);
    let out_path = dir.path().join("figure.jpg");
    let out = cl1(&[
        "render",
        world.to_str().unwrap(),
        "--out",
        out_path.to_str().unwrap(),
    ]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains(".png or .svg"));
    assert!(!out_path.exists());
}

/// `rejects`, and `cl1 run` must exit 2 with the same one-line message and write nothing.
fn rejects_check_and_run(text: &str, needles: &[&str]) -> String {
    rejects_check_and_run_with(text, &[], needles)
}

/// [`rejects_check_and_run`] with `files` (name, contents) written next to the world file.
fn rejects_check_and_run_with(text: &str, files: &[(&str, &str)], needles: &[&str]) -> String {
    let msg = rejects_with(text, files, needles);
    let dir = tempfile::tempdir().unwrap();
    for (name, contents) in files {
        write(dir.path(), name, contents);
    }
    let world = write(dir.path(), "bad.toml", text);
    let out_dir = dir.path().join("out");
    let run = cl1(&[
        "run",
        world.to_str().unwrap(),
        "--out",
        out_dir.to_str().unwrap(),
        "--quiet",
    ]);
    let stderr = String::from_utf8_lossy(&run.stderr).to_string();
    assert_eq!(run.status.code(), Some(2), "run: {stderr}");
    assert!(!stderr.contains("panicked"), "{stderr}");
    assert_eq!(stderr.trim().lines().count(), 1, "one message: {stderr}");
    for n in needles {
        assert!(stderr.contains(n), "run: expected `{n}` in: {stderr}");
    }
    assert_eq!(
        msg.trim().rsplit_once(": field").map(|p| p.1),
        stderr.trim().rsplit_once(": field").map(|p| p.1),
        "check and run agree"
    );
    assert_eq!(
        std::fs::read_dir(dir.path()).unwrap().count(),
        1 + files.len(),
        "nothing written besides the world"
    );
    msg
}

/// The fixture with an ALTRO `[planner]` section.
fn with_altro(horizon: &str, time_step: &str, time_budget: &str) -> String {
    replaced(
        "[experiment]",
        &format!(
            "[planner]\ntype = \"altro\"\nhorizon = {horizon}\ntime_step = {time_step}\ntime_budget = {time_budget}\n\n[experiment]"
        ),
    )
}

/// The fixture with a BIT* `[planner]` section.
fn with_bit_star(time_step: &str, search: &str) -> String {
    replaced(
        "[experiment]",
        &format!(
            "[planner]\ntype = \"bit_star\"\ntime_step = {time_step}\nsearch = {{ {search} }}\n\n[experiment]"
        ),
    )
}

#[test]
fn a_time_step_giving_too_many_or_no_knots_is_refused() {
    for step in ["1e-12", "1e-320"] {
        rejects_check_and_run(
            &with_altro("8.0", step, "5.0"),
            &["bad.toml:25:13", "planner.time_step", "knots", "100000"],
        );
    }
    rejects_check_and_run(
        &with_altro("1e9", "0.08", "5.0"),
        &["planner.time_step", "1.2500000001e10 knots"],
    );
    rejects_check_and_run(
        &with_bit_star("1e-9", "batch_size = 10"),
        &["planner.time_step", "longest steered edge", "knots"],
    );
}

#[test]
fn a_huge_time_budget_is_refused() {
    rejects_check_and_run(
        &with_altro("8.0", "0.08", "1e308"),
        &["bad.toml:26:15", "planner.time_budget", "1e308", "86400"],
    );
}

#[test]
fn a_huge_state_bound_is_refused() {
    rejects_check_and_run(
        &replaced(
            "type = \"dubins_car\"",
            "type = \"dubins_car\"\nv_max = 1e308",
        ),
        &["bad.toml:6:", "system.v_max", "1e308"],
    );
}

#[test]
fn simulations_beyond_the_step_limit_are_refused() {
    let sim = |body: &str| {
        replaced(
            "[experiment]",
            &format!("[simulation]\n{body}\n\n[experiment]"),
        )
    };
    for extra in ["1e9", "1e308"] {
        rejects_check_and_run(
            &sim(&format!("extra_time = {extra}")),
            &["simulation.extra_time", "plant steps per run", "1e8"],
        );
    }
    rejects_check_and_run(
        &sim("plant_step = 1e-12"),
        &["simulation.plant_step", "plant steps per run", "1e8"],
    );
    rejects_check_and_run(
        &replaced("runs = 2", "runs = 100000000"),
        &["experiment.runs", "plant steps in all", "1e11"],
    );
}

#[test]
fn gram_matrices_obstacles_and_batches_beyond_the_limits_are_refused() {
    let learning = |extra: &str| {
        replaced(
            "[experiment]",
            &format!(
                "[learning]\nkernel = {{ type = \"squared_exponential\" }}\n{extra}\n\n[experiment]"
            ),
        )
    };
    rejects_check_and_run(
        &learning("batches = [0, 100000000000]"),
        &[
            "learning.batches",
            "100000000000 points",
            "8e16 MB",
            "20000",
        ],
    );
    rejects_check_and_run(
        &learning("fit = { size = 50000 }"),
        &["learning.fit.size", "20000"],
    );
    let many: String = (0..10_001)
        .map(|i| {
            format!(
                "  {{ shape = \"circle\", center = [{}, 2.8], radius = 0.0001 }},\n",
                -1.9 + 9.8 * i as f64 / 10_001.0
            )
        })
        .collect();
    rejects_check_and_run(
        &replaced("obstacles = [\n", &format!("obstacles = [\n{many}")),
        &["world.obstacles", "at most 10000 obstacles", "10005"],
    );
    rejects_check_and_run(
        &with_bit_star("0.1", "max_batches = 100000000000"),
        &["planner.search.max_batches", "10000", "100000000000"],
    );
    rejects_check_and_run(
        &with_bit_star("0.1", "batch_size = 100000000000"),
        &["planner.search.batch_size", "100000"],
    );
}

#[test]
fn values_run_would_reject_are_refused_by_check_readably() {
    let learning = |bound: &str| {
        replaced(
            "[experiment]",
            &format!(
                "[learning]\nkernel = {{ type = \"squared_exponential\" }}\nprior_bound = {bound}\n\n[experiment]"
            ),
        )
    };
    for (bound, shown) in [
        ("{ value = -1.0, jacobian = 0.5 }", "-1"),
        ("{ value = inf, jacobian = 0.5 }", "inf"),
        ("{ value = nan, jacobian = 0.5 }", "NaN"),
        ("{ value = 1.0, jacobian = 1e308 }", "1e308"),
    ] {
        rejects_check_and_run(&learning(bound), &["learning.prior_bound.", shown]);
    }
    rejects_check_and_run(
        &replaced(
            "[experiment]",
            "[certificate]\nrho_a = 1e308\n\n[experiment]",
        ),
        &["certificate.rho_a", "got 1e308", "diagonal"],
    );
    rejects_check_and_run(
        &replaced(
            "[experiment]",
            "[planner]\ntype = \"altro\"\nhorizon = 8.0\ntime_step = 0.08\ntube_radius = 1e308\n\n[experiment]",
        ),
        &["planner.tube_radius", "got 1e308"],
    );
    rejects_check_and_run(
        &replaced("runs = 2", "runs = 2\ninitial_error = { v = 1e308 }"),
        &["experiment.initial_error.v", "got 1e308"],
    );
}

#[test]
fn check_prints_the_work_estimate() {
    let dir = tempfile::tempdir().unwrap();
    let world = write(dir.path(), "ok.toml", &with_altro("8.0", "0.08", "5.0"));
    let out = cl1(&["check", world.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(0));
    let stdout = String::from_utf8_lossy(&out.stdout);
    let line = stdout
        .lines()
        .find(|l| l.starts_with("work"))
        .unwrap_or_else(|| panic!("no work line in {stdout}"));
    // 8 s / 0.08 s = 100 intervals; 8 s / 1 ms plant steps (the default) × 2 runs × 1 mode.
    assert!(line.contains("101 knots"), "{line}");
    assert!(line.contains("obstacles"), "{line}");
    assert!(line.contains("MB"), "{line}");
}

#[test]
fn metric_verify_refuses_absurd_metrics_and_grids() {
    let dir = tempfile::tempdir().unwrap();
    let shipped = common::repo_root().join("worlds/metrics/dubins_car.json");
    let doc: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&shipped).unwrap()).unwrap();
    for (key, value, needle) in [
        ("lambda", serde_json::json!(1e308), "1e308"),
        ("lambda", serde_json::json!(2e6), "2e6"),
        ("alpha_lower", serde_json::json!(1e308), "1e308"),
        ("w_upper", serde_json::json!(-1.0), "-1"),
    ] {
        let mut bad = doc.clone();
        bad[key] = value;
        let path = write(dir.path(), "bad.json", &bad.to_string());
        let out = cl1(&["metric", "verify", "--metric", path.to_str().unwrap()]);
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{key}: {stderr}");
        assert_eq!(stderr.trim().lines().count(), 1, "{stderr}");
        for n in ["bad.json", key, needle] {
            assert!(stderr.contains(n), "expected `{n}` in: {stderr}");
        }
        assert!(out.stdout.is_empty(), "no verdict printed");
    }
    let quad = common::repo_root().join("worlds/metrics/planar_quadrotor.json");
    let out = cl1(&[
        "metric",
        "verify",
        "--metric",
        quad.to_str().unwrap(),
        "--samples",
        "2000",
    ]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{stderr}");
    assert!(
        stderr.contains("--samples") && stderr.contains("1.6e13"),
        "{stderr}"
    );
}

#[test]
fn limits_are_raised_deliberately_by_the_world_file() {
    let with_limits = |limits: &str, text: &str| format!("{text}\n[limits]\n{limits}\n");
    // Beyond the default: refused, and the message names the key that raises it.
    rejects_check_and_run(
        &replaced("runs = 2", "runs = 100000000"),
        &["experiment.runs", "[limits] max_total_steps"],
    );
    // Raised: the same file is accepted.
    let dir = tempfile::tempdir().unwrap();
    let raised = write(
        dir.path(),
        "raised.toml",
        &with_limits(
            "max_total_steps = 1e13",
            &replaced("runs = 2", "runs = 100000000"),
        ),
    );
    let out = cl1(&["check", raised.to_str().unwrap()]);
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    // Lowered: a file within the defaults is refused by its own ceiling.
    rejects(
        &with_limits("max_knots = 10", VALID_WORLD),
        &["planner.time_step", "the limit is 10 "],
    );
    // A ceiling must be a positive number, and only known keys are accepted.
    rejects(
        &with_limits("max_knots = -1.0", VALID_WORLD),
        &["limits.max_knots", "positive"],
    );
    rejects(
        &with_limits("max_knots = nan", VALID_WORLD),
        &["limits.max_knots", "positive"],
    );
    rejects(
        &with_limits("max_widgets = 3", VALID_WORLD),
        &["max_widgets"],
    );
}

#[test]
fn runs_on_the_command_line_are_held_to_the_limits() {
    let dir = tempfile::tempdir().unwrap();
    let out_dir = dir.path().join("out");
    let run = cl1(&[
        "run",
        "worlds/dubins_forest.toml",
        "--runs",
        "100000000000",
        "--out",
        out_dir.to_str().unwrap(),
        "--quiet",
    ]);
    let stderr = String::from_utf8_lossy(&run.stderr);
    assert_eq!(run.status.code(), Some(2), "{stderr}");
    assert!(stderr.contains("--runs"), "{stderr}");
    assert!(stderr.contains("plant steps in all"), "{stderr}");
    assert!(!out_dir.exists());
}

#[test]
fn metric_verification_stops_at_its_time_budget() {
    let quad = common::repo_root().join("worlds/metrics/planar_quadrotor.json");
    // 30 points per bounded axis: 810 000 grid states, far more than 0.2 s checks.
    let out = cl1(&[
        "metric",
        "verify",
        "--metric",
        quad.to_str().unwrap(),
        "--samples",
        "30",
        "--time-budget",
        "0.2",
    ]);
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert_eq!(out.status.code(), Some(1), "{stdout}");
    assert!(
        stdout.contains("time budget of 0.2 s spent after"),
        "{stdout}"
    );
    assert!(!stdout.contains("CCM conditions verified"), "{stdout}");
    for bad in ["0", "-1", "inf", "1e308"] {
        let out = cl1(&[
            "metric",
            "verify",
            "--metric",
            quad.to_str().unwrap(),
            &format!("--time-budget={bad}"),
        ]);
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{bad}: {stderr}");
        assert!(stderr.contains("--time-budget"), "{stderr}");
    }
}

#[test]
fn invalid_utf8_is_located_by_line_and_column() {
    let dir = tempfile::tempdir().unwrap();
    let mut bytes = VALID_WORLD.as_bytes().to_vec();
    // A Latin-1 "é" in the comment of line 3.
    let line3 = VALID_WORLD
        .lines()
        .take(2)
        .map(|l| l.len() + 1)
        .sum::<usize>();
    bytes.splice(line3..line3, b"# caf\xe9\n".iter().copied());
    let path = dir.path().join("latin1.toml");
    std::fs::write(&path, &bytes).unwrap();
    for cmd in ["check", "run", "plan", "certify"] {
        let o = dir.path().join("o");
        let out = if cmd == "check" {
            cl1(&[cmd, path.to_str().unwrap()])
        } else {
            cl1(&[cmd, path.to_str().unwrap(), "--out", o.to_str().unwrap()])
        };
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{cmd}: {stderr}");
        assert!(stderr.contains("latin1.toml:3:6"), "{cmd}: {stderr}");
        assert!(
            stderr.contains("0xE9") && stderr.contains("UTF-8"),
            "{stderr}"
        );
    }
}

#[test]
fn world_bounds_beyond_any_sane_size_are_refused() {
    rejects_check_and_run(
        &replaced("max = [8.0, 3.0]", "max = [1e308, 3.0]"),
        &["world.bounds.max", "1e308", "1e12"],
    );
}

/// Runs `cl1 ARGS` from the repository root, stopping it after `seconds` (then `None`), with
/// its address space limited to `max_bytes` when given; stdout is discarded.
#[cfg(unix)]
fn cl1_bounded(
    args: &[&str],
    seconds: u64,
    max_bytes: Option<u64>,
) -> Option<(Option<i32>, String)> {
    use std::io::Read;
    use std::os::unix::process::CommandExt;
    use std::process::{Command, Stdio};
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_cl1"));
    cmd.args(args)
        .current_dir(common::repo_root())
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(Stdio::piped());
    if let Some(bytes) = max_bytes {
        // SAFETY: setrlimit is async-signal-safe; nothing else runs between fork and exec.
        unsafe {
            cmd.pre_exec(move || {
                let limit = libc::rlimit {
                    rlim_cur: bytes,
                    rlim_max: bytes,
                };
                if libc::setrlimit(libc::RLIMIT_AS, &limit) == 0 {
                    Ok(())
                } else {
                    Err(std::io::Error::last_os_error())
                }
            });
        }
    }
    let mut child = cmd.spawn().expect("the cl1 binary runs");
    let mut pipe = child.stderr.take().unwrap();
    let reader = std::thread::spawn(move || {
        let mut s = String::new();
        let _ = pipe.read_to_string(&mut s);
        s
    });
    let deadline = std::time::Instant::now() + std::time::Duration::from_secs(seconds);
    loop {
        if let Some(status) = child.try_wait().unwrap() {
            return Some((status.code(), reader.join().unwrap()));
        }
        if std::time::Instant::now() > deadline {
            let _ = child.kill();
            let _ = child.wait();
            return None;
        }
        std::thread::sleep(std::time::Duration::from_millis(10));
    }
}

#[test]
fn obstacle_points_count_toward_their_own_limit() {
    let wall: String = (0..60)
        .map(|i| format!("[{}, -2.5], ", 1.0 + f64::from(i) * 0.01))
        .collect();
    let text = replaced(
        "points = [[1.0, -2.5], [2.0, -2.5]]",
        &format!("points = [{wall}]"),
    );
    // 1 + 1 + 3 + 60 points: the wall crosses the limit.
    rejects_check_and_run(
        &format!("{text}\n[limits]\nmax_obstacle_points = 50\n"),
        &[
            "bad.toml:19:",
            "world.obstacles[3].points",
            "at most 50 obstacle points",
            "got 65",
            "[limits] max_obstacle_points",
        ],
    );
}

#[cfg(unix)]
#[test]
fn a_dense_wall_is_checked_in_linear_time_and_memory() {
    // 50 000 points zigzagging in a 0.2 m square: every capsule overlaps every other, so a
    // broad phase enumerating overlapping pairs would need ~10⁹ of them.
    let n = 50_000;
    let points: String = (0..n)
        .map(|i| {
            let x = 5.0 + 0.2 * f64::from(i % 2);
            let y = 2.4 + 0.2 * f64::from(i) / f64::from(n);
            format!("[{x:.6}, {y:.6}],")
        })
        .collect();
    let text = replaced(
        "obstacles = [\n",
        &format!(
            "obstacles = [\n  {{ shape = \"wall\", points = [{points}], thickness = 0.05 }},\n"
        ),
    );
    let dir = tempfile::tempdir().unwrap();
    let world = write(dir.path(), "dense.toml", &text);
    let out = cl1_bounded(&["check", world.to_str().unwrap()], 60, Some(1 << 30));
    let (code, stderr) = out.expect("check finishes within 60 s");
    assert_eq!(code, Some(0), "{stderr}");
}

#[test]
fn a_start_or_goal_at_an_obstacles_centre_is_refused() {
    // At a disc's centre the projection onto its boundary has no direction (it was NaN, and
    // NaN < radius is false).
    rejects_check_and_run(
        &replaced(
            "start = [0.0, 0.0, 0.0, 1.5]",
            "start = [3.0, 0.0, 0.0, 1.5]",
        ),
        &[
            "bad.toml:13:9",
            "world.start",
            "inside obstacle 0",
            "circle",
        ],
    );
    rejects_check_and_run(
        &replaced("position = [6.0, 0.0]", "position = [3.0, 0.0]"),
        &["bad.toml:14:", "world.goal.position", "inside obstacle 0"],
    );
}

#[test]
fn metric_files_are_loaded_and_checked_as_run_loads_them() {
    let read = |name: &str| {
        std::fs::read_to_string(common::repo_root().join("worlds/metrics").join(name)).unwrap()
    };
    let car = read("dubins_car.json");
    let quad = read("planar_quadrotor.json");
    let mut doc: serde_json::Value = serde_json::from_str(&car).unwrap();
    for w in doc["coefficients"].as_array_mut().unwrap() {
        for row in w.as_array_mut().unwrap() {
            for v in row.as_array_mut().unwrap() {
                *v = serde_json::json!(-v.as_f64().unwrap());
            }
        }
    }
    let indefinite = doc.to_string();
    let world = replaced(
        "[experiment]",
        "[metric]\nfile = \"m.json\"\n\n[experiment]",
    );
    // The shipped metric passes.
    let dir = tempfile::tempdir().unwrap();
    write(dir.path(), "m.json", &car);
    let ok = write(dir.path(), "ok.toml", &world);
    let out = cl1(&["check", ok.to_str().unwrap()]);
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    for (contents, needle) in [
        ("", "cannot be used"),
        (&car[..car.len() / 2], "cannot be used"),
        (quad.as_str(), "planar_quadrotor"),
        (indefinite.as_str(), "not positive definite"),
    ] {
        rejects_check_and_run_with(
            &world,
            &[("m.json", contents)],
            &["bad.toml:23:8", "metric.file", "m.json", needle],
        );
    }
}

#[test]
fn absurd_planner_settings_are_refused_by_check() {
    rejects_check_and_run(
        &with_altro("8.0", "0.08", "1e-9"),
        &["bad.toml:26:15", "planner.time_budget", "1e-9", "0.001"],
    );
    rejects_check_and_run(
        &with_altro("8.0", "8.0", "5.0"),
        &[
            "bad.toml:25:13",
            "planner.time_step",
            "10 knot intervals",
            "(1 interval)",
        ],
    );
    // The planner tightens the state bounds by the tube: v ∈ [1, 2] cannot hold 0.6 m.
    rejects_check_and_run(
        &replaced(
            "[experiment]",
            "[planner]\ntype = \"altro\"\nhorizon = 8.0\ntime_step = 0.08\ntube_radius = 0.6\n\n[experiment]",
        ),
        &["planner.tube_radius", "no admissible state", "v ∈ [1, 2]"],
    );
}

#[test]
fn learning_and_modes_are_held_to_what_run_needs() {
    let learning = |extra: &str| {
        replaced(
            "[experiment]",
            &format!(
                "[learning]\nkernel = {{ type = \"squared_exponential\" }}\n{extra}\n\n[experiment]"
            ),
        )
    };
    let msg = rejects_check_and_run(
        &learning("noise_std = 1e-300"),
        &[
            "bad.toml:24:13",
            "learning.noise_std",
            "1e-300",
            "[1e-30, 1e30]",
        ],
    );
    assert!(msg.len() < 200, "short: {msg}");
    rejects_check_and_run(
        &replaced("modes = [\"ccm\"]", "modes = []"),
        &[
            "experiment.modes",
            "\"ccm\"",
            "\"ccm_own_plan\"",
            "\"cl1\"",
            "\"cl1_gp\"",
        ],
    );
    let controller = "[controller]\nl1 = { law = \"piecewise_constant\", filter = { type = \"first_order\", bandwidth = 300.0 } }";
    rejects_check_and_run(
        &learning(&format!("batches = [0]\n\n{controller}"))
            .replace("modes = [\"ccm\"]", "modes = [\"cl1_gp\"]"),
        &["experiment.modes", "cl1_gp", "N > 0"],
    );
}

#[test]
fn points_with_more_than_two_coordinates_are_refused() {
    rejects_check_and_run(
        &replaced("max = [8.0, 3.0]", "max = [8.0, 3.0, 5.0]"),
        &[
            "bad.toml:12:",
            "world.bounds.max",
            "invalid length 3",
            "[x, y]",
        ],
    );
    rejects(
        &replaced("center = [3.0, 0.0]", "center = [3.0, 0.0, 1.0]"),
        &[
            "bad.toml:16:",
            "world.obstacles[0].center",
            "invalid length 3",
        ],
    );
    rejects(
        &replaced("[2.0, -2.5]]", "[2.0, -2.5, 0.0]]"),
        &["world.obstacles[3].points[1]", "invalid length 3"],
    );
    // ALTRO's interval settings are pairs too (a third number was dropped).
    let forest = std::fs::read_to_string(common::repo_root().join("worlds/dubins_forest.toml"))
        .unwrap()
        .replacen(
            "solver = { path_cost = 1.0 }",
            "solver = { path_cost = 1.0, line_search_bounds = [1e-8, 10.0, 3.0] }",
            1,
        );
    rejects(
        &forest,
        &["planner.solver.line_search_bounds", "invalid length 3"],
    );
}

#[test]
fn errors_inside_tagged_tables_are_located_at_their_key() {
    rejects_check_and_run(
        &with_altro("\"8\"", "0.08", "5.0"),
        &[
            "bad.toml:24:11",
            "field `planner.horizon`",
            "invalid type: string \"8\"",
        ],
    );
    rejects(
        &replaced("radius = 0.5", "radius = 1979-05-27T07:32:00Z"),
        &[
            "bad.toml:16:53",
            "field `world.obstacles[0].radius`",
            "invalid type",
        ],
    );
    rejects(
        &replaced("radius = 0.5", "radius = 0.5, colour = 1"),
        &[
            "bad.toml:16:",
            "field `world.obstacles[0].colour`",
            "unknown field `colour`",
        ],
    );
    rejects(
        &replaced("thickness = 0.1", "thickness = \"a\""),
        &["bad.toml:19:", "field `world.obstacles[3].thickness`"],
    );
    rejects(
        &replaced("[2.0, -2.5]]", "[2.0, \"x\"]]"),
        &["field `world.obstacles[3].points[1][1]`"],
    );
    // Obstacles as `[[world.obstacles]]` tables: the error's span starts at the first.
    let (head, tail) = VALID_WORLD.split_once("obstacles = [").unwrap();
    let tables = format!(
        "{head}{}\n[[world.obstacles]]\nshape = \"circle\"\ncenter = [3.0, 0.0]\nradius = 0.5\n\n[[world.obstacles]]\nshape = \"circle\"\ncenter = [3.0, 2.0]\nradius = \"x\"\n",
        tail.split_once("\n]\n").unwrap().1
    );
    rejects(&tables, &["field `world.obstacles[1].radius`"]);
    rejects(
        &replaced(
            "type = \"dubins_car\"",
            "type = \"dubins_car\"\nv_max = \"3\"",
        ),
        &["bad.toml:6:9", "field `system.v_max`"],
    );
    rejects(
        &replaced("coefficient = 0.1", "coefficient = \"0.1\""),
        &["bad.toml:9:15", "field `truth.coefficient`"],
    );
    rejects(
        &replaced(
            "[experiment]",
            "[planner]\ntype = \"altro\"\nhorizon = 8.0\ntime_step = 0.08\nsolver = { path_cost = \"x\" }\n\n[experiment]",
        ),
        &["bad.toml:26:", "field `planner.solver.path_cost`"],
    );
}

#[test]
fn a_huge_csv_value_is_elided_in_its_message() {
    let dir = tempfile::tempdir().unwrap();
    let x = write(
        dir.path(),
        "X.csv",
        &format!("x\n1\n{}\n3\n", "7".repeat(1_000_000)),
    );
    let y = write(dir.path(), "Y.csv", "y\n0.1\n0.2\n0.3\n");
    let out_dir = dir.path().join("learned");
    let out = cl1(&[
        "learn",
        "--inputs",
        x.to_str().unwrap(),
        "--targets",
        y.to_str().unwrap(),
        "--signal-std",
        "1",
        "--lengthscales",
        "1",
        "--noise-std",
        "0.1",
        "--out",
        out_dir.to_str().unwrap(),
    ]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(
        out.status.code(),
        Some(2),
        "{}",
        &stderr[..stderr.len().min(500)]
    );
    assert_eq!(stderr.trim().lines().count(), 1);
    assert!(stderr.len() < 300, "{} bytes", stderr.len());
    assert!(
        stderr.contains("X.csv:3") && stderr.contains("expected a finite number"),
        "{stderr}"
    );
}

#[cfg(unix)]
#[test]
fn a_fifo_as_the_world_file_is_refused_without_blocking() {
    let dir = tempfile::tempdir().unwrap();
    let fifo = dir.path().join("w.toml");
    let c = std::ffi::CString::new(fifo.to_str().unwrap()).unwrap();
    // SAFETY: a valid NUL-terminated path; mkfifo only creates the node.
    assert_eq!(unsafe { libc::mkfifo(c.as_ptr(), 0o600) }, 0);
    let (code, stderr) =
        cl1_bounded(&["check", fifo.to_str().unwrap()], 20, None).expect("check does not block");
    assert_eq!(code, Some(2), "{stderr}");
    assert_eq!(stderr.trim().lines().count(), 1, "{stderr}");
    assert!(
        stderr.contains("w.toml") && stderr.contains("FIFO"),
        "{stderr}"
    );
}
