//! `cl1 run`: the paper's Dubins-car experiment (Fig. 4) end to end from its world file, the
//! results contract, determinism across `--jobs`, no partial output after an interrupt, the
//! exit statuses, and the no-argument default.

mod common;

use std::process::{Command, Stdio};
use std::time::Duration;

use common::{cl1, repo_root, results, write};
use serde_json::Value;

fn mode<'a>(r: &'a Value, label: &str) -> &'a Value {
    r["modes"]
        .as_array()
        .unwrap()
        .iter()
        .find(|m| m["label"] == label)
        .unwrap_or_else(|| panic!("no mode `{label}`"))
}

fn plan<'a>(r: &'a Value, label: &str) -> &'a Value {
    r["plans"]
        .as_array()
        .unwrap()
        .iter()
        .find(|m| m["mode"] == label)
        .unwrap()
}

#[test]
fn the_forest_reproduces_fig4() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("forest");
    let o = cl1(&[
        "run",
        "worlds/dubins_forest.toml",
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
    let r = results(&out);
    assert_eq!(r["world"]["name"], "dubins_forest");
    assert_eq!(r["runs_per_mode"], 10);
    assert_eq!(r["certified_runs_safe"], true);
    // The baselines are not certified. `ccm` tracks the plan of `cl1` (the same path); under
    // the paper's drag neither baseline collides with this metric (the README shows at which
    // drag they start to), but the drag breaks the CCM's own promise: every ccm run rises
    // above its nominal decaying bound √(ᾱ/α̲) r₀ e^{−λt}, which holds only without
    // uncertainty.
    let ccm = mode(&r, "ccm");
    assert_eq!(ccm["certified"], false);
    assert_eq!(ccm["plan_of"], "cl1");
    assert_eq!(plan(&r, "ccm")["cost"], plan(&r, "cl1")["cost"]);
    for label in ["ccm", "ccm_own_plan"] {
        let s = &mode(&r, label)["summary"];
        assert_eq!(s["collisions"], 0, "{label}: {s}");
        assert_eq!(s["runs_with_uub_violations"], 10, "{label}: {s}");
    }
    assert_eq!(mode(&r, "ccm_own_plan")["plan_of"], "ccm_own_plan");
    // The runs differ: the initial positions spread over the ±10 cm box, and so do the max
    // errors (by millimetres: the drag's drift, ~0.15 m, dominates them).
    let starts: Vec<f64> = ccm["runs"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x["x0"][1].as_f64().unwrap())
        .collect();
    let spread = |v: &[f64]| {
        v.iter().copied().fold(f64::NEG_INFINITY, f64::max)
            - v.iter().copied().fold(f64::INFINITY, f64::min)
    };
    assert!(spread(&starts) > 0.08, "{starts:?}");
    let errors: Vec<f64> = ccm["runs"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x["max_error"].as_f64().unwrap())
        .collect();
    assert!(spread(&errors) > 0.005, "{errors:?}");
    // cl1 and cl1_gp: none collides, none leaves its tube, all reach the goal.
    for label in ["cl1", "cl1_gp_n25", "cl1_gp_n100"] {
        let m = mode(&r, label);
        let s = &m["summary"];
        assert_eq!(s["runs"], 10, "{label}");
        assert_eq!(s["collisions"], 0, "{label}: {s}");
        assert_eq!(s["tube_violations"], 0, "{label}: {s}");
        assert_eq!(s["reached_goal"], 10, "{label}: {s}");
        assert!(s["max_error_over_rho"].as_f64().unwrap() < 1.0);
        // Every tube holds and the input never saturates (the planner kept the feedback's
        // and the adaptive input's shares of the actuator range free).
        assert_eq!(s["runs_with_position_violations"], 0, "{label}: {s}");
        assert_eq!(s["runs_with_coordinate_violations"], 0, "{label}: {s}");
        assert_eq!(s["saturated_steps"], 0, "{label}: {s}");
        assert_eq!(s["guarantee_void"], 0, "{label}: {s}");
        // Every control step's geodesic converged within the step's evaluation budget: the
        // law always used a geodesic, as the certificate assumes.
        assert_eq!(s["geodesic_capped"], 0, "{label}: {s}");
        assert_eq!(s["geodesic_capped_poor_quality"], 0, "{label}: {s}");
        // Every curve the law used was shown to stay in the tube set, with a proven energy.
        assert_eq!(s["geodesic_unproven_energy"], 0, "{label}: {s}");
        assert_eq!(s["geodesic_outside_proven_set"], 0, "{label}: {s}");
        assert!(m["rho_position"].as_f64().unwrap() < m["rho"].as_f64().unwrap());
        // The run's certificate covers the sampled-data loop; only the held feedback's rates
        // are sampled (theory.md §6.8), so it is not rigorous and names them.
        assert_eq!(m["certificate_rigorous"], false, "{label}");
        assert_eq!(
            m["sampled_constants"].as_array().unwrap().len(),
            3,
            "{label}: {m}"
        );
        for run in m["runs"].as_array().unwrap() {
            for key in [
                "seed",
                "x0",
                "reached_goal",
                "collided",
                "collision_time",
                "max_error",
                "max_error_over_rho",
                "tube_violations",
                "steps",
                "max_position_error_over_rho_position",
                "max_coordinate_error_over_margin",
                "saturated_steps",
                "guarantee_void",
            ] {
                assert!(run.get(key).is_some(), "run lacks `{key}`");
            }
        }
    }
    // Learning shrinks the tube (all three certified by the same minimal fixed point); the
    // plan in the smallest tube is no costlier than the prior's, and the certified plans'
    // costs lie within 5 % of each other (ALTRO converges to nearby local optima).
    let rho = |l: &str| mode(&r, l)["rho"].as_f64().unwrap();
    assert!(rho("cl1_gp_n100") < rho("cl1_gp_n25") && rho("cl1_gp_n25") < rho("cl1"));
    let cost = |l: &str| plan(&r, l)["cost"].as_f64().unwrap();
    assert!(cost("cl1_gp_n100") <= cost("cl1"));
    let costs = [cost("cl1"), cost("cl1_gp_n25"), cost("cl1_gp_n100")];
    let (lo, hi) = (
        costs.iter().copied().fold(f64::INFINITY, f64::min),
        costs.iter().copied().fold(0.0, f64::max),
    );
    assert!(hi <= 1.05 * lo, "{costs:?}");
    // The same initial errors in every mode (runs with the same index share x₀ − x_d(0); ccm
    // and cl1 share the plan, so x₀ too).
    assert_eq!(
        mode(&r, "ccm")["runs"][3]["x0"],
        mode(&r, "cl1")["runs"][3]["x0"]
    );
    // Outputs: one CSV per run with the contract's columns, figures in PNG and SVG.
    let csv = std::fs::read_to_string(out.join("runs/cl1_gp_n100_0.csv")).unwrap();
    let header = csv.lines().next().unwrap();
    assert!(
        header.starts_with("t,p_x") && header.ends_with("error,rho,uub,energy"),
        "{header}"
    );
    // The energy bounds the error, ‖x − x_d‖ ≤ √(E/α̲), on every recorded sample (α̲ of the
    // certificate's metric).
    let alpha_lower = r["certificates"][0]["constants"]["alpha_lower"]["value"]
        .as_f64()
        .unwrap();
    for line in csv.lines().skip(1) {
        let v: Vec<f64> = line.split(',').map(|x| x.parse().unwrap()).collect();
        let (err, energy) = (v[v.len() - 4], v[v.len() - 1]);
        assert!(
            err <= (energy / alpha_lower).sqrt() * (1.0 + 1e-6) + 1e-9,
            "{line}"
        );
    }
    assert!(csv.lines().count() > 100);
    // The default trace selection keeps the first 10 runs of every mode: all of them here.
    assert_eq!(std::fs::read_dir(out.join("runs")).unwrap().count(), 5 * 10);
    let table = std::fs::read_to_string(out.join("runs.csv")).unwrap();
    assert_eq!(table.lines().count(), 1 + 5 * 10);
    assert!(
        table
            .lines()
            .next()
            .unwrap()
            .starts_with("label,mode,data_size,run,seed,x0_p_x")
    );
    for f in ["tracks", "tracking_error", "gp_bound"] {
        for ext in ["png", "svg"] {
            let meta = std::fs::metadata(out.join(format!("{f}.{ext}"))).unwrap();
            assert!(meta.len() > 1000, "{f}.{ext}");
        }
    }
    let table = String::from_utf8_lossy(&o.stdout);
    assert!(
        table.contains("cl1_gp_n100") && table.contains("tracking"),
        "{table}"
    );
    // The rigour lines say what is proven, for which controller and under which model.
    assert!(
        table.contains(
            "certificate: not rigorous; sampled: feedback_input_gain (sampled), feedback_rate (sampled), feedback_self_gain (sampled); probability 1 − δ under the GP model of h with known hyperparameters (Assumption 4)\n  covering the sampled-data loop (predictor hold, feedback hold, filter delay counted, theory.md §6.8); not yet proven: reference between knots, rounding margins"
        ),
        "{table}"
    );
    assert!(!table.contains("certificate: rigorous"), "{table}");
    // results.json's certificate objects carry the same statement (fields added, none renamed).
    for c in r["certificates"].as_array().unwrap() {
        assert_eq!(c["rigorous"], false, "{c}");
        assert_eq!(c["covers"], "sampled_data", "{c}");
        let uncounted = c["uncounted"].as_array().unwrap();
        for term in ["reference_between_knots", "rounding"] {
            assert!(uncounted.iter().any(|u| u == term), "{term}: {c}");
        }
        // Counted since the controller keeps its curves in the tube set (theory.md §4.7,
        // "Where the curve runs").
        for term in ["energy_quadrature", "geodesic_box"] {
            assert!(!uncounted.iter().any(|u| u == term), "{term}: {c}");
        }
        assert!(
            c["probability"]
                .as_str()
                .unwrap()
                .starts_with("under the GP model of h with known hyperparameters (Assumption 4)"),
            "{c}"
        );
    }
}

#[test]
fn the_same_seed_gives_identical_results_for_any_number_of_jobs() {
    let dir = tempfile::tempdir().unwrap();
    let mut texts = Vec::new();
    for jobs in ["1", "2"] {
        let out = dir.path().join(format!("j{jobs}"));
        let o = cl1(&[
            "run",
            "worlds/dubins_forest.toml",
            "--out",
            out.to_str().unwrap(),
            "--runs",
            "3",
            "--jobs",
            jobs,
            "--seed",
            "5",
            "--quiet",
        ]);
        assert_eq!(
            o.status.code(),
            Some(0),
            "{}",
            String::from_utf8_lossy(&o.stderr)
        );
        texts.push(std::fs::read(out.join("results.json")).unwrap());
    }
    assert_eq!(texts[0], texts[1]);
    let r: Value = serde_json::from_slice(&texts[0]).unwrap();
    assert_eq!(r["seed"], 5);
    assert_eq!(mode(&r, "cl1")["runs"].as_array().unwrap().len(), 3);
}

#[test]
fn json_goes_to_stdout() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("j");
    let o = cl1(&[
        "run",
        "worlds/dubins_forest.toml",
        "--out",
        out.to_str().unwrap(),
        "--runs",
        "1",
        "--modes",
        "cl1",
        "--json",
    ]);
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let printed: Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(printed, results(&out));
    assert_eq!(printed["modes"].as_array().unwrap().len(), 1);
}

#[test]
fn an_interrupted_run_leaves_no_partial_output() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("interrupted");
    let mut child = Command::new(env!("CARGO_BIN_EXE_cl1"))
        .args(["run", "worlds/dubins_forest.toml", "--quiet", "--out"])
        .arg(&out)
        .current_dir(repo_root())
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    std::thread::sleep(Duration::from_millis(600));
    child.kill().unwrap();
    child.wait().unwrap();
    assert!(!out.exists(), "a killed run left {}", out.display());
}

#[test]
fn a_certified_run_that_leaves_its_tube_exits_1_with_its_results() {
    // A truth 5× beyond the prior bound the certificate assumed (3 v² ≫ 0.625): the input
    // saturates and the cl1 runs leave the tube. The results are still written. (Prior only:
    // with data from this truth the GP's batches are not certifiable at all.)
    let dir = tempfile::tempdir().unwrap();
    let text = std::fs::read_to_string(repo_root().join("worlds/dubins_forest.toml"))
        .unwrap()
        .replace("coefficient = 0.1", "coefficient = 3.0")
        .replace("batches = [0, 25, 100]", "batches = [0]");
    let world = write(dir.path(), "strong_drag.toml", &text);
    let out = dir.path().join("o");
    let o = cl1(&[
        "run",
        world.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--runs",
        "2",
        "--modes",
        "cl1",
        "--quiet",
    ]);
    assert_eq!(
        o.status.code(),
        Some(1),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let r = results(&out);
    assert_eq!(r["certified_runs_safe"], false);
    let s = &mode(&r, "cl1")["summary"];
    assert!(s["tube_violations"].as_u64().unwrap() > 0 || s["collisions"].as_u64().unwrap() > 0);
}

/// Runs a variant of the forest (each line passed through `edit`) and returns the exit
/// status, the results and the terminal output.
fn forest_variant(edit: impl Fn(&str) -> Option<String>, args: &[&str]) -> (i32, Value, String) {
    let dir = tempfile::tempdir().unwrap();
    let text: String = std::fs::read_to_string(repo_root().join("worlds/dubins_forest.toml"))
        .unwrap()
        .lines()
        .map(|l| edit(l).unwrap_or_else(|| l.to_string()) + "\n")
        .collect();
    let world = write(dir.path(), "variant.toml", &text);
    let out = dir.path().join("o");
    let mut all = vec![
        "run",
        world.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ];
    all.extend_from_slice(args);
    let o = cl1(&all);
    let code = o.status.code().unwrap();
    assert!(
        code == 0 || code == 1,
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    (
        code,
        results(&out),
        String::from_utf8_lossy(&o.stdout).into_owned(),
    )
}

#[test]
fn a_certified_run_whose_input_saturates_is_reported_guarantee_void() {
    // Measurement noise (which the certificate does not cover) makes the L1 estimate and
    // the feedback jitter beyond their certified shares: inputs clip, the runs stay in the
    // tube, and the guarantee is reported void with exit status 1.
    let (code, r, table) = forest_variant(
        |l| {
            l.starts_with("extra_time = ")
                .then(|| format!("{l}\nmeasurement_noise_std = 0.003"))
        },
        &["--runs", "3", "--modes", "cl1", "--quiet"],
    );
    assert_eq!(code, 1, "{table}");
    assert_eq!(r["certified_runs_safe"], false);
    let m = mode(&r, "cl1");
    let s = &m["summary"];
    assert_eq!(s["guarantee_void"], 3, "{s}");
    assert!(s["saturated_steps"].as_u64().unwrap() > 0);
    for run in m["runs"].as_array().unwrap() {
        assert_eq!(run["guarantee_void"], true);
        assert!(run["saturated_steps"].as_u64().unwrap() > 0);
    }
    let why = r["certified_failures"].as_array().unwrap();
    assert!(
        why.iter()
            .any(|w| w.as_str().unwrap().contains("guarantee void")),
        "{why:?}"
    );
    assert!(table.contains("VOID (3 runs)"), "{table}");
    assert!(table.contains("CERTIFIED GUARANTEE NOT MET"), "{table}");
}

/// Where the CCM-only tracker fails: at five times the paper's drag (0.5 v²) both baselines,
/// on the cl1 plan and on their own, collide in every run (README, "at which drag").
#[test]
fn the_ccm_baselines_collide_under_five_times_the_drag() {
    let (_, r, _) = forest_variant(
        |l| {
            l.starts_with("coefficient = ")
                .then(|| "coefficient = 0.5".to_string())
        },
        &["--runs", "4", "--modes", "ccm,ccm_own_plan", "--quiet"],
    );
    for label in ["ccm", "ccm_own_plan"] {
        let s = &mode(&r, label)["summary"];
        assert_eq!(s["collisions"], 4, "{label}: {s}");
    }
}

#[test]
fn tight_actuator_limits_are_reported_not_hidden() {
    // |a| ≤ 1.2 m/s² instead of 3: ccm (no margins, not certified) saturates and says so; the
    // certified modes plan inside the limits tightened by their certified shares and never
    // saturate, or — where the shares leave no room — report that no certified plan exists.
    let (code, r, table) = forest_variant(
        |l| {
            l.starts_with("type = \"dubins_car\"")
                .then(|| "type = \"dubins_car\"\naccel_max = 1.2".to_string())
        },
        &["--runs", "3", "--quiet"],
    );
    let ccm = &mode(&r, "ccm_own_plan")["summary"];
    assert!(ccm["saturated_steps"].as_u64().unwrap() > 0, "{ccm}");
    assert_eq!(ccm["guarantee_void"], 0, "ccm is not certified: {ccm}");
    let mut failed = 0;
    for label in ["cl1", "cl1_gp_n25", "cl1_gp_n100"] {
        let m = mode(&r, label);
        if plan(&r, label)["solved"] == true {
            assert_eq!(
                m["summary"]["saturated_steps"], 0,
                "{label}: {}",
                m["summary"]
            );
            let margins = m["input_margins"].as_array().unwrap();
            assert!(margins[1].as_f64().unwrap() < 1.2, "{label}: {margins:?}");
        } else {
            failed += 1;
            let why = r["certified_failures"].as_array().unwrap();
            assert!(
                why.iter().any(|w| w
                    .as_str()
                    .unwrap()
                    .starts_with(&format!("{label}: no certified plan"))),
                "{why:?}"
            );
            // And it says which bound stopped it and which world-file keys move it (#31.3).
            assert!(
                why.iter().any(|w| {
                    let w = w.as_str().unwrap();
                    w.starts_with(&format!("{label}: no certified plan"))
                        && w.contains("what moves it: ")
                        && (w.contains("`[certificate] rho_a`") || w.contains("`[planner]"))
                }),
                "{why:?}"
            );
            // Said plainly: not run for want of a plan, not "left its tube".
            assert!(
                r["unplanned_modes"]
                    .as_array()
                    .unwrap()
                    .iter()
                    .any(|m| m == label),
                "{}",
                r["unplanned_modes"]
            );
            assert!(table.contains("NOT PLANNED, so not run"), "{table}");
        }
    }
    assert_eq!(code, if failed > 0 { 1 } else { 0 }, "{table}");
    assert!(table.contains("saturated"), "{table}");
}

#[test]
fn bad_arguments_exit_2_and_write_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("never");
    let o_str = out.to_str().unwrap();
    for args in [
        vec!["run", "worlds/missing.toml", "--out", o_str],
        vec![
            "run",
            "worlds/dubins_forest.toml",
            "--modes",
            "lqr",
            "--out",
            o_str,
        ],
        vec![
            "run",
            "worlds/dubins_forest.toml",
            "--jobs",
            "0",
            "--out",
            o_str,
        ],
        vec![
            "run",
            "worlds/dubins_forest.toml",
            "--runs",
            "0",
            "--out",
            o_str,
        ],
    ] {
        let o = cl1(&args);
        assert_eq!(
            o.status.code(),
            Some(2),
            "{args:?}: {}",
            String::from_utf8_lossy(&o.stderr)
        );
        let stderr = String::from_utf8_lossy(&o.stderr);
        assert_eq!(stderr.lines().count(), 1, "{stderr}");
        assert!(!out.exists());
    }
}

#[test]
fn without_arguments_cl1_runs_the_embedded_forest() {
    let dir = tempfile::tempdir().unwrap();
    let o = Command::new(env!("CARGO_BIN_EXE_cl1"))
        .current_dir(dir.path())
        .output()
        .unwrap();
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let r = results(&dir.path().join("out/dubins_forest"));
    assert_eq!(r["world"]["name"], "dubins_forest");
    assert_eq!(r["modes"].as_array().unwrap().len(), 5);
}

#[test]
fn the_bug_trap_reproduces_fig5() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("trap");
    let o = cl1(&[
        "run",
        "worlds/quadrotor_bugtrap.toml",
        "--out",
        out.to_str().unwrap(),
        "--runs",
        "4",
        "--quiet",
    ]);
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let r = results(&out);
    // BIT* finds a way out of the trap for every data size; 100 points give the smallest
    // tube (at N = 25 the correctly capped Jacobian bound keeps ρ near the prior's).
    for label in ["cl1", "cl1_gp_n25", "cl1_gp_n100"] {
        let p = plan(&r, label);
        assert_eq!(p["solved"], true, "{label}: {p}");
        assert_eq!(p["planner"], "bit_star");
        let m = mode(&r, label);
        let s = &m["summary"];
        assert_eq!(s["tube_violations"], 0, "{label}: {s}");
        assert_eq!(s["runs_with_position_violations"], 0, "{label}: {s}");
        assert_eq!(s["runs_with_coordinate_violations"], 0, "{label}: {s}");
        assert_eq!(s["saturated_steps"], 0, "{label}: {s}");
        // A few steps right after the start stop at the geodesic's evaluation budget (the
        // BFGS descent continues at the next step), but every curve the law used passed the
        // geodesic-quality check.
        assert_eq!(s["geodesic_capped_poor_quality"], 0, "{label}: {s}");
        assert_eq!(s["geodesic_unproven_energy"], 0, "{label}: {s}");
        assert_eq!(s["geodesic_outside_proven_set"], 0, "{label}: {s}");
        assert_eq!(s["collisions"], 0, "{label}: {s}");
        assert_eq!(s["reached_goal"], 4, "{label}: {s}");
    }
    for key in ["rho", "rho_position"] {
        let rho = |l: &str| mode(&r, l)[key].as_f64().unwrap();
        assert!(rho("cl1_gp_n100") < rho("cl1_gp_n25") && rho("cl1_gp_n100") < rho("cl1"));
    }
    // The CCM law alone, on the same plan as cl1, hits the trap's walls under the drag and
    // the thrust offset (the paper's Fig. 5 baseline).
    let ccm = mode(&r, "ccm");
    assert_eq!(ccm["plan_of"], "cl1");
    assert!(
        ccm["summary"]["collisions"].as_u64().unwrap() > 0,
        "{}",
        ccm["summary"]
    );
    // The GP bound shrinks from the prior to N = 25 to N = 100.
    let b: Vec<f64> = r["gp_bounds"]
        .as_array()
        .unwrap()
        .iter()
        .map(|g| g["h_tilde"].as_f64().unwrap())
        .collect();
    assert!(b.windows(2).all(|w| w[1] < w[0]), "{b:?}");
    // The tracks figure carries the search graph.
    let svg = std::fs::read_to_string(out.join("tracks.svg")).unwrap();
    assert!(svg.contains("search tree"));
}
