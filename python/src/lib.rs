//! placeholder
use pyo3::prelude::*;

#[pymodule]
fn _cl1(_m: &Bound<'_, PyModule>) -> PyResult<()> {
    Ok(())
}
