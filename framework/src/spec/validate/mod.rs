//! Semantic checks of a parsed world file, one file per section: dimensions against the
//! system, positive sizes, start and goal inside the bounds and outside the obstacles,
//! consistent modes and rates. Every numeric range is a [`ranges::Range`]; each failure names
//! its field, and the [`Context`] turns the field into a line and column.

mod controller;
mod experiment;
mod learning;
mod metric;
mod planner;
mod ranges;
mod world;

use std::path::Path;

use super::locate::Locator;
use super::schema::WorldFile;
use crate::error::{Error, Result};
use crate::experiment::Experiment;
use crate::limits;
use crate::plugin::PluginSet;
use crate::system::{ControlAffineSystem, Uncertainty};

type SystemRef = std::sync::Arc<dyn ControlAffineSystem>;
type TruthRef = std::sync::Arc<dyn Uncertainty>;

/// The file being checked, its spans, and its `[[plugins]]` (admitted and bound before
/// validation: spec/trust.rs).
pub(super) struct Context<'a> {
    pub path: &'a Path,
    pub locator: &'a Locator<'a>,
    pub plugins: &'a PluginSet,
}

impl Context<'_> {
    /// An error at `field`.
    fn err(&self, field: &str, message: impl Into<String>) -> Error {
        super::locate::error_at(self.path, self.locator, field, message)
    }

    /// Re-anchors a component's [`Error::InvalidSetting`] under `section`.
    fn within(&self, section: &str, e: Error) -> Error {
        match e {
            Error::InvalidSetting { name, reason } => {
                self.err(&format!("{section}.{name}"), reason)
            }
            Error::Spec(s) => Error::Spec(s),
            other => self.err(section, other.to_string()),
        }
    }
}

/// A finite number no larger in magnitude than [`limits::MAX_MAGNITUDE`].
pub(super) fn within_magnitude(x: f64) -> bool {
    x.is_finite() && x.abs() <= limits::MAX_MAGNITUDE
}

/// The system and the truth, the truth checked to map the system's states to its inputs.
fn check_system(ctx: &Context<'_>, file: &WorldFile) -> Result<(SystemRef, Option<TruthRef>)> {
    let system = crate::spec::build_system(file.system.as_ref(), ctx.plugins)
        .map_err(|e| ctx.within("system", e))?;
    let (n, m) = (system.state_dim(), system.input_dim());
    let truth = match &file.truth {
        Some(t) => {
            let h = crate::spec::build_uncertainty(t.as_ref(), ctx.plugins, system.as_ref())
                .map_err(|e| ctx.within("truth", e))?;
            if h.state_dim() != n || h.input_dim() != m {
                return Err(ctx.err(
                    "truth.type",
                    format!(
                        "`{}` maps ℝ^{} → ℝ^{}, but `{}` needs h: ℝ^{n} → ℝ^{m}",
                        h.name(),
                        h.state_dim(),
                        h.input_dim(),
                        system.name()
                    ),
                ));
            }
            Some(h)
        }
        None => None,
    };
    Ok((system, truth))
}

/// Checks everything and builds the [`Experiment`].
pub(super) fn check(file: WorldFile, ctx: &Context<'_>, file_hash: String) -> Result<Experiment> {
    if let Err(why) = crate::report::output_dir::check_name(&file.name) {
        return Err(ctx.err("name", why));
    }
    let lim = file.limits;
    if let Some((key, value)) = lim.first_invalid() {
        return Err(ctx.err(
            &format!("limits.{key}"),
            format!("expected a positive number, got {value}"),
        ));
    }
    let (system, truth) = check_system(ctx, &file)?;
    let w = world::check_world(ctx, &file.world, system.as_ref(), &lim)?;
    let metric = match &file.metric {
        None => None,
        Some(ms) => Some(metric::check_metric(ctx, ms, system.as_ref())?),
    };
    let learning = match &file.learning {
        None => None,
        Some(l) => Some(learning::check_learning(
            ctx,
            l,
            system.as_ref(),
            &lim,
            file.seed,
        )?),
    };
    let sim = &file.simulation;
    controller::check_simulation(ctx, sim)?;
    let controller = match &file.controller {
        None => None,
        Some(c) => Some(controller::check_controller(ctx, c, sim)?),
    };
    let certificate = file.certificate;
    experiment::check_certificate(ctx, &certificate, w.diagonal)?;
    let planner = match &file.planner {
        None => None,
        Some(p) => Some(
            crate::spec::build_planner(p.as_ref(), ctx.plugins)
                .map_err(|e| ctx.within("planner", e))?,
        ),
    };
    experiment::check_planner_tube(ctx, planner.as_deref(), w.diagonal, system.as_ref())?;
    planner::check_planner_rest(ctx, planner.as_deref(), &system, &w.goal, &w.start)?;
    let monte_carlo = experiment::check_experiment(ctx, &file, system.as_ref(), w.diagonal)?;
    experiment::check_modes(
        ctx,
        &monte_carlo.modes,
        learning.as_ref(),
        controller.as_ref(),
    )?;

    let experiment = Experiment {
        name: file.name.clone(),
        description: file.description.clone(),
        file: ctx.path.to_path_buf(),
        file_hash,
        seed: file.seed,
        system,
        truth,
        world: w.world,
        start: w.start,
        goal: w.goal,
        metric,
        learning,
        controller,
        certificate,
        planner,
        simulation: file.simulation.clone(),
        monte_carlo,
        limits: lim,
    };
    if let Some((field, reason)) = experiment.work_estimate().first_excess(&lim) {
        return Err(ctx.err(field, reason));
    }
    Ok(experiment)
}
