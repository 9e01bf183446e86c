//! A certified mode on a robot's control loop, in real time: the world's pipeline (learn,
//! certify, plan) as `cl1 run` does it, then the controller of its last certified, planned
//! mode (the largest GP batch) stepped once per control period by [`cl1::pacer::Pacer`]
//! against a stand-in for the robot (the world's true plant, integrated over each period with
//! the input held, which is where a robot's loop reads its sensors and writes its actuators).
//!
//! ```text
//! cargo run --release -p cl1 --example robot_loop -- [WORLD] [--seconds S] [--sleep]
//! ```
//!
//! `WORLD` defaults to `worlds/dubins_forest.toml`; the loop runs the plan for `S` seconds of
//! wall time (default: the whole plan), polling the clock between periods (`--sleep`: sleeping).
//! It prints the tube it watched, the largest `‖x − x_d‖`, the missed deadlines and the step's
//! latency, and exits with 1 if the state left the tube `ρ` (0 otherwise; 2 on an error).
//! A period the loop missed is not replayed: the robot moved on under the held input, as a
//! real one would, and the next step sees where it went.

use std::process::ExitCode;
use std::sync::Arc;
use std::time::{Duration, Instant};

use cl1::experiment::{Experiment, RunOptions, Silent, TraceSelection, run_experiment};
use cl1::pacer::{Pacer, Wait};
use cl1::sim::{Controller, Monitor, SimSettings, Simulator, TubeMonitor, TubeRecord, Verdict};
use nalgebra::DVector;

/// The robot this example drives: the world's true plant, held by a [`Simulator`] (RK4 at
/// the plant step with the input held over each elapsed period, as the Monte Carlo runs).
struct Robot {
    plant: Simulator,
    x: DVector<f64>,
    u: DVector<f64>,
}

/// What the loop measured.
#[derive(Default)]
struct Timing {
    steps: Vec<f64>,
    worst_lateness: Duration,
    misses: u64,
}

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let world = args
        .first()
        .filter(|a| !a.starts_with("--"))
        .cloned()
        .unwrap_or_else(|| "worlds/dubins_forest.toml".into());
    let seconds = args
        .iter()
        .position(|a| a == "--seconds")
        .and_then(|i| args.get(i + 1))
        .and_then(|s| s.parse::<f64>().ok());
    let wait = if args.iter().any(|a| a == "--sleep") {
        Wait::Sleep
    } else {
        Wait::Spin
    };
    match run(&world, seconds, wait) {
        Ok(true) => ExitCode::SUCCESS,
        Ok(false) => ExitCode::from(1),
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(2)
        }
    }
}

fn run(world: &str, seconds: Option<f64>, wait: Wait) -> cl1::Result<bool> {
    cl1_systems::link();
    let mut experiment = Experiment::load(world)?;
    // One simulated run per mode: the pipeline's plans and trackers are what this needs.
    experiment.monte_carlo.runs = 1;
    let options = RunOptions {
        traces: TraceSelection::None,
        ..RunOptions::default()
    };
    let outcome = run_experiment(&experiment, &options, &Silent)?;
    let Some(mode) = outcome
        .modes
        .iter()
        .rev()
        .find(|m| m.certificate.is_some() && m.plan.status.is_solved())
    else {
        return Err(cl1::Error::setting(
            "modes",
            "no certified mode has a plan to run",
        ));
    };
    let mut controller = mode.controller(&experiment, &outcome.metric)?;
    let period = experiment
        .controller
        .as_ref()
        .map_or(1e-3, |c| c.control_period);
    let tracker = &mode.tracker;
    let system = &experiment.system;
    let duration = seconds.map_or(tracker.reference.duration(), |s| {
        s.min(tracker.reference.duration())
    });
    let settings = SimSettings {
        plant_step: experiment.simulation.plant_step,
        control_period: period,
        duration,
        seed: 0,
        measurement_noise_std: 0.0,
        saturate_inputs: experiment.simulation.saturate_inputs,
    };
    let mut robot = Robot {
        plant: Simulator::new(Arc::clone(system), experiment.truth.clone(), settings)?,
        x: tracker.reference.states().column(0).into_owned(),
        u: DVector::zeros(system.input_dim()),
    };
    let periods = (duration / period).floor() as u64;
    let mut monitor = TubeMonitor::new(
        &tracker.reference,
        tracker.tube.rho,
        |t| tracker.bound.at(t),
        Some(&experiment.world),
        system.position_coordinates(),
        system.vehicle_radius(),
        system.angle_coordinates(),
    )
    .with_directions(tracker.tube.rho_position, &tracker.tube.rho_coordinates);
    let timing = drive(
        &mut controller,
        &mut robot,
        &mut monitor,
        (period, periods),
        wait,
    )?;
    let tube = monitor.into_record();
    report(
        &mode.label(),
        tracker.tube.rho,
        &tube,
        &timing,
        period,
        wait,
    );
    Ok(tube.rho_violations.is_empty() && tube.collision_time.is_none())
}

/// The loop: wait for the period, read the robot, step the controller, write the input.
fn drive(
    controller: &mut dyn Controller,
    robot: &mut Robot,
    monitor: &mut dyn Monitor,
    (period, periods): (f64, u64),
    wait: Wait,
) -> cl1::Result<Timing> {
    let mut timing = Timing {
        steps: Vec::with_capacity(periods as usize),
        ..Timing::default()
    };
    let mut pacer = Pacer::new(Duration::from_secs_f64(period), wait)?;
    controller.reset(0.0, &robot.x);
    let mut u = DVector::zeros(robot.u.len());
    let mut last = None;
    loop {
        let tick = pacer.wait();
        if tick.index >= periods {
            break;
        }
        // The robot moved on over every period since the last step, skipped ones included.
        let t = tick.index as f64 * period;
        if let Some(l) = last {
            let t_last = l as f64 * period;
            robot
                .plant
                .hold(&mut robot.x, &robot.u, t_last, tick.index - l)?;
        }
        last = Some(tick.index);
        let started = Instant::now();
        controller.control(t, &robot.x, &mut u)?;
        let done = Instant::now();
        robot.u.copy_from(&u);
        timing
            .steps
            .push(done.duration_since(started).as_secs_f64());
        timing.worst_lateness = timing.worst_lateness.max(tick.lateness);
        timing.misses += tick.skipped + u64::from(done > tick.deadline(pacer.period()));
        if matches!(monitor.observe(t, &robot.x, &u), Verdict::Stop) {
            break;
        }
    }
    Ok(timing)
}

fn report(label: &str, rho: f64, tube: &TubeRecord, timing: &Timing, period: f64, wait: Wait) {
    let mut steps = timing.steps.clone();
    if steps.is_empty() {
        println!("{label}: no period ran");
        return;
    }
    steps.sort_by(f64::total_cmp);
    let at = |q: f64| steps[((steps.len() - 1) as f64 * q).round() as usize] * 1e6;
    println!(
        "{label}: {} periods of {} ms ({:?}); max ‖x − x_d‖ = {:.4} against ρ = {:.4} ({} samples \
         outside); collision: {}",
        steps.len(),
        period * 1e3,
        wait,
        tube.max_error,
        rho,
        tube.rho_violations.len(),
        tube.collision_time
            .map_or_else(|| "none".to_string(), |t| format!("at {t:.3} s"))
    );
    println!(
        "step: median {:.1} µs, p99 {:.1} µs, max {:.1} µs; worst wake-up lateness {:.1} µs; \
         {} missed deadlines",
        at(0.5),
        at(0.99),
        at(1.0),
        timing.worst_lateness.as_secs_f64() * 1e6,
        timing.misses
    );
}
