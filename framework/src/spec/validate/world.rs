//! `[world]`: the bounds, the obstacles, the start (inside the state bounds, the world and
//! clear of every obstacle by the vehicle's radius) and the goal.

use nalgebra::{DVector, Point2};

use super::Context;
use super::ranges::Range;
use crate::error::Result;
use crate::limits::{self, Limits, num};
use crate::plan::GoalRegion;
use crate::spec::WorldSection;
use crate::system::ControlAffineSystem;
use crate::world::World;

/// The checked world, start and goal.
pub(super) struct CheckedWorld {
    pub world: World,
    pub start: DVector<f64>,
    pub goal: GoalRegion,
    /// The diagonal of the world's bounds (m): the ceiling of every radius in the file.
    pub diagonal: f64,
}

/// Checks `[world]` against the system and the limits.
pub(super) fn check_world(
    ctx: &Context<'_>,
    w: &WorldSection,
    system: &dyn ControlAffineSystem,
    lim: &Limits,
) -> Result<CheckedWorld> {
    if w.obstacles.len() > lim.max_obstacles {
        return Err(ctx.err(
            "world.obstacles",
            format!(
                "expected at most {} obstacles, got {} ({})",
                lim.max_obstacles,
                w.obstacles.len(),
                Limits::raise_hint("max_obstacles")
            ),
        ));
    }
    check_point_count(ctx, w, lim)?;
    for (corner, v) in [("min", w.bounds.min), ("max", w.bounds.max)] {
        if let Some(x) = v.iter().find(|x| !super::within_magnitude(**x)) {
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
    let start = check_start(ctx, system, &world, &w.start)?;
    let goal = check_goal(ctx, &world, &w.goal.position, w.goal.radius)?;
    let (lo, hi) = (world.bounds().min, world.bounds().max);
    let diagonal = (hi[0] - lo[0]).hypot(hi[1] - lo[1]);
    Ok(CheckedWorld {
        world,
        start,
        goal,
        diagonal,
    })
}

/// Refuses a world whose obstacles have more points in all than `[limits]
/// max_obstacle_points`, at the obstacle that crosses it: every point becomes a collider (or a
/// hull vertex) to build and index.
fn check_point_count(ctx: &Context<'_>, w: &WorldSection, lim: &Limits) -> Result<()> {
    let mut total = 0usize;
    for (i, o) in w.obstacles.iter().enumerate() {
        total = total.saturating_add(o.point_count());
        if total > lim.max_obstacle_points {
            let all: usize = w.obstacles.iter().map(|o| o.point_count()).sum();
            return Err(ctx.err(
                &format!("world.obstacles[{i}].{}", o.points_field()),
                format!(
                    "expected at most {} obstacle points (polygon vertices, wall points, one per \
                     circle or box), got {all} ({})",
                    lim.max_obstacle_points,
                    Limits::raise_hint("max_obstacle_points")
                ),
            ));
        }
    }
    Ok(())
}

fn fmt_point(p: &Point2<f64>) -> String {
    format!("({}, {})", num(p.x), num(p.y))
}

/// `[a, b, c]`, numbers short, at most six of them.
fn fmt_values(v: &[f64]) -> String {
    let shown: Vec<String> = v.iter().take(6).map(|x| num(*x)).collect();
    if v.len() > 6 {
        format!("[{}, … ({} values)]", shown.join(", "), v.len())
    } else {
        format!("[{}]", shown.join(", "))
    }
}

fn fmt_corner(c: &[f64; 2]) -> String {
    format!("[{}, {}]", num(c[0]), num(c[1]))
}

fn finite(v: &[f64]) -> bool {
    v.iter().all(|x| x.is_finite())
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
            format!("expected finite values, got {}", fmt_values(start)),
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
                num(x[i]),
                num(bounds.lower[i]),
                num(bounds.upper[i]),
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
                "the start position {} is not within world.bounds {}–{} by the vehicle radius {r}",
                fmt_point(&p),
                fmt_corner(&world.bounds().min),
                fmt_corner(&world.bounds().max)
            ),
        ));
    }
    if let Some(near) = world.nearest_obstacle(&p)
        && (near.clearance.is_nan() || near.clearance < r)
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
            format!(
                "expected a finite planar position [x, y], got {}",
                fmt_values(position)
            ),
        ));
    }
    Range::Positive("radius (m)")
        .check(radius)
        .map_err(|m| ctx.err("world.goal.radius", m))?;
    let p = Point2::new(position[0], position[1]);
    if !world.bounds().contains(&p, 0.0) {
        return Err(ctx.err(
            "world.goal.position",
            format!(
                "the goal {} is outside world.bounds {}–{}",
                fmt_point(&p),
                fmt_corner(&world.bounds().min),
                fmt_corner(&world.bounds().max)
            ),
        ));
    }
    if let Some(near) = world.nearest_obstacle(&p)
        && (near.clearance.is_nan() || near.clearance < 0.0)
    {
        let o = &world.obstacles()[near.obstacle];
        return Err(ctx.err(
            "world.goal.position",
            format!(
                "the goal {} is inside obstacle {} (a {}; depth {:.3})",
                fmt_point(&p),
                near.obstacle,
                o.kind(),
                -near.clearance
            ),
        ));
    }
    Ok(GoalRegion {
        position: p,
        radius,
    })
}
