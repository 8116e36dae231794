//! `measure_transition`: wraps `hexapod_core::analysis`.

use crate::cpg::params as cpg_params;
use crate::error::IntoPy;
use hexapod_core::analysis;
use hexapod_core::cpg::CpgNetwork;
use hexapod_core::gait::Gait;
use pyo3::prelude::*;
use pyo3::types::PyDict;

/// Switches a network from gait `start` to `to` at `frequency` [Hz] and follows it for
/// `duration` [s] in steps of `dt`. `perturb` moves leg k's initial phase by k · perturb
/// [rad] (the traditional network sits on an unstable equilibrium in exact gait phases).
/// Returns settle_s (NaN if never settled), bound_s, min_rate, max_rate [rad/s] and
/// invalid_turning_points, as defined in `hexapod_core::analysis`. The other keywords are
/// the `[cpg]` fields of the pipeline spec (`variant`, `alpha`, `coupling`, …).
#[pyfunction]
#[pyo3(signature = (start, to, frequency, duration=8.0, dt=0.001, *, perturb=0.0, **fields))]
#[allow(clippy::too_many_arguments)]
pub fn measure_transition<'py>(
    py: Python<'py>,
    start: &str,
    to: &str,
    frequency: f64,
    duration: f64,
    dt: f64,
    perturb: f64,
    fields: Option<&Bound<'_, PyDict>>,
) -> PyResult<Bound<'py, PyDict>> {
    let p = cpg_params(fields)?;
    let g0 = Gait::by_name(start).py()?;
    let g1 = Gait::by_name(to).py()?;
    let mut net = CpgNetwork::new(p, g0, frequency).py()?;
    let mut ph = *g0.phases();
    for (k, x) in ph.iter_mut().enumerate() {
        *x += perturb * k as f64;
    }
    net.set_phases(ph).py()?;
    let s = py
        .detach(|| analysis::measure_switch(net, g1, duration, dt))
        .py()?;
    let d = PyDict::new(py);
    d.set_item("settle_s", s.settle_s)?;
    d.set_item("bound_s", s.bound_s)?;
    d.set_item("min_rate", s.min_rate)?;
    d.set_item("max_rate", s.max_rate)?;
    d.set_item("invalid_turning_points", s.invalid_turning_points)?;
    Ok(d)
}
