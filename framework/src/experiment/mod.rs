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

mod batches;
mod certificate_report;
mod certificates;
pub(crate) use certificates::check_piecewise_constant_law;
mod comparison_figure;
mod definition;
mod design_search;
mod figures;
mod mode;
mod mode_tube;
mod monte_carlo;
mod outputs;
mod overrides;
mod results;
mod settings;
mod shard;
mod stages;
mod traces;
mod violation_rate;
mod work;
mod world_plan;

use std::sync::Arc;

pub use batches::{
    FrozenHyperparameters, HyperparameterRecord, LearnedBatch, OutputHyperparameters,
    default_fit_seed, experiment_dataset, learn_for_experiment,
};
pub use certificate_report::{CertifyOverrides, certificate_json, certify_world};
pub use certificates::{
    CertificationBasis, ExperimentCertificates, certify_experiment, explain_infeasible,
    plan_input_bound, plan_input_bound_noted,
};
pub use definition::Experiment;
pub use design_search::{
    Candidate, DesignSearch, DesignSpace, Feasible, TARGET_MARGINS, certify_candidate,
    plant_step_for, round_up, search_design, space_for, with_prior_constants,
};
pub use mode::Mode;
pub use mode_tube::ModeTube;
pub use monte_carlo::{
    DecayingBound, L1Design, RunTrace, Tracker, initial_state, run_seed, simulate_run,
};
pub use outputs::{CSV_RATE_HZ, results_json, write_outputs};
pub use overrides::{OverrideNames, RunOverrides, parse_modes};
pub use results::{
    ExperimentResults, GpBoundSummary, ModeResult, ModeSummary, PlanSummary, RunResult, WorldInfo,
};
pub use settings::{InitialErrorDraw, MonteCarlo, SimulationSettings};
pub use shard::{
    PARTIAL_FORMAT, PLAN_FORMAT, PartialRuns, PlanFile, PlannedEntry, Shard, ShardRun, merge,
    merge_shards, prepare_plan, run_shard,
};
pub use stages::{
    Certified, Convergence, ConvergenceRule, Learned, Planned, PlannedMode, Tracked, certify,
    certify_and_plan, learn, plan, report, track,
};
pub use traces::{TRACE_SAMPLE, TraceSelection};
pub use violation_rate::clopper_pearson_upper;
pub use work::WorkEstimate;
pub use world_plan::{WorldPlan, plan_world};

use crate::ccm::Metric;
use crate::certify::TubeCertificate;
use crate::error::{Error, Result};
use crate::plan::Plan;

/// How the runs are executed (what to run is the [`Experiment`]'s: set its seed, runs and
/// modes before running it).
#[derive(Debug, Clone, Default)]
pub struct RunOptions {
    /// Worker threads for the runs (default: all cores).
    pub jobs: Option<usize>,
    /// Which runs keep their full trace (default: a sample and every failure).
    pub traces: TraceSelection,
    /// When the certify ⇄ plan iteration stops.
    pub convergence: ConvergenceRule,
    /// Track only this shard's runs (`None`: every run).
    pub shard: Option<Shard>,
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

    /// The mode's controller, built as its Monte Carlo runs build theirs (the same function;
    /// `framework/tests/mode_controller.rs` replays a run with it), for a robot's loop: the
    /// CCM law on the tracker's model and plan with `metric` ([`ExperimentOutcome::metric`]),
    /// the L1 augmentation of its design (none for `ccm`), at the experiment's control period
    /// (1 ms without a `[controller]`). The mode's certificate was computed for this
    /// controller on the world's plant at that period, not for another plant or period. See
    /// `framework/examples/robot_loop.rs`.
    pub fn controller(
        &self,
        experiment: &Experiment,
        metric: &Arc<Metric>,
    ) -> Result<crate::l1::Cl1Controller> {
        let period = experiment
            .controller
            .as_ref()
            .map_or(1e-3, |c| c.control_period);
        monte_carlo::tracking_controller(experiment, metric, &self.tracker, period)
    }
}

pub(crate) fn label(mode: Mode, data_size: usize) -> String {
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
    /// How the certify ⇄ plan iteration ended.
    pub convergence: Convergence,
}

/// Runs the experiment: [`learn`] → [`certify_and_plan`] → [`track`] → [`report`], after
/// refusing work beyond [`Experiment::limits`] before any is spent.
pub fn run_experiment(
    experiment: &Experiment,
    options: &RunOptions,
    progress: &dyn Progress,
) -> Result<ExperimentOutcome> {
    if experiment.monte_carlo.runs == 0 {
        return Err(Error::setting(
            "experiment.runs",
            "expected at least one run",
        ));
    }
    if experiment.monte_carlo.modes.is_empty() {
        return Err(Error::setting(
            "experiment.modes",
            "expected at least one mode",
        ));
    }
    if let Some((field, reason)) = experiment.work_estimate().first_excess(&experiment.limits) {
        return Err(Error::setting(field, reason));
    }
    let mut timings = Vec::new();
    let learned = learn(experiment, progress, &mut timings)?;
    let planned = certify_and_plan(
        experiment,
        &learned,
        options.convergence,
        progress,
        &mut timings,
    )?;
    let tracked = track(
        experiment,
        &learned,
        &planned,
        options,
        progress,
        &mut timings,
    )?;
    Ok(ExperimentOutcome::assemble(
        experiment, learned, planned, tracked, timings,
    ))
}

impl ExperimentOutcome {
    /// The outcome of the stages: [`report`]'s results with what they were made from.
    pub fn assemble(
        experiment: &Experiment,
        learned: Learned,
        planned: Planned,
        tracked: Tracked,
        timings: Vec<StageTime>,
    ) -> Self {
        let results = report(experiment, &planned, &tracked);
        Self {
            results,
            modes: tracked.modes,
            traces: tracked.traces,
            certificates: planned.certified.certificates,
            metric: learned.metric,
            timings,
            convergence: planned.convergence,
        }
    }
}
