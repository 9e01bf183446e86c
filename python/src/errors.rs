//! The library's errors as Python exceptions: `cl1.BadInput` (a `ValueError`) for what the
//! command line exits 2 on, `cl1.Cl1Error` (a `RuntimeError`) for every other failure, each
//! carrying the error's one-line message.

use pyo3::PyErr;
use pyo3::create_exception;
use pyo3::exceptions::{PyRuntimeError, PyValueError};

create_exception!(
    cl1,
    BadInput,
    PyValueError,
    "Bad input: a malformed or inconsistent world file, data file or argument (what the `cl1` command line exits 2 on). The message is the command line's one-line message."
);
create_exception!(
    cl1,
    Cl1Error,
    PyRuntimeError,
    "A failure of the computation itself (not of its input): a diverged simulation, a non-finite result, an SDP that did not solve. The message is the command line's one-line message."
);

/// `e` as `BadInput` when [`cl1::Error::is_bad_input`], else as `Cl1Error`.
pub fn to_py(e: cl1::Error) -> PyErr {
    // The command line's one line: long values elided, no line breaks.
    let message = cl1::input_error::one_line(&e.to_string());
    if e.is_bad_input() {
        BadInput::new_err(message)
    } else {
        Cl1Error::new_err(message)
    }
}

/// `BadInput` for an invalid argument `name` of a Python call, worded as the library's
/// [`cl1::Error::InvalidSetting`].
pub fn bad_argument(name: &str, reason: impl Into<String>) -> PyErr {
    to_py(cl1::Error::setting(name, reason))
}

/// `.map_err(to_py)` for the library's results.
pub trait IntoPyResult<T> {
    /// The result with a library error as its Python exception.
    fn py(self) -> pyo3::PyResult<T>;
}

impl<T> IntoPyResult<T> for cl1::Result<T> {
    fn py(self) -> pyo3::PyResult<T> {
        self.map_err(to_py)
    }
}
