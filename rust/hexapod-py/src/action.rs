//! `ActionDecoder`: wraps `hexapod_core::action::ActionDecoder`, the decoding the robot
//! runtime applies to a replayed policy's actions (tested equal to the env's).

use crate::error::IntoPy;
use hexapod_core::action::{ActionDecoder, ActionSpec};
use pyo3::prelude::*;
use pyo3::types::PyDict;

/// An action in [-1, 1] → the CPG command, with the gait hysteresis.
#[pyclass(name = "ActionDecoder", module = "hexapod_env._core")]
pub struct PyActionDecoder {
    inner: ActionDecoder,
}

#[pymethods]
impl PyActionDecoder {
    #[new]
    #[pyo3(signature = (action_mode=None, step_size_range=None, step_height_range=None, frequency_range=None, gait_hysteresis=None))]
    fn new(
        action_mode: Option<&str>,
        step_size_range: Option<(f64, f64)>,
        step_height_range: Option<(f64, f64)>,
        frequency_range: Option<(f64, f64)>,
        gait_hysteresis: Option<f64>,
    ) -> PyResult<Self> {
        let d = ActionSpec::default();
        let mode = match action_mode {
            None => d.mode,
            Some(name) => crate::engine::mode(name)?,
        };
        let step_size_range = step_size_range.unwrap_or(d.step_size_range_m);
        let step_height_range = step_height_range.unwrap_or(d.step_height_range_m);
        let frequency_range = frequency_range.unwrap_or(d.frequency_range_hz);
        let gait_hysteresis = gait_hysteresis.unwrap_or(d.gait_hysteresis);
        Ok(PyActionDecoder {
            inner: ActionDecoder::new(ActionSpec {
                mode,
                step_size_range_m: step_size_range,
                step_height_range_m: step_height_range,
                frequency_range_hz: frequency_range,
                gait_hysteresis,
                posture: d.posture,
            }),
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
