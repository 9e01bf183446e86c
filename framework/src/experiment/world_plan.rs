//! `cl1 plan` as a library call: the world's `[planner]` on the nominal model, or on the
//! learned model `f + Bν` of `N` samples of the world's truth (theory.md §1.2), with a
//! constant tube `ρ`, and the `plan.json` summary of the result. The command line writes it
//! with a CSV and figures; the Python bindings return it with the trajectory as arrays
//! (`World.plan()`).

use std::sync::Arc;

use serde_json::{Value, json};

use super::{Experiment, learn_for_experiment};
use crate::error::{Error, Result};
use crate::learned::LearnedModel;
use crate::plan::{Plan, TubeProfile};

/// A plan of a world and what `plan.json` says of it.
#[derive(Debug)]
pub struct WorldPlan {
    /// The plan (its trajectory holds `x_d`, `u_d`).
    pub plan: Plan,
    /// The planner's name.
    pub planner: String,
    /// The tube radius it was planned with (m).
    pub rho: f64,
    /// The vehicle's radius in the planning problem (m).
    pub vehicle_radius: f64,
    /// The `plan.json` document.
    pub summary: Value,
}

/// Plans `experiment` with its `[planner]` and a constant tube of radius `rho` (default: the
/// planner's `tube_radius`) on the nominal model, or with `data_size = Some(N)`, `N > 0`, on
/// the GP mean of `N` samples of the truth. A bad `rho` is an [`Error::InvalidSetting`]
/// called `rho_name`. The caller checks first that the file can feed the command
/// (`Experiment::require(Command::Plan)` in `cl1::spec`).
pub fn plan_world(
    experiment: &Experiment,
    rho: Option<f64>,
    data_size: Option<usize>,
    rho_name: &str,
) -> Result<WorldPlan> {
    let planner = experiment.planner.as_ref().ok_or_else(|| {
        Error::setting(
            "planner",
            format!(
                "{} has no [planner] section to plan with",
                experiment.file.display()
            ),
        )
    })?;
    let settings = planner.problem_settings().cloned().unwrap_or_default();
    let rho = rho.unwrap_or(settings.tube_radius);
    if !(rho.is_finite() && rho >= 0.0) {
        return Err(Error::setting(
            rho_name,
            format!("expected a radius ≥ 0 (m), got {rho}"),
        ));
    }
    let model = match data_size {
        Some(n) if n > 0 => {
            let gp = learn_for_experiment(experiment, n)?;
            LearnedModel::with_mean(Arc::clone(&experiment.system), Arc::new(gp))
        }
        _ => LearnedModel::nominal(Arc::clone(&experiment.system)),
    };
    let problem = experiment.planning_problem(&model, TubeProfile::Constant(rho), &settings)?;
    let plan = planner.plan(&problem)?;
    let vehicle_radius = problem.vehicle_radius;
    let position = experiment.system.position_coordinates();
    let v = plan.verification.as_ref();
    let summary = json!({
        "world": experiment.name,
        "planner": planner.name(),
        "status": plan.status,
        "cost": finite(plan.stats.cost),
        "duration": plan.trajectory.duration(),
        "path_length": plan.trajectory.path_length(position),
        "min_clearance_minus_rho": v.map(|v| finite(v.min_clearance_minus_rho)),
        "iterations": plan.stats.iterations,
        "time": plan.stats.solve_time,
        "rho": rho,
        "data_size": data_size.unwrap_or(0),
        "vehicle_radius": vehicle_radius,
        "constraint_violation": finite(plan.stats.constraint_violation),
        "max_dynamics_defect": v.map(|v| v.max_defect),
        "verification_failures": v.map(|v| v.failures.clone()).unwrap_or_default(),
        "detail": plan.detail,
        "knots": plan.trajectory.len(),
    });
    drop(problem);
    Ok(WorldPlan {
        plan,
        planner: planner.name().to_string(),
        rho,
        vehicle_radius,
        summary,
    })
}

/// `None` (JSON null) for a non-finite number.
fn finite(x: f64) -> Option<f64> {
    x.is_finite().then_some(x)
}
