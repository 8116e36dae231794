//! The emulator's ground-truth servo: a physical model of an AX-12A driving one leg joint,
//! independent of the simulation's servo model (it shares no code with
//! `ax12::Ax12Motion`, the simulated servos or the MuJoCo actuators), so that
//! comparing the simulation with the emulated robot is not comparing a model with itself.
//!
//! Each servo is two bodies: the motor side (the rotor's inertia reflected through the
//! 254:1 gear, with static, Coulomb and viscous friction) and the leg side (the inertia of
//! the links it carries and their gravity load, both from the pose of the whole leg and the
//! geometry), joined by a stiff gear train with backlash. The firmware is modelled as the
//! e-manual describes it: the goal is approached along a profile at the moving speed, the
//! drive is zero inside the compliance margin, starts at the punch and rises over the
//! compliance slope to the torque limit; the motor's torque falls with speed along its
//! back-EMF line, whose ends (stall torque, no-load speed) scale with the supply voltage.
//! The potentiometer reads the output shaft (the leg side) quantised to ticks with noise,
//! and the firmware closes its loop on that reading. Every servo has its own mounting
//! offset and sign (what `hexapod calibrate` must find).
//!
//! The parameters come from a TOML file (`hexapod emulate --truth FILE`, [`TruthParams`]);
//! the defaults and their sources are listed on each field. Unknown keys are refused, and
//! every value is checked against its range, naming the field.

use ax12::{encode_signed, RAD_PER_TICK as TICK_RAD, RAD_S_PER_SPEED_UNIT as SPEED_UNIT_RAD_S};
use hexapod_core::kinematics::RobotGeometry;
use hexapod_core::{JOINTS_PER_LEG, NUM_JOINTS};
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;

/// Standard gravity [m/s²].
const GRAVITY_M_S2: f64 = 9.81;
/// Below this speed [rad/s] a side of the gear train may stick (Karnopp's friction model).
const STICK_SPEED_RAD_S: f64 = 1e-4;

/// Parameters of the ground-truth servos. `#[serde(default)]`: a file sets only what it
/// changes.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TruthParams {
    /// Supply voltage [V] (a 3S LiPo: 11.1 nominal; the e-manual rates the AX-12A at
    /// 9–12 V). Also what the Present Voltage register reports.
    pub supply_voltage_v: f64,
    /// Stall torque at `rated_voltage_v` [N·m] (e-manual: 1.5 N·m at 12 V, 1.5 A).
    pub stall_torque_nm: f64,
    /// No-load speed at `rated_voltage_v` [rad/s] (e-manual: 59 rpm at 12 V).
    pub no_load_speed_rad_s: f64,
    /// Voltage at which the two figures above hold [V].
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
    /// Backlash of the gear train at the output [rad] (hobby-servo spur gears: a few
    /// tenths of a degree).
    pub backlash_rad: f64,
    /// Stiffness of the gear train outside the backlash [N·m/rad].
    pub gear_stiffness_nm_rad: f64,
    /// Damping of the gear train in contact [N·m·s/rad].
    pub gear_damping_nm_s_rad: f64,
    /// Standard deviation of the potentiometer's noise before quantisation [ticks].
    pub encoder_noise_ticks: f64,
    /// Masses of the coxa, femur and tibia links with the servos they carry [kg] (the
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
    /// Mounting offset of each joint's servo [rad] (what calibration finds).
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

    /// The rotor's inertia seen at the output [kg·m²].
    pub fn reflected_inertia_kg_m2(&self) -> f64 {
        self.rotor_inertia_kg_m2 * self.gear_ratio * self.gear_ratio
    }
}

/// The firmware registers one servo's drive depends on, read from its control table.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Drive {
    /// Torque Enable (and a torque limit above 0).
    pub torque_on: bool,
    /// Goal Position [ticks].
    pub goal: u16,
    /// Moving Speed [units]; 0 is "no speed control".
    pub moving_speed: u16,
    /// Torque Limit (0–1023).
    pub torque_limit: u16,
    /// CW and CCW Compliance Margin [ticks].
    pub margin: [u16; 2],
    /// CW and CCW Compliance Slope [ticks].
    pub slope: [u16; 2],
    /// Punch (0–1023): the smallest drive outside the margin.
    pub punch: u16,
    /// CW and CCW Angle Limits [ticks].
    pub limits: [u16; 2],
}

/// What a ground-truth servo reports.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Reading {
    /// Present Position [ticks].
    pub position: u16,
    /// Present Speed (bit 10: clockwise).
    pub speed: u16,
    /// Present Load: the drive (bit 10: clockwise).
    pub load: u16,
    /// Moving: the profile has not reached the goal.
    pub moving: bool,
}

/// One servo's state [rad, rad/s], servo frame (0 at the centre tick 512).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
struct JointState {
    /// Motor side, at the output.
    motor: f64,
    motor_w: f64,
    /// Leg side (the output shaft, which the potentiometer reads).
    leg: f64,
    leg_w: f64,
    /// The firmware's profile towards the goal.
    profile: f64,
    /// Last reading [ticks] and drive (−1 … 1).
    reading_ticks: f64,
    drive: f64,
}

/// What a person does to the legs while calibrating (`hexapod emulate` takes it on stdin).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Hand {
    /// Nothing: the legs move freely.
    Off,
    /// Every joint whose torque is off is held at these joint angles [rad] (coxa, femur,
    /// tibia, the same for every leg).
    Hold([f64; JOINTS_PER_LEG]),
}

/// The 18 ground-truth servos of one robot on a stand (the body held, the legs free).
#[derive(Debug, Clone)]
pub struct TruthBus {
    params: TruthParams,
    geometry: RobotGeometry,
    state: [JointState; NUM_JOINTS],
    jammed: [bool; NUM_JOINTS],
    rng: u64,
    carry_s: f64,
    hand: Hand,
}

/// Integration step of the truth model [s].
pub const TRUTH_DT_S: f64 = 1e-4;
/// Longest time one [`TruthBus::advance`] integrates [s] (a stalled caller does not make
/// the emulator spin through minutes of physics at once).
pub const MAX_ADVANCE_S: f64 = 1.0;
/// How far past the end ticks the servo's output can turn before its hard stop [rad].
pub const TRAVEL_SLACK_RAD: f64 = 0.02;

impl TruthBus {
    /// Servos at their centres (servo angle 0), at rest.
    pub fn new(params: TruthParams, geometry: RobotGeometry) -> Self {
        let jammed = core::array::from_fn(|k| params.jammed_ids.contains(&params.ids[k]));
        let rng = params.seed ^ 0xD1B5_4A32_D192_ED03;
        let mut b = TruthBus {
            params,
            geometry,
            state: [JointState::default(); NUM_JOINTS],
            jammed,
            rng,
            carry_s: 0.0,
            hand: Hand::Off,
        };
        for k in 0..NUM_JOINTS {
            b.state[k].reading_ticks = 512.0;
        }
        b
    }

    /// The parameters.
    pub fn params(&self) -> &TruthParams {
        &self.params
    }

    /// Sets what the person's hand does.
    pub fn set_hand(&mut self, hand: Hand) {
        self.hand = hand;
    }

    /// The joint of servo `id`, if it is one of the 18.
    pub fn joint_of(&self, id: u8) -> Option<usize> {
        self.params.ids.iter().position(|i| *i == id)
    }

    /// Joint angle [rad] of joint `k` (the truth, not a reading).
    pub fn joint_angle(&self, k: usize) -> f64 {
        let p = &self.params;
        (self.state[k].leg - p.mounting_offsets_rad[k]) / p.signs[k]
    }

    /// Servo angle [rad from the centre] of joint `k`'s output (the truth).
    pub fn servo_angle(&self, k: usize) -> f64 {
        self.state[k].leg
    }

    fn gaussian(&mut self) -> f64 {
        let mut u = || {
            self.rng ^= self.rng >> 12;
            self.rng ^= self.rng << 25;
            self.rng ^= self.rng >> 27;
            ((self.rng.wrapping_mul(0x2545_F491_4F6C_DD1D) >> 11) as f64 + 0.5)
                / (1u64 << 53) as f64
        };
        let (a, b) = (u(), u());
        (-2.0 * a.ln()).sqrt() * (2.0 * PI * b).cos()
    }

    /// Gravity torque [N·m, joint frame] and inertia [kg·m²] of the links joint `j` of a
    /// leg carries, at joint angles `q` (the body level: the coxa axis is vertical and
    /// carries no gravity load).
    fn leg_load(&self, j: usize, q: [f64; 3]) -> (f64, f64) {
        let g = &self.geometry;
        let p = &self.params;
        let [mc, mf, mt] = p.link_masses_kg;
        let [fc, ff, ft] = p.link_com_fractions;
        let (l1, l2, l3) = (g.coxa_m, g.femur_m, g.tibia_m);
        let (c2, c23) = (q[1].cos(), (q[1] + q[2]).cos());
        let (s2, s23) = (q[1].sin(), (q[1] + q[2]).sin());
        // Horizontal and vertical positions of the link centres in the leg's plane.
        let femur_x = l1 + ff * l2 * c2;
        let tibia_x = l1 + l2 * c2 + ft * l3 * c23;
        match j {
            0 => {
                let inertia = mc * (fc * l1).powi(2) + mf * femur_x.powi(2) + mt * tibia_x.powi(2);
                (0.0, inertia)
            }
            1 => {
                let tau = -GRAVITY_M_S2 * (mf * ff * l2 * c2 + mt * (l2 * c2 + ft * l3 * c23));
                let tz = l2 * s2 + ft * l3 * s23;
                let tx = l2 * c2 + ft * l3 * c23;
                let inertia = mf * (ff * l2).powi(2) + mt * (tx * tx + tz * tz);
                (tau, inertia)
            }
            _ => {
                let tau = -GRAVITY_M_S2 * mt * ft * l3 * c23;
                (tau, mt * (ft * l3).powi(2))
            }
        }
    }

    /// Advances every servo by `dt` [s]; `drives[k]` is joint `k`'s firmware registers
    /// (`None`: no servo on the bus for that joint, it stays where it is).
    pub fn advance(&mut self, dt: f64, drives: &[Option<Drive>; NUM_JOINTS]) {
        if dt.is_nan() || dt <= 0.0 || !dt.is_finite() {
            return;
        }
        self.carry_s += dt.min(MAX_ADVANCE_S);
        while self.carry_s >= TRUTH_DT_S {
            self.carry_s -= TRUTH_DT_S;
            self.substep(drives);
        }
        for k in 0..NUM_JOINTS {
            let noise = self.params.encoder_noise_ticks * self.gaussian();
            self.state[k].reading_ticks = 512.0 + self.state[k].leg / TICK_RAD + noise;
        }
    }

    fn substep(&mut self, drives: &[Option<Drive>; NUM_JOINTS]) {
        let h = TRUTH_DT_S;
        let p = &self.params;
        let stall = p.stall_torque_at_supply_nm();
        let emf = p.back_emf_nm_s_rad();
        let jm = p.reflected_inertia_kg_m2();
        for k in 0..NUM_JOINTS {
            let Some(d) = drives[k] else { continue };
            let leg = k / JOINTS_PER_LEG;
            let j = k % JOINTS_PER_LEG;
            let q: [f64; 3] = core::array::from_fn(|i| self.joint_angle(3 * leg + i));
            let (tau_g_joint, inertia) = self.leg_load(j, q);
            let sign = p.signs[k];
            let s = &mut self.state[k];
            if self.jammed[k] {
                s.motor_w = 0.0;
                s.leg_w = 0.0;
                s.drive = 0.0;
                continue;
            }
            if let (Hand::Hold(hold), false) = (self.hand, d.torque_on) {
                let a = sign * hold[j] + p.mounting_offsets_rad[k];
                *s = JointState {
                    motor: a,
                    leg: a,
                    profile: a,
                    reading_ticks: s.reading_ticks,
                    ..JointState::default()
                };
                continue;
            }
            // Firmware: the profile moves towards the goal at the moving speed (0: at once).
            let (lo, hi) = (d.limits[0].min(d.limits[1]), d.limits[0].max(d.limits[1]));
            let goal = (f64::from(d.goal.clamp(lo, hi)) - 512.0) * TICK_RAD;
            if !d.torque_on {
                s.profile = s.leg;
            } else if d.moving_speed == 0 {
                s.profile = goal;
            } else {
                let step = f64::from(d.moving_speed.min(1023)) * SPEED_UNIT_RAD_S * h;
                let e = goal - s.profile;
                s.profile += e.clamp(-step, step);
            }
            // Drive from the error in ticks, as the potentiometer reads it.
            let err_ticks = (512.0 + s.profile / TICK_RAD).round() - s.reading_ticks.round();
            // Index 0 is clockwise (towards lower ticks), 1 counter-clockwise.
            let side = usize::from(err_ticks > 0.0);
            let margin = f64::from(d.margin[side]);
            let slope = f64::from(d.slope[side].max(1));
            let limit = f64::from(d.torque_limit.min(1023)) / 1023.0;
            let drive = if !d.torque_on || err_ticks.abs() <= margin {
                0.0
            } else {
                let punch = f64::from(d.punch.min(1023)) / 1023.0;
                let m = (punch + (err_ticks.abs() - margin) / slope).min(1.0);
                m.min(limit).copysign(err_ticks)
            };
            s.drive = drive;
            // Motor: PWM drive along the back-EMF line (coasting when the torque is off).
            let tau_motor = if d.torque_on {
                stall * drive - emf * s.motor_w
            } else {
                0.0
            };
            // Gear train with backlash.
            let gap = s.motor - s.leg;
            let half = 0.5 * p.backlash_rad;
            let tau_gear = if gap.abs() > half {
                p.gear_stiffness_nm_rad * (gap - half.copysign(gap))
                    + p.gear_damping_nm_s_rad * (s.motor_w - s.leg_w)
            } else {
                0.0
            };
            // Motor side: friction of the gear train (Karnopp: it sticks below a speed
            // while the other torques do not break it free).
            let net = tau_motor - tau_gear;
            let w = s.motor_w;
            if w.abs() < STICK_SPEED_RAD_S && net.abs() <= p.static_nm {
                s.motor_w = 0.0;
            } else {
                let dir = if w.abs() < STICK_SPEED_RAD_S {
                    net.signum()
                } else {
                    w.signum()
                };
                let stribeck = (-(w / p.stribeck_rad_s).powi(2)).exp();
                let friction = dir * (p.coulomb_nm + (p.static_nm - p.coulomb_nm) * stribeck)
                    + p.viscous_nm_s_rad * w;
                let w_new = w + h * (net - friction) / jm;
                // Friction stops the motion; it does not reverse it.
                s.motor_w = if w != 0.0 && w_new.signum() != w.signum() {
                    0.0
                } else {
                    w_new
                };
            }
            s.motor += h * s.motor_w;
            // Leg side: the gear's torque and gravity (in the servo's frame).
            let j_leg = inertia + p.output_inertia_kg_m2;
            let tau_leg = tau_gear + sign * tau_g_joint;
            s.leg_w += h * tau_leg / j_leg;
            s.leg += h * s.leg_w;
            // The servo's mechanical travel: 0 … 1023 ticks and a bit (a hard stop).
            let end = 512.0 * TICK_RAD + TRAVEL_SLACK_RAD;
            if s.leg.abs() > end {
                s.leg = end.copysign(s.leg);
                s.leg_w = 0.0;
            }
            if s.motor.abs() > end + half {
                s.motor = (end + half).copysign(s.motor);
                s.motor_w = 0.0;
            }
        }
    }

    /// Joint `k`'s registers as the servo reports them now.
    pub fn reading(&self, k: usize, goal: u16) -> Reading {
        let s = &self.state[k];
        let position = s.reading_ticks.round().clamp(0.0, 1023.0) as u16;
        let goal_rad = (f64::from(goal) - 512.0) * TICK_RAD;
        Reading {
            position,
            speed: encode_signed(s.leg_w / SPEED_UNIT_RAD_S),
            load: encode_signed(s.drive * 1023.0),
            moving: (s.profile - goal_rad).abs() > 0.5 * TICK_RAD,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn drive(goal: u16, speed: u16) -> Drive {
        Drive {
            torque_on: true,
            goal,
            moving_speed: speed,
            torque_limit: 1023,
            margin: [1, 1],
            slope: [32, 32],
            punch: 32,
            limits: [0, 1023],
        }
    }

    fn run(bus: &mut TruthBus, d: &[Option<Drive>; NUM_JOINTS], seconds: f64) {
        let n = (seconds / 0.001).round() as usize;
        for _ in 0..n {
            bus.advance(0.001, d);
        }
    }

    #[test]
    fn defaults_are_valid_and_bad_values_name_the_field() {
        TruthParams::default().validate().unwrap();
        let e = TruthParams::from_toml_str("backlash_rad = 0.2").unwrap_err();
        assert_eq!(
            e.to_string(),
            "truth: backlash_rad = 0.2 is out of range: allowed 0 ..= 0.05"
        );
        let e = TruthParams::from_toml_str("backlash = 0.01").unwrap_err();
        assert!(e.to_string().contains("unknown field `backlash`"), "{e}");
        let e = TruthParams::from_toml_str("static_nm = 0.01\ncoulomb_nm = 0.02").unwrap_err();
        assert!(e.to_string().contains("static_nm = 0.01"), "{e}");
        let mut offsets = [0.0; NUM_JOINTS];
        offsets[4] = 0.7;
        let text = format!("mounting_offsets_rad = {offsets:?}");
        let e = TruthParams::from_toml_str(&text).unwrap_err();
        assert!(
            e.to_string().contains("mounting_offsets_rad[4] = 0.7"),
            "{e}"
        );
        let e = TruthParams::from_toml_str("signs = [1.0]").unwrap_err();
        assert!(matches!(e, TruthError::Parse(_)), "{e}");
    }

    #[test]
    fn the_servo_reaches_its_goal_at_the_voltage_dependent_speed_and_holds_within_the_margin() {
        let geometry = RobotGeometry::paper();
        let mut speeds = Vec::new();
        for volts in [12.0, 9.0] {
            let p = TruthParams {
                supply_voltage_v: volts,
                encoder_noise_ticks: 0.0,
                ..TruthParams::default()
            };
            let mut bus = TruthBus::new(p, geometry.clone());
            // Coxa of leg 0 (no gravity): full speed from 312 to 712 ticks.
            let mut d = [None; NUM_JOINTS];
            d[0] = Some(drive(312, 0));
            run(&mut bus, &d, 1.0);
            d[0] = Some(drive(712, 0));
            // After the rotor has spun up (its time constant is the reflected inertia over
            // the back-EMF slope, about 27 ms), the speed over 50 ms.
            run(&mut bus, &d, 0.12);
            let start = bus.servo_angle(0);
            run(&mut bus, &d, 0.05);
            speeds.push((bus.servo_angle(0) - start) / 0.05);
            run(&mut bus, &d, 1.5);
            let r = bus.reading(0, 712);
            assert!(r.position.abs_diff(712) <= 3, "{volts} V: {r:?}");
        }
        // Free running at 12 V near the no-load speed (59 rpm = 6.18 rad/s less friction
        // and the load of accelerating), and slower in proportion at 9 V.
        assert!((4.5..6.2).contains(&speeds[0]), "{speeds:?}");
        let ratio = speeds[1] / speeds[0];
        assert!((0.68..0.82).contains(&ratio), "{speeds:?}");
    }

    #[test]
    fn gravity_loads_the_femur_and_the_moving_speed_bounds_the_profile() {
        let geometry = RobotGeometry::paper();
        let p = TruthParams {
            encoder_noise_ticks: 0.0,
            ..TruthParams::default()
        };
        let mut bus = TruthBus::new(p, geometry);
        let mut d = [None; NUM_JOINTS];
        // The femur level (joint angle 0) holds with a drive against gravity: the load
        // register points up (counter-clockwise for sign +1).
        d[1] = Some(drive(512, 100));
        d[2] = Some(drive(512, 100));
        run(&mut bus, &d, 1.0);
        let r = bus.reading(1, 512);
        assert!(r.load > 0 && r.load < 0x400, "{r:?}");
        // Sagging: below the goal by the margin and the drive the load needs.
        assert!((508..=512).contains(&r.position), "{r:?}");
        // 100 units = 1.162 rad/s = 227 ticks/s: 0.5 s moves about 114 ticks.
        d[1] = Some(drive(712, 100));
        run(&mut bus, &d, 0.5);
        let moved = bus.reading(1, 712).position as f64 - 512.0;
        assert!((100.0..=122.0).contains(&moved), "{moved}");
    }

    #[test]
    fn a_jammed_servo_does_not_move_and_the_hand_holds_a_servo_without_torque() {
        let p = TruthParams {
            jammed_ids: vec![3],
            mounting_offsets_rad: core::array::from_fn(|k| 0.01 * k as f64),
            encoder_noise_ticks: 0.0,
            ..TruthParams::default()
        };
        let mut bus = TruthBus::new(p, RobotGeometry::paper());
        let mut d = [Some(drive(700, 0)); NUM_JOINTS];
        run(&mut bus, &d, 0.5);
        assert_eq!(bus.reading(2, 700).position, 512);
        assert!(bus.reading(0, 700).position > 690);
        for x in d.iter_mut() {
            *x = Some(Drive {
                torque_on: false,
                ..drive(512, 0)
            });
        }
        bus.set_hand(Hand::Hold([0.0, 0.0, -0.5]));
        run(&mut bus, &d, 0.01);
        // Joint 4 (LM femur) held at joint angle 0: servo angle = its offset 0.04 rad.
        assert!((bus.servo_angle(4) - 0.04).abs() < 1e-12);
        assert_eq!(
            bus.reading(4, 512).position,
            (512.0 + 0.04 / TICK_RAD).round() as u16
        );
        assert!((bus.joint_angle(5) + 0.5).abs() < 1e-12);
    }
}
