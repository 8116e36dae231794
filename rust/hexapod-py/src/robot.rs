//! `RobotRuntime`: wraps `hexapod_robot::runtime::Runtime`, the robot runtime of the `hexapod`
//! binary, so `hexapod_env.RealHexapodEnv` drives the robot through the same code.

use crate::error::{value_error, IntoPy};
use hexapod_core::engine::{PolicyIo, TASK_COMMAND_LEN};
use hexapod_core::spec::PipelineSpec;
use hexapod_robot::config::RobotConfig;
use hexapod_robot::log::TelemetryLog;
use hexapod_robot::replay::runnable_spec;
use hexapod_robot::runtime::Runtime;
use hexapod_robot::{Error, Fault, FaultKind};
use numpy::{PyArray1, PyReadonlyArray1};
use pyo3::exceptions::{PyOSError, PyRuntimeError};
use pyo3::prelude::*;
use pyo3::types::PyDict;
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
    /// `temperature`, `voltage`, `status` (alarm bits), `no_reply`, `reset` (torque found
    /// off without an alarm) or `id_collision` (more than one servo answers its id).
    kind: &'static str,
    /// Dynamixel id of the servo.
    servo_id: u8,
    /// Joint index `3 · leg + joint`.
    joint: usize,
    /// The reading: °C, V, the alarm bits, the reads missed in a row, the Torque Enable read
    /// (0) for a reset, or the id of the servo that fell silent for an ID collision (NaN
    /// when none did).
    reading: f64,
    /// The allowed range of the reading `(min, max)`: no lower limit (−inf) for the
    /// temperature, `(0, 0)` for alarm bits, `(0, max_missed_replies − 1)` for missed reads,
    /// `(1, 1)` for a reset, NaN for an ID collision.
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
            // Torque Enable read 0 where the runtime had written 1.
            FaultKind::Reset => (0.0, (1.0, 1.0), Vec::new()),
            // The servo that fell silent behind the colliding id, if another.
            FaultKind::IdCollision { silent_id } => (
                silent_id.map_or(f64::NAN, f64::from),
                (f64::NAN, f64::NAN),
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
/// bus (a bus stall past its grace too), the log and files; `ValueError` for everything
/// else (a config or an input).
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
        e @ (Error::Port { .. }
        | Error::Bus(_)
        | Error::BusStall { .. }
        | Error::Log(_)
        | Error::ConfigRead { .. }) => PyOSError::new_err(e.to_string()),
        other => value_error(other.to_string()),
    }
}

/// The robot: a serial Dynamixel bus driven by the core at the config's loop rate.
#[pyclass(name = "RobotRuntime", module = "hexapod_env._core", unsendable)]
pub struct PyRobotRuntime {
    rt: Option<Runtime>,
    stop: AtomicBool,
    /// The policy's side of a step: the core's, as in the simulation.
    io: PolicyIo,
    /// Cycles of one policy step.
    ticks: u64,
}

impl PyRobotRuntime {
    fn rt(&mut self) -> PyResult<&mut Runtime> {
        Ok(self.parts()?.0)
    }

    /// The runtime and the stop flag, borrowed apart (the loop reads the flag).
    fn parts(&mut self) -> PyResult<(&mut Runtime, &AtomicBool)> {
        let (rt, stop, _) = self.all_parts()?;
        Ok((rt, stop))
    }

    /// The runtime, the stop flag and the policy interface, borrowed apart.
    fn all_parts(&mut self) -> PyResult<(&mut Runtime, &AtomicBool, &mut PolicyIo)> {
        let rt = self
            .rt
            .as_mut()
            .ok_or_else(|| PyRuntimeError::new_err("the robot runtime is closed"))?;
        Ok((rt, &self.stop, &mut self.io))
    }
}

#[pymethods]
impl PyRobotRuntime {
    /// Opens the port of `config` (a TOML file; None: the paper's robot), or `port`, for a
    /// policy of the pipeline spec `spec` (TOML text, fields left out at their defaults;
    /// None: the config's own): its action table, observation and policy period. A spec the
    /// config does not run (another controller or action table, an IMU, another control
    /// period) is refused with `ValueError` naming the first field that differs.
    #[new]
    #[pyo3(signature = (config=None, port=None, log=None, spec=None))]
    fn new(
        config: Option<std::path::PathBuf>,
        port: Option<String>,
        log: Option<std::path::PathBuf>,
        spec: Option<&str>,
    ) -> PyResult<Self> {
        let cfg = RobotConfig::load(config.as_deref()).map_err(to_py)?;
        let trained = match spec {
            Some(text) => PipelineSpec::from_toml(text).py()?,
            None => cfg.pipeline_spec(&PipelineSpec::default()),
        };
        trained.validate().py()?;
        let spec = runnable_spec(&trained, &cfg).map_err(to_py)?;
        let log = match log {
            Some(p) => Some(TelemetryLog::create(&p).map_err(|e| to_py(Error::Log(e)))?),
            None => None,
        };
        let rt = Runtime::open(cfg, port.as_deref(), log).map_err(to_py)?;
        Ok(PyRobotRuntime {
            rt: Some(rt),
            stop: AtomicBool::new(false),
            io: PolicyIo::new(spec.action, false),
            ticks: spec.timings.ticks_per_step as u64,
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

    /// Entries of an action (the spec's action table).
    #[getter]
    fn action_len(&self) -> usize {
        self.io.action_len()
    }

    /// Entries of the observation (the core's, then the task command).
    #[getter]
    fn observation_len(&self) -> usize {
        self.io.observation_len()
    }

    /// The action table: `action_mode`, `step_size_range_m`, `step_height_range_m`,
    /// `frequency_range_hz`, `gait_hysteresis` (the simulated env's attributes of those names).
    #[getter]
    fn action_table<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let out = PyDict::new(py);
        crate::engine::action_items(&out, self.io.action_spec())?;
        Ok(out)
    }

    /// Control cycles of one policy step (the spec's `timings.ticks_per_step`).
    #[getter]
    fn ticks_per_step(&self) -> u64 {
        self.ticks
    }

    /// The gait the action decoder holds.
    #[getter]
    fn gait(&self) -> &'static str {
        self.io.gait().name()
    }

    /// An action of the spec's table that decodes to the command of the given
    /// `Controller.set_command` keywords, as `BatchEngine.encode_action`.
    #[pyo3(signature = (**fields))]
    fn encode_action<'py>(
        &self,
        py: Python<'py>,
        fields: Option<&Bound<'_, PyDict>>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        crate::controller::encode(py, self.io.action_spec(), fields)
    }

    /// The decoder back to tripod, as every episode starts.
    fn reset_policy(&mut self) {
        self.io.reset();
    }

    /// One policy step, as the simulation makes it: `action` is decoded by the spec's action
    /// table and checked against the controller's limits (a refused one raises `ValueError`
    /// naming the entry, changes nothing and runs no cycle), its command runs for
    /// `ticks_per_step` cycles, and the observation of the latest telemetry with `task` (v_x,
    /// v_y [m/s], yaw rate [rad/s]) last is returned with None, or with the fault that stopped
    /// the gait (the robot has then settled).
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        action: PyReadonlyArray1<'_, f64>,
        task: [f64; TASK_COMMAND_LEN],
    ) -> PyResult<(Bound<'py, PyArray1<f64>>, Option<PyServoFault>)> {
        let action = action.as_slice()?.to_vec();
        let ticks = self.ticks;
        let mut obs = vec![0.0; self.io.observation_len()];
        let (rt, stop, io) = self.all_parts()?;
        let fault = py
            .detach(|| rt.policy_step(io, &action, &task, ticks, stop, &mut obs))
            .map_err(to_py)?;
        Ok((
            PyArray1::from_vec(py, obs),
            fault.as_ref().map(PyServoFault::from),
        ))
    }

    /// The observation of the latest telemetry followed by `task` (v_x, v_y [m/s], yaw rate
    /// [rad/s]): what the simulated env gives a policy.
    fn observation<'py>(
        &mut self,
        py: Python<'py>,
        task: [f64; TASK_COMMAND_LEN],
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let mut out = vec![0.0; self.io.observation_len()];
        let (rt, _, io) = self.all_parts()?;
        io.observe(rt.controller(), rt.readings(), None, &task, &mut out)
            .py()?;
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
