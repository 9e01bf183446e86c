//! ALTRO's settings, with the Altro.jl defaults (theory.md §8.1; `src/solver_opts.jl` of
//! `RoboticExplorationLab/Altro.jl`, whose `SolverOptions` give `cost_tolerance_intermediate
//! = 1e-4`, `gradient_tolerance_intermediate = 1`, a line-search interval `[1e-8, 10]`,
//! `iterations_inner = 300`, `iterations = 1000`, `iterations_outer = 30`; the `1e-3` and
//! `[1e-4, 10]` of an earlier design note differ from that file and are not used).

use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};

/// Solver options of [`super::Altro`]. Defaults follow Altro.jl where it has one.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct AltroSettings {
    /// Weight of `Q = q I` on `x − x_goal` at every knot.
    pub state_cost: f64,
    /// Weight of `R = r I` on `u − u_trim`.
    pub input_cost: f64,
    /// Weight of `Q_f = q_f I` on the final state.
    pub terminal_cost: f64,
    /// Weight `w_p` of the path term `½ (w_p/h) Σ_k ‖p_{k+1} − p_k‖²` (≈ `½ w_p ∫‖ṗ‖² dt`),
    /// which for a fixed horizon is smallest for the shortest path at uniform speed.
    pub path_cost: f64,
    /// Altro.jl `constraint_tolerance` for the solved status. Altro.jl's 1e-6 is reached
    /// after its projected-Newton polish, which is not implemented; 1e-4 is what the
    /// augmented-Lagrangian phase alone meets, and the safety margin absorbs it.
    pub constraint_tolerance: f64,
    /// Altro.jl `cost_tolerance`.
    pub cost_tolerance: f64,
    /// Altro.jl `cost_tolerance_intermediate`: the inner loop has converged when `|ΔJ|` is
    /// below it *and* the step is below `gradient_tolerance_intermediate`.
    pub cost_tolerance_intermediate: f64,
    /// Altro.jl `gradient_tolerance_intermediate`, on the step measure
    /// `mean_k max_i |d_{k,i}| / (|u_{k,i}| + 1)`.
    pub gradient_tolerance_intermediate: f64,
    /// Altro.jl `penalty_initial` (`μ₀`).
    pub penalty_initial: f64,
    /// Altro.jl `penalty_scaling` (`φ`).
    pub penalty_scaling: f64,
    /// Altro.jl `penalty_max` (`μ_max`).
    pub penalty_max: f64,
    /// Altro.jl `dual_max` (`|λ| ≤ λ_max`).
    pub dual_max: f64,
    /// Altro.jl `iterations_outer`.
    pub iterations_outer: usize,
    /// Altro.jl `iterations_inner`.
    pub iterations_inner: usize,
    /// Altro.jl `iterations` (total inner iterations).
    pub iterations: usize,
    /// Altro.jl `iterations_linesearch`.
    pub iterations_linesearch: usize,
    /// Line-search acceptance interval of `z` (Altro.jl `line_search_lower_bound`,
    /// `line_search_upper_bound`).
    #[serde(deserialize_with = "crate::world::pair::deserialize")]
    pub line_search_bounds: [f64; 2],
    /// Regularisation bounds `[ρ_min, ρ_max]` of the backward pass (Altro.jl `bp_reg_min`,
    /// `bp_reg_max`); failures multiply `ρ` by 10 (theory.md §8.1).
    #[serde(deserialize_with = "crate::world::pair::deserialize")]
    pub regularization_bounds: [f64; 2],
    /// Start from a straight-line state trajectory with slack controls (theory.md §8.1).
    pub infeasible_start: bool,
    /// Weight of the slack controls' cost in the infeasible start.
    pub slack_cost: f64,
    /// Extra clearance (m) the constraints keep beyond `ρ + r_vehicle`, so that the motion
    /// between knots and the final constraint tolerance stay clear (verification uses none).
    pub safety_margin: f64,
}

impl Default for AltroSettings {
    fn default() -> Self {
        Self {
            state_cost: 1e-2,
            input_cost: 1e-2,
            terminal_cost: 10.0,
            path_cost: 0.0,
            constraint_tolerance: 1e-4,
            cost_tolerance: 1e-4,
            cost_tolerance_intermediate: 1e-4,
            gradient_tolerance_intermediate: 1.0,
            penalty_initial: 1.0,
            penalty_scaling: 10.0,
            penalty_max: 1e8,
            dual_max: 1e8,
            iterations_outer: 30,
            iterations_inner: 300,
            iterations: 1000,
            iterations_linesearch: 20,
            line_search_bounds: [1e-8, 10.0],
            regularization_bounds: [1e-8, 1e8],
            infeasible_start: false,
            slack_cost: 1e2,
            safety_margin: 0.02,
        }
    }
}

impl AltroSettings {
    /// Checks every option, naming the first bad one.
    pub fn validate(&self) -> Result<()> {
        let positive = [
            ("state_cost", self.state_cost, true),
            ("input_cost", self.input_cost, false),
            ("terminal_cost", self.terminal_cost, true),
            ("path_cost", self.path_cost, true),
            ("constraint_tolerance", self.constraint_tolerance, false),
            ("cost_tolerance", self.cost_tolerance, false),
            (
                "cost_tolerance_intermediate",
                self.cost_tolerance_intermediate,
                false,
            ),
            (
                "gradient_tolerance_intermediate",
                self.gradient_tolerance_intermediate,
                false,
            ),
            ("penalty_initial", self.penalty_initial, false),
            ("penalty_max", self.penalty_max, false),
            ("dual_max", self.dual_max, false),
            ("slack_cost", self.slack_cost, false),
        ];
        for (name, v, zero_ok) in positive {
            if !(v.is_finite() && (v > 0.0 || (zero_ok && v == 0.0))) {
                let want = if zero_ok { "≥ 0" } else { "> 0" };
                return Err(Error::setting(
                    name,
                    format!("expected a finite number {want}, got {v}"),
                ));
            }
        }
        if !(self.penalty_scaling.is_finite() && self.penalty_scaling > 1.0) {
            return Err(Error::setting(
                "penalty_scaling",
                format!("expected a number > 1, got {}", self.penalty_scaling),
            ));
        }
        if !(self.safety_margin.is_finite() && self.safety_margin >= 0.0) {
            return Err(Error::setting(
                "safety_margin",
                format!("expected a length ≥ 0, got {}", self.safety_margin),
            ));
        }
        for (name, v) in [
            ("iterations_outer", self.iterations_outer),
            ("iterations_inner", self.iterations_inner),
            ("iterations", self.iterations),
            ("iterations_linesearch", self.iterations_linesearch),
        ] {
            if v == 0 {
                return Err(Error::setting(name, "expected at least 1 iteration"));
            }
        }
        let [lo, hi] = self.line_search_bounds;
        if !(lo > 0.0 && lo < 1.0 && hi > lo && hi.is_finite()) {
            return Err(Error::setting(
                "line_search_bounds",
                format!("expected 0 < lower < 1 and lower < upper, got [{lo}, {hi}]"),
            ));
        }
        let [lo, hi] = self.regularization_bounds;
        if !(lo > 0.0 && hi > lo && hi.is_finite()) {
            return Err(Error::setting(
                "regularization_bounds",
                format!("expected 0 < min < max, got [{lo}, {hi}]"),
            ));
        }
        Ok(())
    }
}
