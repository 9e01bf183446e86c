//! Issue #29, deliverable 1 and test 6(b): the reference between knots is a solution of the
//! planner's model (theory.md §8.5). On the shipped Dubins car with a learned mean and a short
//! hand-made plan (irregular knots, a switching input, the heading crossing ±π), the dense
//! reference matches an independent RK4 of `ẋ = f̄(x) + B u_d` under the held input to 10⁻⁶
//! between the knots, its rate is the model's, the input is the plan's, and `state_at` does
//! not allocate. The ignored test prints the gap before and after on both shipped worlds.

use std::sync::Arc;

use cl1::reference_flow::reference_step;
use cl1::{ControlAffineSystem, LearnedModel, MatchedMean, Trajectory};
use cl1_systems::{DubinsCar, DubinsCarParams};
use nalgebra::{DMatrix, DVector};

mod alloc_common;

use alloc_common::allocations_in;

/// A learned mean `ν(x) = (0.4 sin θ, −0.3(v − 1.5))`, so that `f̄ = f + Bν` is not the
/// nominal model.
#[derive(Debug)]
struct Mean;

impl MatchedMean for Mean {
    fn state_dim(&self) -> usize {
        4
    }
    fn input_dim(&self) -> usize {
        2
    }
    fn mean(&self, x: &DVector<f64>, out: &mut DVector<f64>) {
        out[0] = 0.4 * x[2].sin();
        out[1] = -0.3 * (x[3] - 1.5);
    }
    fn mean_jacobian(&self, x: &DVector<f64>, out: &mut DMatrix<f64>) {
        out.fill(0.0);
        out[(0, 2)] = 0.4 * x[2].cos();
        out[(1, 3)] = -0.3;
    }
}

fn car_model() -> LearnedModel {
    let car: Arc<dyn ControlAffineSystem> =
        Arc::new(DubinsCar::new(DubinsCarParams::default()).unwrap());
    LearnedModel::with_mean(car, Arc::new(Mean))
}

/// `F(x, u) = f(x) + B(u + ν(x))` of the car, written out independently of the library.
fn car_rate(x: &[f64; 4], u: &[f64; 2]) -> [f64; 4] {
    let omega = u[0] + 0.4 * x[2].sin();
    let accel = u[1] - 0.3 * (x[3] - 1.5);
    [x[3] * x[2].cos(), x[3] * x[2].sin(), omega, accel]
}

/// One classical RK4 step of `car_rate` (independent of `cl1::numerics::Rk4`).
fn rk4(x: &[f64; 4], u: &[f64; 2], h: f64) -> [f64; 4] {
    let add = |a: &[f64; 4], k: &[f64; 4], s: f64| std::array::from_fn(|i| a[i] + s * k[i]);
    let k1 = car_rate(x, u);
    let k2 = car_rate(&add(x, &k1, h / 2.0), u);
    let k3 = car_rate(&add(x, &k2, h / 2.0), u);
    let k4 = car_rate(&add(x, &k3, h), u);
    std::array::from_fn(|i| x[i] + h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]))
}

/// A plan as a planner makes one: irregular knots (the forest's 0.08 s among them), turn rates
/// up to the forest's 3.6 rad/s switching sign, accelerations, the heading starting near π so
/// that it crosses ±π; knot states from one coarse RK4 step per interval.
fn car_plan() -> Trajectory {
    let times = [0.0, 0.08, 0.13, 0.23, 0.31, 0.39, 0.5];
    let inputs = [
        [3.6, 0.5],
        [-2.0, -1.0],
        [1.0, 0.0],
        [-3.6, 2.0],
        [2.5, -2.0],
        [0.5, 0.3],
        [0.0, 0.0],
    ];
    let mut x = [0.3, -0.2, 3.0, 1.6];
    let mut states = vec![x];
    for k in 0..times.len() - 1 {
        x = rk4(&x, &inputs[k], times[k + 1] - times[k]);
        states.push(x);
    }
    let states: Vec<f64> = states.iter().flatten().copied().collect();
    let inputs: Vec<f64> = inputs.iter().flatten().copied().collect();
    Trajectory::new(
        times.to_vec(),
        DMatrix::from_column_slice(4, times.len(), &states),
        DMatrix::from_column_slice(2, times.len(), &inputs),
        vec![2],
    )
    .unwrap()
}

/// `‖a − b‖` with the heading's difference wrapped.
fn distance(a: &[f64], b: &[f64]) -> f64 {
    (0..4)
        .map(|i| {
            let d = a[i] - b[i];
            let d = if i == 2 {
                cl1::numerics::wrap_angle(d)
            } else {
                d
            };
            d * d
        })
        .sum::<f64>()
        .sqrt()
}

/// Against a fine RK4 (`fine` steps per plan interval) restarted at every plan knot: the
/// largest distance to `reference` and the largest gap between the reference's rate and the
/// model's rate at the reference's state, both over the fine grid outside the last `window`
/// seconds of each plan interval (where an anchored reference bends onto the next knot);
/// the largest distance inside those windows; and the largest knot defect (the fine
/// solution's end against the plan's next knot).
fn gap_to_fine_rk4(
    plan: &Trajectory,
    reference: &Trajectory,
    fine: usize,
    window: f64,
) -> (f64, f64, f64, f64) {
    let model = car_model();
    let (mut b, mut nu, mut f) = (DMatrix::zeros(4, 2), DVector::zeros(2), DVector::zeros(4));
    let (mut xd, mut rate, mut u) = (DVector::zeros(4), DVector::zeros(4), DVector::zeros(2));
    let (mut state_gap, mut rate_gap, mut bend_gap, mut defect) = (0.0f64, 0.0f64, 0.0f64, 0.0f64);
    let times = plan.times();
    for k in 0..plan.len() - 1 {
        let mut x: [f64; 4] = std::array::from_fn(|i| plan.states()[(i, k)]);
        let uk = [plan.inputs()[(0, k)], plan.inputs()[(1, k)]];
        let h = (times[k + 1] - times[k]) / fine as f64;
        for i in 0..fine {
            let t = times[k] + i as f64 * h;
            reference.state_at(t, &mut xd);
            reference.rate_at(t, &mut rate);
            reference.input_at(t, &mut u);
            assert_eq!(u.as_slice(), &uk, "the held input at t = {t}");
            model.dynamics(&xd, &u, &mut b, &mut nu, &mut f);
            if t < times[k + 1] - window - 1e-12 {
                state_gap = state_gap.max(distance(xd.as_slice(), &x));
                rate_gap = rate_gap.max((&rate - &f).norm());
            } else {
                bend_gap = bend_gap.max(distance(xd.as_slice(), &x));
            }
            x = rk4(&x, &uk, h);
        }
        let next: Vec<f64> = plan.states().column(k + 1).iter().copied().collect();
        defect = f64::max(defect, distance(&x, &next));
    }
    (state_gap, rate_gap, bend_gap, defect)
}

#[test]
fn the_reference_between_knots_matches_an_independent_rk4_of_the_model() {
    let plan = car_plan();
    let model = car_model();
    for (max_step, rate_tolerance) in [(reference_step(1e-3), 1e-6), (0.01, 1e-5)] {
        let reference = Trajectory::model_solution(&plan, &model, max_step).unwrap();
        let (state_gap, rate_gap, _, defect) = gap_to_fine_rk4(&plan, &reference, 400, 0.0);
        // The anchored reference is the solution from each knot plus s·d_k: within the defect
        // of it, and its rate within d_k/Δt_k (+ the Lipschitz part) of the model's.
        assert!(
            state_gap <= defect + 1e-9,
            "max_step {max_step}: the reference is {state_gap:e} from the model's solution"
        );
        let shortest = plan
            .times()
            .windows(2)
            .map(|w| w[1] - w[0])
            .fold(1.0, f64::min);
        assert!(
            rate_gap <= rate_tolerance + 2.0 * defect / shortest,
            "max_step {max_step}: rate_at is {rate_gap:e} from f̄(x_d) + B u_d"
        );
        // The defect the flow reports is the fine solution's, to the RK4 error (the coarse
        // RK4 knots of this plan are 4·10⁻⁷ from the model's solution).
        let (_, reported) =
            cl1::reference_flow::ReferenceFlow::solve_anchored(&plan, &model, max_step).unwrap();
        assert!(
            (reported - defect).abs() <= 1e-8 && defect > 1e-8,
            "{reported:e} vs {defect:e}"
        );
        let flow = reference.flow().unwrap();
        assert!(flow.max_interval() <= max_step * (1.0 + 1e-12));
        assert!(
            plan.times()
                .iter()
                .all(|t| flow.times().binary_search_by(|s| s.total_cmp(t)).is_ok()),
            "every plan knot is a dense knot"
        );
    }
    // The oracle can fail: the linear interpolation of the same plan is far from the model.
    let (linear_gap, linear_rate_gap, _, _) = gap_to_fine_rk4(&plan, &plan, 400, 0.0);
    assert!(
        linear_gap > 1e-4 && linear_rate_gap > 0.1,
        "{linear_gap:e} {linear_rate_gap:e}"
    );
}

#[test]
fn the_reference_is_continuous_at_the_knots_and_keeps_the_plans_knots() {
    let plan = car_plan();
    let reference = Trajectory::model_solution(&plan, &car_model(), 1e-3).unwrap();
    assert_eq!(reference.times(), plan.times());
    assert_eq!(reference.states(), plan.states());
    assert_eq!(reference.inputs(), plan.inputs());
    let (mut before, mut after) = (DVector::zeros(4), DVector::zeros(4));
    for &t in &plan.times()[1..plan.len() - 1] {
        reference.state_at(t - 1e-9, &mut before);
        reference.state_at(t, &mut after);
        assert!(
            distance(before.as_slice(), after.as_slice()) < 1e-8,
            "a jump at {t}"
        );
    }
    // Held past the ends: the first knot before, the solution's last state after, rate zero.
    reference.state_at(-1.0, &mut before);
    assert_eq!(before, plan.states().column(0).into_owned());
    reference.state_at(plan.end_time(), &mut before);
    reference.state_at(plan.end_time() + 5.0, &mut after);
    assert_eq!(before, after);
    reference.rate_at(plan.end_time() + 5.0, &mut after);
    assert_eq!(after, DVector::zeros(4));
    // The heading is wrapped on output although the solution crosses ±π.
    let mut x = DVector::zeros(4);
    for j in 0..=500 {
        reference.state_at(j as f64 * 1e-3, &mut x);
        assert!(x[2] > -std::f64::consts::PI && x[2] <= std::f64::consts::PI);
    }
    assert!(reference.flow().unwrap().states().row(2).max() > std::f64::consts::PI);
}

#[test]
fn state_at_and_rate_at_do_not_allocate() {
    let reference = Trajectory::model_solution(&car_plan(), &car_model(), 1e-3).unwrap();
    let mut x = DVector::zeros(4);
    let n = allocations_in(|| {
        for j in 0..2000 {
            let t = -0.1 + j as f64 * 3.7e-4;
            reference.state_at(t, &mut x);
            reference.rate_at(t, &mut x);
        }
    });
    assert_eq!(n, 0);
}

#[test]
fn plan_files_stay_plain_and_a_dense_reference_round_trips() {
    let plan = car_plan();
    let text = serde_json::to_string(&plan).unwrap();
    assert!(!text.contains("flow"), "a plain plan's file has no flow");
    let back: Trajectory = serde_json::from_str(&text).unwrap();
    assert_eq!(back, plan);
    let reference = Trajectory::model_solution(&plan, &car_model(), 0.02).unwrap();
    let text = serde_json::to_string(&reference).unwrap();
    let back: Trajectory = serde_json::from_str(&text).unwrap();
    assert_eq!(back, reference);
    // A flow that no longer matches its knots is refused when read, not a panic later.
    let mut value: serde_json::Value = serde_json::from_str(&text).unwrap();
    value["flow"]["times"][1] = serde_json::json!(-1.0);
    assert!(serde_json::from_value::<Trajectory>(value).is_err());
    let mut value: serde_json::Value = serde_json::from_str(&text).unwrap();
    value["times"][1] = serde_json::json!(0.081);
    assert!(serde_json::from_value::<Trajectory>(value).is_err());
}

#[test]
fn bad_inputs_are_errors() {
    let plan = car_plan();
    let model = car_model();
    for step in [0.0, -1e-3, f64::NAN, f64::INFINITY, 1e-12] {
        assert!(
            Trajectory::model_solution(&plan, &model, step).is_err(),
            "{step}"
        );
    }
    let other = Trajectory::new(
        vec![0.0, 1.0],
        DMatrix::zeros(3, 2),
        DMatrix::zeros(2, 2),
        vec![],
    )
    .unwrap();
    assert!(Trajectory::model_solution(&other, &model, 1e-3).is_err());
    // A model that leaves the finite numbers under the plan's input.
    let wild = Trajectory::new(
        vec![0.0, 2.0],
        DMatrix::from_column_slice(4, 2, &[0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0]),
        DMatrix::from_column_slice(2, 2, &[0.0, f64::MAX, 0.0, 0.0]),
        vec![2],
    )
    .unwrap();
    assert!(Trajectory::model_solution(&wild, &model, 1e-3).is_err());
}

/// The largest `‖a − b‖` (angles wrapped) and its position part.
fn gap(system: &dyn ControlAffineSystem, a: &DVector<f64>, b: &DVector<f64>) -> (f64, f64) {
    let mut d = a - b;
    cl1::numerics::wrap_angles(&mut d, system.angle_coordinates());
    let [px, py] = system.position_coordinates();
    (d.norm(), d[px].hypot(d[py]))
}

/// Issue #29's figures for one plan on its model, as `(name, value)` rows (see the test).
fn reference_gaps(plan: &Trajectory, model: &LearnedModel, period: f64) -> Vec<(String, f64)> {
    use cl1::numerics::Rk4;
    let system = model.system().as_ref();
    let (n, m) = (plan.state_dim(), plan.input_dim());
    let (mut b, mut nu) = (DMatrix::zeros(n, m), DVector::zeros(m));
    let mut rate = |x: &DVector<f64>, u: &DVector<f64>, out: &mut DVector<f64>| {
        model.dynamics(x, u, &mut b, &mut nu, out)
    };
    let reference = Trajectory::model_solution(plan, model, reference_step(period)).unwrap();
    let (mut rk, mut u, mut f) = (Rk4::new(n), DVector::zeros(m), DVector::zeros(n));
    let (mut xl, mut xd, mut slope, mut xdot) = (
        DVector::zeros(n),
        DVector::zeros(n),
        DVector::zeros(n),
        DVector::zeros(n),
    );
    let mut fig = [0.0f64; 9];
    let mut fine = plan.states().column(0).into_owned();
    let times = plan.times();
    for k in 0..plan.len() - 1 {
        u.copy_from(&plan.inputs().column(k));
        plan.rate_at(times[k], &mut slope);
        // Before: the model's solution from the knot vs the straight chord, 400 sub-steps.
        let mut x = plan.states().column(k).into_owned();
        let steps = 400;
        let h = (times[k + 1] - times[k]) / steps as f64;
        for i in 0..=steps {
            let t = times[k] + i as f64 * h;
            plan.state_at(t, &mut xl);
            if i == steps {
                xl.copy_from(&plan.states().column(k + 1));
            }
            let (e, p) = gap(system, &xl, &x);
            fig[0] = fig[0].max(e);
            fig[1] = fig[1].max(p);
            rate(&xl, &u, &mut f);
            let v = (&f - &slope).norm();
            fig[2] = fig[2].max(v);
            if i == 0 || i == steps {
                fig[3] = fig[3].max(v);
            }
            // After: the dense reference vs a continuous fine RK4 from x_0 (h/400 ≪ period).
            if i < steps {
                reference.state_at(t, &mut xd);
                fig[4] = fig[4].max(gap(system, &xd, &fine).0);
                fig[5] = fig[5].max(gap(system, &xd, &fine).1);
                reference.rate_at(t, &mut xdot);
                rate(&xd, &u, &mut f);
                fig[6] = fig[6].max((&xdot - &f).norm());
                rk.step(&mut x, h, |x, out| rate(x, &u, out));
                rk.step(&mut fine, h, |x, out| rate(x, &u, out));
            }
        }
        // The planner's own discretisation error: the solution at the knot vs its knot state.
        reference.state_at(times[k + 1], &mut xd);
        let (e, p) = gap(system, &xd, &plan.states().column(k + 1).into_owned());
        fig[7] = fig[7].max(e);
        fig[8] = fig[8].max(p);
    }
    let names = [
        "before: chord error max ‖x_lin − x_model‖ (from each knot)",
        "before: chord error, position",
        "before: velocity mismatch max ‖f̄(x_lin) + B u_d − slope‖",
        "before: velocity mismatch at the knots",
        "after: max ‖x_d − fine RK4‖ (one solution from x_0: drift, not error)",
        "after: the same, position",
        "after: max ‖rate_at − (f̄(x_d) + B u_d)‖",
        "after: max over knots ‖x_d(t_k) − x_k‖ (planner's discretisation)",
        "after: the same, position",
    ];
    let flow = reference.flow().unwrap();
    let mut rows: Vec<(String, f64)> = names.iter().map(|s| s.to_string()).zip(fig).collect();
    let (_, defect) =
        cl1::reference_flow::ReferenceFlow::solve_anchored(plan, model, reference_step(period))
            .unwrap();
    rows.push((
        "after: largest knot defect the anchoring absorbs".into(),
        defect,
    ));
    rows.push(("plan knots".into(), plan.len() as f64));
    rows.push(("dense knots".into(), flow.len() as f64));
    rows.push(("plan duration (s)".into(), plan.duration()));
    rows
}

/// Issue #29, deliverable 1's measurement: the gap before and after on both shipped worlds,
/// for every solved plan of every mode (printed; run with `--ignored --nocapture`).
#[test]
#[ignore = "learns, certifies and plans both shipped worlds (minutes): prints the figures"]
fn shipped_worlds_reference_gap() {
    use cl1::certify::PlanBounds;
    use cl1::experiment::{ConvergenceRule, Experiment, Silent, certify_and_plan, learn};
    let _ = cl1_systems::link();
    for world in ["dubins_forest", "quadrotor_bugtrap"] {
        let path = format!("{}/../worlds/{world}.toml", env!("CARGO_MANIFEST_DIR"));
        let experiment = Experiment::load(&path).unwrap();
        let period = experiment
            .controller
            .as_ref()
            .map_or(1e-3, |c| c.control_period);
        let mut timings = Vec::new();
        let learned = learn(&experiment, &Silent, &mut timings).unwrap();
        let planned = certify_and_plan(
            &experiment,
            &learned,
            ConvergenceRule::default(),
            &Silent,
            &mut timings,
        )
        .unwrap();
        let inputs = experiment
            .learning
            .as_ref()
            .map_or_else(Vec::new, |l| l.inputs.clone());
        for p in planned.modes.iter().filter(|p| p.plan.status.is_solved()) {
            println!(
                "\n{world} {} N={} (T = {period} s)",
                p.mode.as_str(),
                p.data_size
            );
            for (name, value) in reference_gaps(&p.plan.trajectory, &p.model, period) {
                println!("  {name:<70} {value:.3e}");
            }
            let reference =
                Trajectory::model_solution(&p.plan.trajectory, &p.model, period).unwrap();
            let of_plan = PlanBounds::of(&p.plan.trajectory, &p.model, &inputs);
            let of_dense = PlanBounds::of(&reference.dense_knots().unwrap(), &p.model, &inputs);
            println!(
                "  Δ_ẋ_d plan {:?} dense {:?} assumed {:?}; within: plan {} dense {}",
                of_plan.input_rate,
                of_dense.input_rate,
                planned.certified.assumed.input_rate,
                of_plan.within(&planned.certified.assumed),
                of_dense.within(&planned.certified.assumed)
            );
        }
    }
}
