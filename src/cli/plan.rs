//! `cl1 plan WORLD [--rho R] [--data-size N] --out DIR`: plan with the world file's
//! `[planner]` on the learned model `f + Bν` (ν the GP mean of `N` samples of the world's
//! truth; the nominal model without `--data-size`) and write `DIR/plan.csv`,
//! `DIR/plan.json` and `DIR/plan.svg` (and `plan.png`), the directory renamed into place when complete.
//! Exit 0 when the plan is solved (and verified), 1 when it is not (outputs still written).

use std::fmt::Write as _;
use std::path::Path;
use std::process::ExitCode;
use std::sync::Arc;

use cl1::plan::{Plan, PlanningProblem, TubeProfile};
use cl1::report::{WorldFigure, write_dir_atomically};
use cl1::spec::Experiment;
use cl1::{Error, LearnedModel};

/// Plans and writes the outputs.
pub fn run(
    world: &Path,
    rho: Option<f64>,
    data_size: Option<usize>,
    out: &Path,
) -> cl1::Result<ExitCode> {
    let experiment = super::trust::load_world(world)?;
    experiment.require(cl1::spec::Command::Plan)?;
    let planner = experiment.planner.as_ref().ok_or_else(|| {
        Error::setting(
            "planner",
            format!("{} has no [planner] section to plan with", world.display()),
        )
    })?;
    let settings = planner.problem_settings().cloned().unwrap_or_default();
    let rho = rho.unwrap_or(settings.tube_radius);
    if !(rho.is_finite() && rho >= 0.0) {
        return Err(Error::setting(
            "--rho",
            format!("expected a radius ≥ 0 (m), got {rho}"),
        ));
    }
    let model = match data_size {
        // The learned mean of N samples of the world's truth (theory.md §1.2: plan with f + Bν).
        Some(n) if n > 0 => {
            let gp = cl1::experiment::learn_for_experiment(&experiment, n)?;
            LearnedModel::with_mean(Arc::clone(&experiment.system), Arc::new(gp))
        }
        _ => LearnedModel::nominal(Arc::clone(&experiment.system)),
    };
    let problem = cl1::experiment::Experiment::planning_problem(
        &experiment,
        &model,
        TubeProfile::Constant(rho),
        &settings,
    )?;
    let plan = planner.plan(&problem)?;
    write_dir_atomically(out, |dir| {
        write_csv(&dir.join("plan.csv"), &experiment, &plan)?;
        let json = summary(data_size, &experiment, planner.name(), rho, &problem, &plan);
        let text = serde_json::to_string_pretty(&json).expect("a JSON value serialises");
        std::fs::write(dir.join("plan.json"), text + "\n").map_err(|e| Error::io(dir, e))?;
        figure(&dir.join("plan.svg"), &experiment, rho, &problem, &plan)?;
        figure(&dir.join("plan.png"), &experiment, rho, &problem, &plan)
    })?;
    println!(
        "{}: {} in {:.3} s, cost {:.4}, duration {:.2} s; wrote {}",
        planner.name(),
        plan.status.as_str(),
        plan.stats.solve_time,
        plan.stats.cost,
        plan.trajectory.duration(),
        out.display()
    );
    if let Some(d) = &plan.detail {
        println!("  {d}");
    }
    Ok(if plan.status.is_solved() {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(1)
    })
}

fn write_csv(path: &Path, experiment: &Experiment, plan: &Plan) -> cl1::Result<()> {
    let (n, m) = (experiment.system.state_dim(), experiment.system.input_dim());
    let t = &plan.trajectory;
    let mut s = String::from("t");
    (0..n).for_each(|i| write!(s, ",x_{i}").expect("writing to a String"));
    (0..m).for_each(|i| write!(s, ",u_{i}").expect("writing to a String"));
    s.push('\n');
    for (k, time) in t.times().iter().enumerate() {
        write!(s, "{time}").expect("writing to a String");
        t.states()
            .column(k)
            .iter()
            .chain(t.inputs().column(k).iter())
            .for_each(|v| {
                write!(s, ",{v}").expect("writing to a String");
            });
        s.push('\n');
    }
    std::fs::write(path, s).map_err(|e| Error::io(path, e))
}

fn summary(
    data_size: Option<usize>,
    experiment: &Experiment,
    planner: &str,
    rho: f64,
    problem: &PlanningProblem<'_>,
    plan: &Plan,
) -> serde_json::Value {
    let position = experiment.system.position_coordinates();
    let v = plan.verification.as_ref();
    serde_json::json!({
        "world": experiment.name,
        "planner": planner,
        "status": plan.status,
        "cost": finite(plan.stats.cost),
        "duration": plan.trajectory.duration(),
        "path_length": plan.trajectory.path_length(position),
        "min_clearance_minus_rho": v.map(|v| finite(v.min_clearance_minus_rho)),
        "iterations": plan.stats.iterations,
        "time": plan.stats.solve_time,
        "rho": rho,
        "data_size": data_size.unwrap_or(0),
        "vehicle_radius": problem.vehicle_radius,
        "constraint_violation": finite(plan.stats.constraint_violation),
        "max_dynamics_defect": v.map(|v| v.max_defect),
        "verification_failures": v.map(|v| v.failures.clone()).unwrap_or_default(),
        "detail": plan.detail,
        "knots": plan.trajectory.len(),
    })
}

/// `None` (JSON null) for a non-finite number.
fn finite(x: f64) -> Option<f64> {
    x.is_finite().then_some(x)
}

fn figure(
    path: &Path,
    experiment: &Experiment,
    rho: f64,
    problem: &PlanningProblem<'_>,
    plan: &Plan,
) -> cl1::Result<()> {
    let system = &experiment.system;
    let t = &plan.trajectory;
    let points: Vec<_> = (0..t.len())
        .map(|k| system.position(&t.states().column(k).into_owned()))
        .collect();
    let title = format!(
        "{}: {} plan ({}), ρ = {rho} m",
        experiment.name,
        experiment.planner.as_ref().map_or("?", |p| p.name()),
        plan.status.as_str()
    );
    let mut fig = WorldFigure::new(
        &experiment.world,
        experiment.start_position(),
        experiment.goal,
        title,
    )
    .inflated_obstacles(rho + problem.vehicle_radius)
    .planned_path(&points, "planned path");
    if let Some(g) = &plan.graph {
        fig = fig.search_graph(g);
    }
    fig.save(path)
}
