//! The ground truth's parameters ([`TruthParams`]) with their defaults and sources, the
//! check of every value against its range, and its errors ([`TruthError`]).

use hexapod_core::{JOINTS_PER_LEG, NUM_JOINTS};
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;

/// Parameters of the ground-truth servos. `#[serde(default)]`: a file sets only what it
/// changes.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TruthParams {
    /// Supply voltage \[V] (a 3S LiPo: 11.1 nominal; the e-manual rates the AX-12A at
    /// 9–12 V). Also what the Present Voltage register reports.
    pub supply_voltage_v: f64,
    /// Stall torque at `rated_voltage_v` [N·m] (e-manual: 1.5 N·m at 12 V, 1.5 A).
    pub stall_torque_nm: f64,
    /// No-load speed at `rated_voltage_v` [rad/s] (e-manual: 59 rpm at 12 V).
    pub no_load_speed_rad_s: f64,
    /// Voltage at which the two figures above hold \[V].
    pub rated_voltage_v: f64,
    /// Gear ratio (e-manual: 254:1).
    pub gear_ratio: f64,
    /// Rotor inertia on the motor shaft [kg·m²] (a 12 V coreless motor of this size is
    /// about 1e-7; reflected through the gear it dominates the leg's inertia).
    pub rotor_inertia_kg_m2: f64,
    /// Viscous friction of the gear train at the output [N·m·s/rad].
    pub viscous_nm_s_rad: f64,
    /// Coulomb friction at the output [N·m].
    pub coulomb_nm: f64,
    /// Static (breakaway) friction at the output [N·m], at least the Coulomb friction.
    pub static_nm: f64,
    /// Stribeck speed [rad/s]: the friction falls from static to Coulomb over this speed.
    pub stribeck_rad_s: f64,
    /// Backlash of the gear train at the output \[rad] (hobby-servo spur gears: a few
    /// tenths of a degree).
    pub backlash_rad: f64,
    /// Stiffness of the gear train outside the backlash [N·m/rad].
    pub gear_stiffness_nm_rad: f64,
    /// Damping of the gear train in contact [N·m·s/rad].
    pub gear_damping_nm_s_rad: f64,
    /// Standard deviation of the potentiometer's noise before quantisation \[ticks].
    pub encoder_noise_ticks: f64,
    /// Masses of the coxa, femur and tibia links with the servos they carry \[kg] (the
    /// simulation's estimates, `mjcf/README.md`).
    pub link_masses_kg: [f64; 3],
    /// Centre of mass of each link as a fraction of its length from its joint.
    pub link_com_fractions: [f64; 3],
    /// Inertia of the servo's own output (horn, last gear) [kg·m²].
    pub output_inertia_kg_m2: f64,
    /// Servo ids of the 18 joints, joint order `3·leg + joint` (the default config's).
    pub ids: [u8; NUM_JOINTS],
    /// Mounting sign of each joint's servo: servo angle = sign · joint angle + offset.
    pub signs: [f64; NUM_JOINTS],
    /// Mounting offset of each joint's servo \[rad] (what calibration finds).
    pub mounting_offsets_rad: [f64; NUM_JOINTS],
    /// Ids of servos whose output does not turn (a stripped gear, a jammed joint).
    pub jammed_ids: Vec<u8>,
    /// Seed of the encoder noise.
    pub seed: u64,
}

impl Default for TruthParams {
    fn default() -> Self {
        TruthParams {
            supply_voltage_v: 12.0,
            stall_torque_nm: 1.5,
            no_load_speed_rad_s: 59.0 * 2.0 * PI / 60.0,
            rated_voltage_v: 12.0,
            gear_ratio: 254.0,
            rotor_inertia_kg_m2: 1.0e-7,
            viscous_nm_s_rad: 0.01,
            coulomb_nm: 0.02,
            static_nm: 0.03,
            stribeck_rad_s: 0.05,
            backlash_rad: 0.005,
            gear_stiffness_nm_rad: 40.0,
            gear_damping_nm_s_rad: 0.02,
            encoder_noise_ticks: 0.3,
            link_masses_kg: [0.0646, 0.0746, 0.020],
            link_com_fractions: [0.8, 0.8, 0.5],
            output_inertia_kg_m2: 1.0e-5,
            ids: core::array::from_fn(|k| (k + 1) as u8),
            signs: [1.0; NUM_JOINTS],
            mounting_offsets_rad: [0.0; NUM_JOINTS],
            jammed_ids: Vec::new(),
            seed: 1,
        }
    }
}

/// A truth parameter outside its range, or a file that does not parse.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum TruthError {
    /// A value outside its allowed range.
    #[error("truth: {field} = {value} is out of range: allowed {min} ..= {max}")]
    OutOfRange {
        /// The field.
        field: String,
        /// Its value.
        value: f64,
        /// Smallest allowed.
        min: f64,
        /// Largest allowed.
        max: f64,
    },
    /// Two joints with one id.
    #[error("truth: ids[{index}] = {id} is also ids[{other}]")]
    DuplicateId {
        /// The joint.
        index: usize,
        /// Its id.
        id: u8,
        /// The other joint with that id.
        other: usize,
    },
    /// The thermal model asked for on a bus without a ground truth.
    #[error("truth: the thermal model needs the ground truth (`--truth FILE`)")]
    NoTruth,
    /// TOML that does not parse (an unknown key, a wrong type or length).
    #[error("truth: {0}")]
    Parse(String),
}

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

impl TruthParams {
    /// Parses and checks a truth file's text.
    pub fn from_toml_str(text: &str) -> Result<Self, TruthError> {
        let p: TruthParams = toml::from_str(text).map_err(|e| TruthError::Parse(e.to_string()))?;
        p.validate()?;
        Ok(p)
    }

    /// Checks every value against its range.
    pub fn validate(&self) -> Result<(), TruthError> {
        check("supply_voltage_v", self.supply_voltage_v, 5.0, 16.0)?;
        check("stall_torque_nm", self.stall_torque_nm, 0.1, 10.0)?;
        check("no_load_speed_rad_s", self.no_load_speed_rad_s, 0.5, 20.0)?;
        check("rated_voltage_v", self.rated_voltage_v, 5.0, 16.0)?;
        check("gear_ratio", self.gear_ratio, 10.0, 1000.0)?;
        check("rotor_inertia_kg_m2", self.rotor_inertia_kg_m2, 1e-9, 1e-5)?;
        check("viscous_nm_s_rad", self.viscous_nm_s_rad, 0.0, 1.0)?;
        check("coulomb_nm", self.coulomb_nm, 0.0, 0.5)?;
        check("static_nm", self.static_nm, self.coulomb_nm, 0.5)?;
        check("stribeck_rad_s", self.stribeck_rad_s, 1e-3, 10.0)?;
        check("backlash_rad", self.backlash_rad, 0.0, 0.05)?;
        check(
            "gear_stiffness_nm_rad",
            self.gear_stiffness_nm_rad,
            5.0,
            200.0,
        )?;
        check(
            "gear_damping_nm_s_rad",
            self.gear_damping_nm_s_rad,
            0.0,
            1.0,
        )?;
        check("encoder_noise_ticks", self.encoder_noise_ticks, 0.0, 5.0)?;
        for i in 0..JOINTS_PER_LEG {
            check(
                &format!("link_masses_kg[{i}]"),
                self.link_masses_kg[i],
                0.0,
                1.0,
            )?;
            check(
                &format!("link_com_fractions[{i}]"),
                self.link_com_fractions[i],
                0.0,
                1.0,
            )?;
        }
        check(
            "output_inertia_kg_m2",
            self.output_inertia_kg_m2,
            1e-7,
            1e-2,
        )?;
        for k in 0..NUM_JOINTS {
            check(&format!("ids[{k}]"), f64::from(self.ids[k]), 0.0, 253.0)?;
            if let Some(other) = self.ids[..k].iter().position(|i| *i == self.ids[k]) {
                return Err(TruthError::DuplicateId {
                    index: k,
                    id: self.ids[k],
                    other,
                });
            }
            if self.signs[k] != 1.0 && self.signs[k] != -1.0 {
                return Err(TruthError::OutOfRange {
                    field: format!("signs[{k}] (must be -1 or 1)"),
                    value: self.signs[k],
                    min: -1.0,
                    max: 1.0,
                });
            }
            check(
                &format!("mounting_offsets_rad[{k}]"),
                self.mounting_offsets_rad[k],
                -0.5,
                0.5,
            )?;
        }
        for (i, id) in self.jammed_ids.iter().enumerate() {
            check(&format!("jammed_ids[{i}]"), f64::from(*id), 0.0, 253.0)?;
        }
        Ok(())
    }

    /// Stall torque at the supply voltage [N·m].
    pub fn stall_torque_at_supply_nm(&self) -> f64 {
        self.stall_torque_nm * self.supply_voltage_v / self.rated_voltage_v
    }

    /// No-load speed at the supply voltage [rad/s].
    pub fn no_load_speed_at_supply_rad_s(&self) -> f64 {
        self.no_load_speed_rad_s * self.supply_voltage_v / self.rated_voltage_v
    }

    /// The back-EMF line's slope [N·m·s/rad]: stall torque / no-load speed (independent of
    /// the voltage, which scales both).
    pub fn back_emf_nm_s_rad(&self) -> f64 {
        self.stall_torque_nm / self.no_load_speed_rad_s
    }

    /// The electrical power \[W] the supply gives a servo driven at duty `drive` (−1 … 1)
    /// while its output turns at `speed_rad_s`: `V d I` with the winding current
    /// `I = (V d − k_e ω) / R`, the resistance `R` and back-EMF `k_e` of the DC motor whose
    /// stall torque, no-load speed and stall current (`ax12::STALL_CURRENT_A`) these
    /// parameters give at the rated voltage. Negative when the load drives the motor.
    pub fn electrical_power_w(&self, drive: f64, speed_rad_s: f64) -> f64 {
        let resistance = self.rated_voltage_v / ax12::power::STALL_CURRENT_A;
        let back_emf = self.rated_voltage_v / self.no_load_speed_rad_s;
        let v = self.supply_voltage_v * drive;
        v * (v - back_emf * speed_rad_s) / resistance
    }

    /// The rotor's inertia seen at the output [kg·m²].
    pub fn reflected_inertia_kg_m2(&self) -> f64 {
        self.rotor_inertia_kg_m2 * self.gear_ratio * self.gear_ratio
    }
}
