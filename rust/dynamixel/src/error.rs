//! The crate's one error type.

use thiserror::Error;

/// Status-packet error bits of the AX-12A (Protocol 1.0).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct StatusError(pub u8);

impl StatusError {
    /// Bit 0: input voltage outside the voltage limits.
    pub const INPUT_VOLTAGE: u8 = 1 << 0;
    /// Bit 1: goal position outside the angle limits.
    pub const ANGLE_LIMIT: u8 = 1 << 1;
    /// Bit 2: temperature above the limit.
    pub const OVERHEATING: u8 = 1 << 2;
    /// Bit 3: a command out of range.
    pub const RANGE: u8 = 1 << 3;
    /// Bit 4: checksum of the instruction packet wrong.
    pub const CHECKSUM: u8 = 1 << 4;
    /// Bit 5: the load cannot be controlled with the set torque.
    pub const OVERLOAD: u8 = 1 << 5;
    /// Bit 6: undefined instruction, or ACTION without REG_WRITE.
    pub const INSTRUCTION: u8 = 1 << 6;

    /// No bit set.
    pub fn is_ok(self) -> bool {
        self.0 & 0x7F == 0
    }

    /// The names of the set bits.
    pub fn names(self) -> Vec<&'static str> {
        let names = [
            "input voltage",
            "angle limit",
            "overheating",
            "range",
            "checksum",
            "overload",
            "instruction",
        ];
        (0..7)
            .filter(|b| self.0 & (1 << b) != 0)
            .map(|b| names[b])
            .collect()
    }
}

impl std::fmt::Display for StatusError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}", self.names().join(", "))
    }
}

/// Everything that can go wrong on the bus.
#[derive(Debug, Error)]
pub enum Error {
    /// A value outside its register's range, rejected before any byte was sent.
    #[error("servo {id}: {register} = {value} is out of range: allowed {min} ..= {max}")]
    OutOfRange {
        /// Servo id.
        id: u8,
        /// Register name.
        register: &'static str,
        /// The rejected value.
        value: i64,
        /// Smallest allowed value.
        min: i64,
        /// Largest allowed value.
        max: i64,
    },
    /// A register that may not be written.
    #[error("servo {id}: {register} is read-only")]
    ReadOnly {
        /// Servo id.
        id: u8,
        /// Register name.
        register: &'static str,
    },
    /// An argument that cannot form a packet (bad id, too many parameters, ...).
    #[error("invalid packet: {0}")]
    InvalidPacket(String),
    /// The servo answered with error bits set.
    #[error("servo {id} reported: {error}")]
    Status {
        /// Servo id.
        id: u8,
        /// The error bits.
        error: StatusError,
    },
    /// No valid reply within the timeout, after every retry.
    #[error("servo {id}: no reply within {timeout_us} µs after {attempts} attempts")]
    Timeout {
        /// Servo id.
        id: u8,
        /// The reply timeout of one attempt \[µs].
        timeout_us: u64,
        /// Attempts made.
        attempts: u32,
    },
    /// A reply of the wrong shape.
    #[error("servo {id}: unexpected reply: {reason}")]
    BadReply {
        /// Servo id.
        id: u8,
        /// What was wrong.
        reason: String,
    },
    /// The serial port failed.
    #[error("serial port: {0}")]
    Port(String),
    /// An I/O error on the port or a file.
    #[error("i/o: {0}")]
    Io(#[from] std::io::Error),
}

impl From<serialport::Error> for Error {
    fn from(e: serialport::Error) -> Self {
        Error::Port(e.to_string())
    }
}

impl Error {
    /// The port itself failed (an unplugged adapter, the other side of a pseudo-terminal
    /// closed): nothing more can be sent, unlike a missing or corrupt reply.
    pub fn is_port_failure(&self) -> bool {
        matches!(self, Error::Io(_) | Error::Port(_))
    }
}

/// Result with the crate's [`Error`](enum@Error).
pub type Result<T> = std::result::Result<T, Error>;
