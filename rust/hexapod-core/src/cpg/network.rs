//! [`CpgNetwork`]: construction, the targets (gait with its ψ ramp, frequencies, amplitudes,
//! offsets), `step`, and what can be read of the network's state.

use super::params::{substeps, CpgParams, DT_RANGE_S, FREQUENCY_RANGE_HZ, TARGET_LIMIT};
use super::state::State;
use crate::angle::wrap_2pi;
use crate::error::{in_range, Result};
use crate::gait::Gait;
use crate::NUM_LEGS;

/// The CPG network of six oscillators.
///
/// A gait change is a smooth transition: the phase differences converge to the new
/// gait's.
/// ```
/// use hexapod_core::cpg::{CpgNetwork, CpgParams};
/// use hexapod_core::gait::Gait;
///
/// let mut cpg = CpgNetwork::new(CpgParams::default(), Gait::tripod(), 1.0)?;
/// cpg.set_gait(Gait::wave());
/// for _ in 0..1000 {
///     cpg.step(0.01)?; // 10 s
/// }
/// let wave = Gait::wave();
/// let phase = cpg.phase();
/// for i in 1..6 {
///     let error = hexapod_core::angle::wrap_pi(
///         (phase[i] - phase[0]) - (wave.phases()[i] - wave.phases()[0]),
///     );
///     assert!(error.abs() < 1e-3, "leg {i}: {error}");
/// }
/// # Ok::<(), hexapod_core::Error>(())
/// ```
#[derive(Debug, Clone)]
pub struct CpgNetwork {
    pub(super) params: CpgParams,
    pub(super) gait: Gait,
    /// `sin Δφ_ij`, `cos Δφ_ij` of the current gait.
    pub(super) sin_dphi: [[f64; NUM_LEGS]; NUM_LEGS],
    pub(super) cos_dphi: [[f64; NUM_LEGS]; NUM_LEGS],
    pub(super) frequency_hz: [f64; NUM_LEGS],
    pub(super) amplitude_target: [f64; NUM_LEGS],
    pub(super) offset_target: [f64; NUM_LEGS],
    psi: [f64; NUM_LEGS],
    psi_target: [f64; NUM_LEGS],
    /// `ψ` when the running ramp started [rad].
    psi_start: [f64; NUM_LEGS],
    /// Share of the running ramp done, in periods: 0 at the gait change, 1 at its end.
    psi_progress: [f64; NUM_LEGS],
    pub(super) state: State,
    /// Derivative of `state` at the current time (kept current by every mutation).
    pub(super) rate: State,
    /// `D_i` of eq. (17) (or the traditional coupling sum) at the current time.
    pub(super) coupling_term: [f64; NUM_LEGS],
    /// `sin θ_i`, `cos θ_i` at the current time.
    pub(super) sin_theta: [f64; NUM_LEGS],
    pub(super) cos_theta: [f64; NUM_LEGS],
    /// `sin ψ_i`, `cos ψ_i`.
    sin_psi: [f64; NUM_LEGS],
    cos_psi: [f64; NUM_LEGS],
    time_s: f64,
}

impl CpgNetwork {
    /// A network walking `gait` at `frequency_hz`, started in the gait's phases
    /// (`θ_i = φ_i`) with amplitude 1 and offset 0 at rest.
    pub fn new(params: CpgParams, gait: Gait, frequency_hz: f64) -> Result<Self> {
        params.validate()?;
        let f = in_range(
            || "cpg.frequency_hz".into(),
            frequency_hz,
            FREQUENCY_RANGE_HZ.0,
            FREQUENCY_RANGE_HZ.1,
        )?;
        let mut net = CpgNetwork {
            params,
            gait,
            sin_dphi: [[0.0; NUM_LEGS]; NUM_LEGS],
            cos_dphi: [[1.0; NUM_LEGS]; NUM_LEGS],
            frequency_hz: [f; NUM_LEGS],
            amplitude_target: [1.0; NUM_LEGS],
            offset_target: [0.0; NUM_LEGS],
            psi: [gait.psi(); NUM_LEGS],
            psi_target: [gait.psi(); NUM_LEGS],
            psi_start: [gait.psi(); NUM_LEGS],
            psi_progress: [1.0; NUM_LEGS],
            state: State {
                a: [1.0; NUM_LEGS],
                ..State::default()
            },
            rate: State::default(),
            coupling_term: [0.0; NUM_LEGS],
            sin_theta: [0.0; NUM_LEGS],
            cos_theta: [1.0; NUM_LEGS],
            sin_psi: [0.0; NUM_LEGS],
            cos_psi: [1.0; NUM_LEGS],
            time_s: 0.0,
        };
        net.cache_psi_trig();
        net.cache_phase_differences();
        for i in 0..NUM_LEGS {
            net.state.theta[i] = wrap_2pi(gait.phases()[i]);
        }
        net.refresh_rate();
        Ok(net)
    }

    /// The parameters.
    pub fn params(&self) -> &CpgParams {
        &self.params
    }

    fn cache_phase_differences(&mut self) {
        for i in 0..NUM_LEGS {
            for j in 0..NUM_LEGS {
                let (s, c) = libm::sincos(self.gait.phase_difference(i, j));
                self.sin_dphi[i][j] = s;
                self.cos_dphi[i][j] = c;
            }
        }
    }

    /// Switches to `gait`: `Δφ` at once, `ψ` ramps from its current value over one period
    /// of each leg (of the frequency in force while the ramp runs).
    /// Switching to the gait already running does nothing.
    pub fn set_gait(&mut self, gait: Gait) {
        if gait == self.gait {
            return;
        }
        self.gait = gait;
        self.cache_phase_differences();
        for i in 0..NUM_LEGS {
            self.psi_target[i] = gait.psi();
            self.psi_start[i] = self.psi[i];
            self.psi_progress[i] = if self.psi[i] == gait.psi() { 1.0 } else { 0.0 };
        }
        self.refresh_rate();
    }

    /// Sets every leg's frequency target `ν_i` \[Hz].
    pub fn set_frequency(&mut self, hz: f64) -> Result<()> {
        self.set_frequencies([hz; NUM_LEGS])
    }

    /// Sets each leg's frequency `ν_i` \[Hz]; all six are checked before any is applied.
    pub fn set_frequencies(&mut self, hz: [f64; NUM_LEGS]) -> Result<()> {
        for (i, f) in hz.iter().enumerate() {
            in_range(
                || format!("cpg.frequency_hz[{i}]"),
                *f,
                FREQUENCY_RANGE_HZ.0,
                FREQUENCY_RANGE_HZ.1,
            )?;
        }
        if hz != self.frequency_hz {
            self.frequency_hz = hz;
            self.refresh_rate();
        }
        Ok(())
    }

    /// Sets each leg's amplitude target `A_i` (eq. 15); checked before applied.
    pub fn set_amplitudes(&mut self, amplitude: [f64; NUM_LEGS]) -> Result<()> {
        for (i, x) in amplitude.iter().enumerate() {
            in_range(|| format!("cpg.amplitude[{i}]"), *x, 0.0, TARGET_LIMIT)?;
        }
        if amplitude != self.amplitude_target {
            self.amplitude_target = amplitude;
            self.refresh_rate();
        }
        Ok(())
    }

    /// Sets each leg's offset target `C_i` (eq. 19); checked before applied.
    pub fn set_offsets(&mut self, offset: [f64; NUM_LEGS]) -> Result<()> {
        for (i, x) in offset.iter().enumerate() {
            in_range(
                || format!("cpg.offset[{i}]"),
                *x,
                -TARGET_LIMIT,
                TARGET_LIMIT,
            )?;
        }
        if offset != self.offset_target {
            self.offset_target = offset;
            self.refresh_rate();
        }
        Ok(())
    }

    /// Sets the oscillator phases `θ_i` \[rad] (kept modulo 2π), e.g. to start a transition
    /// from arbitrary phases.
    pub fn set_phases(&mut self, phases: [f64; NUM_LEGS]) -> Result<()> {
        for (i, p) in phases.iter().enumerate() {
            crate::error::finite(|| format!("cpg.phases[{i}]"), *p)?;
        }
        for (t, p) in self.state.theta.iter_mut().zip(phases) {
            *t = wrap_2pi(p);
        }
        self.refresh_rate();
        Ok(())
    }

    /// Puts amplitude and offset at their targets, at rest (no transient).
    pub fn settle_amplitude_and_offset(&mut self) {
        self.state.a = self.amplitude_target;
        self.state.c = self.offset_target;
        self.state.da = [0.0; NUM_LEGS];
        self.state.dc = [0.0; NUM_LEGS];
        self.refresh_rate();
    }

    /// Advances the network by `dt` \[s].
    pub fn step(&mut self, dt: f64) -> Result<()> {
        in_range(|| "dt".into(), dt, DT_RANGE_S.0, DT_RANGE_S.1)?;
        let n = substeps(dt, self.params.max_substep_s);
        let h = dt / f64::from(n);
        for _ in 0..n {
            self.substep(h);
        }
        let mut psi_moved = false;
        for i in 0..NUM_LEGS {
            // ψ ramp: linear in the phase the leg's own frequency covers, exact for any step.
            if self.psi_progress[i] >= 1.0 {
                continue;
            }
            let p = (self.psi_progress[i] + self.frequency_hz[i] * dt).min(1.0);
            self.psi_progress[i] = p;
            self.psi[i] = if p >= 1.0 {
                self.psi_target[i]
            } else {
                self.psi_start[i] + (self.psi_target[i] - self.psi_start[i]) * p
            };
            psi_moved = true;
        }
        if psi_moved {
            self.cache_psi_trig();
        }
        self.time_s += dt;
        Ok(())
    }

    fn cache_psi_trig(&mut self) {
        for i in 0..NUM_LEGS {
            let (s, c) = libm::sincos(self.psi[i]);
            self.sin_psi[i] = s;
            self.cos_psi[i] = c;
        }
    }

    /// The current gait (the target of a running transition).
    pub fn gait(&self) -> &Gait {
        &self.gait
    }
    /// Time integrated so far \[s].
    pub fn time_s(&self) -> f64 {
        self.time_s
    }
    /// Phases `θ_i` in `[0, 2π)` \[rad].
    pub fn phase(&self) -> &[f64; NUM_LEGS] {
        &self.state.theta
    }
    /// Phase rates `θ̇_i` [rad/s] at the current state (eq. 18).
    pub fn phase_rate(&self) -> &[f64; NUM_LEGS] {
        &self.rate.theta
    }
    /// Amplitudes `a_i` (eq. 15).
    pub fn amplitude(&self) -> &[f64; NUM_LEGS] {
        &self.state.a
    }
    /// Amplitude rates `ȧ_i`.
    pub fn amplitude_rate(&self) -> &[f64; NUM_LEGS] {
        &self.state.da
    }
    /// Offsets `c_i` (eq. 19).
    pub fn offset(&self) -> &[f64; NUM_LEGS] {
        &self.state.c
    }
    /// Offset rates `ċ_i`.
    pub fn offset_rate(&self) -> &[f64; NUM_LEGS] {
        &self.state.dc
    }
    /// Amplitude targets `A_i`.
    pub fn amplitude_target(&self) -> &[f64; NUM_LEGS] {
        &self.amplitude_target
    }
    /// Offset targets `C_i`.
    pub fn offset_target(&self) -> &[f64; NUM_LEGS] {
        &self.offset_target
    }
    /// Frequencies `ν_i` \[Hz].
    pub fn frequency(&self) -> &[f64; NUM_LEGS] {
        &self.frequency_hz
    }
    /// `D_i` of eq. (17); for the traditional network, its coupling sum [rad/s].
    pub fn coupling_term(&self) -> &[f64; NUM_LEGS] {
        &self.coupling_term
    }
    /// Each leg's current swing/stance angle `ψ_i` \[rad] (ramping after a gait change).
    pub fn psi(&self) -> &[f64; NUM_LEGS] {
        &self.psi
    }
    /// `sin θ_i` and `cos θ_i` of the current phases.
    pub fn phase_sin_cos(&self) -> (&[f64; NUM_LEGS], &[f64; NUM_LEGS]) {
        (&self.sin_theta, &self.cos_theta)
    }
    /// `sin ψ_i` and `cos ψ_i` of the current swing/stance angles.
    pub fn psi_sin_cos(&self) -> (&[f64; NUM_LEGS], &[f64; NUM_LEGS]) {
        (&self.sin_psi, &self.cos_psi)
    }
    /// `dψ_i/dt` [rad/s]: nonzero only while a ramp runs.
    pub fn psi_rate(&self) -> [f64; NUM_LEGS] {
        let mut out = [0.0; NUM_LEGS];
        for (i, o) in out.iter_mut().enumerate() {
            if self.psi_progress[i] < 1.0 {
                *o = (self.psi_target[i] - self.psi_start[i]) * self.frequency_hz[i];
            }
        }
        out
    }
    /// Outputs `r_i = a_i sin θ_i + c_i` (eq. 16).
    pub fn output(&self) -> [f64; NUM_LEGS] {
        let mut r = [0.0; NUM_LEGS];
        for (i, ri) in r.iter_mut().enumerate() {
            *ri = self.state.a[i] * self.sin_theta[i] + self.state.c[i];
        }
        r
    }
    /// Phase errors `wrap(θ_j − θ_i − Δφ_ij)` for every pair, the largest absolute one \[rad].
    pub fn max_phase_error(&self) -> f64 {
        let mut worst: f64 = 0.0;
        for i in 0..NUM_LEGS {
            for j in 0..NUM_LEGS {
                let e = crate::angle::wrap_pi(
                    self.state.theta[j] - self.state.theta[i] - self.gait.phase_difference(i, j),
                );
                worst = worst.max(e.abs());
            }
        }
        worst
    }
}
