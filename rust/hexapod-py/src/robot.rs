//! `RobotRuntime`: wraps `hexapod_robot::runtime::Runtime`, the robot runtime of the `hexapod`
//! binary, so `hexapod_env.RealHexapodEnv` drives the robot through the same code.

use crate::controller::apply_fields;
use crate::error::{value_error, IntoPy};
use hexapod_core::engine::{assemble_observation, TASK_COMMAND_LEN};
use hexapod_core::observation::ObservationLayout;
use hexapod_core::spec::PipelineSpec;
use hexapod_robot::config::RobotConfig;
use hexapod_robot::log::TelemetryLog;
use hexapod_robot::runtime::{RunError, Runtime};
use numpy::PyArray1;
use pyo3::exceptions::{PyOSError, PyRuntimeError};
use pyo3::prelude::*;
use std::sync::atomic::AtomicBool;

fn to_py(e: RunError) -> PyErr {
    match e {
        RunError::Config(s) => value_error(s),
        RunError::Core(e) => crate::error::to_py(e),
        RunError::Bus(e) => PyOSError::new_err(format!("bus: {e}")),
        RunError::Log(e) => PyOSError::new_err(format!("telemetry log: {e}")),
        e @ RunError::StartFault(_) => PyRuntimeError::new_err(e.to_string()),
    }
}

/// The robot: a serial Dynamixel bus driven by the core at the config's loop rate.
#[pyclass(name = "RobotRuntime", module = "hexapod_env._core", unsendable)]
pub struct PyRobotRuntime {
    rt: Option<Runtime>,
    stop: AtomicBool,
}

impl PyRobotRuntime {
    fn rt(&mut self) -> PyResult<&mut Runtime> {
        Ok(self.parts()?.0)
    }

    /// The runtime and the stop flag, borrowed apart (the loop reads the flag).
    fn parts(&mut self) -> PyResult<(&mut Runtime, &AtomicBool)> {
        let rt = self
            .rt
            .as_mut()
            .ok_or_else(|| PyRuntimeError::new_err("the robot runtime is closed"))?;
        Ok((rt, &self.stop))
    }
}

#[pymethods]
impl PyRobotRuntime {
    /// Opens the port of `config` (a TOML file; None: the paper's robot), or `port`.
    #[new]
    #[pyo3(signature = (config=None, port=None, log=None))]
    fn new(
        config: Option<std::path::PathBuf>,
        port: Option<String>,
        log: Option<std::path::PathBuf>,
    ) -> PyResult<Self> {
        let cfg = RobotConfig::load(config.as_deref()).map_err(value_error)?;
        let log = match log {
            Some(p) => Some(TelemetryLog::create(&p).map_err(|e| to_py(RunError::Log(e)))?),
            None => None,
        };
        let rt = Runtime::open(cfg, port.as_deref(), log).map_err(to_py)?;
        Ok(PyRobotRuntime {
            rt: Some(rt),
            stop: AtomicBool::new(false),
        })
    }

    /// Control period [s] (1 / loop_hz).
    #[getter]
    fn period(&mut self) -> PyResult<f64> {
        Ok(self.rt()?.config().period_s())
    }

    /// Start sequence: read every position and every servo's health, torque on, move slowly
    /// to the stance. A servo fault found before the torque is on raises `RuntimeError`
    /// naming the servo and the reason; a servo that does not answer, `ValueError`.
    fn start(&mut self, py: Python<'_>) -> PyResult<()> {
        let (rt, stop) = self.parts()?;
        py.detach(|| rt.start(stop)).map_err(to_py)
    }

    /// Applies a command (the keywords of `Controller.set_command`; fields not given keep
    /// their value) and runs `cycles` cycles; returns None, or the fault that stopped the
    /// gait (the robot has then settled).
    #[pyo3(signature = (cycles, gait=None, step_size=None, step_height=None, heading=None, turn=None, frequency=None))]
    #[allow(clippy::too_many_arguments)]
    fn step(
        &mut self,
        py: Python<'_>,
        cycles: u64,
        gait: Option<&str>,
        step_size: Option<Bound<'_, PyAny>>,
        step_height: Option<Bound<'_, PyAny>>,
        heading: Option<Bound<'_, PyAny>>,
        turn: Option<Bound<'_, PyAny>>,
        frequency: Option<Bound<'_, PyAny>>,
    ) -> PyResult<Option<String>> {
        let (rt, stop) = self.parts()?;
        let cmd = apply_fields(
            *rt.controller().command(),
            gait,
            step_size,
            step_height,
            heading,
            turn,
            frequency,
        )?;
        let fault = py
            .detach(|| rt.step_cycles(&cmd, cycles, stop))
            .map_err(to_py)?;
        Ok(fault.map(|f| f.to_string()))
    }

    /// The core's observation of the latest telemetry (98 entries) followed by `task`
    /// (v_x, v_y [m/s], yaw rate [rad/s]): what the simulated env gives a policy.
    fn observation<'py>(
        &mut self,
        py: Python<'py>,
        task: [f64; 3],
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let rt = self.rt()?;
        let mut out = vec![0.0; ObservationLayout { imu: false }.len() + TASK_COMMAND_LEN];
        assemble_observation(rt.controller(), rt.readings(), None, &task, &mut out)
            .ok_or_else(|| value_error("observation buffer too short"))?;
        Ok(PyArray1::from_vec(py, out))
    }

    /// Settles in the stance.
    fn settle(&mut self, py: Python<'_>) -> PyResult<()> {
        let rt = self.rt()?;
        py.detach(|| rt.settle()).map_err(to_py)
    }

    /// Settles, applies the configured stop mode and closes the port.
    fn close(&mut self, py: Python<'_>) -> PyResult<()> {
        if let Some(mut rt) = self.rt.take() {
            py.detach(|| rt.shutdown()).map_err(to_py)?;
        }
        Ok(())
    }
}

/// The first field where the pipeline spec `spec` (TOML) differs from the robot `config`'s
/// (a TOML file; None: the paper's robot): its controller, servo encoding and action table;
/// `None` if a policy of that spec can run on it.
#[pyfunction]
#[pyo3(signature = (config, spec))]
pub fn robot_spec_difference(
    config: Option<std::path::PathBuf>,
    spec: &str,
) -> PyResult<Option<String>> {
    let cfg = RobotConfig::load(config.as_deref()).map_err(value_error)?;
    let trained = PipelineSpec::from_toml(spec).py()?;
    Ok(trained.first_difference(&cfg.pipeline_spec(&trained)))
}
