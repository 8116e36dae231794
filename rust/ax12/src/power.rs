//! The electrical power an AX-12A draws, from the DC-motor model its three rated figures
//! fix (e-manual, 12 V: stall torque 1.5 N·m at 1.5 A, no-load speed 59 rpm), all at the
//! output shaft, so the gear train is inside the constants:
//!
//! - torque per ampere `k_t = τ_stall / I_stall` = 1.0 N·m/A;
//! - winding resistance `R = V / I_stall` = 8 Ω;
//! - back-EMF per output speed `k_e = V / ω_0` = 1.94 V·s/rad.
//!
//! For a torque `τ` at the output and a speed `ω`, the current is `I = τ / k_t` and the
//! supply gives `P = I² R + k_e ω I` (copper loss plus the motor's mechanical power, of
//! which the gears deliver the fraction `k_t / k_e` = 0.52 to the output). When the load
//! back-drives the motor (`k_e ω I < −I² R`) the AX-12A's driver returns nothing useful to the
//! battery: the power is taken as 0, not negative. At stall this gives 18 W; at no load, 0.
//! The torque-speed line it implies, `τ = k_t (V d − k_e ω) / R` for a duty `d`, is the one
//! the emulator's ground truth drives its servos with.

use crate::units::{NO_LOAD_SPEED_RAD_S, STALL_TORQUE_NM};

/// Stall current at 12 V [A].
pub const STALL_CURRENT_A: f64 = 1.5;
/// Rated supply voltage [V].
pub const RATED_VOLTAGE_V: f64 = 12.0;
/// Torque per ampere at the output [N·m/A].
pub const TORQUE_PER_AMPERE_NM_A: f64 = STALL_TORQUE_NM / STALL_CURRENT_A;
/// Winding resistance [Ω].
pub const WINDING_RESISTANCE_OHM: f64 = RATED_VOLTAGE_V / STALL_CURRENT_A;
/// Back-EMF per output speed [V·s/rad].
pub const BACK_EMF_V_S_RAD: f64 = RATED_VOLTAGE_V / NO_LOAD_SPEED_RAD_S;

/// Electrical power drawn [W] for a torque [N·m] at the output and a speed [rad/s]
/// (module doc); never negative, 0 for non-finite input.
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
}
