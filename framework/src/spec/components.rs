//! World-file components chosen by `type` (typetag): each trait is the *configuration* of one
//! extension point, and `build` turns a validated configuration into the runtime object.
//!
//! Registering a new component is one impl, e.g. in a user's crate:
//!
//! ```ignore
//! #[typetag::serde(name = "cart_pole")]
//! impl cl1::spec::SystemSpec for CartPoleParams {
//!     fn build(&self) -> cl1::Result<std::sync::Arc<dyn cl1::ControlAffineSystem>> {
//!         Ok(std::sync::Arc::new(CartPole::new(self.clone())?))
//!     }
//! }
//! ```
//!
//! `build` reports a bad parameter as [`Error::InvalidSetting`] with the parameter's own name;
//! the loader turns it into a message at that key's line.

use std::fmt::Debug;
use std::sync::Arc;

use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};
use crate::kernel::{Kernel, SquaredExponential, lengthscales_for};
use crate::l1::{Filter, FirstOrderLowPass};
use crate::plan::Planner;
use crate::plugin::PluginComponent;
use crate::system::{ControlAffineSystem, Uncertainty};

/// Configuration of a system model (`[system]`).
#[typetag::serde(tag = "type")]
pub trait SystemSpec: Debug + Send + Sync {
    /// The model.
    fn build(&self) -> Result<Arc<dyn ControlAffineSystem>>;
    /// The `type = "plugin"` component, resolved against the world file's `[[plugins]]`
    /// instead of [`build`](Self::build) (`None` for every built-in component).
    fn plugin_component(&self) -> Option<&PluginComponent> {
        None
    }
}

/// Configuration of the simulator's true uncertainty (`[truth]`).
#[typetag::serde(tag = "type")]
pub trait UncertaintySpec: Debug + Send + Sync {
    /// The uncertainty, for the given system.
    fn build(&self, system: &dyn ControlAffineSystem) -> Result<Arc<dyn Uncertainty>>;
    /// The `type = "plugin"` component, resolved against the world file's `[[plugins]]`
    /// instead of [`build`](Self::build) (`None` for every built-in component).
    fn plugin_component(&self) -> Option<&PluginComponent> {
        None
    }
}

/// Configuration of a GP kernel (`[learning].kernel`).
#[typetag::serde(tag = "type")]
pub trait KernelSpec: Debug + Send + Sync {
    /// The kernel on `input_dim` inputs.
    fn build(&self, input_dim: usize) -> Result<Box<dyn Kernel>>;
    /// The `type = "plugin"` component, resolved against the world file's `[[plugins]]`
    /// instead of [`build`](Self::build) (`None` for every built-in component).
    fn plugin_component(&self) -> Option<&PluginComponent> {
        None
    }
}

/// Configuration of the L1 low-pass filter (`[controller].l1.filter`).
#[typetag::serde(tag = "type")]
pub trait FilterSpec: Debug + Send + Sync {
    /// The filter.
    fn build(&self) -> Result<Box<dyn Filter>>;
    /// The `type = "plugin"` component, resolved against the world file's `[[plugins]]`
    /// instead of [`build`](Self::build) (`None` for every built-in component).
    fn plugin_component(&self) -> Option<&PluginComponent> {
        None
    }
}

/// Configuration of a planner (`[planner]`).
#[typetag::serde(tag = "type")]
pub trait PlannerSpec: Debug + Send + Sync {
    /// The planner.
    fn build(&self) -> Result<Box<dyn Planner>>;
    /// The `type = "plugin"` component, resolved against the world file's `[[plugins]]`
    /// instead of [`build`](Self::build) (`None` for every built-in component).
    fn plugin_component(&self) -> Option<&PluginComponent> {
        None
    }
}

/// `type = "squared_exponential"`: the given hyperparameters (the starting point of
/// `[learning.fit]` when the world fits them on their own data set).
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SquaredExponentialSpec {
    /// Initial `σ_f` (default 1).
    #[serde(default = "one")]
    pub signal_std: f64,
    /// Initial lengthscales, one per GP input, or one shared value (default 1).
    #[serde(default)]
    pub lengthscales: Option<Vec<f64>>,
}

fn one() -> f64 {
    1.0
}

#[typetag::serde(name = "squared_exponential")]
impl KernelSpec for SquaredExponentialSpec {
    fn build(&self, input_dim: usize) -> Result<Box<dyn Kernel>> {
        let ls = lengthscales_for(self.lengthscales.as_deref(), input_dim)?;
        Ok(Box::new(SquaredExponential::new(self.signal_std, ls)?))
    }
}

/// `type = "first_order"`: `C(s) = ω/(s + ω)`.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FirstOrderSpec {
    /// Bandwidth `ω` (rad/s).
    pub bandwidth: f64,
}

#[typetag::serde(name = "first_order")]
impl FilterSpec for FirstOrderSpec {
    fn build(&self) -> Result<Box<dyn Filter>> {
        Ok(Box::new(FirstOrderLowPass::new(self.bandwidth)?))
    }
}

/// The registered system `name` with default parameters (the registry behind `type`); an
/// unknown name is an error listing the known ones.
///
/// Systems of plugin libraries loaded from the command line (`--plugin`) are found by their
/// factory name when no built-in has it.
pub fn system_by_name(name: &str) -> Result<Arc<dyn ControlAffineSystem>> {
    let value = serde_json::json!({ "type": name });
    match serde_json::from_value::<Box<dyn SystemSpec>>(value) {
        Ok(spec) => spec.build(),
        Err(e) => crate::plugin::system_factory(name).unwrap_or_else(|| {
            Err(Error::setting(
                "--system",
                format!("{e} (a plugin library's system needs `--plugin PATH`)"),
            ))
        }),
    }
}

/// The registered system a metric file names (`path`, for the message), checked against the
/// metric's state dimension.
pub fn system_of_metric(
    metric: &crate::ccm::Metric,
    path: &std::path::Path,
) -> Result<Arc<dyn ControlAffineSystem>> {
    let system = system_by_name(metric.system_name())
        .map_err(|e| Error::bad_file(path, format!("field `system`: {e}")))?;
    if system.state_dim() != metric.state_dim() {
        return Err(Error::bad_file(
            path,
            format!(
                "state_dim {} but `{}` has {} states",
                metric.state_dim(),
                system.name(),
                system.state_dim()
            ),
        ));
    }
    Ok(system)
}

/// The registered kernel `name` on `input_dim` inputs with `params` (a JSON object, e.g.
/// `{"signal_std": 0.5, "lengthscales": [1.0]}`): a built-in (`type = name`) or, when no
/// built-in has the name, a kernel of a plugin library loaded from the command line
/// (`--plugin`). An unknown name is an error listing the built-in ones.
pub fn kernel_by_name(
    name: &str,
    params: &serde_json::Value,
    input_dim: usize,
) -> Result<Box<dyn Kernel>> {
    let mut value = params.clone();
    if let Some(map) = value.as_object_mut() {
        map.insert("type".into(), serde_json::Value::String(name.into()));
    }
    let spec = serde_json::from_value::<Box<dyn KernelSpec>>(value);
    if let Ok(spec) = &spec
        && spec.plugin_component().is_none()
    {
        return spec.build(input_dim);
    }
    if let Some(kernel) = crate::plugin::kernel_factory(name, &params.to_string(), input_dim) {
        return kernel;
    }
    Err(Error::setting(
        "--kernel",
        match spec {
            Ok(_) => {
                "`plugin` is the world file's dispatch, not a kernel: give the plugin kernel's name"
                    .to_string()
            }
            Err(e) => format!("{e} (a plugin library's kernel needs `--plugin PATH`)"),
        },
    ))
}
