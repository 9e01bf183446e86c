//! `end_at_rest` end to end (theory.md §8.4): the bug trap's `cl1` mode with 3 s of
//! `simulation.extra_time` after the plan. The plan's reference holds its last knot and input
//! after the end; BIT*'s last knot is a hover state but its held input is the last edge's
//! last one, not the hover thrust, so without `end_at_rest` the reference is no solution of the
//! model and the error grows until the run ends. With it, the last input is the one that holds
//! the learned model at rest there, and the error settles.

mod common;

use common::{cl1, repo_root, results, write};

/// The bug trap with `end_at_rest` set and `extra_time = 3`, run once in mode `cl1`: the
/// run's `(certified_runs_safe, max_error, final_error, uub_violations)`.
fn bug_trap_with_extra_time(end_at_rest: bool) -> (bool, f64, f64, u64) {
    let dir = tempfile::tempdir().unwrap();
    let root = repo_root();
    let src = std::fs::read_to_string(root.join("worlds/quadrotor_bugtrap.toml")).unwrap();
    let (search, extra) = ("\nsearch = ", "\nextra_time = 0.0");
    assert!(
        src.contains(search) && src.contains(extra),
        "the bug trap's planner and simulation lines moved"
    );
    let text = src
        .replace(search, &format!("\nend_at_rest = {end_at_rest}{search}"))
        .replace(extra, "\nextra_time = 3.0");
    std::fs::create_dir(dir.path().join("metrics")).unwrap();
    let metric = "metrics/planar_quadrotor_bugtrap.json";
    std::fs::copy(root.join("worlds").join(metric), dir.path().join(metric)).unwrap();
    let world = write(dir.path(), "bug_trap.toml", &text);
    let out = dir.path().join("out");
    let o = cl1(&[
        "run",
        world.to_str().unwrap(),
        "--runs",
        "1",
        "--modes",
        "cl1",
        "--quiet",
        "--out",
        out.to_str().unwrap(),
    ]);
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert!(matches!(o.status.code(), Some(0 | 1)), "{stderr}");
    let json = results(&out);
    let run = &json["modes"][0]["runs"][0];
    (
        json["certified_runs_safe"].as_bool().unwrap(),
        run["max_error"].as_f64().unwrap(),
        run["final_error"].as_f64().unwrap(),
        run["uub_violations"].as_u64().unwrap(),
    )
}

#[test]
fn after_a_plan_that_ends_at_rest_the_tracking_error_settles_during_extra_time() {
    let (safe, max_error, final_error, uub) = bug_trap_with_extra_time(true);
    assert!(safe, "the certified run is safe");
    assert_eq!(uub, 0, "the decaying bound holds");
    assert!(
        final_error < 0.01 && final_error < 0.5 * max_error,
        "the error settles: final {final_error}, max {max_error}"
    );
    let (safe, max_error, final_error, uub) = bug_trap_with_extra_time(false);
    assert!(!safe && uub > 0, "without rest the run leaves its bound");
    assert!(
        final_error > 0.1 && final_error >= max_error - 1e-9,
        "the error grows to the end: final {final_error}, max {max_error}"
    );
}
