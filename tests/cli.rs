//! The shipped world files check and render; the figures are real PNG and SVG files.

mod common;

use common::cl1;

#[test]
fn shipped_worlds_check() {
    for (world, needles) in [
        (
            "worlds/dubins_forest.toml",
            [
                "dubins_car: n = 4",
                "10 obstacles",
                "ccm, ccm_own_plan, cl1, cl1_gp",
            ],
        ),
        (
            "worlds/quadrotor_bugtrap.toml",
            [
                "planar_quadrotor: n = 6",
                "1 obstacles (1 wall)",
                "ccm, ccm_own_plan, cl1, cl1_gp",
            ],
        ),
    ] {
        let out = cl1(&["check", world]);
        let stdout = String::from_utf8_lossy(&out.stdout);
        assert_eq!(
            out.status.code(),
            Some(0),
            "{world}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
        for n in needles {
            assert!(stdout.contains(n), "{world}: expected `{n}` in\n{stdout}");
        }
    }
}

#[test]
fn render_writes_png_and_svg() {
    let dir = tempfile::tempdir().unwrap();
    let png = dir.path().join("forest.png");
    let svg = dir.path().join("trap.svg");
    let out = cl1(&[
        "render",
        "worlds/dubins_forest.toml",
        "--out",
        png.to_str().unwrap(),
    ]);
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let bytes = std::fs::read(&png).unwrap();
    assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n");
    // IHDR: width and height (big-endian) follow the chunk header; equal data scales make
    // the 16 m × 8 m forest about twice as wide as tall.
    let w = u32::from_be_bytes(bytes[16..20].try_into().unwrap());
    let h = u32::from_be_bytes(bytes[20..24].try_into().unwrap());
    assert_eq!(w, 1000);
    assert!((500..=600).contains(&h), "height {h}");

    let out = cl1(&[
        "render",
        "worlds/quadrotor_bugtrap.toml",
        "--out",
        svg.to_str().unwrap(),
    ]);
    assert_eq!(out.status.code(), Some(0));
    let text = std::fs::read_to_string(&svg).unwrap();
    assert!(text.starts_with("<svg") && text.contains("<polygon") && text.contains("start"));
    assert_eq!(
        std::fs::read_dir(dir.path()).unwrap().count(),
        2,
        "no temporary files left"
    );
}

#[test]
fn help_and_usage_errors() {
    let out = cl1(&["--help"]);
    assert_eq!(out.status.code(), Some(0));
    assert!(String::from_utf8_lossy(&out.stdout).contains("check"));
    // Every command's help is current (issue #21: `--help` still said "(later) run"): it
    // prints, promises nothing for later, and gives ρ no unit of its own (the tube bounds
    // ‖x − x_d‖, whose coordinates mix units).
    for args in [
        &["--help"][..],
        &["run", "--help"],
        &["check", "--help"],
        &["render", "--help"],
        &["learn", "--help"],
        &["metric", "synth", "--help"],
        &["metric", "verify", "--help"],
        &["metric", "eval", "--help"],
        &["certify", "--help"],
        &["plan", "--help"],
        &["bench", "--help"],
        &["merge", "--help"],
        &["plugins", "list", "--help"],
        &["plugins", "new", "--help"],
        &["plugins", "pin", "--help"],
    ] {
        let out = cl1(args);
        assert_eq!(out.status.code(), Some(0), "{args:?}");
        let text = String::from_utf8_lossy(&out.stdout).to_lowercase();
        for stale in ["(later)", "not yet", "todo", "ρ (m)", "ρ [m]"] {
            assert!(!text.contains(stale), "{args:?} says `{stale}`: {text}");
        }
    }
    let out = cl1(&["check"]);
    assert_eq!(
        out.status.code(),
        Some(2),
        "a missing argument is bad input"
    );
}

/// `cl1 bench --json` is the contract `{"benchmarks": [{"name", "median_ns", "p99_ns",
/// "max_ns", "samples"}, ..]}` with the named entries and the per-part breakdown (the times
/// are reported, never asserted beyond their order), plus the extra fields `capped` and
/// `cpu_*_ns`, the paced loop's entries and the machine's gaps.
#[test]
fn bench_json_is_the_contract() {
    let out = cl1(&["bench", "--json"]);
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let entries = v["benchmarks"].as_array().unwrap();
    let names: Vec<&str> = entries
        .iter()
        .map(|e| e["name"].as_str().unwrap())
        .collect();
    for required in [
        "car_control_step_n100",
        "pvtol_control_step_n100",
        "gp_mean_grad_n1000",
        "geodesic_car",
        "geodesic_pvtol",
        "car_gp_mean_jacobian_n100",
        "car_geodesic_law",
        "car_l1",
        "pvtol_l1",
    ] {
        assert!(
            names.contains(&required),
            "{required} missing from {names:?}"
        );
    }
    for e in entries {
        let f = |k: &str| e[k].as_f64().unwrap_or_else(|| panic!("{k} in {e}"));
        assert!(
            f("median_ns") > 0.0 && f("median_ns") <= f("p99_ns") && f("p99_ns") <= f("max_ns")
        );
        assert!(e["samples"].as_u64().unwrap() >= 1000, "{e}");
    }
    // The capped solves are reported (evaluation counts: deterministic, not timed). The
    // closed loops never reach the geodesic's budget; the jump entries, built to spend it,
    // do, and the whole-step entries carry the thread's CPU time.
    let entry = |name: &str| entries.iter().find(|e| e["name"] == name).unwrap();
    for key in ["car", "pvtol"] {
        for name in [
            format!("{key}_control_step_n100"),
            format!("{key}_geodesic_law"),
            format!("geodesic_{key}"),
        ] {
            assert_eq!(entry(&name)["capped"], 0, "{}", entry(&name));
        }
        let jump = entry(&format!("{key}_control_step_jump"));
        assert!(jump["capped"].as_u64().unwrap() > 1000, "{jump}");
        for name in [
            format!("{key}_control_step_n100"),
            format!("{key}_control_step_jump"),
        ] {
            let e = entry(&name);
            assert!(e["cpu_median_ns"].as_f64().unwrap() > 0.0, "{e}");
            assert!(e["cpu_p99_ns"].as_f64() <= e["cpu_max_ns"].as_f64(), "{e}");
        }
        // The paced loops (sleeping, polling): one second of periods (1000 at 1 kHz, 2000 at
        // 2 kHz), their missed deadlines counted (how many is the machine's: reported, not
        // asserted).
        for label in ["paced", "polled"] {
            let step = entry(&format!("{key}_{label}_step"));
            let periods = (1.0 / step["control_period_s"].as_f64().unwrap()).round() as u64;
            assert_eq!(step["samples"], periods, "{step}");
            assert!(step["deadline_misses"].as_u64().is_some(), "{step}");
            assert!(
                step["worst_response_ns"].as_f64() >= step["max_ns"].as_f64(),
                "{step}"
            );
            assert_eq!(entry(&format!("{key}_{label}_wakeup"))["samples"], periods);
        }
    }
    // What the machine takes from any computation: a second of back-to-back clock reads.
    let gaps = &v["machine"]["gaps"];
    let g = |k: &str| gaps[k].as_f64().unwrap_or_else(|| panic!("{k} in {gaps}"));
    assert!(
        g("seconds") >= 1.0 || gaps["count"].as_u64() == Some(1 << 16),
        "{gaps}"
    );
    assert!(
        g("count") == 0.0 || g("threshold_ns") < g("median_ns"),
        "{gaps}"
    );
    assert!(
        g("median_ns") <= g("p99_ns") && g("p99_ns") <= g("max_ns"),
        "{gaps}"
    );
    assert!((0.0..1.0).contains(&g("lost_fraction")), "{gaps}");
}
