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
use cl1::gp::LearnedBatch;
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
    let batches = learning
        .batches
        .iter()
        .filter(|&&n| n > 0)
        .map(|&n| LearnedBatch::learn(&experiment, n))
        .collect::<Result<Vec<_>>>()?;
    let certs = certify_experiment(&experiment, &metric, &batches, u_d)?;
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
        "\nmode ccm: nominal tube √(ᾱ/α̲)·r₀ = {:.4} m (no uncertainty assumed)",
        certs.nominal_rho
    );
    let doc = json!({
        "world": { "name": experiment.name, "file_hash": experiment.file_hash },
        "version": env!("CARGO_PKG_VERSION"),
        "initial_error": certs.initial_error,
        "nominal_rho": certs.nominal_rho,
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
