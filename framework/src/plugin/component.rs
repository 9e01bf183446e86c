//! The `type = "plugin"` world-file component: one struct registered under typetag's name
//! `plugin` for every extension trait, resolved against the world file's [`PluginSet`].
//!
//! ```toml
//! [learning.kernel]
//! type = "plugin"
//! plugin = "matern"        # a [[plugins]] name
//! name = "matern52"        # the factory
//! params = { signal_std = 1.0, lengthscales = [0.5] }   # handed over as JSON text
//! ```
//!
//! A factory's [`Error::InvalidSetting`] names a key of its params; it is re-anchored under
//! `params.` so the message points at that key's line (the component's own keys `plugin`,
//! `name` and `params` stay as they are).

use std::sync::Arc;

use serde::{Deserialize, Serialize};

use super::error::PluginFailure;
use super::registry::{LoadedPlugin, PluginSet};
use super::standin::{StandInFilter, StandInKernel, StandInPlanner, StandInUncertainty};
use crate::error::{Error, Result};
use crate::kernel::Kernel;
use crate::l1::Filter;
use crate::plan::Planner;
use crate::spec::{FilterSpec, KernelSpec, PlannerSpec, SystemSpec, UncertaintySpec};
use crate::system::{ControlAffineSystem, Uncertainty};

/// `type = "plugin"`: a component made by a plugin library's factory.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PluginComponent {
    /// The `[[plugins]]` entry (its `name`) that provides the factory.
    pub plugin: String,
    /// The factory's name.
    pub name: String,
    /// The factory's parameters (any table; the factory parses them).
    #[serde(default = "empty_table")]
    pub params: serde_json::Value,
}

fn empty_table() -> serde_json::Value {
    serde_json::Value::Object(serde_json::Map::new())
}

impl PluginComponent {
    fn library<'a>(&self, plugins: &'a PluginSet) -> Result<&'a LoadedPlugin> {
        plugins.get(&self.plugin).ok_or_else(|| {
            let declared = plugins.names();
            Error::setting(
                "plugin",
                if declared.is_empty() {
                    format!(
                        "no [[plugins]] entry named `{}` (the world file declares no plugins)",
                        self.plugin
                    )
                } else {
                    format!(
                        "no [[plugins]] entry named `{}`; declared: {}",
                        self.plugin,
                        declared.join(", ")
                    )
                },
            )
        })
    }

    fn params_json(&self) -> String {
        self.params.to_string()
    }

    /// Re-anchors a factory's error under this component's keys.
    fn relocate(e: Error) -> Error {
        match e {
            Error::InvalidSetting { name, reason } => {
                let name = match name.as_str() {
                    "plugin" | "name" | "params" => name,
                    _ => format!("params.{name}"),
                };
                Error::InvalidSetting { name, reason }
            }
            Error::Plugin {
                plugin,
                failure: f @ PluginFailure::UnknownFactory { .. },
            } => Error::setting("name", format!("the plugin library {plugin} {f}")),
            other => other,
        }
    }

    /// How a stand-in for this component is named (its library was not opened).
    fn stand_in_label(&self) -> String {
        format!("{} (plugin `{}`, not opened)", self.name, self.plugin)
    }

    /// The system.
    pub fn build_system(&self, plugins: &PluginSet) -> Result<Arc<dyn ControlAffineSystem>> {
        if plugins.unopened(&self.plugin).is_some() {
            return plugins.stand_in_system().cloned().ok_or_else(|| {
                Error::setting(
                    "plugin",
                    format!("{}: not opened (not trusted)", self.stand_in_label()),
                )
            });
        }
        self.library(plugins)?
            .registrar()
            .build_system(&self.name, &self.params_json())
            .map_err(Self::relocate)
    }

    /// The uncertainty, for `system`.
    pub fn build_uncertainty(
        &self,
        plugins: &PluginSet,
        system: &dyn ControlAffineSystem,
    ) -> Result<Arc<dyn Uncertainty>> {
        if plugins.unopened(&self.plugin).is_some() {
            return Ok(StandInUncertainty::for_system(
                self.stand_in_label(),
                system,
            ));
        }
        self.library(plugins)?
            .registrar()
            .build_uncertainty(&self.name, &self.params_json(), system)
            .map_err(Self::relocate)
    }

    /// The kernel on `input_dim` inputs.
    pub fn build_kernel(&self, plugins: &PluginSet, input_dim: usize) -> Result<Box<dyn Kernel>> {
        if plugins.unopened(&self.plugin).is_some() {
            return Ok(Box::new(StandInKernel {
                label: self.stand_in_label(),
                input_dim,
            }));
        }
        self.library(plugins)?
            .registrar()
            .build_kernel(&self.name, &self.params_json(), input_dim)
            .map_err(Self::relocate)
    }

    /// The planner.
    pub fn build_planner(&self, plugins: &PluginSet) -> Result<Box<dyn Planner>> {
        if plugins.unopened(&self.plugin).is_some() {
            return Ok(Box::new(StandInPlanner {
                label: self.stand_in_label(),
            }));
        }
        self.library(plugins)?
            .registrar()
            .build_planner(&self.name, &self.params_json())
            .map_err(Self::relocate)
    }

    /// The filter.
    pub fn build_filter(&self, plugins: &PluginSet) -> Result<Box<dyn Filter>> {
        if plugins.unopened(&self.plugin).is_some() {
            return Ok(Box::new(StandInFilter {
                label: self.stand_in_label(),
            }));
        }
        self.library(plugins)?
            .registrar()
            .build_filter(&self.name, &self.params_json())
            .map_err(Self::relocate)
    }

    /// The error of building without a world file's [`PluginSet`].
    fn unbound(&self) -> Error {
        Error::setting(
            "plugin",
            format!(
                "`{}` is resolved against a world file's [[plugins]]; build it with \
                 cl1::plugin::component::build_* and a PluginSet (as Experiment::load does)",
                self.plugin
            ),
        )
    }
}

#[typetag::serde(name = "plugin")]
impl SystemSpec for PluginComponent {
    fn build(&self) -> Result<Arc<dyn ControlAffineSystem>> {
        Err(self.unbound())
    }
    fn plugin_component(&self) -> Option<&PluginComponent> {
        Some(self)
    }
}

#[typetag::serde(name = "plugin")]
impl UncertaintySpec for PluginComponent {
    fn build(&self, _system: &dyn ControlAffineSystem) -> Result<Arc<dyn Uncertainty>> {
        Err(self.unbound())
    }
    fn plugin_component(&self) -> Option<&PluginComponent> {
        Some(self)
    }
}

#[typetag::serde(name = "plugin")]
impl KernelSpec for PluginComponent {
    fn build(&self, _input_dim: usize) -> Result<Box<dyn Kernel>> {
        Err(self.unbound())
    }
    fn plugin_component(&self) -> Option<&PluginComponent> {
        Some(self)
    }
}

#[typetag::serde(name = "plugin")]
impl PlannerSpec for PluginComponent {
    fn build(&self) -> Result<Box<dyn Planner>> {
        Err(self.unbound())
    }
    fn plugin_component(&self) -> Option<&PluginComponent> {
        Some(self)
    }
}

#[typetag::serde(name = "plugin")]
impl FilterSpec for PluginComponent {
    fn build(&self) -> Result<Box<dyn Filter>> {
        Err(self.unbound())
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
