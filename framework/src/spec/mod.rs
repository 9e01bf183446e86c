//! World files: the TOML schema, its components, and validation into a checked
//! [`Experiment`] before anything runs (README.md, "World files").
//!
//! Every table denies unknown fields; components (system, truth, kernel, filter, planner)
//! are chosen by `type` through typetag; geometry is a closed enum. A bad file gets one
//! [`SpecError`] naming the file, line, column and field. The `[[plugins]]` libraries are
//! admitted under the trust rule before any is opened (`trust.rs`, issue #20);
//! [`Experiment::inspect`] validates a file without its untrusted libraries (`cl1 check`) and
//! [`plan_pins`] pins them (`cl1 plugins pin`).

mod builtin;
mod components;

mod experiment;
mod inspect;
mod locate;
mod pin;
mod planners;
mod plugin_components;
mod readiness;
mod relocate;
mod schema;
mod summary;
mod trust;
mod validate;

pub use crate::input_error::SpecError;
pub use builtin::builtin_components;
pub use components::{
    FilterSpec, FirstOrderSpec, KernelSpec, PlannerSpec, SquaredExponentialSpec, SystemSpec,
    UncertaintySpec, kernel_by_name, system_by_name, system_of_metric,
};
pub use experiment::Experiment;
pub use inspect::{EntryReport, PartialCheck, Unvalidated, WorldCheck};
pub use locate::line_column;
pub use pin::{PinEntry, PinPlan, plan_pins};
pub use planners::{AltroSpec, BitStarSpec, Flag};
pub use plugin_components::{
    build_filter, build_kernel, build_planner, build_system, build_uncertainty,
};
pub use readiness::Command;
pub use schema::{
    ControllerSection, ExperimentSection, GoalSection, L1Section, LearningSection, MetricSection,
    PluginEntry, WorldFile, WorldSection,
};
pub use trust::AdmittedEntry;
