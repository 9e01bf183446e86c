//! `cl1 certify WORLD [--out DIR]`: the tube the CL1-GP controller guarantees for a world
//! file (math.md §6.4) — designed on the prior-only bound (mode `cl1`) with the world's
//! filter bandwidth `ω` and `[certificate]` targets, which fixes the law's `T_s`/`Γ`, then
//! re-certified with those fixed for every GP batch of `[learning]` (mode `cl1_gp`). Writes
//! `DIR/certificate.json` and prints a table of every constant.

use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::Arc;

use cl1::ccm::metric_for_world;
use cl1::certify::{TubeCertificate, certify_experiment, plan_input_bound};
use cl1::gp::{FrozenHyperparameters, LearnedBatch};
use cl1::report::write_file_atomically;
use cl1::spec::Experiment;
use cl1::{Error, LearnedModel, Result};
use serde_json::json;

fn row(name: &str, v: f64) {
    println!("  {name:<34} {v:>14.6e}");
}

/// Prints every constant of a certificate under `label`.
pub fn print(label: &str, c: &TubeCertificate) {
    let s = &c.solution;
    let k = &s.constants;
    println!("{label}");
    for (n, v) in [
        ("ρ", c.rho),
        ("ρ_position (obstacle tube)", c.rho_position),
        ("ρ_r", c.rho_r),
        ("ρ_a", c.rho_a),
        ("ε", c.epsilon),
        ("r₀", s.initial_error),
        ("ω (rad/s)", s.omega),
        ("ζ_ω", s.zeta_omega),
        ("ζ_Γ / ζ_Ts", s.zeta_adaptation),
        ("α̲", k.alpha_lower),
        ("ᾱ", k.alpha_upper),
        ("λ", k.lambda),
        ("Δ_ΘB", k.theta_b),
        ("Δ_B†", k.b_pinv),
        ("sup ‖B‖", k.b_norm),
        ("sup ‖B_I‖", k.input_b_norm),
        ("sup ‖f̄‖", k.drift_norm),
        ("sup ‖f̄_I‖", k.input_drift_norm),
        ("Δ_h̃", k.h_tilde),
        ("Δ_∂h̃", k.h_tilde_jacobian),
        (
            "  GP's own Δ_h̃",
            c.h_bounds.map_or(f64::NAN, |h| h.gp_value),
        ),
        (
            "  GP's own Δ_∂h̃",
            c.h_bounds.map_or(f64::NAN, |h| h.gp_jacobian),
        ),
        ("  sup ‖ν‖", c.h_bounds.map_or(f64::NAN, |h| h.mean_sup)),
        (
            "  sup ‖∂ν/∂x‖",
            c.h_bounds.map_or(f64::NAN, |h| h.mean_jacobian_sup),
        ),
        ("Δ_u_d", k.u_d),
        ("Δ_u_fb", k.u_feedback),
        ("θ_max", s.derived.theta_max),
        ("Δ_ẋ (GP inputs)", s.derived.state_rate),
        ("Δ_ḣ̃", s.derived.h_tilde_rate),
        ("δ", c.delta),
        (
            "UUB at the last sample",
            c.uub.last().map_or(c.rho, |u| u.1),
        ),
    ] {
        row(n, v);
    }
    if !c.rho_coordinates.is_empty() {
        let margins: Vec<String> = c
            .rho_coordinates
            .iter()
            .map(|r| format!("{r:.4}"))
            .collect();
        println!("  {:<34} [{}]", "ρ_i per coordinate", margins.join(", "));
    }
    if !c.input_margins.is_empty() {
        let margins: Vec<String> = c.input_margins.iter().map(|r| format!("{r:.4}")).collect();
        println!(
            "  {:<34} [{}]",
            "input margins Δ_u_fb + θ_max‖e_j‖",
            margins.join(", ")
        );
    }
}

/// Runs `cl1 certify`.
pub fn run(
    world: &Path,
    out: Option<PathBuf>,
    epsilon: Option<f64>,
    rho_a: Option<f64>,
) -> Result<ExitCode> {
    let mut experiment = Experiment::load(world)?;
    for (name, v) in [("--epsilon", epsilon), ("--rho-a", rho_a)] {
        if let Some(v) = v
            && !(v.is_finite() && v > 0.0)
        {
            return Err(Error::setting(
                name,
                format!("expected a positive radius (m), got {v}"),
            ));
        }
    }
    if let Some(e) = epsilon {
        experiment.certificate.epsilon = e;
    }
    if let Some(r) = rho_a {
        experiment.certificate.rho_a = r;
    }
    let source = experiment
        .metric
        .as_ref()
        .ok_or_else(|| Error::setting("metric", "certification needs a [metric] section"))?;
    let learning = experiment
        .learning
        .as_ref()
        .ok_or_else(|| Error::setting("learning", "certification needs a [learning] section"))?;
    let (metric, _) = metric_for_world(experiment.system.as_ref(), source)?;
    let nominal = LearnedModel::nominal(Arc::clone(&experiment.system));
    let u_d = plan_input_bound(&experiment, &nominal)?;
    // The hyperparameters are settled before any batch (given, or fitted on their own data).
    let frozen = FrozenHyperparameters::for_experiment(&experiment)?;
    let batches = learning
        .batches
        .iter()
        .filter(|&&n| n > 0)
        .map(|&n| LearnedBatch::learn(&experiment, &frozen, n))
        .collect::<Result<Vec<_>>>()?;
    let certs = certify_experiment(&experiment, &metric, &frozen, &batches, u_d)?;
    let h = certs.hyperparameters.clone();
    println!(
        "hyperparameters: {}{}",
        h.source,
        match (h.fit_size, h.fit_seed) {
            (Some(n), Some(s)) =>
                format!(" on {n} separate samples (seed {s}), frozen for every batch"),
            _ => " (the world file's values), frozen for every batch".into(),
        }
    );
    println!(
        "design: ε = {:.4}, ρ_a = {:.4} at ω = {:.1} rad/s (target ρ = {:.4} m); every mode below is the minimal ρ with that design",
        certs.design.epsilon, certs.design.rho_a, certs.design.omega, certs.design.rho
    );
    print(
        &format!("{} — prior-only bound (mode cl1)", experiment.name),
        &certs.prior,
    );
    for (n, c) in &certs.batches {
        print(
            &format!(
                "\n{} — GP bound with N = {n} (mode cl1_gp; ω and the law unchanged)",
                experiment.name
            ),
            c,
        );
    }
    println!(
        "\nmode ccm: nominal tube √(ᾱ/α̲)·r₀ = {:.4} m, position {:.4} m (no uncertainty assumed)",
        certs.nominal_rho, certs.nominal_rho_position
    );
    println!("\n{:<16} {:>10} {:>14}", "mode", "ρ (m)", "ρ_position (m)");
    println!(
        "{:<16} {:>10.4} {:>14.4}",
        "ccm (nominal)", certs.nominal_rho, certs.nominal_rho_position
    );
    println!(
        "{:<16} {:>10.4} {:>14.4}",
        "cl1", certs.prior.rho, certs.prior.rho_position
    );
    for (n, c) in &certs.batches {
        println!(
            "{:<16} {:>10.4} {:>14.4}",
            format!("cl1_gp N = {n}"),
            c.rho,
            c.rho_position
        );
    }
    println!(
        "(sampled, not proven: {})",
        cl1::certify::SAMPLED_CONSTANTS.join("; ")
    );
    let doc = json!({
        "world": { "name": experiment.name, "file_hash": experiment.file_hash },
        "version": env!("CARGO_PKG_VERSION"),
        "initial_error": certs.initial_error,
        "nominal_rho": certs.nominal_rho,
        "nominal_rho_position": certs.nominal_rho_position,
        "design": certs.design_entry(),
        "hyperparameters": certs.hyperparameters,
        "certificates": certs.entries(),
    });
    let dir = out.unwrap_or_else(|| PathBuf::from("out").join(&experiment.name));
    std::fs::create_dir_all(&dir).map_err(|e| Error::io(&dir, e))?;
    let path = dir.join("certificate.json");
    let text = serde_json::to_string_pretty(&doc)
        .map_err(|e| Error::setting("certificate", e.to_string()))?;
    write_file_atomically(&path, format!("{text}\n").as_bytes())?;
    println!("wrote {}", path.display());
    Ok(ExitCode::SUCCESS)
}
