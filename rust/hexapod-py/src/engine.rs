//! `BatchEngine`: wraps `hexapod_core::engine::BatchEngine`, the policy-step engine of the
//! simulated env (single and vector): two calls per policy step, `act` and `finish`, both
//! without the GIL. Keyword arguments left out take the core's defaults
//! (`hexapod_core::engine`, `hexapod_core::action`); `BatchEngine.defaults()` lists them.

use crate::error::{value_error, IntoPy};
use crate::kinematics::PyRobotGeometry;
use hexapod_core::action::ActionSpec;
use hexapod_core::engine::{
    imu_reading, Actuators, BatchEngine, EngineParams, PolicyStep, StateLayout, StepOutcome,
    REWARD_TERM_NAMES, TASK_COMMAND_LEN,
};
use hexapod_core::kinematics::RobotGeometry;
use hexapod_core::observation::ObservationLayout;
use hexapod_core::spec::{keywords, PipelineSpec};
use hexapod_core::NUM_JOINTS;
use numpy::{
    PyArray1, PyArrayMethods, PyReadonlyArray1, PyReadonlyArray2, PyReadonlyArray3,
    PyReadwriteArray2, PyReadwriteArray3,
};
use pyo3::prelude::*;
use pyo3::types::PyDict;

/// Columns of the `stats` array `finish` writes, one row per robot.
const STATS_LEN: usize = StepOutcome::STATS_NAMES.len();

fn actuators(a: PyReadonlyArray2<'_, f64>) -> PyResult<Actuators> {
    let v = a.as_array();
    if v.shape() != [6, NUM_JOINTS] {
        return Err(value_error(format!(
            "actuators must have shape (6, 18) (gain, bias0, bias1, bias2, force_lo, \
             force_hi), got {:?}",
            v.shape()
        )));
    }
    let row = |r: usize| -> [f64; NUM_JOINTS] { core::array::from_fn(|k| v[[r, k]]) };
    Ok(Actuators {
        gain: row(0),
        bias0: row(1),
        bias1: row(2),
        bias2: row(3),
        force_lo: row(4),
        force_hi: row(5),
    })
}

/// The action table's keywords (`action_mode`, `step_size_range_m`, `step_height_range_m`,
/// `frequency_range_hz`, `gait_hysteresis`) with their values in `a`, into `out`.
pub(crate) fn action_items(out: &Bound<'_, PyDict>, a: &ActionSpec) -> PyResult<()> {
    let spec = PipelineSpec {
        action: *a,
        ..PipelineSpec::default()
    };
    let all = crate::spec::keyword_dict(out.py(), &spec)?;
    for k in keywords().into_iter().filter(|k| k.section == "action") {
        if let Some(v) = all.get_item(&k.name)? {
            out.set_item(&k.name, v)?;
        }
    }
    Ok(())
}

/// N simulated robots' policy steps (action decoding, CPG controller, command latency,
/// simulated AX-12A servos, energy, task reward, fall test and observation).
#[pyclass(name = "BatchEngine", module = "hexapod_env._core")]
pub struct PyBatchEngine {
    inner: BatchEngine,
    layout: StateLayout,
    spec: PipelineSpec,
    params: EngineParams,
    outcomes: Vec<StepOutcome>,
}

impl PyBatchEngine {
    fn engine(&mut self, i: usize) -> PyResult<&mut PolicyStep> {
        let n = self.inner.len();
        self.inner.get_mut(i).ok_or_else(|| {
            value_error(format!(
                "env = {i} is out of range: allowed 0 ..= {}",
                n - 1
            ))
        })
    }
}

#[pymethods]
impl PyBatchEngine {
    /// `n` robots of `geometry` (default: the paper's), for a physics model with `nq`
    /// positions, `nv` velocities and state rows of `state_size` entries, whose bodies
    /// weigh `mass` [kg]. `spec` is a pipeline spec's TOML (default: the core's), and every
    /// other keyword is a spec keyword (`spec_keywords()`) laid over it.
    #[new]
    #[pyo3(signature = (n, *, nq, nv, state_size, mass, geometry=None, spec=None, **fields))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        n: usize,
        nq: usize,
        nv: usize,
        state_size: usize,
        mass: f64,
        geometry: Option<PyRobotGeometry>,
        spec: Option<&str>,
        fields: Option<&Bound<'_, PyDict>>,
    ) -> PyResult<Self> {
        if n == 0 || n > 100_000 {
            return Err(value_error(format!(
                "num_envs = {n} is out of range: allowed 1 ..= 100000"
            )));
        }
        let base = match spec {
            Some(text) => PipelineSpec::from_toml(text).py()?,
            None => PipelineSpec::default(),
        };
        let base = crate::spec::overlay(&base, fields, None)?;
        let params = base.engine_params();
        let g: RobotGeometry = geometry.map(|g| g.inner).unwrap_or_default();
        let controller = base.controller(&g).py()?;
        let one = PolicyStep::new(controller, params, mass).py()?;
        let layout = StateLayout::full_physics(nq, nv, state_size).py()?;
        Ok(PyBatchEngine {
            inner: BatchEngine::new(one, n).py()?,
            layout,
            spec: base,
            params,
            outcomes: vec![StepOutcome::default(); n],
        })
    }

    /// The core's default of every spec keyword, as a dict.
    #[staticmethod]
    fn defaults<'py>(py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        crate::spec::keyword_dict(py, &PipelineSpec::default())
    }

    /// Every spec keyword with the value in force, as a dict.
    #[getter]
    fn resolved<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        crate::spec::keyword_dict(py, &self.spec)
    }

    /// The resolved pipeline spec (`hexapod_core::spec`), as TOML.
    #[getter]
    fn spec(&self) -> PyResult<String> {
        self.spec.to_toml().py()
    }

    /// Number of robots.
    fn __len__(&self) -> usize {
        self.inner.len()
    }

    /// Entries of an action.
    #[getter]
    fn action_len(&self) -> usize {
        self.params.action.len()
    }

    /// An action of this engine's table that decodes to the command of the given
    /// `Controller.set_command` keywords (fields not given: the default command), as a
    /// float64 array: score 1 for the gait, −1 for the others, every other entry the
    /// inverse of its mapping, clipped to [-1, 1].
    #[pyo3(signature = (**fields))]
    fn encode_action<'py>(
        &self,
        py: Python<'py>,
        fields: Option<&Bound<'_, PyDict>>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        crate::controller::encode(py, &self.params.action, fields)
    }

    /// Entries of an observation (the core's, then the task command).
    #[getter]
    fn observation_len(&self) -> usize {
        self.params.observation_len()
    }

    /// Index of the task command in the observation.
    #[getter]
    fn command_index(&self) -> usize {
        ObservationLayout {
            imu: self.params.use_imu,
        }
        .len()
    }

    /// Physics steps per policy step.
    #[getter]
    fn physics_steps(&self) -> usize {
        self.params.timings.physics_steps()
    }

    /// Controller ticks per policy step.
    #[getter]
    fn ticks_per_step(&self) -> usize {
        self.params.timings.ticks_per_step
    }

    /// Names of the columns of `finish`'s stats array (the last column, `gait`, is the
    /// index of the gait in `gait_names()`).
    #[staticmethod]
    fn stats_names() -> Vec<&'static str> {
        StepOutcome::STATS_NAMES.to_vec()
    }

    /// The observation's layout: name → (start, stop) of each slice (the core's table in
    /// `hexapod_core::observation`, then `task_command`), like Gymnasium's
    /// `observation_structure`.
    #[staticmethod]
    #[pyo3(signature = (use_imu=false))]
    fn observation_structure<'py>(py: Python<'py>, use_imu: bool) -> PyResult<Bound<'py, PyDict>> {
        let layout = ObservationLayout { imu: use_imu };
        let sizes = layout.slices().chain([("task_command", TASK_COMMAND_LEN)]);
        let out = PyDict::new(py);
        let mut start = 0;
        for (name, len) in sizes {
            out.set_item(name, (start, start + len))?;
            start += len;
        }
        Ok(out)
    }

    /// Names of the reward terms.
    #[staticmethod]
    fn reward_names() -> Vec<&'static str> {
        REWARD_TERM_NAMES.to_vec()
    }

    /// The gait labels by the step statistics' gait index
    /// (`hexapod_core::action::POSTURE_GAITS`, then `custom`).
    #[staticmethod]
    fn gait_labels() -> Vec<&'static str> {
        let mut out: Vec<&'static str> = hexapod_core::action::POSTURE_GAITS
            .iter()
            .map(|g| g.name())
            .collect();
        out.push(hexapod_core::gait::GaitKind::Custom.name());
        out
    }

    /// Starts robot `env`'s episode from its qpos (25) with its `actuators` ((6, 18): gain,
    /// bias0, bias1, bias2, force_lo, force_hi) and `latency_ticks` of command latency.
    fn reset(
        &mut self,
        env: usize,
        qpos: PyReadonlyArray1<'_, f64>,
        actuators_: PyReadonlyArray2<'_, f64>,
        latency_ticks: usize,
    ) -> PyResult<()> {
        let acts = actuators(actuators_)?;
        let q = qpos.to_vec()?;
        self.engine(env)?.reset(&q, &acts, latency_ticks).py()
    }

    /// Makes robot `env`'s servo readings `ticks` control ticks old (fewer than a step).
    fn set_observation_delay(&mut self, env: usize, ticks: usize) -> PyResult<()> {
        self.engine(env)?.set_observation_delay(ticks).py()
    }

    /// Replaces robot `env`'s actuators mid-episode ((6, 18)).
    fn set_actuators(&mut self, env: usize, actuators_: PyReadonlyArray2<'_, f64>) -> PyResult<()> {
        let acts = actuators(actuators_)?;
        self.engine(env)?.set_actuators(&acts).py()
    }

    /// Robot `env`'s observation at the start of its episode into `out` (observation_len,).
    #[pyo3(signature = (env, qpos, qvel, ctrl, task_command, out, imu=None))]
    #[allow(clippy::too_many_arguments)]
    fn observe_reset(
        &mut self,
        env: usize,
        qpos: PyReadonlyArray1<'_, f64>,
        qvel: PyReadonlyArray1<'_, f64>,
        ctrl: PyReadonlyArray1<'_, f64>,
        task_command: (f64, f64, f64),
        mut out: numpy::PyReadwriteArray1<'_, f64>,
        imu: Option<PyReadonlyArray1<'_, f64>>,
    ) -> PyResult<()> {
        let reading = match &imu {
            Some(m) => {
                let v = m
                    .as_slice()
                    .map_err(|_| value_error("imu must be contiguous"))?;
                if v.len() != ObservationLayout::IMU {
                    return Err(value_error(format!(
                        "imu must have 10 entries, got {}",
                        v.len()
                    )));
                }
                Some(imu_reading(v))
            }
            None => None,
        };
        let (q, qd, c) = (qpos.to_vec()?, qvel.to_vec()?, ctrl.to_vec()?);
        let cmd = [task_command.0, task_command.1, task_command.2];
        let o = out
            .as_slice_mut()
            .map_err(|_| value_error("out must be contiguous"))?;
        self.engine(env)?
            .observe_reset(&q, &qd, &c, &cmd, reading.as_ref(), o)
            .py()
    }

    /// Applies `actions` ((n, action_len) float64) and drives every robot through the
    /// policy step without the GIL, writing the servo set-points into `setpoints`
    /// ((n, physics_steps, 18) [rad]). Every action is checked first: a `ValueError` names
    /// the env and the entry, and then no env's state has changed.
    fn act(
        &mut self,
        py: Python<'_>,
        actions: PyReadonlyArray2<'_, f64>,
        mut setpoints: PyReadwriteArray3<'_, f64>,
    ) -> PyResult<()> {
        let acts = actions
            .as_slice()
            .map_err(|_| value_error("actions must be a C-contiguous array"))?;
        let out = setpoints
            .as_slice_mut()
            .map_err(|_| value_error("setpoints must be a C-contiguous array"))?;
        let inner = &mut self.inner;
        py.detach(|| inner.act(acts, out)).py()
    }

    /// Finishes the step of every robot without the GIL: `states` ((n, physics_steps,
    /// state_size), as `rollout` records them), `setpoints` (from `act`), `task_commands`
    /// ((n, 3)), `warned` ((n,) bool: the simulator warned), `imu` ((n, 10), with
    /// `use_imu`). Writes the observations into `obs` ((n, observation_len)) and the stats
    /// into `stats` ((n, 15), columns `stats_names()`).
    #[pyo3(signature = (states, setpoints, task_commands, warned, obs, stats, imu=None))]
    #[allow(clippy::too_many_arguments)]
    fn finish(
        &mut self,
        py: Python<'_>,
        states: PyReadonlyArray3<'_, f64>,
        setpoints: PyReadonlyArray3<'_, f64>,
        task_commands: PyReadonlyArray2<'_, f64>,
        warned: PyReadonlyArray1<'_, bool>,
        mut obs: PyReadwriteArray2<'_, f64>,
        mut stats: PyReadwriteArray2<'_, f64>,
        imu: Option<PyReadonlyArray2<'_, f64>>,
    ) -> PyResult<()> {
        let contiguous = |name: &str| value_error(format!("{name} must be a C-contiguous array"));
        let st = states.as_slice().map_err(|_| contiguous("states"))?;
        let sp = setpoints.as_slice().map_err(|_| contiguous("setpoints"))?;
        let cmd = task_commands
            .as_slice()
            .map_err(|_| contiguous("task_commands"))?;
        if task_commands.as_array().shape()[1] != TASK_COMMAND_LEN {
            return Err(value_error("task_commands must have shape (n, 3)"));
        }
        let w = warned.as_slice().map_err(|_| contiguous("warned"))?;
        let m = match &imu {
            Some(a) => Some(a.as_slice().map_err(|_| contiguous("imu"))?),
            None => None,
        };
        let o = obs.as_slice_mut().map_err(|_| contiguous("obs"))?;
        let n = self.inner.len();
        let s = stats.as_slice_mut().map_err(|_| contiguous("stats"))?;
        if s.len() != n * STATS_LEN {
            return Err(value_error(format!(
                "stats must have shape ({n}, {STATS_LEN}), got {} entries",
                s.len()
            )));
        }
        let (inner, layout, outcomes) = (&mut self.inner, &self.layout, &mut self.outcomes);
        py.detach(|| inner.finish(st, layout, sp, cmd, m, w, o, outcomes))
            .py()?;
        for (row, r) in s.chunks_exact_mut(STATS_LEN).zip(outcomes.iter()) {
            row.copy_from_slice(&r.stats_row());
        }
        Ok(())
    }

    /// The gait robot `env`'s action decoder holds (the gait of its last action).
    fn gait(&self, env: usize) -> PyResult<&'static str> {
        let e = self
            .inner
            .get(env)
            .ok_or_else(|| value_error(format!("env = {env} is out of range")))?;
        Ok(e.decoder_gait().name())
    }

    /// The command in force in robot `env`'s controller, as a dict (`Controller.command`).
    fn command<'py>(&self, py: Python<'py>, env: usize) -> PyResult<Bound<'py, PyDict>> {
        let e = self
            .inner
            .get(env)
            .ok_or_else(|| value_error(format!("env = {env} is out of range")))?;
        crate::controller::command_dict(py, e.controller().command())
    }

    /// CPG phases θ [rad] of robot `env`.
    fn phase<'py>(&self, py: Python<'py>, env: usize) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let e = self
            .inner
            .get(env)
            .ok_or_else(|| value_error(format!("env = {env} is out of range")))?;
        Ok(PyArray1::from_slice(py, e.controller().cpg().phase()))
    }
}

/// The spec keywords (`BatchEngine`'s and the env's keywords that set the pipeline spec), in
/// the core's order.
#[pyfunction]
pub fn spec_keywords() -> Vec<String> {
    keywords().into_iter().map(|k| k.name).collect()
}

/// A pipeline spec checked and written out as TOML with every default filled in: `spec` is
/// TOML text, or a dict of the spec's layout (`{"cpg": {"alpha": 12.0}}`) laid over the
/// defaults. `ValueError` naming the field for a bad one.
#[pyfunction]
#[pyo3(signature = (spec=None))]
pub fn pipeline_spec(spec: Option<&Bound<'_, PyAny>>) -> PyResult<String> {
    let Some(spec) = spec else {
        return PipelineSpec::default().to_toml().py();
    };
    if let Ok(text) = spec.extract::<&str>() {
        return PipelineSpec::from_toml(text).py()?.to_toml().py();
    }
    let Ok(d) = spec.cast::<PyDict>() else {
        return Err(value_error(format!(
            "spec = {}: expected TOML text or a dict of the spec's tables",
            crate::convert::describe(spec)
        )));
    };
    let toml::Value::Table(table) = crate::spec::toml_value(d.as_any(), "spec")? else {
        return Err(value_error("spec: expected a dict".to_owned()));
    };
    PipelineSpec::default().overlay(&table).py()?.to_toml().py()
}

/// The first field where two pipeline specs (TOML) differ, with both values; `None` if
/// they agree.
#[pyfunction]
pub fn pipeline_spec_difference(a: &str, b: &str) -> PyResult<Option<String>> {
    let (a, b) = (
        PipelineSpec::from_toml(a).py()?,
        PipelineSpec::from_toml(b).py()?,
    );
    Ok(a.first_difference(&b))
}
