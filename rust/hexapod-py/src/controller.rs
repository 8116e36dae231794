//! `Controller` and `BatchController`: wrap `hexapod_core::controller::Controller`.

use crate::convert::{describe, fixed, float, six};
use crate::error::{value_error, IntoPy};
use crate::kinematics::PyRobotGeometry;
use hexapod_core::controller::{BatchController, Command, Controller, Posture, TickOutput};
use hexapod_core::gait::Gait;
use hexapod_core::kinematics::RobotGeometry;
use hexapod_core::observation::{self, ImuReading, ObservationLayout};
use hexapod_core::servo::ServoReadings;
use hexapod_core::spec::PipelineSpec;
use hexapod_core::{JOINTS_PER_LEG, NUM_JOINTS, NUM_LEGS};
use numpy::{PyArray1, PyArrayMethods, PyReadonlyArray1, PyReadonlyArray2};
use pyo3::prelude::*;
use pyo3::types::PyDict;

/// The controller of `spec` (TOML; default: the core's) on `geometry` (default: the
/// paper's), with the `[cpg]` and `[trajectory]` keywords in `fields` laid over the spec
/// (the spec's field names: `variant`, `alpha`, `max_substep_s`, `stance_profile`,
/// `max_step_height_m`, `mu_yaw`, …).
fn build(
    geometry: Option<PyRobotGeometry>,
    spec: Option<&str>,
    fields: Option<&Bound<'_, PyDict>>,
) -> PyResult<Controller> {
    let base = match spec {
        Some(text) => PipelineSpec::from_toml(text).py()?,
        None => PipelineSpec::default(),
    };
    let spec = crate::spec::overlay_sections(&base, fields, &["cpg", "trajectory"])?;
    let g: RobotGeometry = geometry.map(|g| g.inner).unwrap_or_default();
    let known = hexapod_core::spec::section_keywords(&["cpg", "trajectory"]);
    spec.controller(&g)
        .map_err(|e| hexapod_core::spec::in_keywords(e, &known))
        .py()
}

/// The keywords of one command, in the order the stubs list them: the fields of
/// [`Command`] and of its [`Posture`] (`Controller.set_command`, `BatchEngine.encode_action`,
/// `RobotRuntime.encode_action`).
pub(crate) const COMMAND_KEYWORDS: [&str; 10] = [
    "gait",
    "step_size",
    "step_height",
    "direction",
    "turn",
    "frequency",
    "body_height",
    "body_shift",
    "foot_radial",
    "foot_tangential",
];

/// `base` with the fields given as keywords replaced: `gait` a name, `step_size`,
/// `step_height`, `foot_radial` and `foot_tangential` a float or six \[m], `direction`
/// \[rad], `turn`, `frequency` \[Hz] and `body_height` \[m] a float, `body_shift` (x, y)
/// \[m]. A keyword not among [`COMMAND_KEYWORDS`] raises `TypeError` naming `what` and the
/// allowed ones; a bad value raises `ValueError` naming the field.
pub(crate) fn command_from_kwargs(
    base: Command,
    kwargs: Option<&Bound<'_, PyDict>>,
    what: &str,
) -> PyResult<Command> {
    let mut c = base;
    let Some(kwargs) = kwargs else {
        return Ok(c);
    };
    for (key, v) in kwargs.iter() {
        let key: String = key.extract()?;
        if v.is_none() {
            continue;
        }
        let p = &mut c.posture;
        match key.as_str() {
            "gait" => {
                let name: String = v.extract().map_err(|_| {
                    value_error(format!("gait must be a gait name, got {}", describe(&v)))
                })?;
                c.gait = Gait::by_name(&name).py()?;
            }
            "step_size" => c.step_size_m = six(&v, "step_size")?,
            "step_height" => c.step_height_m = six(&v, "step_height")?,
            "direction" => c.direction_rad = float(&v, "direction")?,
            "turn" => c.turn = float(&v, "turn")?,
            "frequency" => c.frequency_hz = float(&v, "frequency")?,
            "body_height" => p.body_height_m = float(&v, "body_height")?,
            "body_shift" => p.body_shift_m = body_shift(&v)?,
            "foot_radial" => p.foot_radial_m = six(&v, "foot_radial")?,
            "foot_tangential" => p.foot_tangential_m = six(&v, "foot_tangential")?,
            other => return Err(unexpected_keyword(what, other)),
        }
    }
    Ok(c)
}

/// Sets one field of each command from the per-controller `values` (one per command).
fn assign<T>(cmds: &mut [Command], values: Vec<T>, set: impl Fn(&mut Command, T)) {
    for (c, x) in cmds.iter_mut().zip(values) {
        set(c, x);
    }
}

/// The `TypeError` of a keyword of `what` that is not among [`COMMAND_KEYWORDS`].
fn unexpected_keyword(what: &str, key: &str) -> PyErr {
    pyo3::exceptions::PyTypeError::new_err(format!(
        "{what}() got an unexpected keyword argument {key:?}: allowed {}",
        COMMAND_KEYWORDS.join(", ")
    ))
}

/// A body shift (x, y) \[m].
fn body_shift(v: &Bound<'_, PyAny>) -> PyResult<[f64; 2]> {
    let xy: Vec<Bound<'_, PyAny>> = v
        .try_iter()
        .and_then(|it| it.collect::<PyResult<Vec<_>>>())
        .map_err(|_| value_error(format!("body_shift = {v}: expected (x, y) in metres")))?;
    if xy.len() != 2 {
        return Err(value_error(format!(
            "body_shift = {v}: expected 2 values (x, y), got {}",
            xy.len()
        )));
    }
    Ok([
        float(&xy[0], "body_shift[0]")?,
        float(&xy[1], "body_shift[1]")?,
    ])
}

/// The action of `spec`'s table that decodes to the command of the keywords (those not
/// given: the default command's), for the encoders of `BatchEngine` and `RobotRuntime`.
pub(crate) fn encode<'py>(
    py: Python<'py>,
    spec: &hexapod_core::action::ActionSpec,
    kwargs: Option<&Bound<'_, PyDict>>,
) -> PyResult<Bound<'py, PyArray1<f64>>> {
    let c = command_from_kwargs(Command::default(), kwargs, "encode_action")?;
    Ok(PyArray1::from_vec(py, spec.encode(&c)))
}

/// One tick's outputs as flat buffers, appended per controller.
#[derive(Default)]
struct Buffers {
    angles: Vec<f64>,
    velocities: Vec<f64>,
    goals: Vec<u16>,
    feet: Vec<f64>,
    swing: Vec<bool>,
}

impl Buffers {
    fn with_capacity(n: usize) -> Self {
        Buffers {
            angles: Vec::with_capacity(n * NUM_JOINTS),
            velocities: Vec::with_capacity(n * NUM_JOINTS),
            goals: Vec::with_capacity(n * NUM_JOINTS * 2),
            feet: Vec::with_capacity(n * NUM_LEGS * 3),
            swing: Vec::with_capacity(n * NUM_LEGS),
        }
    }

    fn push(&mut self, o: &TickOutput) {
        for leg in 0..NUM_LEGS {
            self.angles.extend_from_slice(&o.joint_angles_rad[leg]);
            self.velocities
                .extend_from_slice(&o.joint_velocities_rad_s[leg]);
            self.feet
                .extend_from_slice(o.foot_positions_m[leg].as_slice());
        }
        for g in &o.servo_goals {
            self.goals.push(g.position);
            self.goals.push(g.speed);
        }
        self.swing.extend_from_slice(&o.swing);
    }

    /// The dict of arrays; `lead` is the batch shape prefix (empty for one controller).
    fn into_dict<'py>(
        self,
        py: Python<'py>,
        lead: &[usize],
        time: f64,
    ) -> PyResult<Bound<'py, PyDict>> {
        let shape = |tail: &[usize]| -> Vec<usize> { lead.iter().chain(tail).copied().collect() };
        let d = PyDict::new(py);
        d.set_item(
            "joint_angles",
            PyArray1::from_vec(py, self.angles).reshape(shape(&[NUM_LEGS, JOINTS_PER_LEG]))?,
        )?;
        d.set_item(
            "joint_velocities",
            PyArray1::from_vec(py, self.velocities).reshape(shape(&[NUM_LEGS, JOINTS_PER_LEG]))?,
        )?;
        d.set_item(
            "servo_goals",
            PyArray1::from_vec(py, self.goals).reshape(shape(&[NUM_JOINTS, 2]))?,
        )?;
        d.set_item(
            "foot_positions",
            PyArray1::from_vec(py, self.feet).reshape(shape(&[NUM_LEGS, 3]))?,
        )?;
        d.set_item(
            "swing",
            PyArray1::from_vec(py, self.swing).reshape(shape(&[NUM_LEGS]))?,
        )?;
        d.set_item("time", time)?;
        Ok(d)
    }
}

fn margin_dict<'py>(
    py: Python<'py>,
    m: &hexapod_core::analysis::MarginStats,
) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("min_m", m.min_m)?;
    d.set_item("mean_m", m.mean_m)?;
    d.set_item("unstable_fraction", m.unstable_fraction)?;
    Ok(d)
}

/// A posture's `set_command` keywords into `d`.
pub(crate) fn posture_items(d: &Bound<'_, PyDict>, p: &Posture) -> PyResult<()> {
    d.set_item("body_height", p.body_height_m)?;
    d.set_item("body_shift", p.body_shift_m.to_vec())?;
    d.set_item("foot_radial", p.foot_radial_m.to_vec())?;
    d.set_item("foot_tangential", p.foot_tangential_m.to_vec())?;
    Ok(())
}

pub(crate) fn command_dict<'py>(py: Python<'py>, c: &Command) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("gait", c.gait.label())?;
    d.set_item("step_size", PyArray1::from_slice(py, &c.step_size_m))?;
    d.set_item("step_height", PyArray1::from_slice(py, &c.step_height_m))?;
    d.set_item("direction", c.direction_rad)?;
    d.set_item("turn", c.turn)?;
    d.set_item("frequency", c.frequency_hz)?;
    posture_items(&d, &c.posture)?;
    Ok(d)
}

/// The locomotion controller: command in, joint angles, joint velocities, AX-12A goals
/// (position, moving speed), foot targets and swing flags out, one `step(dt)` at a time.
#[pyclass(name = "Controller", module = "hexapod_env._core")]
pub struct PyController {
    pub(crate) inner: Controller,
}

#[pymethods]
impl PyController {
    #[new]
    /// A controller of `geometry` (default: the paper's) with the controller of `spec` (a
    /// pipeline spec's TOML; default: the core's), the `[cpg]` and `[trajectory]` keywords
    /// (`variant`, `alpha`, `max_substep_s`, `stance_profile`, `max_step_height_m`, …) laid
    /// over it.
    #[pyo3(signature = (geometry=None, *, spec=None, **fields))]
    fn new(
        geometry: Option<PyRobotGeometry>,
        spec: Option<&str>,
        fields: Option<&Bound<'_, PyDict>>,
    ) -> PyResult<Self> {
        let inner = build(geometry, spec, fields)?;
        Ok(PyController { inner })
    }

    /// Changes the command; fields not given keep their value. `step_size` and
    /// `step_height` [m] are a float or six values, `direction` [rad] the direction of travel
    /// (0 = forward, π/2 = left), `turn` in [−1, 1], `frequency` [Hz]; `gait` a name
    /// (`four_leg:LF,LM` parks two legs). The posture: `body_height` [m] (+ raises the
    /// body), `body_shift` (x, y) [m], `foot_radial` and `foot_tangential` [m] (a float or
    /// six values). A rejected command raises `ValueError` naming the field, the value and
    /// the range, and changes nothing.
    #[pyo3(signature = (**fields))]
    fn set_command(&mut self, fields: Option<&Bound<'_, PyDict>>) -> PyResult<()> {
        let c = command_from_kwargs(*self.inner.command(), fields, "set_command")?;
        self.inner.set_command(&c).py()
    }

    /// Advances by `dt` [s]. Returns a dict: joint_angles (6, 3) [rad], joint_velocities
    /// (6, 3) [rad/s], servo_goals (18, 2) uint16 (goal position, moving speed; servo
    /// `3·leg + joint`), foot_positions (6, 3) [m], swing (6,) bool, time [s].
    fn step<'py>(&mut self, py: Python<'py>, dt: f64) -> PyResult<Bound<'py, PyDict>> {
        let mut out = TickOutput::default();
        self.inner.tick(dt, &mut out).py()?;
        let mut b = Buffers::with_capacity(1);
        b.push(&out);
        b.into_dict(py, &[], out.time_s)
    }

    /// The static stability margin along the walk of the command in force (on a copy:
    /// this controller does not move): after `settle` [s], over `duration` [s] in ticks of
    /// `dt`, of the stance feet other than the `parked` legs around the body centre.
    /// Returns min_m, mean_m [m] and unstable_fraction (`hexapod_core::analysis`).
    #[pyo3(signature = (parked=Vec::new(), settle=4.0, duration=2.0, dt=0.01))]
    fn stability_margin<'py>(
        &self,
        py: Python<'py>,
        parked: Vec<usize>,
        settle: f64,
        duration: f64,
        dt: f64,
    ) -> PyResult<Bound<'py, PyDict>> {
        let mut c = self.inner.clone();
        let cmd = *c.command();
        let m = py
            .detach(|| {
                hexapod_core::analysis::margin_along(&mut c, &cmd, &parked, settle, duration, dt)
            })
            .py()?;
        margin_dict(py, &m)
    }

    /// A posture for the command in force with the `parked` legs carrying nothing
    /// (`hexapod_core::analysis::damage_posture`): the posture keywords of `set_command`
    /// and the margin it gives (min_m, mean_m, unstable_fraction).
    #[pyo3(signature = (parked))]
    fn damage_posture<'py>(
        &self,
        py: Python<'py>,
        parked: Vec<usize>,
    ) -> PyResult<Bound<'py, PyDict>> {
        if let Some(l) = parked.iter().find(|l| **l >= NUM_LEGS) {
            return Err(value_error(format!(
                "parked = {parked:?}: leg {l} is not 0 ..= 5"
            )));
        }
        let c = &self.inner;
        let cmd = *c.command();
        let r = py
            .detach(|| hexapod_core::analysis::damage_posture(c, &cmd, &parked))
            .py()?;
        let d = margin_dict(py, &r.margin)?;
        posture_items(&d, &r.posture)?;
        Ok(d)
    }

    /// The command in force, as a dict.
    #[getter]
    fn command<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        command_dict(py, self.inner.command())
    }
    /// Controller time [s].
    #[getter]
    fn time(&self) -> f64 {
        self.inner.cpg().time_s()
    }
    /// CPG phases θ [rad].
    #[getter]
    fn phase<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, self.inner.cpg().phase())
    }
    /// CPG outputs r (eq. 16).
    #[getter]
    fn output<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, &self.inner.cpg().output())
    }
    /// The observation (`hexapod_core::observation`: 107 entries, 117 with the IMU) from the
    /// servo readings ((18,) uint16 position, speed, load registers) and an optional IMU
    /// `(gyro[3], accel[3], quat[4])`.
    #[pyo3(signature = (position, speed, load, imu=None))]
    fn observation<'py>(
        &self,
        py: Python<'py>,
        position: PyReadonlyArray1<'_, u16>,
        speed: PyReadonlyArray1<'_, u16>,
        load: PyReadonlyArray1<'_, u16>,
        imu: Option<(Vec<f64>, Vec<f64>, Vec<f64>)>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let readings = ServoReadings {
            position: fixed(position, "position")?,
            speed: fixed(speed, "speed")?,
            load: fixed(load, "load")?,
        };
        let imu = match imu {
            Some((g, a, q)) if g.len() == 3 && a.len() == 3 && q.len() == 4 => Some(ImuReading {
                gyro: [g[0], g[1], g[2]],
                accel: [a[0], a[1], a[2]],
                quat: [q[0], q[1], q[2], q[3]],
            }),
            Some(_) => return Err(value_error("imu must be (gyro[3], accel[3], quat[4])")),
            None => None,
        };
        let mut out = vec![0.0; ObservationLayout { imu: imu.is_some() }.len()];
        observation::build(
            &self.inner,
            self.inner.servos(),
            &readings,
            imu.as_ref(),
            &mut out,
        )
        .ok_or_else(|| value_error("observation buffer too short"))?;
        Ok(PyArray1::from_vec(py, out))
    }

    /// The geometry.
    #[getter]
    fn geometry(&self) -> PyRobotGeometry {
        PyRobotGeometry {
            inner: self.inner.geometry().clone(),
        }
    }
}

/// `n` controllers stepped in one call, numpy arrays in and out, without the GIL.
/// Results equal `n` separate `Controller`s bit for bit.
#[pyclass(name = "BatchController", module = "hexapod_env._core")]
pub struct PyBatchController {
    inner: BatchController,
}

/// `v` as a float64 array, if it holds real numbers: strings, bytes, booleans and objects
/// are refused, naming `name` (numpy would turn "0.04" and True into numbers).
fn numeric<'py>(py: Python<'py>, v: &Bound<'py, PyAny>, name: &str) -> PyResult<Bound<'py, PyAny>> {
    let np = py.import("numpy")?;
    let raw = np
        .call_method1("asarray", (v,))
        .map_err(|_| value_error(format!("{name} = {v}: expected numbers")))?;
    let kind: String = raw.getattr("dtype")?.getattr("kind")?.extract()?;
    if !matches!(kind.as_str(), "i" | "u" | "f") {
        return Err(value_error(format!(
            "{name} = {}: expected numbers, got {}",
            v.repr()?,
            v.get_type().name()?
        )));
    }
    np.call_method1("asarray", (raw, "float64"))
}

/// A float, `(n,)` or `(n, 6)` array broadcast to `(n, 6)`.
fn per_leg(
    py: Python<'_>,
    v: &Bound<'_, PyAny>,
    n: usize,
    name: &str,
) -> PyResult<Vec<[f64; NUM_LEGS]>> {
    let np = py.import("numpy")?;
    let arr = numeric(py, v, name)?;
    let arr = if arr.getattr("ndim")?.extract::<usize>()? == 1 {
        arr.call_method1("reshape", ((-1i64, 1i64),))?
    } else {
        arr
    };
    let b = np
        .call_method1("broadcast_to", (arr, (n, NUM_LEGS)))
        .map_err(|_| value_error(format!("{name} must broadcast to ({n}, 6)")))?;
    let b = np.call_method1("ascontiguousarray", (b,))?;
    let a: PyReadonlyArray2<f64> = b.extract()?;
    let view = a.as_array();
    Ok((0..n)
        .map(|i| {
            let mut row = [0.0; NUM_LEGS];
            for (j, x) in row.iter_mut().enumerate() {
                *x = view[[i, j]];
            }
            row
        })
        .collect())
}

/// A `(2,)` or `(n, 2)` array of body shifts broadcast to `(n, 2)`.
fn per_robot_xy(py: Python<'_>, v: &Bound<'_, PyAny>, n: usize) -> PyResult<Vec<[f64; 2]>> {
    let np = py.import("numpy")?;
    let arr = numeric(py, v, "body_shift")?;
    let b = np
        .call_method1("broadcast_to", (arr, (n, 2)))
        .map_err(|_| value_error(format!("body_shift must broadcast to ({n}, 2)")))?;
    let b = np.call_method1("ascontiguousarray", (b,))?;
    let a: PyReadonlyArray2<f64> = b.extract()?;
    let view = a.as_array();
    Ok((0..n).map(|i| [view[[i, 0]], view[[i, 1]]]).collect())
}

/// A float or `(n,)` array broadcast to `(n,)`.
fn per_robot(py: Python<'_>, v: &Bound<'_, PyAny>, n: usize, name: &str) -> PyResult<Vec<f64>> {
    let np = py.import("numpy")?;
    let arr = numeric(py, v, name)?;
    let b = np
        .call_method1("broadcast_to", (arr, (n,)))
        .map_err(|_| value_error(format!("{name} must broadcast to ({n},)")))?;
    let b = np.call_method1("ascontiguousarray", (b,))?;
    let a: PyReadonlyArray1<f64> = b.extract()?;
    Ok(a.as_array().to_vec())
}

#[pymethods]
impl PyBatchController {
    #[new]
    /// `n` controllers, each as `Controller(geometry, spec=spec, **fields)`.
    #[pyo3(signature = (n, geometry=None, *, spec=None, **fields))]
    fn new(
        n: usize,
        geometry: Option<PyRobotGeometry>,
        spec: Option<&str>,
        fields: Option<&Bound<'_, PyDict>>,
    ) -> PyResult<Self> {
        let one = build(geometry, spec, fields)?;
        Ok(PyBatchController {
            inner: BatchController::new(one, n).py()?,
        })
    }

    /// Number of controllers.
    fn __len__(&self) -> usize {
        self.inner.len()
    }

    /// Changes the commands of all `n` controllers; fields not given keep their values.
    /// `gait`: a name or `n` names; `step_size`, `step_height`: float, (n,) or (n, 6);
    /// `direction`, `turn`, `frequency`, `body_height`: float or (n,); `body_shift`: (2,) or
    /// (n, 2); `foot_radial`, `foot_tangential`: like `step_size`. All `n` commands are
    /// checked before any is applied; a `ValueError` names the controller, the field, the
    /// value and the range.
    #[pyo3(signature = (**fields))]
    fn set_command(&mut self, py: Python<'_>, fields: Option<&Bound<'_, PyDict>>) -> PyResult<()> {
        let n = self.inner.len();
        let mut cmds: Vec<Command> = self.inner.commands();
        let Some(fields) = fields else {
            return Ok(());
        };
        for (key, v) in fields.iter() {
            let key: String = key.extract()?;
            if v.is_none() {
                continue;
            }
            let c = &mut cmds;
            match key.as_str() {
                "gait" => {
                    let names: Vec<String> = if let Ok(one) = v.extract::<String>() {
                        vec![one; n]
                    } else {
                        v.extract().map_err(|_| {
                            value_error(format!(
                                "gait must be a name or {n} names, got {}",
                                describe(&v)
                            ))
                        })?
                    };
                    if names.len() != n {
                        return Err(value_error(format!(
                            "gait must be a name or {n} names, got {}",
                            names.len()
                        )));
                    }
                    let gaits = names
                        .iter()
                        .map(|name| Gait::by_name(name).py())
                        .collect::<PyResult<Vec<_>>>()?;
                    assign(c, gaits, |c, g| c.gait = g);
                }
                "step_size" => assign(c, per_leg(py, &v, n, &key)?, |c, x| c.step_size_m = x),
                "step_height" => assign(c, per_leg(py, &v, n, &key)?, |c, x| c.step_height_m = x),
                "direction" => assign(c, per_robot(py, &v, n, &key)?, |c, x| c.direction_rad = x),
                "turn" => assign(c, per_robot(py, &v, n, &key)?, |c, x| c.turn = x),
                "frequency" => assign(c, per_robot(py, &v, n, &key)?, |c, x| c.frequency_hz = x),
                "body_height" => assign(c, per_robot(py, &v, n, &key)?, |c, x| {
                    c.posture.body_height_m = x
                }),
                "body_shift" => assign(c, per_robot_xy(py, &v, n)?, |c, x| {
                    c.posture.body_shift_m = x
                }),
                "foot_radial" => assign(c, per_leg(py, &v, n, &key)?, |c, x| {
                    c.posture.foot_radial_m = x
                }),
                "foot_tangential" => assign(c, per_leg(py, &v, n, &key)?, |c, x| {
                    c.posture.foot_tangential_m = x
                }),
                other => return Err(unexpected_keyword("BatchController.set_command", other)),
            }
        }
        self.inner.set_commands(&cmds).py()
    }

    /// Advances every controller by `dt` [s] without the GIL. Returns the dict of
    /// `Controller.step` with a leading axis of length n; `time` is a float.
    fn step<'py>(&mut self, py: Python<'py>, dt: f64) -> PyResult<Bound<'py, PyDict>> {
        let batch = &mut self.inner;
        let n = batch.len();
        let (b, time) = py
            .detach(|| -> hexapod_core::Result<(Buffers, f64)> {
                let mut b = Buffers::with_capacity(n);
                let mut time = 0.0;
                batch.tick(dt, |_, out| {
                    b.push(out);
                    time = out.time_s;
                })?;
                Ok((b, time))
            })
            .py()?;
        b.into_dict(py, &[n], time)
    }

    /// The command of controller `k`, as a dict.
    fn command<'py>(&self, py: Python<'py>, k: usize) -> PyResult<Bound<'py, PyDict>> {
        let c = self.inner.get(k).ok_or_else(|| {
            value_error(format!(
                "k = {k} is out of range: allowed 0 ..= {}",
                self.inner.len() - 1
            ))
        })?;
        command_dict(py, c.command())
    }
}
