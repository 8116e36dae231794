//! `SimServos`: wraps `hexapod_core::servo::ServoBank` and `readings_from_joints`, the
//! simulated AX-12A servos of the MuJoCo environment.

use crate::controller::PyController;
use crate::convert::fixed;
use crate::error::{value_error, IntoPy as _};
use crate::kinematics::PyRobotGeometry;
use hexapod_core::controller::TickOutput;
use hexapod_core::kinematics::RobotGeometry;
use hexapod_core::servo::{readings_from_joints, ServoBank, ServoGoal, ServoMap};
use hexapod_core::NUM_JOINTS;
use numpy::{PyArray1, PyArrayMethods, PyReadonlyArray1, PyReadonlyArray2};
use pyo3::prelude::*;
use pyo3::types::PyDict;

fn check_steps(dt: f64, substeps: usize) -> PyResult<()> {
    if !(dt > 0.0 && dt <= 1.0) || substeps == 0 || substeps > 10_000 {
        return Err(value_error(format!(
            "dt = {dt} must be in (0, 1] and substeps = {substeps} in 1 ..= 10000"
        )));
    }
    Ok(())
}

/// 18 simulated AX-12A servos: set-points that move towards the goals at the moving speed.
#[pyclass(name = "SimServos", module = "hexapod_env._core")]
pub struct PySimServos {
    map: ServoMap,
    bank: ServoBank,
}

#[pymethods]
impl PySimServos {
    /// Servos at rest at the joint `angles` (18) [rad], mapped as `geometry`'s default servo
    /// map (ids 1–18, the geometry's limits) with the robot's `signs` (±1) and `offsets_rad`
    /// (18 each; default +1 and 0): goals in a robot log's ticks become that robot's joint
    /// angles.
    #[new]
    #[pyo3(signature = (angles, geometry=None, signs=None, offsets_rad=None))]
    fn new(
        angles: PyReadonlyArray1<'_, f64>,
        geometry: Option<PyRobotGeometry>,
        signs: Option<PyReadonlyArray1<'_, f64>>,
        offsets_rad: Option<PyReadonlyArray1<'_, f64>>,
    ) -> PyResult<Self> {
        let g: RobotGeometry = geometry.map(|g| g.inner).unwrap_or_default();
        let mut map = ServoMap::for_geometry(&g);
        if let Some(signs) = signs {
            let signs: [f64; NUM_JOINTS] = fixed(signs, "signs")?;
            for (j, s) in map.joints.iter_mut().zip(signs) {
                j.sign = s;
            }
        }
        if let Some(offsets) = offsets_rad {
            let offsets: [f64; NUM_JOINTS] = fixed(offsets, "offsets_rad")?;
            for (j, o) in map.joints.iter_mut().zip(offsets) {
                j.offset_rad = o;
            }
        }
        map.validate().py()?;
        let bank = ServoBank::new(&map, &fixed(angles, "angles")?);
        Ok(PySimServos { map, bank })
    }

    /// Moves the set-points for `substeps` steps of `dt` [s] towards `goals` ((18, 2) uint16:
    /// position, moving speed); returns the set-point joint angles after each step,
    /// (substeps, 18) [rad].
    fn follow<'py>(
        &mut self,
        py: Python<'py>,
        goals: PyReadonlyArray2<'_, u16>,
        dt: f64,
        substeps: usize,
    ) -> PyResult<Bound<'py, PyAny>> {
        let g = goals.as_array();
        if g.shape() != [NUM_JOINTS, 2] {
            return Err(value_error(format!(
                "goals must have shape (18, 2), got {:?}",
                g.shape()
            )));
        }
        check_steps(dt, substeps)?;
        let mut goal = [ServoGoal::default(); NUM_JOINTS];
        for (k, x) in goal.iter_mut().enumerate() {
            *x = ServoGoal {
                position: g[[k, 0]],
                speed: g[[k, 1]],
            };
        }
        let mut out = Vec::with_capacity(substeps * NUM_JOINTS);
        let mut angles = [0.0; NUM_JOINTS];
        for _ in 0..substeps {
            self.bank.follow(&self.map, &goal, dt, &mut angles);
            out.extend_from_slice(&angles);
        }
        Ok(PyArray1::from_vec(py, out)
            .reshape([substeps, NUM_JOINTS])?
            .into_any())
    }

    /// One policy step of the simulation in one call: `ticks` controller ticks of
    /// `control_dt_s` [s], after each the set-points follow that tick's goals for `substeps`
    /// steps of `dt` [s]. Returns the set-points after every step, (ticks · substeps, 18)
    /// [rad]: the same as `follow(controller.step(control_dt_s)["servo_goals"], dt, substeps)`
    /// per tick, without a dict per tick.
    fn drive<'py>(
        &mut self,
        py: Python<'py>,
        controller: &mut PyController,
        ticks: usize,
        control_dt_s: f64,
        dt: f64,
        substeps: usize,
    ) -> PyResult<Bound<'py, PyAny>> {
        check_steps(dt, substeps)?;
        if ticks > 10_000 || ticks * substeps > 1_000_000 {
            return Err(value_error(format!(
                "ticks = {ticks} is out of range: allowed 0 ..= 10000, and ticks · substeps \
                 ({}) at most 1000000",
                ticks * substeps
            )));
        }
        let mut tick = TickOutput::default();
        let mut out = Vec::with_capacity(ticks * substeps * NUM_JOINTS);
        let mut angles = [0.0; NUM_JOINTS];
        for _ in 0..ticks {
            controller.inner.tick(control_dt_s, &mut tick).py()?;
            for _ in 0..substeps {
                self.bank
                    .follow(&self.map, &tick.servo_goals, dt, &mut angles);
                out.extend_from_slice(&angles);
            }
        }
        Ok(PyArray1::from_vec(py, out)
            .reshape([ticks * substeps, NUM_JOINTS])?
            .into_any())
    }

    /// What the servos report for joint angles [rad], velocities [rad/s] and torques [N·m]:
    /// a dict of (18,) uint16 arrays position, speed, load.
    #[pyo3(signature = (angles, velocities, torques, stall_torque_nm=None))]
    fn readings<'py>(
        &self,
        py: Python<'py>,
        angles: PyReadonlyArray1<'_, f64>,
        velocities: PyReadonlyArray1<'_, f64>,
        torques: PyReadonlyArray1<'_, f64>,
        stall_torque_nm: Option<f64>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let stall_torque = stall_torque_nm.unwrap_or(ax12::STALL_TORQUE_NM);
        let r = readings_from_joints(
            &self.map,
            &fixed(angles, "angles")?,
            &fixed(velocities, "velocities")?,
            &fixed(torques, "torques")?,
            stall_torque,
        );
        let d = PyDict::new(py);
        d.set_item("position", PyArray1::from_slice(py, &r.position))?;
        d.set_item("speed", PyArray1::from_slice(py, &r.speed))?;
        d.set_item("load", PyArray1::from_slice(py, &r.load))?;
        Ok(d)
    }
}
