//! Stage 5, report: `results.json`'s content from the certificates, the plans and the runs,
//! with every way a certified mode fell short of its certificate named in one phrase.

use super::super::{Experiment, ExperimentCertificates, Mode, ModeTube};
use super::super::{
    ExperimentResults, GpBoundSummary, ModeResult, ModeRun, ModeSummary, PlanSummary, RunResult,
    WorldInfo, label,
};
use super::remedies::remedies;
use super::{Planned, Tracked};
use crate::certify::{DecayingTube, sampled_constants, sampled_labels};
use crate::plan::Plan;

/// The results of a tracked experiment.
pub fn report(experiment: &Experiment, planned: &Planned, tracked: &Tracked) -> ExperimentResults {
    assemble(
        experiment,
        &planned.certified.certificates,
        &tracked.modes,
        &tracked.runs,
    )
}

fn plan_summary(
    label: String,
    planner: &str,
    tube: &ModeTube,
    plan: &Plan,
    position: [usize; 2],
) -> PlanSummary {
    PlanSummary {
        mode: label,
        planner: planner.to_string(),
        status: plan.status.as_str().to_string(),
        solved: plan.status.is_solved(),
        cost: plan.stats.cost.is_finite().then_some(plan.stats.cost),
        duration: plan.trajectory.duration(),
        path_length: plan.trajectory.path_length(position),
        rho: tube.rho,
        rho_position: tube.rho_position,
        max_input_norm: plan.trajectory.max_input_norm(),
        min_clearance_minus_rho: plan
            .verification
            .as_ref()
            .map(|v| v.min_clearance_minus_rho)
            .filter(|v| v.is_finite()),
        knots: plan.trajectory.len(),
        detail: plan.detail.clone(),
    }
}

/// What went wrong in a certified mode, one phrase each (empty: it planned, and every run
/// stayed in all its tubes, hit nothing and never saturated).
///
/// A plan that failed also says what moves it ([`remedies`]): the bound that stopped it and
/// the world-file keys that move that bound.
fn certified_failures(
    label: &str,
    plan: &Plan,
    within_assumed_bounds: bool,
    s: &ModeSummary,
    remedies: &[String],
) -> Vec<String> {
    let mut out = Vec::new();
    if !plan.status.is_solved() {
        let moves = if remedies.is_empty() {
            String::new()
        } else {
            format!("; what moves it: {}", remedies.join("; "))
        };
        out.push(format!(
            "{label}: no certified plan ({}{}){moves}",
            plan.status.as_str(),
            plan.detail
                .as_ref()
                .map_or_else(String::new, |d| format!(": {d}"))
        ));
        return out;
    }
    if !within_assumed_bounds {
        out.push(format!(
            "{label}: the plan needs more input or state rate than the certificate assumed (Δ_u_d, Δ_ẋ_d)"
        ));
    }
    let left = s
        .runs_with_tube_violations
        .max(s.runs_with_position_violations)
        .max(s.runs_with_coordinate_violations);
    if left > 0 {
        out.push(format!("{label}: {left}/{} runs left a tube", s.runs));
    }
    if s.runs_with_uub_violations > 0 {
        out.push(format!(
            "{label}: {}/{} runs exceeded the decaying bound δ̂(ω, t)",
            s.runs_with_uub_violations, s.runs
        ));
    }
    if s.collisions > 0 {
        out.push(format!(
            "{label}: {}/{} runs collided",
            s.collisions, s.runs
        ));
    }
    if s.guarantee_void > 0 {
        out.push(format!(
            "{label}: {}/{} runs saturated their input ({} steps): guarantee void",
            s.guarantee_void, s.runs, s.saturated_steps
        ));
    }
    out
}

fn assemble(
    experiment: &Experiment,
    certificates: &ExperimentCertificates,
    modes: &[ModeRun],
    per_mode: &[Vec<RunResult>],
) -> ExperimentResults {
    let planner = experiment.planner.as_ref().map_or("", |p| p.name());
    let position = experiment.system.position_coordinates();
    let mut failures = Vec::new();
    let mut mode_results = Vec::with_capacity(modes.len());
    for (m, runs) in modes.iter().zip(per_mode) {
        let runs = runs.clone();
        let summary = ModeSummary::of(&runs);
        if m.certificate.is_some() {
            let moves = remedies(&m.plan, &m.plan_tube, experiment.system.as_ref(), planner);
            failures.extend(certified_failures(
                &m.label(),
                &m.plan,
                m.within_assumed_bounds,
                &summary,
                &moves,
            ));
        }
        // The tubes over the mode's runs, timed as a run is (plan duration + extra_time); the
        // certificates' horizon for a mode that was not planned.
        let horizon = if m.plan.status.is_solved() {
            m.tracker.reference.duration() + experiment.simulation.extra_time
        } else {
            certificates.horizon()
        };
        let decaying = certificates.decaying(m.certificate.as_ref(), horizon);
        mode_results.push(mode_result(m, runs, summary, decaying));
    }
    let gp_bounds = gp_bound_summaries(certificates);
    ExperimentResults {
        world: WorldInfo {
            name: experiment.name.clone(),
            file_hash: experiment.file_hash.clone(),
        },
        version: env!("CARGO_PKG_VERSION").to_string(),
        seed: experiment.seed,
        runs_per_mode: experiment.monte_carlo.runs,
        certificates: certificates.entries(),
        gp_bounds,
        plans: modes
            .iter()
            .map(|m| plan_summary(m.label(), planner, &m.plan_tube, &m.plan, position))
            .collect(),
        modes: mode_results,
        certified_runs_safe: failures.is_empty(),
        certified_failures: failures,
        unplanned_modes: modes
            .iter()
            .filter(|m| m.certificate.is_some() && !m.plan.status.is_solved())
            .map(ModeRun::label)
            .collect(),
        design: certificates.design_entry(),
        hyperparameters: serde_json::to_value(&certificates.hyperparameters)
            .unwrap_or(serde_json::Value::Null),
    }
}

/// One mode's entry of `results.json`: its tube, certificate status and runs.
fn mode_result(
    m: &ModeRun,
    runs: Vec<RunResult>,
    summary: ModeSummary,
    decaying: DecayingTube,
) -> ModeResult {
    ModeResult {
        name: m.mode.as_str().to_string(),
        label: m.label(),
        data_size: m.data_size,
        plan_of: if m.mode == Mode::Ccm {
            label(Mode::Cl1, 0)
        } else {
            m.label()
        },
        rho: m.tracker.tube.rho,
        rho_position: m.tracker.tube.rho_position,
        rho_coordinates: m.tracker.tube.rho_coordinates.clone(),
        input_margins: m.tracker.tube.input_margins.clone(),
        certified: m.certificate.is_some(),
        within_assumed_bounds: m.within_assumed_bounds,
        certificate_rigorous: m
            .certificate
            .as_ref()
            .map(|c| sampled_constants(c).is_empty()),
        sampled_constants: m.certificate.as_ref().map_or_else(Vec::new, sampled_labels),
        filter_bandwidth: m.certificate.as_ref().map(|c| c.solution.omega),
        decaying: Some(decaying),
        runs,
        summary,
    }
}

/// `h̃`, `h̃'` and the tube of the prior (`N = 0`) and of every batch.
fn gp_bound_summaries(certificates: &ExperimentCertificates) -> Vec<GpBoundSummary> {
    let mut gp_bounds = vec![GpBoundSummary {
        data_size: 0,
        h_tilde: certificates.prior.solution.constants.h_tilde,
        h_tilde_jacobian: certificates.prior.solution.constants.h_tilde_jacobian,
        rho: certificates.prior.rho,
        rho_position: certificates.prior.rho_position,
    }];
    gp_bounds.extend(certificates.batches.iter().map(|(n, c)| GpBoundSummary {
        data_size: *n,
        h_tilde: c.solution.constants.h_tilde,
        h_tilde_jacobian: c.solution.constants.h_tilde_jacobian,
        rho: c.rho,
        rho_position: c.rho_position,
    }));
    gp_bounds
}
