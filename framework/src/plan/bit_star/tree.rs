//! BIT*'s data (theory.md §8.2): one arena of nodes that are either tree vertices (finite
//! cost-to-come `g_T`, arrival time, a parent and the steered edge into them) or unconnected
//! samples, with the admissible heuristics `ĝ`, `ĥ`, `ĉ` of time at the nominal speed.

use nalgebra::{DVector, Point2};

use super::steer::Edge;

/// A vertex or a sample.
#[derive(Debug, Clone)]
pub(super) struct Node {
    pub state: DVector<f64>,
    pub position: Point2<f64>,
    /// Cost-to-come `g_T` (`∞` for a sample).
    pub g: f64,
    /// Arrival time along the tree (s): the sum of the steered edges' durations from the
    /// start (`∞` for a sample). A time-varying tube constrains each edge at these times.
    pub time: f64,
    pub parent: Option<usize>,
    /// The edge from the parent.
    pub edge: Option<Edge>,
    pub children: Vec<usize>,
    /// Whether it is a tree vertex.
    pub in_tree: bool,
    /// Pruned for good.
    pub removed: bool,
}

/// The arena, the start and goal ids and the heuristic's speed.
#[derive(Debug)]
pub(super) struct Tree {
    pub nodes: Vec<Node>,
    pub start: usize,
    pub goal: usize,
    pub speed: f64,
    pub min_duration: f64,
}

impl Tree {
    pub fn new(
        start: DVector<f64>,
        start_p: Point2<f64>,
        goal: DVector<f64>,
        goal_p: Point2<f64>,
        speed: f64,
        min_duration: f64,
    ) -> Self {
        let node = |state, position, g: f64, in_tree| Node {
            state,
            position,
            g,
            time: g,
            parent: None,
            edge: None,
            children: Vec::new(),
            in_tree,
            removed: false,
        };
        Self {
            nodes: vec![
                node(start, start_p, 0.0, true),
                node(goal, goal_p, f64::INFINITY, false),
            ],
            start: 0,
            goal: 1,
            speed,
            min_duration,
        }
    }

    /// `ĝ(x)`: time from the start at the nominal speed.
    pub fn g_hat(&self, i: usize) -> f64 {
        (self.nodes[i].position - self.nodes[self.start].position).norm() / self.speed
    }

    /// `ĥ(x)`: time to the goal at the nominal speed.
    pub fn h_hat(&self, i: usize) -> f64 {
        (self.nodes[i].position - self.nodes[self.goal].position).norm() / self.speed
    }

    /// `ĉ(v, x) = max(T_min, ‖Δp‖/v_nom)`, the edge's fixed duration.
    pub fn c_hat(&self, a: usize, b: usize) -> f64 {
        (self.distance(a, b) / self.speed).max(self.min_duration)
    }

    /// Planar distance.
    pub fn distance(&self, a: usize, b: usize) -> f64 {
        (self.nodes[a].position - self.nodes[b].position).norm()
    }

    /// `ĝ + ĥ`.
    pub fn f_hat(&self, i: usize) -> f64 {
        self.g_hat(i) + self.h_hat(i)
    }

    pub fn push_sample(&mut self, state: DVector<f64>, position: Point2<f64>) -> usize {
        self.nodes.push(Node {
            state,
            position,
            g: f64::INFINITY,
            time: f64::INFINITY,
            parent: None,
            edge: None,
            children: Vec::new(),
            in_tree: false,
            removed: false,
        });
        self.nodes.len() - 1
    }

    /// Connects `x` under `v` through `edge` (removing its old parent edge), and updates the
    /// cost-to-come and the arrival time of its descendants. Returns the descendants whose
    /// arrival time changed (their edges were steered and checked at other times).
    pub fn connect(&mut self, v: usize, x: usize, edge: Edge) -> Vec<usize> {
        if let Some(old) = self.nodes[x].parent {
            self.nodes[old].children.retain(|&c| c != x);
        }
        self.nodes[x].g = self.nodes[v].g + edge.cost;
        self.nodes[x].time = self.nodes[v].time + edge.duration();
        self.nodes[x].parent = Some(v);
        self.nodes[x].edge = Some(edge);
        self.nodes[x].in_tree = true;
        self.nodes[v].children.push(x);
        let mut shifted = Vec::new();
        let mut stack = self.nodes[x].children.clone();
        while let Some(c) = stack.pop() {
            let p = self.nodes[c].parent.expect("a child has a parent");
            let (cost, duration) = self.nodes[c]
                .edge
                .as_ref()
                .map_or((0.0, 0.0), |e| (e.cost, e.duration()));
            self.nodes[c].g = self.nodes[p].g + cost;
            let time = self.nodes[p].time + duration;
            if time != self.nodes[c].time {
                shifted.push(c);
            }
            self.nodes[c].time = time;
            stack.extend(self.nodes[c].children.iter().copied());
        }
        shifted
    }

    /// Detaches `x` and its subtree from the tree, turning them back into samples.
    pub fn disconnect(&mut self, x: usize) {
        if let Some(p) = self.nodes[x].parent.take() {
            self.nodes[p].children.retain(|&c| c != x);
        }
        let mut stack = vec![x];
        while let Some(c) = stack.pop() {
            let node = &mut self.nodes[c];
            node.g = f64::INFINITY;
            node.time = f64::INFINITY;
            node.in_tree = false;
            node.parent = None;
            node.edge = None;
            stack.append(&mut node.children);
        }
    }

    /// `Prune(c_best)`: samples with `f̂ ≥ c_best` and vertices with `f̂ > c_best` go, and
    /// vertices cut off from the start become samples again.
    pub fn prune(&mut self, c_best: f64) {
        for i in 0..self.nodes.len() {
            if i == self.start || i == self.goal || self.nodes[i].removed {
                continue;
            }
            let f = self.f_hat(i);
            if self.nodes[i].in_tree {
                if f > c_best {
                    self.disconnect(i);
                    self.nodes[i].removed = true;
                }
            } else if f >= c_best {
                self.nodes[i].removed = true;
            }
        }
        for i in 0..self.nodes.len() {
            if !self.nodes[i].in_tree
                && !self.nodes[i].removed
                && i != self.goal
                && self.f_hat(i) >= c_best
            {
                self.nodes[i].removed = true;
            }
        }
    }

    /// The ids from the start to `x`.
    pub fn path_to(&self, x: usize) -> Vec<usize> {
        let mut path = vec![x];
        let mut c = x;
        while let Some(p) = self.nodes[c].parent {
            path.push(p);
            c = p;
        }
        path.reverse();
        path
    }
}
