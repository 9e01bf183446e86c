//! BIT* with ALTRO steering on the bug trap (math.md §8.2).

use std::sync::Arc;

use cl1::LearnedModel;
use cl1::plan::{
    BitStarPlanner, BitStarSettings, PlanStatus, Planner, PlanningProblem, ProblemSettings,
    TubeProfile,
};
use cl1::spec::Experiment;

fn load(name: &str) -> Experiment {
    let _ = cl1_systems::link();
    let path = format!("{}/../worlds/{name}.toml", env!("CARGO_MANIFEST_DIR"));
    Experiment::load(path).expect("a shipped world is valid")
}

#[test]
fn bit_star_escapes_the_bug_trap() {
    let exp = load("quadrotor_bugtrap");
    let model = LearnedModel::nominal(Arc::clone(&exp.system));
    let settings = ProblemSettings {
        horizon: 30.0,
        time_step: 0.1,
        time_budget: 60.0,
        tube_radius: 0.1,
    };
    let problem =
        PlanningProblem::for_experiment(&exp, &model, TubeProfile::Constant(0.1), &settings)
            .unwrap();
    let planner = BitStarPlanner::new(BitStarSettings {
        stop_at_first_solution: true,
        ..Default::default()
    })
    .unwrap();
    let plan = planner.plan(&problem).unwrap();
    eprintln!("{:?} {:?} {:?}", plan.status, plan.stats, plan.detail);
    eprintln!("{:?}", plan.verification);
    let g = plan.graph.as_ref().unwrap();
    eprintln!(
        "vertices {} samples {} edges {}",
        g.vertices.len(),
        g.samples.len(),
        g.edges.len()
    );
    assert_eq!(plan.status, PlanStatus::Solved);
}
