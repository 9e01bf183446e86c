//! The BIT* loop (Gammell, Srinivasa, Barfoot 2015; theory.md §8.2) over planar samples.
//! Each vertex carries its arrival time; an edge is steered and checked departing at its
//! vertex's time, and a rewiring that moves a branch in time re-checks the branch's edges at
//! their new times under a time-varying tube (theory.md §8.3).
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

/// The queues and bounds carried between iterations.
struct Queues {
    /// `Q_V`.
    vertices: Vec<usize>,
    /// `Q_E`.
    edges: Vec<(usize, usize)>,
    /// Whether each node was a vertex before the current batch.
    old: Vec<bool>,
    /// The connection radius of the current batch.
    radius: f64,
    /// `c_best`.
    c_best: f64,
}

/// What the informed sampling of every batch needs.
struct Sampler<'p, 'a> {
    problem: &'p PlanningProblem<'a>,
    rng: StdRng,
    template: DVector<f64>,
    region: crate::world::Region,
    /// The vehicle radius and the sampling margin.
    margins: (f64, f64),
    /// The nominal speed of `ĝ`.
    speed: f64,
    focus: (Point2<f64>, Point2<f64>),
    position: [usize; 2],
}

impl Sampler<'_, '_> {
    /// The clearance a sample at `p` needs: the largest tube from the earliest time a path
    /// can reach it, `ĝ(p) = ‖p − p_start‖/v_nom` (each edge lasts at least its length over
    /// `v_nom`), on, plus the vehicle radius and the margin (`ρ + r_vehicle + margin` for a
    /// constant tube). A sample that needs less can never be a vertex.
    fn required(&self, p: Point2<f64>) -> f64 {
        let earliest = (p - self.focus.0).norm() / self.speed;
        let (r_v, margin) = self.margins;
        self.problem.tube.max_over(earliest, f64::INFINITY) + r_v + margin
    }
}

/// The BIT* loop (see the module doc): batches until the limits, vertex expansion, then the
/// best edge steered and, when it improves the tree, connected.
pub(super) fn search(
    problem: &PlanningProblem<'_>,
    tree: &mut Tree,
    steer: &mut Steering<'_, '_>,
    params: &SearchParams,
    deadline: Instant,
    observers: &[Arc<dyn PlanObserver>],
) -> SearchOutcome {
    let started = Instant::now();
    let mut sampler = Sampler {
        problem,
        rng: StdRng::seed_from_u64(problem.seed),
        template: problem.start.clone(),
        region: *problem.world.bounds(),
        margins: (problem.vehicle_radius, params.sample_margin),
        speed: tree.speed,
        focus: (
            tree.nodes[tree.start].position,
            tree.nodes[tree.goal].position,
        ),
        position: problem.model.system().position_coordinates(),
    };
    let mut q = Queues {
        vertices: Vec::new(),
        edges: Vec::new(),
        old: Vec::new(),
        radius: params.max_edge_length,
        c_best: f64::INFINITY,
    };
    let mut out = SearchOutcome {
        batches: 0,
        first_solution_time: None,
    };
    loop {
        if Instant::now() >= deadline {
            break;
        }
        if q.vertices.is_empty() && q.edges.is_empty() {
            if out.batches >= params.max_batches
                || (params.stop_at_first_solution && q.c_best.is_finite())
            {
                break;
            }
            out.batches += 1;
            new_batch(tree, &mut sampler, &mut q, params, out.batches, observers);
        }
        expand_vertices(tree, &mut q);
        let Some((ei, key)) = best_edge(tree, &q.edges) else {
            q.vertices.clear();
            continue;
        };
        let (v, x) = q.edges.swap_remove(ei);
        if key.0 >= q.c_best {
            q.vertices.clear();
            q.edges.clear();
            continue;
        }
        if process_edge(tree, steer, &mut q, (v, x), deadline) && tree.nodes[tree.goal].g < q.c_best
        {
            q.c_best = tree.nodes[tree.goal].g;
            let time = started.elapsed().as_secs_f64();
            if out.first_solution_time.is_none() {
                out.first_solution_time = Some(time);
            }
            let event = PlanEvent::BitStarImproved {
                cost: q.c_best,
                time,
            };
            notify(observers, event);
        }
    }
    out
}

/// A new batch: prune by `c_best`, sample, queue every vertex, set the radius and report.
fn new_batch(
    tree: &mut Tree,
    sampler: &mut Sampler<'_, '_>,
    q: &mut Queues,
    params: &SearchParams,
    batch: usize,
    observers: &[Arc<dyn PlanObserver>],
) {
    if q.c_best.is_finite() {
        tree.prune(q.c_best);
    }
    let area = sample_batch(tree, sampler, params.batch_size, q.c_best);
    q.old = tree.nodes.iter().map(|n| n.in_tree).collect();
    q.vertices = (0..tree.nodes.len())
        .filter(|&i| tree.nodes[i].in_tree && !tree.nodes[i].removed)
        .collect();
    let count = tree.nodes.iter().filter(|n| !n.removed).count().max(2) as f64;
    let eta = params.rewire_factor;
    q.radius = (2.0
        * eta
        * 1.5f64.sqrt()
        * (area / std::f64::consts::PI).sqrt()
        * (count.ln() / count).sqrt())
    .min(params.max_edge_length);
    let vertices = tree
        .nodes
        .iter()
        .filter(|n| n.in_tree && !n.removed)
        .count();
    let event = PlanEvent::BitStarBatch {
        batch,
        vertices,
        samples: tree
            .nodes
            .iter()
            .filter(|n| !n.in_tree && !n.removed)
            .count(),
        radius: q.radius,
        best_cost: q.c_best,
    };
    notify(observers, event);
}

/// Expands vertices while the best vertex could beat the best edge.
fn expand_vertices(tree: &Tree, q: &mut Queues) {
    while let Some((vi, vkey)) = best_vertex(tree, &q.vertices) {
        let ebest = best_edge(tree, &q.edges).map(|(_, k)| k.0);
        if ebest.is_some_and(|e| vkey > e) {
            break;
        }
        let v = q.vertices.swap_remove(vi);
        let old = q.old.get(v).copied().unwrap_or(false);
        expand(tree, v, q.radius, q.c_best, old, &mut q.edges);
    }
}

/// Steers the edge `v → x` unless it cannot improve `x`, and connects it when it improves
/// both the solution bound and `x`'s cost-to-come; whether it was connected.
fn process_edge(
    tree: &mut Tree,
    steer: &mut Steering<'_, '_>,
    q: &mut Queues,
    (v, x): (usize, usize),
    deadline: Instant,
) -> bool {
    if tree.nodes[v].g + tree.c_hat(v, x) >= tree.nodes[x].g
        || tree.nodes[x].removed
        || !tree.nodes[v].in_tree
    {
        return false;
    }
    let d = tree.distance(v, x);
    let (from, to) = (tree.nodes[v].state.clone(), tree.nodes[x].state.clone());
    let start = tree.nodes[v].time;
    let Some(edge) = steer
        .edge((v, x), (&from, &to), d, start, Some(deadline))
        .cloned()
    else {
        return false;
    };
    let c = edge.cost;
    if !(tree.g_hat(v) + c + tree.h_hat(x) < q.c_best && tree.nodes[v].g + c < tree.nodes[x].g) {
        return false;
    }
    let was_vertex = tree.nodes[x].in_tree;
    let shifted = tree.connect(v, x, edge);
    recheck_shifted(tree, steer, &shifted);
    if !tree.nodes[tree.goal].in_tree {
        // The goal's branch no longer holds at its new times: no solution bounds the search.
        q.c_best = f64::INFINITY;
    }
    if !was_vertex {
        q.vertices.push(x);
    }
    let gx = tree.nodes[x].g;
    q.edges
        .retain(|&(w, y)| y != x || tree.nodes[w].g + tree.c_hat(w, y) < gx);
    true
}

/// The descendants a rewiring moved in time (`shifted`, parents before children) keep their
/// edges only if those pass the verification at their new departure times; a branch that
/// fails is detached (its nodes become samples again). Nothing to check when the tube does
/// not depend on time.
fn recheck_shifted(tree: &mut Tree, steer: &Steering<'_, '_>, shifted: &[usize]) {
    let varying = steer.problem.is_time_varying();
    for &c in shifted {
        let Some(p) = tree.nodes[c].parent.filter(|_| tree.nodes[c].in_tree) else {
            continue;
        };
        let start = tree.nodes[p].time;
        let holds = !varying
            || tree.nodes[c]
                .edge
                .as_ref()
                .is_some_and(|e| steer.passes(e, start));
        if holds {
            if let Some(e) = tree.nodes[c].edge.as_mut() {
                e.start_time = start;
            }
        } else {
            tree.disconnect(c);
        }
    }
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
fn sample_batch(tree: &mut Tree, sampler: &mut Sampler<'_, '_>, m: usize, c_best: f64) -> f64 {
    let ((s, g), region) = (sampler.focus, sampler.region);
    let [ix, iy] = sampler.position;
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
            let rng = &mut sampler.rng;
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
            let rng = &mut sampler.rng;
            Point2::new(
                rng.random_range(region.min[0]..region.max[0]),
                rng.random_range(region.min[1]..region.max[1]),
            )
        };
        let required = sampler.required(p);
        if !region.contains(&p, required) || sampler.problem.world.clearance(&p) < required {
            continue;
        }
        let mut state = sampler.template.clone();
        state[ix] = p.x;
        state[iy] = p.y;
        tree.push_sample(state, p);
        added += 1;
    }
    area
}
