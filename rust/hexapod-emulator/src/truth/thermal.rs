//! The ground truth's thermal model ([`ThermalParams`], [`Thermal`]): each servo's motor
//! winding heats by its copper loss `I² R` and cools towards the ambient temperature through
//! one thermal resistance, a first-order model with the time constant `R_th C`:
//!
//! `C dT/dt = k_heat I² R − (T − T_ambient) / R_th`, both sides sped up by `time_scale`.
//!
//! The winding current `I` is the truth model's motor torque over the torque per ampere
//! (`I = τ_motor / k_t`, `k_t` = stall torque / stall current, 1.0 N·m/A), and `R` is the
//! rated voltage over the stall current (8 Ω): the e-manual's figures for the AX-12A (1.5 N·m
//! at 12 V and 1.5 A), as `ax12::power` derives them. A servo whose torque is off draws no
//! current and only cools.
//!
//! The thermal figures are estimates, not datasheet values (ROBOTIS publishes none for the
//! AX-12A): a small cored DC motor inside a closed plastic case of about 55 g.
//! - `thermal_resistance_c_per_w` = 25 °C/W, winding to ambient through the case: at stall
//!   (18 W) the servo would settle 450 °C above ambient, so a stalled AX-12A passes its
//!   70 °C limit within a minute, as users report; holding a 0.5 N·m load (0.5 A, 2 W) it
//!   settles 50 °C above ambient, near the limit on a warm day.
//! - `heat_capacity_j_per_c` = 12 J/°C (about 55 g at the 0.2 J/(g·°C) of a copper, steel
//!   and ABS mix): with 25 °C/W, a time constant of 300 s, so a walk that overloads the
//!   femurs reaches the limit after minutes, the order of the reported five.
//! - `ambient_c` = 25 °C, a room.
//!
//! Two factors make a test short: `heat_scale` multiplies the copper loss (a robot on a
//! stand carries no body weight, so its servos draw a fraction of a walking robot's
//! current), and `time_scale` speeds the whole model up (heating and cooling; the steady
//! state is unchanged). Both default to 1.

use serde::{Deserialize, Serialize};

use super::TruthError;

/// Parameters of the thermal model (module doc: defaults and their sources).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ThermalParams {
    /// Ambient temperature [°C], also every servo's temperature at the start.
    pub ambient_c: f64,
    /// Thermal resistance of the winding to the ambient [°C/W].
    pub thermal_resistance_c_per_w: f64,
    /// Heat capacity of the servo [J/°C].
    pub heat_capacity_j_per_c: f64,
    /// Factor on the copper loss (1: the model's current).
    pub heat_scale: f64,
    /// Factor on the thermal model's time (1: real time).
    pub time_scale: f64,
}

impl Default for ThermalParams {
    fn default() -> Self {
        ThermalParams {
            ambient_c: 25.0,
            thermal_resistance_c_per_w: 25.0,
            heat_capacity_j_per_c: 12.0,
            heat_scale: 1.0,
            time_scale: 1.0,
        }
    }
}

/// Shortest scaled time constant \[s]: ten integration steps of the truth model, so that its
/// explicit integration stays accurate.
pub const MIN_SCALED_TIME_CONSTANT_S: f64 = 10.0 * super::TRUTH_DT_S;

fn check(field: &str, value: f64, min: f64, max: f64) -> Result<(), TruthError> {
    if value >= min && value <= max {
        Ok(())
    } else {
        Err(TruthError::OutOfRange {
            field: field.into(),
            value,
            min,
            max,
        })
    }
}

impl ThermalParams {
    /// Checks every value against its range, naming the field (`thermal.…`).
    pub fn validate(&self) -> Result<(), TruthError> {
        check("thermal.ambient_c", self.ambient_c, -20.0, 60.0)?;
        check(
            "thermal.thermal_resistance_c_per_w",
            self.thermal_resistance_c_per_w,
            1.0,
            200.0,
        )?;
        check(
            "thermal.heat_capacity_j_per_c",
            self.heat_capacity_j_per_c,
            0.1,
            1000.0,
        )?;
        check("thermal.heat_scale", self.heat_scale, 0.0, 10_000.0)?;
        // The scaled time constant must stay above the shortest the integration allows.
        let most = self.time_constant_s() / MIN_SCALED_TIME_CONSTANT_S;
        check("thermal.time_scale", self.time_scale, 1e-3, most.min(1e4))?;
        Ok(())
    }

    /// The time constant `R_th C` \[s] (unscaled).
    pub fn time_constant_s(&self) -> f64 {
        self.thermal_resistance_c_per_w * self.heat_capacity_j_per_c
    }
}

/// The servos' winding temperatures.
#[derive(Debug, Clone, PartialEq)]
pub struct Thermal<const N: usize> {
    params: ThermalParams,
    temperature_c: [f64; N],
    peak_c: [f64; N],
}

impl<const N: usize> Thermal<N> {
    /// Every servo at the ambient temperature.
    pub fn new(params: ThermalParams) -> Self {
        Thermal {
            params,
            temperature_c: [params.ambient_c; N],
            peak_c: [params.ambient_c; N],
        }
    }

    /// The parameters.
    pub fn params(&self) -> &ThermalParams {
        &self.params
    }

    /// Servo `k`'s temperature now [°C].
    pub fn temperature_c(&self, k: usize) -> f64 {
        self.temperature_c[k]
    }

    /// Servo `k`'s highest temperature so far [°C].
    pub fn peak_c(&self, k: usize) -> f64 {
        self.peak_c[k]
    }

    /// Advances servo `k` by `dt` \[s] with the winding current `current_a` \[A] through
    /// `resistance_ohm` \[Ω].
    pub fn step(&mut self, k: usize, dt: f64, current_a: f64, resistance_ohm: f64) {
        let p = &self.params;
        let heat_w = p.heat_scale * current_a * current_a * resistance_ohm;
        let t = self.temperature_c[k];
        let loss_w = (t - p.ambient_c) / p.thermal_resistance_c_per_w;
        let next = t + p.time_scale * dt * (heat_w - loss_w) / p.heat_capacity_j_per_c;
        if next.is_finite() {
            self.temperature_c[k] = next;
            self.peak_c[k] = self.peak_c[k].max(next);
        }
    }
}
