//! The servo map: each joint's bus id, mounting sign and offset, limits, and the encoding of
//! joint angles and speeds into goal positions and moving speeds (and back).

use crate::error::{in_range, Error, Result};
use crate::kinematics::RobotGeometry;
use crate::{JOINTS_PER_LEG, NUM_JOINTS};
use ax12::{
    speed_to_rad_s, ticks_to_rad, CENTER_TICK, HALF_TRAVEL_RAD, MAX_ID, MAX_SPEED_UNITS, MAX_TICK,
    NO_LOAD_SPEED_RAD_S, RAD_PER_TICK, RAD_S_PER_SPEED_UNIT,
};
use core::f64::consts::PI;
use serde::{Deserialize, Serialize};

/// One joint's servo: bus id, mounting sign and offset, limits.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct JointServo {
    /// Dynamixel id (0–253).
    pub id: u8,
    /// +1 if the servo turns with the joint angle, −1 if against it.
    pub sign: f64,
    /// Servo angle at joint angle 0, from the servo's centre \[rad].
    pub offset_rad: f64,
    /// Joint angle limits \[rad]: `[min, max]`.
    pub limits_rad: [f64; 2],
    /// Largest moving speed sent to this joint [rad/s].
    pub max_speed_rad_s: f64,
}

/// The smallest `speed_scale` accepted: at 0 every moving speed sent would be the floor
/// `min_speed_units`, whatever the motion.
pub const MIN_SPEED_SCALE: f64 = 0.01;

/// Parameters of the speed encoding.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ServoParams {
    /// Moving speed sent = `speed_scale · |joint speed|` (1 = arrive exactly at the next tick).
    pub speed_scale: f64,
    /// Smallest moving speed sent \[units]; never 0 (0 means full speed).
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
            if j.id > MAX_ID {
                return Err(Error::OutOfRange {
                    field: format!("servo.joints[{k}].id"),
                    value: f64::from(j.id),
                    min: 0.0,
                    max: f64::from(MAX_ID),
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
                -HALF_TRAVEL_RAD,
                HALF_TRAVEL_RAD,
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
                    -HALF_TRAVEL_RAD,
                    HALF_TRAVEL_RAD,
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
            MIN_SPEED_SCALE,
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

    /// Joint `k`'s angle \[rad] and speed [rad/s] → goal position and moving speed, clamped.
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

    /// Goal or present position \[ticks] → joint angle \[rad].
    pub fn angle_from_ticks(&self, k: usize, ticks: u16) -> f64 {
        let j = &self.joints[k % NUM_JOINTS];
        (ticks_to_rad(ticks) - j.offset_rad) / j.sign
    }

    /// Present speed register (0–2047, bit 10 = clockwise) → joint speed [rad/s].
    /// Counter-clockwise is the direction of increasing ticks.
    pub fn speed_from_present(&self, k: usize, raw: u16) -> f64 {
        let j = &self.joints[k % NUM_JOINTS];
        speed_to_rad_s(raw) * j.sign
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
        m.joints[0].limits_rad = [-HALF_TRAVEL_RAD, HALF_TRAVEL_RAD];
        assert_eq!(m.encode(0, 0.0, 1.0).0.position, 512);
        assert_eq!(m.encode(0, -HALF_TRAVEL_RAD, 1.0).0.position, 0);
        // +150° is 512 ticks above centre: clamped to 1023.
        let (g, c) = m.encode(0, HALF_TRAVEL_RAD, 1.0);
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
        let mut m = map();
        m.params.speed_scale = 0.0;
        let e = m.validate().unwrap_err().to_string();
        assert!(
            e.contains("servo.params.speed_scale") && e.contains("0.01"),
            "{e}"
        );
        map().validate().unwrap();
    }
}
