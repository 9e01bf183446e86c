//! What a plugin's registration function fills: named factories of systems, uncertainties,
//! kernels, planners and filters, and the host [`Logger`] it may keep.
//!
//! A factory takes its parameters as a JSON string (the world file's `params` table) and
//! parses them itself; the host never deserialises a plugin type. The registration methods
//! are generic, so the wrapper that catches a factory's panic is compiled into the plugin
//! (its own `std` catches its own panic) and the host only ever sees an `Err`.

use std::fmt;
use std::sync::{Arc, RwLock};

use super::declaration::catch_panic;
use super::error::PluginFailure;
use crate::error::{Error, Result};
use crate::kernel::Kernel;
use crate::l1::Filter;
use crate::plan::Planner;
use crate::system::{ControlAffineSystem, Uncertainty};

/// The extension points a plugin can provide.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum ComponentKind {
    /// [`ControlAffineSystem`] (`[system]`).
    System,
    /// [`Uncertainty`] (`[truth]`).
    Uncertainty,
    /// [`Kernel`] (`[learning].kernel`).
    Kernel,
    /// [`Planner`] (`[planner]`).
    Planner,
    /// [`Filter`] (`[controller].l1.filter`).
    Filter,
}

impl ComponentKind {
    /// Every kind, in listing order.
    pub const ALL: [ComponentKind; 5] = [
        ComponentKind::System,
        ComponentKind::Uncertainty,
        ComponentKind::Kernel,
        ComponentKind::Planner,
        ComponentKind::Filter,
    ];

    /// The kind's name in listings and messages.
    pub fn as_str(&self) -> &'static str {
        match self {
            ComponentKind::System => "system",
            ComponentKind::Uncertainty => "uncertainty",
            ComponentKind::Kernel => "kernel",
            ComponentKind::Planner => "planner",
            ComponentKind::Filter => "filter",
        }
    }
}

impl fmt::Display for ComponentKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

type SystemFactory = dyn Fn(&str) -> Result<Arc<dyn ControlAffineSystem>> + Send + Sync;
type UncertaintyFactory =
    dyn Fn(&str, &dyn ControlAffineSystem) -> Result<Arc<dyn Uncertainty>> + Send + Sync;
type KernelFactory = dyn Fn(&str, usize) -> Result<Box<dyn Kernel>> + Send + Sync;
type PlannerFactory = dyn Fn(&str) -> Result<Box<dyn Planner>> + Send + Sync;
type FilterFactory = dyn Fn(&str) -> Result<Box<dyn Filter>> + Send + Sync;

/// One registered factory.
enum Factory {
    System(Box<SystemFactory>),
    Uncertainty(Box<UncertaintyFactory>),
    Kernel(Box<KernelFactory>),
    Planner(Box<PlannerFactory>),
    Filter(Box<FilterFactory>),
}

impl Factory {
    fn kind(&self) -> ComponentKind {
        match self {
            Factory::System(_) => ComponentKind::System,
            Factory::Uncertainty(_) => ComponentKind::Uncertainty,
            Factory::Kernel(_) => ComponentKind::Kernel,
            Factory::Planner(_) => ComponentKind::Planner,
            Factory::Filter(_) => ComponentKind::Filter,
        }
    }
}

/// Severity of a plugin's log message.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LogLevel {
    /// Something the user should know.
    Warn,
    /// Progress and facts.
    Info,
    /// Detail for debugging the plugin.
    Debug,
}

impl LogLevel {
    /// The level's name.
    pub fn as_str(&self) -> &'static str {
        match self {
            LogLevel::Warn => "warn",
            LogLevel::Info => "info",
            LogLevel::Debug => "debug",
        }
    }
}

/// Where plugin log messages go: `(level, plugin, message)`.
pub type LogSink = fn(LogLevel, &str, &str);

static LOG_SINK: RwLock<Option<LogSink>> = RwLock::new(None);

/// Replaces the host's handler of plugin log messages (`None`: warnings and information as
/// one line on stderr each, debug messages dropped).
pub fn set_log_sink(sink: Option<LogSink>) {
    *LOG_SINK.write().unwrap_or_else(|e| e.into_inner()) = sink;
}

/// The host's entry point for plugin log messages (the function pointer a [`Logger`] carries).
fn deliver(level: LogLevel, plugin: &str, message: &str) {
    let sink = *LOG_SINK.read().unwrap_or_else(|e| e.into_inner());
    match sink {
        Some(s) => s(level, plugin, message),
        None if level != LogLevel::Debug => {
            eprintln!("{} [plugin {plugin}] {message}", level.as_str())
        }
        None => {}
    }
}

/// A plugin's handle on the host's log: calls into the host, which owns stderr and the sink.
/// Cheap to clone; a plugin may keep one (e.g. in a factory closure).
#[derive(Clone)]
pub struct Logger {
    plugin: Arc<str>,
    sink: LogSink,
}

impl fmt::Debug for Logger {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("Logger")
            .field("plugin", &self.plugin)
            .finish()
    }
}

impl Logger {
    /// Logs `message` at `level`.
    pub fn log(&self, level: LogLevel, message: &str) {
        (self.sink)(level, &self.plugin, message);
    }
    /// Logs at [`LogLevel::Warn`].
    pub fn warn(&self, message: &str) {
        self.log(LogLevel::Warn, message);
    }
    /// Logs at [`LogLevel::Info`].
    pub fn info(&self, message: &str) {
        self.log(LogLevel::Info, message);
    }
    /// Logs at [`LogLevel::Debug`].
    pub fn debug(&self, message: &str) {
        self.log(LogLevel::Debug, message);
    }
}

/// Parses a factory's parameters (the JSON text of the world file's `params` table). An
/// unknown key is an [`Error::InvalidSetting`] at that key (the loader points at its line);
/// any other mistake is one at `params`.
pub fn parse_params<T: serde::de::DeserializeOwned>(params: &str) -> Result<T> {
    serde_json::from_str(params).map_err(|e| {
        let text = e.to_string();
        let message = text.split(" at line ").next().unwrap_or(&text).to_string();
        match message
            .strip_prefix("unknown field `")
            .and_then(|r| r.split('`').next())
        {
            Some(key) => Error::setting(key, message.clone()),
            None => Error::setting("params", message),
        }
    })
}

/// Runs a factory, turning a panic into [`PluginFailure::FactoryPanicked`]. Generic, hence
/// instantiated (and its `catch_unwind` compiled) in the crate that registers the factory.
fn guarded<T>(
    label: &str,
    kind: ComponentKind,
    name: &str,
    f: impl FnOnce() -> Result<T>,
) -> Result<T> {
    catch_panic(f).unwrap_or_else(|message| {
        Err(Error::Plugin {
            plugin: label.to_string(),
            failure: PluginFailure::FactoryPanicked {
                kind: kind.as_str().to_string(),
                name: name.to_string(),
                message,
            },
        })
    })
}

/// The factories one plugin provides, by kind and name.
pub struct Registrar {
    label: Arc<str>,
    logger: Logger,
    factories: Vec<(String, Factory)>,
    failure: Option<String>,
}

impl fmt::Debug for Registrar {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("Registrar")
            .field("label", &self.label)
            .field("provides", &self.provides())
            .field("failure", &self.failure)
            .finish()
    }
}

impl Registrar {
    /// An empty registrar; `label` names the plugin in messages and logs (the host uses the
    /// library's path).
    pub fn new(label: &str) -> Self {
        let label: Arc<str> = Arc::from(label);
        Self {
            logger: Logger {
                plugin: label.clone(),
                sink: deliver,
            },
            label,
            factories: Vec::new(),
            failure: None,
        }
    }

    /// The host's log, for the plugin to keep.
    pub fn logger(&self) -> Logger {
        self.logger.clone()
    }

    /// The plugin's label.
    pub fn label(&self) -> &str {
        &self.label
    }

    fn add(&mut self, name: &str, factory: Factory) {
        let kind = factory.kind();
        if self.lookup(kind, name).is_some() {
            self.fail(format!("{kind} `{name}` is registered twice"));
            return;
        }
        self.factories.push((name.to_string(), factory));
    }

    /// Registers a system factory: `factory(params_json)`.
    pub fn system<F>(&mut self, name: &str, factory: F)
    where
        F: Fn(&str) -> Result<Arc<dyn ControlAffineSystem>> + Send + Sync + 'static,
    {
        let (label, n) = (self.label.clone(), name.to_string());
        self.add(
            name,
            Factory::System(Box::new(move |p| {
                guarded(&label, ComponentKind::System, &n, || factory(p))
            })),
        );
    }

    /// Registers an uncertainty factory: `factory(params_json, system)`.
    pub fn uncertainty<F>(&mut self, name: &str, factory: F)
    where
        F: Fn(&str, &dyn ControlAffineSystem) -> Result<Arc<dyn Uncertainty>>
            + Send
            + Sync
            + 'static,
    {
        let (label, n) = (self.label.clone(), name.to_string());
        self.add(
            name,
            Factory::Uncertainty(Box::new(move |p, s| {
                guarded(&label, ComponentKind::Uncertainty, &n, || factory(p, s))
            })),
        );
    }

    /// Registers a kernel factory: `factory(params_json, input_dim)`.
    pub fn kernel<F>(&mut self, name: &str, factory: F)
    where
        F: Fn(&str, usize) -> Result<Box<dyn Kernel>> + Send + Sync + 'static,
    {
        let (label, n) = (self.label.clone(), name.to_string());
        self.add(
            name,
            Factory::Kernel(Box::new(move |p, d| {
                guarded(&label, ComponentKind::Kernel, &n, || factory(p, d))
            })),
        );
    }

    /// Registers a planner factory: `factory(params_json)`.
    pub fn planner<F>(&mut self, name: &str, factory: F)
    where
        F: Fn(&str) -> Result<Box<dyn Planner>> + Send + Sync + 'static,
    {
        let (label, n) = (self.label.clone(), name.to_string());
        self.add(
            name,
            Factory::Planner(Box::new(move |p| {
                guarded(&label, ComponentKind::Planner, &n, || factory(p))
            })),
        );
    }

    /// Registers a low-pass filter factory: `factory(params_json)`.
    pub fn filter<F>(&mut self, name: &str, factory: F)
    where
        F: Fn(&str) -> Result<Box<dyn Filter>> + Send + Sync + 'static,
    {
        let (label, n) = (self.label.clone(), name.to_string());
        self.add(
            name,
            Factory::Filter(Box::new(move |p| {
                guarded(&label, ComponentKind::Filter, &n, || factory(p))
            })),
        );
    }

    /// Records that registration failed (the first reason is kept).
    pub fn fail(&mut self, reason: impl Into<String>) {
        if self.failure.is_none() {
            self.failure = Some(reason.into());
        }
    }

    /// Why registration failed, if it did.
    pub fn failure(&self) -> Option<&str> {
        self.failure.as_deref()
    }

    /// Every `(kind, name)` registered, in kind order, then registration order.
    pub fn provides(&self) -> Vec<(ComponentKind, &str)> {
        let mut out: Vec<_> = self
            .factories
            .iter()
            .map(|(n, f)| (f.kind(), n.as_str()))
            .collect();
        out.sort_by_key(|(k, _)| *k);
        out
    }

    fn lookup(&self, kind: ComponentKind, name: &str) -> Option<&Factory> {
        self.factories
            .iter()
            .find(|(n, f)| n == name && f.kind() == kind)
            .map(|(_, f)| f)
    }

    fn unknown(&self, kind: ComponentKind, name: &str) -> Error {
        Error::Plugin {
            plugin: self.label.to_string(),
            failure: PluginFailure::UnknownFactory {
                kind: kind.as_str().to_string(),
                name: name.to_string(),
                available: self
                    .provides()
                    .into_iter()
                    .filter(|(k, _)| *k == kind)
                    .map(|(_, n)| n.to_string())
                    .collect(),
            },
        }
    }

    /// Whether a factory of this kind and name is registered.
    pub fn has(&self, kind: ComponentKind, name: &str) -> bool {
        self.lookup(kind, name).is_some()
    }

    /// Builds the system `name` from `params` (JSON text).
    pub fn build_system(&self, name: &str, params: &str) -> Result<Arc<dyn ControlAffineSystem>> {
        match self.lookup(ComponentKind::System, name) {
            Some(Factory::System(f)) => f(params),
            _ => Err(self.unknown(ComponentKind::System, name)),
        }
    }

    /// Builds the uncertainty `name` for `system` from `params` (JSON text).
    pub fn build_uncertainty(
        &self,
        name: &str,
        params: &str,
        system: &dyn ControlAffineSystem,
    ) -> Result<Arc<dyn Uncertainty>> {
        match self.lookup(ComponentKind::Uncertainty, name) {
            Some(Factory::Uncertainty(f)) => f(params, system),
            _ => Err(self.unknown(ComponentKind::Uncertainty, name)),
        }
    }

    /// Builds the kernel `name` on `input_dim` inputs from `params` (JSON text).
    pub fn build_kernel(
        &self,
        name: &str,
        params: &str,
        input_dim: usize,
    ) -> Result<Box<dyn Kernel>> {
        match self.lookup(ComponentKind::Kernel, name) {
            Some(Factory::Kernel(f)) => f(params, input_dim),
            _ => Err(self.unknown(ComponentKind::Kernel, name)),
        }
    }

    /// Builds the planner `name` from `params` (JSON text).
    pub fn build_planner(&self, name: &str, params: &str) -> Result<Box<dyn Planner>> {
        match self.lookup(ComponentKind::Planner, name) {
            Some(Factory::Planner(f)) => f(params),
            _ => Err(self.unknown(ComponentKind::Planner, name)),
        }
    }

    /// Builds the filter `name` from `params` (JSON text).
    pub fn build_filter(&self, name: &str, params: &str) -> Result<Box<dyn Filter>> {
        match self.lookup(ComponentKind::Filter, name) {
            Some(Factory::Filter(f)) => f(params),
            _ => Err(self.unknown(ComponentKind::Filter, name)),
        }
    }
}
