//! The world-file schema as serde types (README.md, "World files"). Every table denies unknown fields;
//! every default is written here, next to the field it fills.

use std::collections::BTreeMap;
use std::path::PathBuf;

use serde::{Deserialize, Serialize};

use super::components::{FilterSpec, KernelSpec, PlannerSpec, SystemSpec, UncertaintySpec};
use crate::world::{Region, Shape};

/// A whole world file.
#[derive(Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WorldFile {
    /// Experiment name (the default output directory is `out/<name>/`).
    pub name: String,
    /// One line saying what the experiment shows.
    #[serde(default)]
    pub description: String,
    /// Master seed of every random choice (data, initial conditions, sampling planners).
    #[serde(default)]
    pub seed: u64,
    /// The robot model.
    pub system: Box<dyn SystemSpec>,
    /// What the simulator uses and the controller never sees.
    #[serde(default)]
    pub truth: Option<Box<dyn UncertaintySpec>>,
    /// Obstacles, bounds, start and goal.
    pub world: WorldSection,
    /// The contraction metric: synthesised, or loaded from a file.
    #[serde(default)]
    pub metric: Option<MetricSection>,
    /// GP learning settings.
    #[serde(default)]
    pub learning: Option<LearningSection>,
    /// Tracking controller settings.
    #[serde(default)]
    pub controller: Option<ControllerSection>,
    /// The tube targets of the certificate.
    #[serde(default)]
    pub certificate: CertificateSection,
    /// The motion planner.
    #[serde(default)]
    pub planner: Option<Box<dyn PlannerSpec>>,
    /// Plant integration settings.
    #[serde(default)]
    pub simulation: SimulationSection,
    /// Monte Carlo settings.
    #[serde(default)]
    pub experiment: ExperimentSection,
    /// Work ceilings raised (or lowered) deliberately; the defaults are
    /// [`crate::limits::Limits::default`].
    #[serde(default)]
    pub limits: crate::limits::Limits,
    /// Plugin libraries that `type = "plugin"` components name (loaded before any component
    /// is built; nothing else is loaded).
    #[serde(default)]
    pub plugins: Vec<PluginEntry>,
}

/// `[[plugins]]`: one plugin library.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PluginEntry {
    /// The name components use (`plugin = "…"`).
    pub name: String,
    /// The library, relative to the world file; the platform's `lib` prefix and extension are
    /// added when the path as written is not a file.
    pub path: PathBuf,
    /// SHA-256 of the library file (hex); a mismatch refuses to load it.
    #[serde(default)]
    pub sha256: Option<String>,
}

/// `[world]`.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WorldSection {
    /// The rectangle the experiment lives in.
    pub bounds: Region,
    /// The full initial state `x_d(0)` (length `n`).
    pub start: Vec<f64>,
    /// The goal disc.
    pub goal: GoalSection,
    /// Obstacles.
    #[serde(default)]
    pub obstacles: Vec<Shape>,
}

/// `[world.goal]`.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GoalSection {
    /// Centre.
    pub position: Vec<f64>,
    /// Radius.
    pub radius: f64,
}

/// `[metric]`: exactly one of `synthesize` and `file`.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MetricSection {
    /// Synthesise the metric by SDP.
    #[serde(default)]
    pub synthesize: Option<SynthesisSection>,
    /// Load a metric JSON written by `cl1 metric synth` (relative to the world file).
    #[serde(default)]
    pub file: Option<PathBuf>,
}

/// The basis of the dual metric `W(x) = Σ φ_k(x) W_k` (theory.md §4).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum BasisKind {
    /// A constant metric.
    Constant,
    /// Monomials of the non-actuated coordinates up to `degree`.
    Polynomial,
    /// The car's trigonometric/rational basis (theory.md §4.4).
    CarTrig,
}

/// `[metric.synthesize]`.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SynthesisSection {
    /// The basis.
    pub basis: BasisKind,
    /// Contraction rate `λ > 0`.
    pub lambda: f64,
    /// Polynomial degree (for `basis = "polynomial"`; default 2).
    #[serde(default = "default_degree")]
    pub degree: u32,
    /// Cap on the condition number `w̄/w̲` of `W` (the tube's initial-error factor is
    /// `√(ᾱ/α̲)`); default: the system preset's.
    #[serde(default)]
    pub condition_cap: Option<f64>,
}

fn default_degree() -> u32 {
    2
}

/// `[learning]`.
#[derive(Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LearningSection {
    /// One kernel configuration, used for every output of `h`.
    pub kernel: Box<dyn KernelSpec>,
    /// Data-set sizes to learn from, in order (0 = prior only).
    #[serde(default = "default_batches")]
    pub batches: Vec<usize>,
    /// Measurement-noise standard deviation `σ` of the data (theory.md §1.4).
    #[serde(default = "default_noise_std")]
    pub noise_std: f64,
    /// Failure probability `δ` of the uniform error bound (theory.md §3).
    #[serde(default = "default_delta")]
    pub delta: f64,
    /// State coordinates the GP sees (default: all).
    #[serde(default)]
    pub inputs: Option<Vec<usize>>,
    /// Known deterministic bounds on `‖h‖` and `‖∂h/∂x‖` over the state bounds (seed
    /// Assumption 2). Without data they cap the GP prior's bound; a batch with mean `ν` needs
    /// `h − ν`, capped by `value + sup‖ν‖` and `jacobian + sup‖∂ν/∂x‖`.
    #[serde(default)]
    pub prior_bound: Option<PriorBound>,
    /// Where the hyperparameters come from: absent, the kernel's values as written
    /// (`given`); present, a maximum-likelihood fit on a separate data set of the truth,
    /// independent of every batch (the uniform error bound needs hyperparameters that do not
    /// depend on the data it is computed from). Every batch then uses the same frozen values.
    #[serde(default)]
    pub fit: Option<FitSection>,
    /// Input-space directions the uncertainty acts along, one row of length `m` each (e.g.
    /// `[[1.0, 1.0]]` for a force on a quadrotor's thrust axis split over both rotors):
    /// `h(x) = E η(x)` with `E` their orthonormal basis. One GP per component of `η`, and the
    /// L1 estimate is projected onto `span E` (default: every input channel).
    #[serde(default)]
    pub directions: Option<Vec<Vec<f64>>>,
}

/// `[learning.prior_bound]`: `sup ‖h‖ ≤ value`, `sup ‖∂h/∂x‖ ≤ jacobian`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PriorBound {
    /// Bound on `‖h(x)‖`.
    pub value: f64,
    /// Bound on `‖∂h/∂x(x)‖`.
    pub jacobian: f64,
}

/// `[learning.fit]`: the hyperparameters are fitted once, on `size` samples of the truth drawn
/// with their own `seed`, and frozen before any batch is learned.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FitSection {
    /// Points of the separate fitting data set.
    pub size: usize,
    /// Seed of that data set (default: a stream of the experiment seed distinct from the
    /// batches'); it must differ from the experiment's seed.
    #[serde(default)]
    pub seed: Option<u64>,
    /// Starts of the likelihood maximisation.
    #[serde(default = "default_fit_restarts")]
    pub restarts: usize,
    /// Fit the noise `σ` too (default: keep `noise_std`).
    #[serde(default)]
    pub noise: bool,
}

fn default_fit_restarts() -> usize {
    3
}

fn default_batches() -> Vec<usize> {
    vec![0, 25, 100]
}
fn default_noise_std() -> f64 {
    0.01
}
fn default_delta() -> f64 {
    0.01
}

/// `[controller]`.
#[derive(Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ControllerSection {
    /// Control rate (Hz).
    #[serde(default = "default_rate")]
    pub rate_hz: f64,
    /// The L1 augmentation.
    pub l1: L1Section,
}

fn default_rate() -> f64 {
    1000.0
}

/// The adaptation law (theory.md §5.2, §5.3).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum AdaptationLaw {
    /// Projection-based law with rate `Γ`.
    Projection,
    /// Piecewise-constant law with `T_s` = the control period.
    PiecewiseConstant,
}

/// `[controller.l1]`.
#[derive(Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct L1Section {
    /// The adaptation law.
    pub law: AdaptationLaw,
    /// Predictor pole: `A_m = −a_s I` (default 10).
    #[serde(default = "default_a_s")]
    pub a_s: f64,
    /// Adaptation rate `Γ` (required by `law = "projection"`).
    #[serde(default)]
    pub adaptation_rate: Option<f64>,
    /// The low-pass filter `C(s)`.
    pub filter: Box<dyn FilterSpec>,
}

fn default_a_s() -> f64 {
    10.0
}

/// `[certificate]`: the targets of the prior-only design (theory.md §6.4 step 2). The filter
/// bandwidth `ω` is the world's `[controller.l1.filter]` one, checked against `ε`; the
/// learned batches are then re-certified with `ω` and `T_s`/`Γ` fixed (step 8).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CertificateSection {
    /// Target `ε` of the filter condition `ζ_ω ≤ ε` (m, default 0.3).
    #[serde(default = "default_epsilon")]
    pub epsilon: f64,
    /// Target `ρ_a` of the adaptation condition `ζ_Γ` / `ζ_Ts ≤ ρ_a` (m, default 0.15).
    #[serde(default = "default_rho_a")]
    pub rho_a: f64,
    /// How the certificate's suprema are taken: `rigorous` (default: branch and bound with
    /// proven cell bounds wherever the system, the metric and the kernel allow, sampled and
    /// labelled elsewhere) or `sampled` (seeded random samples throughout, for comparison).
    #[serde(default)]
    pub suprema: Suprema,
}

/// How the certificate's suprema are taken.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Suprema {
    /// Proven bounds wherever available.
    #[default]
    Rigorous,
    /// Sampled maxima throughout.
    Sampled,
}

fn default_epsilon() -> f64 {
    0.3
}
fn default_rho_a() -> f64 {
    0.15
}

impl Default for CertificateSection {
    fn default() -> Self {
        Self {
            epsilon: default_epsilon(),
            rho_a: default_rho_a(),
            suprema: Suprema::Rigorous,
        }
    }
}

/// `[simulation]`.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SimulationSection {
    /// Plant RK4 step (s, default 0.001).
    #[serde(default = "default_plant_step")]
    pub plant_step: f64,
    /// Noise on the state the controller measures (default 0).
    #[serde(default)]
    pub measurement_noise_std: f64,
    /// Clamp inputs to the system's bounds (default true; saturation voids the guarantee).
    #[serde(default = "yes")]
    pub saturate_inputs: bool,
    /// Extra time simulated after the plan ends (s, default 1).
    #[serde(default = "one_second")]
    pub extra_time: f64,
}

fn default_plant_step() -> f64 {
    0.001
}
fn yes() -> bool {
    true
}
fn one_second() -> f64 {
    1.0
}

impl Default for SimulationSection {
    fn default() -> Self {
        Self {
            plant_step: default_plant_step(),
            measurement_noise_std: 0.0,
            saturate_inputs: true,
            extra_time: one_second(),
        }
    }
}

/// The tracking modes the experiments compare.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Mode {
    /// CCM law on the nominal model, no adaptation, tracking the plan of mode `cl1` (the
    /// paper's Figs. 4a and 4b differ only in the controller).
    Ccm,
    /// CCM law on the nominal model, no adaptation, tracking its own plan, made with the
    /// nominal CCM tube `√(ᾱ/α̲) r₀` (it assumes no uncertainty).
    CcmOwnPlan,
    /// CCM + L1 with prior-only bounds.
    Cl1,
    /// Learned mean in planner and controller, L1 with the GP bounds.
    Cl1Gp,
}

impl Mode {
    /// The mode's name as written in files.
    pub fn as_str(&self) -> &'static str {
        match self {
            Mode::Ccm => "ccm",
            Mode::CcmOwnPlan => "ccm_own_plan",
            Mode::Cl1 => "cl1",
            Mode::Cl1Gp => "cl1_gp",
        }
    }

    /// Every mode, in the order the experiments report them.
    pub const ALL: [Mode; 4] = [Mode::Ccm, Mode::CcmOwnPlan, Mode::Cl1, Mode::Cl1Gp];

    /// The mode named `name` (as written in files), if any.
    pub fn from_name(name: &str) -> Option<Mode> {
        Self::ALL.into_iter().find(|m| m.as_str() == name)
    }

    /// Whether the mode runs the CCM law alone (no certificate).
    pub fn is_baseline(&self) -> bool {
        matches!(self, Mode::Ccm | Mode::CcmOwnPlan)
    }
}

/// `[experiment]`.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ExperimentSection {
    /// Modes to run (default all four).
    #[serde(default = "all_modes")]
    pub modes: Vec<Mode>,
    /// Monte Carlo runs per mode (default 10, as the paper).
    #[serde(default = "ten")]
    pub runs: usize,
    /// Half-widths of the uniform initial error per state name; `position` sets both
    /// position coordinates. Unlisted states start exactly on the plan.
    #[serde(default)]
    pub initial_error: BTreeMap<String, f64>,
    /// How the initial errors are drawn from that box (default `uniform`).
    #[serde(default)]
    pub initial_error_draw: InitialErrorDraw,
}

/// How a Monte Carlo run draws its initial error `e = x₀ − x_d(0)` from the box of
/// half-widths `w` (`r₀ = ‖w‖` is what the certificate assumes).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum InitialErrorDraw {
    /// Uniform in the box.
    #[default]
    Uniform,
    /// A uniformly chosen vertex `±w` of the box: `‖e‖ = r₀`, the worst initial error the
    /// certificate covers.
    Vertices,
    /// Even runs uniform in the box, odd runs at a vertex.
    Mixed,
}

fn all_modes() -> Vec<Mode> {
    Mode::ALL.to_vec()
}
fn ten() -> usize {
    10
}

impl Default for ExperimentSection {
    fn default() -> Self {
        Self {
            modes: all_modes(),
            runs: ten(),
            initial_error: BTreeMap::new(),
            initial_error_draw: InitialErrorDraw::Uniform,
        }
    }
}
