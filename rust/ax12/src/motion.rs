//! The AX-12A's motion towards its goal, as this project models it (not the servo's
//! physics: the emulator's ground truth, `hexapod_emulator::truth`, models those).

use crate::units::{
    MAX_SPEED_UNITS, MAX_TICK, NO_LOAD_SPEED_RAD_S, RAD_PER_TICK, RAD_S_PER_SPEED_UNIT,
};

/// The AX-12A's motion towards its goal, as this project models it, shared by the MuJoCo
/// environment (the position set-point its actuator follows) and the emulated bus: the
/// position moves towards the goal (clamped to the angle limits) at the moving speed, where
/// 0 means the largest speed, never faster than the no-load speed.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Ax12Motion {
    /// Position [ticks, continuous]; the servo reports it rounded.
    pub position_ticks: f64,
}

/// Angular speed of a moving-speed register value [ticks/s] (0 = full speed).
pub fn moving_speed_ticks_per_s(units: u16) -> f64 {
    let rad_s = if units == 0 {
        NO_LOAD_SPEED_RAD_S
    } else {
        (f64::from(units.min(MAX_SPEED_UNITS)) * RAD_S_PER_SPEED_UNIT).min(NO_LOAD_SPEED_RAD_S)
    };
    rad_s / RAD_PER_TICK
}

impl Ax12Motion {
    /// At rest at `ticks`.
    pub fn at(ticks: u16) -> Self {
        Ax12Motion {
            position_ticks: f64::from(ticks.min(MAX_TICK)),
        }
    }

    /// Advances by `dt` \[s] towards `goal` within `[cw_limit, ccw_limit]` at `moving_speed`.
    /// Returns the speed actually moved [ticks/s, signed].
    pub fn step(
        &mut self,
        dt: f64,
        goal: u16,
        moving_speed: u16,
        cw_limit: u16,
        ccw_limit: u16,
    ) -> f64 {
        if dt.is_nan() || dt <= 0.0 {
            return 0.0;
        }
        let (lo, hi) = if cw_limit <= ccw_limit {
            (cw_limit, ccw_limit)
        } else {
            (ccw_limit, cw_limit)
        };
        let target = f64::from(goal.clamp(lo, hi.min(MAX_TICK)));
        let max_move = moving_speed_ticks_per_s(moving_speed) * dt;
        let d = target - self.position_ticks;
        let moved = if d.abs() <= max_move {
            d
        } else {
            max_move.copysign(d)
        };
        self.position_ticks += moved;
        moved / dt
    }

    /// The position the servo reports \[ticks].
    pub fn present_ticks(&self) -> u16 {
        self.position_ticks.round().clamp(0.0, f64::from(MAX_TICK)) as u16
    }
}

#[cfg(test)]
mod motion_tests {
    use super::*;

    #[test]
    fn moves_at_the_moving_speed_and_stops_at_the_goal() {
        let mut m = Ax12Motion::at(512);
        // 100 units = 11.1 rpm = 1.162 rad/s = 227.3 ticks/s.
        let v = m.step(0.1, 1000, 100, 0, 1023);
        let want = 100.0 * RAD_S_PER_SPEED_UNIT / RAD_PER_TICK;
        assert!((v - want).abs() < 1e-9);
        assert!((m.position_ticks - 512.0 - 0.1 * want).abs() < 1e-9);
        for _ in 0..100 {
            m.step(0.1, 1000, 100, 0, 1023);
        }
        assert_eq!(m.present_ticks(), 1000);
        // Speed 0 is full speed (no-load 59 rpm), never "stop".
        let mut m = Ax12Motion::at(0);
        m.step(0.01, 1023, 0, 0, 1023);
        assert!((m.position_ticks - NO_LOAD_SPEED_RAD_S / RAD_PER_TICK * 0.01).abs() < 1e-9);
        // Above the no-load speed the register does not make it faster.
        let mut fast = Ax12Motion::at(0);
        fast.step(0.01, 1023, 1023, 0, 1023);
        assert_eq!(fast, m);
        // Angle limits bound the goal.
        let mut m = Ax12Motion::at(500);
        for _ in 0..100 {
            m.step(0.1, 1000, 0, 200, 600);
        }
        assert_eq!(m.present_ticks(), 600);
        assert_eq!(m.step(f64::NAN, 0, 0, 0, 1023), 0.0);
    }
}
