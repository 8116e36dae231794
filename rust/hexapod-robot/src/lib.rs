//! The robot runtime of the `hexapod` binary, as a library: the Python bindings
//! (`hexapod_env.RealHexapodEnv`) drive the robot through the same code.
//!
//! - [`config`]: the robot config (TOML);
//! - [`calibrate`]: mounting offsets and sign check (`hexapod calibrate`);
//! - [`cycle`]: what one cycle sees and produces (command sources, phases, reads, statistics);
//! - [`runtime`]: the fixed-rate loop, start/stop sequences, watchdog, faults;
//! - [`source`]: command sources (flags, stdin lines, scripts);
//! - [`replay`]: a policy as a command source;
//! - [`excitation`]: the excitation of `hexapod sysid`;
//! - [`log`]: the telemetry log;
//! - [`fault`]: servo faults ([`fault::FaultKind`]: the reading and the limit);
//! - [`error`]: the crate's one error type.

pub use error::{Error, Result};
pub use fault::{Fault, FaultKind};

pub mod calibrate;
pub mod config;
pub mod cycle;
pub mod error;
pub mod excitation;
pub mod fault;
pub mod log;
pub mod replay;
pub mod runtime;
pub mod source;
