//! `cl1 learn`: the file contract (PRED.csv, H.json, B.json), learning from a system log,
//! and bad CSV / bad arguments exiting 2 with the file, row and column.

mod common;
mod plugin_support;

use std::path::Path;

use common::{cl1, write};

fn drag_data(dir: &Path) {
    let mut x = String::from("v\n");
    let mut y = String::from("h_omega,h_a\n");
    for k in 0..60 {
        let v = 1.0 + k as f64 / 59.0;
        let wiggle = 0.005 * ((k * 7919) % 13) as f64 / 13.0 - 0.0025;
        x.push_str(&format!("{v}\n"));
        y.push_str(&format!("{wiggle},{}\n", -0.1 * v * v + wiggle));
    }
    write(dir, "X.csv", &x);
    write(dir, "Y.csv", &y);
    write(dir, "XS.csv", "v\n1.25\n1.5\n1.75\n");
}

fn run_in(dir: &Path, args: &[&str]) -> std::process::Output {
    let owned: Vec<String> = args
        .iter()
        .map(|a| {
            if a.ends_with(".csv") || a.ends_with(".json") {
                dir.join(a).display().to_string()
            } else {
                a.to_string()
            }
        })
        .collect();
    let refs: Vec<&str> = owned.iter().map(String::as_str).collect();
    cl1(&refs)
}

/// `cl1 learn` on the drag data with the car's given hyperparameters.
const DRAG_GP: &[&str] = &[
    "learn",
    "--inputs",
    "X.csv",
    "--targets",
    "Y.csv",
    "--signal-std",
    "0.5",
    "--lengthscales",
    "1.0",
    "--noise-std",
    "0.01",
];

#[test]
fn learns_predicts_and_bounds_the_car_drag() {
    let dir = tempfile::tempdir().unwrap();
    drag_data(dir.path());
    let out = run_in(
        dir.path(),
        &[
            DRAG_GP,
            &[
                "--predict",
                "XS.csv",
                "--out",
                "P.csv",
                "--hyper-out",
                "H.json",
                "--bound",
                "--box",
                "1:2",
                "--delta",
                "0.01",
                "--method",
                "sampled",
                "--bound-out",
                "B.json",
            ],
        ]
        .concat(),
    );
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let pred = std::fs::read_to_string(dir.path().join("P.csv")).unwrap();
    let mut lines = pred.lines();
    assert_eq!(
        lines.next().unwrap(),
        "mean_0,std_0,grad_0_0,bound_0,mean_1,std_1,grad_1_0,bound_1"
    );
    for (line, v) in lines.zip([1.25f64, 1.5, 1.75]) {
        let f: Vec<f64> = line.split(',').map(|s| s.parse().unwrap()).collect();
        assert!(
            (f[4] + 0.1 * v * v).abs() < 0.01,
            "mean of h_a at v = {v}: {}",
            f[4]
        );
        assert!(
            (f[6] + 0.2 * v).abs() < 0.05,
            "gradient of h_a at v = {v}: {}",
            f[6]
        );
        assert!(
            (f[4] + 0.1 * v * v).abs() <= f[7],
            "the bound covers the truth"
        );
        assert!(f[5] >= 0.0 && f[5] < 0.01);
    }
    let h: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("H.json")).unwrap()).unwrap();
    assert_eq!(h["outputs"].as_array().unwrap().len(), 2);
    assert_eq!(h["outputs"][1]["signal_std"].as_f64().unwrap(), 0.5);
    assert!(
        h["outputs"][1]["log_marginal_likelihood"]
            .as_f64()
            .unwrap()
            .is_finite()
    );
    let b: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("B.json")).unwrap()).unwrap();
    assert_eq!(b["method"], "sampled");
    assert_eq!(b["rigorous"], false);
    // Given hyperparameters: Theorem 3's setting, under the GP model.
    assert_eq!(b["hyperparameters_from_same_data"], false);
    assert!(
        b["probability"]
            .as_str()
            .unwrap()
            .contains("known hyperparameters (Assumption 4)"),
        "{b}"
    );
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        stdout.contains("bound (sampled, not rigorous (sampled suprema); probability under the GP model (Assumption 4))"),
        "{stdout}"
    );
    assert_eq!(b["delta"].as_f64().unwrap(), 0.01);
    assert!(
        b["outputs"][1]["value"].as_f64().unwrap() > 0.0
            && b["outputs"][1]["gradient"].as_f64().unwrap() > 0.0
    );
    assert!(b["tau"].as_f64().unwrap() > 0.0);
}

#[test]
fn branch_and_bound_is_rigorous_and_never_below_the_sampled_supremum() {
    let dir = tempfile::tempdir().unwrap();
    drag_data(dir.path());
    let bound = |method: &str, name: &str| -> serde_json::Value {
        let mut args = DRAG_GP.to_vec();
        args.extend_from_slice(&[
            "--bound",
            "--box",
            "1:2",
            "--delta",
            "0.01",
            "--method",
            method,
            "--bound-out",
            name,
        ]);
        let out = run_in(dir.path(), &args);
        assert_eq!(
            out.status.code(),
            Some(0),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        serde_json::from_str(&std::fs::read_to_string(dir.path().join(name)).unwrap()).unwrap()
    };
    let (bb, sampled) = (
        bound("branch_and_bound", "BB.json"),
        bound("sampled", "S.json"),
    );
    assert_eq!(bb["method"], "branch_and_bound");
    assert_eq!(bb["rigorous"], true);
    assert_eq!(bb["hyperparameters_from_same_data"], false);
    for o in 0..2 {
        for key in ["value", "gradient"] {
            let (r, s) = (
                bb["outputs"][o][key].as_f64().unwrap(),
                sampled["outputs"][o][key].as_f64().unwrap(),
            );
            // The sampled maximum carries a 1.02 margin; the proven one is within 1 %.
            assert!(r >= s / 1.02 && r <= 1.05 * s, "{key} {o}: {r} vs {s}");
        }
    }
}

/// Issue 29: hyperparameters fitted on the data the bound is conditioned on are not
/// Theorem 3's known ones. The bound's proven suprema stay `rigorous`, but B.json and the
/// printed label say where the hyperparameters came from.
#[test]
fn a_bound_on_hyperparameters_fitted_on_the_same_data_says_so() {
    let dir = tempfile::tempdir().unwrap();
    drag_data(dir.path());
    let out = run_in(
        dir.path(),
        &[
            "learn",
            "--inputs",
            "X.csv",
            "--targets",
            "Y.csv",
            "--fit",
            "--restarts",
            "2",
            "--bound",
            "--box",
            "1:2",
            "--delta",
            "0.01",
            "--method",
            "grid",
            "--points",
            "50",
            "--bound-out",
            "B.json",
        ],
    );
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let b: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("B.json")).unwrap()).unwrap();
    assert_eq!(b["method"], "grid");
    assert_eq!(b["rigorous"], true);
    assert_eq!(b["hyperparameters_from_same_data"], true);
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        stdout.contains(
            "bound (grid, rigorous given the hyperparameters; they were fitted on these data, which Theorem 3 does not cover)"
        ),
        "{stdout}"
    );
}

#[test]
fn fitting_beats_the_starting_hyperparameters() {
    let dir = tempfile::tempdir().unwrap();
    drag_data(dir.path());
    let lml = |args: &[&str], name: &str| {
        let mut all = vec![
            "learn",
            "--inputs",
            "X.csv",
            "--targets",
            "Y.csv",
            "--hyper-out",
            name,
        ];
        all.extend_from_slice(args);
        let out = run_in(dir.path(), &all);
        assert_eq!(
            out.status.code(),
            Some(0),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        let h: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(dir.path().join(name)).unwrap()).unwrap();
        h["outputs"][1]["log_marginal_likelihood"].as_f64().unwrap()
    };
    let fixed = lml(&[], "fixed.json");
    let fitted = lml(&["--fit", "--restarts", "3", "--seed", "4"], "fit.json");
    assert!(fitted > fixed, "fit {fitted} vs start {fixed}");
    // Every start's end point and likelihood are in H.json; the best is the one reported.
    let h: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("fit.json")).unwrap())
            .unwrap();
    let starts = h["outputs"][1]["starts"].as_array().unwrap();
    let origins: Vec<&str> = starts
        .iter()
        .map(|s| s["origin"].as_str().unwrap())
        .collect();
    assert_eq!(origins, ["data", "given", "random"]);
    let best = starts
        .iter()
        .map(|s| s["log_marginal_likelihood"].as_f64().unwrap())
        .fold(f64::NEG_INFINITY, f64::max);
    assert!(
        (best - fitted).abs() <= 1e-9 * fitted.abs(),
        "{best} vs {fitted}"
    );
    for s in starts {
        assert!(s["end"]["noise_std"].as_f64().unwrap() > 0.0);
        assert!(s["termination"].is_string());
    }
}

#[test]
fn learns_from_a_system_log() {
    let dir = tempfile::tempdir().unwrap();
    let mut log = String::from("x_0,x_1,x_2,x_3,u_0,u_1,xdot_0,xdot_1,xdot_2,xdot_3\n");
    for k in 0..30 {
        let (th, v) = (0.1 * k as f64 - 1.5, 1.0 + k as f64 / 29.0);
        let (w, a) = (0.3, -0.5);
        log.push_str(&format!(
            "0,0,{th},{v},{w},{a},{},{},{w},{}\n",
            v * th.cos(),
            v * th.sin(),
            a - 0.1 * v * v
        ));
    }
    write(dir.path(), "log.csv", &log);
    write(dir.path(), "XS.csv", "v\n1.5\n");
    let out = run_in(
        dir.path(),
        &[
            "learn",
            "--system",
            "dubins_car",
            "--log",
            "log.csv",
            "--gp-inputs",
            "3",
            "--signal-std",
            "0.5",
            "--predict",
            "XS.csv",
            "--out",
            "P.csv",
        ],
    );
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let pred = std::fs::read_to_string(dir.path().join("P.csv")).unwrap();
    let f: Vec<f64> = pred
        .lines()
        .nth(1)
        .unwrap()
        .split(',')
        .map(|s| s.parse().unwrap())
        .collect();
    assert!(f[0].abs() < 1e-3, "h_ω = 0: {}", f[0]);
    assert!((f[3] + 0.225).abs() < 1e-3, "h_a(1.5) = −0.225: {}", f[3]);
}

/// Each bad input exits 2 with a message naming what is wrong, and writes nothing.
#[test]
fn bad_input_exits_2_with_file_row_and_column() {
    let dir = tempfile::tempdir().unwrap();
    drag_data(dir.path());
    write(dir.path(), "ragged.csv", "v\n1.0\n1.5,2\n");
    write(dir.path(), "word.csv", "v\n1.0\nfast\n");
    write(dir.path(), "nan.csv", "v\n1.0\nNaN\n");
    write(dir.path(), "short.csv", "h0,h1\n0,0\n");
    write(dir.path(), "badlog.csv", "x_0,x_1\n0,0\n");
    let cases: Vec<(Vec<&str>, Vec<&str>)> = vec![
        (
            vec!["--inputs", "ragged.csv", "--targets", "Y.csv"],
            vec!["ragged.csv:3", "expected 1 fields"],
        ),
        (
            vec!["--inputs", "word.csv", "--targets", "Y.csv"],
            vec!["word.csv:3", "column `v`", "`fast`"],
        ),
        (
            vec!["--inputs", "nan.csv", "--targets", "Y.csv"],
            vec!["nan.csv:3", "column `v`", "finite"],
        ),
        (
            vec!["--inputs", "X.csv", "--targets", "short.csv"],
            vec!["short.csv", "1 data rows", "60"],
        ),
        (
            vec![
                "--inputs",
                "X.csv",
                "--targets",
                "Y.csv",
                "--bound",
                "--box",
                "2:1",
                "--delta",
                "0.1",
            ],
            vec!["--box", "LO < HI"],
        ),
        (
            vec![
                "--inputs",
                "X.csv",
                "--targets",
                "Y.csv",
                "--bound",
                "--box",
                "1:2",
                "--delta",
                "1.5",
            ],
            vec!["--delta", "(0, 1)"],
        ),
        (
            vec!["--inputs", "X.csv", "--targets", "Y.csv", "--signal-std=-1"],
            vec!["--signal-std", "positive"],
        ),
        (
            vec![
                "--inputs",
                "X.csv",
                "--targets",
                "Y.csv",
                "--lengthscales",
                "0",
            ],
            vec!["--lengthscales", "positive"],
        ),
        (
            vec![
                "--inputs",
                "X.csv",
                "--targets",
                "Y.csv",
                "--noise-std",
                "0",
            ],
            vec!["--noise-std", "positive"],
        ),
        (
            vec![
                "--inputs",
                "X.csv",
                "--targets",
                "Y.csv",
                "--lengthscales",
                "1e-200",
            ],
            vec!["--lengthscales", "positive", "degenerates"],
        ),
        (
            vec![
                "--inputs",
                "X.csv",
                "--targets",
                "Y.csv",
                "--signal-std",
                "1e200",
            ],
            vec!["--signal-std", "degenerates"],
        ),
        (
            vec![
                "--inputs",
                "X.csv",
                "--targets",
                "Y.csv",
                "--noise-std",
                "1e-200",
            ],
            vec!["--noise-std", "1e-30"],
        ),
        (
            vec![
                "--inputs",
                "X.csv",
                "--targets",
                "Y.csv",
                "--kernel",
                "nope",
            ],
            vec!["--kernel", "nope", "--plugin PATH"],
        ),
        (
            vec![
                "--inputs",
                "X.csv",
                "--targets",
                "Y.csv",
                "--max-memory",
                "lots",
            ],
            vec!["--max-memory", "`lots`"],
        ),
        (
            vec![
                "--inputs",
                "X.csv",
                "--targets",
                "Y.csv",
                "--max-memory",
                "10k",
            ],
            vec!["X.csv", "60 rows need", "limit of 10240 bytes"],
        ),
        (
            vec!["--system", "dubins_car", "--log", "badlog.csv"],
            vec!["badlog.csv:1", "x_2"],
        ),
        (
            vec!["--system", "unicycle", "--log", "badlog.csv"],
            vec!["unicycle", "dubins_car"],
        ),
        (
            vec!["--inputs", "missing.csv", "--targets", "Y.csv"],
            vec!["missing.csv", "cannot open"],
        ),
    ];
    let before = std::fs::read_dir(dir.path()).unwrap().count();
    for (args, needles) in cases {
        let mut all = vec!["learn"];
        all.extend(args.iter().copied());
        all.extend([
            "--predict",
            "XS.csv",
            "--out",
            "P.csv",
            "--hyper-out",
            "H.json",
        ]);
        let out = run_in(dir.path(), &all);
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {stderr}");
        for n in needles {
            assert!(stderr.contains(n), "{args:?}: expected `{n}` in {stderr}");
        }
    }
    assert_eq!(
        std::fs::read_dir(dir.path()).unwrap().count(),
        before,
        "nothing written"
    );
}

/// Issue 15: a registered plugin kernel (Matérn 5/2 from libcl1_matern) works in `cl1 learn`
/// for the fit, the predictions, their gradients and the bounds.
#[test]
fn a_plugin_kernel_fits_predicts_and_bounds() {
    let dir = tempfile::tempdir().unwrap();
    drag_data(dir.path());
    let matern = plugin_support::matern();
    let out = run_in(
        dir.path(),
        &[
            "--plugin",
            matern.to_str().unwrap(),
            "learn",
            "--inputs",
            "X.csv",
            "--targets",
            "Y.csv",
            "--kernel",
            "matern52",
            "--fit",
            "--restarts",
            "2",
            "--predict",
            "XS.csv",
            "--out",
            "P.csv",
            "--hyper-out",
            "H.json",
            "--bound",
            "--box",
            "1:2",
            "--delta",
            "0.01",
            "--method",
            "grid",
        ],
    );
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(stdout.contains("matern52 kernel"), "{stdout}");
    let h: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("H.json")).unwrap()).unwrap();
    assert_eq!(h["outputs"][1]["kernel"], "matern52");
    assert_eq!(h["outputs"][1]["starts"].as_array().unwrap().len(), 2);
    let pred = std::fs::read_to_string(dir.path().join("P.csv")).unwrap();
    for (line, v) in pred.lines().skip(1).zip([1.25f64, 1.5, 1.75]) {
        let f: Vec<f64> = line.split(',').map(|s| s.parse().unwrap()).collect();
        assert!((f[4] + 0.1 * v * v).abs() < 0.01, "mean at {v}: {}", f[4]);
        assert!((f[6] + 0.2 * v).abs() < 0.05, "gradient at {v}: {}", f[6]);
        assert!(
            (f[4] + 0.1 * v * v).abs() <= f[7],
            "the bound covers the truth"
        );
    }
}

/// Issue 15: a prediction that is not finite (the gradient at x = 10³⁰⁸ overflows to
/// ∞·0) fails with exit 1, naming the column and the input, and writes nothing.
#[test]
fn issue_15_a_non_finite_prediction_fails_and_names_where() {
    let dir = tempfile::tempdir().unwrap();
    drag_data(dir.path());
    write(dir.path(), "far.csv", "v\n1.5\n1e308\n");
    let out = run_in(
        dir.path(),
        &[
            "learn",
            "--inputs",
            "X.csv",
            "--targets",
            "Y.csv",
            "--lengthscales",
            "0.1",
            "--predict",
            "far.csv",
            "--out",
            "P.csv",
            "--hyper-out",
            "H.json",
        ],
    );
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{stderr}");
    for needle in ["`grad_0_0` = NaN", "far.csv:3", "1e308"] {
        assert!(stderr.contains(needle), "expected `{needle}` in {stderr}");
    }
    assert!(!dir.path().join("P.csv").exists() && !dir.path().join("H.json").exists());
}

/// Issue 15: targets so large that the fit's box would overflow (they panicked the fit at
/// ~10¹⁵⁵) and targets whose squares overflow are bad input, exit 2.
#[test]
fn issue_15_huge_targets_are_bad_input() {
    let dir = tempfile::tempdir().unwrap();
    drag_data(dir.path());
    let mut y = String::from("h\n");
    for k in 0..60 {
        y.push_str(&format!("{:e}\n", 1e155 * (1.0 + (k as f64).sin())));
    }
    write(dir.path(), "huge.csv", &y);
    for extra in [&["--fit"][..], &[][..]] {
        let mut args = vec!["learn", "--inputs", "X.csv", "--targets", "huge.csv"];
        args.extend_from_slice(extra);
        let out = run_in(dir.path(), &args);
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{extra:?}: {stderr}");
        assert!(
            stderr.contains("targets") && stderr.contains("rescale"),
            "{stderr}"
        );
    }
}

/// Issue 15: 10⁵ rows would need 80 GB per Gram matrix: refused up front with the number.
#[test]
fn issue_15_too_many_rows_are_refused_with_the_memory_needed() {
    let dir = tempfile::tempdir().unwrap();
    let mut x = String::from("v\n");
    let mut y = String::from("h\n");
    for k in 0..100_000 {
        x.push_str(&format!("{}\n", k as f64 * 1e-5));
        y.push_str("0\n");
    }
    write(dir.path(), "bigx.csv", &x);
    write(dir.path(), "bigy.csv", &y);
    let out = run_in(
        dir.path(),
        &[
            "learn",
            "--inputs",
            "bigx.csv",
            "--targets",
            "bigy.csv",
            "--fit",
        ],
    );
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{stderr}");
    for needle in [
        "bigx.csv",
        "100000 rows need 400.0 GB",
        "80.0 GB each",
        "MemTotal",
    ] {
        assert!(stderr.contains(needle), "expected `{needle}` in {stderr}");
    }
}
