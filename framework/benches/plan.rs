//! Planner latency (theory.md §8): ALTRO on the Dubins forest (100 knots, the shipped
//! `[planner]`), both the solver alone and the whole `plan` (preflight connectivity grid,
//! solve, dense verification); BIT* with ALTRO steering on the bug trap to its first solution.
//! Problems are built outside the timed closures; everything is seeded.

use std::hint::black_box;
use std::sync::Arc;
use std::time::Instant;

use cl1::LearnedModel;
use cl1::plan::altro::{Initialization, SolveRequest, Terminal};
use cl1::plan::{
    AltroPlanner, AltroSettings, BitStarPlanner, BitStarSettings, Planner, ProblemSettings,
    TubeProfile,
};
use cl1::spec::Experiment;
use criterion::{Criterion, criterion_group, criterion_main};

fn load(name: &str) -> (Experiment, LearnedModel) {
    let _ = cl1_systems::link();
    let path = format!("{}/../worlds/{name}.toml", env!("CARGO_MANIFEST_DIR"));
    let exp = Experiment::load(path).expect("a shipped world is valid");
    let model = LearnedModel::nominal(Arc::clone(&exp.system));
    (exp, model)
}

fn altro_forest(c: &mut Criterion) {
    let (exp, model) = load("dubins_forest");
    let planner = exp.planner.as_deref().expect("the forest has a planner");
    let settings = planner.problem_settings().expect("with settings").clone();
    let rho = settings.tube_radius;
    let problem = cl1::experiment::Experiment::planning_problem(
        &exp,
        &model,
        TubeProfile::Constant(rho),
        &settings,
    )
    .expect("a valid problem");
    c.bench_function("altro_plan/dubins_forest_100_knots", |b| {
        b.iter(|| black_box(planner.plan(&problem).expect("plans")))
    });
    let solver_settings = AltroSettings {
        path_cost: 1.0,
        ..AltroSettings::default()
    };
    let mut solver = AltroPlanner::new(solver_settings)
        .expect("valid settings")
        .solver(&problem)
        .expect("a solver");
    let terminal = Terminal::Position(exp.goal.position);
    let r_v = problem.vehicle_radius;
    let inflation = move |_k: usize| rho + r_v;
    let intervals = (settings.horizon / settings.time_step).round() as usize;
    c.bench_function("altro_solve/dubins_forest_100_knots", |b| {
        b.iter(|| {
            black_box(solver.solve(&SolveRequest {
                x0: &problem.start,
                terminal: &terminal,
                intervals,
                time_step: settings.time_step,
                inflation: &inflation,
                initialization: Initialization::Trim,
                deadline: None,
                end_at_rest: false,
            }))
        })
    });
}

fn bit_star_bug_trap(c: &mut Criterion) {
    let (exp, model) = load("quadrotor_bugtrap");
    let settings = ProblemSettings {
        horizon: 30.0,
        time_step: 0.1,
        time_budget: 60.0,
        tube_radius: 0.1,
    };
    let problem = cl1::experiment::Experiment::planning_problem(
        &exp,
        &model,
        TubeProfile::Constant(0.1),
        &settings,
    )
    .expect("a valid problem");
    let planner = BitStarPlanner::new(BitStarSettings {
        stop_at_first_solution: true,
        ..BitStarSettings::default()
    })
    .expect("valid settings");
    let mut group = c.benchmark_group("bit_star");
    group.sample_size(10);
    group.bench_function("bug_trap_first_solution", |b| {
        b.iter_custom(|iters| {
            let start = Instant::now();
            for _ in 0..iters {
                black_box(planner.plan(&problem).expect("plans"));
            }
            start.elapsed()
        })
    });
    group.finish();
}

criterion_group!(benches, altro_forest, bit_star_bug_trap);
criterion_main!(benches);
