//! `cl1 certify WORLD --out DIR`: the forest's certificate (prior-only design, then each GP
//! batch with ω and T_s fixed), its JSON contract, and a clear error for an impossible
//! request.

mod common;

use common::cl1;

#[test]
fn the_forest_certifies_and_learning_shrinks_the_tube_without_retuning() {
    let dir = tempfile::tempdir().unwrap();
    let out = cl1(&[
        "certify",
        "worlds/dubins_forest.toml",
        "--out",
        dir.path().to_str().unwrap(),
    ]);
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        stdout.contains("Δ_ΘB") && stdout.contains("mode cl1_gp"),
        "{stdout}"
    );
    // The car's position coordinates are both in metres, so its position tube carries the
    // unit; ρ, on the state-space norm of mixed coordinates, never does.
    assert!(stdout.contains("ρ_position [m]"), "{stdout}");
    assert!(
        !stdout.contains("ρ [") && !stdout.contains("ρ (m"),
        "{stdout}"
    );
    let doc: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(dir.path().join("certificate.json")).unwrap(),
    )
    .unwrap();
    let certs = doc["certificates"].as_array().unwrap();
    // The contract: one entry per mode and GP batch, with the named fields.
    for c in certs {
        for key in [
            "mode",
            "data_size",
            "rho",
            "rho_r",
            "rho_a",
            "epsilon",
            "filter_bandwidth",
            "sampling_period",
            "delta",
            "uub",
            "constants",
        ] {
            assert!(c.get(key).is_some(), "missing `{key}` in {c}");
        }
    }
    let prior = &certs[0];
    assert_eq!(prior["mode"], "cl1");
    assert_eq!(prior["data_size"], 0);
    let rho0 = prior["rho"].as_f64().unwrap();
    let omega = prior["filter_bandwidth"].as_f64().unwrap();
    assert!(prior["zeta_omega"].as_f64().unwrap() <= prior["epsilon"].as_f64().unwrap());
    assert!(prior["zeta_adaptation"].as_f64().unwrap() <= prior["rho_a"].as_f64().unwrap());
    assert!(
        prior["bound_forms"]
            .as_array()
            .unwrap()
            .iter()
            .any(|f| f.as_str().unwrap().contains("[DER]"))
    );
    let batches = &certs[1..];
    assert_eq!(
        batches
            .iter()
            .map(|b| (
                b["mode"].as_str().unwrap(),
                b["data_size"].as_u64().unwrap()
            ))
            .collect::<Vec<_>>(),
        [("cl1_gp", 25), ("cl1_gp", 100)]
    );
    let uub_tail = |c: &serde_json::Value| {
        c["uub"].as_array().unwrap().last().unwrap()[1]
            .as_f64()
            .unwrap()
    };
    let (mut last, mut last_uub) = (rho0, uub_tail(prior));
    for c in batches {
        assert_eq!(
            c["filter_bandwidth"].as_f64().unwrap(),
            omega,
            "ω is not retuned"
        );
        assert_eq!(c["law"], prior["law"], "the law (T_s) is not retuned");
        let rho = c["rho"].as_f64().unwrap();
        assert!(rho < last, "more data, smaller tube: {rho} vs {last}");
        last = rho;
        let u = uub_tail(c);
        assert!(
            u < last_uub,
            "more data, smaller ultimate bound: {u} vs {last_uub}"
        );
        last_uub = u;
        assert!(!c["data_hash"].as_str().unwrap().is_empty());
        let uub = c["uub"].as_array().unwrap();
        assert!(uub.iter().all(|s| s[1].as_f64().unwrap() <= rho + 1e-12));
        // The UUB decays: its last sample is below its first.
        assert!(uub.last().unwrap()[1].as_f64().unwrap() < uub[0][1].as_f64().unwrap() + 1e-12);
    }
}

#[test]
fn an_impossible_request_is_a_clear_error() {
    let dir = tempfile::tempdir().unwrap();
    let out = cl1(&[
        "certify",
        "worlds/dubins_forest.toml",
        "--rho-a",
        "0.001",
        "--out",
        dir.path().to_str().unwrap(),
    ]);
    assert_eq!(out.status.code(), Some(2));
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        stderr.contains("infeasible") && stderr.contains("ρ_a = 1.0000e-3"),
        "{stderr}"
    );
    assert!(!dir.path().join("certificate.json").exists());
}

/// Issue #28: when the nominal plan does not solve, the certificate falls back on the input
/// box's norm for `u_d` and may then be infeasible; the refusal named only the rate and the
/// bandwidth (`raise controller.rate_hz`), never the plan that was the cause.
#[test]
fn an_infeasible_certificate_after_an_unsolved_plan_names_the_plan() {
    let dir = tempfile::tempdir().unwrap();
    // 1 s cannot reach a goal 12 m away at v ≤ 2 m/s: the nominal plan stops unsolved.
    let text =
        std::fs::read_to_string(common::repo_root().join("worlds/dubins_forest.toml")).unwrap();
    let at = text.find("horizon = 8.0").expect("the forest's horizon");
    let end = at + text[at..].find('\n').unwrap();
    let world = common::write(
        dir.path(),
        "short.toml",
        &format!("{}horizon = 1.0{}", &text[..at], &text[end..]),
    );
    // ρ_a = 0.05 lies between the sampled-data ζ_Ts with the plan's u_d (0.033, the shipped
    // world) and with the input box's norm (0.066): the fallback alone makes it infeasible.
    let out = cl1(&[
        "certify",
        world.to_str().unwrap(),
        "--rho-a",
        "0.05",
        "--out",
        dir.path().join("c").to_str().unwrap(),
    ]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{stderr}");
    assert_eq!(stderr.trim().lines().count(), 1, "{stderr}");
    for needle in [
        "infeasible adaptation",
        "the nominal plan with `planner.tube_radius` = 0.25 did not solve",
        "check the planner settings first (`cl1 plan`)",
    ] {
        assert!(stderr.contains(needle), "expected `{needle}` in {stderr}");
    }
}
