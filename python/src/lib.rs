//! The Python bindings of cl1: the extension module `cl1._cl1`, re-exported by the package
//! `cl1` (python/cl1/__init__.py; its stubs are python/cl1/__init__.pyi).
//!
//! Every class wraps the library's own values and calls the same functions the `cl1`
//! command line does, so a world run from Python gives the same `results.json` content as
//! `cl1 run` with the same seed and runs. Long work (runs, certificates, plans, fits,
//! bounds, synthesis and verification) runs with the GIL released (`Python::detach`, PyO3's
//! name for `allow_threads`). Errors are `cl1.BadInput` (a `ValueError`) for what the
//! command line exits 2 on ([`cl1::Error::is_bad_input`]) and `cl1.Cl1Error` (a
//! `RuntimeError`) otherwise, with the library's one-line message.

use pyo3::prelude::*;

mod convert;
mod errors;
mod gp;
mod metric;
mod plugins;
mod world;

/// The module `cl1._cl1`.
#[pymodule]
fn _cl1(m: &Bound<'_, PyModule>) -> PyResult<()> {
    // The built-in systems register themselves only when their crate is linked in and asked.
    cl1_systems::link();
    let py = m.py();
    m.add("BadInput", py.get_type::<errors::BadInput>())?;
    m.add("Cl1Error", py.get_type::<errors::Cl1Error>())?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add_class::<world::World>()?;
    m.add_class::<world::Results>()?;
    m.add_class::<gp::GaussianProcess>()?;
    m.add_class::<metric::Metric>()?;
    m.add_function(wrap_pyfunction!(world::check, m)?)?;
    m.add_function(wrap_pyfunction!(plugins::load_plugin, m)?)?;
    m.add_function(wrap_pyfunction!(plugins::loaded_plugins, m)?)?;
    Ok(())
}
