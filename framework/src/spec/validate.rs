//! Semantic checks of a parsed world file: dimensions against the system, positive sizes,
//! start and goal inside the bounds and outside the obstacles, consistent modes and rates.
//! Each failure names its field; the [`Context`] turns the field into a line and column.

use std::collections::BTreeSet;
use std::path::Path;

use nalgebra::{DMatrix, DVector, Point2};

use super::locate::Locator;
use super::schema::WorldFile;
use crate::ccm::MetricSource;
use crate::error::{Error, Result};
use crate::experiment::{Experiment, Mode, MonteCarlo};
use crate::gp::LearningSettings;
use crate::l1::{AdaptationLaw, ControllerSettings};
use crate::limits::{self, num};
use crate::plan::GoalRegion;
use crate::plugin::PluginSet;
use crate::sim::SimSettings;
use crate::system::ControlAffineSystem;
use crate::world::World;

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
fn within_magnitude(x: f64) -> bool {
    x.is_finite() && x.abs() <= limits::MAX_MAGNITUDE
}

fn finite(v: &[f64]) -> bool {
    v.iter().all(|x| x.is_finite())
}

fn fmt_point(p: &Point2<f64>) -> String {
    format!("({}, {})", p.x, p.y)
}

/// Checks everything and builds the [`Experiment`].
pub(super) fn check(file: WorldFile, ctx: &Context<'_>, file_hash: String) -> Result<Experiment> {
    if file.name.trim().is_empty() {
        return Err(ctx.err("name", "expected a non-empty experiment name"));
    }
    let lim = file.limits;
    if let Some((key, value)) = lim.first_invalid() {
        return Err(ctx.err(
            &format!("limits.{key}"),
            format!("expected a positive number, got {value}"),
        ));
    }
    let plugins = ctx.plugins.clone();
    let system =
        super::build_system(file.system.as_ref(), &plugins).map_err(|e| ctx.within("system", e))?;
    let (n, m) = (system.state_dim(), system.input_dim());
    let truth = match &file.truth {
        Some(t) => {
            let h = super::build_uncertainty(t.as_ref(), &plugins, system.as_ref())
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

    let w = &file.world;
    if w.obstacles.len() > lim.max_obstacles {
        return Err(ctx.err(
            "world.obstacles",
            format!(
                "expected at most {} obstacles, got {} ({})",
                lim.max_obstacles,
                w.obstacles.len(),
                limits::Limits::raise_hint("max_obstacles")
            ),
        ));
    }
    for (corner, v) in [("min", w.bounds.min), ("max", w.bounds.max)] {
        if let Some(x) = v.iter().find(|x| !within_magnitude(**x)) {
            return Err(ctx.err(
                &format!("world.bounds.{corner}"),
                format!(
                    "expected coordinates of magnitude ≤ {} m, got {}",
                    num(limits::MAX_MAGNITUDE),
                    num(*x)
                ),
            ));
        }
    }
    let world = World::new(w.bounds, w.obstacles.clone()).map_err(|e| ctx.within("world", e))?;
    let start = check_start(ctx, system.as_ref(), &world, &w.start)?;
    let goal = check_goal(ctx, &world, &w.goal.position, w.goal.radius)?;

    let (lo, hi) = (world.bounds().min, world.bounds().max);
    let diagonal = (hi[0] - lo[0]).hypot(hi[1] - lo[1]);

    let metric = match &file.metric {
        None => None,
        Some(ms) => Some(match (&ms.synthesize, &ms.file) {
            (Some(s), None) => {
                if !(s.lambda.is_finite() && s.lambda > 0.0 && s.lambda <= limits::MAX_MAGNITUDE) {
                    return Err(ctx.err(
                        "metric.synthesize.lambda",
                        format!(
                            "expected a positive contraction rate ≤ {}, got {}",
                            num(limits::MAX_MAGNITUDE),
                            num(s.lambda)
                        ),
                    ));
                }
                if let Some(c) = s.condition_cap
                    && !(c.is_finite() && c >= 1.0)
                {
                    return Err(ctx.err(
                        "metric.synthesize.condition_cap",
                        format!("expected a finite condition number ≥ 1, got {}", num(c)),
                    ));
                }
                MetricSource::Synthesize(s.clone())
            }
            (None, Some(f)) => {
                let resolved = ctx.path.parent().unwrap_or(Path::new(".")).join(f);
                if !resolved.is_file() {
                    return Err(ctx.err(
                        "metric.file",
                        format!("no metric file at {}", resolved.display()),
                    ));
                }
                MetricSource::File(resolved)
            }
            _ => return Err(ctx.err("metric", "expected exactly one of `synthesize` and `file`")),
        }),
    };

    let learning = match &file.learning {
        None => None,
        Some(l) => {
            let inputs = l.inputs.clone().unwrap_or_else(|| (0..n).collect());
            let unique: BTreeSet<_> = inputs.iter().collect();
            if inputs.is_empty() || unique.len() != inputs.len() || inputs.iter().any(|&i| i >= n) {
                return Err(ctx.err(
                    "learning.inputs",
                    format!(
                        "expected distinct state indices in 0..{n} ({}), got {inputs:?}",
                        system.state_names().join(", ")
                    ),
                ));
            }
            if !(l.noise_std.is_finite()
                && l.noise_std > 0.0
                && l.noise_std <= limits::MAX_MAGNITUDE)
            {
                return Err(ctx.err(
                    "learning.noise_std",
                    format!(
                        "expected a positive standard deviation ≤ {}, got {}",
                        num(limits::MAX_MAGNITUDE),
                        num(l.noise_std)
                    ),
                ));
            }
            if let Some(&big) = l.batches.iter().max()
                && big > lim.max_gram_points
            {
                return Err(ctx.err(
                    "learning.batches",
                    format!(
                        "a batch of {big} points needs a {} MB Gram matrix; the limit is {} points ({})",
                        num(limits::gram_megabytes(big)),
                        lim.max_gram_points,
                        limits::Limits::raise_hint("max_gram_points")
                    ),
                ));
            }
            if !(l.delta > 0.0 && l.delta < 1.0) {
                return Err(ctx.err(
                    "learning.delta",
                    format!("expected a probability in (0, 1), got {}", num(l.delta)),
                ));
            }
            let kernel = super::build_kernel(l.kernel.as_ref(), &plugins, inputs.len())
                .map_err(|e| ctx.within("learning.kernel", e))?;
            let directions = match &l.directions {
                None => None,
                Some(rows) => Some(
                    orthonormal_directions(rows, system.input_dim())
                        .map_err(|reason| ctx.err("learning.directions", reason))?,
                ),
            };
            if let Some(pb) = &l.prior_bound {
                for (field, v) in [("value", pb.value), ("jacobian", pb.jacobian)] {
                    if !(v.is_finite() && (0.0..=limits::MAX_MAGNITUDE).contains(&v)) {
                        return Err(ctx.err(
                            &format!("learning.prior_bound.{field}"),
                            format!(
                                "expected a bound in [0, {}], got {}",
                                num(limits::MAX_MAGNITUDE),
                                num(v)
                            ),
                        ));
                    }
                }
            }
            if let Some(fit) = &l.fit {
                if !(10..=lim.max_gram_points).contains(&fit.size) {
                    return Err(ctx.err(
                        "learning.fit.size",
                        format!(
                            "expected between 10 and {} fitting points, got {} (the upper limit is `[limits] max_gram_points`)",
                            lim.max_gram_points,
                            fit.size
                        ),
                    ));
                }
                if !(1..=100).contains(&fit.restarts) {
                    return Err(ctx.err(
                        "learning.fit.restarts",
                        format!("expected between 1 and 100 starts, got {}", fit.restarts),
                    ));
                }
                if fit.seed == Some(file.seed) {
                    return Err(ctx.err(
                        "learning.fit.seed",
                        format!(
                            "the fitting data must be independent of the batches: choose a seed other than the experiment's {}",
                            file.seed
                        ),
                    ));
                }
            }
            Some(LearningSettings {
                kernel,
                batches: l.batches.clone(),
                noise_std: l.noise_std,
                delta: l.delta,
                inputs,
                prior_bound: l.prior_bound,
                fit: l.fit,
                directions,
            })
        }
    };

    let sim = &file.simulation;
    if !(sim.extra_time.is_finite() && sim.extra_time >= 0.0) {
        return Err(ctx.err(
            "simulation.extra_time",
            format!("expected a non-negative time, got {}", num(sim.extra_time)),
        ));
    }
    if !(sim.plant_step.is_finite() && sim.plant_step > 0.0) {
        return Err(ctx.err(
            "simulation.plant_step",
            format!(
                "expected a positive duration in seconds, got {}",
                num(sim.plant_step)
            ),
        ));
    }
    if !(sim.measurement_noise_std.is_finite()
        && sim.measurement_noise_std >= 0.0
        && sim.measurement_noise_std <= limits::MAX_MAGNITUDE)
    {
        return Err(ctx.err(
            "simulation.measurement_noise_std",
            format!(
                "expected a standard deviation in [0, {}], got {}",
                num(limits::MAX_MAGNITUDE),
                num(sim.measurement_noise_std)
            ),
        ));
    }
    let controller = match &file.controller {
        None => None,
        Some(c) => {
            if !(c.rate_hz.is_finite() && c.rate_hz > 0.0) {
                return Err(ctx.err(
                    "controller.rate_hz",
                    format!("expected a positive rate in Hz, got {}", num(c.rate_hz)),
                ));
            }
            let settings = SimSettings {
                plant_step: sim.plant_step,
                control_period: 1.0 / c.rate_hz,
                duration: 1.0,
                seed: 0,
                measurement_noise_std: sim.measurement_noise_std,
                saturate_inputs: sim.saturate_inputs,
            };
            settings.validate().map_err(|e| match e {
                Error::InvalidSetting { name, reason } if name == "control_period" => {
                    ctx.err("controller.rate_hz", format!("1/rate_hz {reason}"))
                }
                Error::InvalidSetting { name, reason } => {
                    ctx.err(&format!("simulation.{name}"), reason)
                }
                other => other,
            })?;
            // A pole below 1e-6 (or above the ceiling) makes the predictor's e^{−a_s T_s}
            // indistinguishable from 1 (or 0) and its gain non-finite.
            if !(c.l1.a_s.is_finite() && (1e-6..=limits::MAX_MAGNITUDE).contains(&c.l1.a_s)) {
                return Err(ctx.err(
                    "controller.l1.a_s",
                    format!(
                        "expected a predictor pole in [1e-6, {}], got {}",
                        num(limits::MAX_MAGNITUDE),
                        num(c.l1.a_s)
                    ),
                ));
            }
            match (c.l1.law, c.l1.adaptation_rate) {
                (AdaptationLaw::Projection, None) => {
                    return Err(ctx.err(
                        "controller.l1.adaptation_rate",
                        "law = \"projection\" needs an adaptation rate Γ > 0",
                    ));
                }
                (_, Some(g)) if !(g.is_finite() && g > 0.0 && g <= limits::MAX_MAGNITUDE) => {
                    return Err(ctx.err(
                        "controller.l1.adaptation_rate",
                        format!(
                            "expected a positive rate ≤ {}, got {}",
                            num(limits::MAX_MAGNITUDE),
                            num(g)
                        ),
                    ));
                }
                _ => {}
            }
            let filter = super::build_filter(c.l1.filter.as_ref(), &plugins)
                .map_err(|e| ctx.within("controller.l1.filter", e))?;
            Some(ControllerSettings {
                rate_hz: c.rate_hz,
                control_period: 1.0 / c.rate_hz,
                law: c.l1.law,
                a_s: c.l1.a_s,
                adaptation_rate: c.l1.adaptation_rate,
                filter,
            })
        }
    };

    let certificate = file.certificate;
    for (field, v) in [
        ("certificate.epsilon", certificate.epsilon),
        ("certificate.rho_a", certificate.rho_a),
    ] {
        if !(v.is_finite() && v > 0.0 && v <= diagonal) {
            return Err(ctx.err(
                field,
                format!(
                    "expected a positive radius (m) no larger than the world's diagonal {}, got {}",
                    num(diagonal),
                    num(v)
                ),
            ));
        }
    }

    let planner = match &file.planner {
        None => None,
        Some(p) => {
            Some(super::build_planner(p.as_ref(), &plugins).map_err(|e| ctx.within("planner", e))?)
        }
    };

    if let Some(ps) = planner.as_ref().and_then(|p| p.problem_settings())
        && ps.tube_radius > diagonal
    {
        return Err(ctx.err(
            "planner.tube_radius",
            format!(
                "expected a radius (m) no larger than the world's diagonal {}, got {}",
                num(diagonal),
                num(ps.tube_radius)
            ),
        ));
    }

    let monte_carlo = check_experiment(ctx, &file, system.as_ref(), diagonal)?;
    for mode in &monte_carlo.modes {
        if *mode == Mode::Cl1Gp && learning.is_none() {
            return Err(ctx.err(
                "experiment.modes",
                "mode `cl1_gp` needs a [learning] section",
            ));
        }
        if matches!(mode, Mode::Cl1 | Mode::Cl1Gp) && controller.is_none() {
            return Err(ctx.err(
                "experiment.modes",
                format!(
                    "mode `{}` needs a [controller] section with `l1`",
                    mode.as_str()
                ),
            ));
        }
    }

    let experiment = Experiment {
        name: file.name.clone(),
        description: file.description.clone(),
        file: ctx.path.to_path_buf(),
        file_hash,
        seed: file.seed,
        system,
        truth,
        world,
        start,
        goal,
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

fn check_start(
    ctx: &Context<'_>,
    system: &dyn ControlAffineSystem,
    world: &World,
    start: &[f64],
) -> Result<DVector<f64>> {
    let n = system.state_dim();
    let names = system.state_names();
    if start.len() != n {
        return Err(ctx.err(
            "world.start",
            format!(
                "expected {n} values ({}) for `{}`, got {}",
                names.join(", "),
                system.name(),
                start.len()
            ),
        ));
    }
    if !finite(start) {
        return Err(ctx.err(
            "world.start",
            format!("expected finite values, got {start:?}"),
        ));
    }
    let x = DVector::from_column_slice(start);
    let bounds = system.state_bounds();
    if let Some(i) = bounds.first_violation(&x) {
        return Err(ctx.err(
            "world.start",
            format!(
                "{} = {} is outside the state bounds [{}, {}] of `{}`",
                names[i],
                x[i],
                bounds.lower[i],
                bounds.upper[i],
                system.name()
            ),
        ));
    }
    let p = system.position(&x);
    let r = system.vehicle_radius();
    if !world.bounds().contains(&p, r) {
        return Err(ctx.err(
            "world.start",
            format!(
                "the start position {} is outside world.bounds {:?}–{:?}",
                fmt_point(&p),
                world.bounds().min,
                world.bounds().max
            ),
        ));
    }
    if let Some(near) = world.nearest_obstacle(&p)
        && near.clearance < r
    {
        let o = &world.obstacles()[near.obstacle];
        let what = if near.clearance < 0.0 {
            "inside"
        } else {
            "within the vehicle radius of"
        };
        return Err(ctx.err(
            "world.start",
            format!(
                "the start position {} is {what} obstacle {} (a {}; clearance {:.3}, vehicle radius {r})",
                fmt_point(&p),
                near.obstacle,
                o.kind(),
                near.clearance
            ),
        ));
    }
    Ok(x)
}

fn check_goal(
    ctx: &Context<'_>,
    world: &World,
    position: &[f64],
    radius: f64,
) -> Result<GoalRegion> {
    if position.len() != 2 || !finite(position) {
        return Err(ctx.err(
            "world.goal.position",
            format!("expected a finite planar position [x, y], got {position:?}"),
        ));
    }
    if !(radius.is_finite() && radius > 0.0) {
        return Err(ctx.err(
            "world.goal.radius",
            format!("expected a positive, finite radius, got {radius}"),
        ));
    }
    let p = Point2::new(position[0], position[1]);
    if !world.bounds().contains(&p, 0.0) {
        return Err(ctx.err(
            "world.goal.position",
            format!(
                "the goal {} is outside world.bounds {:?}–{:?}",
                fmt_point(&p),
                world.bounds().min,
                world.bounds().max
            ),
        ));
    }
    if world.clearance(&p) < 0.0 {
        return Err(ctx.err(
            "world.goal.position",
            format!("the goal {} is inside an obstacle", fmt_point(&p)),
        ));
    }
    Ok(GoalRegion {
        position: p,
        radius,
    })
}

fn check_experiment(
    ctx: &Context<'_>,
    file: &WorldFile,
    system: &dyn ControlAffineSystem,
    diagonal: f64,
) -> Result<MonteCarlo> {
    let e = &file.experiment;
    if e.runs == 0 {
        return Err(ctx.err("experiment.runs", "expected at least one run"));
    }
    if e.modes.is_empty() {
        return Err(ctx.err(
            "experiment.modes",
            "expected at least one of \"ccm\", \"cl1\", \"cl1_gp\"",
        ));
    }
    let unique: BTreeSet<_> = e.modes.iter().collect();
    if unique.len() != e.modes.len() {
        return Err(ctx.err("experiment.modes", "a mode is listed twice"));
    }
    let names = system.state_names();
    let mut spread = DVector::zeros(system.state_dim());
    for (key, &value) in &e.initial_error {
        let field = format!("experiment.initial_error.{key}");
        if !(value.is_finite() && value >= 0.0 && value <= diagonal) {
            return Err(ctx.err(
                &field,
                format!(
                    "expected a non-negative half-width no larger than the world's diagonal {}, got {}",
                    num(diagonal),
                    num(value)
                ),
            ));
        }
        if key == "position" {
            for i in system.position_coordinates() {
                spread[i] = value;
            }
        } else if let Some(i) = names.iter().position(|s| s == key) {
            spread[i] = value;
        } else {
            return Err(ctx.err(
                &field,
                format!(
                    "unknown state `{key}`; expected `position` or one of: {}",
                    names.join(", ")
                ),
            ));
        }
    }
    Ok(MonteCarlo {
        modes: e.modes.clone(),
        runs: e.runs,
        initial_error: spread,
        initial_error_draw: e.initial_error_draw,
    })
}

/// The orthonormal basis `E` (`m × q`) of the given input-space directions (Gram–Schmidt),
/// or why they do not span a `q`-dimensional subspace of `ℝᵐ`.
fn orthonormal_directions(
    rows: &[Vec<f64>],
    m: usize,
) -> std::result::Result<DMatrix<f64>, String> {
    if rows.is_empty() || rows.len() > m {
        return Err(format!(
            "expected 1 to {m} directions of length {m}, got {}",
            rows.len()
        ));
    }
    let mut e = DMatrix::zeros(m, rows.len());
    for (j, r) in rows.iter().enumerate() {
        if r.len() != m || r.iter().any(|v| !v.is_finite()) {
            return Err(format!(
                "direction {j} must have {m} finite components (one per input), got {r:?}"
            ));
        }
        let mut v = DVector::from_column_slice(r);
        for k in 0..j {
            let d = e.column(k).dot(&v);
            v -= e.column(k) * d;
        }
        let norm = v.norm();
        if norm <= 1e-9 * DVector::from_column_slice(r).norm().max(1e-300) {
            return Err(format!(
                "direction {j} is zero or depends on the ones before it: {r:?}"
            ));
        }
        e.set_column(j, &(v / norm));
    }
    Ok(e)
}
