//! # dynamixel
//!
//! Dynamixel Protocol 1.0 for the AX-12A: instruction and status packets as pure functions
//! ([`protocol`]), a streaming parser that resynchronises after garbage ([`parser`]), the
//! AX-12A control table as data with unit conversions ([`ax12`]), a bus over any serial port
//! with reply timeouts, bounded retries and the status-return-level setting ([`bus`]), a
//! round-robin telemetry scheduler ([`telemetry`]), and an emulated bus of AX-12A servos
//! ([`emulator`], on a pseudo-terminal with [`pty`]) whose servos move either with the
//! simulation's motion model or with an independent ground truth ([`truth`]).
//!
//! AX-12A firmware has no Sync Read and no Bulk Read: reads are per servo.

pub mod ax12;
pub mod bus;
pub mod emulator;
pub mod error;
pub mod parser;
pub mod protocol;
pub mod pty;
pub mod telemetry;
pub mod truth;

pub use error::{Error, Result, StatusError};
