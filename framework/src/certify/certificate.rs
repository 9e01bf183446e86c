//! The `TubeCertificate`: what the controller guarantees, and every number that went into it,
//! as JSON for the user's own planner. With probability `≥ 1 − δ` (the GP bound's event), for
//! all `t ≥ 0`: `‖x − x_d‖ ≤ ρ`, `‖P(x − x_d)‖ ≤ ρ_position` over the position coordinates,
//! `|x_i − x_d,i| ≤ ρ_i` per coordinate, and `‖x − x_d‖ ≤ δ̂(ω, t)` (decaying, capped at `ρ`) —
//! provided the input never saturates (the planner keeps `input_margins` free), the plan
//! respects the assumed `Δ_{u_d}`, `Δ_{ẋ_d}`, the state is measured without noise, and the
//! sampled constants (`certify::sampled_constants`) are the suprema they stand for
//! (docs/theory.md §6.6, "What the guarantee assumes"). The probability is over the GP model
//! of `h` with known hyperparameters (Assumption 4), and the statement is about the
//! continuous-time closed loop: the sampled-data terms of the loop as it runs are not counted
//! yet (`certify::UNCOUNTED`; theory.md §0, §6.6 (h)).

use serde::{Deserialize, Serialize};

use nalgebra::DMatrix;

use super::conditions::{derive, ultimate_bound};
use super::design::TubeSolution;
use super::directions::TubeDirections;
use super::experiment::HBounds;
use crate::error::Result;
use crate::plan::{TubeProfile, interpolate_samples};

/// Which bound forms the certificate relies on (`[SRC]`: from the named publication; `[DER]`:
/// derived for cl1 in theory.md, not the paper's unpublished statement).
pub const BOUND_FORMS: &[&str] = &[
    "GP uniform error bound: Lederer et al. 2019 Thm 3.1 with Thm 3.2 (square-root form) [SRC], Jacobian extension and confidence split theory.md §3.4-3.5 [DER]",
    "tube conditions zeta_omega, zeta_Gamma / zeta_Ts and rho = rho_r + rho_a: theory.md §6.3 [DER]",
    "projection-law prediction error: theory.md §5.6 [DER, rederived standard L1 argument]",
    "piecewise-constant-law estimation error: theory.md §5.3 [DER]",
    "uniform ultimate bound delta_hat(omega, T): theory.md §6.3 UUB [DER]",
];

/// A certified tube.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TubeCertificate {
    /// `ρ`.
    pub rho: f64,
    /// `ρ_r`.
    pub rho_r: f64,
    /// `ρ_a`.
    pub rho_a: f64,
    /// `ε`.
    pub epsilon: f64,
    /// Failure probability `δ` of the GP bounds (the tube holds with probability `≥ 1 − δ`).
    pub delta: f64,
    /// The full solution: `ω`, the law, every constant and derived quantity.
    pub solution: TubeSolution,
    /// `(t, δ̂(ω, t))` samples of the decaying ultimate bound, capped at `ρ`.
    pub uub: Vec<(f64, f64)>,
    /// The bound forms used.
    pub bound_forms: Vec<String>,
    /// SHA-256 of the metric description.
    pub metric_hash: String,
    /// SHA-256 of the GP data (empty for prior-only bounds).
    pub data_hash: String,
    /// `ρ_position = κ_P ρ ≤ ρ`: the bound on the position error `‖P(x − x_d)‖`, the tube
    /// obstacles are cleared by ([`TubeDirections`]).
    pub rho_position: f64,
    /// `ρ_i = κ_i ρ ≤ ρ`: the bound on `|x_i − x_d,i|` per state coordinate (empty: `ρ` in
    /// every coordinate).
    pub rho_coordinates: Vec<f64>,
    /// The factors `κ` and how they were obtained (absent: `κ = 1`).
    pub directions: Option<TubeDirections>,
    /// Per input channel, `Δ_{u_fb} + θ_max‖e_j‖` (`e_j` the channel's row of `E`): the share
    /// of the actuator range the feedback and the adaptive input may take, by which the
    /// planner's input bounds are tightened (empty: not computed).
    pub input_margins: Vec<f64>,
    /// `Δ_h̃`, `Δ_∂h̃` and where they came from (GP or prior plus mean).
    pub h_bounds: Option<HBounds>,
}

impl TubeCertificate {
    /// A certificate from a solution, with the UUB sampled at `times`.
    pub fn new(
        solution: TubeSolution,
        delta: f64,
        times: &[f64],
        metric_hash: String,
        data_hash: String,
    ) -> Result<Self> {
        let d = derive(&solution.constants, &solution.law)?;
        let uub = times
            .iter()
            .map(|&t| {
                (
                    t,
                    ultimate_bound(
                        &solution.constants,
                        &d,
                        &solution.law,
                        solution.omega,
                        solution.rho_a,
                        solution.initial_error,
                        t,
                    )
                    .min(solution.rho),
                )
            })
            .collect();
        let rho = solution.rho;
        Ok(Self {
            rho,
            rho_r: solution.rho_r,
            rho_a: solution.rho_a,
            epsilon: solution.epsilon,
            delta,
            solution,
            uub,
            bound_forms: BOUND_FORMS.iter().map(|s| s.to_string()).collect(),
            metric_hash,
            data_hash,
            rho_position: rho,
            rho_coordinates: Vec::new(),
            directions: None,
            input_margins: Vec::new(),
            h_bounds: None,
        })
    }

    /// The per-direction radii `κ ρ` of `directions` (math: [`TubeDirections`]).
    #[must_use = "a builder returns the changed value"]
    pub fn with_directions(mut self, directions: &TubeDirections) -> Self {
        self.rho_position = directions.position(self.rho);
        self.rho_coordinates = directions.coordinates(self.rho);
        self.directions = Some(directions.clone());
        self
    }

    /// The input margins `Δ_{u_fb} + θ_max‖e_j‖` for `m` channels with uncertainty directions
    /// `E` (`None`: `E = I`, `‖e_j‖ = 1`).
    #[must_use = "a builder returns the changed value"]
    pub fn with_input_margins(mut self, m: usize, directions: Option<&DMatrix<f64>>) -> Self {
        let (fb, theta) = (
            self.solution.constants.u_feedback,
            self.solution.derived.theta_max,
        );
        self.input_margins = (0..m)
            .map(|j| fb + theta * directions.map_or(1.0, |e| e.row(j).norm()))
            .collect();
        self
    }

    /// Records the `Δ_h̃`, `Δ_∂h̃` the solution used.
    #[must_use = "a builder returns the changed value"]
    pub fn with_h_bounds(mut self, h: HBounds) -> Self {
        self.h_bounds = Some(h);
        self
    }

    /// `δ̂(ω, t)` capped at `ρ`, interpolated from the samples (held after the last).
    pub fn radius_at(&self, t: f64) -> f64 {
        interpolate_samples(&self.uub, t).unwrap_or(self.rho)
    }

    /// The tube as a planner takes it: the sampled ultimate bound capped by `ρ`.
    pub fn tube_profile(&self) -> TubeProfile {
        TubeProfile::Decaying {
            rho: self.rho,
            samples: self.uub.clone(),
        }
    }
}
