//! `ModeRun::controller` is the controller a mode's Monte Carlo runs use: driven through the
//! simulator from a recorded run's initial state, with that run's settings and seed, it
//! reproduces the run's states and inputs exactly.

use std::sync::Arc;

use cl1::experiment::{Experiment, RunOptions, Silent, TraceSelection, run_experiment, run_seed};
use cl1::sim::{SimSettings, Simulator};

#[test]
fn the_mode_controller_replays_its_monte_carlo_run() {
    let _ = cl1_systems::link();
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../worlds/dubins_forest.toml");
    let mut experiment = Experiment::load(path).unwrap();
    experiment.monte_carlo.runs = 1;
    let options = RunOptions {
        traces: TraceSelection::All,
        ..RunOptions::default()
    };
    let outcome = run_experiment(&experiment, &options, &Silent).unwrap();
    let period = experiment.controller.as_ref().unwrap().control_period;
    let mut replayed = 0;
    for (mode, traces) in outcome.modes.iter().zip(&outcome.traces) {
        let Some((k, trace)) = traces.first() else {
            continue;
        };
        let settings = SimSettings {
            plant_step: experiment.simulation.plant_step,
            control_period: period,
            duration: mode.tracker.reference.duration() + experiment.simulation.extra_time,
            seed: run_seed(experiment.seed, *k),
            measurement_noise_std: experiment.simulation.measurement_noise_std,
            saturate_inputs: experiment.simulation.saturate_inputs,
        };
        let mut sim = Simulator::new(
            Arc::clone(&experiment.system),
            experiment.truth.clone(),
            settings,
        )
        .unwrap();
        let x0 = trace.states.column(0).into_owned();
        let mut controller = mode.controller(&experiment, &outcome.metric).unwrap();
        let record = sim.run(&x0, &mut controller, &mut ()).unwrap();
        // The run may have ended early (a collision of a baseline): compare what it recorded.
        let samples = trace.times.len();
        assert_eq!(
            record.states.columns(0, samples),
            trace.states,
            "{}",
            mode.label()
        );
        assert_eq!(
            record.inputs.columns(0, samples),
            trace.inputs,
            "{}",
            mode.label()
        );
        replayed += 1;
    }
    assert_eq!(
        replayed,
        outcome.modes.len(),
        "every mode ran and was replayed"
    );
}
