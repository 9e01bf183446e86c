//! The `type = "plugin"` component: a plugin, a factory name and its parameters, built
//! against a [`PluginSet`] (the world-file side, registered under typetag's name `plugin` for
//! every extension trait, is `cl1::spec::plugin_components`).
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
    pub(crate) fn stand_in_label(&self) -> String {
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
}
