//! `cl1 plan WORLD [--rho R] [--data-size N] --out DIR`: plan with the world file's
//! `[planner]` on the learned model `f + Bν` (ν the GP mean of `N` samples of the world's
//! truth; the nominal model without `--data-size`) and write `DIR/plan.csv`,
//! `DIR/plan.json` and `DIR/plan.svg` (and `plan.png`), the directory renamed into place when complete.
//! Exit 0 when the plan is solved (and verified), 1 when it is not (outputs still written).

use std::fmt::Write as _;
use std::path::Path;
use std::process::ExitCode;

use cl1::Error;
use cl1::experiment::{WorldPlan, plan_world};
use cl1::plan::Plan;
use cl1::report::{PositionLabels, WorldFigure, write_dir_atomically};
use cl1::spec::Experiment;

/// Plans and writes the outputs.
pub fn run(
    world: &Path,
    rho: Option<f64>,
    data_size: Option<usize>,
    out: &Path,
) -> cl1::Result<ExitCode> {
    let experiment = super::trust::load_world(world)?;
    experiment.require(cl1::spec::Command::Plan)?;
    cl1::report::output_dir::check_destination(out)?;
    let WorldPlan {
        plan,
        planner,
        rho,
        vehicle_radius,
        summary,
    } = plan_world(&experiment, rho, data_size, "--rho")?;
    write_dir_atomically(out, |dir| {
        write_csv(&dir.join("plan.csv"), &experiment, &plan)?;
        let text = serde_json::to_string_pretty(&summary).expect("a JSON value serialises");
        std::fs::write(dir.join("plan.json"), text + "\n").map_err(|e| Error::io(dir, e))?;
        figure(
            &dir.join("plan.svg"),
            &experiment,
            rho,
            vehicle_radius,
            &plan,
        )?;
        figure(
            &dir.join("plan.png"),
            &experiment,
            rho,
            vehicle_radius,
            &plan,
        )
    })?;
    println!(
        "{}: {} in {:.3} s, cost {:.4}, duration {:.2} s; wrote {}",
        planner,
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

fn figure(
    path: &Path,
    experiment: &Experiment,
    rho: f64,
    vehicle_radius: f64,
    plan: &Plan,
) -> cl1::Result<()> {
    let system = &experiment.system;
    let t = &plan.trajectory;
    let points: Vec<_> = (0..t.len())
        .map(|k| system.position(&t.states().column(k).into_owned()))
        .collect();
    let labels = PositionLabels::of(system.as_ref());
    let unit = match labels.unit() {
        "" => String::new(),
        u => format!(" {u}"),
    };
    let title = format!(
        "{}: {} plan ({}), ρ = {rho}{unit}",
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
    .coordinates(labels)
    .inflated_obstacles(rho + vehicle_radius)
    .planned_path(&points, "planned path");
    if let Some(g) = &plan.graph {
        fig = fig.search_graph(g);
    }
    fig.save(path)
}
