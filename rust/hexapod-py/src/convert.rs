//! Python values → fixed-size core arrays: a float broadcast to six legs, or six values.

use crate::error::value_error;
use hexapod_core::NUM_LEGS;
use numpy::{Element, PyReadonlyArray1};
use pyo3::prelude::*;

/// A one-dimensional array of exactly `N` entries (e.g. 18 servo registers), for `name`.
pub fn fixed<T: Element + Copy, const N: usize>(
    a: PyReadonlyArray1<'_, T>,
    name: &str,
) -> PyResult<[T; N]> {
    let v = a
        .as_slice()
        .map_err(|_| value_error(format!("{name} must be a contiguous array")))?;
    v.try_into()
        .map_err(|_| value_error(format!("{name} must have {N} entries, got {}", v.len())))
}

/// A float or a sequence of six floats, for the field `name`.
pub fn six(value: &Bound<'_, PyAny>, name: &str) -> PyResult<[f64; NUM_LEGS]> {
    if let Ok(x) = value.extract::<f64>() {
        return Ok([x; NUM_LEGS]);
    }
    let v: Vec<f64> = value.extract().map_err(|_| {
        value_error(format!(
            "{name} must be a float or six floats, got {}",
            describe(value)
        ))
    })?;
    if v.len() != NUM_LEGS {
        return Err(value_error(format!(
            "{name} must be a float or six floats, got {} values",
            v.len()
        )));
    }
    let mut out = [0.0; NUM_LEGS];
    out.copy_from_slice(&v);
    Ok(out)
}

/// A float for the field `name`.
pub fn float(value: &Bound<'_, PyAny>, name: &str) -> PyResult<f64> {
    value
        .extract::<f64>()
        .map_err(|_| value_error(format!("{name} must be a float, got {}", describe(value))))
}

/// A value as its repr, for error messages.
pub(crate) fn describe(value: &Bound<'_, PyAny>) -> String {
    value
        .repr()
        .map(|r| r.to_string())
        .unwrap_or_else(|_| "an object".to_owned())
}
