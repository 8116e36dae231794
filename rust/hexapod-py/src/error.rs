//! Core errors as Python exceptions: `OSError` for files, `ValueError` for everything else,
//! with the core's message (field, value and allowed range).

use hexapod_core::Error;
use pyo3::exceptions::{PyOSError, PyValueError};
use pyo3::PyErr;

/// Converts a core error.
pub fn to_py(e: Error) -> PyErr {
    match e {
        Error::Io { .. } => PyOSError::new_err(e.to_string()),
        other => PyValueError::new_err(other.to_string()),
    }
}

/// A `ValueError` with a message.
pub fn value_error(msg: impl Into<String>) -> PyErr {
    PyValueError::new_err(msg.into())
}

/// `Result` with the core's error converted.
pub trait IntoPy<T> {
    /// Converts the error.
    fn py(self) -> pyo3::PyResult<T>;
}

impl<T> IntoPy<T> for Result<T, Error> {
    fn py(self) -> pyo3::PyResult<T> {
        self.map_err(to_py)
    }
}
