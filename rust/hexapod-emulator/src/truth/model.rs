//! The model of the 18 servos ([`TruthBus`]): the firmware registers it reads ([`Drive`]),
//! the two-body dynamics of each servo with its leg's load, the person's hand ([`Hand`]),
//! and what the servos report ([`Reading`]).

use super::thermal::{Thermal, ThermalParams};
use super::TruthParams;
use ax12::{encode_signed, torque_fraction, RAD_PER_TICK, RAD_S_PER_SPEED_UNIT};
use hexapod_core::kinematics::RobotGeometry;
use hexapod_core::{JOINTS_PER_LEG, NUM_JOINTS};
use std::f64::consts::PI;

/// Standard gravity [m/s²].
const GRAVITY_M_S2: f64 = 9.81;
/// Below this speed [rad/s] a side of the gear train may stick (Karnopp's friction model).
const STICK_SPEED_RAD_S: f64 = 1e-4;

/// The firmware registers one servo's drive depends on, read from its control table.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Drive {
    /// Torque Enable (and a torque limit above 0).
    pub torque_on: bool,
    /// Goal Position \[ticks].
    pub goal: u16,
    /// Moving Speed \[units]; 0 is "no speed control".
    pub moving_speed: u16,
    /// Torque Limit (0–1023).
    pub torque_limit: u16,
    /// CW and CCW Compliance Margin \[ticks].
    pub margin: [u16; 2],
    /// CW and CCW Compliance Slope \[ticks].
    pub slope: [u16; 2],
    /// Punch (0–1023): the smallest drive outside the margin.
    pub punch: u16,
    /// CW and CCW Angle Limits \[ticks].
    pub limits: [u16; 2],
}

/// What a ground-truth servo reports.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Reading {
    /// Present Position \[ticks].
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
    /// Every joint whose torque is off is held at these joint angles \[rad] (coxa, femur,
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
    /// The winding temperatures, when the thermal model is on.
    thermal: Option<Thermal<NUM_JOINTS>>,
}

/// Integration step of the truth model \[s].
pub const TRUTH_DT_S: f64 = 1e-4;
/// Longest time one [`TruthBus::advance`] integrates \[s] (a stalled caller does not make
/// the emulator spin through minutes of physics at once).
pub const MAX_ADVANCE_S: f64 = 1.0;
/// How far past the end ticks the servo's output can turn before its hard stop \[rad].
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
            thermal: None,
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

    /// Switches the thermal model on with `params` (every servo at the ambient temperature),
    /// or off (`None`); checks the parameters first, and a refused set changes nothing.
    pub fn set_thermal(&mut self, params: Option<ThermalParams>) -> Result<(), super::TruthError> {
        if let Some(p) = &params {
            p.validate()?;
        }
        self.thermal = params.map(Thermal::new);
        Ok(())
    }

    /// The thermal model, when it is on.
    pub fn thermal(&self) -> Option<&Thermal<NUM_JOINTS>> {
        self.thermal.as_ref()
    }

    /// Sets what the person's hand does.
    pub fn set_hand(&mut self, hand: Hand) {
        self.hand = hand;
    }

    /// The joint of servo `id`, if it is one of the 18.
    pub fn joint_of(&self, id: u8) -> Option<usize> {
        self.params.ids.iter().position(|i| *i == id)
    }

    /// Joint angle \[rad] of joint `k` (the truth, not a reading).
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

    /// Advances every servo by `dt` \[s]; `drives[k]` is joint `k`'s firmware registers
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
            self.state[k].reading_ticks = 512.0 + self.state[k].leg / RAD_PER_TICK + noise;
        }
    }

    fn substep(&mut self, drives: &[Option<Drive>; NUM_JOINTS]) {
        let h = TRUTH_DT_S;
        let p = &self.params;
        let stall = p.stall_torque_at_supply_nm();
        let emf = p.back_emf_nm_s_rad();
        let jm = p.reflected_inertia_kg_m2();
        // The winding: current per output torque and resistance (`super::thermal`).
        let amps_per_nm = ax12::power::STALL_CURRENT_A / p.stall_torque_nm;
        let resistance_ohm = p.rated_voltage_v / ax12::power::STALL_CURRENT_A;
        for k in 0..NUM_JOINTS {
            let Some(d) = drives[k] else { continue };
            let leg = k / JOINTS_PER_LEG;
            let j = k % JOINTS_PER_LEG;
            let q: [f64; 3] = core::array::from_fn(|i| self.joint_angle(3 * leg + i));
            let (tau_g_joint, inertia) = self.leg_load(j, q);
            let sign = p.signs[k];
            let s = &mut self.state[k];
            if self.jammed[k] || matches!((self.hand, d.torque_on), (Hand::Hold(_), false)) {
                // No current: it only cools (a jammed servo's stall is not modelled).
                if let Some(t) = self.thermal.as_mut() {
                    t.step(k, h, 0.0, resistance_ohm);
                }
            }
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
            let goal = (f64::from(d.goal.clamp(lo, hi)) - 512.0) * RAD_PER_TICK;
            if !d.torque_on {
                s.profile = s.leg;
            } else if d.moving_speed == 0 {
                s.profile = goal;
            } else {
                let step = f64::from(d.moving_speed.min(1023)) * RAD_S_PER_SPEED_UNIT * h;
                let e = goal - s.profile;
                s.profile += e.clamp(-step, step);
            }
            // Drive from the error in ticks, as the potentiometer reads it.
            let err_ticks = (512.0 + s.profile / RAD_PER_TICK).round() - s.reading_ticks.round();
            // Index 0 is clockwise (towards lower ticks), 1 counter-clockwise.
            let side = usize::from(err_ticks > 0.0);
            let margin = f64::from(d.margin[side]);
            let slope = f64::from(d.slope[side].max(1));
            let limit = torque_fraction(d.torque_limit);
            let drive = if !d.torque_on || err_ticks.abs() <= margin {
                0.0
            } else {
                let punch = torque_fraction(d.punch);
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
            if let Some(t) = self.thermal.as_mut() {
                t.step(k, h, tau_motor * amps_per_nm, resistance_ohm);
            }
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
            let end = 512.0 * RAD_PER_TICK + TRAVEL_SLACK_RAD;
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
        let goal_rad = (f64::from(goal) - 512.0) * RAD_PER_TICK;
        Reading {
            position,
            speed: encode_signed(s.leg_w / RAD_S_PER_SPEED_UNIT),
            load: encode_signed(s.drive * 1023.0),
            moving: (s.profile - goal_rad).abs() > 0.5 * RAD_PER_TICK,
        }
    }
}
