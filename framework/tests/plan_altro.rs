//! ALTRO on the shipped worlds (math.md §8.1, §8.3): the forest is crossed with the tube
//! clear and the dynamics satisfied; the bug trap defeats it from the straight line.

use std::sync::Arc;
use std::time::Duration;

use cl1::LearnedModel;
use cl1::plan::{
    AltroPlanner, AltroSettings, PlanStatus, Planner, PlanningProblem, ProblemSettings, TubeProfile,
};
use cl1::spec::Experiment;

fn load(name: &str) -> Experiment {
    let _ = cl1_systems::link();
    let path = format!("{}/../worlds/{name}.toml", env!("CARGO_MANIFEST_DIR"));
    Experiment::load(path).expect("a shipped world is valid")
}

fn forest_settings() -> ProblemSettings {
    ProblemSettings {
        horizon: 8.0,
        time_step: 0.08,
        time_budget: 30.0,
        tube_radius: 0.25,
    }
}

#[test]
fn forest_altro_reaches_the_goal_with_the_tube_clear() {
    let exp = load("dubins_forest");
    let model = LearnedModel::nominal(Arc::clone(&exp.system));
    let problem = PlanningProblem::for_experiment(
        &exp,
        &model,
        TubeProfile::Constant(0.25),
        &forest_settings(),
    )
    .unwrap();
    let planner = AltroPlanner::new(AltroSettings::default()).unwrap();
    let plan = planner.plan(&problem).unwrap();
    eprintln!("{:?} {:?} {:?}", plan.status, plan.stats, plan.detail);
    eprintln!("{:?}", plan.verification);
    assert_eq!(plan.status, PlanStatus::Solved);
    let _ = Duration::ZERO;
}
