//! `Policy`: wraps `hexapod_core::policy::Policy`, a trained MLP run in Rust.

use std::collections::HashMap;

use crate::error::{value_error, IntoPy};
use hexapod_core::policy::Policy;
use numpy::{PyArray1, PyArray2, PyArrayMethods, PyReadonlyArray2, PyUntypedArrayMethods};
use pyo3::prelude::*;

/// A policy file written by `train.export` (format `hexapod-policy` v1).
#[pyclass(name = "Policy", module = "hexapod_env._core")]
pub struct PyPolicy {
    inner: Policy,
    action: Vec<f64>,
}

#[pymethods]
impl PyPolicy {
    #[new]
    fn new(path: std::path::PathBuf) -> PyResult<Self> {
        let inner = Policy::load(&path).py()?;
        let action = vec![0.0; inner.action_dim()];
        Ok(PyPolicy { inner, action })
    }

    /// Length of the observation.
    #[getter]
    fn obs_dim(&self) -> usize {
        self.inner.obs_dim()
    }

    /// Length of the action.
    #[getter]
    fn action_dim(&self) -> usize {
        self.inner.action_dim()
    }

    /// The file's metadata strings.
    #[getter]
    fn metadata(&self) -> HashMap<String, String> {
        self.inner.metadata_map().clone()
    }

    /// The action in [-1, 1] for one observation (float64 vector).
    fn act<'py>(&mut self, py: Python<'py>, obs: Vec<f64>) -> PyResult<Bound<'py, PyArray1<f64>>> {
        self.inner.act(&obs, &mut self.action).py()?;
        Ok(PyArray1::from_slice(py, &self.action))
    }

    /// Actions for a batch of observations, (n, obs_dim) → (n, action_dim).
    fn act_batch<'py>(
        &mut self,
        py: Python<'py>,
        obs: PyReadonlyArray2<'_, f64>,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let shape = obs.shape();
        if shape[1] != self.inner.obs_dim() {
            return Err(value_error(format!(
                "obs has shape {:?}, expected (n, {})",
                shape,
                self.inner.obs_dim()
            )));
        }
        let o = obs.as_array();
        let n = shape[0];
        let m = self.inner.action_dim();
        let mut out = vec![0.0; n * m];
        let mut row = vec![0.0; shape[1]];
        for i in 0..n {
            for (j, v) in row.iter_mut().enumerate() {
                *v = o[[i, j]];
            }
            self.inner.act(&row, &mut out[i * m..(i + 1) * m]).py()?;
        }
        PyArray1::from_vec(py, out).reshape([n, m])
    }
}
