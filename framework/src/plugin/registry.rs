//! The process-wide registry of loaded plugin libraries, the plugins one world file names,
//! and the names of the built-in (typetag) components.
//!
//! A library is opened at most once per process (by canonical path) and never unloaded: the
//! registry keeps it, so every object, vtable and function pointer it made stays valid for
//! the life of the process. A world file's `[[plugins]]` names map to entries of this
//! registry in a [`PluginSet`], so two world files may use the same name for different
//! libraries.

use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};

use super::error::PluginFailure;
use super::loader::{self, LibraryInfo, normalize_pin, resolve_library_path};
use super::registrar::{ComponentKind, Registrar};
use super::standin::{StandInShape, StandInSystem};
use crate::error::{Error, Result};
use crate::system::ControlAffineSystem;

/// One loaded, checked and registered library.
#[derive(Debug)]
pub struct LoadedPlugin {
    info: LibraryInfo,
    registrar: Registrar,
}

impl LoadedPlugin {
    /// What the library declared, where it came from, and how long loading took.
    pub fn info(&self) -> &LibraryInfo {
        &self.info
    }

    /// Its factories.
    pub fn registrar(&self) -> &Registrar {
        &self.registrar
    }

    /// A plugin crate linked statically into this binary ("static first"): runs `register`
    /// (a panic is caught and reported) and records the host's own versions. Nothing is
    /// loaded; the result can be bound in a [`PluginSet`] like a loaded library.
    pub fn linked(name: &str, register: fn(&mut Registrar)) -> Result<Arc<LoadedPlugin>> {
        let label = format!("{name} (linked)");
        let started = std::time::Instant::now();
        let mut registrar = Registrar::new(&label);
        let ok = super::declaration::run_registration(&mut registrar, register);
        if let (false, _) | (_, Some(_)) = (ok, registrar.failure()) {
            return Err(Error::Plugin {
                plugin: label,
                failure: PluginFailure::RegistrationFailed {
                    message: registrar.failure().unwrap_or("failed").to_string(),
                },
            });
        }
        let info = LibraryInfo {
            path: label.into(),
            sha256: String::new(),
            name: name.to_string(),
            abi_version: super::declaration::ABI_VERSION,
            framework_version: super::declaration::FRAMEWORK_VERSION
                .trim_end_matches('\0')
                .to_string(),
            rustc_version: super::declaration::RUSTC_VERSION
                .trim_end_matches('\0')
                .to_string(),
            dependency_versions: super::declaration::DEPENDENCY_VERSIONS
                .trim_end_matches('\0')
                .to_string(),
            load_time: started.elapsed(),
        };
        Ok(Arc::new(LoadedPlugin { info, registrar }))
    }
}

static LOADED: Mutex<Vec<Arc<LoadedPlugin>>> = Mutex::new(Vec::new());

/// Loads the library at `path` (see [`resolve_library_path`]) unless it is loaded already.
pub fn load(path: &Path) -> Result<Arc<LoadedPlugin>> {
    load_pinned(path, None)
}

/// [`load`], refusing a file whose SHA-256 is not `pin` (checked before the file is opened;
/// for a library loaded earlier, against the hash of what was loaded).
pub fn load_pinned(path: &Path, pin: Option<&str>) -> Result<Arc<LoadedPlugin>> {
    load_limited(path, pin, crate::limits::MAX_PLUGIN_BYTES)
}

/// [`load_pinned`], refusing a file larger than `max_bytes` (a world file's
/// `[limits] max_plugin_bytes`; [`load`] and [`load_pinned`] use
/// [`MAX_PLUGIN_BYTES`](crate::limits::MAX_PLUGIN_BYTES)) from its metadata, before reading
/// it. A library loaded earlier is not read again.
pub fn load_limited(path: &Path, pin: Option<&str>, max_bytes: u64) -> Result<Arc<LoadedPlugin>> {
    let fail = |failure| Error::Plugin {
        plugin: path.display().to_string(),
        failure,
    };
    let file = resolve_library_path(path).map_err(fail)?;
    let mut loaded = LOADED.lock().unwrap_or_else(|e| e.into_inner());
    if let Some(p) = loaded.iter().find(|p| p.info.path == file) {
        if let Some(pin) = pin {
            let expected = normalize_pin(pin).map_err(fail)?;
            if expected != p.info.sha256 {
                return Err(fail(PluginFailure::HashMismatch {
                    expected,
                    actual: p.info.sha256.clone(),
                }));
            }
        }
        return Ok(p.clone());
    }
    let (info, registrar) = loader::open(&file, pin, max_bytes)?;
    let plugin = Arc::new(LoadedPlugin { info, registrar });
    loaded.push(plugin.clone());
    Ok(plugin)
}

/// Every library loaded so far, in load order.
pub fn loaded_plugins() -> Vec<Arc<LoadedPlugin>> {
    LOADED.lock().unwrap_or_else(|e| e.into_inner()).clone()
}

/// `name` is registered by more than one loaded library: an error naming them all.
fn several_providers(flag: &str, name: &str, many: &[Arc<LoadedPlugin>]) -> Error {
    Error::setting(
        flag,
        format!(
            "`{name}` is provided by several plugins: {}",
            many.iter()
                .map(|p| p.info.path.display().to_string())
                .collect::<Vec<_>>()
                .join(", ")
        ),
    )
}

/// The system `name` with default parameters (`{}`) from the loaded libraries, if one
/// provides it; two libraries providing it is an error naming both.
pub fn system_factory(name: &str) -> Option<Result<Arc<dyn ControlAffineSystem>>> {
    let providers: Vec<_> = loaded_plugins()
        .into_iter()
        .filter(|p| p.registrar.has(ComponentKind::System, name))
        .collect();
    match providers.as_slice() {
        [] => None,
        [p] => Some(p.registrar.build_system(name, "{}")),
        many => Some(Err(several_providers("--system", name, many))),
    }
}

/// The kernel `name` on `input_dim` inputs from `params` (JSON text) from the loaded
/// libraries, if one provides it; two libraries providing it is an error naming both.
pub fn kernel_factory(
    name: &str,
    params: &str,
    input_dim: usize,
) -> Option<Result<Box<dyn crate::kernel::Kernel>>> {
    let providers: Vec<_> = loaded_plugins()
        .into_iter()
        .filter(|p| p.registrar.has(ComponentKind::Kernel, name))
        .collect();
    match providers.as_slice() {
        [] => None,
        [p] => Some(p.registrar.build_kernel(name, params, input_dim)),
        many => Some(Err(several_providers("--kernel", name, many))),
    }
}

/// What a `[[plugins]]` name is bound to.
#[derive(Debug, Clone)]
enum Binding {
    /// A loaded, checked and registered library.
    Loaded(Arc<LoadedPlugin>),
    /// A library that was not opened because it is not trusted (`cl1 check` only): its
    /// components are stand-ins ([`super::standin`]).
    Unopened(PathBuf),
}

/// The plugins one world file names: its `[[plugins]]` names, bound to loaded libraries
/// (or, inside `cl1 check`, to libraries left unopened because they are not trusted).
#[derive(Debug, Clone, Default)]
pub struct PluginSet {
    entries: Vec<(String, Binding)>,
    stand_in_system: Option<Arc<dyn ControlAffineSystem>>,
}

impl PluginSet {
    /// No plugins.
    pub fn new() -> Self {
        Self::default()
    }

    /// Binds `name` to `plugin`; `false` (and no change) if the name is bound already.
    pub fn insert(&mut self, name: &str, plugin: Arc<LoadedPlugin>) -> bool {
        self.bind(name, Binding::Loaded(plugin))
    }

    /// Binds `name` to the library at `library`, which is not opened: components of it
    /// become stand-ins that validation can use but nothing can run. `false` (and no
    /// change) if the name is bound already.
    pub(crate) fn insert_unopened(&mut self, name: &str, library: PathBuf) -> bool {
        self.bind(name, Binding::Unopened(library))
    }

    fn bind(&mut self, name: &str, binding: Binding) -> bool {
        if self.entries.iter().any(|(n, _)| n == name) {
            return false;
        }
        self.entries.push((name.to_string(), binding));
        true
    }

    /// The library bound to `name` (`None` for an unopened one).
    pub fn get(&self, name: &str) -> Option<&LoadedPlugin> {
        self.entries.iter().find_map(|(n, b)| match b {
            Binding::Loaded(p) if n == name => Some(p.as_ref()),
            _ => None,
        })
    }

    /// The library file of `name` if it is bound but was not opened.
    pub fn unopened(&self, name: &str) -> Option<&Path> {
        self.entries.iter().find_map(|(n, b)| match b {
            Binding::Unopened(path) if n == name => Some(path.as_path()),
            _ => None,
        })
    }

    /// The bound names, in declaration order.
    pub fn names(&self) -> Vec<&str> {
        self.entries.iter().map(|(n, _)| n.as_str()).collect()
    }

    /// Whether no plugin is bound.
    pub fn is_empty(&self) -> bool {
        self.entries.is_empty()
    }

    /// Sets the stand-in that a system of an unopened library becomes.
    pub(crate) fn set_stand_in_system(&mut self, shape: StandInShape) {
        self.stand_in_system = Some(Arc::new(StandInSystem(shape)));
    }

    /// The stand-in system, if set.
    pub(crate) fn stand_in_system(&self) -> Option<&Arc<dyn ControlAffineSystem>> {
        self.stand_in_system.as_ref()
    }

    /// Whether `system` is this set's stand-in system (then everything built for it, such
    /// as the truth, is a stand-in too).
    pub(crate) fn is_stand_in(&self, system: &dyn ControlAffineSystem) -> bool {
        self.stand_in_system.as_ref().is_some_and(|s| {
            std::ptr::addr_eq(Arc::as_ptr(s), system as *const dyn ControlAffineSystem)
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_missing_library_lists_the_candidates_and_is_bad_input() {
        let e = load(Path::new("/nonexistent/dir/libnothing")).unwrap_err();
        assert!(e.is_bad_input());
        let text = e.to_string();
        assert!(text.contains("libnothing"), "{text}");
        assert!(text.contains(std::env::consts::DLL_SUFFIX), "{text}");
        match e {
            Error::Plugin {
                failure: PluginFailure::Missing { tried },
                ..
            } => assert!(tried.len() >= 2, "{tried:?}"),
            other => panic!("expected a missing-file error, got {other:?}"),
        }
    }
}
