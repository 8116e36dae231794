//! `SimServoParams` and `SetpointFilter`: wrap `hexapod_core::servo::sim`, the simulated
//! servo's physics (the MuJoCo actuator values and the set-point path).

use crate::convert::float;
use crate::error::{value_error, IntoPy as _};
use hexapod_core::servo::{SetpointFilter, SimServoParams, SIM_SERVO_FIELDS};
use numpy::{PyArray1, PyReadwriteArray3};
use pyo3::exceptions::PyOSError;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyString};
use std::path::PathBuf;

/// The simulated AX-12A (`hexapod_core::servo::sim`): the model's actuator and joint values
/// and the set-point path's speed limit, backlash and delay. `SimServoParams()` is the
/// model's own values; keywords replace them, each checked against its range.
#[pyclass(
    name = "SimServoParams",
    module = "hexapod_env._core",
    frozen,
    eq,
    from_py_object
)]
#[derive(Clone, PartialEq)]
pub struct PySimServoParams {
    pub(crate) inner: SimServoParams,
}

fn with_fields(
    base: SimServoParams,
    fields: Option<&Bound<'_, PyDict>>,
) -> PyResult<SimServoParams> {
    let mut p = base;
    if let Some(d) = fields {
        for (k, v) in d.iter() {
            let k: String = k
                .extract()
                .map_err(|_| value_error(format!("servo_params: key {k}: expected a string")))?;
            if v.is_instance_of::<pyo3::types::PyBool>() {
                return Err(value_error(format!(
                    "servo_params.{k} = {v}: expected a number"
                )));
            }
            p.set(&k, float(&v, &format!("servo_params.{k}"))?).py()?;
        }
    }
    Ok(p)
}

#[pymethods]
impl PySimServoParams {
    #[new]
    #[pyo3(signature = (**fields))]
    fn new(fields: Option<&Bound<'_, PyDict>>) -> PyResult<Self> {
        Ok(PySimServoParams {
            inner: with_fields(SimServoParams::default(), fields)?,
        })
    }

    /// A copy with the given keywords replaced.
    #[pyo3(signature = (**fields))]
    fn replace(&self, fields: Option<&Bound<'_, PyDict>>) -> PyResult<Self> {
        Ok(PySimServoParams {
            inner: with_fields(self.inner, fields)?,
        })
    }

    /// From a `SimServoParams`, a dict, TOML text or the path of a `.toml` file (a `str`
    /// ending in `.toml` or a path); an unknown key or a value out of range is refused
    /// naming it.
    #[staticmethod]
    fn load(spec: &Bound<'_, PyAny>) -> PyResult<Self> {
        if let Ok(p) = spec.extract::<PySimServoParams>() {
            return Ok(p);
        }
        if let Ok(d) = spec.cast::<PyDict>() {
            return Self::new(Some(d));
        }
        let read = |path: PathBuf| {
            hexapod_core::files::read_text(&path).map_err(|e| {
                PyOSError::new_err(format!("servo_params: cannot read {}: {e}", path.display()))
            })
        };
        let text = if let Ok(s) = spec.cast::<PyString>() {
            let s = s.to_str()?;
            if s.ends_with(".toml") {
                read(PathBuf::from(s))?
            } else {
                s.to_owned()
            }
        } else if let Ok(path) = spec.extract::<PathBuf>() {
            read(path)?
        } else {
            return Err(value_error(format!(
                "servo_params = {}: expected a SimServoParams, a dict, TOML text or a .toml path",
                spec.repr()?
            )));
        };
        Ok(PySimServoParams {
            inner: SimServoParams::from_toml_str(&text).py()?,
        })
    }

    /// Every key's allowed range, `{name: (min, max)}`, in the core's order.
    #[staticmethod]
    fn ranges<'py>(py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        for f in SIM_SERVO_FIELDS {
            d.set_item(f.name, (f.min, f.max))?;
        }
        Ok(d)
    }

    /// Every key with its value, in the core's order.
    fn as_dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        for (f, v) in SIM_SERVO_FIELDS.iter().zip(self.inner.values()) {
            d.set_item(f.name, v)?;
        }
        Ok(d)
    }

    /// Every key as TOML (what `load` reads back).
    fn to_toml(&self) -> String {
        self.inner.to_toml()
    }

    /// Whether the set-points need the `SetpointFilter` (speed limit, backlash or delay).
    #[getter]
    fn filters_setpoints(&self) -> bool {
        self.inner.filters_setpoints()
    }

    /// Position gain [N·m/rad].
    #[getter]
    fn kp_nm_rad(&self) -> f64 {
        self.inner.kp_nm_rad
    }
    /// Joint damping [N·m·s/rad].
    #[getter]
    fn damping_nm_s_rad(&self) -> f64 {
        self.inner.damping_nm_s_rad
    }
    /// Reflected rotor inertia [kg·m²].
    #[getter]
    fn armature_kg_m2(&self) -> f64 {
        self.inner.armature_kg_m2
    }
    /// Dry friction [N·m].
    #[getter]
    fn frictionloss_nm(&self) -> f64 {
        self.inner.frictionloss_nm
    }
    /// Set-point speed limit [rad/s].
    #[getter]
    fn max_speed_rad_s(&self) -> f64 {
        self.inner.max_speed_rad_s
    }
    /// Set-point delay [s].
    #[getter]
    fn delay_s(&self) -> f64 {
        self.inner.delay_s
    }
    /// Set-point play [rad].
    #[getter]
    fn backlash_rad(&self) -> f64 {
        self.inner.backlash_rad
    }
    /// Actuator force range [N·m].
    #[getter]
    fn force_limit_nm(&self) -> f64 {
        self.inner.force_limit_nm
    }
    /// Actuator velocity gain [N·m·s/rad].
    #[getter]
    fn kv_nm_s_rad(&self) -> f64 {
        self.inner.kv_nm_s_rad
    }

    fn __repr__(&self) -> String {
        let parts: Vec<String> = SIM_SERVO_FIELDS
            .iter()
            .zip(self.inner.values())
            .map(|(f, v)| format!("{}={v:?}", f.name))
            .collect();
        format!("SimServoParams({})", parts.join(", "))
    }
}

/// The set-point path of `params` for `n` envs of `nu` servos stepped every
/// `physics_dt_s` [s]: a speed limit, then the backlash's play, then the delay (linear between physics
/// steps). Each env keeps its own history.
#[pyclass(name = "SetpointFilter", module = "hexapod_env._core")]
pub struct PySetpointFilter {
    inner: SetpointFilter,
}

#[pymethods]
impl PySetpointFilter {
    #[new]
    fn new(params: &PySimServoParams, n: usize, nu: usize, physics_dt_s: f64) -> PyResult<Self> {
        if n == 0 || n > 100_000 || nu == 0 || nu > 1000 {
            return Err(value_error(format!(
                "n = {n} and nu = {nu} must be in 1 ..= 100000 and 1 ..= 1000"
            )));
        }
        Ok(PySetpointFilter {
            inner: SetpointFilter::new(&params.inner, n, nu, physics_dt_s).py()?,
        })
    }

    /// Env `i` at rest at the set-points `q` ((nu,) [rad]).
    fn reset(&mut self, i: usize, q: Vec<f64>) -> PyResult<()> {
        self.inner.reset(i, &q).py()
    }

    /// Filters `setpoints` ((k, steps, nu) float64, C-contiguous) in place: row r is env
    /// `env + r`'s set-points, one per physics step, in order.
    #[pyo3(signature = (setpoints, env=0))]
    fn apply(&mut self, mut setpoints: PyReadwriteArray3<'_, f64>, env: usize) -> PyResult<()> {
        let shape = setpoints.as_array().shape().to_vec();
        if shape[2] != self.inner.nu() || env + shape[0] > self.inner.len() {
            return Err(value_error(format!(
                "setpoints of shape {shape:?} from env {env}: expected (k, steps, {}) with \
                 env + k <= {}",
                self.inner.nu(),
                self.inner.len()
            )));
        }
        let rows = shape[1] * shape[2];
        let all = setpoints
            .as_slice_mut()
            .map_err(|_| value_error("setpoints must be a C-contiguous array"))?;
        if rows == 0 {
            return Ok(());
        }
        for (r, chunk) in all.chunks_exact_mut(rows).enumerate() {
            self.inner.apply(env + r, chunk).py()?;
        }
        Ok(())
    }

    /// The played set-points of env `i` ((nu,) [rad]; after the speed limit and the
    /// backlash, before the delay).
    fn played<'py>(&self, py: Python<'py>, i: usize) -> PyResult<Bound<'py, PyArray1<f64>>> {
        self.inner
            .played(i)
            .map(|p| PyArray1::from_slice(py, p))
            .ok_or_else(|| value_error(format!("env = {i} is out of range")))
    }
}
