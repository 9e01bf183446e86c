//! `cl1.plugins`: plugin libraries loaded by path, and the trust this Python process grants
//! to the libraries world files name (the command line's rules, `cl1::plugin::trust`).
//!
//! Loading a library with `cl1.plugins.load(path)` is explicit trust, as `cl1 --plugin PATH`
//! is: its systems and kernels become known by name, and a world file naming the same file
//! may open it. Otherwise a world file's libraries are opened only when pinned with a
//! matching `sha256`, or when the caller passes `trust_plugins=True`
//! (`--trust-world-plugins`).

use std::path::{Path, PathBuf};
use std::sync::Mutex;

use cl1::plugin::trust::PluginTrust;
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::errors::IntoPyResult;

/// The libraries loaded with `cl1.plugins.load` (canonical paths), in order.
static NAMED: Mutex<Vec<PathBuf>> = Mutex::new(Vec::new());

/// The process's trust: every world-file library with `every`, else the pinned ones, and in
/// any case the libraries loaded with `cl1.plugins.load`.
pub fn trust(every: bool) -> PyResult<PluginTrust> {
    let mut trust = if every {
        PluginTrust::every_world_plugin()
    } else {
        PluginTrust::pinned_only()
    };
    for path in NAMED.lock().unwrap_or_else(|e| e.into_inner()).iter() {
        trust
            .trust_library(path)
            .map_err(|failure| cl1::Error::Plugin {
                plugin: path.display().to_string(),
                failure,
            })
            .py()?;
    }
    Ok(trust)
}

/// What a loaded library declared, as a dict.
fn describe<'py>(
    py: Python<'py>,
    plugin: &cl1::plugin::LoadedPlugin,
) -> PyResult<Bound<'py, PyDict>> {
    let info = plugin.info();
    let d = PyDict::new(py);
    d.set_item("name", &info.name)?;
    d.set_item("path", info.path.display().to_string())?;
    d.set_item("sha256", &info.sha256)?;
    d.set_item("abi_version", info.abi_version)?;
    d.set_item("framework_version", &info.framework_version)?;
    d.set_item("rustc_version", &info.rustc_version)?;
    d.set_item("load_seconds", info.load_time.as_secs_f64())?;
    let provides = PyDict::new(py);
    for (kind, name) in plugin.registrar().provides() {
        let key = kind.as_str();
        match provides.get_item(key)? {
            Some(list) => list.call_method1("append", (name,))?,
            None => {
                provides.set_item(key, vec![name])?;
                continue;
            }
        };
    }
    d.set_item("provides", provides)?;
    Ok(d)
}

/// Loads the plugin library at `path` (the `lib` prefix and the extension may be left out,
/// as with `cl1 --plugin PATH`) and trusts it: its systems and kernels become usable by name
/// (`cl1.Metric.synthesize("pendulum")`, `cl1.GaussianProcess(kernel="matern52")`), and a
/// world file naming the same file may open it. Returns what the library declared (name,
/// path, sha256, versions, the components it provides). Loading the same file twice loads
/// it once. A library that is refused (wrong ABI, a panic in its registration, no such
/// file) raises `cl1.BadInput` with the command line's message. A library is never unloaded.
#[pyfunction]
#[pyo3(name = "load")]
pub fn load_plugin<'py>(py: Python<'py>, path: PathBuf) -> PyResult<Bound<'py, PyDict>> {
    let plugin = py.detach(|| cl1::plugin::load(Path::new(&path))).py()?;
    let canonical = plugin.info().path.clone();
    {
        let mut named = NAMED.lock().unwrap_or_else(|e| e.into_inner());
        if !named.contains(&canonical) {
            named.push(canonical);
        }
    }
    describe(py, &plugin)
}

/// Every plugin library loaded in this process (by `cl1.plugins.load` or by a world file),
/// as the dicts `load` returns.
#[pyfunction]
#[pyo3(name = "loaded")]
pub fn loaded_plugins(py: Python<'_>) -> PyResult<Vec<Bound<'_, PyDict>>> {
    cl1::plugin::loaded_plugins()
        .iter()
        .map(|p| describe(py, p))
        .collect()
}
