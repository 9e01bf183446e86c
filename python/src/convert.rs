//! Values between the library and Python: JSON documents as Python objects (through
//! `json.loads`, so a dict is exactly the JSON the command line writes), nalgebra matrices
//! as NumPy arrays (row = sample), NumPy arrays as nalgebra matrices.

use nalgebra::DMatrix;
use numpy::ndarray::{Array1, Array2, ArrayView2};
use numpy::{IntoPyArray, PyArray1, PyArray2};
use pyo3::prelude::*;

use crate::errors::Cl1Error;

/// The JSON text `text` as a Python object (`json.loads`).
pub fn json_text<'py>(py: Python<'py>, text: &str) -> PyResult<Bound<'py, PyAny>> {
    py.import("json")?.call_method1("loads", (text,))
}

/// The JSON value `value` as a Python object.
pub fn json_value<'py>(py: Python<'py>, value: &serde_json::Value) -> PyResult<Bound<'py, PyAny>> {
    let text = serde_json::to_string(value).map_err(|e| Cl1Error::new_err(e.to_string()))?;
    json_text(py, &text)
}

/// Any serialisable value as a Python object (through its JSON).
pub fn serialized<'py, T: serde::Serialize>(
    py: Python<'py>,
    value: &T,
) -> PyResult<Bound<'py, PyAny>> {
    let text = serde_json::to_string(value).map_err(|e| Cl1Error::new_err(e.to_string()))?;
    json_text(py, &text)
}

/// A `1-D` array of `values`.
pub fn vector<'py>(py: Python<'py>, values: Vec<f64>) -> Bound<'py, PyArray1<f64>> {
    Array1::from(values).into_pyarray(py)
}

/// The transpose of the `rows × K` matrix `m` as a `K × rows` array: one row per sample
/// (the library stores trajectories one column per sample).
pub fn samples_by_row<'py>(py: Python<'py>, m: &DMatrix<f64>) -> Bound<'py, PyArray2<f64>> {
    let (r, k) = m.shape();
    Array2::from_shape_fn((k, r), |(i, j)| m[(j, i)]).into_pyarray(py)
}

/// The `N × d` array `a` as the library's `d × N` matrix (one column per point).
pub fn points_by_column(a: ArrayView2<'_, f64>) -> DMatrix<f64> {
    let (n, d) = a.dim();
    DMatrix::from_fn(d, n, |i, j| a[(j, i)])
}
