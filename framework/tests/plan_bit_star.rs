//! BIT* with ALTRO steering on the bug trap (theory.md §8.2): it finds the way out that ALTRO
//! alone misses (see `plan_altro.rs`), deterministically for a seed, improving with batches.

mod plan_common;

use cl1::plan::{BitStarPlanner, BitStarSettings, Plan, PlanStatus, Planner};
use plan_common::{Case, load, problem};

const RHO: f64 = 0.1;

fn bit_star(max_batches: usize, stop_at_first_solution: bool) -> BitStarPlanner {
    BitStarPlanner::new(BitStarSettings {
        max_batches,
        stop_at_first_solution,
        ..BitStarSettings::default()
    })
    .unwrap()
}

fn plan(case: &Case, planner: &BitStarPlanner, seed: u64) -> Plan {
    let mut p = problem(case, RHO, 30.0, 0.1);
    p.seed = seed;
    planner.plan(&p).unwrap()
}

#[test]
fn bit_star_finds_the_way_out_of_the_bug_trap() {
    let case = load("quadrotor_bugtrap");
    let plan = plan(&case, &bit_star(20, true), 11);
    assert_eq!(plan.status, PlanStatus::Solved, "{:?}", plan.detail);
    let v = plan.verification.as_ref().unwrap();
    assert!(v.passed && v.min_clearance_minus_rho >= case.model.system().vehicle_radius());
    // Out through the opening (x < −0.6) and round a side wall (|z| > 0.8) to the goal.
    let xs = plan.trajectory.states();
    let k_last = xs.ncols() - 1;
    assert!((0..xs.ncols()).any(|k| xs[(0, k)] < -0.6));
    assert!((0..xs.ncols()).any(|k| xs[(1, k)].abs() > 0.8 + 0.05 + 0.35));
    let end = nalgebra::Point2::new(xs[(0, k_last)], xs[(1, k_last)]);
    assert!(case.exp.goal.contains(&end), "ends at {end}");
    let graph = plan.graph.as_ref().unwrap();
    assert!(graph.edges.len() + 1 == graph.vertices.len() && graph.edges.len() >= 2);
}

#[test]
fn bit_star_is_deterministic_for_a_seed() {
    let case = load("quadrotor_bugtrap");
    let planner = bit_star(2, false);
    let (a, b) = (plan(&case, &planner, 5), plan(&case, &planner, 5));
    assert_eq!(a.status, PlanStatus::Solved, "{:?}", a.detail);
    assert_eq!(a.trajectory, b.trajectory);
    assert_eq!(a.stats.cost, b.stats.cost);
    assert_eq!(a.graph, b.graph);
    let c = plan(&case, &planner, 6);
    assert_ne!(a.graph, c.graph, "another seed draws other samples");
}

#[test]
fn more_batches_never_raise_the_cost() {
    let case = load("quadrotor_bugtrap");
    let first = plan(&case, &bit_star(2, false), 3);
    let more = plan(&case, &bit_star(5, false), 3);
    assert_eq!(first.status, PlanStatus::Solved, "{:?}", first.detail);
    assert_eq!(more.status, PlanStatus::Solved, "{:?}", more.detail);
    assert!(
        more.stats.cost <= first.stats.cost,
        "{} > {}",
        more.stats.cost,
        first.stats.cost
    );
}

#[test]
fn a_goal_inside_the_inflated_wall_is_infeasible_for_bit_star() {
    let mut case = load("quadrotor_bugtrap");
    case.exp.goal.position = nalgebra::Point2::new(1.1, 0.0);
    case.exp.goal.radius = 0.05;
    let plan = plan(&case, &bit_star(20, false), 1);
    assert_eq!(plan.status, PlanStatus::Infeasible);
    assert!(
        plan.detail.as_deref().unwrap().contains("goal"),
        "{:?}",
        plan.detail
    );
}

#[test]
fn the_shipped_bug_trap_planner_is_bit_star() {
    let case = load("quadrotor_bugtrap");
    let planner = case.exp.planner.as_deref().unwrap();
    assert_eq!(planner.name(), "bit_star");
    let settings = planner.problem_settings().unwrap();
    assert_eq!((settings.time_step, settings.tube_radius), (0.1, 0.1));
}

/// Records every event.
#[derive(Debug, Default)]
struct Recorder(std::sync::Mutex<Vec<cl1::plan::PlanEvent>>);

impl cl1::plan::PlanObserver for Recorder {
    fn observe(&self, event: &cl1::plan::PlanEvent) {
        self.0.lock().unwrap().push(event.clone());
    }
}

#[test]
fn an_observer_sees_each_batch_and_each_improvement() {
    use cl1::plan::PlanEvent;
    let case = load("quadrotor_bugtrap");
    let recorder = std::sync::Arc::new(Recorder::default());
    let planner = bit_star(3, false).with_observer(recorder.clone());
    let plan = plan(&case, &planner, 3);
    assert_eq!(plan.status, PlanStatus::Solved, "{:?}", plan.detail);
    let events = recorder.0.lock().unwrap();
    let batches = events
        .iter()
        .filter(|e| matches!(e, PlanEvent::BitStarBatch { .. }))
        .count();
    assert_eq!(batches, plan.stats.iterations);
    let costs: Vec<f64> = events
        .iter()
        .filter_map(|e| match e {
            PlanEvent::BitStarImproved { cost, .. } => Some(*cost),
            _ => None,
        })
        .collect();
    assert!(
        !costs.is_empty() && costs.windows(2).all(|w| w[1] < w[0]),
        "{costs:?}"
    );
    assert_eq!(*costs.last().unwrap(), plan.stats.cost);
}
