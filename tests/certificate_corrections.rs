//! The certificate holds as stated on the shipped worlds: the prior bound caps `h − ν` (not
//! `h`), the hyperparameters are frozen before any batch, the prior and every batch are
//! certified by the same minimal fixed point after one design, and the per-direction tubes
//! (`rho_position`, `rho_coordinates`) are reported beside the Euclidean `ρ`, each `≤ ρ`.

mod common;

use common::certify;
use serde_json::Value;

/// A number, or the `value` of a constant's `{value, method, rigorous}`.
fn f(v: &Value) -> f64 {
    v.as_f64()
        .or_else(|| v["value"].as_f64())
        .unwrap_or_else(|| panic!("not a number: {v}"))
}

/// Regression for the cap defect: `[learning.prior_bound]` bounds `‖h‖`, but a batch needs
/// `‖h − ν_N‖ ≤ ‖h‖ + ‖ν_N‖`; the cap used must be the prior plus the mean's supremum.
fn assert_caps_bound_h_minus_nu(doc: &Value) {
    for c in doc["certificates"].as_array().unwrap() {
        let g = &c["gp_bound"];
        let (pv, pj) = (f(&g["prior"][0]), f(&g["prior"][1]));
        let n = c["data_size"].as_u64().unwrap();
        if n == 0 {
            assert_eq!(f(&g["mean_sup"]), 0.0);
            assert_eq!(f(&g["value"]), f(&g["gp_value"]).min(pv), "{g}");
            continue;
        }
        assert!(
            f(&g["mean_sup"]) > 0.0,
            "the mean's supremum is recorded: {g}"
        );
        let value = f(&g["gp_value"]).min(pv + f(&g["mean_sup"]));
        let jacobian = f(&g["gp_jacobian"]).min(pj + f(&g["mean_jacobian_sup"]));
        assert_eq!(f(&g["value"]), value, "{g}");
        assert_eq!(f(&g["jacobian"]), jacobian, "{g}");
        // The constants the tube was computed with are these.
        assert_eq!(f(&c["constants"]["h_tilde"]), value);
        assert_eq!(f(&c["constants"]["h_tilde_jacobian"]), jacobian);
    }
}

/// Every batch reports the same frozen hyperparameters, fitted on a separate data set.
fn assert_frozen_hyperparameters(doc: &Value, experiment_seed: u64) {
    let h = &doc["hyperparameters"];
    assert_eq!(h["source"], "fit", "{h}");
    assert_eq!(h["fit_size"], 200);
    assert_ne!(h["fit_seed"].as_u64().unwrap(), experiment_seed);
    assert!(!h["fit_data_hash"].as_str().unwrap().is_empty());
    let certs = doc["certificates"].as_array().unwrap();
    for c in certs {
        assert_eq!(
            &c["hyperparameters"], h,
            "{} N = {}",
            c["mode"], c["data_size"]
        );
        // The fitting data are none of the batches'.
        assert_ne!(c["data_hash"], h["fit_data_hash"]);
    }
}

/// One design, then the same minimal fixed point for the prior and every batch.
fn assert_one_procedure(doc: &Value) {
    let certs = doc["certificates"].as_array().unwrap();
    let design = &doc["design"];
    for c in certs {
        assert_eq!(c["minimal"], true);
        assert_eq!(
            c["filter_bandwidth"], design["filter_bandwidth"],
            "ω unchanged"
        );
        assert_eq!(c["law"], design["law"], "T_s unchanged");
        // The fixed point is consistent: ρ = √(ᾱ/α̲) r₀ + ε + ρ_a with ε ≥ ζ_ω, ρ_a ≥ ζ_Ts.
        let k = &c["constants"];
        let rho_r = (f(&k["alpha_upper"]) / f(&k["alpha_lower"])).sqrt() * f(&c["initial_error"])
            + f(&c["epsilon"]);
        assert!((f(&c["rho"]) - rho_r - f(&c["rho_a"])).abs() < 1e-9);
        assert!(f(&c["zeta_omega"]) <= f(&c["epsilon"]));
        assert!(f(&c["zeta_adaptation"]) <= f(&c["rho_a"]));
        // Minimal: within 1e-5 of ζ itself (the slack of the iteration).
        assert!(f(&c["epsilon"]) <= f(&c["zeta_omega"]) * (1.0 + 2e-6));
        assert!(f(&c["rho_a"]) <= f(&c["zeta_adaptation"]) * (1.0 + 2e-6));
    }
    // The prior's minimal ρ is below the design's target sum.
    assert!(f(&certs[0]["rho"]) < f(&design["rho_target"]));
}

/// `rho_position` and every coordinate margin are reported and `≤ ρ`.
fn assert_directions(doc: &Value, n: usize) {
    for c in doc["certificates"].as_array().unwrap() {
        let rho = f(&c["rho"]);
        let pos = f(&c["rho_position"]);
        assert!(pos > 0.0 && pos <= rho, "{pos} vs {rho}");
        let coords = c["rho_coordinates"].as_array().unwrap();
        assert_eq!(coords.len(), n);
        assert!(coords.iter().all(|r| f(r) > 0.0 && f(r) <= rho));
        let margins = c["input_margins"].as_array().unwrap();
        assert!(margins.iter().all(|m| f(m) > 0.0));
    }
}

#[test]
fn the_forest_certificate_holds_as_stated() {
    let (doc, stdout) = certify(&["worlds/dubins_forest.toml"]);
    assert_caps_bound_h_minus_nu(&doc);
    assert_frozen_hyperparameters(&doc, 7);
    assert_one_procedure(&doc);
    assert_directions(&doc, 4);
    let certs = doc["certificates"].as_array().unwrap();
    let rho: Vec<f64> = certs.iter().map(|c| f(&c["rho"])).collect();
    // ρ(N = 100) < ρ(N = 25) ≤ ρ(prior), all by the same procedure.
    assert_eq!(rho.len(), 3);
    assert!(rho[2] < rho[1] && rho[1] <= rho[0], "{rho:?}");
    // The position tube is strictly tighter than the Euclidean one on this metric.
    assert!(f(&certs[0]["rho_position"]) < 0.9 * rho[0]);
    // ρ and ρ_position side by side in the output.
    assert!(stdout.contains("ρ_position"), "{stdout}");
    assert!(
        stdout.contains("certificate: not rigorous; sampled: feedback_input_gain (sampled), feedback_rate (sampled), feedback_self_gain (sampled); "),
        "{stdout}"
    );
    assert!(
        stdout.contains("covering the sampled-data loop (predictor hold"),
        "{stdout}"
    );
}

#[test]
fn the_bug_trap_certificate_holds_as_stated() {
    let (doc, stdout) = certify(&["worlds/quadrotor_bugtrap.toml"]);
    assert_caps_bound_h_minus_nu(&doc);
    assert_frozen_hyperparameters(&doc, 11);
    assert_one_procedure(&doc);
    assert_directions(&doc, 6);
    let certs = doc["certificates"].as_array().unwrap();
    let rho: Vec<f64> = certs.iter().map(|c| f(&c["rho"])).collect();
    assert_eq!(rho.len(), 3);
    // 100 points beat 25 and the prior. At N = 25 the Jacobian bound capped by
    // B_∂ + sup‖∂ν‖ (> B_∂) puts ρ a few per cent above the prior's (5.5 % with the rigorous
    // suprema) — the honest cost of the correct cap (the old cap by B_∂ alone was not a
    // bound on ∂(h − ν)).
    assert!(rho[2] < rho[1] && rho[2] < rho[0], "{rho:?}");
    assert!(rho[1] <= 1.1 * rho[0], "{rho:?}");
    let g25 = &certs[1]["gp_bound"];
    assert!(f(&g25["jacobian"]) > f(&g25["prior"][1]), "{g25}");
    assert!(stdout.contains("ρ_position"), "{stdout}");
}
