//! The network's parameters ([`CpgParams`], [`Variant`], [`Integrator`]) and the ranges its
//! inputs are checked against.

use crate::error::{in_range, Error, Result};
use serde::{Deserialize, Serialize};

/// Which network to run.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Variant {
    /// The paper's network, eq. (15)–(19).
    Modified,
    /// The Kuramoto-style network of the paper's ref. \[31].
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
    /// Coupling gain α of eq. (17) \[Hz]: 15 in the paper's figures.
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
    /// Longest integration substep \[s].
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

/// Allowed oscillator frequency \[Hz].
pub const FREQUENCY_RANGE_HZ: (f64, f64) = (0.05, 10.0);
/// Allowed |amplitude| and |offset| targets of the bare network [unit of `a`].
pub const TARGET_LIMIT: f64 = 1.0e3;
/// Allowed step `dt` \[s].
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
