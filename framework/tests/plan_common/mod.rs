//! Shared set-up of the planner tests: the shipped worlds as planning problems.

#![allow(dead_code)]

use std::sync::Arc;

use cl1::LearnedModel;
use cl1::plan::{PlanningProblem, ProblemSettings, TubeProfile};
use cl1::spec::Experiment;

/// An experiment with its nominal learned model.
pub struct Case {
    pub exp: Experiment,
    pub model: LearnedModel,
}

/// Loads a shipped world.
pub fn load(name: &str) -> Case {
    let _ = cl1_systems::link();
    let path = format!("{}/../worlds/{name}.toml", env!("CARGO_MANIFEST_DIR"));
    let exp = Experiment::load(path).expect("a shipped world is valid");
    let model = LearnedModel::nominal(Arc::clone(&exp.system));
    Case { exp, model }
}

/// The Dubins forest.
pub fn forest() -> Case {
    load("dubins_forest")
}

/// The problem of `case` with a constant tube `rho`, a horizon and a step (budget 60 s: the
/// tests never rely on it).
pub fn problem(case: &Case, rho: f64, horizon: f64, time_step: f64) -> PlanningProblem<'_> {
    let settings = ProblemSettings {
        horizon,
        time_step,
        time_budget: 60.0,
        tube_radius: rho,
    };
    cl1::experiment::Experiment::planning_problem(
        &case.exp,
        &case.model,
        TubeProfile::Constant(rho),
        &settings,
    )
    .expect("a valid problem")
}
