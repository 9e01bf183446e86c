//! ALTRO on the shipped worlds (theory.md §8.1, §8.3): the forest is crossed with the tube
//! clear and the learned dynamics satisfied; the bug trap defeats it from the straight line;
//! problems without a solution are `infeasible` at once.

mod plan_common;

use cl1::numerics::Rk4;
use cl1::plan::{
    AltroPlanner, AltroSettings, Plan, PlanStatus, Planner, VerificationFailure, VerifySettings,
    verify,
};
use nalgebra::{DMatrix, DVector};
use plan_common::{Case, forest, load, problem};

/// The tolerance on the one-interval re-integration error (m or rad, m/s): RK4 at the plan's
/// step against RK4 at a twentieth of it, from every knot under the held input.
const DYNAMICS_TOLERANCE: f64 = 1e-4;

/// The forest's own planner (`[planner]` of `worlds/dubins_forest.toml`).
fn altro(case: &Case) -> &dyn Planner {
    let planner = case
        .exp
        .planner
        .as_deref()
        .expect("the forest has a planner");
    assert_eq!(planner.name(), "altro");
    planner
}

/// Re-integrates every interval at `h/20` and returns the largest defect and the smallest
/// `clearance − (ρ + r_vehicle)` over every sub-step: independent of `cl1::plan::verify`.
fn recheck(case: &Case, plan: &Plan, rho: f64) -> (f64, f64) {
    let system = case.model.system();
    let (n, m) = (system.state_dim(), system.input_dim());
    let (times, xs, us) = (
        plan.trajectory.times(),
        plan.trajectory.states(),
        plan.trajectory.inputs(),
    );
    let (mut rk4, mut b, mut nu) = (Rk4::new(n), DMatrix::zeros(n, m), DVector::zeros(m));
    let required = rho + system.vehicle_radius();
    let (mut defect, mut margin) = (0.0f64, f64::INFINITY);
    for k in 0..times.len() - 1 {
        let mut x: DVector<f64> = xs.column(k).into_owned();
        let u: DVector<f64> = us.column(k).into_owned();
        let dt = (times[k + 1] - times[k]) / 20.0;
        for _ in 0..20 {
            rk4.step(&mut x, dt, |x, d| {
                case.model.dynamics(x, &u, &mut b, &mut nu, d)
            });
            margin = margin.min(case.exp.world.clearance(&system.position(&x)) - required);
        }
        defect = defect.max((x - xs.column(k + 1)).norm());
    }
    (defect, margin)
}

#[test]
fn forest_altro_reaches_the_goal_with_the_tube_clear_and_the_dynamics_satisfied() {
    let rho = 0.25;
    let case = forest();
    let p = problem(&case, rho, 8.0, 0.08);
    let plan = altro(&case).plan(&p).unwrap();
    assert_eq!(plan.status, PlanStatus::Solved, "{:?}", plan.detail);
    assert_eq!(plan.trajectory.len(), 101);
    let system = case.model.system();
    let end = system.position(&plan.trajectory.states().column(100).into_owned());
    assert!(case.exp.goal.contains(&end), "ends at {end}");
    let (defect, margin) = recheck(&case, &plan, rho);
    assert!(
        defect < DYNAMICS_TOLERANCE,
        "re-integration error {defect:e}"
    );
    assert!(
        margin >= 0.0,
        "the tube touches an obstacle: margin {margin}"
    );
    // Speed inside the tightened bounds [1 + ρ, 2 − ρ], inputs inside theirs.
    let xs = plan.trajectory.states();
    let tol = 1e-3;
    assert!((0..xs.ncols()).all(|k| xs[(3, k)] >= 1.25 - tol && xs[(3, k)] <= 1.75 + tol));
    let us = plan.trajectory.inputs();
    assert!(
        (0..us.ncols()).all(|k| us[(0, k)].abs() <= 15.0 + tol && us[(1, k)].abs() <= 3.0 + tol)
    );
}

#[test]
fn a_larger_tube_gives_a_longer_or_equal_path() {
    let case = forest();
    let position = case.model.system().position_coordinates();
    let mut last = 0.0;
    for rho in [0.15, 0.2, 0.25, 0.3] {
        let plan = altro(&case).plan(&problem(&case, rho, 8.0, 0.08)).unwrap();
        assert_eq!(
            plan.status,
            PlanStatus::Solved,
            "ρ = {rho}: {:?}",
            plan.detail
        );
        let length = plan.trajectory.path_length(position);
        assert!(length >= last - 1e-6, "ρ = {rho}: length {length} < {last}");
        last = length;
    }
}

#[test]
fn bug_trap_altro_from_the_straight_line_is_stuck_in_the_trap() {
    let case = load("quadrotor_bugtrap");
    let p = problem(&case, 0.1, 10.0, 0.1);
    let planner = AltroPlanner::new(AltroSettings {
        infeasible_start: true,
        ..AltroSettings::default()
    })
    .unwrap();
    let plan = planner.plan(&p).unwrap();
    assert_ne!(plan.status, PlanStatus::Solved, "{:?}", plan.stats);
    assert!(plan.stats.constraint_violation > 1e-3, "{:?}", plan.stats);
    // It never leaves the trap: every knot stays right of the opening at x = −0.6.
    let xs = plan.trajectory.states();
    let leftmost = (0..xs.ncols())
        .map(|k| xs[(0, k)])
        .fold(f64::INFINITY, f64::min);
    assert!(leftmost > -0.6, "reached x = {leftmost}");
    let v = plan.verification.as_ref().unwrap();
    assert!(!v.passed && !v.failures.is_empty());
}

#[test]
fn a_goal_inside_an_obstacle_is_infeasible() {
    let mut case = forest();
    case.exp.goal.position = nalgebra::Point2::new(7.3, 0.2);
    let plan = altro(&case).plan(&problem(&case, 0.25, 8.0, 0.08)).unwrap();
    assert_eq!(plan.status, PlanStatus::Infeasible);
    assert!(
        plan.detail.as_deref().unwrap().contains("goal"),
        "{:?}",
        plan.detail
    );
}

#[test]
fn a_start_closed_in_by_walls_is_infeasible() {
    let mut case = forest();
    let ring = cl1::Shape::Wall {
        points: vec![
            [-1.0, -1.0],
            [1.0, -1.0],
            [1.0, 1.0],
            [-1.0, 1.0],
            [-1.0, -1.0],
        ],
        thickness: 0.1,
    };
    let mut obstacles = case.exp.world.obstacles().to_vec();
    obstacles.push(ring);
    case.exp.world = cl1::World::new(*case.exp.world.bounds(), obstacles).unwrap();
    let plan = altro(&case).plan(&problem(&case, 0.25, 8.0, 0.08)).unwrap();
    assert_eq!(plan.status, PlanStatus::Infeasible);
    assert!(
        plan.detail.as_deref().unwrap().contains("not connected"),
        "{:?}",
        plan.detail
    );
}

#[test]
fn a_start_too_close_to_an_obstacle_is_infeasible() {
    let mut case = forest();
    case.exp.start[0] = 2.0; // 0.3 m from the disc at (3, 0.1) of radius 0.7
    let plan = altro(&case).plan(&problem(&case, 0.25, 8.0, 0.08)).unwrap();
    assert_eq!(plan.status, PlanStatus::Infeasible);
    assert!(
        plan.detail.as_deref().unwrap().contains("start"),
        "{:?}",
        plan.detail
    );
}

#[test]
fn verification_reports_where_a_tampered_plan_fails() {
    let case = forest();
    let p = problem(&case, 0.25, 8.0, 0.08);
    let plan = altro(&case).plan(&p).unwrap();
    assert_eq!(plan.status, PlanStatus::Solved);
    // Move knot 40 into the disc at (5.6, −1.2): a collision and two dynamics defects.
    let mut states = plan.trajectory.states().clone();
    states[(0, 40)] = 5.6;
    states[(1, 40)] = -1.2;
    let tampered = cl1::Trajectory::new(
        plan.trajectory.times().to_vec(),
        states,
        plan.trajectory.inputs().clone(),
        vec![2],
    )
    .unwrap();
    let v = verify(&p, &tampered, &VerifySettings::default());
    assert!(!v.passed);
    assert!(
        v.failures
            .iter()
            .any(|f| matches!(f, VerificationFailure::Dynamics { knot: 39, .. })),
        "{:?}",
        v.failures
    );
    assert!(
        v.failures.iter().any(|f| matches!(f, VerificationFailure::Collision { time, .. } if (*time - 3.12).abs() < 0.09)),
        "{:?}",
        v.failures
    );
    assert!(v.min_clearance_minus_rho < 0.0);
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
fn an_observer_sees_every_outer_iteration_until_the_constraints_hold() {
    let case = forest();
    let recorder = std::sync::Arc::new(Recorder::default());
    let planner = AltroPlanner::new(AltroSettings {
        path_cost: 1.0,
        ..AltroSettings::default()
    })
    .unwrap()
    .with_observer(recorder.clone());
    let plan = planner.plan(&problem(&case, 0.25, 8.0, 0.08)).unwrap();
    assert_eq!(plan.status, PlanStatus::Solved);
    let events = recorder.0.lock().unwrap();
    assert!(events.len() >= 2, "{events:?}");
    let mut last_iterations = 0;
    for (i, e) in events.iter().enumerate() {
        let cl1::plan::PlanEvent::AltroOuterIteration {
            outer,
            iterations,
            violation,
            ..
        } = e
        else {
            panic!("only ALTRO events: {e:?}")
        };
        assert_eq!(*outer, i + 1);
        assert!(*iterations >= last_iterations);
        last_iterations = *iterations;
        if i + 1 == events.len() {
            assert!(*violation <= AltroSettings::default().constraint_tolerance);
            assert_eq!(*iterations, plan.stats.iterations);
        }
    }
}

#[test]
fn without_a_safety_margin_the_motion_between_knots_fails_verification() {
    // Constraints hold at the knots only; the arcs between them cut into the inflated discs
    // by a few millimetres, which the dense check finds.
    let case = forest();
    let planner = AltroPlanner::new(AltroSettings {
        path_cost: 1.0,
        safety_margin: 0.0,
        ..AltroSettings::default()
    })
    .unwrap();
    let plan = planner.plan(&problem(&case, 0.25, 8.0, 0.16)).unwrap();
    assert_eq!(
        plan.status,
        PlanStatus::FailedVerification,
        "{:?}",
        plan.detail
    );
    let v = plan.verification.as_ref().unwrap();
    assert!(
        v.failures
            .iter()
            .all(|f| matches!(f, VerificationFailure::Collision { .. })),
        "{:?}",
        v.failures
    );
    assert!(plan.detail.as_deref().unwrap().contains("collision at t ="));
    assert!(v.min_clearance_minus_rho < case.model.system().vehicle_radius());
    assert!(v.min_clearance_minus_rho > case.model.system().vehicle_radius() - 0.02);
}

#[test]
fn an_iteration_cap_gives_max_iterations_not_solved() {
    let case = forest();
    let planner = AltroPlanner::new(AltroSettings {
        iterations: 3,
        ..AltroSettings::default()
    })
    .unwrap();
    let plan = planner.plan(&problem(&case, 0.25, 8.0, 0.08)).unwrap();
    assert_eq!(plan.status, PlanStatus::MaxIterations);
    assert_eq!(plan.stats.iterations, 3);
    assert!(
        plan.detail.as_deref().unwrap().contains("MaxIterations"),
        "{:?}",
        plan.detail
    );
}

#[test]
fn a_decaying_tube_is_kept_clear_at_each_time() {
    // δ̂(t) from 0.35 m down to 0.15 m over 4 s (theory.md §8.3, the UUB capped by ρ).
    let case = forest();
    let tube = cl1::plan::TubeProfile::Decaying {
        rho: 0.35,
        samples: vec![(0.0, 0.35), (4.0, 0.15)],
    };
    let settings = cl1::plan::ProblemSettings {
        horizon: 8.0,
        time_step: 0.08,
        time_budget: 60.0,
        tube_radius: 0.35,
    };
    let p = cl1::experiment::Experiment::planning_problem(
        &case.exp,
        &case.model,
        tube.clone(),
        &settings,
    )
    .unwrap();
    let plan = altro(&case).plan(&p).unwrap();
    assert_eq!(plan.status, PlanStatus::Solved, "{:?}", plan.detail);
    let system = case.model.system();
    let r_v = system.vehicle_radius();
    let (times, xs) = (plan.trajectory.times(), plan.trajectory.states());
    for (k, t) in times.iter().enumerate() {
        let p = system.position(&xs.column(k).into_owned());
        let c = case.exp.world.clearance(&p);
        assert!(c >= tube.radius_at(*t) + r_v, "knot {k}: clearance {c}");
    }
    // Between the knots too, along what the controller tracks: the model's solution under the
    // held input (anchored at the knots, theory.md §8.5), 40 points per interval, against the
    // world's clearance at each point's own time (an independent check of the inflation).
    let reference = cl1::Trajectory::model_solution(&plan.trajectory, &case.model, 1e-3).unwrap();
    let mut x = nalgebra::DVector::zeros(plan.trajectory.state_dim());
    let mut worst = f64::INFINITY;
    for w in times.windows(2) {
        for j in 0..40 {
            let t = w[0] + (w[1] - w[0]) * j as f64 / 40.0;
            reference.state_at(t, &mut x);
            let c = case.exp.world.clearance(&system.position(&x));
            worst = worst.min(c - tube.radius_at(t) - r_v);
        }
    }
    assert!(
        worst >= -1e-6,
        "between knots: clearance short by {}",
        -worst
    );
}

#[test]
fn the_infeasible_start_from_the_straight_line_also_crosses_the_forest() {
    // The straight line runs through the first disc; the slack controls make it a valid
    // first iterate and are driven to zero (equality constraints s_k = 0).
    let case = forest();
    let planner = AltroPlanner::new(AltroSettings {
        path_cost: 1.0,
        infeasible_start: true,
        ..AltroSettings::default()
    })
    .unwrap();
    let plan = planner.plan(&problem(&case, 0.25, 8.0, 0.08)).unwrap();
    assert_eq!(
        plan.status,
        PlanStatus::Solved,
        "{:?} {:?}",
        plan.detail,
        plan.stats
    );
    let (defect, margin) = recheck(&case, &plan, 0.25);
    assert!(defect < 1e-3, "defect {defect:e} (slack left over)");
    assert!(margin >= 0.0, "margin {margin}");
}
