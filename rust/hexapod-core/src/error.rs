//! The crate's one error type.
//!
//! Every variant carries the numbers needed to debug the failure: the field that was
//! rejected, the value it had and the range it must lie in.

use thiserror::Error;

/// Everything that can go wrong in `hexapod-core`.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum Error {
    /// A number outside its allowed range (or not finite).
    #[error("{field} = {value} is out of range: allowed {min} ..= {max}")]
    OutOfRange {
        /// Name of the field, e.g. `command.step_size_m[2]`.
        field: String,
        /// The rejected value.
        value: f64,
        /// Smallest allowed value.
        min: f64,
        /// Largest allowed value.
        max: f64,
    },
    /// A posture that puts a leg's stride beyond its reach.
    #[error("{field} = {value} puts leg {leg}'s stride out of reach: allowed {min} ..= {max} with the rest of the command")]
    OutOfReach {
        /// Name of the field, e.g. `command.posture.foot_radial_m[2]`.
        field: String,
        /// The rejected value.
        value: f64,
        /// Smallest value the leg could reach with (NaN: none).
        min: f64,
        /// Largest value the leg could reach with (NaN: none).
        max: f64,
        /// The leg's name.
        leg: &'static str,
    },
    /// A number that must be finite was NaN or infinite.
    #[error("{field} = {value} is not finite")]
    NotFinite {
        /// Name of the field.
        field: String,
        /// The rejected value.
        value: f64,
    },
    /// A gait name that is not one of the built-in gaits.
    #[error("unknown gait {name:?}: expected one of wave, tetrapod, rice, tripod, or four_leg:A,B with two different parked legs (LF, LM, LR, RR, RM, RF or 0-5)")]
    UnknownGait {
        /// The name that was given.
        name: String,
    },
    /// A user-defined gait that cannot be walked.
    #[error("invalid gait: {reason}")]
    InvalidGait {
        /// Why the gait was rejected.
        reason: String,
    },
    /// A name of an option (variant, profile, ...) that is not known.
    #[error("unknown {what} {name:?}: expected one of {allowed}")]
    UnknownName {
        /// What kind of name it was, e.g. `cpg variant`.
        what: &'static str,
        /// The name that was given.
        name: String,
        /// The allowed names, comma separated.
        allowed: &'static str,
    },
    /// A configuration that is well-formed but inconsistent.
    #[error("invalid configuration: {field}: {reason}")]
    InvalidConfig {
        /// The offending field.
        field: String,
        /// What is wrong with it.
        reason: String,
    },
    /// TOML that does not parse or does not match the schema.
    #[error("malformed TOML: {0}")]
    Toml(String),
    /// An error of one robot of a batch.
    #[error("env {index}: {source}")]
    InEnv {
        /// The robot's index in the batch.
        index: usize,
        /// What went wrong there.
        source: Box<Error>,
    },
    /// An error of one controller of a [`crate::controller::BatchController`].
    #[error("controller {index}: {source}")]
    InController {
        /// The controller's index in the batch.
        index: usize,
        /// What went wrong there.
        source: Box<Error>,
    },
    /// A file that could not be read.
    #[error("cannot read {path}: {reason}")]
    Io {
        /// The path that was given.
        path: String,
        /// The operating system's message.
        reason: String,
    },
}

/// Result with the crate's [`Error`](enum@Error).
pub type Result<T> = std::result::Result<T, Error>;

/// Rejects a non-finite value.
pub(crate) fn finite(field: impl FnOnce() -> String, value: f64) -> Result<f64> {
    if value.is_finite() {
        Ok(value)
    } else {
        Err(Error::NotFinite {
            field: field(),
            value,
        })
    }
}

/// Rejects a value outside `min ..= max`; NaN and infinities fail the comparison and are
/// reported with the range too.
pub(crate) fn in_range(
    field: impl FnOnce() -> String,
    value: f64,
    min: f64,
    max: f64,
) -> Result<f64> {
    if value >= min && value <= max {
        Ok(value)
    } else {
        Err(Error::OutOfRange {
            field: field(),
            value,
            min,
            max,
        })
    }
}
