//! `hexapod_env._core`: the Python face of `hexapod-core`.
//!
//! The only crate that uses pyo3. One file per core module it exposes (`cpg.rs` wraps
//! `hexapod_core::cpg`, ...), one `error.rs` mapping core errors to Python exceptions.
//! Core errors become `ValueError` (`OSError` for files); a Rust panic becomes pyo3's
//! `PanicException` instead of aborting the interpreter.

mod action;
mod analysis;
mod controller;
mod convert;
mod cpg;
mod engine;
mod error;
mod kinematics;
mod policy;
mod robot;
mod servo;
mod sim_servo;
mod spec;

use hexapod_core::gait::{Gait, GaitKind};
use pyo3::prelude::*;

/// Names of the built-in gaits, in the order of the paper's Table 2.
#[pyfunction]
fn gait_names() -> Vec<&'static str> {
    GaitKind::BUILT_IN.iter().map(|k| k.name()).collect()
}

/// `(phases, psi, duty_factor)` of a built-in gait; `ValueError` for an unknown name.
#[pyfunction]
fn gait_table(name: &str) -> PyResult<(Vec<f64>, f64, f64)> {
    let g = Gait::by_name(name).map_err(error::to_py)?;
    Ok((g.phases().to_vec(), g.psi(), g.duty_factor()))
}

/// The module.
#[pymodule]
fn _core(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add_function(wrap_pyfunction!(gait_names, m)?)?;
    m.add_function(wrap_pyfunction!(gait_table, m)?)?;
    m.add_function(wrap_pyfunction!(analysis::measure_transition, m)?)?;
    m.add_class::<cpg::PyCpgNetwork>()?;
    m.add_class::<kinematics::PyRobotGeometry>()?;
    m.add_class::<controller::PyController>()?;
    m.add_class::<controller::PyBatchController>()?;
    m.add_class::<servo::PySimServos>()?;
    m.add_class::<sim_servo::PySimServoParams>()?;
    m.add_class::<sim_servo::PySetpointFilter>()?;
    m.add_class::<engine::PyBatchEngine>()?;
    m.add_function(wrap_pyfunction!(engine::pipeline_spec, m)?)?;
    m.add_function(wrap_pyfunction!(engine::spec_keywords, m)?)?;
    m.add_function(wrap_pyfunction!(engine::pipeline_spec_difference, m)?)?;
    m.add_function(wrap_pyfunction!(robot::robot_spec_difference, m)?)?;
    m.add_class::<policy::PyPolicy>()?;
    m.add_class::<action::PyActionDecoder>()?;
    m.add_class::<robot::PyRobotRuntime>()?;
    m.add_class::<robot::PyServoFault>()?;
    m.add(
        "ServoFaultError",
        m.py().get_type::<robot::ServoFaultError>(),
    )?;
    // The legs and joints in the core's order (servo k is joint k % 3 of leg k / 3).
    m.add("LEG_NAMES", hexapod_core::LEG_NAMES)?;
    m.add("JOINT_NAMES", hexapod_core::JOINT_NAMES)?;
    m.add(
        "DEFAULT_TASK_COMMAND",
        hexapod_robot::replay::DEFAULT_TASK_COMMAND.to_vec(),
    )?;
    // The AX-12A's units, from the one place that defines them (the ax12 crate).
    m.add("CENTER_TICK", ax12::CENTER_TICK)?;
    m.add("MAX_TICK", ax12::MAX_TICK)?;
    m.add("RAD_PER_TICK", ax12::RAD_PER_TICK)?;
    m.add("RAD_S_PER_SPEED_UNIT", ax12::RAD_S_PER_SPEED_UNIT)?;
    m.add("NO_LOAD_SPEED_RAD_S", ax12::NO_LOAD_SPEED_RAD_S)?;
    m.add("STALL_TORQUE_NM", ax12::STALL_TORQUE_NM)?;
    m.add("CLOCKWISE_BIT", ax12::CLOCKWISE_BIT)?;
    m.add("MAGNITUDE_MASK", ax12::MAGNITUDE_MASK)?;
    m.add("MAX_MAGNITUDE", ax12::MAX_MAGNITUDE)?;
    Ok(())
}
