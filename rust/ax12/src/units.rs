//! AX-12A register units and their conversions to SI units (e-manual, AX-12/AX-12A).

use core::f64::consts::PI;

/// Largest servo id on a bus (254 is the broadcast id).
pub const MAX_ID: u8 = 253;
/// Largest travel either side of the centre \[rad] (150°).
pub const HALF_TRAVEL_RAD: f64 = 150.0 * PI / 180.0;
/// Goal or present position of the servo's centre \[ticks].
pub const CENTER_TICK: u16 = 512;
/// Largest goal or present position \[ticks].
pub const MAX_TICK: u16 = 1023;
/// One position tick \[rad]: 300°/1024.
pub const RAD_PER_TICK: f64 = 300.0 / 1024.0 * PI / 180.0;
/// One moving-speed or present-speed unit [rad/s]: 0.111 rpm.
pub const RAD_S_PER_SPEED_UNIT: f64 = 0.111 * 2.0 * PI / 60.0;
/// Largest moving-speed value \[units].
pub const MAX_SPEED_UNITS: u16 = 1023;
/// No-load speed at 12 V [rad/s] (59 rpm).
pub const NO_LOAD_SPEED_RAD_S: f64 = 59.0 * 2.0 * PI / 60.0;
/// Stall torque at 12 V [N·m] (1.5 N·m at 1.5 A): the full scale of the present-load
/// register.
pub const STALL_TORQUE_NM: f64 = 1.5;
/// Bit 10 of the present-speed and present-load registers: set for clockwise (negative).
pub const CLOCKWISE_BIT: u16 = 0x400;
/// Bits 0–9 of the present-speed and present-load registers: the magnitude.
pub const MAGNITUDE_MASK: u16 = 0x3FF;
/// Largest magnitude of a sign-bit register, and the full scale of torque-like registers
/// (present load, torque limit, punch, max torque) \[units].
pub const MAX_MAGNITUDE: u16 = 1023;

/// Position \[ticks] → servo angle from the centre \[rad].
pub fn ticks_to_rad(ticks: u16) -> f64 {
    (f64::from(ticks) - f64::from(CENTER_TICK)) * RAD_PER_TICK
}

/// Servo angle from the centre \[rad] → position \[ticks], rounded and clamped to 0–1023;
/// NaN gives the centre.
pub fn rad_to_ticks(rad: f64) -> u16 {
    let t = (f64::from(CENTER_TICK) + rad / RAD_PER_TICK).round();
    if t.is_nan() {
        CENTER_TICK
    } else {
        t.clamp(0.0, f64::from(MAX_TICK)) as u16
    }
}

/// Sign-bit register value (bit 10 = clockwise = negative) → signed magnitude \[units].
pub fn decode_signed(raw: u16) -> i32 {
    let m = i32::from(raw & MAGNITUDE_MASK);
    if raw & CLOCKWISE_BIT != 0 {
        -m
    } else {
        m
    }
}

/// Signed magnitude \[units] → sign-bit register value: the magnitude rounded and clamped
/// to 0–1023, bit 10 set when negative. NaN gives 1023 (`f64::min` drops the NaN).
pub fn encode_signed(units: f64) -> u16 {
    let m = units.abs().round().min(f64::from(MAX_MAGNITUDE)) as u16;
    if units < 0.0 {
        m | CLOCKWISE_BIT
    } else {
        m
    }
}

/// Present-speed register → servo speed [rad/s], counter-clockwise (increasing ticks)
/// positive.
pub fn speed_to_rad_s(raw: u16) -> f64 {
    f64::from(decode_signed(raw)) * RAD_S_PER_SPEED_UNIT
}

/// Servo speed [rad/s] → present-speed register (0.111 rpm steps, bit 10 for clockwise).
pub fn rad_s_to_speed(rad_s: f64) -> u16 {
    encode_signed(rad_s / RAD_S_PER_SPEED_UNIT)
}

/// Present-load register → fraction of the full scale, −1 ..= 1 (the firmware infers it
/// from the drive; it is not a torque measurement).
pub fn load_fraction(raw: u16) -> f64 {
    f64::from(decode_signed(raw)) / f64::from(MAX_MAGNITUDE)
}

/// Torque [N·m] → present-load register, as a fraction of `stall_torque_nm` in 0–1023 with
/// bit 10 for clockwise.
pub fn torque_to_load(torque_nm: f64, stall_torque_nm: f64) -> u16 {
    encode_signed(torque_nm / stall_torque_nm * f64::from(MAX_MAGNITUDE))
}

/// A torque-like register (torque limit, punch, max torque; 0–1023) → fraction of full
/// scale, values above 1023 read as 1023.
pub fn torque_fraction(raw: u16) -> f64 {
    f64::from(raw.min(MAX_MAGNITUDE)) / f64::from(MAX_MAGNITUDE)
}

/// Present-temperature register → degrees Celsius.
pub fn celsius(raw: u8) -> f64 {
    f64::from(raw)
}

/// Present-voltage register (0.1 V steps) → volts.
pub fn volts(raw: u8) -> f64 {
    f64::from(raw) / 10.0
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn conversions() {
        assert_eq!(rad_to_ticks(0.0), 512);
        assert_eq!(rad_to_ticks(ticks_to_rad(700)), 700);
        assert_eq!(rad_to_ticks(RAD_PER_TICK), 513);
        assert_eq!(rad_to_ticks(10.0), 1023);
        assert_eq!(rad_to_ticks(-10.0), 0);
        assert_eq!(rad_to_ticks(f64::NAN), 512);
        assert_eq!(decode_signed(0x400 | 100), -100);
        assert_eq!(decode_signed(100), 100);
        assert_eq!(encode_signed(-100.4), 0x400 | 100);
        assert_eq!(encode_signed(5000.0), 1023);
        assert_eq!(encode_signed(f64::NAN), 1023);
        assert_eq!(rad_s_to_speed(speed_to_rad_s(0x400 | 300)), 0x400 | 300);
        assert!((speed_to_rad_s(100) - 100.0 * RAD_S_PER_SPEED_UNIT).abs() < 1e-15);
        assert!((load_fraction(1023) - 1.0).abs() < 1e-12);
        assert!((load_fraction(0x400 | 1023) + 1.0).abs() < 1e-12);
        assert_eq!(torque_to_load(-0.75, STALL_TORQUE_NM), 512 | 0x400);
        assert_eq!(torque_fraction(2000), 1.0);
        assert_eq!(volts(121), 12.1);
        assert_eq!(celsius(40), 40.0);
    }
}
