//! `hexapod_env._core`: the Python face of `hexapod-core`.
//!
//! The only crate that uses pyo3. This skeleton exposes the version and the built-in gaits;
//! the wrappers of the core's modules (one file per module) come with the bindings issue.

use hexapod_core::gait::{Gait, GaitKind};
use pyo3::prelude::*;

/// Names of the built-in gaits, in the order of the paper's Table 2.
#[pyfunction]
fn gait_names() -> Vec<&'static str> {
    GaitKind::BUILT_IN.iter().map(|k| k.name()).collect()
}

/// `(phases, psi, duty_factor)` of a built-in gait; `ValueError` for an unknown name.
#[pyfunction]
fn gait_table(name: &str) -> PyResult<(Vec<f64>, f64, f64)> {
    let g =
        Gait::by_name(name).map_err(|e| pyo3::exceptions::PyValueError::new_err(e.to_string()))?;
    Ok((g.phases().to_vec(), g.psi(), g.duty_factor()))
}

/// The module.
#[pymodule]
fn _core(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add_function(wrap_pyfunction!(gait_names, m)?)?;
    m.add_function(wrap_pyfunction!(gait_table, m)?)?;
    Ok(())
}
