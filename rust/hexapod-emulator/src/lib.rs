//! # hexapod-emulator
//!
//! The robot on the other side of the bus, so that the driver, the runtime and the Python
//! tooling are tested without hardware: an emulated bus of 18 AX-12A servos ([`emulator`])
//! that answers Dynamixel Protocol 1.0 on a pseudo-terminal ([`pty`]), whose servos move
//! either with the simulation's motion model (`ax12::Ax12Motion`) or with an independent
//! physical ground truth of a servo driving a leg joint ([`truth`]).
//!
//! It depends on the driver only for the packet format and the control table, and on the
//! locomotion core for the leg geometry the ground truth carries. Its errors are the
//! driver's (`dynamixel::Error`): what a client of a serial bus sees.

pub mod emulator;
pub mod pty;
pub mod truth;
