//! The checked experiment: a world file parsed, every component built, every field
//! validated, before anything runs. Bad input is one [`SpecError`] naming the file, line,
//! column and field.

use std::path::{Path, PathBuf};
use std::sync::Arc;

use nalgebra::{DVector, Point2};

use super::error::SpecError;
use super::locate::{Locator, line_column};
use super::schema::{
    AdaptationLaw, CertificateSection, Mode, SimulationSection, SynthesisSection, WorldFile,
};
use super::{trust, validate};
use crate::error::{Error, Result};
use crate::kernel::Kernel;
use crate::l1::Filter;
use crate::plan::{GoalRegion, Planner};
use crate::plugin::trust::PluginTrust;
use crate::system::{ControlAffineSystem, Uncertainty};
use crate::world::World;

/// Where the metric comes from.
#[derive(Debug, Clone)]
pub enum MetricSource {
    /// Synthesise it (issue: contraction metrics).
    Synthesize(SynthesisSection),
    /// Load it from this file (resolved relative to the world file).
    File(PathBuf),
}

/// Checked `[learning]`.
#[derive(Debug)]
pub struct LearningSettings {
    /// The kernel (initial hyperparameters), one copy per output of `h`.
    pub kernel: Box<dyn Kernel>,
    /// Data-set sizes, in order.
    pub batches: Vec<usize>,
    /// Data noise `σ`.
    pub noise_std: f64,
    /// Failure probability `δ`.
    pub delta: f64,
    /// State coordinates the GP sees.
    pub inputs: Vec<usize>,
    /// Known deterministic bounds on `‖h‖`, `‖∂h/∂x‖`.
    pub prior_bound: Option<super::schema::PriorBound>,
    /// The separate hyperparameter fit, or `None` for the kernel's given values.
    pub fit: Option<super::schema::FitSection>,
    /// `E` (`m × q`, orthonormal columns): `h = Eη`; `None` is `E = I_m`.
    pub directions: Option<nalgebra::DMatrix<f64>>,
}

impl LearningSettings {
    /// The number of GP outputs `q` (components of `η`) for `m` input channels.
    pub fn outputs(&self, m: usize) -> usize {
        self.directions.as_ref().map_or(m, |e| e.ncols())
    }
}

/// Checked `[controller]`.
#[derive(Debug)]
pub struct ControllerSettings {
    /// Control rate (Hz).
    pub rate_hz: f64,
    /// Control period `T_s = 1/rate` (s), an integer multiple of the plant step.
    pub control_period: f64,
    /// The adaptation law.
    pub law: AdaptationLaw,
    /// Predictor pole `a_s` (`A_m = −a_s I`).
    pub a_s: f64,
    /// Adaptation rate `Γ` (projection law).
    pub adaptation_rate: Option<f64>,
    /// The low-pass filter.
    pub filter: Box<dyn Filter>,
}

/// Checked `[experiment]`.
#[derive(Debug, Clone)]
pub struct MonteCarlo {
    /// Modes to run.
    pub modes: Vec<Mode>,
    /// Runs per mode.
    pub runs: usize,
    /// Half-widths of the initial-error box, per state coordinate.
    pub initial_error: DVector<f64>,
    /// How the errors are drawn from it.
    pub initial_error_draw: super::schema::InitialErrorDraw,
}

/// A validated experiment, ready to run.
#[derive(Debug)]
pub struct Experiment {
    /// Experiment name.
    pub name: String,
    /// One-line description.
    pub description: String,
    /// The world file it came from.
    pub file: PathBuf,
    /// SHA-256 of the world file's bytes (hex).
    pub file_hash: String,
    /// Master seed.
    pub seed: u64,
    /// The robot model.
    pub system: Arc<dyn ControlAffineSystem>,
    /// The simulator's true uncertainty.
    pub truth: Option<Arc<dyn Uncertainty>>,
    /// Obstacles and bounds.
    pub world: World,
    /// `x_d(0)`.
    pub start: DVector<f64>,
    /// The goal region.
    pub goal: GoalRegion,
    /// The metric's source.
    pub metric: Option<MetricSource>,
    /// Learning settings.
    pub learning: Option<LearningSettings>,
    /// Controller settings.
    pub controller: Option<ControllerSettings>,
    /// The certificate's targets.
    pub certificate: CertificateSection,
    /// The planner.
    pub planner: Option<Box<dyn Planner>>,
    /// Plant integration settings.
    pub simulation: SimulationSection,
    /// Monte Carlo settings.
    pub monte_carlo: MonteCarlo,
    /// The work ceilings (`[limits]`, else the defaults).
    pub limits: crate::limits::Limits,
}

/// Reading and checking world files.
impl Experiment {
    /// Reads and validates the world file at `path`, opening only the plugin libraries that
    /// are pinned with a matching `sha256` (see [`Experiment::load_trusting`]).
    pub fn load(path: impl AsRef<Path>) -> Result<Self> {
        Self::load_trusting(path, &PluginTrust::pinned_only())
    }

    /// Reads and validates the world file at `path`. Its plugin libraries are opened only
    /// when `trust` allows every one of them (issue #20, [`crate::plugin::trust`]); otherwise
    /// the file is refused with [`Error::Untrusted`] before any library is opened.
    pub fn load_trusting(path: impl AsRef<Path>, trust: &PluginTrust) -> Result<Self> {
        let path = path.as_ref();
        let src = read_source(path)?;
        Self::parse_trusting(&src, path, trust)
    }

    /// Validates world-file text `src`; `path` names it in messages and anchors relative
    /// paths inside it. Opens only pinned plugin libraries (see [`Experiment::load`]).
    pub fn parse(src: &str, path: &Path) -> Result<Self> {
        Self::parse_trusting(src, path, &PluginTrust::pinned_only())
    }

    /// [`Experiment::parse`] under `trust` (see [`Experiment::load_trusting`]).
    pub fn parse_trusting(src: &str, path: &Path, trust: &PluginTrust) -> Result<Self> {
        let locator = Locator::new(src);
        let file: WorldFile =
            toml::from_str(src).map_err(|e| from_toml(&e, src, path, &locator))?;
        let admitted = trust::admit(path, &locator, &file.plugins, trust)?;
        if let Some(refusal) = trust::refusal(path, &locator, &admitted) {
            return Err(refusal.into());
        }
        let plugins = trust::bind(path, &locator, &admitted)?;
        let ctx = validate::Context {
            path,
            locator: &locator,
            plugins: &plugins,
        };
        let file_hash = crate::io::sha256_hex(src.as_bytes());
        validate::check(file, &ctx, file_hash)
    }

    /// The start position.
    pub fn start_position(&self) -> Point2<f64> {
        self.system.position(&self.start)
    }
}

/// The text of the world file at `path`.
pub(super) fn read_source(path: &Path) -> Result<String> {
    crate::io::read_text(path, crate::limits::MAX_DOCUMENT_BYTES).map_err(|e| {
        let mut err = SpecError::file(path, format!("cannot read the world file: {e}"));
        if let crate::io::TextError::NotUtf8 { line, column, .. } = e {
            (err.line, err.column) = (Some(line), Some(column));
        }
        err.into()
    })
}

/// A serde/TOML error as a [`SpecError`] with line, column and the field at that position.
pub(super) fn from_toml(
    e: &toml::de::Error,
    src: &str,
    path: &Path,
    locator: &Locator<'_>,
) -> Error {
    let mut err = SpecError::file(path, e.message().trim().to_string());
    if let Some(span) = e.span() {
        let mut field = locator.path_at(span.start);
        let mut position = line_column(src, span.start);
        // typetag reports an unknown `type` at the start of its table: point at the key.
        if e.message().contains("unknown variant")
            && let Some(f) = &field
        {
            let type_path = format!("{f}.type");
            if let Some(p) = locator.position_of(&type_path)
                && locator.span_of(&type_path) != locator.span_of(f)
            {
                position = p;
                field = Some(type_path);
            }
        }
        // Inside a typetag table the span is the table's start: find the unknown key itself.
        if let (Some(f), Some(name)) = (&field, unknown_field_name(e.message())) {
            let key_path = format!("{f}.{name}");
            if let Some(p) = locator.position_of(&key_path)
                && locator.span_of(&key_path) != locator.span_of(f)
            {
                position = p;
                field = Some(key_path);
            }
        }
        err.line = Some(position.0);
        err.column = Some(position.1);
        err.field = field;
    }
    err.into()
}

/// `X` in serde's "unknown field `X`, expected ..." message.
fn unknown_field_name(message: &str) -> Option<&str> {
    let rest = message.strip_prefix("unknown field `")?;
    rest.split('`').next()
}
