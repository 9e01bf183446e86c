//! World files: the TOML schema, its components, and validation into a checked
//! [`Experiment`] before anything runs (README.md, "World files").
//!
//! Every table denies unknown fields; components (system, truth, kernel, filter, planner)
//! are chosen by `type` through typetag; geometry is a closed enum. A bad file gets one
//! [`SpecError`] naming the file, line, column and field. The `[[plugins]]` libraries are
//! admitted under the trust rule before any is opened (`trust.rs`, issue #20);
//! [`Experiment::inspect`] validates a file without its untrusted libraries (`cl1 check`) and
//! [`plan_pins`] pins them (`cl1 plugins pin`).

mod components;
mod error;
mod experiment;
mod inspect;
mod locate;
mod pin;
mod readiness;
mod schema;
mod summary;
mod trust;
mod validate;
mod work;

pub use components::{
    FilterSpec, FirstOrderSpec, KernelSpec, PlannerSpec, SquaredExponentialSpec, SystemSpec,
    UncertaintySpec, kernel_by_name, system_by_name,
};
pub use error::SpecError;
pub use experiment::{ControllerSettings, Experiment, LearningSettings, MetricSource, MonteCarlo};
pub use inspect::{EntryReport, PartialCheck, Unvalidated, WorldCheck};
pub use locate::line_column;
pub use pin::{PinEntry, PinPlan, plan_pins};
pub use readiness::Command;
pub use schema::{
    AdaptationLaw, BasisKind, CertificateSection, ControllerSection, ExperimentSection, FitSection,
    GoalSection, InitialErrorDraw, L1Section, LearningSection, MetricSection, Mode, PluginEntry,
    PriorBound, SimulationSection, Suprema, SynthesisSection, WorldFile, WorldSection,
};
pub use trust::AdmittedEntry;
pub use work::WorkEstimate;
