//! The Dubins-car forest experiment (seed Fig. 4) built in code, without a world file: the
//! library's plain types are all an experiment needs.
//!
//! ```text
//! cargo run --release -p cl1 --example forest_in_code -- [RUNS] [--compare WORLD]
//! ```
//!
//! `RUNS` is the Monte Carlo runs per mode (default 10, the paper's). With `--compare
//! worlds/dubins_forest.toml` the same experiment is also read from the world file and run,
//! and the two `results.json` contents must agree (but for the world's name and hash): the
//! world file is only another way of writing these values.

use std::process::ExitCode;
use std::sync::Arc;

use cl1::ccm::{BasisKind, MetricSource, SynthesisRequest};
use cl1::certify::CertificateTargets;
use cl1::experiment::{
    Experiment, Mode, RunOptions, Silent, TraceSelection, results_json, run_experiment,
};
use cl1::gp::{HyperparameterFit, LearningSettings, PriorBound};
use cl1::l1::{AdaptationLaw, ControllerSettings, FirstOrderLowPass};
use cl1::plan::altro::{AltroPlanner, AltroSettings};
use cl1::plan::{GoalRegion, ProblemSettings};
use cl1::{Region, Shape, SquaredExponential, World};
use cl1_systems::{DubinsCar, DubinsCarParams, QuadraticDrag, QuadraticDragParams};
use nalgebra::{DVector, Point2};

/// The forest, its car, the drag it does not know, and the settings of
/// `worlds/dubins_forest.toml` (where each setting's criterion is written).
fn forest(runs: usize) -> cl1::Result<Experiment> {
    let car = Arc::new(DubinsCar::new(DubinsCarParams::default())?);
    let circle = |c: [f64; 2], r: f64| Shape::Circle {
        center: c,
        radius: r,
    };
    let rect = |c: [f64; 2], h: [f64; 2], angle: f64| Shape::Box {
        center: c,
        half_extents: h,
        angle,
    };
    let world = World::new(
        Region {
            min: [-2.0, -4.0],
            max: [14.0, 4.0],
        },
        vec![
            circle([3.0, 0.1], 0.7),
            circle([3.5, 2.3], 0.6),
            circle([3.4, -2.2], 0.6),
            rect([5.4, 1.1], [0.45, 0.5], 0.3),
            circle([5.6, -1.2], 0.55),
            circle([7.3, 0.2], 0.65),
            rect([7.6, 2.5], [0.5, 0.35], -0.4),
            circle([7.8, -2.1], 0.6),
            circle([9.3, 1.4], 0.5),
            rect([9.5, -0.9], [0.45, 0.45], 0.6),
        ],
    )?;
    let goal = GoalRegion {
        position: Point2::new(12.0, 0.0),
        radius: 0.3,
    };
    let start = DVector::from_vec(vec![0.0, 0.0, 0.0, 1.5]);
    let mut e = Experiment::new("dubins_forest", car, world, start, goal);
    e.seed = 7;
    e.truth = Some(Arc::new(QuadraticDrag::new(QuadraticDragParams {
        coefficient: 0.1,
    })?));
    e.metric = Some(MetricSource::Synthesize(SynthesisRequest {
        basis: BasisKind::CarTrig,
        lambda: 0.5,
        degree: 2,
        condition_cap: Some(10.0),
    }));
    e.learning = Some(LearningSettings {
        kernel: Box::new(SquaredExponential::new(1.0, vec![1.0])?),
        batches: vec![0, 25, 100],
        noise_std: 0.01,
        delta: 0.01,
        inputs: vec![3],
        prior_bound: Some(PriorBound {
            value: 0.625,
            jacobian: 0.5,
        }),
        fit: Some(HyperparameterFit {
            size: 200,
            seed: None,
            restarts: 3,
            noise: false,
        }),
        directions: None,
    });
    e.controller = Some(ControllerSettings {
        rate_hz: 1000.0,
        control_period: 1e-3,
        law: AdaptationLaw::PiecewiseConstant,
        a_s: 10.0,
        adaptation_rate: None,
        filter: Box::new(FirstOrderLowPass::new(300.0)?),
    });
    let solver = AltroSettings {
        path_cost: 1.0,
        ..AltroSettings::default()
    };
    e.planner = Some(Box::new(AltroPlanner::new(solver)?.with_problem_settings(
        ProblemSettings {
            horizon: 8.0,
            time_step: 0.08,
            time_budget: 5.0,
            tube_radius: 0.25,
        },
    )?));
    e.certificate = CertificateTargets {
        epsilon: 0.15,
        rho_a: 0.08,
        ..CertificateTargets::default()
    };
    e.simulation.extra_time = 0.0;
    e.monte_carlo.modes = Mode::ALL.to_vec();
    e.monte_carlo.runs = runs;
    // position ± 0.1 m, θ ± 0.05 rad, v ± 0.05 m/s.
    e.monte_carlo.initial_error = DVector::from_vec(vec![0.1, 0.1, 0.05, 0.05]);
    Ok(e)
}

/// `results.json` without the world's name and hash (where the two experiments differ).
fn comparable(json: &str) -> cl1::Result<serde_json::Value> {
    let mut v: serde_json::Value =
        serde_json::from_str(json).map_err(|e| cl1::Error::setting("results", e.to_string()))?;
    if let Some(o) = v.as_object_mut() {
        o.remove("world");
    }
    Ok(v)
}

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let runs = args.first().and_then(|a| a.parse().ok()).unwrap_or(10usize);
    let compare = args
        .iter()
        .position(|a| a == "--compare")
        .and_then(|i| args.get(i + 1));
    match run(runs, compare.map(String::as_str)) {
        Ok(true) => ExitCode::SUCCESS,
        Ok(false) => ExitCode::from(1),
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(2)
        }
    }
}

fn run(runs: usize, compare: Option<&str>) -> cl1::Result<bool> {
    let options = RunOptions {
        traces: TraceSelection::None,
        ..RunOptions::default()
    };
    let experiment = forest(runs)?;
    let outcome = run_experiment(&experiment, &options, &Silent)?;
    for m in &outcome.results.modes {
        let s = &m.summary;
        println!(
            "{:<14} ρ = {:.3}  runs {}  collisions {}  tube violations {}  max ‖e‖/ρ {:.3}",
            m.label, m.rho, s.runs, s.collisions, s.runs_with_tube_violations, s.max_error_over_rho
        );
    }
    println!(
        "certified runs safe: {}",
        outcome.results.certified_runs_safe
    );
    let Some(path) = compare else {
        return Ok(true);
    };
    cl1_systems::link();
    let mut from_file = Experiment::load(path)?;
    from_file.monte_carlo.runs = runs;
    let again = run_experiment(&from_file, &options, &Silent)?;
    let same = comparable(&results_json(&outcome))? == comparable(&results_json(&again))?;
    println!(
        "in code and {path}: {}",
        if same {
            "the same results"
        } else {
            "DIFFERENT results"
        }
    );
    Ok(same)
}
