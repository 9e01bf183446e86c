//! What the tube asks of each knot of a solve (theory.md §8.3). The knots sit at
//! `t_k = t₀ + k h` (`t₀ = 0` for ALTRO's plan, a BIT* edge's departure time for its edge), and
//! knot `k` is constrained with the largest tube over the knot intervals it bounds,
//! `[t_{k−1}, t_{k+1}] ∩ [t₀, t_N]`:
//!
//! ```text
//! ι_k = max_{[t_{k−1}, t_{k+1}]} ρ_position + r_vehicle,     w_{k,i} = max_t ρ_i(t) − max_{[t_{k−1}, t_{k+1}]} ρ_i,
//! ```
//!
//! the obstacle inflation and the widening of each state bound beyond the tightest. The
//! verification checks each interval's polyline at the interval's largest radius, so both of
//! its knots must clear that radius; for the decreasing decaying tubes `ι_k` is the radius at
//! `t_{k−1}`. A constant tube gives `ι_k = ρ + r_vehicle` and `w = 0` at every knot.

use super::altro::{Altro, AltroOutcome, SolveRequest};
use super::problem::PlanningProblem;

/// The knots `t₀ + k h`, `k = 0..=N`, of one solve of `problem`.
pub(crate) struct KnotTube<'p, 'a> {
    problem: &'p PlanningProblem<'a>,
    t0: f64,
    h: f64,
    intervals: usize,
}

impl<'p, 'a> KnotTube<'p, 'a> {
    /// The `intervals + 1` knots from `t0` at step `h`.
    pub fn new(problem: &'p PlanningProblem<'a>, t0: f64, h: f64, intervals: usize) -> Self {
        Self {
            problem,
            t0,
            h,
            intervals,
        }
    }

    /// `t_k = t₀ + k h`.
    pub fn time(&self, k: usize) -> f64 {
        self.t0 + k as f64 * self.h
    }

    /// `[t_{k−1}, t_{k+1}] ∩ [t₀, t_N]`.
    fn span(&self, k: usize) -> (f64, f64) {
        (
            self.time(k.saturating_sub(1)),
            self.time((k + 1).min(self.intervals)),
        )
    }

    /// `ι_k` without the solver's safety margin.
    pub fn inflation(&self, k: usize) -> f64 {
        let (a, b) = self.span(k);
        self.problem.tube.max_over(a, b) + self.problem.vehicle_radius
    }

    /// `w_{k,i}`.
    pub fn widening(&self, k: usize, i: usize) -> f64 {
        let (a, b) = self.span(k);
        self.problem.state_widening(i, a, b)
    }

    /// Solves `request` (whose `inflation` is [`KnotTube::inflation`]) with the state bounds
    /// widened knot by knot when the problem has a state tube.
    pub fn solve(&self, solver: &mut Altro, request: &SolveRequest<'_>) -> AltroOutcome {
        if self.problem.state_tube.is_some() {
            solver.solve_widened(request, &|k, i| self.widening(k, i))
        } else {
            solver.solve(request)
        }
    }
}
