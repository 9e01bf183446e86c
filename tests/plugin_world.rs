//! The plugin world `worlds/pendulum_upright.toml` (a system and its uncertainty from one
//! plugin library, the GP kernel from another) runs: `cl1 check`, `cl1 plan`, `cl1 certify`,
//! and the planned tube holds in closed loop on the true plant. The file is used with its
//! library paths pointed at this build's cdylibs (`plugin_support::pendulum_world`, which
//! fails if the shipped paths change), and trusted with `--trust-world-plugins`, the
//! documented command (the shipped file carries no pins: build outputs change every build).

mod common;
mod plugin_support;

use std::sync::Arc;

use cl1::LearnedModel;
use cl1::ccm::{CcmController, GeodesicSettings, metric_for_world};
use cl1::plan::TubeProfile;
use cl1::plugin::trust::PluginTrust;
use cl1::sim::{SimSettings, Simulator};
use cl1::spec::Experiment;
use common::cl1;
use nalgebra::DVector;

fn ok(out: &std::process::Output) -> String {
    assert_eq!(
        out.status.code(),
        Some(0),
        "stdout: {}\nstderr: {}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8_lossy(&out.stdout).into_owned()
}

#[test]
fn the_plugin_world_checks_plans_and_certifies_from_the_cli() {
    let dir = tempfile::tempdir().unwrap();
    let world = plugin_support::pendulum_world(dir.path(), |t| t);
    let w = world.to_str().unwrap();
    let text = ok(&cl1(&["check", w, "--trust-world-plugins"]));
    assert!(
        text.contains("system      inverted_pendulum: n = 2"),
        "{text}"
    );
    assert!(text.contains("truth       pendulum_friction"), "{text}");
    assert!(text.contains("learning    matern52"), "{text}");

    let cert = dir.path().join("cert");
    let text = ok(&cl1(&[
        "certify",
        w,
        "--out",
        cert.to_str().unwrap(),
        "--trust-world-plugins",
    ]));
    assert!(text.contains("mode cl1_gp"), "{text}");
    let doc: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(cert.join("certificate.json")).unwrap())
            .unwrap();
    let certs = doc["certificates"].as_array().unwrap();
    assert_eq!(certs[0]["mode"], "cl1");
    let prior = certs[0]["rho"].as_f64().unwrap();
    let learned = certs.last().unwrap()["rho"].as_f64().unwrap();
    assert!(prior.is_finite() && learned.is_finite() && learned > 0.0);
    // The hyperparameters are frozen before the batches (fitted on their own data set), so
    // the GP's own bound no longer grows with the data, and neither does the tube.
    let h = &doc["hyperparameters"];
    assert_eq!(h["source"], "fit", "{h}");
    assert!(certs.iter().all(|c| &c["hyperparameters"] == h));
    let gp = |k: usize| certs[k]["gp_bound"]["gp_value"].as_f64().unwrap();
    assert_eq!(certs[1]["data_size"], 25);
    assert_eq!(certs[2]["data_size"], 100);
    assert!(
        gp(2) < gp(1),
        "the GP bound shrinks with N: {} vs {}",
        gp(2),
        gp(1)
    );
    let rho25 = certs[1]["rho"].as_f64().unwrap();
    assert!(
        learned < rho25,
        "more data, smaller tube: {learned} vs {rho25}"
    );

    let plan = dir.path().join("plan");
    let rho = format!("{prior}");
    let text = ok(&cl1(&[
        "plan",
        w,
        "--rho",
        &rho,
        "--data-size",
        "100",
        "--out",
        plan.to_str().unwrap(),
        "--trust-world-plugins",
    ]));
    assert!(text.starts_with("altro: solved"), "{text}");
    assert!(plan.join("plan.csv").is_file());
}

#[test]
fn the_plugin_world_runs_end_to_end_with_cl1_run() {
    let dir = tempfile::tempdir().unwrap();
    let world = plugin_support::pendulum_world(dir.path(), |t| t);
    let out = dir.path().join("run");
    let text = ok(&cl1(&[
        "run",
        world.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--runs",
        "4",
        "--quiet",
        "--trust-world-plugins",
    ]));
    assert!(
        text.contains("every certified run stayed in its tubes without saturating"),
        "{text}"
    );
    let r: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("results.json")).unwrap()).unwrap();
    assert_eq!(r["world"]["name"], "pendulum_upright");
    // The figures name the phase plane's coordinates from the plugin system (θ [rad],
    // ω [rad/s]), not x [m] / y [m], and its (θ, ω) tube carries no length unit.
    for figure in ["tracks.svg", "comparison.svg"] {
        let svg = std::fs::read_to_string(out.join(figure)).unwrap();
        let lines = |text: &str| svg.lines().filter(|l| *l == text).count();
        assert!(
            lines("theta [rad]") > 0 && lines("omega [rad/s]") > 0,
            "{figure}"
        );
        assert_eq!(lines("x [m]") + lines("y [m]"), 0, "{figure}");
        assert!(
            svg.contains("on ‖x − x_d‖, (theta, omega) tube "),
            "{figure}"
        );
    }
    for m in r["modes"].as_array().unwrap() {
        assert_eq!(m["summary"]["runs"], 4, "{}", m["label"]);
        if m["certified"] == true {
            assert_eq!(m["summary"]["tube_violations"], 0, "{}", m["label"]);
            assert_eq!(m["summary"]["saturated_steps"], 0, "{}", m["label"]);
            assert_eq!(m["summary"]["reached_goal"], 4, "{}", m["label"]);
        }
    }
}

#[test]
fn the_plugin_world_tracks_its_plan_inside_the_tube_in_closed_loop() {
    let dir = tempfile::tempdir().unwrap();
    let experiment = Experiment::load_trusting(
        plugin_support::pendulum_world(dir.path(), |t| t),
        &PluginTrust::every_world_plugin(),
    )
    .unwrap();
    let system = Arc::clone(&experiment.system);
    let truth = experiment.truth.clone().expect("the world has a truth");
    let (metric, _) =
        metric_for_world(system.as_ref(), experiment.metric.as_ref().unwrap()).unwrap();
    let planner = experiment.planner.as_ref().unwrap();
    let settings = planner.problem_settings().cloned().unwrap();
    let rho = settings.tube_radius;
    let model = LearnedModel::nominal(Arc::clone(&system));
    let problem = cl1::experiment::Experiment::planning_problem(
        &experiment,
        &model,
        TubeProfile::Constant(rho),
        &settings,
    )
    .unwrap();
    let plan = planner.plan(&problem).unwrap();
    assert!(
        plan.status.is_solved(),
        "{:?}: {:?}",
        plan.status,
        plan.detail
    );

    let reference = plan.trajectory.clone();
    let controller = CcmController::new(
        Arc::new(metric),
        model,
        reference.clone(),
        GeodesicSettings::default(),
        Some(system.input_bounds()),
    )
    .unwrap();
    let duration = reference.duration() + experiment.simulation.extra_time;
    let mut sim = Simulator::new(
        Arc::clone(&system),
        Some(truth),
        SimSettings {
            plant_step: experiment.simulation.plant_step,
            control_period: 1e-3,
            duration,
            seed: experiment.seed,
            measurement_noise_std: 0.0,
            saturate_inputs: true,
        },
    )
    .unwrap();
    // Start off the plan by the world's initial-error half-widths.
    let x0 = &experiment.start + &experiment.monte_carlo.initial_error;
    let mut controller = controller;
    let record = sim.run(&x0, &mut controller, &mut ()).unwrap();
    let mut x_d = DVector::zeros(2);
    let mut worst: f64 = 0.0;
    for (k, &t) in record.times.iter().enumerate() {
        reference.state_at(t, &mut x_d);
        worst = worst.max((record.states.column(k) - &x_d).norm());
    }
    let last = record.states.column(record.states.ncols() - 1);
    eprintln!(
        "closed loop: max ‖x − x_d‖ = {worst:.4} (ρ = {rho}), final state {:?}",
        last.iter().collect::<Vec<_>>()
    );
    assert!(worst < rho, "the tube ρ = {rho} holds: max error {worst}");
    let goal = &experiment.goal;
    assert!(
        (last[0] - goal.position.x).hypot(last[1] - goal.position.y) < goal.radius + 0.05,
        "ends near upright: {last:?}"
    );
}
