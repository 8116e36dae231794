//! `hexapod emulate`'s flags of the ground truth's thermal model.

use clap::Args;
use hexapod_emulator::truth::ThermalParams;

/// The thermal model's flags; off without `--thermal`. Defaults: `ThermalParams::default`.
#[derive(Args)]
pub struct ThermalArgs {
    /// Heat each servo's winding by its copper loss (with `--truth`): Present Temperature
    /// follows it, and at the Temperature Limit (70 °C) the servo shuts down.
    #[arg(long, requires = "truth")]
    thermal: bool,
    /// Ambient temperature [°C] (default 25).
    #[arg(long, requires = "thermal")]
    ambient_c: Option<f64>,
    /// Thermal resistance of the winding to the ambient [°C/W] (default 25).
    #[arg(long, requires = "thermal")]
    thermal_resistance_c_per_w: Option<f64>,
    /// Heat capacity of a servo [J/°C] (default 12: a time constant of 300 s).
    #[arg(long, requires = "thermal")]
    heat_capacity_j_per_c: Option<f64>,
    /// Factor on the copper loss, to make a test short (default 1).
    #[arg(long, requires = "thermal")]
    heat_scale: Option<f64>,
    /// Factor on the thermal model's time, heating and cooling, to make a test short
    /// (default 1).
    #[arg(long, requires = "thermal")]
    thermal_time_scale: Option<f64>,
}

impl ThermalArgs {
    /// The parameters, `None` without `--thermal` (checked by `Emulator::set_thermal`).
    pub fn params(&self) -> Option<ThermalParams> {
        let d = ThermalParams::default();
        self.thermal.then(|| ThermalParams {
            ambient_c: self.ambient_c.unwrap_or(d.ambient_c),
            thermal_resistance_c_per_w: self
                .thermal_resistance_c_per_w
                .unwrap_or(d.thermal_resistance_c_per_w),
            heat_capacity_j_per_c: self
                .heat_capacity_j_per_c
                .unwrap_or(d.heat_capacity_j_per_c),
            heat_scale: self.heat_scale.unwrap_or(d.heat_scale),
            time_scale: self.thermal_time_scale.unwrap_or(d.time_scale),
        })
    }
}
