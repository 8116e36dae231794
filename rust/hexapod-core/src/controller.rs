//! One control tick: command in → joint angles, joint velocities, servo goals, foot
//! positions and swing/stance flags out, without allocation.
//!
//! A [`Command`] is checked as a whole before anything is applied: a rejected command
//! returns an error naming the field, the value and the allowed range, and leaves the
//! controller exactly as it was.

use crate::cpg::{CpgNetwork, CpgParams, DT_RANGE_S};
use crate::error::{in_range, Error, Result};
use crate::estimate::EstimatorParams;
use crate::gait::Gait;
use crate::kinematics::{IkReport, RobotGeometry};
use crate::servo::{ServoClamp, ServoGoal, ServoMap};
use crate::trajectory::{
    foot, heading_target, offset_for_height, step_point_trig, turn_direction, Heading,
    LegOscillator, TrajectoryParams,
};
use crate::{JOINTS_PER_LEG, NUM_JOINTS, NUM_LEGS};
use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

/// Largest |direction of travel| a command may give \[rad] (about 159 turns): any angle has
/// an equivalent inside, and beyond it a double's spacing grows towards a degree
/// (1e-13 rad here, 2 rad at 1e16), so sin and cos of it would mean little.
pub const MAX_DIRECTION_RAD: f64 = 1000.0;

/// What the robot should do. Ranges: [`CommandLimits`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Command {
    /// The gait; a change starts the CPG's smooth transition.
    pub gait: Gait,
    /// Per-leg step size (stride length, the oscillator amplitude `A_i`) \[m].
    pub step_size_m: [f64; NUM_LEGS],
    /// Per-leg step height (`h_i`, through the offset `C_i`) \[m].
    pub step_height_m: [f64; NUM_LEGS],
    /// Direction of travel in the body frame, from +x towards +y \[rad], within
    /// ±[`MAX_DIRECTION_RAD`].
    pub direction_rad: f64,
    /// Turn: 0 straight, +1 turn left on the spot, −1 turn right on the spot; values in
    /// between blend each leg's heading between the direction and its turning tangent.
    pub turn: f64,
    /// Stepping frequency ν \[Hz].
    pub frequency_hz: f64,
    /// Body posture and foot placement (beyond the paper; all zero: the paper's stance).
    pub posture: Posture,
}

impl Default for Command {
    /// Standing in tripod at 1 Hz with zero step size and height.
    fn default() -> Self {
        Command {
            gait: Gait::tripod(),
            step_size_m: [0.0; NUM_LEGS],
            step_height_m: [0.0; NUM_LEGS],
            direction_rad: 0.0,
            turn: 0.0,
            frequency_hz: 1.0,
            posture: Posture::default(),
        }
    }
}

/// Allowed ranges of a [`Command`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct CommandLimits {
    /// Largest step size \[m] (Fig. 8 goes to 70 mm).
    pub max_step_size_m: f64,
    /// Stepping frequency range \[Hz].
    pub frequency_range_hz: (f64, f64),
    /// Posture ranges and rate.
    pub posture: PostureLimits,
}

impl Default for CommandLimits {
    fn default() -> Self {
        CommandLimits {
            max_step_size_m: 0.08,
            frequency_range_hz: (0.1, 3.0),
            posture: PostureLimits::default(),
        }
    }
}

/// Everything tunable of a controller. `Default` is the paper's values.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ControllerParams {
    /// The CPG network.
    pub cpg: CpgParams,
    /// The trajectory generator.
    pub trajectory: TrajectoryParams,
    /// Command ranges.
    pub limits: CommandLimits,
    /// The proprioceptive state estimate of the observation (contact, leg odometry).
    pub estimator: EstimatorParams,
}

/// The result of one tick, written into a caller-owned buffer.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TickOutput {
    /// Controller time after the tick \[s].
    pub time_s: f64,
    /// Joint angles per leg (coxa, femur, tibia) \[rad].
    pub joint_angles_rad: [[f64; JOINTS_PER_LEG]; NUM_LEGS],
    /// Joint velocities per leg [rad/s] (analytic Jacobian).
    pub joint_velocities_rad_s: [[f64; JOINTS_PER_LEG]; NUM_LEGS],
    /// Servo goals, leg-major (index `3 · leg + joint`).
    pub servo_goals: [ServoGoal; NUM_JOINTS],
    /// Foot targets in the body frame \[m] (eq. 25).
    pub foot_positions_m: [Vector3<f64>; NUM_LEGS],
    /// Foot target velocities in the body frame [m/s].
    pub foot_velocities_m_s: [Vector3<f64>; NUM_LEGS],
    /// Swing (true) or stance per leg.
    pub swing: [bool; NUM_LEGS],
    /// What the IK clamped per leg.
    pub ik: [IkReport; NUM_LEGS],
    /// What the servo encoding clamped per joint.
    pub servo_clamped: [ServoClamp; NUM_JOINTS],
    /// The posture in force.
    pub posture: Posture,
}

impl Default for TickOutput {
    fn default() -> Self {
        TickOutput {
            time_s: 0.0,
            joint_angles_rad: [[0.0; JOINTS_PER_LEG]; NUM_LEGS],
            joint_velocities_rad_s: [[0.0; JOINTS_PER_LEG]; NUM_LEGS],
            servo_goals: [ServoGoal::default(); NUM_JOINTS],
            foot_positions_m: [Vector3::zeros(); NUM_LEGS],
            foot_velocities_m_s: [Vector3::zeros(); NUM_LEGS],
            swing: [false; NUM_LEGS],
            ik: [IkReport::default(); NUM_LEGS],
            servo_clamped: [ServoClamp::default(); NUM_JOINTS],
            posture: Posture::default(),
        }
    }
}

impl TickOutput {
    /// Number of joints whose command was clamped (IK limits or servo encoding).
    pub fn clamp_count(&self) -> usize {
        self.servo_clamped
            .iter()
            .filter(|c| c.position || c.speed)
            .count()
            + self.ik.iter().filter(|r| r.clamped()).count()
    }
}

/// The locomotion controller: CPG + trajectory + IK + servo encoding.
///
/// A command in, servo goals out, one control tick at a time:
/// ```
/// use hexapod_core::controller::{Command, Controller, TickOutput};
///
/// let mut controller = Controller::paper()?;
/// controller.set_command(&Command {
///     step_size_m: [0.04; 6],
///     step_height_m: [0.02; 6],
///     ..Command::default()
/// })?;
/// let mut out = TickOutput::default();
/// for _ in 0..50 {
///     controller.tick(0.02, &mut out)?; // 1 s at the default 50 Hz control rate
/// }
/// assert!((out.time_s - 1.0).abs() < 1e-9);
/// assert_eq!(out.clamp_count(), 0); // every goal reached the servos unclamped
/// assert!(out.servo_goals.iter().all(|g| g.position <= 1023 && (1..=1023).contains(&g.speed)));
///
/// // A command outside the limits is refused and changes nothing.
/// let too_long = Command { step_size_m: [1.0; 6], ..Command::default() };
/// assert!(controller.set_command(&too_long).is_err());
/// assert_eq!(controller.command().step_size_m, [0.04; 6]);
/// # Ok::<(), hexapod_core::Error>(())
/// ```
#[derive(Debug, Clone)]
pub struct Controller {
    params: ControllerParams,
    geometry: RobotGeometry,
    servos: ServoMap,
    neutral: [Vector3<f64>; NUM_LEGS],
    tangent: [f64; NUM_LEGS],
    /// `(sin θ0, cos θ0)` per leg.
    mount: [(f64, f64); NUM_LEGS],
    cpg: CpgNetwork,
    heading: [Heading; NUM_LEGS],
    command: Command,
    height_ratio: [f64; NUM_LEGS],
    /// The posture in force (converging to `command.posture`) and its rate of change.
    posture: Posture,
    posture_rate: [f64; POSTURE_LEN],
}

impl Controller {
    /// A controller for `geometry` and `servos`, standing (the default command) at rest.
    pub fn new(
        geometry: RobotGeometry,
        servos: ServoMap,
        params: ControllerParams,
    ) -> Result<Self> {
        geometry.validate()?;
        servos.validate()?;
        params.cpg.validate()?;
        params.trajectory.validate()?;
        params.estimator.validate()?;
        let l = params.limits;
        in_range(
            || "limits.max_step_size_m".into(),
            l.max_step_size_m,
            0.0,
            1.0,
        )?;
        in_range(
            || "limits.frequency_range_hz.0".into(),
            l.frequency_range_hz.0,
            crate::cpg::FREQUENCY_RANGE_HZ.0,
            crate::cpg::FREQUENCY_RANGE_HZ.1,
        )?;
        in_range(
            || "limits.frequency_range_hz.1".into(),
            l.frequency_range_hz.1,
            l.frequency_range_hz.0,
            crate::cpg::FREQUENCY_RANGE_HZ.1,
        )?;
        l.posture.validate()?;
        let command = Command::default();
        let mut neutral = [Vector3::zeros(); NUM_LEGS];
        let mut tangent = [0.0; NUM_LEGS];
        let mut mount = [(0.0, 1.0); NUM_LEGS];
        for leg in 0..NUM_LEGS {
            neutral[leg] = geometry.neutral_foot(leg);
            tangent[leg] = turn_direction(&neutral[leg]);
            mount[leg] = libm::sincos(geometry.mount_angles_rad[leg]);
        }
        let mut cpg = CpgNetwork::new(params.cpg, command.gait, command.frequency_hz)?;
        cpg.set_amplitudes([0.0; NUM_LEGS])?;
        cpg.set_offsets([0.0; NUM_LEGS])?;
        cpg.settle_amplitude_and_offset();
        let mut c = Controller {
            params,
            geometry,
            servos,
            neutral,
            tangent,
            mount,
            cpg,
            heading: [Heading::at(0.0); NUM_LEGS],
            command,
            height_ratio: [0.0; NUM_LEGS],
            posture: Posture::default(),
            posture_rate: [0.0; POSTURE_LEN],
        };
        c.set_command(&command)?;
        Ok(c)
    }

    /// The paper's robot with default servos and parameters.
    pub fn paper() -> Result<Self> {
        let g = RobotGeometry::paper();
        let s = ServoMap::for_geometry(&g);
        Self::new(g, s, ControllerParams::default())
    }

    /// Checks a command against the limits without applying it.
    pub fn check_command(&self, cmd: &Command) -> Result<()> {
        let l = &self.params.limits;
        let h_max = self.params.trajectory.max_step_height_m;
        for leg in 0..NUM_LEGS {
            in_range(
                || format!("command.step_size_m[{leg}]"),
                cmd.step_size_m[leg],
                0.0,
                l.max_step_size_m,
            )?;
            in_range(
                || format!("command.step_height_m[{leg}]"),
                cmd.step_height_m[leg],
                0.0,
                h_max,
            )?;
        }
        if !cmd.direction_rad.is_finite() {
            return Err(Error::NotFinite {
                field: "command.direction_rad".into(),
                value: cmd.direction_rad,
            });
        }
        in_range(
            || "command.direction_rad".into(),
            cmd.direction_rad,
            -MAX_DIRECTION_RAD,
            MAX_DIRECTION_RAD,
        )?;
        in_range(|| "command.turn".into(), cmd.turn, -1.0, 1.0)?;
        in_range(
            || "command.frequency_hz".into(),
            cmd.frequency_hz,
            l.frequency_range_hz.0,
            l.frequency_range_hz.1,
        )?;
        l.posture.check(&cmd.posture)?;
        posture::check_reach(
            &self.geometry,
            &l.posture,
            &self.neutral,
            &self.mount,
            &cmd.posture,
            &cmd.step_size_m,
            &cmd.step_height_m,
        )?;
        Ok(())
    }

    /// `cmd` with its posture scaled towards the paper's stance (all zero) by the largest
    /// factor in [0, 1] that [`check_command`](Self::check_command) accepts (1 if it
    /// already passes, else found by 12 halvings), for callers that must walk whatever
    /// they are given, like a policy's action. The rest of the command is untouched, so a
    /// command refused for another reason is refused still.
    pub fn fit_posture(&self, cmd: &Command) -> Command {
        if cmd.posture == Posture::default() || self.check_command(cmd).is_ok() {
            return *cmd;
        }
        let scaled = |k: f64| {
            let mut c = *cmd;
            c.posture = Posture::from_array(&cmd.posture.to_array().map(|x| k * x));
            c
        };
        let (mut good, mut bad) = (0.0, 1.0);
        for _ in 0..12 {
            let mid = 0.5 * (good + bad);
            if self.check_command(&scaled(mid)).is_ok() {
                good = mid;
            } else {
                bad = mid;
            }
        }
        scaled(good)
    }

    /// Applies a command (checked first; on error nothing changes).
    pub fn set_command(&mut self, cmd: &Command) -> Result<()> {
        self.check_command(cmd)?;
        let h_max = self.params.trajectory.max_step_height_m;
        let mut offsets = [0.0; NUM_LEGS];
        let mut ratio = [0.0; NUM_LEGS];
        for leg in 0..NUM_LEGS {
            offsets[leg] = offset_for_height(cmd.step_height_m[leg], cmd.step_size_m[leg], h_max);
            ratio[leg] = cmd.step_height_m[leg] / h_max;
        }
        // Apply to a copy, then commit: the network is plain data, so this allocates nothing.
        let mut cpg = self.cpg.clone();
        cpg.set_gait(cmd.gait);
        cpg.set_frequency(cmd.frequency_hz)?;
        cpg.set_amplitudes(cmd.step_size_m)?;
        cpg.set_offsets(offsets)?;
        self.cpg = cpg;
        for leg in 0..NUM_LEGS {
            let t = heading_target(cmd.direction_rad, cmd.turn, self.tangent[leg]);
            self.heading[leg].set_target(t);
        }
        self.height_ratio = ratio;
        self.command = *cmd;
        Ok(())
    }

    /// Advances by `dt` \[s] and writes the tick's outputs into `out`.
    pub fn tick(&mut self, dt: f64, out: &mut TickOutput) -> Result<()> {
        in_range(|| "dt".into(), dt, DT_RANGE_S.0, DT_RANGE_S.1)?;
        self.cpg.step(dt)?;
        let n = crate::cpg::substeps(dt, self.params.cpg.max_substep_s);
        for h in self.heading.iter_mut() {
            h.step(&self.params.trajectory, dt, n);
        }
        if self.posture != self.command.posture || self.posture_rate != [0.0; POSTURE_LEN] {
            let rate = self.params.limits.posture.rate_per_s;
            self.posture_rate = self.posture.converge(&self.command.posture, rate, dt);
        }
        self.evaluate(out);
        Ok(())
    }

    /// Writes the outputs for the current state without advancing time.
    pub fn evaluate(&self, out: &mut TickOutput) {
        let cpg = &self.cpg;
        let psi_rate = cpg.psi_rate();
        let (sin_t, cos_t) = cpg.phase_sin_cos();
        let (sin_p, cos_p) = cpg.psi_sin_cos();
        // The posture's rate as a posture, once per tick (None while it is still).
        let posture_rate = (self.posture_rate != [0.0; POSTURE_LEN])
            .then(|| Posture::from_array(&self.posture_rate));
        for leg in 0..NUM_LEGS {
            let osc = LegOscillator {
                theta: cpg.phase()[leg],
                theta_rate: cpg.phase_rate()[leg],
                a: cpg.amplitude()[leg],
                a_rate: cpg.amplitude_rate()[leg],
                c: cpg.offset()[leg],
                c_rate: cpg.offset_rate()[leg],
                psi: cpg.psi()[leg],
                psi_rate: psi_rate[leg],
                height_ratio_fallback: self.height_ratio[leg],
            };
            let trig = [sin_t[leg], cos_t[leg], sin_p[leg], cos_p[leg]];
            let sp = step_point_trig(&self.params.trajectory, &osc, trig);
            let neutral = self.neutral[leg] + self.posture.foot_offset(leg, self.mount[leg]);
            let (p, mut v) = foot(&neutral, &self.heading[leg], &sp);
            if let Some(rate) = &posture_rate {
                v += rate.foot_offset(leg, self.mount[leg]);
            }
            let (q, trig, report) = self.geometry.solve(leg, self.mount[leg], &p);
            let qd = self.geometry.velocities(&trig, &v);
            out.foot_positions_m[leg] = p;
            out.foot_velocities_m_s[leg] = v;
            out.swing[leg] = sp.swing;
            out.ik[leg] = report;
            out.joint_angles_rad[leg] = q;
            out.joint_velocities_rad_s[leg] = qd;
            for j in 0..JOINTS_PER_LEG {
                let k = leg * JOINTS_PER_LEG + j;
                let (goal, clamp) = self.servos.encode(k, q[j], qd[j]);
                out.servo_goals[k] = goal;
                out.servo_clamped[k] = clamp;
            }
        }
        out.time_s = cpg.time_s();
        out.posture = self.posture;
    }

    /// The command in force.
    pub fn command(&self) -> &Command {
        &self.command
    }
    /// The CPG network (read-only).
    pub fn cpg(&self) -> &CpgNetwork {
        &self.cpg
    }
    /// The geometry.
    pub fn geometry(&self) -> &RobotGeometry {
        &self.geometry
    }
    /// The servo map.
    pub fn servos(&self) -> &ServoMap {
        &self.servos
    }
    /// The parameters.
    pub fn params(&self) -> &ControllerParams {
        &self.params
    }
    /// The posture in force (it converges to the command's).
    pub fn posture(&self) -> &Posture {
        &self.posture
    }
    /// Each leg's heading state (eq. 24).
    pub fn headings(&self) -> &[Heading; NUM_LEGS] {
        &self.heading
    }
}

mod batch;
pub mod posture;
pub use batch::{BatchController, MAX_BATCH};
pub use posture::{Posture, PostureLimits, POSTURE_LEN};

#[cfg(test)]
mod tests;
