//! The human summary of a checked experiment (`cl1 check`).

use std::collections::BTreeMap;
use std::fmt::Write;

use crate::ccm::MetricSource;
use crate::experiment::Experiment;

fn list(v: &[f64]) -> String {
    v.iter()
        .map(|x| format!("{x}"))
        .collect::<Vec<_>>()
        .join(", ")
}

impl Experiment {
    /// A multi-line summary: system, dimensions, world, obstacles, components and modes.
    pub fn summary(&self) -> String {
        let desc = if self.description.is_empty() {
            String::new()
        } else {
            format!(": {}", self.description)
        };
        let rows = [
            (
                "world file",
                format!("{} (sha256 {})", self.file.display(), &self.file_hash[..16]),
            ),
            ("experiment", format!("{}{desc}", self.name)),
            ("system", self.system_line()),
            (
                "truth",
                self.truth
                    .as_ref()
                    .map_or("none (nominal plant)".into(), |t| t.name().to_string()),
            ),
            ("world", self.world_line()),
            (
                "start",
                format!(
                    "[{}], clearance {:.3}",
                    list(self.start.as_slice()),
                    self.world.clearance(&self.start_position())
                ),
            ),
            (
                "goal",
                format!(
                    "({}, {}), radius {}",
                    self.goal.position.x, self.goal.position.y, self.goal.radius
                ),
            ),
            ("metric", self.metric_line()),
            ("learning", self.learning_line()),
            ("controller", self.controller_line()),
            ("planner", self.planner_line()),
            ("modes", self.modes_line()),
            ("work", self.work_line()),
            ("commands", self.readiness()),
        ];
        let mut s = String::new();
        for (k, v) in rows {
            let _ = writeln!(s, "{k:<12}{v}");
        }
        s
    }

    /// The system's name, dimensions with coordinate names, and vehicle radius.
    fn system_line(&self) -> String {
        let sys = &self.system;
        format!(
            "{}: n = {} ({}), m = {} ({}), vehicle radius {}",
            sys.name(),
            sys.state_dim(),
            sys.state_names().join(", "),
            sys.input_dim(),
            sys.input_names().join(", "),
            sys.vehicle_radius()
        )
    }

    /// The world's bounds and its obstacles counted by kind.
    fn world_line(&self) -> String {
        let b = self.world.bounds();
        let mut kinds: BTreeMap<&str, usize> = BTreeMap::new();
        for o in self.world.obstacles() {
            *kinds.entry(o.kind()).or_default() += 1;
        }
        let kinds: Vec<String> = kinds.iter().map(|(k, c)| format!("{c} {k}")).collect();
        format!(
            "bounds [{}, {}] × [{}, {}]; {} obstacles ({})",
            b.min[0],
            b.max[0],
            b.min[1],
            b.max[1],
            self.world.obstacles().len(),
            kinds.join(", ")
        )
    }

    /// Where the metric comes from (a synthesis names its preset).
    fn metric_line(&self) -> String {
        let sys = self.system.as_ref();
        match &self.metric {
            None => "none".into(),
            Some(MetricSource::Synthesize(m)) => {
                let from = crate::ccm::SynthesisPreset::for_system(sys)
                    .map_or_else(|e| format!("no preset: {e}"), |p| p.describe(sys));
                format!(
                    "synthesise, basis {:?}, λ = {}, box and samples from {from}",
                    m.basis, m.lambda
                )
            }
            Some(MetricSource::File(f)) => format!("from {}", f.display()),
        }
    }

    /// The GP's kernel, inputs, batches, noise and `δ`.
    fn learning_line(&self) -> String {
        match &self.learning {
            None => "none".into(),
            Some(l) => format!(
                "{} on inputs {:?}, batches {:?}, noise σ = {}, δ = {}",
                l.kernel.name(),
                l.inputs,
                l.batches,
                l.noise_std,
                l.delta
            ),
        }
    }

    /// The control rate, the adaptation law and the filter.
    fn controller_line(&self) -> String {
        match &self.controller {
            None => "none".into(),
            Some(c) => format!(
                "{} Hz, L1 {:?} (a_s = {}), filter {} ω = {}",
                c.rate_hz,
                c.law,
                c.a_s,
                c.filter.name(),
                c.filter.bandwidth()
            ),
        }
    }

    /// The planner with its horizon (ALTRO) or edge step (BIT*), budget and tube (the radius
    /// until a certificate gives one, and which of a certificate's tubes it plans with).
    fn planner_line(&self) -> String {
        self.planner
            .as_ref()
            .map_or("none".into(), |p| match p.problem_settings() {
                Some(q) if p.name() == "altro" => format!(
                    "{}, horizon {} s at {} s, budget {} s, ρ = {} m, {} tubes",
                    p.name(),
                    q.horizon,
                    q.time_step,
                    q.time_budget,
                    q.tube_radius,
                    p.tube_shape()
                ),
                Some(q) => format!(
                    "{}, edge step {} s, budget {} s, ρ = {} m, {} tubes",
                    p.name(),
                    q.time_step,
                    q.time_budget,
                    q.tube_radius,
                    p.tube_shape()
                ),
                None => p.name().to_string(),
            })
    }

    /// The Monte Carlo: modes, runs, seed and the initial-error box.
    fn modes_line(&self) -> String {
        let modes: Vec<&str> = self.monte_carlo.modes.iter().map(|m| m.as_str()).collect();
        format!(
            "{}; {} runs each; seed {}; initial error ±[{}]",
            modes.join(", "),
            self.monte_carlo.runs,
            self.seed,
            list(self.monte_carlo.initial_error.as_slice())
        )
    }

    /// The work estimate ([`Experiment::work_estimate`]).
    fn work_line(&self) -> String {
        let w = self.work_estimate();
        let knots = if w.knots > 0.0 {
            format!("{} knots", crate::limits::num(w.knots))
        } else {
            "knots per edge as steered".to_string()
        };
        format!(
            "{knots}, {} plant steps per run{} ({} in all), largest Gram matrix {} MB ({} points), {} obstacles",
            crate::limits::num(w.steps_per_run.ceil()),
            if w.plan_duration > 0.0 {
                ""
            } else {
                " + the plan's"
            },
            crate::limits::num(w.total_steps.ceil()),
            crate::limits::num(w.gram_megabytes()),
            w.gram_points,
            w.obstacles
        )
    }
}
