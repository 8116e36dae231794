//! Joint angle and speed ↔ Dynamixel AX-12A goal position and moving speed.
//!
//! AX-12A (ROBOTIS e-manual, AX-12/AX-12A): goal position 0–1023 over 300°, 512 at the
//! centre, so one tick is 300°/1024 ≈ 0.293°; moving speed 0–1023 in units of about
//! 0.111 rpm, where **0 means "no speed control, full speed"**, so a slow joint is never
//! sent 0 here (at least [`ServoParams::min_speed_units`]). Present speed reads 0–2047:
//! bits 0–9 the magnitude, bit 10 set for clockwise.
//!
//! Per joint: `servo_angle = sign · joint_angle + offset` [rad from the servo's centre];
//! `ticks = round(512 + servo_angle / tick)`. Joint angles are clamped to the joint's limits
//! and ticks to 0–1023 before encoding; moving speeds to `[min_speed_units, max]`; every
//! clamp is reported.

use crate::error::{in_range, Error, Result};
use crate::kinematics::{RobotGeometry, AX12_HALF_TRAVEL_RAD};
use crate::{JOINTS_PER_LEG, NUM_JOINTS};
use core::f64::consts::PI;
use serde::{Deserialize, Serialize};

/// Goal position of the servo's centre [ticks].
pub const CENTER_TICK: u16 = 512;
/// Largest goal position [ticks].
pub const MAX_TICK: u16 = 1023;
/// One position tick [rad]: 300°/1024.
pub const RAD_PER_TICK: f64 = 300.0 / 1024.0 * PI / 180.0;
/// One moving-speed unit [rad/s]: 0.111 rpm.
pub const RAD_S_PER_SPEED_UNIT: f64 = 0.111 * 2.0 * PI / 60.0;
/// Largest moving-speed value.
pub const MAX_SPEED_UNITS: u16 = 1023;
/// No-load speed of the AX-12A at 12 V [rad/s] (59 rpm).
pub const NO_LOAD_SPEED_RAD_S: f64 = 59.0 * 2.0 * PI / 60.0;
/// Stall torque at 12 V [N·m] (AX-12A e-manual): the full scale of the present-load register.
pub const STALL_TORQUE_NM: f64 = 1.5;

/// One joint's servo: bus id, mounting sign and offset, limits.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct JointServo {
    /// Dynamixel id (0–253).
    pub id: u8,
    /// +1 if the servo turns with the joint angle, −1 if against it.
    pub sign: f64,
    /// Servo angle at joint angle 0, from the servo's centre [rad].
    pub offset_rad: f64,
    /// Joint angle limits [rad]: `[min, max]`.
    pub limits_rad: [f64; 2],
    /// Largest moving speed sent to this joint [rad/s].
    pub max_speed_rad_s: f64,
}

/// Parameters of the speed encoding.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ServoParams {
    /// Moving speed sent = `speed_scale · |joint speed|` (1 = arrive exactly at the next tick).
    pub speed_scale: f64,
    /// Smallest moving speed sent [units]; never 0 (0 means full speed).
    pub min_speed_units: u16,
}

impl Default for ServoParams {
    fn default() -> Self {
        ServoParams {
            speed_scale: 1.0,
            min_speed_units: 1,
        }
    }
}

/// The 18 joints' servos, leg-major: leg `i`, joint `j` (coxa, femur, tibia) at `3i + j`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ServoMap {
    /// Per joint.
    pub joints: [JointServo; NUM_JOINTS],
    /// Speed encoding.
    #[serde(default)]
    pub params: ServoParams,
}

/// One servo's command.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct ServoGoal {
    /// Goal position [ticks, 0–1023].
    pub position: u16,
    /// Moving speed [units, 1–1023].
    pub speed: u16,
}

/// What [`ServoMap::encode`] had to clamp.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct ServoClamp {
    /// The angle was outside the joint limits or the servo's travel.
    pub position: bool,
    /// The speed was above the joint's maximum.
    pub speed: bool,
}

impl ServoMap {
    /// Ids 1–18 leg-major, sign +1, offset 0, the geometry's joint limits and the AX-12A's
    /// no-load speed. The real robot's signs and offsets come from its config.
    pub fn for_geometry(geometry: &RobotGeometry) -> Self {
        let mut joints = [JointServo {
            id: 0,
            sign: 1.0,
            offset_rad: 0.0,
            limits_rad: [0.0, 0.0],
            max_speed_rad_s: NO_LOAD_SPEED_RAD_S,
        }; NUM_JOINTS];
        for (k, j) in joints.iter_mut().enumerate() {
            j.id = (k + 1) as u8;
            j.limits_rad = geometry.joint_limits_rad[k % JOINTS_PER_LEG];
        }
        ServoMap {
            joints,
            params: ServoParams::default(),
        }
    }

    /// Checks ids (unique, 0–253), signs (±1), offsets, limits (inside the servo's travel
    /// after sign and offset) and speeds.
    pub fn validate(&self) -> Result<()> {
        for (k, j) in self.joints.iter().enumerate() {
            if j.id > 253 {
                return Err(Error::OutOfRange {
                    field: format!("servo.joints[{k}].id"),
                    value: f64::from(j.id),
                    min: 0.0,
                    max: 253.0,
                });
            }
            if let Some(other) = self.joints[..k].iter().position(|o| o.id == j.id) {
                return Err(Error::InvalidConfig {
                    field: format!("servo.joints[{k}].id"),
                    reason: format!("id {} is also used by joint {other}", j.id),
                });
            }
            if j.sign != 1.0 && j.sign != -1.0 {
                return Err(Error::OutOfRange {
                    field: format!("servo.joints[{k}].sign (must be -1 or 1)"),
                    value: j.sign,
                    min: -1.0,
                    max: 1.0,
                });
            }
            in_range(
                || format!("servo.joints[{k}].offset_rad"),
                j.offset_rad,
                -AX12_HALF_TRAVEL_RAD,
                AX12_HALF_TRAVEL_RAD,
            )?;
            let [lo, hi] = j.limits_rad;
            in_range(
                || format!("servo.joints[{k}].limits_rad[0]"),
                lo,
                -2.0 * PI,
                2.0 * PI,
            )?;
            in_range(
                || format!("servo.joints[{k}].limits_rad[1]"),
                hi,
                lo,
                2.0 * PI,
            )?;
            for (end, v) in [("min", lo), ("max", hi)] {
                let servo = j.sign * v + j.offset_rad;
                in_range(
                    || format!("servo.joints[{k}] {end} limit as servo angle"),
                    servo,
                    -AX12_HALF_TRAVEL_RAD,
                    AX12_HALF_TRAVEL_RAD,
                )?;
            }
            in_range(
                || format!("servo.joints[{k}].max_speed_rad_s"),
                j.max_speed_rad_s,
                RAD_S_PER_SPEED_UNIT,
                f64::from(MAX_SPEED_UNITS) * RAD_S_PER_SPEED_UNIT,
            )?;
        }
        in_range(
            || "servo.params.speed_scale".into(),
            self.params.speed_scale,
            0.0,
            100.0,
        )?;
        if self.params.min_speed_units == 0 || self.params.min_speed_units > MAX_SPEED_UNITS {
            return Err(Error::OutOfRange {
                field: "servo.params.min_speed_units".into(),
                value: f64::from(self.params.min_speed_units),
                min: 1.0,
                max: f64::from(MAX_SPEED_UNITS),
            });
        }
        Ok(())
    }

    /// Joint `k`'s angle [rad] and speed [rad/s] → goal position and moving speed, clamped.
    /// Non-finite inputs give the centre of the limits at the slowest speed, reported as
    /// clamped (the controller never produces them).
    pub fn encode(&self, k: usize, angle_rad: f64, speed_rad_s: f64) -> (ServoGoal, ServoClamp) {
        let j = &self.joints[k % NUM_JOINTS];
        let [lo, hi] = j.limits_rad;
        let mut clamp = ServoClamp::default();
        let angle = if angle_rad.is_finite() {
            if angle_rad < lo || angle_rad > hi {
                clamp.position = true;
            }
            angle_rad.clamp(lo, hi)
        } else {
            clamp.position = true;
            0.5 * (lo + hi)
        };
        let ticks = f64::from(CENTER_TICK) + (j.sign * angle + j.offset_rad) / RAD_PER_TICK;
        let ticks = ticks.round();
        let position = if ticks < 0.0 {
            clamp.position = true;
            0
        } else if ticks > f64::from(MAX_TICK) {
            clamp.position = true;
            MAX_TICK
        } else {
            ticks as u16
        };
        let max_units = (j.max_speed_rad_s / RAD_S_PER_SPEED_UNIT).floor();
        let want = if speed_rad_s.is_finite() {
            (self.params.speed_scale * speed_rad_s.abs() / RAD_S_PER_SPEED_UNIT).ceil()
        } else {
            clamp.speed = true;
            f64::from(self.params.min_speed_units)
        };
        let speed = if want > max_units {
            clamp.speed = true;
            max_units as u16
        } else {
            want.max(f64::from(self.params.min_speed_units)) as u16
        };
        (ServoGoal { position, speed }, clamp)
    }

    /// Goal or present position [ticks] → joint angle [rad].
    pub fn angle_from_ticks(&self, k: usize, ticks: u16) -> f64 {
        let j = &self.joints[k % NUM_JOINTS];
        let servo = (f64::from(ticks) - f64::from(CENTER_TICK)) * RAD_PER_TICK;
        (servo - j.offset_rad) / j.sign
    }

    /// Present speed register (0–2047, bit 10 = clockwise) → joint speed [rad/s].
    /// Counter-clockwise is the direction of increasing ticks.
    pub fn speed_from_present(&self, k: usize, raw: u16) -> f64 {
        let j = &self.joints[k % NUM_JOINTS];
        let magnitude = f64::from(raw & 0x3FF) * RAD_S_PER_SPEED_UNIT;
        let servo = if raw & 0x400 != 0 {
            -magnitude
        } else {
            magnitude
        };
        servo * j.sign
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn map() -> ServoMap {
        ServoMap::for_geometry(&RobotGeometry::paper())
    }

    #[test]
    fn centre_and_ends_of_travel() {
        let mut m = map();
        m.joints[0].limits_rad = [-AX12_HALF_TRAVEL_RAD, AX12_HALF_TRAVEL_RAD];
        assert_eq!(m.encode(0, 0.0, 1.0).0.position, 512);
        assert_eq!(m.encode(0, -AX12_HALF_TRAVEL_RAD, 1.0).0.position, 0);
        // +150° is 512 ticks above centre: clamped to 1023.
        let (g, c) = m.encode(0, AX12_HALF_TRAVEL_RAD, 1.0);
        assert_eq!(g.position, 1023);
        assert!(c.position);
        // One tick is 300°/1024.
        assert_eq!(m.encode(0, RAD_PER_TICK, 1.0).0.position, 513);
        assert_eq!(m.encode(0, 0.49 * RAD_PER_TICK, 1.0).0.position, 512);
    }

    #[test]
    fn sign_and_offset_round_trip() {
        let mut m = map();
        m.joints[4].sign = -1.0;
        m.joints[4].offset_rad = 0.2;
        m.validate().unwrap();
        for t in [300u16, 512, 700] {
            let a = m.angle_from_ticks(4, t);
            assert_eq!(m.encode(4, a, 0.5).0.position, t);
        }
        // Joint +0.1 rad with sign −1 and offset 0.2 → servo +0.1 rad.
        let want = (512.0 + 0.1 / RAD_PER_TICK).round() as u16;
        assert_eq!(m.encode(4, 0.1, 0.0).0.position, want);
    }

    #[test]
    fn speed_is_never_zero_and_is_clamped() {
        let m = map();
        assert_eq!(m.encode(0, 0.0, 0.0).0.speed, 1);
        assert_eq!(m.encode(0, 0.0, 1e-9).0.speed, 1);
        // 1 rad/s = 86.03 units → 87.
        assert_eq!(m.encode(0, 0.0, 1.0).0.speed, 87);
        assert_eq!(m.encode(0, 0.0, -1.0).0.speed, 87);
        let (g, c) = m.encode(0, 0.0, 100.0);
        assert_eq!(
            g.speed,
            (NO_LOAD_SPEED_RAD_S / RAD_S_PER_SPEED_UNIT).floor() as u16
        );
        assert!(c.speed);
        let (g, c) = m.encode(0, f64::NAN, f64::INFINITY);
        assert!(c.position && c.speed);
        assert_eq!(g.speed, 1);
    }

    #[test]
    fn limits_are_enforced_before_encoding() {
        let m = map();
        let [lo, hi] = m.joints[2].limits_rad;
        let (g, c) = m.encode(2, hi + 1.0, 0.1);
        assert!(c.position);
        assert_eq!(g, m.encode(2, hi, 0.1).0);
        let (g, c) = m.encode(2, lo - 1.0, 0.1);
        assert!(c.position);
        assert_eq!(g, m.encode(2, lo, 0.1).0);
    }

    #[test]
    fn present_speed_decoding() {
        let m = map();
        assert!((m.speed_from_present(0, 100) - 100.0 * RAD_S_PER_SPEED_UNIT).abs() < 1e-15);
        assert!((m.speed_from_present(0, 1024 + 100) + 100.0 * RAD_S_PER_SPEED_UNIT).abs() < 1e-15);
    }

    #[test]
    fn bad_maps_are_rejected() {
        let mut m = map();
        m.joints[3].id = 1;
        assert!(m
            .validate()
            .unwrap_err()
            .to_string()
            .contains("joints[3].id"));
        let mut m = map();
        m.joints[0].sign = 0.5;
        assert!(m.validate().unwrap_err().to_string().contains("sign"));
        let mut m = map();
        m.joints[0].offset_rad = 2.0;
        m.joints[0].limits_rad = [-1.0, 1.0];
        assert!(m
            .validate()
            .unwrap_err()
            .to_string()
            .contains("max limit as servo angle"));
        let mut m = map();
        m.params.min_speed_units = 0;
        assert!(m.validate().is_err());
        map().validate().unwrap();
    }
}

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

    /// Advances by `dt` [s] towards `goal` within `[cw_limit, ccw_limit]` at `moving_speed`.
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

    /// The position the servo reports [ticks].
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
    /// Servos at rest at the given joint angles [rad], with the angle limits of `servos`.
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

    /// Advances every servo by `dt` [s] towards its goal; writes the set-points as joint
    /// angles [rad] into `angles`.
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

/// What simulated servos report for joint angles [rad], velocities [rad/s] and torques
/// [N·m]: positions rounded to ticks, speeds to 0.111 rpm steps with the clockwise bit, loads
/// as the fraction of `stall_torque_nm` in 0–1023 with the clockwise bit.
pub fn readings_from_joints(
    servos: &ServoMap,
    angles: &[f64; NUM_JOINTS],
    velocities: &[f64; NUM_JOINTS],
    torques: &[f64; NUM_JOINTS],
    stall_torque_nm: f64,
) -> crate::observation::ServoReadings {
    let mut r = crate::observation::ServoReadings::default();
    let signed = |x: f64| -> u16 {
        let m = x.abs().round().min(1023.0);
        let m = if m.is_nan() { 0 } else { m as u16 };
        if x < 0.0 {
            m | 0x400
        } else {
            m
        }
    };
    for k in 0..NUM_JOINTS {
        let j = &servos.joints[k];
        let servo_angle = j.sign * angles[k] + j.offset_rad;
        let t = (f64::from(CENTER_TICK) + servo_angle / RAD_PER_TICK).round();
        r.position[k] = if t.is_nan() {
            CENTER_TICK
        } else {
            t.clamp(0.0, f64::from(MAX_TICK)) as u16
        };
        r.speed[k] = signed(j.sign * velocities[k] / RAD_S_PER_SPEED_UNIT);
        r.load[k] = signed(j.sign * torques[k] / stall_torque_nm * 1023.0);
    }
    r
}

#[cfg(test)]
mod bank_tests {
    use super::*;

    #[test]
    fn set_points_follow_goals_at_the_moving_speed_and_readings_round_trip() {
        let g = RobotGeometry::paper();
        let m = ServoMap::for_geometry(&g);
        let mut bank = ServoBank::new(&m, &[0.0; NUM_JOINTS]);
        let mut goals = [ServoGoal {
            position: 612,
            speed: 100,
        }; NUM_JOINTS];
        goals[1].position = 412;
        let mut angles = [0.0; NUM_JOINTS];
        bank.follow(&m, &goals, 0.1, &mut angles);
        // 100 units = 1.162 rad/s: 0.1162 rad in 0.1 s, towards +100 and −100 ticks.
        let step = 100.0 * RAD_S_PER_SPEED_UNIT * 0.1;
        assert!((angles[0] - step).abs() < 1e-9);
        assert!((angles[1] + step).abs() < 1e-9);
        for _ in 0..20 {
            bank.follow(&m, &goals, 0.1, &mut angles);
        }
        assert!((angles[0] - 100.0 * RAD_PER_TICK).abs() < 1e-12);
        let r = readings_from_joints(&m, &angles, &[1.0; NUM_JOINTS], &[-0.75; NUM_JOINTS], 1.5);
        assert_eq!(r.position[0], 612);
        assert_eq!(r.speed[0], 86);
        assert_eq!(r.load[0], 512 | 0x400);
    }
}
