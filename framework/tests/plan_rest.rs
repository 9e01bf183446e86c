//! Plans that end at rest (`end_at_rest`, theory.md §8.4): the last knot is an equilibrium of
//! the planner's model, `f(x_N) + B(x_N)(u_N + ν(x_N)) = 0`, under the terminal input the plan
//! holds after its end — for ALTRO on the forest (with a car that may stop) and on the planar
//! quadrotor, and for BIT*'s last edge out of the bug trap, with and without a learned mean.
//! Where the bounds exclude rest (the shipped car's `v ≥ 1`, or a tube that tightens `v ≥ 0`
//! to `v ≥ ρ`), the world file or the planner says so.

mod plan_common;

use std::path::Path;
use std::sync::Arc;

use cl1::plan::{
    AltroPlanner, AltroSettings, BitStarPlanner, BitStarSettings, Plan, PlanStatus, Planner,
};
use cl1::{LearnedModel, MatchedMean};
use cl1_systems::{DubinsCar, DubinsCarParams};
use nalgebra::{DMatrix, DVector};
use plan_common::{Case, forest, load, problem};

/// ALTRO's default constraint tolerance, which the terminal equality is solved to.
const TOLERANCE: f64 = 1e-4;

/// `‖f(x) + B(x)(u + ν(x))‖∞` of the model at `(x, u)`.
fn xdot_norm(model: &LearnedModel, x: &DVector<f64>, u: &DVector<f64>) -> f64 {
    let system = model.system();
    let (n, m) = (system.state_dim(), system.input_dim());
    let (mut b, mut nu, mut out) = (DMatrix::zeros(n, m), DVector::zeros(m), DVector::zeros(n));
    model.dynamics(x, u, &mut b, &mut nu, &mut out);
    out.amax()
}

/// The state and input the plan holds `after` seconds past its end.
fn held(plan: &Plan, after: f64) -> (DVector<f64>, DVector<f64>) {
    let t = &plan.trajectory;
    let (mut x, mut u) = (DVector::zeros(t.state_dim()), DVector::zeros(t.input_dim()));
    t.state_at(t.end_time() + after, &mut x);
    t.input_at(t.end_time() + after, &mut u);
    (x, u)
}

/// A solved plan whose last knot is at rest under the planner's model, inside the goal, and
/// whose reference after the end is that equilibrium; returns the terminal input.
fn assert_ends_at_rest(case: &Case, plan: &Plan) -> DVector<f64> {
    assert_eq!(plan.status, PlanStatus::Solved, "{:?}", plan.detail);
    assert!(plan.verification.as_ref().unwrap().passed);
    let xs = plan.trajectory.states();
    let last = xs.ncols() - 1;
    let (x_n, u_n) = (
        xs.column(last).into_owned(),
        plan.trajectory.inputs().column(last).into_owned(),
    );
    let residual = xdot_norm(&case.model, &x_n, &u_n);
    assert!(residual <= TOLERANCE, "‖ẋ(x_N, u_N)‖∞ = {residual:e}");
    let system = case.model.system();
    assert!(case.exp.goal.contains(&system.position(&x_n)));
    let bounds = system.input_bounds();
    assert!(
        bounds.contains(&u_n),
        "u_N = {u_n} outside the input bounds"
    );
    // During `extra_time` the reference is that equilibrium.
    let (x, u) = held(plan, 5.0);
    assert_eq!((&x, &u), (&x_n, &u_n));
    u_n
}

/// The forest with a car that may stop and reverse (`v ∈ [−1, 2]`), so that rest is inside
/// the speed bounds tightened by the tube (`[−1 + ρ, 2 − ρ]`).
fn forest_with_a_car_that_stops(v_min: f64) -> Case {
    let mut case = forest();
    let car = DubinsCar::new(DubinsCarParams {
        v_min,
        ..DubinsCarParams::default()
    })
    .unwrap();
    case.model = LearnedModel::nominal(Arc::new(car));
    case
}

/// The forest's own ALTRO options (`solver = { path_cost = 1.0 }`), ending at rest.
fn altro_at_rest() -> AltroPlanner {
    AltroPlanner::new(AltroSettings {
        path_cost: 1.0,
        ..AltroSettings::default()
    })
    .unwrap()
    .with_end_at_rest(true)
}

#[test]
fn altro_through_the_forest_ends_at_rest_with_speed_and_inputs_zero() {
    let case = forest_with_a_car_that_stops(-1.0);
    let plan = altro_at_rest()
        .plan(&problem(&case, 0.25, 8.0, 0.08))
        .unwrap();
    let u_n = assert_ends_at_rest(&case, &plan);
    // The car rests where v = 0 and ω = a = 0.
    let xs = plan.trajectory.states();
    let v_n = xs[(3, xs.ncols() - 1)];
    assert!(v_n.abs() <= TOLERANCE, "terminal speed {v_n}");
    assert!(u_n.amax() <= TOLERANCE, "terminal input {u_n}");
    assert!(plan.trajectory.end_time() > 7.9);
}

#[test]
fn without_end_at_rest_the_forest_plan_keeps_moving_at_its_end() {
    // The same car and problem: the position-only goal leaves the car driving on (the
    // reference after the end is not an equilibrium), as before the option existed.
    let case = forest_with_a_car_that_stops(-1.0);
    let planner = AltroPlanner::new(AltroSettings {
        path_cost: 1.0,
        ..AltroSettings::default()
    })
    .unwrap();
    assert!(!planner.end_at_rest());
    let plan = planner.plan(&problem(&case, 0.25, 8.0, 0.08)).unwrap();
    assert_eq!(plan.status, PlanStatus::Solved, "{:?}", plan.detail);
    let (x, u) = held(&plan, 0.0);
    assert!(xdot_norm(&case.model, &x, &u) > 0.5, "v_N = {}", x[3]);
    let same = planner
        .clone()
        .with_end_at_rest(false)
        .plan(&problem(&case, 0.25, 8.0, 0.08))
        .unwrap();
    assert_eq!(same.trajectory, plan.trajectory);
    assert_eq!(same.stats.cost, plan.stats.cost);
}

#[test]
fn a_tube_that_tightens_the_speed_away_from_zero_makes_rest_infeasible() {
    // v ∈ [0, 2] admits rest, but the tube tightens it to [ρ, 2 − ρ]: no plan can stop.
    let case = forest_with_a_car_that_stops(0.0);
    let plan = altro_at_rest()
        .plan(&problem(&case, 0.25, 8.0, 0.08))
        .unwrap();
    assert_eq!(plan.status, PlanStatus::Infeasible);
    let detail = plan.detail.unwrap();
    assert!(
        detail.starts_with("end_at_rest: the state bounds exclude rest")
            && detail.contains("`v` held at its lower bound 0.25"),
        "{detail}"
    );
}

/// The learned mean of a constant thrust offset `c` on each rotor (what the GP learns of the
/// bug trap's `−0.1 m g`, without the drag, which vanishes at rest).
#[derive(Debug)]
struct ThrustOffset(f64);

impl MatchedMean for ThrustOffset {
    fn state_dim(&self) -> usize {
        6
    }
    fn input_dim(&self) -> usize {
        2
    }
    fn mean(&self, _x: &DVector<f64>, out: &mut DVector<f64>) {
        out.fill(self.0);
    }
    fn mean_jacobian(&self, _x: &DVector<f64>, out: &mut DMatrix<f64>) {
        out.fill(0.0);
    }
}

/// BIT* with its ALTRO steering, stopping at the first way out of the trap.
fn bit_star_at_rest() -> BitStarPlanner {
    BitStarPlanner::new(BitStarSettings {
        max_batches: 20,
        stop_at_first_solution: true,
        ..BitStarSettings::default()
    })
    .unwrap()
    .with_end_at_rest(true)
}

#[test]
fn bit_star_out_of_the_bug_trap_ends_hovering_on_the_learned_model() {
    let mut case = load("quadrotor_bugtrap");
    let offset = -0.238;
    case.model =
        LearnedModel::with_mean(Arc::clone(&case.exp.system), Arc::new(ThrustOffset(offset)));
    let mut p = problem(&case, 0.1, 30.0, 0.1);
    p.seed = 11;
    let plan = bit_star_at_rest().plan(&p).unwrap();
    let u_n = assert_ends_at_rest(&case, &plan);
    // Hover on the learned model: u_N + ν = the nominal hover thrust.
    let trim = case.exp.system.trim_input();
    for j in 0..2 {
        assert!(
            (u_n[j] + offset - trim[j]).abs() < 1e-3,
            "u_N = {u_n}, trim {trim}"
        );
    }
}

#[test]
fn altro_brings_the_quadrotor_to_a_hover_at_the_goal_in_the_open() {
    let mut case = load("quadrotor_bugtrap");
    case.exp.world = cl1::World::new(*case.exp.world.bounds(), vec![]).unwrap();
    // The path term spreads the 2 m over the horizon (without it the state cost pulls the
    // quadrotor to its speed bound early).
    let planner = AltroPlanner::new(AltroSettings {
        path_cost: 1.0,
        ..AltroSettings::default()
    })
    .unwrap()
    .with_end_at_rest(true);
    let plan = planner.plan(&problem(&case, 0.1, 6.0, 0.1)).unwrap();
    let u_n = assert_ends_at_rest(&case, &plan);
    let trim = case.exp.system.trim_input();
    assert!((&u_n - &trim).amax() < 1e-3, "u_N = {u_n}, trim {trim}");
}

/// The forest's world file with `line` added to its `[planner]` section, and the line
/// number (1-based) it lands on.
fn forest_with_planner_line(line: &str) -> (String, usize) {
    let path = format!(
        "{}/../worlds/dubins_forest.toml",
        env!("CARGO_MANIFEST_DIR")
    );
    let src = std::fs::read_to_string(path).unwrap();
    let at = src.find("[planner]").unwrap();
    let after = at + src[at..].find('\n').unwrap() + 1;
    let number = src[..after].lines().count() + 1;
    (
        format!("{}{line}\n{}", &src[..after], &src[after..]),
        number,
    )
}

fn spec_error(src: &str) -> Box<cl1::spec::SpecError> {
    let _ = cl1_systems::link();
    match cl1::spec::Experiment::parse(src, Path::new("forest.toml")) {
        Err(cl1::Error::Spec(e)) => e,
        Err(other) => panic!("expected a located world-file error, got {other}"),
        Ok(_) => panic!("expected an error"),
    }
}

#[test]
fn the_shipped_car_cannot_end_at_rest_and_the_world_file_says_where() {
    let (src, line) = forest_with_planner_line("end_at_rest = true");
    let e = spec_error(&src);
    assert_eq!(e.field.as_deref(), Some("planner.end_at_rest"), "{e}");
    assert_eq!(e.line, Some(line), "{e}");
    assert!(
        e.message.contains("the state bounds exclude rest")
            && e.message
                .contains("`v` held at its lower bound 1 of [1, 2]"),
        "{e}"
    );
}

#[test]
fn a_wrong_type_for_end_at_rest_names_its_line_and_field() {
    for (value, what) in [
        ("\"yes\"", "a string \"yes\""),
        ("1", "an integer 1"),
        ("[true]", "an array"),
    ] {
        let (src, line) = forest_with_planner_line(&format!("end_at_rest = {value}"));
        let e = spec_error(&src);
        assert_eq!(e.field.as_deref(), Some("planner.end_at_rest"), "{e}");
        assert_eq!(e.line, Some(line), "{e}");
        assert!(
            e.message
                .contains(&format!("expected `true` or `false`, got {what}")),
            "{e}"
        );
    }
}

#[test]
fn end_at_rest_false_in_the_world_file_is_the_default() {
    let (src, _) = forest_with_planner_line("end_at_rest = false");
    let _ = cl1_systems::link();
    let exp = cl1::spec::Experiment::parse(&src, Path::new("forest.toml")).unwrap();
    assert!(!exp.planner.as_deref().unwrap().end_at_rest());
    let case = load("quadrotor_bugtrap");
    assert!(!case.exp.planner.as_deref().unwrap().end_at_rest());
}
