//! The paper's experiments end to end (seed §4; README.md, "Set up and run"): for a world file, **learn**
//! the frozen hyperparameters, then each GP batch of `[learning]` (data seeded) → **certify**
//! (the prior design fixes `ω` and `T_s`/`Γ`; the prior and every batch are certified by the
//! same minimal fixed point with them fixed) → **plan** one trajectory per mode with its own
//! tube (obstacles cleared by its position tube, state bounds tightened per coordinate, input
//! bounds by the certified feedback and adaptive shares) → **track** a Monte Carlo of random
//! initial states in every mode, watching every tube and counting saturated inputs → the
//! results.
//!
//! The modes (seed Fig. 4):
//! * `ccm` — the CCM law on the nominal model, tracking the plan of `cl1` (only the
//!   controller differs, as in the paper's Figs. 4a and 4b), monitored against the nominal
//!   CCM tube `√(ᾱ/α̲) r₀`;
//! * `ccm_own_plan` — the CCM law on the nominal model, planned with that nominal tube, as if
//!   there were no uncertainty;
//! * `cl1` — CCM + L1 on the nominal model, planned with the prior-bound `ρ`;
//! * `cl1_gp` — the learned mean `f + Bν` in the planner and the controller, L1 with the
//!   GP bounds, planned with that batch's `ρ` (one mode entry per batch `N > 0`).
//!
//! Runs are simulated in parallel (rayon) but each is a pure function of its seed and the
//! results are collected in order, so the outcome does not depend on the number of threads.

mod certify;
mod comparison_figure;
mod definition;
mod figures;
mod learn;
mod mode;
mod mode_tube;
mod monte_carlo;
mod outputs;
mod results;
mod settings;
mod traces;
mod violation_rate;

use std::sync::Arc;
use std::time::Instant;

use rayon::prelude::*;

pub use certify::{ExperimentCertificates, certify_experiment, plan_input_bound};
pub use definition::Experiment;
pub use learn::{
    FrozenHyperparameters, HyperparameterRecord, LearnedBatch, OutputHyperparameters,
    default_fit_seed, experiment_dataset, learn_for_experiment,
};
pub use mode::Mode;
pub use mode_tube::ModeTube;
pub use monte_carlo::{
    DecayingBound, L1Design, RunTrace, Tracker, initial_state, run_seed, simulate_run,
};
pub use outputs::{CSV_RATE_HZ, results_json, write_outputs};
pub use results::{
    ExperimentResults, GpBoundSummary, ModeResult, ModeSummary, PlanSummary, RunResult, WorldInfo,
};
pub use settings::{InitialErrorDraw, MonteCarlo, SimulationSettings};
pub use traces::{TRACE_SAMPLE, TraceSelection};
pub use violation_rate::clopper_pearson_upper;

use crate::ccm::{Metric, metric_for_world};
use crate::certify::{
    LawParameters, PlanBounds, TubeCertificate, sampled_constants, sampled_labels,
};
use crate::error::{Error, Result};
use crate::l1::Law;
use crate::learned::LearnedModel;
use crate::plan::{Plan, ProblemSettings, TubeProfile};

/// Overrides of the world file's `[experiment]` (the command line's).
#[derive(Debug, Clone, Default)]
pub struct RunOptions {
    /// Monte Carlo runs per mode.
    pub runs: Option<usize>,
    /// Master seed.
    pub seed: Option<u64>,
    /// Worker threads for the runs (default: all cores).
    pub jobs: Option<usize>,
    /// Modes to run.
    pub modes: Option<Vec<Mode>>,
    /// Which runs keep their full trace (default: a sample and every failure).
    pub traces: TraceSelection,
}

/// Progress reporting of the long stages (the command line draws bars).
pub trait Progress: Sync {
    /// A stage of `total` steps begins.
    fn begin(&self, stage: &str, total: u64);
    /// One step of the current stage is done.
    fn advance(&self);
    /// The current stage is done.
    fn end(&self);
}

/// No progress reporting.
pub struct Silent;

impl Progress for Silent {
    fn begin(&self, _: &str, _: u64) {}
    fn advance(&self) {}
    fn end(&self) {}
}

/// Wall-clock time of one stage (reported, never written to `results.json`).
#[derive(Debug, Clone)]
pub struct StageTime {
    /// Stage name.
    pub name: &'static str,
    /// Seconds.
    pub seconds: f64,
}

/// One mode entry: a mode with its model, tube and plan.
#[derive(Debug)]
pub struct ModeRun {
    /// The mode.
    pub mode: Mode,
    /// GP data points (0 for `ccm` and `cl1`).
    pub data_size: usize,
    /// The tube and tracking setup.
    pub tracker: Tracker,
    /// The plan.
    pub plan: Plan,
    /// The tube the plan was made with: the mode's own, except for `ccm`, which tracks the
    /// plan of `cl1` and is monitored against the nominal CCM tube.
    pub plan_tube: ModeTube,
    /// The certificate (`None` for the baselines `ccm` and `ccm_own_plan`).
    pub certificate: Option<TubeCertificate>,
    /// Whether the plan respects the bounds `Δ_{u_d}`, `Δ_{ẋ_d}` the certificate assumed
    /// (true for an unsolved plan, which is not tracked).
    pub within_assumed_bounds: bool,
}

impl ModeRun {
    /// `ccm`, `cl1`, or `cl1_gp_n<N>`.
    pub fn label(&self) -> String {
        label(self.mode, self.data_size)
    }
}

fn label(mode: Mode, data_size: usize) -> String {
    match mode {
        Mode::Cl1Gp => format!("cl1_gp_n{data_size}"),
        m => m.as_str().to_string(),
    }
}

/// Everything a run of an experiment produced.
#[derive(Debug)]
pub struct ExperimentOutcome {
    /// `results.json`.
    pub results: ExperimentResults,
    /// The modes with their plans.
    pub modes: Vec<ModeRun>,
    /// The kept traces ([`RunOptions::traces`]), per mode, with their run index.
    pub traces: Vec<Vec<(usize, RunTrace)>>,
    /// The certificates.
    pub certificates: ExperimentCertificates,
    /// The metric used.
    pub metric: Arc<Metric>,
    /// Wall-clock time per stage.
    pub timings: Vec<StageTime>,
}

fn planner_settings(experiment: &Experiment) -> Result<ProblemSettings> {
    let planner = experiment.planner.as_ref().ok_or_else(|| {
        Error::setting(
            "planner",
            "`cl1 run` needs a [planner] section to plan with",
        )
    })?;
    Ok(planner.problem_settings().cloned().unwrap_or_default())
}

/// A mode planned with its model and tube radius.
struct Planned {
    mode: Mode,
    data_size: usize,
    model: LearnedModel,
    /// The tube the mode is monitored against.
    tube: ModeTube,
    /// The tube the plan was made with (mode `ccm` tracks the plan of `cl1`).
    plan_tube: ModeTube,
    plan: Plan,
}

/// Plans a mode: obstacles cleared by the position tube, each state bound tightened by its
/// coordinate margin and each input bound by its channel's margin. A tube that leaves no
/// admissible state or input is an infeasible plan (the run says so), not an error.
fn plan_mode(experiment: &Experiment, model: &LearnedModel, tube: &ModeTube) -> Result<Plan> {
    let settings = planner_settings(experiment)?;
    let planner = experiment
        .planner
        .as_ref()
        .expect("checked by planner_settings");
    let problem = Experiment::planning_problem(
        experiment,
        model,
        TubeProfile::Constant(tube.rho_position),
        &settings,
    );
    let problem = match problem {
        Ok(p) => p,
        Err(e) => return infeasible_plan(experiment, model, &settings, e),
    };
    let margins = tube.margins();
    if margins.input.is_empty() {
        return planner.plan(&problem);
    }
    match problem.clone().with_margins(&margins) {
        Ok(p) => planner.plan(&p),
        Err(e) => Plan::infeasible(&problem, e.to_string()),
    }
}

/// An infeasible plan for a tube that does not fit the model's state bounds at all.
fn infeasible_plan(
    experiment: &Experiment,
    model: &LearnedModel,
    settings: &ProblemSettings,
    why: Error,
) -> Result<Plan> {
    let problem =
        Experiment::planning_problem(experiment, model, TubeProfile::Constant(0.0), settings)?;
    Plan::infeasible(&problem, why.to_string())
}

/// The L1 design of a certified mode: the world's law and filter with the certificate's
/// parameters (`ω` is the world's filter bandwidth, checked by the certificate).
fn l1_design(experiment: &Experiment, cert: &TubeCertificate) -> Result<L1Design> {
    let c = experiment.controller.as_ref().ok_or_else(|| {
        Error::setting(
            "controller",
            "modes cl1 and cl1_gp need a [controller] section",
        )
    })?;
    let law = match cert.solution.law {
        LawParameters::PiecewiseConstant { .. } => Law::PiecewiseConstant,
        LawParameters::Projection {
            rate,
            epsilon_theta,
            ..
        } => Law::Projection {
            rate,
            theta_max: cert.solution.derived.theta_max,
            epsilon: epsilon_theta,
        },
    };
    Ok(L1Design {
        law,
        a_s: c.a_s,
        filter: c.filter.box_clone(),
        directions: experiment
            .learning
            .as_ref()
            .and_then(|l| l.directions.clone()),
    })
}

fn timed<T>(timings: &mut Vec<StageTime>, name: &'static str, f: impl FnOnce() -> T) -> T {
    let start = Instant::now();
    let out = f();
    timings.push(StageTime {
        name,
        seconds: start.elapsed().as_secs_f64(),
    });
    out
}

/// Runs the experiment: learn → certify → plan → track.
pub fn run_experiment(
    experiment: &mut Experiment,
    options: &RunOptions,
    progress: &dyn Progress,
) -> Result<ExperimentOutcome> {
    experiment.require(crate::spec::Command::Run)?;
    if let Some(s) = options.seed {
        experiment.seed = s;
    }
    if let Some(r) = options.runs {
        if r == 0 {
            return Err(Error::setting("--runs", "expected at least one run"));
        }
        experiment.monte_carlo.runs = r;
    }
    if let Some(m) = &options.modes {
        if m.is_empty() {
            return Err(Error::setting("--modes", "expected at least one mode"));
        }
        experiment.monte_carlo.modes = m.clone();
    }
    // The overrides change the work: refuse it beyond the limits before any is spent.
    if let Some((field, reason)) = experiment.work_estimate().first_excess(&experiment.limits) {
        let name = match field {
            "experiment.runs" if options.runs.is_some() => "--runs",
            other => other,
        };
        return Err(Error::setting(name, reason));
    }
    let experiment = &*experiment;
    let mut timings = Vec::new();
    let source = experiment
        .metric
        .as_ref()
        .ok_or_else(|| Error::setting("metric", "`cl1 run` needs a [metric] section"))?;
    let learning = experiment
        .learning
        .as_ref()
        .ok_or_else(|| Error::setting("learning", "`cl1 run` needs a [learning] section"))?;

    progress.begin("metric", 1);
    let metric = timed(&mut timings, "metric", || {
        metric_for_world(experiment.system.as_ref(), source)
    })?;
    let metric = Arc::new(metric.0);
    progress.end();

    let sizes: Vec<usize> = learning
        .batches
        .iter()
        .copied()
        .filter(|&n| n > 0)
        .collect();
    progress.begin("learning", sizes.len() as u64 + 1);
    let (hyperparameters, batches) = timed(&mut timings, "learning", || {
        // Hyperparameters first, never from a batch's data (Theorem 3); then every batch.
        let frozen = FrozenHyperparameters::for_experiment(experiment)?;
        progress.advance();
        let batches = sizes
            .iter()
            .map(|&n| {
                let b = LearnedBatch::learn(experiment, &frozen, n);
                progress.advance();
                b
            })
            .collect::<Result<Vec<_>>>()?;
        Ok::<_, Error>((frozen, batches))
    })?;
    progress.end();

    let nominal = LearnedModel::nominal(Arc::clone(&experiment.system));
    let modes = &experiment.monte_carlo.modes;
    let entries: Vec<(Mode, usize)> = modes
        .iter()
        .flat_map(|&m| match m {
            Mode::Cl1Gp => sizes.iter().map(|&n| (m, n)).collect::<Vec<_>>(),
            _ => vec![(m, 0)],
        })
        .collect();
    if entries.is_empty() {
        return Err(Error::setting(
            "experiment.modes",
            "mode `cl1_gp` needs a batch with N > 0 in [learning].batches",
        ));
    }

    // Certify, plan every mode, and certify again if a plan needs more input than assumed.
    progress.begin("certify + plan", 2 * entries.len() as u64 + 1);
    let start = Instant::now();
    let mut assumed = plan_input_bound(experiment, &nominal)?;
    let inputs = learning.inputs.clone();
    let mut certificates;
    let mut planned: Vec<Planned>;
    let mut certify_time = 0.0;
    let mut rounds = 0;
    loop {
        let t = Instant::now();
        certificates =
            certify_experiment(experiment, &metric, &hyperparameters, &batches, assumed)?;
        certify_time += t.elapsed().as_secs_f64();
        progress.advance();
        planned = Vec::with_capacity(entries.len());
        // The plan of `cl1` (nominal model, prior certificate's tube), made once for both
        // `cl1` and `ccm`.
        let mut cl1_plan: Option<Plan> = None;
        for &(mode, n) in &entries {
            let (n_x, m_u) = (experiment.system.state_dim(), experiment.system.input_dim());
            if matches!(mode, Mode::Ccm | Mode::Cl1) {
                let plan_tube = ModeTube::certified(&certificates.prior, n_x);
                let plan = match &cl1_plan {
                    Some(p) => p.clone(),
                    None => plan_mode(experiment, &nominal, &plan_tube)?,
                };
                cl1_plan = Some(plan.clone());
                let tube = if mode == Mode::Ccm {
                    ModeTube::nominal(&certificates, m_u)
                } else {
                    plan_tube.clone()
                };
                progress.advance();
                planned.push(Planned {
                    mode,
                    data_size: n,
                    model: nominal.clone(),
                    tube,
                    plan_tube,
                    plan,
                });
                continue;
            }
            let (model, tube) = match mode {
                Mode::Ccm | Mode::Cl1 => unreachable!("planned above"),
                Mode::CcmOwnPlan => (nominal.clone(), ModeTube::nominal(&certificates, m_u)),
                Mode::Cl1Gp => {
                    let b = batches
                        .iter()
                        .find(|b| b.data_size == n)
                        .expect("a batch per entry");
                    let cert = certificates
                        .for_data_size(n)
                        .expect("a certificate per batch");
                    (
                        LearnedModel::with_mean(Arc::clone(&experiment.system), b.gp.clone()),
                        ModeTube::certified(cert, n_x),
                    )
                }
            };
            let plan = plan_mode(experiment, &model, &tube)?;
            progress.advance();
            planned.push(Planned {
                mode,
                data_size: n,
                model,
                plan_tube: tube.clone(),
                tube,
                plan,
            });
        }
        // The certificate assumed bounds on every certified plan's ‖u_d‖ and ‖ẋ_d,I‖.
        let needed = planned
            .iter()
            .filter(|p| !p.mode.is_baseline() && p.plan.status.is_solved())
            .map(|p| PlanBounds::of(&p.plan.trajectory, &p.model, &inputs))
            .reduce(PlanBounds::max);
        rounds += 1;
        match needed {
            Some(b) if !b.within(&assumed) && rounds < 3 => {
                assumed = assumed.max(b.scaled(1.1));
            }
            _ => break,
        }
    }
    let total = start.elapsed().as_secs_f64();
    timings.push(StageTime {
        name: "certify",
        seconds: certify_time,
    });
    timings.push(StageTime {
        name: "plan",
        seconds: total - certify_time,
    });
    progress.end();

    let mut mode_runs = Vec::with_capacity(planned.len());
    for Planned {
        mode,
        data_size: n,
        model,
        tube,
        plan_tube,
        plan,
    } in planned
    {
        // After the last round a certified plan may still need more than was assumed: then
        // its certificate does not cover it, and the results say so.
        let within_assumed_bounds = !plan.status.is_solved()
            || PlanBounds::of(&plan.trajectory, &model, &inputs).within(&assumed);
        let (certificate, bound, l1) = match mode {
            Mode::Ccm | Mode::CcmOwnPlan => (
                None,
                DecayingBound::Exponential {
                    initial: certificates.nominal_rho,
                    rate: metric.lambda(),
                },
                None,
            ),
            _ => {
                let cert = certificates
                    .for_data_size(n)
                    .expect("a certificate per entry")
                    .clone();
                let l1 = l1_design(experiment, &cert)?;
                let bound = DecayingBound::Samples(cert.uub.clone());
                (Some(cert), bound, Some(l1))
            }
        };
        mode_runs.push(ModeRun {
            mode,
            data_size: n,
            tracker: Tracker {
                model,
                reference: plan.trajectory.clone(),
                tube,
                bound,
                l1,
            },
            plan,
            plan_tube,
            certificate,
            within_assumed_bounds,
        });
    }

    // Track: every (mode, run) pair on the pool, collected in order.
    let runs = experiment.monte_carlo.runs;
    let jobs: Vec<(usize, usize)> = mode_runs
        .iter()
        .enumerate()
        .filter(|(_, m)| m.plan.status.is_solved())
        .flat_map(|(i, _)| (0..runs).map(move |k| (i, k)))
        .collect();
    progress.begin("tracking", jobs.len() as u64);
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(options.jobs.unwrap_or(0))
        .build()
        .map_err(|e| Error::setting("--jobs", e.to_string()))?;
    let outputs = timed(&mut timings, "tracking", || {
        pool.install(|| {
            jobs.par_iter()
                .map(|&(i, k)| {
                    // A stop request ends the runs not yet started; a failed run names itself.
                    crate::interrupt::check()?;
                    // A trace not kept is dropped here, so memory stays per worker.
                    let r = simulate_run(experiment, &metric, &mode_runs[i].tracker, k)
                        .map(|(result, trace)| {
                            let keep = options.traces.keeps(k, &result);
                            (result, keep.then_some(trace))
                        })
                        .map_err(|e| Error::InRun {
                            mode: mode_runs[i].mode.as_str().to_string(),
                            run: k,
                            seed: run_seed(experiment.seed, k),
                            source: Box::new(e),
                        });
                    progress.advance();
                    r
                })
                // The first failure (or a stop request) ends the runs not yet started.
                .collect::<Result<Vec<_>>>()
        })
    });
    progress.end();
    let outputs = outputs?;

    let mut per_mode: Vec<Vec<RunResult>> = mode_runs.iter().map(|_| Vec::new()).collect();
    let mut traces: Vec<Vec<(usize, RunTrace)>> = mode_runs.iter().map(|_| Vec::new()).collect();
    for (&(i, k), out) in jobs.iter().zip(outputs) {
        let (result, trace) = out;
        per_mode[i].push(result);
        if let Some(t) = trace {
            traces[i].push((k, t));
        }
    }
    let results = assemble(experiment, &certificates, &mode_runs, &per_mode);
    Ok(ExperimentOutcome {
        results,
        modes: mode_runs,
        traces,
        certificates,
        metric,
        timings,
    })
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
fn certified_failures(
    label: &str,
    plan: &Plan,
    within_assumed_bounds: bool,
    s: &ModeSummary,
) -> Vec<String> {
    let mut out = Vec::new();
    if !plan.status.is_solved() {
        out.push(format!(
            "{label}: no certified plan ({}{})",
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
            failures.extend(certified_failures(
                &m.label(),
                &m.plan,
                m.within_assumed_bounds,
                &summary,
            ));
        }
        mode_results.push(ModeResult {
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
            runs,
            summary,
        });
    }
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
