//! The CPG network: the paper's modified phase oscillators (eq. 15–19) and, behind the same
//! interface, the "traditional" Kuramoto-style network of the paper's ref. [31].
//!
//! Each leg `i` has an oscillator with phase `θ_i`, amplitude `a_i` and offset `c_i`:
//!
//! - eq. (15) `ä_i = μa² (A_i − a_i) − ζ μa ȧ_i` (ζ = 1.5 as printed; [`CpgParams::damping`]).
//!   The damping ratio is ζ/2 = 0.75, so `a` overshoots `A` by about 3 %: the paper's
//!   "monotonically" is not exact. Implemented as printed.
//! - eq. (19) `c̈_i = μc² (C_i − c_i) − ζ μc ċ_i`. Printed as `ċ = … − 1.5 μc ċ`, a typo for the
//!   second-order form of (15) (docs/paper.md, "Eq. (19): second order").
//! - eq. (17) `D_i = α Σ_{j=1..i} (1/ν_i) sin(wrap(θ_j − θ_i − Δφ_ij)/2)`, wrap to `[−π, π]`:
//!   only the preceding oscillators couple; oscillator 1 leads with `D_1 = 0`.
//! - eq. (18) `θ̇_i = 2ν_i (π + arctan D_i)`, so `θ̇_i ∈ (πν_i, 3πν_i)`: the output never
//!   reverses. `ν_i` is a frequency in Hz (the paper's "rad·s⁻¹" is a unit slip: docs/paper.md,
//!   "Units and frames").
//! - eq. (16) `r_i = a_i sin θ_i + c_i`.
//! - Traditional ([31], docs/paper.md, "The traditional network"): `θ̇_i = 2πν_i + Σ_{j≠i} λ (a_j/a_ref) sin(θ_j − θ_i − Δφ_ij)`,
//!   all-to-all. [31]'s amplitude is dimensionless; here `a_j` may be a step size in metres,
//!   so it is divided by [`CpgParams::coupling_amplitude_ref`] (default 1, which is [31]).
//!
//! On a gait change `Δφ` switches at once and each leg's `ψ` ramps linearly from its current
//! value to the new gait's over one period `1/ν_i` (Section 3, after Table 2). The ramp's
//! progress advances by `ν_i dt` per step, so it lasts one period of the frequency in force:
//! a frequency set together with (or after) the gait, or during the ramp, shortens or
//! lengthens it (docs/paper.md, "The ψ ramp").
//!
//! # Integration and its accuracy
//! A fixed-step explicit Runge–Kutta method ([`Integrator`], classic RK4 by default) with the
//! targets held over the step; a step `dt` is cut into `ceil(dt / max_substep_s)` equal
//! substeps (default `max_substep_s` = 5 ms, so a 1 ms or 5 ms tick takes one substep and a
//! 50 ms tick takes ten). Measured by `cpg::tests::result_does_not_depend_on_the_step` over
//! all 12 ordered gait pairs at 1 and 3 Hz, against a 0.1 ms reference:
//! - in steady state (`D_i = 0`) the phase advances exactly `2πν dt` for any step;
//! - ticks of 5, 10, 20 and 50 ms run the same 5 ms substeps and give the same bits;
//! - during a transition, phases stay within 0.03 rad of the reference (1 ms ticks: within
//!   0.005 rad). The residual comes from the jump of eq. (17) at ±π, which a fixed step
//!   cannot locate; RK4's order holds between jumps;
//! - once the new gait has settled, every tick size agrees with the reference within 1e-6 rad.
//!
//! Phases are kept in `[0, 2π)` after every substep, so accuracy does not decay over long runs.
//!
//! The pair terms of eq. (17) are evaluated without per-pair trigonometry: `sin x` and
//! `cos x` of `x = θ_j − θ_i − Δφ_ij` come from the angle-addition formulas applied to the
//! six `sin θ_i, cos θ_i` and the cached `sin Δφ, cos Δφ`, and `sin(x/2)` from the exact
//! half-angle identities. Pair errors within [`WRAP_TIE`] of ±π count as +π, so a follower
//! facing an exactly opposite target always speeds up (see [`half_angle_sin`]).

use crate::angle::{wrap_2pi, wrap_pi};
use crate::error::{in_range, Error, Result};
use crate::gait::Gait;
use crate::NUM_LEGS;
use core::f64::consts::{PI, TAU};
use serde::{Deserialize, Serialize};

/// Which network to run.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Variant {
    /// The paper's network, eq. (15)–(19).
    Modified,
    /// The Kuramoto-style network of the paper's ref. [31].
    Traditional,
    /// **This project's** variant, not the paper's: eq. (18) unchanged, but each follower
    /// couples only to the leader (oscillator 1) with a frequency-independent gain κ,
    /// `D_i = κ sin(wrap(θ_1 − θ_i − Δφ_i1)/2)`. Every follower then runs at nearly the
    /// largest rate change eq. (18) allows (±πν) until it is close to its target, which is the
    /// time-optimal strategy with the leader held at 2πν (docs/paper.md, "The time-optimal
    /// bound"), and θ̇ stays inside (πν, 3πν) because eq. (18) still bounds it. Opt-in; the
    /// paper's network stays the default.
    LeaderLocked,
    /// **This project's** variant, not the paper's: eq. (18) unchanged, and every
    /// oscillator, the leader too, couples to the consensus of all six,
    /// `D_i = κ sin(wrap(m − (θ_i − φ_i))/2)`, where `φ_i` are the gait's phases and `m` is
    /// the centre of the shortest arc holding all `θ_j − φ_j`. The legs at the ends of that
    /// arc run near the largest rate change eq. (18) allows towards its centre, which is the
    /// strategy of the free-leader bound (docs/paper.md, "The time-optimal bound"). `m` can
    /// jump when two gaps between the `θ_j − φ_j` are equally large; a transition makes the
    /// chosen gap grow, so it does not jump during one. Opt-in.
    Consensus,
}

impl Variant {
    /// Parses `modified`, `traditional`, `leader_locked` or `consensus`.
    pub fn by_name(name: &str) -> Result<Self> {
        match name {
            "modified" => Ok(Variant::Modified),
            "traditional" => Ok(Variant::Traditional),
            "leader_locked" => Ok(Variant::LeaderLocked),
            "consensus" => Ok(Variant::Consensus),
            _ => Err(Error::UnknownName {
                what: "cpg variant",
                name: name.to_owned(),
                allowed: "modified, traditional, leader_locked, consensus",
            }),
        }
    }
    /// Lower-case name.
    pub fn name(self) -> &'static str {
        match self {
            Variant::Modified => "modified",
            Variant::Traditional => "traditional",
            Variant::LeaderLocked => "leader_locked",
            Variant::Consensus => "consensus",
        }
    }
}

/// The fixed-step integrator.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Integrator {
    /// Forward Euler (first order): what a 1 ms loop on a microcontroller does.
    Euler,
    /// Heun's method (second order).
    Heun,
    /// Classic fourth-order Runge–Kutta. The default.
    Rk4,
}

/// Parameters of the network. `Default` holds the paper's values.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct CpgParams {
    /// Which network.
    pub variant: Variant,
    /// Coupling gain α of eq. (17) [Hz]: 15 in the paper's figures.
    pub alpha: f64,
    /// Coupling λ of the traditional network [rad/s]: 15 (Fig. 11) or 5 (Fig. 12).
    pub coupling: f64,
    /// Amplitude that counts as 1 in the traditional network's `λ a_j` [same unit as `a`].
    pub coupling_amplitude_ref: f64,
    /// Gain κ of the leader-locked and consensus variants (dimensionless; the linearised lock
    /// rate is νκ).
    pub lock_gain: f64,
    /// Convergence rate μa of eq. (15) [1/s]: 3 in Fig. 8.
    pub mu_a: f64,
    /// Convergence rate μc of eq. (19) [1/s]: 3 in Fig. 8.
    pub mu_c: f64,
    /// Damping coefficient ζ of eq. (15) and (19) (the printed 1.5; damping ratio ζ/2).
    pub damping: f64,
    /// The integration method.
    pub integrator: Integrator,
    /// Longest integration substep [s].
    pub max_substep_s: f64,
}

impl Default for CpgParams {
    fn default() -> Self {
        CpgParams {
            variant: Variant::Modified,
            alpha: 15.0,
            coupling: 15.0,
            coupling_amplitude_ref: 1.0,
            lock_gain: 80.0,
            mu_a: 3.0,
            mu_c: 3.0,
            damping: 1.5,
            integrator: Integrator::Rk4,
            max_substep_s: 0.005,
        }
    }
}

/// Allowed oscillator frequency [Hz].
pub const FREQUENCY_RANGE_HZ: (f64, f64) = (0.05, 10.0);
/// Allowed |amplitude| and |offset| targets of the bare network [unit of `a`].
pub const TARGET_LIMIT: f64 = 1.0e3;
/// Allowed step `dt` [s].
pub const DT_RANGE_S: (f64, f64) = (1.0e-6, 1.0);
/// Most substeps one `step` may take.
pub const MAX_SUBSTEPS: u32 = 10_000;

impl CpgParams {
    /// Checks every field; the error names the field, its value and the range.
    pub fn validate(&self) -> Result<()> {
        in_range(|| "cpg.alpha".into(), self.alpha, 0.0, 1.0e3)?;
        in_range(|| "cpg.coupling".into(), self.coupling, 0.0, 1.0e3)?;
        in_range(
            || "cpg.coupling_amplitude_ref".into(),
            self.coupling_amplitude_ref,
            1.0e-9,
            1.0e9,
        )?;
        in_range(|| "cpg.lock_gain".into(), self.lock_gain, 0.0, 1.0e3)?;
        in_range(|| "cpg.mu_a".into(), self.mu_a, 1.0e-3, 1.0e3)?;
        in_range(|| "cpg.mu_c".into(), self.mu_c, 1.0e-3, 1.0e3)?;
        in_range(|| "cpg.damping".into(), self.damping, 1.0e-3, 10.0)?;
        in_range(
            || "cpg.max_substep_s".into(),
            self.max_substep_s,
            1.0e-5,
            0.1,
        )?;
        Ok(())
    }
}

/// The integrated state, one entry per leg.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
struct State {
    theta: [f64; NUM_LEGS],
    a: [f64; NUM_LEGS],
    da: [f64; NUM_LEGS],
    c: [f64; NUM_LEGS],
    dc: [f64; NUM_LEGS],
}

impl State {
    /// `self + h * k`.
    #[inline]
    fn add_scaled(&self, h: f64, k: &State) -> State {
        let mut out = *self;
        for i in 0..NUM_LEGS {
            out.theta[i] += h * k.theta[i];
            out.a[i] += h * k.a[i];
            out.da[i] += h * k.da[i];
            out.c[i] += h * k.c[i];
            out.dc[i] += h * k.dc[i];
        }
        out
    }
}

/// By-products of a derivative evaluation kept for the current state.
#[derive(Debug, Clone, Copy, Default)]
struct Extras {
    coupling: [f64; NUM_LEGS],
    sin_theta: [f64; NUM_LEGS],
    cos_theta: [f64; NUM_LEGS],
}

/// The CPG network of six oscillators.
#[derive(Debug, Clone)]
pub struct CpgNetwork {
    params: CpgParams,
    gait: Gait,
    /// `sin Δφ_ij`, `cos Δφ_ij` of the current gait.
    sin_dphi: [[f64; NUM_LEGS]; NUM_LEGS],
    cos_dphi: [[f64; NUM_LEGS]; NUM_LEGS],
    frequency_hz: [f64; NUM_LEGS],
    amplitude_target: [f64; NUM_LEGS],
    offset_target: [f64; NUM_LEGS],
    psi: [f64; NUM_LEGS],
    psi_target: [f64; NUM_LEGS],
    /// `ψ` when the running ramp started [rad].
    psi_start: [f64; NUM_LEGS],
    /// Share of the running ramp done, in periods: 0 at the gait change, 1 at its end.
    psi_progress: [f64; NUM_LEGS],
    state: State,
    /// Derivative of `state` at the current time (kept current by every mutation).
    rate: State,
    /// `D_i` of eq. (17) (or the traditional coupling sum) at the current time.
    coupling_term: [f64; NUM_LEGS],
    /// `sin θ_i`, `cos θ_i` at the current time.
    sin_theta: [f64; NUM_LEGS],
    cos_theta: [f64; NUM_LEGS],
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

    /// Sets every leg's frequency target `ν_i` [Hz].
    pub fn set_frequency(&mut self, hz: f64) -> Result<()> {
        self.set_frequencies([hz; NUM_LEGS])
    }

    /// Sets each leg's frequency `ν_i` [Hz]; all six are checked before any is applied.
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

    /// Sets the oscillator phases `θ_i` [rad] (kept modulo 2π), e.g. to start a transition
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

    /// Advances the network by `dt` [s].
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

    fn substep(&mut self, h: f64) {
        let y = self.state;
        let k1 = self.rate;
        let next = match self.params.integrator {
            Integrator::Euler => y.add_scaled(h, &k1),
            Integrator::Heun => {
                let k2 = self.derivative(&y.add_scaled(h, &k1), None);
                let mut out = y.add_scaled(0.5 * h, &k1);
                out = out.add_scaled(0.5 * h, &k2);
                out
            }
            Integrator::Rk4 => {
                let k2 = self.derivative(&y.add_scaled(0.5 * h, &k1), None);
                let k3 = self.derivative(&y.add_scaled(0.5 * h, &k2), None);
                let k4 = self.derivative(&y.add_scaled(h, &k3), None);
                let mut out = y;
                for i in 0..NUM_LEGS {
                    macro_rules! rk {
                        ($f:ident) => {
                            out.$f[i] = y.$f[i]
                                + h / 6.0 * (k1.$f[i] + 2.0 * k2.$f[i] + 2.0 * k3.$f[i] + k4.$f[i]);
                        };
                    }
                    rk!(theta);
                    rk!(a);
                    rk!(da);
                    rk!(c);
                    rk!(dc);
                }
                out
            }
        };
        self.state = next;
        for t in self.state.theta.iter_mut() {
            *t = wrap_2pi(*t);
        }
        self.refresh_rate();
    }

    fn cache_psi_trig(&mut self) {
        for i in 0..NUM_LEGS {
            let (s, c) = libm::sincos(self.psi[i]);
            self.sin_psi[i] = s;
            self.cos_psi[i] = c;
        }
    }

    fn refresh_rate(&mut self) {
        let y = self.state;
        let mut extra = Extras::default();
        self.rate = self.derivative(&y, Some(&mut extra));
        self.coupling_term = extra.coupling;
        self.sin_theta = extra.sin_theta;
        self.cos_theta = extra.cos_theta;
    }

    /// The right-hand side of eq. (15), (18), (19) (or the traditional network).
    #[inline]
    fn derivative(&self, y: &State, extras: Option<&mut Extras>) -> State {
        let p = &self.params;
        let mut sin_t = [0.0; NUM_LEGS];
        let mut cos_t = [0.0; NUM_LEGS];
        for i in 0..NUM_LEGS {
            let (s, c) = libm::sincos(y.theta[i]);
            sin_t[i] = s;
            cos_t[i] = c;
        }
        let mut k = State::default();
        let mut coupling = [0.0; NUM_LEGS];
        let mut lag = [0.0; NUM_LEGS];
        let mut centre = 0.0;
        if p.variant == Variant::Consensus {
            for (i, l) in lag.iter_mut().enumerate() {
                *l = wrap_2pi(y.theta[i] - self.gait.phases()[i]);
            }
            centre = arc_centre(&lag);
        }
        for i in 0..NUM_LEGS {
            let nu = self.frequency_hz[i];
            match p.variant {
                Variant::Modified => {
                    let mut sum = 0.0;
                    for j in 0..i {
                        let (sx, cx) = self.pair(&sin_t, &cos_t, i, j);
                        sum += half_angle_sin(sx, cx);
                    }
                    let d = p.alpha / nu * sum;
                    coupling[i] = d;
                    k.theta[i] = 2.0 * nu * (PI + libm::atan(d));
                }
                Variant::LeaderLocked => {
                    let d = if i == 0 {
                        0.0
                    } else {
                        let (sx, cx) = self.pair(&sin_t, &cos_t, i, 0);
                        p.lock_gain * half_angle_sin(sx, cx)
                    };
                    coupling[i] = d;
                    k.theta[i] = 2.0 * nu * (PI + libm::atan(d));
                }
                Variant::Consensus => {
                    let d = p.lock_gain * libm::sin(0.5 * wrap_pi(centre - lag[i]));
                    coupling[i] = d;
                    k.theta[i] = 2.0 * nu * (PI + libm::atan(d));
                }
                Variant::Traditional => {
                    let mut sum = 0.0;
                    for j in 0..NUM_LEGS {
                        if j != i {
                            let (sx, _) = self.pair(&sin_t, &cos_t, i, j);
                            sum += p.coupling * (y.a[j] / p.coupling_amplitude_ref) * sx;
                        }
                    }
                    coupling[i] = sum;
                    k.theta[i] = TAU * nu + sum;
                }
            }
            k.a[i] = y.da[i];
            k.da[i] = p.mu_a * p.mu_a * (self.amplitude_target[i] - y.a[i])
                - p.damping * p.mu_a * y.da[i];
            k.c[i] = y.dc[i];
            k.dc[i] =
                p.mu_c * p.mu_c * (self.offset_target[i] - y.c[i]) - p.damping * p.mu_c * y.dc[i];
        }
        if let Some(out) = extras {
            out.coupling = coupling;
            out.sin_theta = sin_t;
            out.cos_theta = cos_t;
        }
        k
    }

    /// `sin x`, `cos x` of `x = θ_j − θ_i − Δφ_ij` by angle addition.
    #[inline]
    fn pair(&self, s: &[f64; NUM_LEGS], c: &[f64; NUM_LEGS], i: usize, j: usize) -> (f64, f64) {
        let s_ji = s[j] * c[i] - c[j] * s[i];
        let c_ji = c[j] * c[i] + s[j] * s[i];
        let sd = self.sin_dphi[i][j];
        let cd = self.cos_dphi[i][j];
        (s_ji * cd - c_ji * sd, c_ji * cd + s_ji * sd)
    }

    /// The current gait (the target of a running transition).
    pub fn gait(&self) -> &Gait {
        &self.gait
    }
    /// Time integrated so far [s].
    pub fn time_s(&self) -> f64 {
        self.time_s
    }
    /// Phases `θ_i` in `[0, 2π)` [rad].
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
    /// Frequencies `ν_i` [Hz].
    pub fn frequency(&self) -> &[f64; NUM_LEGS] {
        &self.frequency_hz
    }
    /// `D_i` of eq. (17); for the traditional network, its coupling sum [rad/s].
    pub fn coupling_term(&self) -> &[f64; NUM_LEGS] {
        &self.coupling_term
    }
    /// Each leg's current swing/stance angle `ψ_i` [rad] (ramping after a gait change).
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
    /// Phase errors `wrap(θ_j − θ_i − Δφ_ij)` for every pair, the largest absolute one [rad].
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

/// The centre of the shortest arc of the circle that holds every angle of `x` (each in
/// `[0, 2π)`) [rad]: the arc that leaves out the largest gap between neighbours (the first
/// of equal gaps).
fn arc_centre(x: &[f64; NUM_LEGS]) -> f64 {
    let mut s = *x;
    s.sort_by(f64::total_cmp);
    let mut widest = (s[0] + TAU - s[NUM_LEGS - 1], 0);
    for k in 1..NUM_LEGS {
        let gap = s[k] - s[k - 1];
        if gap > widest.0 {
            widest = (gap, k);
        }
    }
    let (gap, start) = widest;
    s[start] + 0.5 * (TAU - gap)
}

/// `ceil(dt / max)` substeps, at least one.
pub(crate) fn substeps(dt: f64, max: f64) -> u32 {
    let n = (dt / max - 1e-9).ceil();
    if n <= 1.0 {
        1
    } else if n >= f64::from(MAX_SUBSTEPS) {
        MAX_SUBSTEPS
    } else {
        n as u32
    }
}

/// Phase errors within this distance of ±π [rad] count as +π (see [`half_angle_sin`]).
pub const WRAP_TIE: f64 = 1e-9;

/// `sin(wrap(x)/2)` from `sin x`, `cos x`: exact half-angle identities, without
/// cancellation near `x = 0`.
///
/// The wrap interval of eq. (17) is taken as `(−π + WRAP_TIE, π + WRAP_TIE]`. Eq. (17) is
/// discontinuous at ±π (the term jumps from +1 to −1), and the built-in gaits put some pair
/// errors exactly there when a transition starts (e.g. wave → tetrapod). With a plain
/// `[−π, π)` the side a follower takes would be decided by the rounding of `sin x ≈ ±1e-16`,
/// which differs between step sizes and turns one leg the other way around (a π difference
/// between runs at 10 ms and 20 ms). With the tie broken towards +π the follower always
/// speeds up, whatever the step.
#[inline]
fn half_angle_sin(sx: f64, cx: f64) -> f64 {
    if cx > 0.0 {
        // sin(x/2) = sin x / (2 cos(x/2)), cos(x/2) = sqrt((1 + cos x)/2).
        sx / (2.0 * (1.0 + cx)).sqrt()
    } else {
        let m = (0.5 * (1.0 - cx)).max(0.0).sqrt();
        if sx >= -WRAP_TIE {
            m
        } else {
            -m
        }
    }
}

#[cfg(test)]
mod tests;
