//! One Monte Carlo run: a random initial state around the plan's start, the true plant
//! under the mode's controller (CCM alone, or CCM + L1), the tube monitor watching
//! `‖x − x_d‖` against `ρ` and the decaying bound, a collision ending the run.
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
use crate::ccm::{CcmController, GeodesicSettings, Metric};
use crate::error::Result;
use crate::l1::{Cl1Controller, Filter, L1Augmentation, Law, StatePredictor};
use crate::learned::LearnedModel;
use crate::sim::{Controller, SimRecord, SimSettings, Simulator, TubeMonitor, TubeRecord};
use crate::trajectory::Trajectory;

/// The decaying bound a run is watched against.
#[derive(Debug, Clone, PartialEq)]
pub enum DecayingBound {
    /// The certificate's samples `(t, min(δ̂(ω, t), ρ))`.
    Samples(Vec<(f64, f64)>),
    /// The nominal contraction bound `c·e^{−λt}` (mode `ccm`).
    Exponential {
        /// `c = √(ᾱ/α̲) r₀`.
        initial: f64,
        /// `λ`.
        rate: f64,
    },
}

impl DecayingBound {
    /// The bound at `t`.
    pub fn at(&self, t: f64) -> f64 {
        match self {
            DecayingBound::Samples(s) => {
                crate::plan::interpolate_samples(s, t).unwrap_or(f64::INFINITY)
            }
            DecayingBound::Exponential { initial, rate } => initial * (-rate * t).exp(),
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

/// `error / radius` (`∞` for a positive error in a zero tube, 0 for none).
fn ratio(error: f64, radius: f64) -> f64 {
    if radius > 0.0 {
        error / radius
    } else if error > 0.0 {
        f64::INFINITY
    } else {
        0.0
    }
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
    let mut monitor = TubeMonitor::new(
        &tracker.reference,
        tracker.tube.rho,
        bound,
        Some(&experiment.world),
        system.position_coordinates(),
        system.vehicle_radius(),
        system.angle_coordinates(),
    )
    .with_directions(tracker.tube.rho_position, &tracker.tube.rho_coordinates);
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
    let ccm = CcmController::new(
        Arc::clone(metric),
        tracker.model.clone(),
        tracker.reference.clone(),
        GeodesicSettings::default(),
        None,
    )?;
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
        max_error_over_rho: ratio(tube.max_error, tracker.tube.rho),
        tube_violations: tube.rho_violations.len(),
        first_violation_time: tube.rho_violations.first().map(|v| v.time),
        uub_violations: tube.uub_violations.len(),
        final_error: tube.errors.last().copied().unwrap_or(0.0),
        max_energy: controller.energy.iter().copied().fold(0.0, f64::max),
        steps: record.times.len(),
        max_position_error: tube.max_position_error,
        max_position_error_over_rho_position: ratio(tube.max_position_error, tube.rho_position),
        position_violations: tube.position_violations,
        max_coordinate_error_over_margin: tube.max_coordinate_ratio.clone(),
        coordinate_violations: tube.coordinate_violations,
        saturated_steps,
        guarantee_void: tracker.tube.certified && saturated_steps > 0,
        geodesic_capped: geodesic.capped as usize,
        geodesic_capped_poor_quality: geodesic.capped_poor_quality as usize,
    }
}
