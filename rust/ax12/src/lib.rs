//! The Dynamixel AX-12A servo in one place, shared by the locomotion core (`hexapod-core`:
//! servo commands, simulated servos, observations), the bus driver (`dynamixel`) and the
//! emulated robot (`hexapod-emulator`).
//!
//! Source: ROBOTIS e-manual, AX-12/AX-12A (control table and specifications). Positions
//! are 0–1023 ticks over 300°, 512 at the centre; moving and present speeds are in units of
//! 0.111 rpm, where a moving speed of **0 means "no speed control, full speed"**; present
//! speed and present load read 0–2047: bits 0–9 the magnitude, bit 10 set for clockwise.
//!
//! - [`units`]: the constants and the conversions between register values and SI units;
//! - [`motion`]: how this project models the servo's motion towards its goal;
//! - [`power`]: the electrical power it draws for a torque and a speed;
//! - [`readings`]: what a bank of servos reports.
//!
//! This crate depends on nothing and knows nothing of legs: the joint order, the mounting
//! signs and offsets are the locomotion core's (`hexapod_core::servo`).

pub mod motion;
pub mod power;
pub mod readings;
pub mod units;

pub use motion::{moving_speed_ticks_per_s, Ax12Motion};
pub use power::{electrical_power_of_drive_w, electrical_power_w};
pub use readings::ServoReadings;
pub use units::*;
