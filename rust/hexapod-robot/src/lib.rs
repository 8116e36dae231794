//! The robot runtime of the `hexapod` binary, as a library: the Python bindings
//! (`hexapod_env.RealHexapodEnv`) drive the robot through the same code.
//!
//! - [`config`]: the robot config (TOML);
//! - [`calibrate`]: mounting offsets and sign check (`hexapod calibrate`);
//! - [`runtime`]: the fixed-rate loop, start/stop sequences, watchdog, faults;
//! - [`source`]: command sources (flags, stdin lines, scripts);
//! - [`replay`]: a policy as a command source;
//! - [`log`]: the telemetry log.

pub mod calibrate;
pub mod config;
pub mod log;
pub mod replay;
pub mod runtime;
pub mod source;
