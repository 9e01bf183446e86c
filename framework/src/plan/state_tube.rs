//! The state bounds over time (theory.md §8.3): with a decaying tube each coordinate's bound is
//! tightened at time `t` by its own margin `ρ_i(t) = κ_i min(δ̂(t), ρ)` (§6.3, §6.5) instead of
//! the constant `ρ_i`, so that `x_d(t) ± ρ_i(t)` stays inside the model's bounds `[l_i, u_i]`:
//!
//! ```text
//! l_i + ρ_i(t) ≤ x_d,i(t) ≤ u_i − ρ_i(t).
//! ```
//!
//! A problem keeps its `state_bounds` as the tightest of these (`ρ_i` at its largest over time,
//! which every check that does not know the time may use), and a planner that knows a knot's
//! time widens each bound by `w_i = max_t ρ_i(t) − ρ_i(knot) ≥ 0`
//! ([`PlanningProblem::state_widening`]).

use serde::{Deserialize, Serialize};

use super::problem::{PlanningProblem, TubeProfile};
use crate::error::{Error, Result};
use crate::numerics::Bounds;

/// The model's state bounds and each coordinate's margin `ρ_i(t)` over time.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StateTube {
    /// The model's bounds, before any tightening.
    bounds: Bounds,
    /// `ρ_i(t)` per coordinate (read as [`TubeProfile::radius_at`] reads it).
    margins: Vec<TubeProfile>,
    /// `max_t ρ_i(t)` per coordinate.
    largest: Vec<f64>,
}

impl StateTube {
    /// The tube of `margins` (one per coordinate of `bounds`); refused when the counts
    /// differ or a margin is negative or not finite.
    pub fn new(bounds: Bounds, margins: Vec<TubeProfile>) -> Result<Self> {
        if margins.len() != bounds.dim() {
            return Err(Error::Dimension {
                what: "state tube margins".into(),
                expected: bounds.dim(),
                got: margins.len(),
            });
        }
        for (i, m) in margins.iter().enumerate() {
            let values: Vec<f64> = match m {
                TubeProfile::Constant(r) => vec![*r],
                TubeProfile::Decaying { rho, samples } => std::iter::once(*rho)
                    .chain(samples.iter().flat_map(|&(t, r)| [t, r]))
                    .collect(),
            };
            if let Some(v) = values.iter().find(|v| !(v.is_finite() && **v >= 0.0)) {
                return Err(Error::setting(
                    "rho_coordinates",
                    format!(
                        "the margin of state coordinate {i} has a time or radius {v}, expected finite and ≥ 0"
                    ),
                ));
            }
        }
        let largest = margins
            .iter()
            .map(|m| m.max_over(0.0, f64::INFINITY))
            .collect();
        Ok(Self {
            bounds,
            margins,
            largest,
        })
    }

    /// The model's bounds, before any tightening.
    pub fn bounds(&self) -> &Bounds {
        &self.bounds
    }

    /// `max_t ρ_i(t)` per coordinate: the margins of the tightest bounds.
    pub fn largest(&self) -> &[f64] {
        &self.largest
    }

    /// `ρ_i(t)` (0 for a coordinate the tube does not have).
    pub fn margin_at(&self, i: usize, t: f64) -> f64 {
        self.margins.get(i).map_or(0.0, |m| m.radius_at(t))
    }

    /// The largest `ρ_i` over `[t0, t1]` (0 for a coordinate the tube does not have).
    pub fn margin_over(&self, i: usize, t0: f64, t1: f64) -> f64 {
        self.margins.get(i).map_or(0.0, |m| m.max_over(t0, t1))
    }

    /// `[l_i + ρ_i(t), u_i − ρ_i(t)]`.
    pub fn bounds_at(&self, i: usize, t: f64) -> (f64, f64) {
        let m = self.margin_at(i, t);
        (self.bounds.lower[i] + m, self.bounds.upper[i] - m)
    }
}

impl<'a> PlanningProblem<'a> {
    /// The model's state bounds tightened at each time `t` by `margins[i]` read at `t`
    /// (`ρ_i(t)`; replacing the state tightening of [`PlanningProblem::new`] and
    /// [`PlanningProblem::with_margins`]): `state_bounds` become the tightest of them, the
    /// model's bounds tightened by `max_t ρ_i(t)`. The input bounds are left as they are.
    pub fn with_state_margins(mut self, margins: Vec<TubeProfile>) -> Result<Self> {
        let system = self.model.system();
        let tube = StateTube::new(system.state_bounds(), margins)?;
        let largest = nalgebra::DVector::from_column_slice(tube.largest());
        self.state_bounds = tube.bounds().tightened(&largest).map_err(|_| {
            Error::setting(
                "rho_coordinates",
                format!(
                    "the decaying tube's largest coordinate margins {:?} leave no admissible state inside the model's bounds",
                    tube.largest()
                ),
            )
        })?;
        self.state_tube = Some(tube);
        Ok(self)
    }

    /// The bounds on state coordinate `i` at time `t`: `[l_i + ρ_i(t), u_i − ρ_i(t)]` with a
    /// state tube, otherwise `state_bounds`'.
    pub fn state_bounds_at(&self, i: usize, t: f64) -> (f64, f64) {
        match &self.state_tube {
            Some(tube) => tube.bounds_at(i, t),
            None => (self.state_bounds.lower[i], self.state_bounds.upper[i]),
        }
    }

    /// How far the bounds on coordinate `i` tightened by the largest `ρ_i` over `[t0, t1]`
    /// lie outside `state_bounds`: `max_t ρ_i(t) − max_{[t0, t1]} ρ_i ≥ 0` (0 without a
    /// state tube).
    pub fn state_widening(&self, i: usize, t0: f64, t1: f64) -> f64 {
        self.state_tube.as_ref().map_or(0.0, |tube| {
            let largest = tube.largest().get(i).copied().unwrap_or(0.0);
            (largest - tube.margin_over(i, t0, t1)).max(0.0)
        })
    }

    /// Whether the constraints depend on time (a decaying position tube or a state tube):
    /// when not, a plan's admissibility does not depend on when it passes.
    pub fn is_time_varying(&self) -> bool {
        !self.tube.is_constant() || self.state_tube.is_some()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn decaying(rho: f64, samples: &[(f64, f64)]) -> TubeProfile {
        TubeProfile::Decaying {
            rho,
            samples: samples.to_vec(),
        }
    }

    /// The largest radius over an interval is the largest of the piecewise-linear reading
    /// on a fine grid (an independent evaluation) to within the grid's resolution (the
    /// reading's slope is at most 0.3 per s), capped by `ρ` and held after the last sample.
    #[test]
    fn the_largest_radius_over_an_interval_matches_a_fine_grid() {
        let tube = decaying(0.5, &[(0.0, 0.6), (1.0, 0.3), (2.0, 0.35), (3.0, 0.1)]);
        for &(t0, t1) in &[(0.0, 0.5), (0.5, 1.5), (1.2, 2.5), (2.5, 3.5), (3.2, 9.0)] {
            let step = (t1 - t0) / 10_000.0;
            let grid = (0..=10_000)
                .map(|k| tube.radius_at(t0 + step * k as f64))
                .fold(0.0, f64::max);
            let max = tube.max_over(t0, t1);
            assert!(
                grid <= max + 1e-12 && max - grid <= 0.3 * step,
                "[{t0}, {t1}]"
            );
        }
        assert_eq!(tube.max_over(3.5, f64::INFINITY), 0.1);
        assert_eq!(TubeProfile::Constant(0.2).max_over(0.0, 1.0), 0.2);
    }

    #[test]
    fn bad_margins_are_refused_and_bounds_follow_the_margin() {
        let b = Bounds::new(
            nalgebra::DVector::from_vec(vec![-1.0, 0.0]),
            nalgebra::DVector::from_vec(vec![1.0, 2.0]),
        )
        .unwrap();
        assert!(StateTube::new(b.clone(), vec![TubeProfile::Constant(0.1)]).is_err());
        let nan = vec![
            TubeProfile::Constant(0.1),
            decaying(0.2, &[(0.0, f64::NAN)]),
        ];
        assert!(StateTube::new(b.clone(), nan).is_err());
        let ok = vec![
            TubeProfile::Constant(0.1),
            decaying(0.4, &[(0.0, 0.4), (1.0, 0.2)]),
        ];
        let tube = StateTube::new(b, ok).unwrap();
        assert_eq!(tube.largest(), &[0.1, 0.4]);
        let (lo, hi) = tube.bounds_at(1, 0.5);
        assert!((lo - 0.3).abs() < 1e-15 && (hi - 1.7).abs() < 1e-15);
    }
}
