//! The results of `cl1 run` (README.md, "Set up and run"): `results.json` as serde types. Everything here
//! is a deterministic function of the world file and the seed — no wall-clock times — so
//! the same seed gives byte-identical files for any number of worker threads.

use serde::{Deserialize, Serialize};

/// One Monte Carlo run of one mode.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunResult {
    /// The run's index `k` within its mode (runs with the same `k` share `x₀`).
    pub index: usize,
    /// The seed that drew `x₀`.
    pub seed: u64,
    /// The initial state.
    pub x0: Vec<f64>,
    /// Whether the vehicle's position came within the goal radius without a collision.
    pub reached_goal: bool,
    /// Whether the vehicle's disc touched an obstacle (the run ends there).
    pub collided: bool,
    /// Time of the collision (s).
    pub collision_time: Option<f64>,
    /// `max_t ‖x(t) − x_d(t)‖`.
    pub max_error: f64,
    /// `min_t` clearance between the vehicle's disc and the obstacles (m).
    pub min_clearance: f64,
    /// `max ‖x − x_d‖ / ρ`.
    pub max_error_over_rho: f64,
    /// Control samples with `‖x − x_d‖ > ρ`.
    pub tube_violations: usize,
    /// The first such sample's time (s).
    pub first_violation_time: Option<f64>,
    /// Control samples outside at least one decaying tube: `‖x − x_d‖ > ρ(t)`,
    /// `‖P(x − x_d)‖ > ρ_position(t)` or some `|x_i − x_d,i| > ρ_i(t)` (theory.md §9.7; the
    /// full-state count alone, what this counted before the per-direction tubes were
    /// watched, is [`RunResult::decaying_violations`]).
    pub uub_violations: usize,
    /// `‖x − x_d‖` at the end of the run.
    pub final_error: f64,
    /// `max_t E(x_d(t), x(t))`, the Riemannian energy of the geodesic (`√E/√α̲` bounds the
    /// error).
    pub max_energy: f64,
    /// Control steps simulated.
    pub steps: usize,
    /// `max_t ‖P(x − x_d)‖`, the position error.
    pub max_position_error: f64,
    /// `max ‖P(x − x_d)‖ / ρ_position`.
    pub max_position_error_over_rho_position: f64,
    /// Control samples with `‖P(x − x_d)‖ > ρ_position`.
    pub position_violations: usize,
    /// Per state coordinate, `max |x_i − x_d,i| / ρ_i`.
    pub max_coordinate_error_over_margin: Vec<f64>,
    /// Control samples with some `|x_i − x_d,i| > ρ_i`.
    pub coordinate_violations: usize,
    /// Control samples with `‖x − x_d‖ > ρ(t) = min(δ̂(ω, t), ρ)`, `t` the time since
    /// tracking started (theory.md §6.3).
    #[serde(default)]
    pub decaying_violations: usize,
    /// Control samples with `‖P(x − x_d)‖ > ρ_position(t) = κ_P ρ(t)` (theory.md §6.5).
    #[serde(default)]
    pub decaying_position_violations: usize,
    /// Control samples with some `|x_i − x_d,i| > ρ_i(t) = κ_i ρ(t)`.
    #[serde(default)]
    pub decaying_coordinate_violations: usize,
    /// `max_t ‖x − x_d‖ / ρ(t)`.
    #[serde(default)]
    pub max_error_over_decaying: f64,
    /// `max_t ‖P(x − x_d)‖ / ρ_position(t)`.
    #[serde(default)]
    pub max_position_error_over_decaying: f64,
    /// `max_{t, i} |x_i − x_d,i| / ρ_i(t)`.
    #[serde(default)]
    pub max_coordinate_error_over_decaying: f64,
    /// Control steps whose input the actuator limits clipped. In a certified mode one such
    /// step voids the guarantee (it assumes the input never saturates).
    pub saturated_steps: usize,
    /// A certified run whose input saturated: its tube was not guaranteed.
    pub guarantee_void: bool,
    /// Control steps whose geodesic solve the step's evaluation budget stopped
    /// (`GeodesicStatus::Capped`): the law used a curve that is not yet a geodesic, whose
    /// energy is an upper bound (theory.md §4.7, "With a curve that is not a geodesic").
    #[serde(default)]
    pub geodesic_capped: usize,
    /// Of those, the steps whose curve also failed the geodesic-quality check.
    #[serde(default)]
    pub geodesic_capped_poor_quality: usize,
    /// Control steps whose descended curve the controller replaced by the straight line
    /// because its energy had no bound or it was not shown to stay in the tube set (certified
    /// modes; theory.md §4.7, "Where the curve runs").
    #[serde(default)]
    pub geodesic_proof_fallbacks: usize,
    /// Control steps whose law energy is not a proven upper bound (the quadrature was used).
    /// Zero by construction in a certified mode while the state is in the tube set.
    #[serde(default)]
    pub geodesic_unproven_energy: usize,
    /// Control steps whose curve was not shown to stay in the tube set (an end point outside
    /// it: the state had left the set). Zero in a certified mode while the state is in its tubes.
    #[serde(default)]
    pub geodesic_outside_proven_set: usize,
}

/// What a mode's runs add up to.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ModeSummary {
    /// Runs.
    pub runs: usize,
    /// Runs that reached the goal.
    pub reached_goal: usize,
    /// Runs that collided.
    pub collisions: usize,
    /// Runs with at least one tube violation.
    pub runs_with_tube_violations: usize,
    /// Control samples outside `ρ`, over all runs.
    pub tube_violations: usize,
    /// `max` over runs of `max ‖x − x_d‖ / ρ`.
    pub max_error_over_rho: f64,
    /// Mean over runs of `max ‖x − x_d‖`.
    pub mean_max_error: f64,
    /// Runs with at least one sample outside a decaying tube (`ρ(t)`, `ρ_position(t)` or a
    /// `ρ_i(t)`: [`RunResult::uub_violations`] `> 0`).
    pub runs_with_uub_violations: usize,
    /// Runs with at least one sample outside `ρ_position`.
    pub runs_with_position_violations: usize,
    /// Runs with at least one sample outside a coordinate margin.
    pub runs_with_coordinate_violations: usize,
    /// `max` over runs of `max ‖P(x − x_d)‖ / ρ_position`.
    pub max_position_error_over_rho_position: f64,
    /// Runs whose input saturated at least once.
    pub saturated_runs: usize,
    /// Control steps with a saturated input, over all runs.
    pub saturated_steps: usize,
    /// Certified runs whose guarantee is void (their input saturated).
    pub guarantee_void: usize,
    /// Control steps whose geodesic solve the evaluation budget stopped, over all runs.
    #[serde(default)]
    pub geodesic_capped: usize,
    /// Of those, the steps whose curve also failed the geodesic-quality check.
    #[serde(default)]
    pub geodesic_capped_poor_quality: usize,
    /// Control steps, over all runs, whose curve was replaced by the straight line for the
    /// proof ([`RunResult::geodesic_proof_fallbacks`]).
    #[serde(default)]
    pub geodesic_proof_fallbacks: usize,
    /// Control steps, over all runs, whose law energy was not proven
    /// ([`RunResult::geodesic_unproven_energy`]).
    #[serde(default)]
    pub geodesic_unproven_energy: usize,
    /// Control steps, over all runs, whose curve was not shown to stay in the tube set.
    #[serde(default)]
    pub geodesic_outside_proven_set: usize,
    /// Runs that left `ρ`, `ρ_position` or a coordinate margin.
    pub runs_outside_a_tube: usize,
    /// One-sided 95 % Clopper–Pearson upper bound on the probability that a run leaves a
    /// tube, from these runs (to set against the certificate's `δ`).
    pub violation_rate_upper_95: Option<f64>,
    /// Runs with at least one sample above `ρ(t)`.
    #[serde(default)]
    pub runs_with_decaying_violations: usize,
    /// Runs with at least one sample outside `ρ_position(t)`.
    #[serde(default)]
    pub runs_with_decaying_position_violations: usize,
    /// Runs with at least one sample outside some `ρ_i(t)`.
    #[serde(default)]
    pub runs_with_decaying_coordinate_violations: usize,
    /// `max` over runs of `max_t ‖x − x_d‖ / ρ(t)`.
    #[serde(default)]
    pub max_error_over_decaying: f64,
    /// `max` over runs of `max_t ‖P(x − x_d)‖ / ρ_position(t)`.
    #[serde(default)]
    pub max_position_error_over_decaying: f64,
    /// Runs that left a uniform or a decaying tube (the decaying tubes lie inside the
    /// uniform ones, so these are the runs outside a decaying tube).
    #[serde(default)]
    pub runs_outside_a_decaying_tube: usize,
    /// One-sided 95 % Clopper–Pearson upper bound on the probability that a run leaves a
    /// decaying tube, from these runs (to set against the certificate's `δ`).
    #[serde(default)]
    pub decaying_violation_rate_upper_95: Option<f64>,
}

impl ModeSummary {
    /// The summary of `runs`.
    pub fn of(runs: &[RunResult]) -> Self {
        let count = |f: &dyn Fn(&RunResult) -> bool| runs.iter().filter(|r| f(r)).count();
        let max = |f: &dyn Fn(&RunResult) -> f64| runs.iter().map(f).fold(0.0, f64::max);
        let outside = count(&RunResult::outside_a_uniform_tube);
        let outside_decaying = count(&|r| r.outside_a_uniform_tube() || r.uub_violations > 0);
        Self {
            runs: runs.len(),
            reached_goal: runs.iter().filter(|r| r.reached_goal).count(),
            collisions: runs.iter().filter(|r| r.collided).count(),
            runs_with_tube_violations: runs.iter().filter(|r| r.tube_violations > 0).count(),
            tube_violations: runs.iter().map(|r| r.tube_violations).sum(),
            max_error_over_rho: runs
                .iter()
                .map(|r| r.max_error_over_rho)
                .fold(0.0, f64::max),
            mean_max_error: runs.iter().map(|r| r.max_error).sum::<f64>()
                / runs.len().max(1) as f64,
            runs_with_uub_violations: runs.iter().filter(|r| r.uub_violations > 0).count(),
            runs_with_position_violations: runs
                .iter()
                .filter(|r| r.position_violations > 0)
                .count(),
            runs_with_coordinate_violations: runs
                .iter()
                .filter(|r| r.coordinate_violations > 0)
                .count(),
            max_position_error_over_rho_position: runs
                .iter()
                .map(|r| r.max_position_error_over_rho_position)
                .fold(0.0, f64::max),
            saturated_runs: runs.iter().filter(|r| r.saturated_steps > 0).count(),
            saturated_steps: runs.iter().map(|r| r.saturated_steps).sum(),
            guarantee_void: runs.iter().filter(|r| r.guarantee_void).count(),
            geodesic_capped: runs.iter().map(|r| r.geodesic_capped).sum(),
            geodesic_proof_fallbacks: runs.iter().map(|r| r.geodesic_proof_fallbacks).sum(),
            geodesic_unproven_energy: runs.iter().map(|r| r.geodesic_unproven_energy).sum(),
            geodesic_outside_proven_set: runs.iter().map(|r| r.geodesic_outside_proven_set).sum(),
            geodesic_capped_poor_quality: runs.iter().map(|r| r.geodesic_capped_poor_quality).sum(),
            runs_outside_a_tube: outside,
            violation_rate_upper_95: super::clopper_pearson_upper(outside, runs.len(), 0.95),
            runs_with_decaying_violations: count(&|r| r.decaying_violations > 0),
            runs_with_decaying_position_violations: count(&|r| r.decaying_position_violations > 0),
            runs_with_decaying_coordinate_violations: count(&|r| {
                r.decaying_coordinate_violations > 0
            }),
            max_error_over_decaying: max(&|r| r.max_error_over_decaying),
            max_position_error_over_decaying: max(&|r| r.max_position_error_over_decaying),
            runs_outside_a_decaying_tube: outside_decaying,
            decaying_violation_rate_upper_95: super::clopper_pearson_upper(
                outside_decaying,
                runs.len(),
                0.95,
            ),
        }
    }
}

impl RunResult {
    /// Whether the run left `ρ`, `ρ_position` or a coordinate margin `ρ_i`.
    pub fn outside_a_uniform_tube(&self) -> bool {
        self.tube_violations > 0 || self.position_violations > 0 || self.coordinate_violations > 0
    }
}

/// A mode's plan.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PlanSummary {
    /// The mode label it belongs to.
    pub mode: String,
    /// The planner.
    pub planner: String,
    /// How it finished (`solved`, `max_iterations`, `infeasible`, `failed_verification`).
    pub status: String,
    /// Whether it may be tracked.
    pub solved: bool,
    /// Its cost (`null` if not finite).
    pub cost: Option<f64>,
    /// Duration (s).
    pub duration: f64,
    /// Planar path length (m).
    pub path_length: f64,
    /// The tube radius `ρ` the plan was made with (m): the mode's own, `cl1`'s for `ccm`.
    pub rho: f64,
    /// The position tube the obstacles were cleared by (m).
    pub rho_position: f64,
    /// `max ‖u_d‖` along the plan (the certificate assumed `≤ Δ_{u_d}`).
    pub max_input_norm: f64,
    /// Independent check: `min clearance − ρ_position − r_vehicle` (m).
    pub min_clearance_minus_rho: Option<f64>,
    /// Knots.
    pub knots: usize,
    /// The planner's own message, if any.
    pub detail: Option<String>,
}

/// One mode (and GP batch) of the experiment with its runs.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ModeResult {
    /// `ccm`, `cl1` or `cl1_gp`.
    pub name: String,
    /// Unique label: the name, with `_n<N>` for `cl1_gp` (used in file names).
    pub label: String,
    /// GP data points of the model (0: none).
    pub data_size: usize,
    /// The label of the mode whose plan it tracks (`cl1` for `ccm`; its own otherwise).
    pub plan_of: String,
    /// The tube radius the mode planned with and is monitored against (m).
    pub rho: f64,
    /// Its position part `ρ_position ≤ ρ` (the obstacle tube, m).
    pub rho_position: f64,
    /// Its margin per state coordinate `ρ_i ≤ ρ`.
    pub rho_coordinates: Vec<f64>,
    /// The planner's input bounds were tightened by these, per channel.
    pub input_margins: Vec<f64>,
    /// Whether `ρ` is certified (false for `ccm`: it ignores the uncertainty).
    pub certified: bool,
    /// Whether the plan respects the `Δ_{u_d}`, `Δ_{ẋ_d}` its certificate assumed.
    pub within_assumed_bounds: bool,
    /// Whether every constant of the mode's certificate is a proven bound (`null` for `ccm`):
    /// every constant of the argument for the loop the certificate covers proven, no more (the
    /// certificate's `covers` and `uncounted`; theory.md §0).
    pub certificate_rigorous: Option<bool>,
    /// The constants of its certificate that are not, with their methods.
    pub sampled_constants: Vec<String>,
    /// The filter bandwidth `ω` (rad/s; `null` for `ccm`).
    pub filter_bandwidth: Option<f64>,
    /// The decaying tubes `ρ(t)`, `ρ_position(t)`, `ρ_i(t)` over the mode's runs (plan
    /// duration plus `extra_time`), with the closed form's coefficients: the certificate's
    /// `min(δ̂(ω, t), ρ)`, or for `ccm`, `ccm_own_plan` the nominal `√(ᾱ/α̲) r₀ e^{−λt}`
    /// (`certified: false`). Read linearly between samples (theory.md §6.3).
    #[serde(default)]
    pub decaying: Option<crate::certify::DecayingTube>,
    /// The runs.
    pub runs: Vec<RunResult>,
    /// Their summary.
    pub summary: ModeSummary,
}

/// The whole `results.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ExperimentResults {
    /// World name and file hash.
    pub world: WorldInfo,
    /// cl1's version.
    pub version: String,
    /// The master seed.
    pub seed: u64,
    /// Monte Carlo runs per mode.
    pub runs_per_mode: usize,
    /// The `certificate.json` entries.
    pub certificates: Vec<serde_json::Value>,
    /// The GP bound `(N, Δ_h̃, Δ_∂h̃)` per data size (N = 0: prior).
    pub gp_bounds: Vec<GpBoundSummary>,
    /// One plan per mode.
    pub plans: Vec<PlanSummary>,
    /// The modes with their runs.
    pub modes: Vec<ModeResult>,
    /// Whether every certified mode planned, and every certified run stayed in all its
    /// tubes, hit nothing and never saturated its input (exit status 0).
    pub certified_runs_safe: bool,
    /// Why not, one phrase per problem of a certified mode (empty when safe).
    pub certified_failures: Vec<String>,
    /// The certified modes that could not be planned (so were not run), by label.
    pub unplanned_modes: Vec<String>,
    /// The prior design (targets, the `ω` and law they fixed).
    pub design: serde_json::Value,
    /// The GP hyperparameters every batch used and where they came from.
    pub hyperparameters: serde_json::Value,
}

/// The GP bounds of one data size.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct GpBoundSummary {
    /// `N`.
    pub data_size: usize,
    /// `Δ_h̃`.
    pub h_tilde: f64,
    /// `Δ_∂h̃`.
    pub h_tilde_jacobian: f64,
    /// `ρ` certified with it.
    pub rho: f64,
    /// `ρ_position` certified with it.
    pub rho_position: f64,
}

/// Which world the results are of.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct WorldInfo {
    /// `name`.
    pub name: String,
    /// SHA-256 of the world file.
    pub file_hash: String,
}
