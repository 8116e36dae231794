//! The electrical power an AX-12A draws, from the DC-motor model its three rated figures
//! fix (e-manual, 12 V: stall torque 1.5 N·m at 1.5 A, no-load speed 59 rpm), all at the
//! output shaft, so the gear train is inside the constants:
//!
//! - torque per ampere `k_t = τ_stall / I_stall` = 1.0 N·m/A;
//! - winding resistance `R = V / I_stall` = 8 Ω;
//! - back-EMF per output speed `k_e = V / ω_0` = 1.94 V·s/rad.
//!
//! The firmware drives the motor with a duty `d` (−1 … 1) of the supply `V`; the winding
//! current is `I = (V d − k_e ω) / R` at an output speed `ω`, the output torque
//! `τ = k_t I = τ_stall d − (τ_stall / ω_0) ω` (the torque-speed line: the drive less the
//! back-EMF damping), and the supply gives `P = V d I = I² R + k_e ω I` (copper loss plus the
//! motor's mechanical power, of which the gears deliver the fraction `k_t / k_e` = 0.52 to
//! the output). When the load back-drives the motor (`P < 0`) the AX-12A's driver returns
//! nothing useful to the battery: the power is taken as 0, not negative. At stall (`d = 1`,
//! `ω = 0`) this gives 18 W; running free at full duty (`ω = ω_0`), 0.
//!
//! The simulation knows the drive, not the current: its position actuator's torque is the
//! drive `τ_stall d` and the joint's damping is the back-EMF line, so
//! [`electrical_power_of_drive_w`] takes the drive torque; [`electrical_power_w`] takes the
//! output torque `τ` (drive less back-EMF) where that is what is known. The emulator's
//! ground truth drives its servos with the same line.

use crate::units::{NO_LOAD_SPEED_RAD_S, STALL_TORQUE_NM};

/// Stall current at 12 V \[A].
pub const STALL_CURRENT_A: f64 = 1.5;
/// Rated supply voltage \[V].
pub const RATED_VOLTAGE_V: f64 = 12.0;
/// Torque per ampere at the output [N·m/A].
pub const TORQUE_PER_AMPERE_NM_A: f64 = STALL_TORQUE_NM / STALL_CURRENT_A;
/// Winding resistance \[Ω].
pub const WINDING_RESISTANCE_OHM: f64 = RATED_VOLTAGE_V / STALL_CURRENT_A;
/// Back-EMF per output speed [V·s/rad].
pub const BACK_EMF_V_S_RAD: f64 = RATED_VOLTAGE_V / NO_LOAD_SPEED_RAD_S;

/// Electrical power drawn \[W] for an output torque [N·m] (the drive less the back-EMF
/// damping) and a speed [rad/s] (module doc); never negative, 0 for non-finite input.
#[inline]
pub fn electrical_power_w(torque_nm: f64, speed_rad_s: f64) -> f64 {
    let i = torque_nm / TORQUE_PER_AMPERE_NM_A;
    let p = i * i * WINDING_RESISTANCE_OHM + BACK_EMF_V_S_RAD * speed_rad_s * i;
    if p.is_finite() {
        p.max(0.0)
    } else {
        0.0
    }
}

/// Electrical power drawn \[W] for a drive torque `τ_stall d` [N·m] (the duty's torque at
/// stall, clamped to ±`STALL_TORQUE_NM`) at a speed [rad/s]: `V d (V d − k_e ω) / R`
/// (module doc); never negative, 0 for non-finite input.
#[inline]
pub fn electrical_power_of_drive_w(drive_nm: f64, speed_rad_s: f64) -> f64 {
    let v = RATED_VOLTAGE_V * (drive_nm / STALL_TORQUE_NM).clamp(-1.0, 1.0);
    let p = v * (v - BACK_EMF_V_S_RAD * speed_rad_s) / WINDING_RESISTANCE_OHM;
    if p.is_finite() {
        p.max(0.0)
    } else {
        0.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn stall_draws_the_rated_power_and_no_load_none() {
        assert!((electrical_power_w(STALL_TORQUE_NM, 0.0) - 18.0).abs() < 1e-12);
        assert!((electrical_power_w(-STALL_TORQUE_NM, 0.0) - 18.0).abs() < 1e-12);
        assert_eq!(electrical_power_w(0.0, NO_LOAD_SPEED_RAD_S), 0.0);
        // Motoring at half torque and half speed: copper loss plus output over efficiency.
        let (t, w) = (0.75, NO_LOAD_SPEED_RAD_S / 2.0);
        let want = 0.75 * 0.75 * 8.0 + (12.0 / NO_LOAD_SPEED_RAD_S) * w * 0.75;
        assert!((electrical_power_w(t, w) - want).abs() < 1e-12);
        assert!((want - 9.0).abs() < 1e-9);
        // Back-driven hard: no power back to the supply.
        assert_eq!(electrical_power_w(0.1, -NO_LOAD_SPEED_RAD_S), 0.0);
        assert_eq!(electrical_power_w(f64::NAN, 1.0), 0.0);
    }

    #[test]
    fn the_drive_form_is_the_output_torque_form_of_the_same_motor() {
        let emf_damping = STALL_TORQUE_NM / NO_LOAD_SPEED_RAD_S;
        for i in -10..=10 {
            let drive = STALL_TORQUE_NM * f64::from(i) / 10.0;
            for j in -12..=12 {
                let w = NO_LOAD_SPEED_RAD_S * f64::from(j) / 10.0;
                let out = drive - emf_damping * w;
                let (a, b) = (
                    electrical_power_of_drive_w(drive, w),
                    electrical_power_w(out, w),
                );
                assert!(
                    (a - b).abs() < 1e-9,
                    "drive {drive}, w {w}: {a} against {b}"
                );
            }
        }
        // Stall draws 18 W; full duty at the no-load speed draws nothing.
        assert!((electrical_power_of_drive_w(STALL_TORQUE_NM, 0.0) - 18.0).abs() < 1e-12);
        assert!(electrical_power_of_drive_w(STALL_TORQUE_NM, NO_LOAD_SPEED_RAD_S).abs() < 1e-12);
        // The duty saturates: a larger drive draws no more than the stall.
        assert_eq!(
            electrical_power_of_drive_w(3.0, 0.0),
            electrical_power_of_drive_w(STALL_TORQUE_NM, 0.0)
        );
        assert_eq!(electrical_power_of_drive_w(f64::NAN, 0.0), 0.0);
    }
}
