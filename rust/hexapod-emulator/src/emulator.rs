//! An emulated bus of AX-12A servos: full control tables with their defaults, the
//! Protocol 1.0 instructions as the manual describes them, servo motion, and fault
//! injection. Transport-free: [`Emulator::receive`] takes bytes and returns the replies to
//! send; [`crate::pty`] puts it on a pseudo-terminal.
//!
//! Two motion models: by default the servos move with `ax12::Ax12Motion`
//! (the model the MuJoCo environment uses for its set-points); with a ground truth
//! ([`Emulator::with_truth`], `hexapod emulate --truth FILE`) they are the physical model of
//! [`crate::truth`], which shares no code with the simulation's servos.

mod bus;
mod faults;
mod instructions;
mod servo;
#[cfg(test)]
mod tests;
#[cfg(test)]
mod thermal_tests;
mod update;

pub use bus::Emulator;
pub use faults::{
    BrownOut, BusStall, Faults, HotServo, ResetCause, ResetRecord, ServoMute, ServoReset,
};
pub use instructions::{Event, Reply};
pub use servo::Servo;
