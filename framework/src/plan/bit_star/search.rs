//! The BIT* loop (Gammell, Srinivasa, Barfoot 2015; theory.md §8.2) over planar samples.
//!
//! Samples are positions drawn uniformly from the informed set `{ĝ + ĥ < c_best}` (the
//! ellipse with foci start and goal and major axis `v_nom c_best`, intersected with the
//! world, rejection-sampled against the inflated obstacles); the other coordinates of a
//! sample are the start's (hover for the quadrotor: edges are rest-to-rest). Per batch:
//! prune, sample `m`, queue every vertex, radius
//! `r = min(r_max, 2η(1+½)^{½}(λ(X_f̂)/π)^{½}(log q/q)^{½})`, then alternate vertex expansion
//! and the best edge of `Q_E` (lexicographic `g_T(v)+ĉ+ĥ`, then `g_T(v)+ĉ`, then `g_T(v)`).

use std::sync::Arc;
use std::time::Instant;

use nalgebra::{DVector, Point2};
use rand::rngs::StdRng;
use rand::{RngExt, SeedableRng};

use super::steer::Steering;
use super::tree::Tree;
use crate::plan::observer::{PlanEvent, PlanObserver, notify};
use crate::plan::problem::PlanningProblem;

/// Search parameters.
#[derive(Debug, Clone)]
pub(super) struct SearchParams {
    pub batch_size: usize,
    pub max_batches: usize,
    pub rewire_factor: f64,
    pub max_edge_length: f64,
    pub stop_at_first_solution: bool,
    pub sample_margin: f64,
}

/// What the search did.
#[derive(Debug, Clone)]
pub(super) struct SearchOutcome {
    pub batches: usize,
    pub first_solution_time: Option<f64>,
}

type Key = (f64, f64, f64);

fn less(a: Key, b: Key) -> bool {
    a.partial_cmp(&b) == Some(std::cmp::Ordering::Less)
}

pub(super) fn search(
    problem: &PlanningProblem<'_>,
    tree: &mut Tree,
    steer: &mut Steering<'_, '_>,
    params: &SearchParams,
    deadline: Instant,
    observers: &[Arc<dyn PlanObserver>],
) -> SearchOutcome {
    let started = Instant::now();
    let mut rng = StdRng::seed_from_u64(problem.seed);
    let system = problem.model.system();
    let [ix, iy] = system.position_coordinates();
    let template = problem.start.clone();
    let region = *problem.world.bounds();
    let required = problem.tube.max_radius() + problem.vehicle_radius + params.sample_margin;
    let (start, goal) = (tree.start, tree.goal);
    let focus = (tree.nodes[start].position, tree.nodes[goal].position);
    let mut q_v: Vec<usize> = Vec::new();
    let mut q_e: Vec<(usize, usize)> = Vec::new();
    let mut v_old: Vec<bool> = Vec::new();
    let mut radius = params.max_edge_length;
    let mut c_best = f64::INFINITY;
    let mut out = SearchOutcome {
        batches: 0,
        first_solution_time: None,
    };
    loop {
        if Instant::now() >= deadline {
            break;
        }
        if q_v.is_empty() && q_e.is_empty() {
            if out.batches >= params.max_batches
                || (params.stop_at_first_solution && c_best.is_finite())
            {
                break;
            }
            if c_best.is_finite() {
                tree.prune(c_best);
            }
            let area = sample_batch(
                tree,
                &mut rng,
                params.batch_size,
                c_best,
                focus,
                &region,
                required,
                problem,
                &template,
                [ix, iy],
            );
            out.batches += 1;
            v_old = tree.nodes.iter().map(|n| n.in_tree).collect();
            q_v = (0..tree.nodes.len())
                .filter(|&i| tree.nodes[i].in_tree && !tree.nodes[i].removed)
                .collect();
            let q = tree.nodes.iter().filter(|n| !n.removed).count().max(2) as f64;
            let eta = params.rewire_factor;
            radius = (2.0
                * eta
                * 1.5f64.sqrt()
                * (area / std::f64::consts::PI).sqrt()
                * (q.ln() / q).sqrt())
            .min(params.max_edge_length);
            let vertices = tree
                .nodes
                .iter()
                .filter(|n| n.in_tree && !n.removed)
                .count();
            let event = PlanEvent::BitStarBatch {
                batch: out.batches,
                vertices,
                samples: tree
                    .nodes
                    .iter()
                    .filter(|n| !n.in_tree && !n.removed)
                    .count(),
                radius,
                best_cost: c_best,
            };
            notify(observers, event);
        }
        // Expand vertices while the best vertex could beat the best edge.
        while let Some((vi, vkey)) = best_vertex(tree, &q_v) {
            let ebest = best_edge(tree, &q_e).map(|(_, k)| k.0);
            if ebest.is_some_and(|e| vkey > e) {
                break;
            }
            let v = q_v.swap_remove(vi);
            expand(
                tree,
                v,
                radius,
                c_best,
                v_old.get(v).copied().unwrap_or(false),
                &mut q_e,
            );
        }
        let Some((ei, key)) = best_edge(tree, &q_e) else {
            q_v.clear();
            continue;
        };
        let (v, x) = q_e.swap_remove(ei);
        if key.0 >= c_best {
            q_v.clear();
            q_e.clear();
            continue;
        }
        if tree.nodes[v].g + tree.c_hat(v, x) >= tree.nodes[x].g
            || tree.nodes[x].removed
            || !tree.nodes[v].in_tree
        {
            continue;
        }
        let d = tree.distance(v, x);
        let (from, to) = (tree.nodes[v].state.clone(), tree.nodes[x].state.clone());
        let Some(edge) = steer.edge((v, x), &from, &to, d, Some(deadline)).cloned() else {
            continue;
        };
        let c = edge.cost;
        if tree.g_hat(v) + c + tree.h_hat(x) < c_best && tree.nodes[v].g + c < tree.nodes[x].g {
            let was_vertex = tree.nodes[x].in_tree;
            tree.connect(v, x, edge);
            if !was_vertex {
                q_v.push(x);
            }
            let gx = tree.nodes[x].g;
            q_e.retain(|&(w, y)| y != x || tree.nodes[w].g + tree.c_hat(w, y) < gx);
            if tree.nodes[goal].g < c_best {
                c_best = tree.nodes[goal].g;
                let time = started.elapsed().as_secs_f64();
                if out.first_solution_time.is_none() {
                    out.first_solution_time = Some(time);
                }
                notify(observers, PlanEvent::BitStarImproved { cost: c_best, time });
            }
        }
    }
    out
}

fn vertex_key(tree: &Tree, v: usize) -> f64 {
    tree.nodes[v].g + tree.h_hat(v)
}

fn edge_key(tree: &Tree, v: usize, x: usize) -> Key {
    let g = tree.nodes[v].g;
    let gc = g + tree.c_hat(v, x);
    (gc + tree.h_hat(x), gc, g)
}

fn best_vertex(tree: &Tree, q: &[usize]) -> Option<(usize, f64)> {
    q.iter()
        .enumerate()
        .map(|(i, &v)| (i, vertex_key(tree, v)))
        .min_by(|a, b| a.1.total_cmp(&b.1))
}

fn best_edge(tree: &Tree, q: &[(usize, usize)]) -> Option<(usize, Key)> {
    let mut best: Option<(usize, Key)> = None;
    for (i, &(v, x)) in q.iter().enumerate() {
        let k = edge_key(tree, v, x);
        if best.is_none_or(|(_, b)| less(k, b)) {
            best = Some((i, k));
        }
    }
    best
}

/// `ExpandVertex(v)`: queue edges to nearby samples, and rewiring edges to nearby vertices
/// when `v` is new in this batch.
fn expand(
    tree: &Tree,
    v: usize,
    radius: f64,
    c_best: f64,
    old: bool,
    q_e: &mut Vec<(usize, usize)>,
) {
    let gv = tree.nodes[v].g;
    for x in 0..tree.nodes.len() {
        let node = &tree.nodes[x];
        if x == v || node.removed || tree.distance(v, x) > radius {
            continue;
        }
        let c = tree.c_hat(v, x);
        if tree.g_hat(v) + c + tree.h_hat(x) >= c_best {
            continue;
        }
        let rewire = !old && node.parent != Some(v) && x != tree.start && gv + c < node.g;
        if !node.in_tree || rewire {
            q_e.push((v, x));
        }
    }
}

/// Adds `m` samples from the informed set; returns its measure `λ(X_f̂)`.
#[allow(clippy::too_many_arguments)]
fn sample_batch(
    tree: &mut Tree,
    rng: &mut StdRng,
    m: usize,
    c_best: f64,
    (s, g): (Point2<f64>, Point2<f64>),
    region: &crate::world::Region,
    required: f64,
    problem: &PlanningProblem<'_>,
    template: &DVector<f64>,
    [ix, iy]: [usize; 2],
) -> f64 {
    let [w, h] = region.size();
    let box_area = w * h;
    let focal = (g - s).norm();
    let a = 0.5 * c_best * tree.speed;
    let ellipse = c_best.is_finite() && a > 0.5 * focal;
    let (b, area) = if ellipse {
        let b = (a * a - 0.25 * focal * focal).max(0.0).sqrt();
        (b, (std::f64::consts::PI * a * b).min(box_area))
    } else {
        (0.0, box_area)
    };
    let centre = Point2::from((s.coords + g.coords) * 0.5);
    let dir = if focal > 0.0 {
        (g - s) / focal
    } else {
        nalgebra::Vector2::x()
    };
    let mut added = 0;
    let mut tries = 0;
    while added < m && tries < 200 * m {
        tries += 1;
        let p = if ellipse {
            // Uniform in the unit disc, stretched and rotated onto the ellipse.
            let (r, t) = (
                rng.random::<f64>().sqrt(),
                rng.random_range(0.0..std::f64::consts::TAU),
            );
            let (u, v) = (a * r * t.cos(), b * r * t.sin());
            Point2::new(
                centre.x + dir.x * u - dir.y * v,
                centre.y + dir.y * u + dir.x * v,
            )
        } else {
            Point2::new(
                rng.random_range(region.min[0]..region.max[0]),
                rng.random_range(region.min[1]..region.max[1]),
            )
        };
        if !region.contains(&p, required) || problem.world.clearance(&p) < required {
            continue;
        }
        let mut state = template.clone();
        state[ix] = p.x;
        state[iy] = p.y;
        tree.push_sample(state, p);
        added += 1;
    }
    area
}
