//! The world-file side of `type = "plugin"`: [`PluginComponent`] registered under typetag's
//! name `plugin` for every component trait, and the `build_*` functions that build a
//! component spec, built-in or plugin, against the world file's [`PluginSet`].

use std::sync::Arc;

use super::{FilterSpec, KernelSpec, PlannerSpec, SystemSpec, UncertaintySpec};
use crate::error::{Error, Result};
use crate::kernel::Kernel;
use crate::l1::Filter;
use crate::plan::Planner;
use crate::plugin::standin::StandInUncertainty;
use crate::plugin::{PluginComponent, PluginSet};
use crate::system::{ControlAffineSystem, Uncertainty};

/// The error of building a plugin component without a world file's [`PluginSet`].
fn unbound(c: &PluginComponent) -> Error {
    Error::setting(
        "plugin",
        format!(
            "`{}` is resolved against a world file's [[plugins]]; build it with \
             cl1::spec::build_* and a PluginSet (as Experiment::load does)",
            c.plugin
        ),
    )
}

#[typetag::serde(name = "plugin")]
impl SystemSpec for PluginComponent {
    fn build(&self) -> Result<Arc<dyn ControlAffineSystem>> {
        Err(unbound(self))
    }
    fn plugin_component(&self) -> Option<&PluginComponent> {
        Some(self)
    }
}

#[typetag::serde(name = "plugin")]
impl UncertaintySpec for PluginComponent {
    fn build(&self, _system: &dyn ControlAffineSystem) -> Result<Arc<dyn Uncertainty>> {
        Err(unbound(self))
    }
    fn plugin_component(&self) -> Option<&PluginComponent> {
        Some(self)
    }
}

#[typetag::serde(name = "plugin")]
impl KernelSpec for PluginComponent {
    fn build(&self, _input_dim: usize) -> Result<Box<dyn Kernel>> {
        Err(unbound(self))
    }
    fn plugin_component(&self) -> Option<&PluginComponent> {
        Some(self)
    }
}

#[typetag::serde(name = "plugin")]
impl PlannerSpec for PluginComponent {
    fn build(&self) -> Result<Box<dyn Planner>> {
        Err(unbound(self))
    }
    fn plugin_component(&self) -> Option<&PluginComponent> {
        Some(self)
    }
}

#[typetag::serde(name = "plugin")]
impl FilterSpec for PluginComponent {
    fn build(&self) -> Result<Box<dyn Filter>> {
        Err(unbound(self))
    }
    fn plugin_component(&self) -> Option<&PluginComponent> {
        Some(self)
    }
}

/// The system a `[system]` spec describes: a built-in one, or a plugin's.
pub fn build_system(
    spec: &dyn SystemSpec,
    plugins: &PluginSet,
) -> Result<Arc<dyn ControlAffineSystem>> {
    match spec.plugin_component() {
        Some(p) => p.build_system(plugins),
        None => spec.build(),
    }
}

/// The uncertainty a `[truth]` spec describes, for `system` (a stand-in when `system` is
/// the stand-in of an unopened library: a truth is only checked against its system).
pub fn build_uncertainty(
    spec: &dyn UncertaintySpec,
    plugins: &PluginSet,
    system: &dyn ControlAffineSystem,
) -> Result<Arc<dyn Uncertainty>> {
    if plugins.is_stand_in(system) {
        let label = match spec.plugin_component() {
            Some(p) => p.stand_in_label(),
            None => format!("{} (for a system not opened)", spec.typetag_name()),
        };
        return Ok(StandInUncertainty::for_system(label, system));
    }
    match spec.plugin_component() {
        Some(p) => p.build_uncertainty(plugins, system),
        None => spec.build(system),
    }
}

/// The kernel a `[learning].kernel` spec describes, on `input_dim` inputs.
pub fn build_kernel(
    spec: &dyn KernelSpec,
    plugins: &PluginSet,
    input_dim: usize,
) -> Result<Box<dyn Kernel>> {
    match spec.plugin_component() {
        Some(p) => p.build_kernel(plugins, input_dim),
        None => spec.build(input_dim),
    }
}

/// The planner a `[planner]` spec describes.
pub fn build_planner(spec: &dyn PlannerSpec, plugins: &PluginSet) -> Result<Box<dyn Planner>> {
    match spec.plugin_component() {
        Some(p) => p.build_planner(plugins),
        None => spec.build(),
    }
}

/// The filter a `[controller].l1.filter` spec describes.
pub fn build_filter(spec: &dyn FilterSpec, plugins: &PluginSet) -> Result<Box<dyn Filter>> {
    match spec.plugin_component() {
        Some(p) => p.build_filter(plugins),
        None => spec.build(),
    }
}
