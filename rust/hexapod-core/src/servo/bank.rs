//! The simulated servos: the set-points a simulator's position actuators follow.

use super::{ServoGoal, ServoMap};
use crate::NUM_JOINTS;
use ax12::{Ax12Motion, CENTER_TICK, MAX_TICK, RAD_PER_TICK};

/// The 18 simulated servos: each moves its position set-point towards its goal with
/// [`Ax12Motion`] inside its joint limits, as the real servo moves; a simulator's position
/// actuators follow the set-points. One implementation for the MuJoCo environment and the
/// emulated bus.
#[derive(Debug, Clone, PartialEq)]
pub struct ServoBank {
    motions: [Ax12Motion; NUM_JOINTS],
    limits: [(u16, u16); NUM_JOINTS],
}

impl ServoBank {
    /// Servos at rest at the given joint angles \[rad], with the angle limits of `servos`.
    pub fn new(servos: &ServoMap, angles: &[f64; NUM_JOINTS]) -> Self {
        let mut motions = [Ax12Motion::at(CENTER_TICK); NUM_JOINTS];
        let mut limits = [(0, MAX_TICK); NUM_JOINTS];
        for k in 0..NUM_JOINTS {
            let j = &servos.joints[k];
            let a = servos.encode(k, j.limits_rad[0], 1.0).0.position;
            let b = servos.encode(k, j.limits_rad[1], 1.0).0.position;
            limits[k] = (a.min(b), a.max(b));
            motions[k] = Ax12Motion::at(servos.encode(k, angles[k], 1.0).0.position);
        }
        ServoBank { motions, limits }
    }

    /// Advances every servo by `dt` \[s] towards its goal; writes the set-points as joint
    /// angles \[rad] into `angles`.
    pub fn follow(
        &mut self,
        servos: &ServoMap,
        goals: &[ServoGoal; NUM_JOINTS],
        dt: f64,
        angles: &mut [f64; NUM_JOINTS],
    ) {
        for k in 0..NUM_JOINTS {
            let (lo, hi) = self.limits[k];
            self.motions[k].step(dt, goals[k].position, goals[k].speed, lo, hi);
            let j = &servos.joints[k];
            let servo = (self.motions[k].position_ticks - f64::from(CENTER_TICK)) * RAD_PER_TICK;
            angles[k] = (servo - j.offset_rad) / j.sign;
        }
    }
}
