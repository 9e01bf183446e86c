//! `cl1 certify WORLD [--out DIR]`: the tube the CL1-GP controller guarantees for a world
//! file (math.md §6.4) — designed on the prior-only bound (mode `cl1`), which fixes the filter
//! bandwidth `ω` and the law's `T_s`/`Γ`, then re-certified with those fixed for every GP
//! batch of `[learning]` (mode `cl1_gp`). Writes `DIR/certificate.json` and prints a table of
//! every constant.

use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::Arc;

use cl1::ccm::metric_for_world;
use cl1::certify::{
    LawParameters, LawRequest, TubeCertificate, TubeRequest, constants_fn, design, gp_bounds,
    recertify, tube_set,
};
use cl1::gp::{MultiOutputGp, learn_for_experiment};
use cl1::io::sha256_hex as hex;
use cl1::plan::{PlanningProblem, TubeProfile};
use cl1::report::write_file_atomically;
use cl1::spec::{AdaptationLaw, Experiment};
use cl1::{Error, LearnedModel, Result};
use serde_json::json;

/// `max ‖u_d‖` of the world's plan on the nominal model (10 % margin), or the input bounds'
/// largest norm without a planner.
fn input_bound(experiment: &Experiment, model: &LearnedModel) -> Result<f64> {
    let ib = experiment.system.input_bounds();
    let box_norm = ib
        .lower
        .iter()
        .zip(ib.upper.iter())
        .map(|(l, h)| l.abs().max(h.abs()).powi(2))
        .sum::<f64>()
        .sqrt();
    let Some(planner) = &experiment.planner else {
        return Ok(box_norm);
    };
    let Some(settings) = planner.problem_settings().cloned() else {
        return Ok(box_norm);
    };
    let problem = PlanningProblem::for_experiment(
        experiment,
        model,
        TubeProfile::Constant(settings.tube_radius),
        &settings,
    )?;
    let plan = planner.plan(&problem)?;
    if !plan.status.is_solved() {
        return Ok(box_norm);
    }
    let u = plan.trajectory.inputs();
    Ok(1.1
        * (0..u.ncols())
            .map(|k| u.column(k).norm())
            .fold(0.0, f64::max))
}

fn row(name: &str, v: f64) {
    println!("  {name:<34} {v:>14.6e}");
}

fn print(label: &str, c: &TubeCertificate) {
    let s = &c.solution;
    let k = &s.constants;
    println!("{label}");
    for (n, v) in [
        ("ρ", c.rho),
        ("ρ_r", c.rho_r),
        ("ρ_a", c.rho_a),
        ("ε", c.epsilon),
        ("ω (rad/s)", s.omega),
        ("ζ_ω", s.zeta_omega),
        ("ζ_Γ / ζ_Ts", s.zeta_adaptation),
        ("α̲", k.alpha_lower),
        ("ᾱ", k.alpha_upper),
        ("λ", k.lambda),
        ("Δ_ΘB", k.theta_b),
        ("Δ_B†", k.b_pinv),
        ("sup ‖B‖", k.b_norm),
        ("sup ‖f̄‖", k.drift_norm),
        ("Δ_h̃", k.h_tilde),
        ("Δ_∂h̃", k.h_tilde_jacobian),
        ("Δ_u_d", k.u_d),
        ("Δ_u_fb", k.u_feedback),
        ("θ_max", s.derived.theta_max),
        ("Δ_ẋ", s.derived.state_rate),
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
pub fn run(world: &Path, out: Option<PathBuf>, epsilon: f64, rho_a: f64) -> Result<ExitCode> {
    let experiment = Experiment::load(world)?;
    let source = experiment
        .metric
        .as_ref()
        .ok_or_else(|| Error::setting("metric", "certification needs a [metric] section"))?;
    let learning = experiment
        .learning
        .as_ref()
        .ok_or_else(|| Error::setting("learning", "certification needs a [learning] section"))?;
    let controller = experiment.controller.as_ref().ok_or_else(|| {
        Error::setting("controller", "certification needs a [controller] section")
    })?;
    let (metric, _) = metric_for_world(experiment.system.as_ref(), source)?;
    let metric_hash = hex(serde_json::to_string(&metric.to_file(None))
        .unwrap_or_default()
        .as_bytes());
    let set = tube_set(&experiment)?;
    let r0 = experiment.monte_carlo.initial_error.norm();
    let nominal = LearnedModel::nominal(Arc::clone(&experiment.system));
    let u_d = input_bound(&experiment, &nominal)?;
    let law = match controller.law {
        AdaptationLaw::PiecewiseConstant => LawRequest::PiecewiseConstant {
            sample_period: controller.control_period,
            a_s: controller.a_s,
        },
        AdaptationLaw::Projection => LawRequest::Projection {
            rate: controller.adaptation_rate,
            epsilon_theta: 0.1,
            a_s: controller.a_s,
        },
    };
    let times: Vec<f64> = (0..=100).map(|k| 0.1 * k as f64).collect();

    // Prior only (mode cl1): the design fixes ω and the law.
    let prior_gp = MultiOutputGp::fit(
        learning.kernel.as_ref(),
        learning.noise_std,
        learning.inputs.clone(),
        &nalgebra::DMatrix::zeros(experiment.system.state_dim(), 0),
        &nalgebra::DMatrix::zeros(0, experiment.system.input_dim()),
    )?;
    // A known deterministic bound is valid on its own event: take the minimum (math.md §3.5).
    let known = |h: (f64, f64)| match learning.prior_bound {
        Some(pb) => (h.0.min(pb.value), h.1.min(pb.jacobian)),
        None => h,
    };
    let prior_h = known(gp_bounds(&prior_gp, &set, learning.delta, experiment.seed)?);
    let mut constants = constants_fn(&metric, &nominal, &set, prior_h, u_d, experiment.seed)?;
    // The design chooses ω (the smallest with ζ_ω ≤ ε); the world's filter bandwidth is not
    // imposed, since at 20 rad/s no ε of this size is reachable.
    let request = TubeRequest {
        initial_error: r0,
        epsilon,
        rho_a,
        bandwidth: None,
        law,
    };
    let prior = design(&request, &mut constants)?;
    let (omega, fixed_law): (f64, LawParameters) = (prior.omega, prior.law);
    let prior_cert = TubeCertificate::new(
        prior,
        learning.delta,
        &times,
        metric_hash.clone(),
        String::new(),
    )?;
    print(
        &format!("{} — prior-only bound (mode cl1)", experiment.name),
        &prior_cert,
    );

    let mut batches = Vec::new();
    for &n in learning.batches.iter().filter(|&&n| n > 0) {
        let gp = learn_for_experiment(&experiment, n, true)?;
        let h = known(gp_bounds(&gp, &set, learning.delta, experiment.seed)?);
        let model = LearnedModel::with_mean(Arc::clone(&experiment.system), Arc::new(gp.clone()));
        let mut constants = constants_fn(&metric, &model, &set, h, u_d, experiment.seed)?;
        let sol = recertify(omega, &fixed_law, r0, 10.0 * prior_cert.rho, &mut constants)?;
        let data = cl1::gp::experiment_dataset(&experiment, n)?;
        let data_hash =
            hex(format!("{:?}{:?}", data.states.as_slice(), data.targets.as_slice()).as_bytes());
        let cert =
            TubeCertificate::new(sol, learning.delta, &times, metric_hash.clone(), data_hash)?;
        print(
            &format!(
                "\n{} — GP bound with N = {n} (mode cl1_gp; ω and the law unchanged)",
                experiment.name
            ),
            &cert,
        );
        batches.push(json!({ "data_size": n, "certificate": cert }));
    }
    let doc = json!({
        "world": { "name": experiment.name, "file_hash": experiment.file_hash },
        "version": env!("CARGO_PKG_VERSION"),
        "initial_error": r0,
        "prior": prior_cert,
        "batches": batches,
    });
    let dir = out.unwrap_or_else(|| PathBuf::from("out").join(&experiment.name));
    std::fs::create_dir_all(&dir).map_err(|e| Error::io(&dir, e))?;
    let path = dir.join("certificate.json");
    let text = serde_json::to_string_pretty(&doc)
        .map_err(|e| Error::setting("certificate", e.to_string()))?;
    write_file_atomically(&path, format!("{text}\n").as_bytes())?;
    println!("\nwrote {}", path.display());
    Ok(ExitCode::SUCCESS)
}
