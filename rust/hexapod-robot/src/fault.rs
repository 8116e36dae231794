//! Servo faults: which servo, what it reported, against which limit.

use dynamixel::StatusError;
use hexapod_core::{JOINTS_PER_LEG, JOINT_NAMES, LEG_NAMES};

/// A servo fault: the joint, the servo's id and what it reported.
#[derive(Debug, Clone, PartialEq)]
pub struct Fault {
    /// Joint index `3 · leg + joint`.
    pub joint: usize,
    /// Servo id.
    pub id: u8,
    /// What the servo reported.
    pub kind: FaultKind,
}

/// What a faulty servo reported.
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub enum FaultKind {
    /// Present temperature above the config's `max_temperature_c`.
    Temperature {
        /// The reading [°C].
        celsius: f64,
        /// The limit [°C].
        max_celsius: f64,
    },
    /// Present voltage outside the config's `voltage_range_v`.
    Voltage {
        /// The reading \[V].
        volts: f64,
        /// The range's lower end \[V].
        min_volts: f64,
        /// The range's upper end \[V].
        max_volts: f64,
    },
    /// Alarm bits of a status packet: overload, overheating or input voltage (the bits the
    /// firmware sets on its own; the others answer a bad instruction).
    Status(StatusError),
    /// No reply to `reads` reads in a row, at least the config's `max_missed_replies`.
    NoReply {
        /// Reads missed in a row.
        reads: u32,
        /// The config's `max_missed_replies`.
        max_reads: u32,
    },
    /// Torque Enable read 0 without an alarm while the runtime had the torque on: the
    /// servo has reset (a supply dip returns its RAM registers to their defaults), or, with
    /// `on_servo_reset = "reinit"`, one whose re-initialisation failed.
    Reset,
    /// More than one servo answers this id: every reply is garbled (a servo reset to id 1
    /// by a brown-out, or two servos given one id). Found behind a servo that stopped
    /// answering; no re-initialisation can tell the two apart.
    IdCollision {
        /// The servo that fell silent (likely the one that took this id), if another.
        silent_id: Option<u8>,
    },
}

impl FaultKind {
    /// A short name: `temperature`, `voltage`, `status`, `no_reply`, `reset` or
    /// `id_collision`.
    pub fn name(&self) -> &'static str {
        match self {
            FaultKind::Temperature { .. } => "temperature",
            FaultKind::Voltage { .. } => "voltage",
            FaultKind::Status(_) => "status",
            FaultKind::NoReply { .. } => "no_reply",
            FaultKind::Reset => "reset",
            FaultKind::IdCollision { .. } => "id_collision",
        }
    }

    /// An overload shutdown: the one fault the runtime recovers from (e-manual: write the
    /// torque limit back and enable the torque).
    pub fn is_overload(&self) -> bool {
        matches!(self, FaultKind::Status(s) if s.0 & StatusError::OVERLOAD != 0)
    }
}

impl std::fmt::Display for FaultKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            FaultKind::Temperature {
                celsius,
                max_celsius,
            } => write!(f, "temperature {celsius} °C above {max_celsius} °C"),
            FaultKind::Voltage {
                volts,
                min_volts,
                max_volts,
            } => write!(f, "voltage {volts} V outside {min_volts} ..= {max_volts} V"),
            FaultKind::Status(s) => write!(f, "{s}"),
            FaultKind::NoReply { reads, .. } => write!(f, "no reply to {reads} reads in a row"),
            FaultKind::Reset => write!(
                f,
                "reset: its torque is off without an alarm (a supply dip resets the RAM registers)"
            ),
            FaultKind::IdCollision { silent_id } => {
                write!(
                    f,
                    "ID collision: more than one servo answers this id and their replies collide"
                )?;
                match silent_id {
                    Some(s) => write!(f, " (servo {s} fell silent: reset to this id?)"),
                    None => Ok(()),
                }
            }
        }
    }
}

/// `LF coxa`: the leg and joint names of joint index `k`.
pub fn joint_label(k: usize) -> String {
    format!(
        "{} {}",
        LEG_NAMES[(k / JOINTS_PER_LEG) % LEG_NAMES.len()],
        JOINT_NAMES[k % JOINTS_PER_LEG]
    )
}

impl std::fmt::Display for Fault {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "servo {} ({}): {}",
            self.id,
            joint_label(self.joint),
            self.kind
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn kinds_name_the_reading_and_only_an_overload_is_recovered() {
        let f = Fault {
            joint: 7,
            id: 8,
            kind: FaultKind::Temperature {
                celsius: 75.0,
                max_celsius: 70.0,
            },
        };
        assert_eq!(
            f.to_string(),
            "servo 8 (LR femur): temperature 75 °C above 70 °C"
        );
        assert!(!f.kind.is_overload());
        let overload = FaultKind::Status(StatusError(StatusError::OVERLOAD));
        assert!(overload.is_overload());
        assert_eq!(overload.name(), "status");
        assert!(!FaultKind::Status(StatusError(StatusError::OVERHEATING)).is_overload());
        assert_eq!(
            FaultKind::NoReply {
                reads: 5,
                max_reads: 5
            }
            .to_string(),
            "no reply to 5 reads in a row"
        );
    }

    #[test]
    fn a_reset_and_an_id_collision_are_named_and_not_recovered_as_an_overload() {
        let f = Fault {
            joint: 7,
            id: 8,
            kind: FaultKind::Reset,
        };
        assert_eq!(f.kind.name(), "reset");
        assert_eq!(
            f.to_string(),
            "servo 8 (LR femur): reset: its torque is off without an alarm (a supply dip \
             resets the RAM registers)"
        );
        assert!(!f.kind.is_overload());
        let c = Fault {
            joint: 0,
            id: 1,
            kind: FaultKind::IdCollision { silent_id: Some(8) },
        };
        assert_eq!(c.kind.name(), "id_collision");
        assert_eq!(
            c.to_string(),
            "servo 1 (LF coxa): ID collision: more than one servo answers this id and their \
             replies collide (servo 8 fell silent: reset to this id?)"
        );
        assert!(!c.kind.is_overload());
        let alone = FaultKind::IdCollision { silent_id: None }.to_string();
        assert!(alone.ends_with("their replies collide"), "{alone}");
    }
}
