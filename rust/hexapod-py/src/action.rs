//! `ActionDecoder`: wraps `hexapod_core::action::ActionDecoder`, the decoding the robot
//! runtime applies to a replayed policy's actions (tested equal to the env's).

use crate::error::IntoPy;
use hexapod_core::action::ActionDecoder;
use hexapod_core::spec::PipelineSpec;
use pyo3::prelude::*;
use pyo3::types::PyDict;

/// An action in [-1, 1] → the CPG command, with the gait hysteresis.
#[pyclass(name = "ActionDecoder", module = "hexapod_env._core")]
pub struct PyActionDecoder {
    inner: ActionDecoder,
}

#[pymethods]
impl PyActionDecoder {
    /// The decoder of the action table of `spec` (TOML; default: the core's) with the
    /// `[action]` keywords given (`action_mode`, `step_size_range_m`, …) laid over it.
    #[new]
    #[pyo3(signature = (spec=None, **fields))]
    fn new(spec: Option<&str>, fields: Option<&Bound<'_, PyDict>>) -> PyResult<Self> {
        let base = match spec {
            Some(text) => PipelineSpec::from_toml(text).py()?,
            None => PipelineSpec::default(),
        };
        let spec = crate::spec::overlay(&base, fields, Some(&["action"]))?;
        Ok(PyActionDecoder {
            inner: ActionDecoder::new(spec.action),
        })
    }

    /// The command of `action` as `Controller.set_command`'s keywords.
    fn decode<'py>(&mut self, py: Python<'py>, action: Vec<f64>) -> PyResult<Bound<'py, PyDict>> {
        let c = self.inner.decode(&action).py()?;
        let d = PyDict::new(py);
        d.set_item("gait", c.gait.label())?;
        d.set_item("step_size", c.step_size_m.to_vec())?;
        d.set_item("step_height", c.step_height_m.to_vec())?;
        d.set_item("direction", c.direction_rad)?;
        d.set_item("turn", c.turn)?;
        d.set_item("frequency", c.frequency_hz)?;
        if self.inner.spec().mode.posture_entries() > 0 {
            crate::controller::posture_items(&d, &c.posture)?;
        }
        Ok(d)
    }
}
