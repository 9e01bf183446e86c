//! `cl1 metric synth|verify|eval` end to end: synthesis writes a verified metric file, the
//! shipped metrics verify, a metric claiming too fast a rate fails (exit 1), `eval`'s
//! derivatives agree with finite differences of its own `W`, and bad input exits 2 with one
//! clear message and writes nothing.

mod common;

use std::path::Path;

use common::{cl1, write};

fn stderr(out: &std::process::Output) -> String {
    String::from_utf8_lossy(&out.stderr).to_string()
}

fn stdout(out: &std::process::Output) -> String {
    String::from_utf8_lossy(&out.stdout).to_string()
}

fn read_csv(path: &Path) -> (Vec<String>, Vec<Vec<f64>>) {
    let text = std::fs::read_to_string(path).unwrap();
    let mut lines = text.lines();
    let header = lines.next().unwrap().split(',').map(String::from).collect();
    let rows = lines
        .map(|l| l.split(',').map(|v| v.parse().unwrap()).collect())
        .collect();
    (header, rows)
}

#[test]
fn synth_writes_a_metric_file_that_verifies() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("car.json");
    let run = cl1(&[
        "metric",
        "synth",
        "--system",
        "dubins_car",
        "--lambda",
        "0.8",
        "--samples",
        "9",
        "--box",
        ":,:,-3.1416:3.1416,0.6:2.6",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(
        run.status.code(),
        Some(0),
        "{}{}",
        stdout(&run),
        stderr(&run)
    );
    assert!(stdout(&run).contains("pass"));
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&out).unwrap()).unwrap();
    for field in [
        "system",
        "lambda",
        "alpha_lower",
        "alpha_upper",
        "box",
        "basis",
        "coefficients",
    ] {
        assert!(json.get(field).is_some(), "missing `{field}`");
    }
    assert_eq!(json["system"], "dubins_car");
    assert_eq!(json["lambda"], 0.8);
    assert_eq!(json["box"]["lower"][3], 0.6);
    assert!(json["box"]["lower"][0].is_null());
    assert_eq!(json["coefficients"].as_array().unwrap().len(), 8);
    let alpha = (
        json["alpha_lower"].as_f64().unwrap(),
        json["alpha_upper"].as_f64().unwrap(),
    );
    assert!(alpha.0 > 0.0 && alpha.1 > alpha.0);
    let verify = cl1(&[
        "metric",
        "verify",
        "--metric",
        out.to_str().unwrap(),
        "--random",
        "300",
    ]);
    assert_eq!(verify.status.code(), Some(0), "{}", stdout(&verify));
    assert!(stdout(&verify).contains("worst C1 margin"));
}

#[test]
fn shipped_metrics_verify() {
    for name in ["dubins_car", "planar_quadrotor"] {
        let path = format!("worlds/metrics/{name}.json");
        let run = cl1(&["metric", "verify", "--metric", &path, "--random", "500"]);
        assert_eq!(
            run.status.code(),
            Some(0),
            "{name}: {}{}",
            stdout(&run),
            stderr(&run)
        );
    }
}

#[test]
fn a_metric_claiming_too_fast_a_rate_fails_verification() {
    let dir = tempfile::tempdir().unwrap();
    let text = std::fs::read_to_string(common::repo_root().join("worlds/metrics/dubins_car.json"))
        .unwrap();
    let mut json: serde_json::Value = serde_json::from_str(&text).unwrap();
    json["lambda"] = serde_json::json!(5.0);
    let path = write(dir.path(), "fast.json", &json.to_string());
    let run = cl1(&[
        "metric",
        "verify",
        "--metric",
        path.to_str().unwrap(),
        "--samples",
        "9",
        "--random",
        "0",
    ]);
    assert_eq!(run.status.code(), Some(1), "{}", stdout(&run));
    assert!(stdout(&run).contains("FAIL: C1"), "{}", stdout(&run));
}

#[test]
fn infeasible_synthesis_exits_1_and_writes_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("m.json");
    let run = cl1(&[
        "metric",
        "synth",
        "--system",
        "dubins_car",
        "--basis",
        "constant",
        "--condition-cap",
        "1000",
        "--samples",
        "5",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(
        run.status.code(),
        Some(1),
        "{}{}",
        stdout(&run),
        stderr(&run)
    );
    assert!(stdout(&run).contains("Infeasible"), "{}", stdout(&run));
    assert!(!out.exists());
}

#[test]
fn eval_derivatives_match_finite_differences_of_w() {
    let dir = tempfile::tempdir().unwrap();
    for (name, x) in [
        ("dubins_car", vec![0.3, -1.0, 0.7, 1.4]),
        ("planar_quadrotor", vec![0.0, 0.5, 0.3, -0.8, 0.4, 0.2]),
    ] {
        let n = x.len();
        let h = 1e-5;
        let mut rows = vec![x.clone()];
        for k in 0..n {
            let mut p = x.clone();
            p[k] += h;
            let mut m = x.clone();
            m[k] -= h;
            rows.push(p);
            rows.push(m);
        }
        let header: Vec<String> = (0..n).map(|i| format!("x{i}")).collect();
        let body: Vec<String> = rows
            .iter()
            .map(|r| {
                r.iter()
                    .map(|v| format!("{v:e}"))
                    .collect::<Vec<_>>()
                    .join(",")
            })
            .collect();
        let states = write(
            dir.path(),
            &format!("{name}.csv"),
            &format!("{}\n{}\n", header.join(","), body.join("\n")),
        );
        let out = dir.path().join(format!("{name}_w.csv"));
        let metric = format!("worlds/metrics/{name}.json");
        let run = cl1(&[
            "metric",
            "eval",
            "--metric",
            &metric,
            "--states",
            states.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ]);
        assert_eq!(run.status.code(), Some(0), "{}", stderr(&run));
        let (cols, values) = read_csv(&out);
        assert_eq!(cols.len(), n * n + n * n * n);
        assert_eq!(cols[1], "W_0_1");
        assert_eq!(cols[n * n + n * n + 1], "dW_0_1_dx_1");
        for k in 0..n {
            for r in 0..n {
                for c in 0..n {
                    let w = |row: usize| values[row][r * n + c];
                    let fd = (w(1 + 2 * k) - w(2 + 2 * k)) / (2.0 * h);
                    let analytic = values[0][n * n + k * n * n + r * n + c];
                    assert!(
                        (fd - analytic).abs() < 1e-5 * (1.0 + analytic.abs()),
                        "{name} dW_{r}_{c}_dx_{k}: {analytic} vs {fd}"
                    );
                    assert!(
                        (values[0][r * n + c] - values[0][c * n + r]).abs() < 1e-12,
                        "W symmetric"
                    );
                }
            }
        }
    }
}

/// Runs `args` and expects exit 2, one message containing every needle, and no file at `out`.
fn rejects(args: &[&str], needles: &[&str], out: &Path) {
    let run = cl1(args);
    let err = stderr(&run);
    assert_eq!(
        run.status.code(),
        Some(2),
        "{args:?}: {err}{}",
        stdout(&run)
    );
    assert!(!err.contains("panicked"), "{err}");
    assert_eq!(err.trim().lines().count(), 1, "one message: {err}");
    for n in needles {
        assert!(err.contains(n), "expected `{n}` in: {err}");
    }
    assert!(!out.exists(), "{args:?} wrote {}", out.display());
}

#[test]
fn bad_input_exits_2_with_a_clear_message() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out.csv");
    let o = out.to_str().unwrap();
    let good_metric = "worlds/metrics/dubins_car.json";
    let states = write(dir.path(), "s.csv", "p_x,p_y,theta,v\n0,0,0.1,1.5\n");
    let s = states.to_str().unwrap();

    let not_json = write(dir.path(), "not.json", "{ this is not json");
    rejects(
        &["metric", "verify", "--metric", not_json.to_str().unwrap()],
        &["not.json", "not a metric file"],
        &out,
    );
    rejects(
        &[
            "metric",
            "eval",
            "--metric",
            not_json.to_str().unwrap(),
            "--states",
            s,
            "--out",
            o,
        ],
        &["not.json"],
        &out,
    );

    let text = std::fs::read_to_string(common::repo_root().join(good_metric)).unwrap();
    let mut json: serde_json::Value = serde_json::from_str(&text).unwrap();
    json.as_object_mut().unwrap().remove("lambda");
    let missing = write(dir.path(), "missing.json", &json.to_string());
    rejects(
        &["metric", "verify", "--metric", missing.to_str().unwrap()],
        &["missing.json", "lambda"],
        &out,
    );

    let mut json: serde_json::Value = serde_json::from_str(&text).unwrap();
    json["coefficients"][0] = serde_json::json!([[1.0, 0.0], [0.0, 1.0]]);
    let wrong = write(dir.path(), "wrong.json", &json.to_string());
    rejects(
        &[
            "metric",
            "eval",
            "--metric",
            wrong.to_str().unwrap(),
            "--states",
            s,
            "--out",
            o,
        ],
        &["wrong.json", "coefficient 0"],
        &out,
    );

    let mut json: serde_json::Value = serde_json::from_str(&text).unwrap();
    json["system"] = serde_json::json!("unicycle");
    let unknown = write(dir.path(), "unknown.json", &json.to_string());
    rejects(
        &["metric", "verify", "--metric", unknown.to_str().unwrap()],
        &["unknown.json", "unicycle"],
        &out,
    );

    let narrow = write(dir.path(), "narrow.csv", "a,b,c\n1,2,3\n");
    rejects(
        &[
            "metric",
            "eval",
            "--metric",
            good_metric,
            "--states",
            narrow.to_str().unwrap(),
            "--out",
            o,
        ],
        &["narrow.csv", "expected 4 columns"],
        &out,
    );
    let nan = write(dir.path(), "nan.csv", "a,b,c,d\n1,2,3,4\n1,2,x,4\n");
    rejects(
        &[
            "metric",
            "eval",
            "--metric",
            good_metric,
            "--states",
            nan.to_str().unwrap(),
            "--out",
            o,
        ],
        &["nan.csv", "line 3, column 3"],
        &out,
    );
    rejects(
        &[
            "metric",
            "eval",
            "--metric",
            "no/such.json",
            "--states",
            s,
            "--out",
            o,
        ],
        &["no/such.json"],
        &out,
    );

    let m = dir.path().join("m.json");
    let mo = m.to_str().unwrap();
    rejects(
        &["metric", "synth", "--system", "unicycle", "--out", mo],
        &["--system", "unicycle"],
        &m,
    );
    rejects(
        &[
            "metric",
            "synth",
            "--system",
            "dubins_car",
            "--box",
            "0:1,2:3",
            "--out",
            mo,
        ],
        &["--box", "expected 4"],
        &m,
    );
    rejects(
        &[
            "metric",
            "synth",
            "--system",
            "dubins_car",
            "--box",
            ":,:,a:1,1:2",
            "--out",
            mo,
        ],
        &["--box", "`a`"],
        &m,
    );
    rejects(
        &[
            "metric",
            "synth",
            "--system",
            "dubins_car",
            "--basis",
            "splines",
            "--out",
            mo,
        ],
        &["--basis", "splines"],
        &m,
    );
    rejects(
        &[
            "metric",
            "synth",
            "--system",
            "dubins_car",
            "--search-lambda",
            "0.1:2",
            "--out",
            mo,
        ],
        &["--condition-cap"],
        &m,
    );
}

/// Issue #28: a metric file's polynomial degree sized tables before anything checked it, so a
/// degree of 4·10⁹ looped (and `check`, which loads the metric file, hung with it).
#[test]
fn a_basis_too_large_to_use_is_refused_at_once() {
    let dir = tempfile::tempdir().unwrap();
    let text =
        std::fs::read_to_string(common::repo_root().join("worlds/metrics/cart_pole.json")).unwrap();
    let mut doc: serde_json::Value = serde_json::from_str(&text).unwrap();
    doc["basis"]["degree"] = serde_json::json!(4_000_000_000u64);
    let path = dir.path().join("huge.json");
    std::fs::write(&path, doc.to_string()).unwrap();
    let out = cl1(&["metric", "verify", "--metric", path.to_str().unwrap()]);
    let err = stderr(&out);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert_eq!(err.trim().lines().count(), 1, "{err}");
    assert!(
        err.contains("`basis`") && err.contains("more than 10000 functions"),
        "{err}"
    );
}
