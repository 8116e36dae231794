//! `RobotRuntime`: wraps `hexapod_robot::runtime::Runtime`, the robot runtime of the `hexapod`
//! binary, so `hexapod_env.RealHexapodEnv` drives the robot through the same code.

use crate::controller::apply_fields;
use crate::error::{value_error, IntoPy};
use hexapod_core::engine::{assemble_observation, TASK_COMMAND_LEN};
use hexapod_core::observation::ObservationLayout;
use hexapod_core::spec::PipelineSpec;
use hexapod_robot::config::RobotConfig;
use hexapod_robot::log::TelemetryLog;
use hexapod_robot::runtime::Runtime;
use hexapod_robot::{Error, Fault, FaultKind};
use numpy::PyArray1;
use pyo3::exceptions::{PyOSError, PyRuntimeError};
use pyo3::prelude::*;
use std::sync::atomic::AtomicBool;

pyo3::create_exception!(
    hexapod_env._core,
    ServoFaultError,
    PyRuntimeError,
    "A servo fault that refused the start (before any torque was on); `.fault` is the \
     `ServoFault`."
);

/// A servo fault, as the runtime found it: which servo, what it read, what was allowed.
#[pyclass(name = "ServoFault", module = "hexapod_env._core", frozen, get_all)]
#[derive(Clone)]
pub struct PyServoFault {
    /// `temperature`, `voltage`, `status` (alarm bits) or `no_reply`.
    kind: &'static str,
    /// Dynamixel id of the servo.
    servo_id: u8,
    /// Joint index `3 · leg + joint`.
    joint: usize,
    /// The reading: °C, V, the alarm bits, or the reads missed in a row.
    reading: f64,
    /// The allowed range of the reading `(min, max)`: no lower limit (−inf) for the
    /// temperature, `(0, 0)` for alarm bits, `(0, max_missed_replies − 1)` for missed reads.
    limit: (f64, f64),
    /// The alarm bit names (`overload`, `overheating`, `input voltage`), for `status`.
    alarms: Vec<&'static str>,
    /// The runtime's message: `servo 8 (LR femur): temperature 75 °C above 70 °C`.
    message: String,
}

impl From<&Fault> for PyServoFault {
    fn from(f: &Fault) -> Self {
        let (reading, limit, alarms) = match f.kind {
            FaultKind::Temperature {
                celsius,
                max_celsius,
            } => (celsius, (f64::NEG_INFINITY, max_celsius), Vec::new()),
            FaultKind::Voltage {
                volts,
                min_volts,
                max_volts,
            } => (volts, (min_volts, max_volts), Vec::new()),
            FaultKind::Status(bits) => (f64::from(bits.0), (0.0, 0.0), bits.names()),
            FaultKind::NoReply { reads, max_reads } => (
                f64::from(reads),
                (0.0, f64::from(max_reads.saturating_sub(1))),
                Vec::new(),
            ),
            _ => (f64::NAN, (f64::NAN, f64::NAN), Vec::new()),
        };
        PyServoFault {
            kind: f.kind.name(),
            servo_id: f.id,
            joint: f.joint,
            reading,
            limit,
            alarms,
            message: f.to_string(),
        }
    }
}

#[pymethods]
impl PyServoFault {
    fn __str__(&self) -> String {
        self.message.clone()
    }

    fn __repr__(&self) -> String {
        format!(
            "ServoFault(kind={:?}, servo_id={}, joint={}, reading={}, limit={:?})",
            self.kind, self.servo_id, self.joint, self.reading, self.limit
        )
    }
}

/// The runtime's errors as Python exceptions: `ServoFaultError` (a `RuntimeError`) for a
/// start refused by a servo fault, with the fault as `.fault`; `OSError` for the port, the
/// bus, the log and files; `ValueError` for everything else (a config or an input).
fn to_py(e: Error) -> PyErr {
    match e {
        Error::Core(e) => crate::error::to_py(e),
        Error::StartFault(ref f) => {
            let fault = PyServoFault::from(f);
            let err = ServoFaultError::new_err(e.to_string());
            Python::attach(|py| {
                // Setting an attribute on a fresh exception instance cannot fail in practice;
                // if it did, the message still names the servo and the reading.
                let _ = err.value(py).setattr("fault", fault);
            });
            err
        }
        e @ (Error::Port { .. } | Error::Bus(_) | Error::Log(_) | Error::ConfigRead { .. }) => {
            PyOSError::new_err(e.to_string())
        }
        other => value_error(other.to_string()),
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
        let cfg = RobotConfig::load(config.as_deref()).map_err(to_py)?;
        let log = match log {
            Some(p) => Some(TelemetryLog::create(&p).map_err(|e| to_py(Error::Log(e)))?),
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
    #[pyo3(signature = (cycles, gait=None, step_size=None, step_height=None, direction=None, turn=None, frequency=None))]
    #[allow(clippy::too_many_arguments)]
    fn step(
        &mut self,
        py: Python<'_>,
        cycles: u64,
        gait: Option<&str>,
        step_size: Option<Bound<'_, PyAny>>,
        step_height: Option<Bound<'_, PyAny>>,
        direction: Option<Bound<'_, PyAny>>,
        turn: Option<Bound<'_, PyAny>>,
        frequency: Option<Bound<'_, PyAny>>,
    ) -> PyResult<Option<PyServoFault>> {
        let (rt, stop) = self.parts()?;
        let cmd = apply_fields(
            *rt.controller().command(),
            gait,
            step_size,
            step_height,
            direction,
            turn,
            frequency,
        )?;
        let fault = py
            .detach(|| rt.step_cycles(&cmd, cycles, stop))
            .map_err(to_py)?;
        Ok(fault.as_ref().map(PyServoFault::from))
    }

    /// The core's observation of the latest telemetry (107 entries) followed by `task`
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
    let cfg = RobotConfig::load(config.as_deref()).map_err(to_py)?;
    let trained = PipelineSpec::from_toml(spec).py()?;
    Ok(trained.first_difference(&cfg.pipeline_spec(&trained)))
}
