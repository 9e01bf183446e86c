//! The world-file schema as serde types (README.md, "World files"). Every table denies unknown fields;
//! every default is written here, next to the field it fills.

use std::collections::BTreeMap;
use std::path::PathBuf;

use serde::{Deserialize, Serialize};

use super::components::{FilterSpec, KernelSpec, PlannerSpec, SystemSpec, UncertaintySpec};
use crate::ccm::SynthesisRequest;
use crate::certify::CertificateTargets;
use crate::experiment::{InitialErrorDraw, Mode, SimulationSettings};
use crate::gp::{HyperparameterFit, PriorBound};
use crate::l1::AdaptationLaw;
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
    pub certificate: CertificateTargets,
    /// The motion planner.
    #[serde(default)]
    pub planner: Option<Box<dyn PlannerSpec>>,
    /// Plant integration settings.
    #[serde(default)]
    pub simulation: SimulationSettings,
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
    pub synthesize: Option<SynthesisRequest>,
    /// Load a metric JSON written by `cl1 metric synth` (relative to the world file).
    #[serde(default)]
    pub file: Option<PathBuf>,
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
    pub fit: Option<HyperparameterFit>,
    /// Input-space directions the uncertainty acts along, one row of length `m` each (e.g.
    /// `[[1.0, 1.0]]` for a force on a quadrotor's thrust axis split over both rotors):
    /// `h(x) = E η(x)` with `E` their orthonormal basis. One GP per component of `η`, and the
    /// L1 estimate is projected onto `span E` (default: every input channel).
    #[serde(default)]
    pub directions: Option<Vec<Vec<f64>>>,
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
