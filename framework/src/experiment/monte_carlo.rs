//! One Monte Carlo run: a random initial state around the plan's start, the true plant
//! under the mode's controller (CCM alone, or CCM + L1), the tube monitor watching
//! `x − x_d` at every control sample against the uniform tubes `ρ`, `ρ_position`, `ρ_i` and
//! the decaying ones `ρ(t) = min(δ̂(ω, t), ρ)`, `ρ_position(t) = κ_P ρ(t)`, `ρ_i(t) = κ_i ρ(t)`
//! (theory.md §6.3 "Sampled decaying tubes", §6.5, §9.7), a collision ending the run.
//!
//! A run is a pure function of the mode's setup and its seed; runs with the same index `k`
//! share their initial state across modes, so the modes are compared on the same draws.

use std::sync::Arc;

use nalgebra::{DMatrix, DVector, Point2};
use rand::rngs::StdRng;
use rand::{RngExt, SeedableRng};

use super::mode_tube::ModeTube;
use super::results::RunResult;
use super::{Experiment, InitialErrorDraw};
use crate::ccm::{CcmController, GeodesicSettings, Metric, ProvenSet};
use crate::certify::DecayingTube;
use crate::error::Result;
use crate::l1::{Cl1Controller, Filter, L1Augmentation, Law, StatePredictor};
use crate::learned::LearnedModel;
use crate::sim::{
    Controller, SimRecord, SimSettings, Simulator, TubeMonitor, TubeRecord, excess_ratio,
};
use crate::trajectory::Trajectory;

/// The decaying bound `ρ(t)` a run is watched against, and the factors of its parts
/// `ρ_position(t) = κ_P ρ(t)`, `ρ_i(t) = κ_i ρ(t)` (theory.md §6.5).
#[derive(Debug, Clone, PartialEq)]
pub enum DecayingBound {
    /// The certificate's samples `(t, min(δ̂(ω, t), ρ))`, read linearly except on an
    /// interval that starts at the first sample's value, which holds it: the only interval
    /// on which the chord can fall below `min(δ̂, ρ)` is the one across the cap's kink `t*`,
    /// and `δ̂` decreases (theory.md §6.3).
    Samples(Vec<(f64, f64)>),
    /// The nominal contraction bound `c·e^{−λt}` (mode `ccm`).
    Exponential {
        /// `c = √(ᾱ/α̲) r₀`.
        initial: f64,
        /// `λ`.
        rate: f64,
    },
    /// The mode's decaying tubes as `results.json` records them ([`DecayingTube`], read
    /// linearly between its samples, which is never below the closed form), with their own
    /// factors `κ_P`, `κ_i`.
    Tube(Box<DecayingTube>),
}

impl DecayingBound {
    /// The bound `ρ(t)` at `t` (`∞` without samples).
    pub fn at(&self, t: f64) -> f64 {
        match self {
            DecayingBound::Samples(s) => held_at_the_cap(s, t),
            DecayingBound::Exponential { initial, rate } => initial * (-rate * t).exp(),
            DecayingBound::Tube(d) => {
                let v = d.full_at(t);
                if v.is_nan() { f64::INFINITY } else { v }
            }
        }
    }

    /// The factors `(κ_P, κ_i)`: the tube's own, or else those of `tube`, `ρ_position/ρ` and
    /// `ρ_i/ρ` (theory.md §6.5: `ρ_position = κ_P ρ`, `ρ_i = κ_i ρ`).
    pub fn factors(&self, tube: &ModeTube) -> (f64, Vec<f64>) {
        match self {
            DecayingBound::Tube(d) => (d.position_factor, d.coordinate_factors.clone()),
            _ => {
                let of = |r: f64| if tube.rho > 0.0 { r / tube.rho } else { 1.0 };
                (
                    of(tube.rho_position),
                    tube.rho_coordinates.iter().map(|&r| of(r)).collect(),
                )
            }
        }
    }
}

/// `samples` read linearly, held before the first and after the last, except that an
/// interval starting at the first sample's value holds it (`∞` without samples).
fn held_at_the_cap(samples: &[(f64, f64)], t: f64) -> f64 {
    let k = samples.partition_point(|&(s, _)| s <= t);
    match k {
        _ if samples.is_empty() => f64::INFINITY,
        0 => samples[0].1,
        k if k >= samples.len() => samples[samples.len() - 1].1,
        k if samples[k - 1].1 >= samples[0].1 => samples[0].1,
        k => {
            let ((t0, r0), (t1, r1)) = (samples[k - 1], samples[k]);
            r0 + (r1 - r0) * (t - t0) / (t1 - t0)
        }
    }
}

/// The L1 part of a mode.
#[derive(Debug)]
pub struct L1Design {
    /// The law with its parameters.
    pub law: Law,
    /// Predictor pole `a_s`.
    pub a_s: f64,
    /// The low-pass filter (cloned per run).
    pub filter: Box<dyn Filter>,
    /// The uncertainty's input directions `E`, if known (`u_a ∈ span E`).
    pub directions: Option<DMatrix<f64>>,
}

/// Everything one mode's runs share.
#[derive(Debug)]
pub struct Tracker {
    /// The model of the planner and the controller (`f` or `f + Bν`).
    pub model: LearnedModel,
    /// The plan `x_d`, `u_d`.
    pub reference: Trajectory,
    /// The tube: `ρ`, its position and coordinate parts, the input margins.
    pub tube: ModeTube,
    /// The decaying bound.
    pub bound: DecayingBound,
    /// The L1 augmentation (`None` for `ccm`).
    pub l1: Option<L1Design>,
    /// The tube set with the certificate's `ᾱ`, where the controller keeps its geodesics
    /// (certified modes; theory.md §4.7, "Where the curve runs").
    pub proven: Option<ProvenSet>,
}

/// What a run recorded, sampled at the control rate.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct RunTrace {
    /// Times.
    pub times: Vec<f64>,
    /// True states (`n × K`).
    pub states: DMatrix<f64>,
    /// Applied inputs (`m × K`).
    pub inputs: DMatrix<f64>,
    /// `‖x − x_d‖`.
    pub errors: Vec<f64>,
    /// `min(δ̂(ω, t), ρ)`.
    pub bound: Vec<f64>,
    /// `‖P(x − x_d)‖` over the position coordinates.
    #[serde(default)]
    pub position_errors: Vec<f64>,
    /// The Riemannian energy `E(x_d(t), x(t))` of the controller's geodesic.
    pub energy: Vec<f64>,
}

/// The controller of a run, recording the Riemannian energy of every step.
struct EnergyProbe {
    inner: Cl1Controller,
    energy: Vec<f64>,
}

impl Controller for EnergyProbe {
    fn reset(&mut self, t0: f64, x0: &DVector<f64>) {
        self.inner.reset(t0, x0);
    }
    fn control(&mut self, t: f64, x: &DVector<f64>, u: &mut DVector<f64>) -> Result<()> {
        self.inner.control(t, x, u)?;
        self.energy.push(self.inner.ccm().energy());
        Ok(())
    }
}

/// The seed of run `k` under master seed `seed` (SplitMix64 of both).
pub fn run_seed(seed: u64, k: usize) -> u64 {
    let mut z = seed ^ (k as u64 + 1).wrapping_mul(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// `x₀ = x_d(0) + e` for run `k`, `e` drawn from the box of `±` the experiment's
/// half-widths `w` as `[experiment].initial_error_draw` says: uniform in the box, or at a
/// uniformly chosen vertex (`‖e‖ = r₀ = ‖w‖`), or alternating (even `k` uniform).
pub fn initial_state(
    experiment: &Experiment,
    start: &DVector<f64>,
    k: usize,
    seed: u64,
) -> DVector<f64> {
    let mut rng = StdRng::seed_from_u64(seed);
    let w = &experiment.monte_carlo.initial_error;
    let vertex = match experiment.monte_carlo.initial_error_draw {
        InitialErrorDraw::Uniform => false,
        InitialErrorDraw::Vertices => true,
        InitialErrorDraw::Mixed => k % 2 == 1,
    };
    DVector::from_fn(start.len(), |i, _| {
        let e = if w[i] <= 0.0 {
            0.0
        } else if vertex {
            if rng.random_bool(0.5) { w[i] } else { -w[i] }
        } else {
            rng.random_range(-w[i]..=w[i])
        };
        start[i] + e
    })
}

fn settings_duration(tracker: &Tracker, experiment: &Experiment) -> f64 {
    tracker.reference.duration() + experiment.simulation.extra_time
}

/// Simulates run `k` of a mode.
pub fn simulate_run(
    experiment: &Experiment,
    metric: &Arc<Metric>,
    tracker: &Tracker,
    k: usize,
) -> Result<(RunResult, RunTrace)> {
    let system = &experiment.system;
    let seed = run_seed(experiment.seed, k);
    let x0 = initial_state(
        experiment,
        &tracker.reference.states().column(0).into_owned(),
        k,
        seed,
    );
    let period = experiment
        .controller
        .as_ref()
        .map_or(1e-3, |c| c.control_period);
    let settings = SimSettings {
        plant_step: experiment.simulation.plant_step,
        control_period: period,
        duration: settings_duration(tracker, experiment),
        seed,
        measurement_noise_std: experiment.simulation.measurement_noise_std,
        saturate_inputs: experiment.simulation.saturate_inputs,
    };
    let mut sim = Simulator::new(Arc::clone(system), experiment.truth.clone(), settings)?;
    let steps = (settings_duration(tracker, experiment) / period).ceil() as usize + 2;
    let mut controller = EnergyProbe {
        inner: tracking_controller(experiment, metric, tracker, period)?,
        energy: Vec::with_capacity(steps),
    };
    let bound = |t: f64| tracker.bound.at(t);
    let (position_factor, coordinate_factors) = tracker.bound.factors(&tracker.tube);
    let mut monitor = TubeMonitor::new(
        &tracker.reference,
        tracker.tube.rho,
        bound,
        Some(&experiment.world),
        system.position_coordinates(),
        system.vehicle_radius(),
        system.angle_coordinates(),
    )
    .with_directions(tracker.tube.rho_position, &tracker.tube.rho_coordinates)
    .with_decaying_factors(position_factor, &coordinate_factors)
    .with_capacity(steps);
    let record = sim.run(&x0, &mut controller, &mut monitor)?;
    let tube = monitor.into_record();
    let result = run_result(
        experiment,
        tracker,
        (k, seed, &x0),
        &record,
        &tube,
        &controller,
    );
    let trace = RunTrace {
        times: record.times,
        states: record.states,
        inputs: record.inputs,
        errors: tube.errors,
        bound: tube.ultimate_bound,
        position_errors: tube.position_errors,
        energy: controller.energy,
    };
    Ok((result, trace))
}

/// The mode's controller: the CCM law on the tracker's model and reference, with the L1
/// augmentation of its design when it has one.
pub(crate) fn tracking_controller(
    experiment: &Experiment,
    metric: &Arc<Metric>,
    tracker: &Tracker,
    period: f64,
) -> Result<Cl1Controller> {
    let system = &experiment.system;
    let mut ccm = CcmController::new(
        Arc::clone(metric),
        tracker.model.clone(),
        tracker.reference.clone(),
        GeodesicSettings::default(),
        None,
    )?;
    ccm.set_proven_set(tracker.proven.clone())?;
    let l1 = match &tracker.l1 {
        None => None,
        Some(d) => {
            let l1 = L1Augmentation::new(
                StatePredictor::diagonal(d.a_s, system.state_dim())?,
                d.law,
                d.filter.box_clone(),
                system.input_dim(),
            )?;
            Some(match &d.directions {
                Some(e) => l1.with_directions(e)?,
                None => l1,
            })
        }
    };
    Ok(Cl1Controller::new(
        ccm,
        l1,
        tracker.model.clone(),
        period,
        Some(system.input_bounds()),
    ))
}

/// The summary of run `k` (seed `seed`, initial state `x0`) from the simulator's record, the
/// tube monitor's and the controller's counters.
fn run_result(
    experiment: &Experiment,
    tracker: &Tracker,
    (k, seed, x0): (usize, u64, &DVector<f64>),
    record: &SimRecord,
    tube: &TubeRecord,
    controller: &EnergyProbe,
) -> RunResult {
    let saturated_steps = controller.inner.saturated_steps();
    let geodesic = controller.inner.ccm().geodesic_stats();
    let goal = experiment.goal;
    let [px, py] = experiment.system.position_coordinates();
    let reached = (0..record.states.ncols())
        .any(|j| goal.contains(&Point2::new(record.states[(px, j)], record.states[(py, j)])));
    let collided = tube.collision_time.is_some();
    RunResult {
        index: k,
        seed,
        x0: x0.iter().copied().collect(),
        reached_goal: reached && !collided,
        collided,
        collision_time: tube.collision_time,
        max_error: tube.max_error,
        min_clearance: tube.min_clearance,
        max_error_over_rho: excess_ratio(tube.max_error, tracker.tube.rho),
        tube_violations: tube.rho_violations.len(),
        first_violation_time: tube.rho_violations.first().map(|v| v.time),
        uub_violations: tube.outside_a_decaying_tube,
        final_error: tube.errors.last().copied().unwrap_or(0.0),
        max_energy: controller.energy.iter().copied().fold(0.0, f64::max),
        steps: record.times.len(),
        max_position_error: tube.max_position_error,
        max_position_error_over_rho_position: excess_ratio(
            tube.max_position_error,
            tube.rho_position,
        ),
        position_violations: tube.position_violations,
        max_coordinate_error_over_margin: tube.max_coordinate_ratio.clone(),
        coordinate_violations: tube.coordinate_violations,
        decaying_violations: tube.uub_violations.len(),
        decaying_position_violations: tube.decaying_position_violations,
        decaying_coordinate_violations: tube.decaying_coordinate_violations,
        max_error_over_decaying: tube.max_error_over_decaying,
        max_position_error_over_decaying: tube.max_position_error_over_decaying,
        max_coordinate_error_over_decaying: tube.max_coordinate_error_over_decaying,
        saturated_steps,
        guarantee_void: tracker.tube.certified && saturated_steps > 0,
        geodesic_capped: geodesic.capped as usize,
        geodesic_capped_poor_quality: geodesic.capped_poor_quality as usize,
        geodesic_proof_fallbacks: geodesic.proof_fallbacks as usize,
        geodesic_unproven_energy: geodesic.unbounded as usize,
        geodesic_outside_proven_set: geodesic.outside_proven_set as usize,
    }
}
