//! Certifying a whole experiment (math.md §6.4): the prior-only design of mode `cl1` fixes
//! the filter bandwidth `ω` (the world's filter) and the law's `T_s`/`Γ`; every GP batch of
//! `[learning]` is then re-certified with those fixed (mode `cl1_gp`, step 8: "no
//! retuning"). Mode `ccm` gets the nominal CCM tube `√(ᾱ/α̲) r₀` — what the metric alone
//! promises when there is no uncertainty.
//!
//! The certificates' JSON entries follow the `certificate.json` contract:
//! `{"mode", "data_size", "rho", "rho_r", "rho_a", "epsilon", "filter_bandwidth",
//! "adaptation_rate" | "sampling_period", "delta", "uub", "constants", ...}`.

use std::sync::Arc;

use serde_json::{Value, json};

use super::certificate::TubeCertificate;
use super::conditions::LawParameters;
use super::design::{LawRequest, TubeRequest, design, recertify};
use super::experiment::{constants_fn, gp_bounds, tube_set};
use super::plan_bounds::PlanBounds;
use crate::ccm::Metric;
use crate::error::{Error, Result};
use crate::gp::{LearnedBatch, MultiOutputGp};
use crate::learned::LearnedModel;
use crate::plan::{PlanningProblem, TubeProfile};
use crate::spec::{AdaptationLaw, Experiment};

/// The certificates of one experiment.
#[derive(Debug, Clone)]
pub struct ExperimentCertificates {
    /// `r₀ = ‖initial-error half-widths‖ ≥ ‖x_d(0) − x₀‖`.
    pub initial_error: f64,
    /// Mode `ccm`'s tube `√(ᾱ/α̲) r₀` (no uncertainty assumed).
    pub nominal_rho: f64,
    /// Mode `cl1`: the prior-only bound.
    pub prior: TubeCertificate,
    /// Mode `cl1_gp`: one certificate per GP batch `(N, certificate)`, `N > 0`.
    pub batches: Vec<(usize, TubeCertificate)>,
    /// The plan bounds `Δ_{u_d}`, `Δ_{ẋ_d}` used.
    pub plan_bounds: PlanBounds,
}

impl ExperimentCertificates {
    /// The certificate of `cl1_gp` with `n` data points (`n = 0`: the prior one).
    pub fn for_data_size(&self, n: usize) -> Option<&TubeCertificate> {
        if n == 0 {
            return Some(&self.prior);
        }
        self.batches.iter().find(|(k, _)| *k == n).map(|(_, c)| c)
    }

    /// The `certificate.json` entries: `cl1` (prior), then `cl1_gp` per batch.
    pub fn entries(&self) -> Vec<Value> {
        let mut out = vec![entry("cl1", 0, &self.prior)];
        out.extend(self.batches.iter().map(|(n, c)| entry("cl1_gp", *n, c)));
        out
    }
}

fn entry(mode: &str, data_size: usize, c: &TubeCertificate) -> Value {
    let s = &c.solution;
    let mut v = json!({
        "mode": mode,
        "data_size": data_size,
        "rho": c.rho,
        "rho_r": c.rho_r,
        "rho_a": c.rho_a,
        "epsilon": c.epsilon,
        "initial_error": s.initial_error,
        "filter_bandwidth": s.omega,
        "delta": c.delta,
        "uub": c.uub.iter().map(|(t, r)| [*t, *r]).collect::<Vec<_>>(),
        "zeta_omega": s.zeta_omega,
        "zeta_adaptation": s.zeta_adaptation,
        "constants": s.constants,
        "derived": s.derived,
        "law": s.law,
        "bound_forms": c.bound_forms,
        "metric_hash": c.metric_hash,
        "data_hash": c.data_hash,
    });
    match s.law {
        LawParameters::Projection { rate, .. } => v["adaptation_rate"] = json!(rate),
        LawParameters::PiecewiseConstant { sample_period, .. } => {
            v["sampling_period"] = json!(sample_period)
        }
    }
    v
}

/// The bounds (10 % margin) of the world's plan on `model` with the planner's own tube
/// radius ([`PlanBounds::of`]), or the input box's largest norm without a (solved) plan.
pub fn plan_input_bound(experiment: &Experiment, model: &LearnedModel) -> Result<PlanBounds> {
    let ib = experiment.system.input_bounds();
    let box_norm = ib
        .lower
        .iter()
        .zip(ib.upper.iter())
        .map(|(l, h)| l.abs().max(h.abs()).powi(2))
        .sum::<f64>()
        .sqrt();
    let Some(planner) = &experiment.planner else {
        return Ok(PlanBounds::input(box_norm));
    };
    let Some(settings) = planner.problem_settings().cloned() else {
        return Ok(PlanBounds::input(box_norm));
    };
    let problem = PlanningProblem::for_experiment(
        experiment,
        model,
        TubeProfile::Constant(settings.tube_radius),
        &settings,
    )?;
    let plan = planner.plan(&problem)?;
    if !plan.status.is_solved() {
        return Ok(PlanBounds::input(box_norm));
    }
    let inputs = experiment
        .learning
        .as_ref()
        .map_or_else(Vec::new, |l| l.inputs.clone());
    Ok(PlanBounds::of(&plan.trajectory, model, &inputs).scaled(1.1))
}

/// Times at which the UUB is sampled: 101 points over the plan horizon (at least 10 s).
fn uub_times(experiment: &Experiment) -> Vec<f64> {
    let horizon = experiment
        .planner
        .as_ref()
        .and_then(|p| p.problem_settings().map(|s| s.horizon))
        .unwrap_or(10.0)
        .max(10.0)
        + experiment.simulation.extra_time;
    (0..=100).map(|k| horizon * k as f64 / 100.0).collect()
}

/// Certifies the experiment for `batches` (the learned GPs, `N > 0`) under the plan bounds
/// `plan` (`Δ_{u_d}`, `Δ_{ẋ_d}`).
pub fn certify_experiment(
    experiment: &Experiment,
    metric: &Metric,
    batches: &[LearnedBatch],
    plan: PlanBounds,
) -> Result<ExperimentCertificates> {
    let learning = experiment
        .learning
        .as_ref()
        .ok_or_else(|| Error::setting("learning", "certification needs a [learning] section"))?;
    let controller = experiment.controller.as_ref().ok_or_else(|| {
        Error::setting("controller", "certification needs a [controller] section")
    })?;
    let metric_hash = crate::io::sha256_hex(
        serde_json::to_string(&metric.to_file(None))
            .unwrap_or_default()
            .as_bytes(),
    );
    let set = tube_set(experiment)?;
    let r0 = experiment.monte_carlo.initial_error.norm();
    let nominal = LearnedModel::nominal(Arc::clone(&experiment.system));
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
    let times = uub_times(experiment);
    // A known deterministic bound holds on its own event: take the minimum (math.md §3.5).
    let known = |h: (f64, f64)| match learning.prior_bound {
        Some(pb) => (h.0.min(pb.value), h.1.min(pb.jacobian)),
        None => h,
    };

    // Prior only (mode cl1): the design checks the world's ω and fixes the law.
    let prior_gp = MultiOutputGp::fit(
        learning.kernel.as_ref(),
        learning.noise_std,
        learning.inputs.clone(),
        &nalgebra::DMatrix::zeros(experiment.system.state_dim(), 0),
        &nalgebra::DMatrix::zeros(0, learning.outputs(experiment.system.input_dim())),
    )?;
    let directions = learning.directions.as_ref();
    let prior_h = known(gp_bounds(&prior_gp, &set, learning.delta, experiment.seed)?);
    let mut constants = constants_fn(
        metric,
        &nominal,
        &set,
        &learning.inputs,
        directions,
        prior_h,
        plan,
        experiment.seed,
    )?;
    let request = TubeRequest {
        initial_error: r0,
        epsilon: experiment.certificate.epsilon,
        rho_a: experiment.certificate.rho_a,
        bandwidth: Some(controller.filter.bandwidth()),
        law,
    };
    let prior = design(&request, &mut constants)?;
    let (omega, fixed_law) = (prior.omega, prior.law);
    let prior = TubeCertificate::new(
        prior,
        learning.delta,
        &times,
        metric_hash.clone(),
        String::new(),
    )?;

    let mut certified = Vec::new();
    for batch in batches.iter().filter(|b| b.data_size > 0) {
        let h = known(gp_bounds(&batch.gp, &set, learning.delta, experiment.seed)?);
        let model = LearnedModel::with_mean(Arc::clone(&experiment.system), batch.gp.clone());
        let mut constants = constants_fn(
            metric,
            &model,
            &set,
            batch.gp.input_coordinates(),
            directions,
            h,
            plan,
            experiment.seed,
        )?;
        let sol = recertify(omega, &fixed_law, r0, 10.0 * prior.rho, &mut constants)?;
        let cert = TubeCertificate::new(
            sol,
            learning.delta,
            &times,
            metric_hash.clone(),
            batch.data_hash.clone(),
        )?;
        certified.push((batch.data_size, cert));
    }
    Ok(ExperimentCertificates {
        initial_error: r0,
        nominal_rho: (metric.alpha_upper() / metric.alpha_lower()).sqrt() * r0,
        prior,
        batches: certified,
        plan_bounds: plan,
    })
}
