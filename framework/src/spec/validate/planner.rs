//! `[planner]` against the system and the world: a planner asked to end at rest
//! (`end_at_rest = true`, theory.md §8.4) needs a state at the goal, within the system's state
//! bounds, where the system can rest under an admissible input.

use std::sync::Arc;

use super::{Context, SystemRef};
use crate::error::Result;
use crate::learned::LearnedModel;
use crate::plan::{GoalRegion, Planner, rest_excluded};

/// Refuses `end_at_rest` when the nominal model has no equilibrium at the goal centre within
/// the system's own state and input bounds. The bounds here are those before the tube's
/// tightening and the model is the nominal one (no learned mean yet), so passing is necessary,
/// not sufficient: the planner repeats the check on its own problem and reports a plan that
/// cannot end at rest as infeasible.
pub(super) fn check_planner_rest(
    ctx: &Context<'_>,
    planner: Option<&dyn Planner>,
    system: &SystemRef,
    goal: &GoalRegion,
    start: &nalgebra::DVector<f64>,
) -> Result<()> {
    if !planner.is_some_and(|p| p.end_at_rest()) {
        return Ok(());
    }
    let model = LearnedModel::nominal(Arc::clone(system));
    let (state_bounds, input_bounds) = (system.state_bounds(), system.input_bounds());
    match rest_excluded(&model, goal.position, &state_bounds, &input_bounds, start) {
        None => Ok(()),
        Some(reason) => Err(ctx.err(
            "planner.end_at_rest",
            format!(
                "`{}` cannot end at rest here: {reason}; set `end_at_rest = false` or give the \
                 system bounds that admit rest",
                system.name()
            ),
        )),
    }
}
