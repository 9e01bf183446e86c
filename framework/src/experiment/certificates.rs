//! Certifying a whole experiment (theory.md §6.4): the design on the prior-only bound fixes
//! the filter bandwidth `ω` (the world's filter) and the law's `T_s`/`Γ`; the prior (mode
//! `cl1`) and every GP batch of `[learning]` (mode `cl1_gp`) are then certified by the same
//! minimal fixed point with those fixed (step 8: "no retuning"). Mode `ccm` gets the nominal
//! CCM tube `√(ᾱ/α̲) r₀` — what the metric alone promises when there is no uncertainty.
//!
//! The certificates' JSON entries follow the `certificate.json` contract:
//! `{"mode", "data_size", "rho", "rho_r", "rho_a", "epsilon", "filter_bandwidth",
//! "adaptation_rate" | "sampling_period", "delta", "uub", "constants", "decaying", ...}`
//! (`"decaying"`: the decaying tubes per direction, [`DecayingTube`]). Each says what it
//! covers: `"rigorous"` (every constant of the argument proven, no more), `"covers"`
//! (`"sampled_data"` or `"continuous_time"`, [`crate::certify::covers`]), `"uncounted"` (the
//! steps not yet proven) and `"probability"` (over the GP model of `h`, Assumption 4); see
//! [`crate::certify::scope_fields`].

use std::sync::Arc;

use serde_json::{Value, json};

use super::Experiment;
use super::batches::{FrozenHyperparameters, HyperparameterRecord, LearnedBatch};
use crate::ccm::Metric;
use crate::certify::{
    DecayingCoefficients, DecayingTube, HBounds, LawParameters, LawRequest, MetricSuprema,
    PlanBounds, TubeCertificate, TubeConstants, TubeDirections, TubeRequest, TubeSolution,
    constants_fn, constants_with_provenance, design, gp_bounds, recertify, sampled_constants,
    sampled_labels, scope_fields, tube_set,
};
use crate::error::{Error, Result};
use crate::gp::{LearningSettings, MultiOutputGp};
use crate::l1::{AdaptationLaw, ControllerSettings};
use crate::learned::LearnedModel;
use crate::numerics::Bounds;
use crate::plan::TubeProfile;

/// The certificates of one experiment.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ExperimentCertificates {
    /// `r₀ = ‖initial-error half-widths‖ ≥ ‖x_d(0) − x₀‖`.
    pub initial_error: f64,
    /// Mode `ccm`'s tube `√(ᾱ/α̲) r₀` (no uncertainty assumed).
    pub nominal_rho: f64,
    /// Its position part `κ_P √(ᾱ/α̲) r₀`.
    pub nominal_rho_position: f64,
    /// Its coordinate margins `κ_i √(ᾱ/α̲) r₀`.
    pub nominal_rho_coordinates: Vec<f64>,
    /// The prior design: the targets `ε`, `ρ_a` of `[certificate]` met at the world's `ω`,
    /// which fixed `T_s`/`Γ` (its `ρ` is the target sum, not a certified minimum).
    pub design: TubeSolution,
    /// Mode `cl1`: the prior-only bound, certified by the minimal fixed point.
    pub prior: TubeCertificate,
    /// Mode `cl1_gp`: one certificate per GP batch `(N, certificate)`, `N > 0`.
    pub batches: Vec<(usize, TubeCertificate)>,
    /// The plan bounds `Δ_{u_d}`, `Δ_{ẋ_d}` used.
    pub plan_bounds: PlanBounds,
    /// The GP hyperparameters every certificate used, and where they came from.
    pub hyperparameters: HyperparameterRecord,
    /// The per-direction factors `κ` of the metric.
    pub directions: TubeDirections,
}

impl ExperimentCertificates {
    /// The certificate of `cl1_gp` with `n` data points (`n = 0`: the prior one).
    pub fn for_data_size(&self, n: usize) -> Option<&TubeCertificate> {
        if n == 0 {
            return Some(&self.prior);
        }
        self.batches.iter().find(|(k, _)| *k == n).map(|(_, c)| c)
    }

    /// Every certificate: the prior's, then each batch's.
    pub fn all(&self) -> impl Iterator<Item = &TubeCertificate> {
        std::iter::once(&self.prior).chain(self.batches.iter().map(|(_, c)| c))
    }

    /// The `certificate.json` entries: `cl1` (prior), then `cl1_gp` per batch, each with its
    /// decaying tubes over [`ExperimentCertificates::horizon`].
    pub fn entries(&self) -> Vec<Value> {
        let horizon = self.horizon();
        let with_tubes = |mode: &str, n: usize, c: &TubeCertificate| {
            let mut v = entry(mode, n, c, &self.hyperparameters);
            v["decaying"] = json!(self.decaying(Some(c), horizon));
            v
        };
        let mut out = vec![with_tubes("cl1", 0, &self.prior)];
        out.extend(
            self.batches
                .iter()
                .map(|(n, c)| with_tubes("cl1_gp", *n, c)),
        );
        out
    }

    /// The horizon the certificates sample their bounds over: the time of the last `uub`
    /// sample, the planner's horizon (at least 10 s) plus `simulation.extra_time`. It covers
    /// every run of a fixed-horizon planner; after it the decaying tubes hold their last
    /// value, which is conservative because `δ̂` decreases (theory.md §6.3).
    pub fn horizon(&self) -> f64 {
        self.prior.uub.last().map_or(DEFAULT_HORIZON, |s| s.0)
    }

    /// The decaying tubes of `certificate` (certified), or without one the nominal tube
    /// `√(ᾱ/α̲) r₀ e^{−λt}` of modes `ccm` and `ccm_own_plan` (not certified), per direction,
    /// sampled over `[0, horizon]` ([`DecayingTube`]).
    pub fn decaying(&self, certificate: Option<&TubeCertificate>, horizon: f64) -> DecayingTube {
        match certificate {
            Some(c) => DecayingTube::of_certificate(c, &self.directions, horizon),
            None => DecayingTube::new(
                DecayingCoefficients::nominal(
                    self.nominal_rho,
                    self.prior.solution.constants.lambda,
                ),
                Some(&self.directions),
                self.directions.coordinate_factors.len(),
                horizon,
                false,
            ),
        }
    }

    /// The prior design as `certificate.json` records it: the targets, the `ω` and law they
    /// fixed, and the target sum `ρ` (not a certified radius).
    pub fn design_entry(&self) -> Value {
        let d = &self.design;
        json!({
            "rho_target": d.rho,
            "epsilon_target": d.epsilon,
            "rho_a_target": d.rho_a,
            "filter_bandwidth": d.omega,
            "law": d.law,
        })
    }
}

fn entry(
    mode: &str,
    data_size: usize,
    c: &TubeCertificate,
    hyperparameters: &HyperparameterRecord,
) -> Value {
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
        "constants": constants_with_provenance(&s.constants),
        "rigorous": sampled_constants(c).is_empty(),
        "derived": s.derived,
        "law": s.law,
        "bound_forms": c.bound_forms,
        "metric_hash": c.metric_hash,
        "data_hash": c.data_hash,
        "rho_position": c.rho_position,
        "rho_coordinates": c.rho_coordinates,
        "directions": c.directions,
        "input_margins": c.input_margins,
        "gp_bound": c.h_bounds,
        "hyperparameters": hyperparameters,
        "minimal": true,
        "sampled_constants": sampled_labels(c),
    });
    // What "rigorous" means and what no certificate covers yet (added, never renamed).
    for (key, value) in scope_fields(&s.law) {
        v[key] = value;
    }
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
    plan_input_bound_noted(experiment, model).map(|(bounds, _)| bounds)
}

/// [`plan_input_bound`], and why the input box was used when a plan was tried and did not
/// solve (the plan's status and detail, for [`explain_infeasible`]).
pub fn plan_input_bound_noted(
    experiment: &Experiment,
    model: &LearnedModel,
) -> Result<(PlanBounds, Option<String>)> {
    let ib = experiment.system.input_bounds();
    let box_norm = ib
        .lower
        .iter()
        .zip(ib.upper.iter())
        .map(|(l, h)| l.abs().max(h.abs()).powi(2))
        .sum::<f64>()
        .sqrt();
    let Some(planner) = &experiment.planner else {
        return Ok((PlanBounds::input(box_norm), None));
    };
    let Some(settings) = planner.problem_settings().cloned() else {
        return Ok((PlanBounds::input(box_norm), None));
    };
    let problem = Experiment::planning_problem(
        experiment,
        model,
        TubeProfile::Constant(settings.tube_radius),
        &settings,
    )?;
    let plan = planner.plan(&problem)?;
    if !plan.status.is_solved() {
        let why = format!(
            "the nominal plan with `planner.tube_radius` = {} did not solve ({}{}), so the input box's norm {:.4} bounded u_d; check the planner settings first (`cl1 plan`)",
            crate::limits::num(settings.tube_radius),
            plan.status.as_str(),
            plan.detail
                .as_deref()
                .map(|d| format!(": {d}"))
                .unwrap_or_default(),
            box_norm
        );
        return Ok((PlanBounds::input(box_norm), Some(why)));
    }
    let inputs = experiment
        .learning
        .as_ref()
        .map_or_else(Vec::new, |l| l.inputs.clone());
    Ok((
        PlanBounds::of(&plan.trajectory, model, &inputs).scaled(1.1),
        None,
    ))
}

/// An infeasible certificate found with the input box in place of an unsolved nominal plan
/// says so (`note` from [`plan_input_bound_noted`]): the plan's failure is the cause to fix,
/// not the rate or the bandwidth the bare message names.
pub fn explain_infeasible(e: Error, note: Option<&str>) -> Error {
    match (e, note) {
        (Error::Infeasible { what, details }, Some(note)) => Error::Infeasible {
            what,
            details: format!("{details}; but {note}"),
        },
        (e, _) => e,
    }
}

/// The horizon without a planner's (s), and the least one.
const DEFAULT_HORIZON: f64 = 10.0;

/// Times at which the UUB is sampled: 101 points over the plan horizon (at least 10 s) plus
/// `simulation.extra_time`.
fn uub_times(experiment: &Experiment) -> Vec<f64> {
    let horizon = experiment
        .planner
        .as_ref()
        .and_then(|p| p.problem_settings().map(|s| s.horizon))
        .unwrap_or(DEFAULT_HORIZON)
        .max(DEFAULT_HORIZON)
        + experiment.simulation.extra_time;
    (0..=100).map(|k| horizon * k as f64 / 100.0).collect()
}

/// What every certificate of one experiment shares: the `[learning]` settings, the tube set
/// `𝕏`, the nominal model and what the metric proves on `𝕏` (computed once: the same for
/// every mode).
pub struct CertificationBasis<'a> {
    experiment: &'a Experiment,
    metric: &'a Metric,
    learning: &'a LearningSettings,
    set: Bounds,
    nominal: LearnedModel,
    proven: MetricSuprema,
}

impl<'a> CertificationBasis<'a> {
    /// The basis of `experiment`'s certificates under `metric`; `what` names the caller in
    /// the error of a world without `[learning]` ("certification", "the design search").
    pub fn new(experiment: &'a Experiment, metric: &'a Metric, what: &str) -> Result<Self> {
        let learning = experiment.learning.as_ref().ok_or_else(|| {
            Error::setting("learning", format!("{what} needs a [learning] section"))
        })?;
        let set = tube_set(experiment.system.as_ref(), &experiment.world)?;
        let nominal = LearnedModel::nominal(Arc::clone(&experiment.system));
        let proven = MetricSuprema::of(
            metric,
            &nominal,
            &set,
            learning.directions.as_ref(),
            experiment.certificate.suprema,
        )?;
        Ok(Self {
            experiment,
            metric,
            learning,
            set,
            nominal,
            proven,
        })
    }

    /// The GP bounds of `gp` on the tube set, capped by `[learning.prior_bound]`.
    pub fn gp_bounds(&self, gp: &MultiOutputGp) -> Result<HBounds> {
        gp_bounds(
            gp,
            &self.set,
            self.learning.prior_bound.map(|p| (p.value, p.jacobian)),
            self.learning.delta,
            self.experiment.seed,
        )
    }

    /// The prior-only GP's bounds: no data, the `hyperparameters` frozen before the batches.
    pub fn prior_bounds(&self, hyperparameters: &FrozenHyperparameters) -> Result<HBounds> {
        let experiment = self.experiment;
        let outputs = self.learning.outputs(experiment.system.input_dim());
        let prior_gp = hyperparameters.condition(
            experiment,
            &crate::gp::Dataset {
                states: nalgebra::DMatrix::zeros(experiment.system.state_dim(), 0),
                targets: nalgebra::DMatrix::zeros(0, outputs),
            },
        )?;
        self.gp_bounds(&prior_gp)
    }

    /// The constants of the tube conditions as a function of `ρ` ([`constants_fn`]) for
    /// `model` (`None`: the nominal one, whose uncertainty depends on `[learning] inputs`),
    /// with the GP bounds `h` and the plan bounds `plan`.
    pub fn constants<'b>(
        &'b self,
        model: Option<(&'b LearnedModel, &[usize])>,
        h: &HBounds,
        plan: PlanBounds,
    ) -> Result<impl FnMut(f64) -> Result<TubeConstants> + use<'a, 'b>> {
        let (model, inputs) = model.unwrap_or((&self.nominal, &self.learning.inputs));
        constants_fn(
            self.metric,
            model,
            &self.set,
            inputs,
            self.learning.directions.as_ref(),
            h,
            plan,
            self.experiment.certificate.suprema,
            self.proven,
            self.experiment.seed,
        )
    }
}

/// The request of the world's controller: a piecewise-constant law samples at the control
/// period; a projection law takes the world's `Γ` (or none: designed) and `ε_θ = 0.1`.
fn law_request(controller: &ControllerSettings) -> LawRequest {
    match controller.law {
        AdaptationLaw::PiecewiseConstant => LawRequest::PiecewiseConstant {
            sample_period: controller.control_period,
            a_s: controller.a_s,
        },
        AdaptationLaw::Projection => LawRequest::Projection {
            rate: controller.adaptation_rate,
            epsilon_theta: 0.1,
            a_s: controller.a_s,
        },
    }
}

/// ē_Ts of the piecewise-constant law is derived for a constant B (theory.md §5.3): refuses
/// that law for a system whose `B` is not constant on the tube set.
fn check_law_for_input_matrix(experiment: &Experiment, law: &LawRequest) -> Result<()> {
    check_piecewise_constant_law(
        experiment,
        matches!(law, LawRequest::PiecewiseConstant { .. }),
    )
}

/// The refusal of [`check_law_for_input_matrix`] for a world whose controller asks for the
/// piecewise-constant law (`piecewise_constant`), also what `cl1 check` reports.
pub(crate) fn check_piecewise_constant_law(
    experiment: &Experiment,
    piecewise_constant: bool,
) -> Result<()> {
    if !piecewise_constant {
        return Ok(());
    }
    let set = tube_set(experiment.system.as_ref(), &experiment.world)?;
    if crate::input_matrix::input_matrix_constancy(experiment.system.as_ref(), &set).is_constant() {
        return Ok(());
    }
    Err(Error::setting(
        "controller.l1.law",
        format!(
            "`{}` has a state-dependent input matrix B, and the piecewise-constant law's \
             error bound ē_Ts is derived for a constant B only (theory.md §5.3): use \
             law = \"projection\" (its Δ_Ḃ† is derived for B(x), theory.md §6.7)",
            experiment.system.name()
        ),
    ))
}

/// Certifies the experiment for `batches` (the learned GPs, `N > 0`, conditioned with the
/// `hyperparameters` frozen before them) under the plan bounds `plan` (`Δ_{u_d}`, `Δ_{ẋ_d}`).
///
/// One procedure for every mode (theory.md §6.4): the design ([`design`]) runs once, on the
/// prior-only bound, and fixes `ω` (the world's filter) and the law's `T_s` or `Γ`; then the
/// prior and every batch are certified by the same minimal fixed point ([`recertify`]) with
/// that design unchanged, so "ρ shrinks with data" compares like with like.
pub fn certify_experiment(
    experiment: &Experiment,
    metric: &Metric,
    hyperparameters: &FrozenHyperparameters,
    batches: &[LearnedBatch],
    plan: PlanBounds,
) -> Result<ExperimentCertificates> {
    if experiment.learning.is_none() {
        return Err(Error::setting(
            "learning",
            "certification needs a [learning] section",
        ));
    }
    let controller = experiment.controller.as_ref().ok_or_else(|| {
        Error::setting("controller", "certification needs a [controller] section")
    })?;
    let metric_hash = crate::io::sha256_hex(
        serde_json::to_string(&metric.to_file(None))
            .unwrap_or_default()
            .as_bytes(),
    );
    let r0 = experiment.monte_carlo.initial_error.norm();
    let law = law_request(controller);
    check_law_for_input_matrix(experiment, &law)?;
    let basis = CertificationBasis::new(experiment, metric, "certification")?;
    let times = uub_times(experiment);
    let tube_directions = TubeDirections::of(metric, experiment.system.position_coordinates());
    let m = experiment.system.input_dim();
    let finish = |sol, data_hash: String, h: HBounds| -> Result<TubeCertificate> {
        Ok(TubeCertificate::new(
            sol,
            basis.learning.delta,
            &times,
            metric_hash.clone(),
            data_hash,
        )?
        .with_directions(&tube_directions)
        .with_input_margins(m, basis.learning.directions.as_ref())
        .with_h_bounds(h))
    };
    let prior_h = basis.prior_bounds(hyperparameters)?;
    let mut constants = basis.constants(None, &prior_h, plan.clone())?;
    let request = TubeRequest {
        initial_error: r0,
        epsilon: experiment.certificate.epsilon,
        rho_a: experiment.certificate.rho_a,
        bandwidth: Some(controller.filter.bandwidth()),
        law,
    };
    // The design (targets ε, ρ_a) fixes ω and the law; its ρ = √(ᾱ/α̲)r₀ + ε + ρ_a is an
    // upper bound of the minimal one and caps every re-certification.
    let design = design(&request, &mut constants)?;
    let (omega, fixed_law) = (design.omega, design.law);
    let cap = 10.0 * design.rho;
    let prior = recertify(omega, &fixed_law, r0, cap, &mut constants)?;
    let prior = finish(prior, String::new(), prior_h)?;

    let mut certified = Vec::new();
    for batch in batches.iter().filter(|b| b.data_size > 0) {
        let h = basis.gp_bounds(&batch.gp)?;
        let model = LearnedModel::with_mean(Arc::clone(&experiment.system), batch.gp.clone());
        let inputs = batch.gp.input_coordinates();
        let mut constants = basis.constants(Some((&model, inputs)), &h, plan.clone())?;
        let sol = recertify(omega, &fixed_law, r0, cap, &mut constants)?;
        certified.push((batch.data_size, finish(sol, batch.data_hash.clone(), h)?));
    }
    let nominal_rho = (metric.alpha_upper() / metric.alpha_lower()).sqrt() * r0;
    Ok(ExperimentCertificates {
        initial_error: r0,
        nominal_rho,
        nominal_rho_position: tube_directions.position(nominal_rho),
        nominal_rho_coordinates: tube_directions.coordinates(nominal_rho),
        design,
        prior,
        batches: certified,
        plan_bounds: plan,
        hyperparameters: hyperparameters.record().clone(),
        directions: tube_directions,
    })
}
