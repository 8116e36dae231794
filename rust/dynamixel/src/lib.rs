//! # dynamixel
//!
//! Dynamixel Protocol 1.0 for the AX-12A: instruction and status packets as pure functions
//! ([`protocol`]), a streaming parser that resynchronises after garbage ([`parser`]), the
//! AX-12A control table as data ([`control_table`]), a bus over any serial port with reply
//! timeouts, bounded retries and the status-return-level setting ([`bus`]), and a
//! round-robin telemetry scheduler ([`telemetry`]).
//!
//! The servo's units and encodings are the `ax12` crate's. This crate knows nothing of legs
//! or of the locomotion core; the emulated robot on the other side of the bus is the
//! `hexapod-emulator` crate.
//!
//! AX-12A firmware has no Sync Read and no Bulk Read: reads are per servo.

pub mod bus;
pub mod control_table;
pub mod error;
pub mod parser;
pub mod protocol;
pub mod telemetry;

pub use error::{Error, Result, StatusError};
