//! Shared helpers of the workspace integration tests: run the `cl1` binary, write worlds.

#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// Runs the `cl1` binary built for this test run.
pub fn cl1(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_cl1"))
        .args(args)
        .current_dir(repo_root())
        .output()
        .expect("the cl1 binary runs")
}

/// The repository root (where `worlds/` lives).
pub fn repo_root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// The `results.json` that `cl1 run` wrote into `dir`.
pub fn results(dir: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(dir.join("results.json")).unwrap()).unwrap()
}

/// Runs `cl1 certify ARGS --out TMP`, asserts exit 0, and returns `certificate.json` and the
/// terminal output.
pub fn certify(args: &[&str]) -> (serde_json::Value, String) {
    let dir = tempfile::tempdir().unwrap();
    let mut all = vec!["certify"];
    all.extend_from_slice(args);
    all.extend_from_slice(&["--out", dir.path().to_str().unwrap()]);
    let out = cl1(&all);
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let doc = serde_json::from_str(
        &std::fs::read_to_string(dir.path().join("certificate.json")).unwrap(),
    )
    .unwrap();
    (doc, String::from_utf8_lossy(&out.stdout).into_owned())
}

/// Runs `cl1 run ARGS --out OUT --quiet`, asserts exit 0 and returns `results.json`.
pub fn run_ok(args: &[&str], out: &Path) -> serde_json::Value {
    let mut all = vec!["run"];
    all.extend_from_slice(args);
    all.extend_from_slice(&["--out", out.to_str().unwrap(), "--quiet"]);
    let o = cl1(&all);
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    results(out)
}

/// Writes `text` to `dir/name` and returns the path.
pub fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
    let path = dir.join(name);
    std::fs::write(&path, text).unwrap();
    path
}

/// A small valid Dubins-car world; the bad-input tests break one thing at a time.
pub const VALID_WORLD: &str = r#"name = "small"
seed = 1

[system]
type = "dubins_car"

[truth]
type = "quadratic_drag"
coefficient = 0.1

[world]
bounds = { min = [-2.0, -3.0], max = [8.0, 3.0] }
start = [0.0, 0.0, 0.0, 1.5]
goal = { position = [6.0, 0.0], radius = 0.3 }
obstacles = [
  { shape = "circle", center = [3.0, 0.0], radius = 0.5 },
  { shape = "box", center = [3.0, 2.0], half_extents = [0.3, 0.2], angle = 0.4 },
  { shape = "polygon", vertices = [[4.0, -2.0], [5.0, -2.0], [4.5, -1.2]] },
  { shape = "wall", points = [[1.0, -2.5], [2.0, -2.5]], thickness = 0.1 },
]

[experiment]
modes = ["ccm"]
runs = 2
"#;
