//! `RobotGeometry`: wraps `hexapod_core::kinematics::RobotGeometry`.

use crate::error::{value_error, IntoPy};
use hexapod_core::kinematics::RobotGeometry;
use hexapod_core::NUM_LEGS;
use nalgebra::Vector3;
use numpy::{PyArray1, PyArray2, PyArrayMethods};
use pyo3::prelude::*;

/// Robot geometry (lengths in metres, angles in radians); `RobotGeometry.paper()` is the
/// paper's robot.
#[pyclass(name = "RobotGeometry", module = "hexapod_env._core", from_py_object)]
#[derive(Clone)]
pub struct PyRobotGeometry {
    /// The core geometry.
    pub inner: RobotGeometry,
}

fn leg_index(leg: usize) -> PyResult<usize> {
    if leg < NUM_LEGS {
        Ok(leg)
    } else {
        Err(value_error(format!(
            "leg = {leg} is out of range: allowed 0 ..= 5"
        )))
    }
}

fn vec3(x: Vec<f64>, name: &str) -> PyResult<Vector3<f64>> {
    if x.len() != 3 || !x.iter().all(|v| v.is_finite()) {
        return Err(value_error(format!(
            "{name} must be three finite floats, got {x:?}"
        )));
    }
    Ok(Vector3::new(x[0], x[1], x[2]))
}

#[pymethods]
impl PyRobotGeometry {
    /// The paper's robot.
    #[staticmethod]
    fn paper() -> Self {
        PyRobotGeometry {
            inner: RobotGeometry::paper(),
        }
    }

    /// Loads and validates a geometry from a TOML file (missing fields: the paper's values).
    #[staticmethod]
    fn from_toml(path: std::path::PathBuf) -> PyResult<Self> {
        Ok(PyRobotGeometry {
            inner: RobotGeometry::from_toml_file(&path).py()?,
        })
    }

    /// Parses and validates a geometry from TOML text.
    #[staticmethod]
    fn from_toml_str(text: &str) -> PyResult<Self> {
        Ok(PyRobotGeometry {
            inner: RobotGeometry::from_toml_str(text).py()?,
        })
    }

    /// The geometry as TOML text.
    fn to_toml(&self) -> PyResult<String> {
        self.inner.to_toml_string().py()
    }

    /// L0, body centre to coxa axis [m].
    #[getter]
    fn hip_radius(&self) -> f64 {
        self.inner.hip_radius_m
    }
    /// L1, coxa [m].
    #[getter]
    fn coxa(&self) -> f64 {
        self.inner.coxa_m
    }
    /// L2, femur [m].
    #[getter]
    fn femur(&self) -> f64 {
        self.inner.femur_m
    }
    /// L3, tibia [m].
    #[getter]
    fn tibia(&self) -> f64 {
        self.inner.tibia_m
    }
    /// Hip height above the ground when standing [m].
    #[getter]
    fn body_height(&self) -> f64 {
        self.inner.body_height_m
    }
    /// Mounting angles θ0 of the six legs [rad].
    #[getter]
    fn mount_angles<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, &self.inner.mount_angles_rad)
    }
    /// Joint limits (coxa, femur, tibia) × (min, max) [rad].
    #[getter]
    fn joint_limits<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let v: Vec<f64> = self
            .inner
            .joint_limits_rad
            .iter()
            .flatten()
            .copied()
            .collect();
        PyArray1::from_vec(py, v).reshape([3, 2])
    }
    /// Neutral foot point of a leg (0–5) in the body frame [m].
    fn neutral_foot<'py>(
        &self,
        py: Python<'py>,
        leg: usize,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let p = self.inner.neutral_foot(leg_index(leg)?);
        Ok(PyArray1::from_slice(py, p.as_slice()))
    }
    /// Forward kinematics (eq. 5): foot position [m] of `leg` for joint angles `q` [rad].
    fn forward<'py>(
        &self,
        py: Python<'py>,
        leg: usize,
        q: Vec<f64>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let q = vec3(q, "q")?;
        let p = self.inner.forward(leg_index(leg)?, &[q.x, q.y, q.z]);
        Ok(PyArray1::from_slice(py, p.as_slice()))
    }
    /// Inverse kinematics (eq. 6–11): `(q, clamped)` for a foot target [m].
    fn inverse<'py>(
        &self,
        py: Python<'py>,
        leg: usize,
        target: Vec<f64>,
    ) -> PyResult<(Bound<'py, PyArray1<f64>>, bool)> {
        let p = vec3(target, "target")?;
        let (q, report) = self.inner.inverse(leg_index(leg)?, &p);
        Ok((PyArray1::from_slice(py, &q), report.clamped()))
    }
    /// Leg Jacobian ∂p/∂q (3 × 3) [m/rad].
    fn jacobian<'py>(
        &self,
        py: Python<'py>,
        leg: usize,
        q: Vec<f64>,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let q = vec3(q, "q")?;
        let j = self.inner.jacobian(leg_index(leg)?, &[q.x, q.y, q.z]);
        let rows: Vec<f64> = (0..3)
            .flat_map(|r| (0..3).map(move |c| j[(r, c)]))
            .collect();
        PyArray1::from_vec(py, rows).reshape([3, 3])
    }

    fn __repr__(&self) -> String {
        format!(
            "RobotGeometry(L0={}, L1={}, L2={}, L3={}, body_height={})",
            self.inner.hip_radius_m,
            self.inner.coxa_m,
            self.inner.femur_m,
            self.inner.tibia_m,
            self.inner.body_height_m
        )
    }
}
