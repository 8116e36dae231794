//! The AX-12A control table as data; the ranges of the position, speed and torque registers
//! are the `ax12` crate's units.
//!
//! Source: ROBOTIS e-manual, AX-12/AX-12A, "Control Table"
//! (<https://emanual.robotis.com/docs/en/dxl/ax/ax-12a/#control-table>). Addresses 0–23 are
//! EEPROM, 24–49 RAM. Ranges are the writable ranges the manual gives.

use crate::error::{Error, Result};
use ax12::{
    CENTER_TICK, CLOCKWISE_BIT, MAGNITUDE_MASK, MAX_ID, MAX_MAGNITUDE, MAX_SPEED_UNITS, MAX_TICK,
};

/// Who may touch a register.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Access {
    /// Read only.
    R,
    /// Read and write.
    Rw,
}

/// One register.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Register {
    /// Name as in the manual.
    pub name: &'static str,
    /// Address.
    pub addr: u8,
    /// Size in bytes (1 or 2, little-endian).
    pub size: u8,
    /// Access.
    pub access: Access,
    /// Factory default (for read-only registers: the value a fresh emulated servo reports).
    pub default: u16,
    /// Smallest writable value.
    pub min: u16,
    /// Largest writable value.
    pub max: u16,
}

const fn reg(
    name: &'static str,
    addr: u8,
    size: u8,
    access: Access,
    default: u16,
    min: u16,
    max: u16,
) -> Register {
    Register {
        name,
        addr,
        size,
        access,
        default,
        min,
        max,
    }
}

use Access::{Rw, R};

/// Largest value of a sign-bit register (present speed, present load): 2047.
const SIGNED_MAX: u16 = CLOCKWISE_BIT | MAGNITUDE_MASK;

/// Model number register.
pub const MODEL_NUMBER: Register = reg("Model Number", 0, 2, R, 12, 0, 0xFFFF);
/// Firmware version.
pub const FIRMWARE_VERSION: Register = reg("Firmware Version", 2, 1, R, 24, 0, 255);
/// Id.
pub const ID: Register = reg("ID", 3, 1, Rw, 1, 0, MAX_ID as u16);
/// Baud rate divisor: 2 Mbps / (value + 1).
pub const BAUD_RATE: Register = reg("Baud Rate", 4, 1, Rw, 1, 0, 254);
/// Return delay: 2 µs per unit.
pub const RETURN_DELAY_TIME: Register = reg("Return Delay Time", 5, 1, Rw, 250, 0, 254);
/// Clockwise angle limit.
pub const CW_ANGLE_LIMIT: Register = reg("CW Angle Limit", 6, 2, Rw, 0, 0, MAX_TICK);
/// Counter-clockwise angle limit.
pub const CCW_ANGLE_LIMIT: Register = reg("CCW Angle Limit", 8, 2, Rw, MAX_TICK, 0, MAX_TICK);
/// Highest temperature [°C].
pub const TEMPERATURE_LIMIT: Register = reg("Temperature Limit", 11, 1, Rw, 70, 0, 150);
/// Lowest voltage [0.1 V].
pub const MIN_VOLTAGE_LIMIT: Register = reg("Min Voltage Limit", 12, 1, Rw, 60, 50, 250);
/// Highest voltage [0.1 V].
pub const MAX_VOLTAGE_LIMIT: Register = reg("Max Voltage Limit", 13, 1, Rw, 140, 50, 250);
/// Maximum torque (EEPROM; copied to Torque Limit at power-on).
pub const MAX_TORQUE: Register = reg("Max Torque", 14, 2, Rw, MAX_MAGNITUDE, 0, MAX_MAGNITUDE);
/// 0: reply to PING only, 1: also to READ, 2: to everything.
pub const STATUS_RETURN_LEVEL: Register = reg("Status Return Level", 16, 1, Rw, 2, 0, 2);
/// Error bits that light the LED.
pub const ALARM_LED: Register = reg("Alarm LED", 17, 1, Rw, 36, 0, 127);
/// Error bits that turn the torque off.
pub const SHUTDOWN: Register = reg("Shutdown", 18, 1, Rw, 36, 0, 127);
/// Torque on (1) or off (0).
pub const TORQUE_ENABLE: Register = reg("Torque Enable", 24, 1, Rw, 0, 0, 1);
/// LED.
pub const LED: Register = reg("LED", 25, 1, Rw, 0, 0, 1);
/// CW compliance margin.
pub const CW_COMPLIANCE_MARGIN: Register = reg("CW Compliance Margin", 26, 1, Rw, 1, 0, 255);
/// CCW compliance margin.
pub const CCW_COMPLIANCE_MARGIN: Register = reg("CCW Compliance Margin", 27, 1, Rw, 1, 0, 255);
/// CW compliance slope.
pub const CW_COMPLIANCE_SLOPE: Register = reg("CW Compliance Slope", 28, 1, Rw, 32, 0, 254);
/// CCW compliance slope.
pub const CCW_COMPLIANCE_SLOPE: Register = reg("CCW Compliance Slope", 29, 1, Rw, 32, 0, 254);
/// Goal position \[ticks].
pub const GOAL_POSITION: Register = reg("Goal Position", 30, 2, Rw, CENTER_TICK, 0, MAX_TICK);
/// Moving speed [0.111 rpm units; 0 = full speed].
pub const MOVING_SPEED: Register = reg("Moving Speed", 32, 2, Rw, 0, 0, MAX_SPEED_UNITS);
/// Torque limit (0 after an alarm shutdown; writing it revives the servo).
pub const TORQUE_LIMIT: Register = reg("Torque Limit", 34, 2, Rw, MAX_MAGNITUDE, 0, MAX_MAGNITUDE);
/// Present position \[ticks].
pub const PRESENT_POSITION: Register = reg("Present Position", 36, 2, R, CENTER_TICK, 0, MAX_TICK);
/// Present speed (bit 10: clockwise).
pub const PRESENT_SPEED: Register = reg("Present Speed", 38, 2, R, 0, 0, SIGNED_MAX);
/// Present load (bit 10: clockwise); inferred from the current, not measured.
pub const PRESENT_LOAD: Register = reg("Present Load", 40, 2, R, 0, 0, SIGNED_MAX);
/// Present voltage [0.1 V].
pub const PRESENT_VOLTAGE: Register = reg("Present Voltage", 42, 1, R, 120, 0, 255);
/// Present temperature [°C].
pub const PRESENT_TEMPERATURE: Register = reg("Present Temperature", 43, 1, R, 32, 0, 255);
/// An instruction was registered by REG_WRITE.
pub const REGISTERED: Register = reg("Registered", 44, 1, R, 0, 0, 1);
/// Moving towards the goal.
pub const MOVING: Register = reg("Moving", 46, 1, R, 0, 0, 1);
/// EEPROM lock.
pub const LOCK: Register = reg("Lock", 47, 1, Rw, 0, 0, 1);
/// Punch (minimum current).
pub const PUNCH: Register = reg("Punch", 48, 2, Rw, 32, 0, MAX_MAGNITUDE);

/// Every register, by address.
pub const TABLE: [Register; 32] = [
    MODEL_NUMBER,
    FIRMWARE_VERSION,
    ID,
    BAUD_RATE,
    RETURN_DELAY_TIME,
    CW_ANGLE_LIMIT,
    CCW_ANGLE_LIMIT,
    TEMPERATURE_LIMIT,
    MIN_VOLTAGE_LIMIT,
    MAX_VOLTAGE_LIMIT,
    MAX_TORQUE,
    STATUS_RETURN_LEVEL,
    ALARM_LED,
    SHUTDOWN,
    TORQUE_ENABLE,
    LED,
    CW_COMPLIANCE_MARGIN,
    CCW_COMPLIANCE_MARGIN,
    CW_COMPLIANCE_SLOPE,
    CCW_COMPLIANCE_SLOPE,
    GOAL_POSITION,
    MOVING_SPEED,
    TORQUE_LIMIT,
    PRESENT_POSITION,
    PRESENT_SPEED,
    PRESENT_LOAD,
    PRESENT_VOLTAGE,
    PRESENT_TEMPERATURE,
    REGISTERED,
    MOVING,
    LOCK,
    PUNCH,
];

/// Size of the control table in bytes (addresses 0–49).
pub const TABLE_SIZE: usize = 50;

/// The register starting at `addr`.
pub fn register_at(addr: u8) -> Option<&'static Register> {
    TABLE.iter().find(|r| r.addr == addr)
}

impl Register {
    /// Checks a value for writing to servo `id`: writable and inside the range.
    pub fn check(&self, id: u8, value: u16) -> Result<()> {
        if self.access == R {
            return Err(Error::ReadOnly {
                id,
                register: self.name,
            });
        }
        if value < self.min || value > self.max {
            return Err(Error::OutOfRange {
                id,
                register: self.name,
                value: i64::from(value),
                min: i64::from(self.min),
                max: i64::from(self.max),
            });
        }
        Ok(())
    }

    /// The value as `size` little-endian bytes.
    pub fn bytes(&self, value: u16) -> Vec<u8> {
        value.to_le_bytes()[..usize::from(self.size)].to_vec()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn table_is_ordered_without_overlaps_and_fits() {
        for w in TABLE.windows(2) {
            assert!(
                w[0].addr + w[0].size <= w[1].addr,
                "{} overlaps {}",
                w[0].name,
                w[1].name
            );
        }
        let last = TABLE[TABLE.len() - 1];
        assert!(usize::from(last.addr + last.size) <= TABLE_SIZE);
        assert_eq!(register_at(30), Some(&GOAL_POSITION));
        assert_eq!(register_at(31), None);
    }

    #[test]
    fn checks_name_the_servo_register_value_and_range() {
        let e = GOAL_POSITION.check(7, 1024).unwrap_err();
        assert_eq!(
            e.to_string(),
            "servo 7: Goal Position = 1024 is out of range: allowed 0 ..= 1023"
        );
        let e = PRESENT_POSITION.check(1, 0).unwrap_err();
        assert!(e.to_string().contains("read-only"));
        assert!(MOVING_SPEED.check(1, 1023).is_ok());
    }
}
