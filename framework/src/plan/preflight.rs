//! Checks that settle a planning problem before any search: a start or goal inside an
//! inflated obstacle, outside the bounds, or a goal not connected to the start through free
//! space, is *infeasible*: answered at once instead of a solver running out its budget.
//!
//! Connectivity is decided on a grid of square cells of side `s` (half-diagonal `δ = s/√2`).
//! A cell is *possibly free* when its centre's clearance is at least `ρ + r_vehicle − δ`:
//! since the clearance is 1-Lipschitz, a cell with a free point passes. A continuous free
//! path crosses a chain of 8-connected possibly-free cells, so when no such chain joins the
//! start's cell to a cell meeting the goal disc, no plan exists (sound, not complete).

use std::collections::VecDeque;

use nalgebra::Point2;

use super::problem::PlanningProblem;

/// Cells along the longer side of the world.
const GRID_CELLS: f64 = 200.0;

/// `Some(reason)` when the problem provably has no solution.
pub fn preflight(problem: &PlanningProblem<'_>) -> Option<String> {
    let system = problem.model.system();
    let n = system.state_dim();
    if problem.start.len() != n {
        return Some(format!(
            "the start has {} coordinates, the model {n}",
            problem.start.len()
        ));
    }
    let rho = problem.tube.min_radius();
    let required0 = problem.tube.radius_at(0.0) + problem.vehicle_radius;
    let required = rho + problem.vehicle_radius;
    let start = system.position(&problem.start);
    if let Some(i) = problem.state_bounds.first_violation(&problem.start) {
        return Some(format!(
            "the start's x_{i} = {} lies outside the tightened bounds [{}, {}]",
            problem.start[i], problem.state_bounds.lower[i], problem.state_bounds.upper[i]
        ));
    }
    let region = problem.world.bounds();
    if !region.contains(&start, required0) {
        return Some(format!(
            "the start ({:.3}, {:.3}) is closer than ρ + r_vehicle = {required0:.3} m to the world's edge",
            start.x, start.y
        ));
    }
    let c0 = problem.world.clearance(&start);
    if c0 < required0 {
        return Some(format!(
            "the start ({:.3}, {:.3}) has clearance {c0:.3} m < ρ + r_vehicle = {required0:.3} m",
            start.x, start.y
        ));
    }
    let goal = problem.goal;
    let cg = problem.world.clearance(&goal.position);
    if cg + goal.radius < required {
        return Some(format!(
            "no point of the goal disc around ({:.3}, {:.3}) has clearance ρ + r_vehicle = {required:.3} m (the centre's is {cg:.3} m)",
            goal.position.x, goal.position.y
        ));
    }
    connectivity(problem, start, required)
}

fn connectivity(
    problem: &PlanningProblem<'_>,
    start: Point2<f64>,
    required: f64,
) -> Option<String> {
    let region = problem.world.bounds();
    let [w, h] = region.size();
    let side = w.max(h) / GRID_CELLS;
    let (nx, ny) = ((w / side).ceil() as usize, (h / side).ceil() as usize);
    let half_diagonal = side * std::f64::consts::FRAC_1_SQRT_2;
    let centre = |i: usize, j: usize| {
        Point2::new(
            region.min[0] + (i as f64 + 0.5) * side,
            region.min[1] + (j as f64 + 0.5) * side,
        )
    };
    let cell = |p: Point2<f64>| {
        let i = ((p.x - region.min[0]) / side)
            .floor()
            .clamp(0.0, (nx - 1) as f64) as usize;
        let j = ((p.y - region.min[1]) / side)
            .floor()
            .clamp(0.0, (ny - 1) as f64) as usize;
        (i, j)
    };
    // 0 unknown, 1 possibly free (queued), 2 blocked.
    let mut state = vec![0u8; nx * ny];
    let (si, sj) = cell(start);
    state[si + sj * nx] = 1;
    let mut queue = VecDeque::from([(si, sj)]);
    let goal = problem.goal;
    while let Some((i, j)) = queue.pop_front() {
        let c = centre(i, j);
        if (c - goal.position).norm() <= goal.radius + half_diagonal {
            return None;
        }
        for di in -1i64..=1 {
            for dj in -1i64..=1 {
                let (a, b) = (i as i64 + di, j as i64 + dj);
                if a < 0 || b < 0 || a >= nx as i64 || b >= ny as i64 {
                    continue;
                }
                let (a, b) = (a as usize, b as usize);
                let idx = a + b * nx;
                if state[idx] != 0 {
                    continue;
                }
                let p = centre(a, b);
                let free = problem.world.clearance(&p) >= required - half_diagonal
                    && region.contains(&p, required - half_diagonal);
                state[idx] = if free { 1 } else { 2 };
                if free {
                    queue.push_back((a, b));
                }
            }
        }
    }
    Some(format!(
        "the goal is not connected to the start through space with clearance ρ + r_vehicle = {required:.3} m"
    ))
}
