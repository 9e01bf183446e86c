//! Stage 4, track: every planned mode's tracker (its model, reference, tube, decaying bound
//! and L1 design), then the Monte Carlo runs of every solved plan on a rayon pool, collected
//! in order so that the outcome does not depend on the number of threads.
//!
//! The reference a solved plan's tracker follows is the solution of the mode's model under the
//! plan's held input, anchored at the plan's knots ([`Trajectory::model_solution`], theory.md
//! §8.5), built once per mode at the control period ([`reference_step`]): the controller, the
//! tube monitor and the run CSVs all read that one reference.

use rayon::prelude::*;

use super::super::{
    DecayingBound, Experiment, L1Design, Mode, ModeRun, Progress, RunOptions, RunResult, RunTrace,
    StageTime, Tracker, run_seed, simulate_run,
};
use super::plan::learning_inputs;
use super::{Learned, Planned, PlannedMode, timed};
use crate::ccm::ProvenSet;
use crate::certify::{LawParameters, PlanBounds, TubeCertificate, tube_set};
use crate::error::{Error, Result};
use crate::l1::Law;
use crate::reference_flow::reference_step;
use crate::trajectory::Trajectory;

/// The tracked experiment: every mode with its runs and its kept traces.
#[derive(Debug)]
pub struct Tracked {
    /// The mode entries with their trackers, plans and certificates.
    pub modes: Vec<ModeRun>,
    /// The runs of each mode entry, in run order (empty for an unsolved plan).
    pub runs: Vec<Vec<RunResult>>,
    /// The kept traces ([`RunOptions::traces`]) of each mode entry, with their run index.
    pub traces: Vec<Vec<(usize, RunTrace)>>,
}

/// Tracks every solved plan `experiment.monte_carlo.runs` times (only the runs of
/// [`RunOptions::shard`] when one is given).
pub fn track(
    experiment: &Experiment,
    learned: &Learned,
    planned: &Planned,
    options: &RunOptions,
    progress: &dyn Progress,
    timings: &mut Vec<StageTime>,
) -> Result<Tracked> {
    let modes = mode_runs(experiment, learned, planned)?;
    let runs = experiment.monte_carlo.runs;
    let jobs: Vec<(usize, usize)> = modes
        .iter()
        .enumerate()
        .filter(|(_, m)| m.plan.status.is_solved())
        .flat_map(|(i, _)| (0..runs).map(move |k| (i, k)))
        .filter(|&(_, k)| options.shard.is_none_or(|s| s.owns(k)))
        .collect();
    progress.begin("tracking", jobs.len() as u64);
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(options.jobs.unwrap_or(0))
        .build()
        .map_err(|e| Error::setting("jobs", e.to_string()))?;
    let outputs = timed(timings, "tracking", || {
        pool.install(|| {
            jobs.par_iter()
                .map(|&(i, k)| {
                    // A stop request ends the runs not yet started; a failed run names itself.
                    crate::interrupt::check()?;
                    let r = run_one(experiment, learned, &modes[i], k, options);
                    progress.advance();
                    r
                })
                // The first failure (or a stop request) ends the runs not yet started.
                .collect::<Result<Vec<_>>>()
        })
    });
    progress.end();
    let outputs = outputs?;

    let mut per_mode: Vec<Vec<RunResult>> = modes.iter().map(|_| Vec::new()).collect();
    let mut traces: Vec<Vec<(usize, RunTrace)>> = modes.iter().map(|_| Vec::new()).collect();
    for (&(i, k), (result, trace)) in jobs.iter().zip(outputs) {
        per_mode[i].push(result);
        if let Some(t) = trace {
            traces[i].push((k, t));
        }
    }
    Ok(Tracked {
        modes,
        runs: per_mode,
        traces,
    })
}

/// One run; a trace not kept is dropped here, so memory stays per worker.
fn run_one(
    experiment: &Experiment,
    learned: &Learned,
    mode: &ModeRun,
    k: usize,
    options: &RunOptions,
) -> Result<(RunResult, Option<RunTrace>)> {
    simulate_run(experiment, &learned.metric, &mode.tracker, k)
        .map(|(result, trace)| {
            let keep = options.traces.keeps(k, &result);
            (result, keep.then_some(trace))
        })
        .map_err(|e| Error::InRun {
            mode: mode.mode.as_str().to_string(),
            run: k,
            seed: run_seed(experiment.seed, k),
            source: Box::new(e),
        })
}

/// The tracker of every planned mode. A certified plan may still need more than its
/// certificate assumed after the last round: then the certificate does not cover it, and
/// [`ModeRun::within_assumed_bounds`] says so.
pub(crate) fn mode_runs(
    experiment: &Experiment,
    learned: &Learned,
    planned: &Planned,
) -> Result<Vec<ModeRun>> {
    let certified = &planned.certified;
    let certificates = &certified.certificates;
    let inputs = learning_inputs(experiment);
    // The period `monte_carlo::simulate_run` runs the loop at.
    let period = experiment
        .controller
        .as_ref()
        .map_or(1e-3, |c| c.control_period);
    planned
        .modes
        .iter()
        .map(|p: &PlannedMode| {
            let PlannedMode {
                mode,
                data_size: n,
                model,
                tube,
                plan_tube,
                plan,
            } = p;
            let reference = if plan.status.is_solved() {
                Trajectory::model_solution(&plan.trajectory, model, reference_step(period))?
            } else {
                plan.trajectory.clone()
            };
            // The plan's bounds and those of the reference that is tracked.
            let within_assumed_bounds = !plan.status.is_solved()
                || PlanBounds::of(&plan.trajectory, model, &inputs)
                    .max(PlanBounds::of(&reference.dense_knots()?, model, &inputs))
                    .within(&certified.assumed);
            let (certificate, bound, l1, proven) = match mode {
                Mode::Ccm | Mode::CcmOwnPlan => (
                    None,
                    DecayingBound::Exponential {
                        initial: certificates.nominal_rho,
                        rate: learned.metric.lambda(),
                    },
                    None,
                    None,
                ),
                _ => {
                    let cert = certificates.for_data_size(*n).cloned().ok_or_else(|| {
                        Error::setting(
                            "learning.batches",
                            format!("no certificate for the mode entry with N = {n}"),
                        )
                    })?;
                    let l1 = l1_design(experiment, &cert)?;
                    let bound = DecayingBound::Samples(cert.uub.clone());
                    let proven = ProvenSet {
                        bounds: tube_set(experiment.system.as_ref(), &experiment.world)?,
                        alpha_upper: cert.solution.constants.alpha_upper,
                    };
                    (Some(cert), bound, Some(l1), Some(proven))
                }
            };
            Ok(ModeRun {
                mode: *mode,
                data_size: *n,
                tracker: Tracker {
                    model: model.clone(),
                    reference,
                    tube: tube.clone(),
                    bound,
                    l1,
                    proven,
                },
                plan: plan.clone(),
                plan_tube: plan_tube.clone(),
                certificate,
                within_assumed_bounds,
            })
        })
        .collect()
}

/// The L1 design of a certified mode: the controller's law and filter with the certificate's
/// parameters (`ω` is the controller's filter bandwidth, checked by the certificate).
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
