//! `CpgNetwork`: wraps `hexapod_core::cpg::CpgNetwork`.

use crate::convert::{float, six};
use crate::error::{value_error, IntoPy};
use hexapod_core::cpg::{CpgNetwork, CpgParams};
use hexapod_core::gait::Gait;
use hexapod_core::spec::PipelineSpec;
use hexapod_core::NUM_LEGS;
use numpy::{PyArray1, PyArray2, PyArrayMethods};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};

/// The CPG parameters of the `[cpg]` keywords in `fields` (the pipeline spec's field names:
/// `variant`, `alpha`, `coupling`, `lock_gain`, `mu_a`, `mu_c`, `damping`, `integrator`,
/// `max_substep_s`, …); one left out (or None) keeps the core's default, so the defaults
/// live there only.
pub fn params(fields: Option<&Bound<'_, PyDict>>) -> PyResult<CpgParams> {
    let spec = crate::spec::overlay_sections(&PipelineSpec::default(), fields, &["cpg"])?;
    let known = hexapod_core::spec::section_keywords(&["cpg"]);
    spec.cpg
        .validate()
        .map_err(|e| hexapod_core::spec::in_keywords(e, &known))
        .py()?;
    Ok(spec.cpg)
}

/// One change of a `simulate` event.
#[derive(Debug, Clone, Copy, Default)]
struct Change {
    gait: Option<Gait>,
    frequency: Option<[f64; NUM_LEGS]>,
    amplitude: Option<[f64; NUM_LEGS]>,
    offset: Option<[f64; NUM_LEGS]>,
}

fn apply(net: &mut CpgNetwork, c: &Change) -> hexapod_core::Result<()> {
    if let Some(g) = c.gait {
        net.set_gait(g);
    }
    if let Some(f) = c.frequency {
        net.set_frequencies(f)?;
    }
    if let Some(a) = c.amplitude {
        net.set_amplitudes(a)?;
    }
    if let Some(o) = c.offset {
        net.set_offsets(o)?;
    }
    Ok(())
}

fn parse_change(d: &Bound<'_, PyDict>) -> PyResult<Change> {
    let mut c = Change::default();
    for (k, v) in d.iter() {
        let key: String = k.extract()?;
        match key.as_str() {
            "gait" => c.gait = Some(Gait::by_name(&v.extract::<String>()?).py()?),
            "frequency" => c.frequency = Some(six(&v, "frequency")?),
            "amplitude" => c.amplitude = Some(six(&v, "amplitude")?),
            "offset" => c.offset = Some(six(&v, "offset")?),
            other => {
                return Err(value_error(format!(
                    "unknown event key {other:?}: expected gait, frequency, amplitude, offset"
                )))
            }
        }
    }
    Ok(c)
}

/// The paper's CPG network (eq. 15–19), or the traditional network of its ref. [31]
/// (`variant="traditional"`, coupling λ), or this project's `"leader_locked"` or
/// `"consensus"` variant.
#[pyclass(name = "CpgNetwork", module = "hexapod_env._core")]
pub struct PyCpgNetwork {
    inner: CpgNetwork,
}

impl PyCpgNetwork {
    fn arr<'py>(py: Python<'py>, x: &[f64; NUM_LEGS]) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, x)
    }
}

#[pymethods]
impl PyCpgNetwork {
    #[new]
    /// A network walking `gait` at `frequency` [Hz] (default: the standing command's), its
    /// phases set to `phases` if given; the other keywords are the `[cpg]` fields of the
    /// pipeline spec (`variant`, `alpha`, `coupling`, `integrator`, `max_substep_s`, …).
    #[pyo3(signature = (gait=None, frequency=None, *, phases=None, **fields))]
    fn new(
        gait: Option<&str>,
        frequency: Option<f64>,
        phases: Option<Bound<'_, PyAny>>,
        fields: Option<&Bound<'_, PyDict>>,
    ) -> PyResult<Self> {
        let standing = hexapod_core::controller::Command::default();
        let gait = match gait {
            Some(name) => Gait::by_name(name).py()?,
            None => standing.gait,
        };
        let frequency = frequency.unwrap_or(standing.frequency_hz);
        let p = params(fields)?;
        let mut inner = CpgNetwork::new(p, gait, frequency).py()?;
        if let Some(ph) = phases {
            inner.set_phases(six(&ph, "phases")?).py()?;
        }
        Ok(PyCpgNetwork { inner })
    }

    /// Switches gait: Δφ at once, ψ ramps over one period.
    fn set_gait(&mut self, name: &str) -> PyResult<()> {
        self.inner.set_gait(Gait::by_name(name).py()?);
        Ok(())
    }

    /// Frequency ν [Hz], a float or six values.
    fn set_frequency(&mut self, hz: &Bound<'_, PyAny>) -> PyResult<()> {
        self.inner.set_frequencies(six(hz, "frequency")?).py()
    }

    /// Amplitude target A (eq. 15), a float or six values.
    fn set_amplitude(&mut self, x: &Bound<'_, PyAny>) -> PyResult<()> {
        self.inner.set_amplitudes(six(x, "amplitude")?).py()
    }

    /// Offset target C (eq. 19), a float or six values.
    fn set_offset(&mut self, x: &Bound<'_, PyAny>) -> PyResult<()> {
        self.inner.set_offsets(six(x, "offset")?).py()
    }

    /// Sets the phases θ [rad].
    fn set_phases(&mut self, x: &Bound<'_, PyAny>) -> PyResult<()> {
        self.inner.set_phases(six(x, "phases")?).py()
    }

    /// Puts amplitude and offset at their targets, at rest.
    fn settle(&mut self) {
        self.inner.settle_amplitude_and_offset();
    }

    /// Advances by `dt` [s]; returns the six outputs r (eq. 16).
    fn step<'py>(&mut self, py: Python<'py>, dt: f64) -> PyResult<Bound<'py, PyArray1<f64>>> {
        self.inner.step(dt).py()?;
        Ok(Self::arr(py, &self.inner.output()))
    }

    /// Runs for `duration` [s] in steps of `dt`, applying each `(t, {key: value})` event at
    /// the first step that starts at or after `t` (keys: gait, frequency, amplitude,
    /// offset). Returns a dict of arrays sampled after every step: t, output, phase,
    /// phase_rate, coupling_term, amplitude, offset, psi (n × 6) and gait (n names).
    #[pyo3(signature = (duration, dt, events=None))]
    fn simulate<'py>(
        &mut self,
        py: Python<'py>,
        duration: f64,
        dt: f64,
        events: Option<Bound<'py, PyList>>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let mut timed: Vec<(f64, Change)> = Vec::new();
        if let Some(list) = events {
            for item in list.iter() {
                let (t, d): (Bound<'py, PyAny>, Bound<'py, PyDict>) = item
                    .extract()
                    .map_err(|_| value_error("each event must be a (t, dict) pair"))?;
                let t = float(&t, "event time")?;
                if !t.is_finite() {
                    return Err(value_error(format!("event time = {t} is not finite")));
                }
                timed.push((t, parse_change(&d)?));
            }
        }
        timed.sort_by(|a, b| a.0.total_cmp(&b.0));
        if !(0.0..=3600.0).contains(&duration) {
            return Err(value_error(format!(
                "duration = {duration} is out of range: allowed 0 ..= 3600"
            )));
        }
        if !(hexapod_core::cpg::DT_RANGE_S.0..=hexapod_core::cpg::DT_RANGE_S.1).contains(&dt) {
            return Err(value_error(format!(
                "dt = {dt} is out of range: allowed {} ..= {}",
                hexapod_core::cpg::DT_RANGE_S.0,
                hexapod_core::cpg::DT_RANGE_S.1
            )));
        }
        let n = (duration / dt).round() as usize;
        // Work on a copy, so a failing event leaves the network as it was.
        let mut net = self.inner.clone();
        let t0 = net.time_s();
        let run = py.detach(move || -> hexapod_core::Result<_> {
            let mut t = Vec::with_capacity(n);
            let mut cols: [Vec<f64>; 7] = Default::default();
            let mut gaits = Vec::with_capacity(n);
            let mut next = 0;
            for k in 0..n {
                let now = k as f64 * dt;
                while next < timed.len() && timed[next].0 <= now + 1e-9 {
                    apply(&mut net, &timed[next].1)?;
                    next += 1;
                }
                net.step(dt)?;
                t.push(net.time_s() - t0);
                let out = net.output();
                for (col, x) in cols.iter_mut().zip([
                    &out,
                    net.phase(),
                    net.phase_rate(),
                    net.coupling_term(),
                    net.amplitude(),
                    net.offset(),
                    net.psi(),
                ]) {
                    col.extend_from_slice(x);
                }
                gaits.push(net.gait().name());
            }
            Ok((net, t, cols, gaits))
        });
        let (net, t, cols, gaits) = run.py()?;
        self.inner = net;
        let d = PyDict::new(py);
        d.set_item("t", PyArray1::from_vec(py, t))?;
        let names = [
            "output",
            "phase",
            "phase_rate",
            "coupling_term",
            "amplitude",
            "offset",
            "psi",
        ];
        for (name, col) in names.iter().zip(cols) {
            let a = PyArray1::from_vec(py, col).reshape([n, NUM_LEGS])?;
            let a: Bound<'py, PyArray2<f64>> = a;
            d.set_item(*name, a)?;
        }
        let np = py.import("numpy")?;
        d.set_item("gait", np.call_method1("array", (gaits,))?)?;
        Ok(d)
    }

    /// Phases θ in [0, 2π) [rad].
    #[getter]
    fn phase<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        Self::arr(py, self.inner.phase())
    }
    /// Phase rates θ̇ [rad/s] (eq. 18).
    #[getter]
    fn phase_rate<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        Self::arr(py, self.inner.phase_rate())
    }
    /// Amplitudes a (eq. 15).
    #[getter]
    fn amplitude<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        Self::arr(py, self.inner.amplitude())
    }
    /// Offsets c (eq. 19).
    #[getter]
    fn offset<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        Self::arr(py, self.inner.offset())
    }
    /// Outputs r = a sin θ + c (eq. 16).
    #[getter]
    fn output<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        Self::arr(py, &self.inner.output())
    }
    /// D_i of eq. (17) (the coupling sum for the traditional network).
    #[getter]
    fn coupling_term<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        Self::arr(py, self.inner.coupling_term())
    }
    /// Swing/stance angles ψ [rad].
    #[getter]
    fn psi<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        Self::arr(py, self.inner.psi())
    }
    /// Frequencies ν [Hz].
    #[getter]
    fn frequency<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        Self::arr(py, self.inner.frequency())
    }
    /// The current gait's name.
    #[getter]
    fn gait(&self) -> &'static str {
        self.inner.gait().name()
    }
    /// Time integrated so far [s].
    #[getter]
    fn time(&self) -> f64 {
        self.inner.time_s()
    }
    /// Largest pairwise phase error |wrap(θ_j − θ_i − Δφ_ij)| [rad].
    fn max_phase_error(&self) -> f64 {
        self.inner.max_phase_error()
    }
    /// The network's variant name.
    #[getter]
    fn variant(&self) -> &'static str {
        self.inner.params().variant.name()
    }
}
