//! The excitation of `hexapod sysid` (system identification): which legs, the base pose,
//! the chirps and the steps; the runtime's driver is `runtime::sysid`.

use crate::error::{Error, Result};
use hexapod_core::JOINTS_PER_LEG;

/// Largest excitation amplitude \[degrees].
pub const MAX_AMPLITUDE_DEG: f64 = 25.0;

/// The default excitation's amplitude \[degrees], the one written down for
/// `SysidParams::default` and `hexapod sysid --amplitude-deg`.
pub const DEFAULT_AMPLITUDE_DEG: f64 = 12.0;
/// The default largest moving speed sent [rad/s].
pub const DEFAULT_MAX_SPEED_RAD_S: f64 = 4.0;
/// The default chirp length per joint \[s].
pub const DEFAULT_CHIRP_S: f64 = 8.0;
/// The default number of steps per joint.
pub const DEFAULT_STEPS: usize = 6;

/// The excitation.
#[derive(Debug, Clone, PartialEq)]
pub struct SysidParams {
    /// Legs to excite, in order (0–5).
    pub legs: Vec<usize>,
    /// Base pose of every leg: coxa, femur, tibia \[degrees].
    pub base_deg: [f64; JOINTS_PER_LEG],
    /// Amplitude of the chirps and steps \[degrees] (at most [`MAX_AMPLITUDE_DEG`]).
    pub amplitude_deg: f64,
    /// Largest moving speed sent [rad/s] (and at most each joint's `max_speed_rad_s`).
    pub max_speed_rad_s: f64,
    /// Chirp length \[s].
    pub chirp_s: f64,
    /// Chirp start and end frequency \[Hz].
    pub chirp_hz: [f64; 2],
    /// Steps per joint.
    pub steps: usize,
    /// Time each step is held \[s].
    pub step_hold_s: f64,
}

impl Default for SysidParams {
    fn default() -> Self {
        SysidParams {
            legs: (0..6).collect(),
            base_deg: [0.0, 15.0, -75.0],
            amplitude_deg: DEFAULT_AMPLITUDE_DEG,
            max_speed_rad_s: DEFAULT_MAX_SPEED_RAD_S,
            chirp_s: DEFAULT_CHIRP_S,
            chirp_hz: [0.3, 2.5],
            steps: DEFAULT_STEPS,
            step_hold_s: 0.6,
        }
    }
}

fn range(field: &str, v: f64, lo: f64, hi: f64) -> Result<()> {
    if (lo..=hi).contains(&v) {
        Ok(())
    } else {
        Err(Error::OutOfRange {
            context: "sysid",
            field: field.into(),
            value: v,
            min: lo,
            max: hi,
        })
    }
}

impl SysidParams {
    /// Checks every field, naming it.
    pub fn validate(&self) -> Result<()> {
        if self.legs.is_empty() {
            return Err(Error::NoLegs);
        }
        for (i, l) in self.legs.iter().enumerate() {
            range(&format!("legs[{i}]"), *l as f64, 0.0, 5.0)?;
        }
        for (i, b) in self.base_deg.iter().enumerate() {
            range(&format!("base_deg[{i}]"), *b, -150.0, 150.0)?;
        }
        range("amplitude_deg", self.amplitude_deg, 1.0, MAX_AMPLITUDE_DEG)?;
        range("max_speed_rad_s", self.max_speed_rad_s, 0.1, 6.0)?;
        range("chirp_s", self.chirp_s, 0.0, 120.0)?;
        range("chirp_hz[0]", self.chirp_hz[0], 0.05, 5.0)?;
        range("chirp_hz[1]", self.chirp_hz[1], self.chirp_hz[0], 5.0)?;
        range("steps", self.steps as f64, 0.0, 100.0)?;
        range("step_hold_s", self.step_hold_s, 0.1, 5.0)?;
        Ok(())
    }

    /// Length of one joint's excitation \[s].
    pub fn joint_s(&self) -> f64 {
        self.chirp_s + self.steps as f64 * self.step_hold_s
    }

    /// Offset from the base \[rad] and its rate [rad/s] at `t` \[s] into a joint's
    /// excitation.
    pub fn signal(&self, t: f64) -> (f64, f64) {
        let a = self.amplitude_deg.to_radians();
        if t < self.chirp_s {
            let [f0, f1] = self.chirp_hz;
            let k = (f1 - f0) / self.chirp_s.max(1e-9);
            let phase = 2.0 * std::f64::consts::PI * (f0 * t + 0.5 * k * t * t);
            let f = f0 + k * t;
            (
                a * phase.sin(),
                a * 2.0 * std::f64::consts::PI * f * phase.cos(),
            )
        } else {
            let n = ((t - self.chirp_s) / self.step_hold_s).floor() as usize;
            let s = if n % 2 == 0 { 1.0 } else { -1.0 };
            // Decreasing steps too: a full, a half, a full amplitude …
            let scale = if n % 4 < 2 { 1.0 } else { 0.5 };
            (s * scale * a, f64::INFINITY)
        }
    }
}
