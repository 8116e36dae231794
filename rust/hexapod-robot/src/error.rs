//! The crate's one error type.

use crate::fault::{joint_label, Fault};
use dynamixel::Error as BusError;
use std::path::PathBuf;

/// Most characters of one line of a parse error shown (the TOML parser quotes the
/// offending line, which a hostile file can make megabytes long).
const ERROR_LINE_CHARS: usize = 160;

/// `message` with every line cut to [`ERROR_LINE_CHARS`] characters.
fn bounded(message: &str) -> String {
    message
        .lines()
        .map(|l| match l.char_indices().nth(ERROR_LINE_CHARS) {
            Some((i, _)) => format!("{}…", &l[..i]),
            None => l.to_string(),
        })
        .collect::<Vec<_>>()
        .join("\n")
}

/// Everything that can go wrong in the robot runtime, its config and its tools. Every
/// message names the field or the servo, the value and what was allowed.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// A field outside its range: of the config (`context` `config`) or of the system
    /// identification's excitation (`sysid`).
    #[error("{context}: {field} = {value} is out of range: allowed {min} ..= {max}")]
    OutOfRange {
        /// Whose field: `config` or `sysid`.
        context: &'static str,
        /// The field, as written in the TOML or on the command line.
        field: String,
        /// The rejected value.
        value: f64,
        /// Smallest allowed value.
        min: f64,
        /// Largest allowed value.
        max: f64,
    },
    /// An excitation without a leg to excite.
    #[error("sysid: legs is empty")]
    NoLegs,
    /// A baud rate the AX-12A does not support.
    #[error("config: baud = {baud} is not an AX-12A baud rate: allowed {allowed:?}")]
    ConfigBaud {
        /// The rejected baud rate.
        baud: u32,
        /// The AX-12A's baud rates.
        allowed: &'static [u32],
    },
    /// An array of the config with more or fewer values than its field holds.
    #[error("config: {field} has {given} values, expected {expected}")]
    ConfigLength {
        /// The field, as written in the TOML.
        field: String,
        /// Values given.
        given: usize,
        /// Values the field holds.
        expected: usize,
    },
    /// Text that is not TOML of the config (an unknown key, a wrong type): the parser's
    /// message.
    #[error("{0}")]
    ConfigSyntax(String),
    /// A part of the config the locomotion core refuses (geometry, servo map, controller,
    /// pipeline spec); `part` is empty or names the part (`controller: `).
    #[error("config: {part}{source}")]
    ConfigCore {
        /// The part, with its separator, or empty.
        part: &'static str,
        /// What the core refused.
        source: hexapod_core::Error,
    },
    /// The config file cannot be read.
    #[error("config: cannot read {}: {source}", path.display())]
    ConfigRead {
        /// The file.
        path: PathBuf,
        /// Why.
        source: std::io::Error,
    },
    /// The config file is refused; the message's lines are cut to 160 characters.
    #[error("config {}: {}", path.display(), bounded(&source.to_string()))]
    ConfigFile {
        /// The file.
        path: PathBuf,
        /// Why.
        source: Box<Error>,
    },
    /// A config that cannot be written as TOML.
    #[error("config: {0}")]
    ConfigWrite(#[from] toml::ser::Error),
    /// Every servo stopped answering at once and none answered again within the config's
    /// `bus_stall_grace_s` (`runtime::stall`): `hexapod` exits with code 4, as for a lost bus.
    #[error(
        "bus stalled: no servo answered for {seconds:.2} s, longer than bus_stall_grace_s = \
         {grace_s} s; the servos hold their last goal"
    )]
    BusStall {
        /// How long nothing answered \[s].
        seconds: f64,
        /// The config's `bus_stall_grace_s` \[s].
        grace_s: f64,
    },
    /// The serial port cannot be opened.
    #[error("cannot open {port}: {source}")]
    Port {
        /// The port.
        port: String,
        /// Why.
        source: BusError,
    },
    /// A servo whose position cannot be read, before the start or during a calibration.
    #[error(
        "{}cannot read the position of servo {id} ({}): {source}",
        if *start { "start refused: " } else { "" },
        joint_label(*joint)
    )]
    Unreadable {
        /// Servo id.
        id: u8,
        /// Joint index.
        joint: usize,
        /// Before the start (which it refuses) rather than during a calibration.
        start: bool,
        /// The bus's error.
        source: BusError,
    },
    /// More than one servo answers one id, so their replies collide (a servo reset to id 1
    /// by a brown-out, or two servos given one id): found by a scan or before the start.
    #[error(
        "{}ID collision at id {id}: more than one servo answers it and their replies collide \
         (a servo reset to id 1 by a brown-out, or two servos given one id); connect the \
         servos one at a time and give each its own id",
        if *start { "start refused: " } else { "" }
    )]
    IdCollision {
        /// The id.
        id: u8,
        /// Before the start (which it refuses) rather than in a scan.
        start: bool,
    },
    /// Servos that do not answer a scan.
    #[error("{count} servo(s) missing")]
    MissingServos {
        /// How many of the config's ids did not answer.
        count: usize,
    },
    /// A servo reported a fault before the start: nothing moved.
    #[error("start refused: {0}")]
    StartFault(Fault),
    /// The bus, before the loop could start or while it could not continue.
    #[error("bus: {0}")]
    Bus(#[from] BusError),
    /// The locomotion core refused a command or a tick.
    #[error("{0}")]
    Core(#[from] hexapod_core::Error),
    /// The telemetry log cannot be written.
    #[error("telemetry log: {0}")]
    Log(std::io::Error),
    /// Calibration: a servo that did not turn between the poses.
    #[error(
        "servo {id} ({}) does not move: it turned {turned_deg:.1}° for a {expected_deg:.1}° \
         change of the joint (a stripped gear, a slipped horn, or another servo there); \
         nothing written",
        joint_label(*joint)
    )]
    DoesNotMove {
        /// Joint index.
        joint: usize,
        /// Servo id.
        id: u8,
        /// Its turn \[degrees].
        turned_deg: f64,
        /// The joint's change \[degrees].
        expected_deg: f64,
    },
    /// Calibration: a servo that turned against the config's sign.
    #[error(
        "servo {id} ({}) moves the wrong way: it turned {turned_deg:.1}° for a \
         {expected_deg:.1}° change of the joint, against the config's sign {sign:+}; \
         fix its sign in the config or its mounting; nothing written",
        joint_label(*joint)
    )]
    WrongWay {
        /// Joint index.
        joint: usize,
        /// Servo id.
        id: u8,
        /// The config's sign.
        sign: f64,
        /// Its turn \[degrees].
        turned_deg: f64,
        /// The joint's change \[degrees].
        expected_deg: f64,
    },
    /// Calibration: a servo that turned far more than the joint should have.
    #[error(
        "servo {id} ({}) turned {turned_deg:.1}° for a {expected_deg:.1}° change of \
         the joint: the leg was not held in the poses; nothing written",
        joint_label(*joint)
    )]
    TooFar {
        /// Joint index.
        joint: usize,
        /// Servo id.
        id: u8,
        /// Its turn \[degrees].
        turned_deg: f64,
        /// The joint's change \[degrees].
        expected_deg: f64,
    },
    /// Calibration: the person ended the input before the procedure was done.
    #[error("input ended: calibration aborted, nothing written")]
    CalibrationAborted,
    /// Calibration: offsets the servo map refuses.
    #[error("the offsets found: {0}")]
    Offsets(hexapod_core::Error),
    /// Calibration: stopped by another error.
    #[error("{0}; nothing written")]
    CalibrationStopped(Box<Error>),
    /// A policy file without the pipeline spec it was trained with.
    #[error(
        "the policy file (format hexapod-policy version {version}) carries no pipeline_spec: \
         it was exported by an older train.export; export it again (python -m train.export)"
    )]
    PolicyWithoutSpec {
        /// The file's format version.
        version: String,
    },
    /// A policy file whose pipeline spec the core refuses.
    #[error("policy pipeline_spec: {0}")]
    PolicySpec(hexapod_core::Error),
    /// A policy trained with a pipeline other than the config's.
    #[error(
        "the policy was trained with another pipeline than the config's: {difference} (policy \
         against config; set it in the config's [controller] or [action])"
    )]
    PipelineDiffers {
        /// The first field that differs, with both values.
        difference: String,
    },
    /// A policy that needs what the robot lacks.
    #[error("the policy was trained with {flag} = true: the robot runtime has no IMU driver")]
    PolicyNeeds {
        /// The pipeline spec's field.
        flag: &'static str,
    },
    /// A policy trained at another control period than the config's loop rate.
    #[error(
        "the policy was trained at timings.control_dt_s = {trained}; set loop_hz = 1 / \
         control_dt_s in the config (now {loop_hz} Hz)"
    )]
    ControlDt {
        /// The policy's control period \[s].
        trained: f64,
        /// The config's loop rate \[Hz].
        loop_hz: f64,
    },
    /// A policy whose input is not the robot's observation.
    #[error(
        "the policy takes {policy} observations; the robot provides {robot} (servos, CPG, \
         command, task)"
    )]
    ObservationSize {
        /// The policy's input size.
        policy: usize,
        /// The robot's observation size.
        robot: usize,
    },
    /// A policy whose output is not its action table's.
    #[error("the policy returns {policy} actions; its action_mode needs {spec}")]
    ActionSize {
        /// The policy's output size.
        policy: usize,
        /// The action table's size.
        spec: usize,
    },
    /// A stdin line: a token that is not `key=value`.
    #[error("{token:?}: expected key=value (or `stop`)")]
    LineToken {
        /// The token.
        token: String,
    },
    /// A stdin line: a key that is not a command's.
    #[error(
        "unknown key {key:?}: expected gait, step_size, step_height, direction, direction_deg, \
         turn, frequency, body_height, body_shift, foot_radial, foot_tangential, vx, vy, yaw"
    )]
    LineKey {
        /// The key.
        key: String,
    },
    /// A stdin line: a value that is not a finite number.
    #[error("{key} = {value:?} is not a finite number")]
    LineNumber {
        /// The key.
        key: String,
        /// The value as written.
        value: String,
    },
    /// A stdin line: a key with the wrong number of values.
    #[error("{key} has {given} values: give {expected}")]
    LineValues {
        /// The key.
        key: String,
        /// Values given.
        given: usize,
        /// How many it takes.
        expected: &'static str,
    },
    /// A command-line value or another input, named by `name`.
    #[error("{name}: {reason}")]
    Input {
        /// The flag, file or entry.
        name: String,
        /// Why it is refused.
        reason: String,
    },
}

impl Error {
    /// `reason` refused as the value of `name` (a flag, a file, a script entry).
    pub fn input(name: impl Into<String>, reason: impl std::fmt::Display) -> Self {
        Error::Input {
            name: name.into(),
            reason: reason.to_string(),
        }
    }
}

/// The crate's result type.
pub type Result<T, E = Error> = std::result::Result<T, E>;
