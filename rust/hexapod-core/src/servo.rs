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
//!
//! The AX-12A's own units, encodings and motion model are the `ax12` crate's; this module
//! adds what depends on the robot: the joint order, the mounting signs and offsets, the
//! joint limits.
//!
//! - [`map`]: the servo map and the angle/speed encoding;
//! - [`bank`]: the simulated servos ([`ServoBank`]);
//! - [`sensors`]: what simulated servos report ([`readings_from_joints`], [`ServoReadings`]);
//! - [`sim`]: the simulated servo's physics ([`SimServoParams`], [`SetpointFilter`]).

pub mod bank;
pub mod map;
pub mod sensors;
pub mod sim;

pub use bank::ServoBank;
pub use map::{JointServo, ServoClamp, ServoGoal, ServoMap, ServoParams};
pub use sensors::{readings_from_joints, ServoReadings};
pub use sim::{SetpointFilter, SimServoField, SimServoParams, SIM_SERVO_FIELDS};
