//! The policy-step engine: everything of one simulated policy step that is not physics, in
//! one place, for one robot ([`PolicyStep`]) or many stepped together ([`BatchEngine`]).
//!
//! A policy step of the simulation is three calls:
//! 1. [`PolicyStep::apply`] and [`PolicyStep::drive`] (one call for a batch:
//!    [`BatchEngine::act`]): the action is decoded ([`crate::action`]), checked against the
//!    controller's limits, queued for the command latency, and the controller ticks
//!    `ticks_per_step` times; after each tick the simulated AX-12A servos
//!    ([`crate::servo::ServoBank`]) move their set-points for `substeps` physics steps. The
//!    set-points of the whole step come out, `(ticks_per_step · substeps, 18)` [rad]: the core
//!    is open-loop within a policy step, so they are known before the physics runs.
//! 2. the physics steps the set-points (MuJoCo's `rollout`, outside this crate);
//! 3. [`PolicyStep::finish`] ([`BatchEngine::finish`]): from the recorded physics states,
//!    the mechanical energy of the step, the body's velocity, height and tilt, the reward
//!    terms ([`TaskParams`]), the fall test, and the observation: the servo readings the
//!    simulated servos report ([`crate::servo::readings_from_joints`]), the core's
//!    observation ([`crate::observation`]) and the task command after it.
//!
//! The observation and the task command are assembled here only, for the simulation and
//! (through [`assemble_observation`]) the robot.

use crate::action::{ActionDecoder, ActionSpec};
use crate::controller::{Command, Controller, TickOutput};
use crate::error::{in_range, Error, Result};
use crate::gait::GaitKind;
use crate::observation::{self, ImuReading, ObservationLayout, ServoReadings};
use crate::servo::{readings_from_joints, ServoBank};
use crate::NUM_JOINTS;
use serde::{Deserialize, Serialize};

mod batch;
#[cfg(test)]
mod tests;

pub use batch::BatchEngine;

/// Length of the task command appended to the core observation: v_x, v_y [m/s] in the
/// body's heading frame and the yaw rate [rad/s].
pub const TASK_COMMAND_LEN: usize = 3;
/// Number of reward terms ([`RewardTerms`]).
pub const NUM_REWARD_TERMS: usize = 5;
/// Names of the reward terms, in the order of [`RewardTerms::as_array`].
pub const REWARD_TERM_NAMES: [&str; NUM_REWARD_TERMS] = [
    "reward_velocity",
    "reward_yaw",
    "reward_energy",
    "reward_stability",
    "reward_fall",
];
/// Standard gravity [m/s²] (cost of transport).
pub const GRAVITY_M_S2: f64 = 9.81;
/// Longest policy step the engine accepts, in control ticks and in physics steps: bounds
/// the set-point buffer (10⁶ rows of 18 angles are 144 MB).
pub const MAX_STEPS_PER_POLICY_STEP: usize = 1_000_000;

/// Timings of a policy step.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct StepTimings {
    /// Servo command period: one controller tick [s] (the robot runtime's cycle).
    pub control_dt_s: f64,
    /// Physics step [s].
    pub physics_dt_s: f64,
    /// Controller ticks per policy step (`policy_dt / control_dt`).
    pub ticks_per_step: usize,
    /// Physics steps per controller tick (`control_dt / physics_dt`).
    pub substeps: usize,
}

impl Default for StepTimings {
    /// 50 Hz servo commands, 2 ms physics, a policy decision every 0.1 s.
    fn default() -> Self {
        StepTimings {
            control_dt_s: 0.02,
            physics_dt_s: 0.002,
            ticks_per_step: 5,
            substeps: 10,
        }
    }
}

impl StepTimings {
    /// The timings of `physics_dt`, `control_dt` and `policy_dt` [s]: `control_dt` must be a
    /// whole multiple of `physics_dt` and `policy_dt` of `control_dt`.
    pub fn from_periods(physics_dt_s: f64, control_dt_s: f64, policy_dt_s: f64) -> Result<Self> {
        in_range(|| "physics_dt".into(), physics_dt_s, 1e-5, 0.1)?;
        in_range(|| "control_dt".into(), control_dt_s, physics_dt_s, 1.0)?;
        in_range(|| "policy_dt".into(), policy_dt_s, control_dt_s, 10.0)?;
        let whole = |long: (&str, f64), short: (&str, f64)| -> Result<usize> {
            let ratio = long.1 / short.1;
            if (ratio - ratio.round()).abs() > 1e-9 * ratio.max(1.0) {
                return Err(Error::InvalidConfig {
                    field: long.0.into(),
                    reason: format!(
                        "{} = {} must be a whole multiple of {} = {}",
                        long.0, long.1, short.0, short.1
                    ),
                });
            }
            Ok(ratio.round() as usize)
        };
        let t = StepTimings {
            control_dt_s,
            physics_dt_s,
            substeps: whole(("control_dt", control_dt_s), ("physics_dt", physics_dt_s))?,
            ticks_per_step: whole(("policy_dt", policy_dt_s), ("control_dt", control_dt_s))?,
        };
        t.validate()?;
        Ok(t)
    }

    /// Checks the fields.
    pub fn validate(&self) -> Result<()> {
        in_range(
            || "timings.physics_dt_s".into(),
            self.physics_dt_s,
            1e-5,
            0.1,
        )?;
        in_range(
            || "timings.control_dt_s".into(),
            self.control_dt_s,
            self.physics_dt_s,
            1.0,
        )?;
        let max = MAX_STEPS_PER_POLICY_STEP as f64;
        in_range(
            || "timings.ticks_per_step".into(),
            self.ticks_per_step as f64,
            1.0,
            max,
        )?;
        in_range(
            || "timings.substeps".into(),
            self.substeps as f64,
            1.0,
            max / self.ticks_per_step as f64,
        )?;
        Ok(())
    }

    /// Physics steps per policy step.
    pub fn physics_steps(&self) -> usize {
        self.ticks_per_step * self.substeps
    }

    /// The policy period [s].
    pub fn policy_dt_s(&self) -> f64 {
        self.control_dt_s * self.ticks_per_step as f64
    }
}

/// The command-tracking task: reward weights and kernel widths, the fall test.
///
/// | term | value |
/// |---|---|
/// | `reward_velocity` | `w_velocity · exp(−‖v_xy − v_cmd‖² / velocity_width)` |
/// | `reward_yaw` | `w_yaw · exp(−(ω_z − ω_cmd)² / yaw_width)` |
/// | `reward_energy` | `−w_energy · ∫ Σ|τ·q̇| dt` over the step [J] |
/// | `reward_stability` | `−w_stability · (roll² + pitch² + (height_scale · Δh)²)` |
/// | `reward_fall` | `−w_fall` on the step that ends in a fall |
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TaskParams {
    /// Weight of the velocity-tracking term.
    pub w_velocity: f64,
    /// Weight of the yaw-rate-tracking term.
    pub w_yaw: f64,
    /// Weight of the energy term [1/J].
    pub w_energy: f64,
    /// Weight of the stability term.
    pub w_stability: f64,
    /// Penalty of a fall.
    pub w_fall: f64,
    /// Width of the velocity kernel [(m/s)²].
    pub velocity_width: f64,
    /// Width of the yaw-rate kernel [(rad/s)²].
    pub yaw_width: f64,
    /// Scale of the height change in the stability term [1/m].
    pub height_scale: f64,
    /// A fall: the body below this height above the ground [m] ...
    pub fall_height_m: f64,
    /// ... or tilted (roll or pitch) beyond this angle [rad].
    pub fall_tilt_rad: f64,
    /// Tangent of the floor's slope about y (0 on flat or rough ground): the body's height
    /// above a floor tilted through the origin is `z + x · slope_tan`.
    pub slope_tan: f64,
    /// Stall torque of the servos [N·m]: the load register's full scale.
    pub stall_torque_nm: f64,
}

impl Default for TaskParams {
    fn default() -> Self {
        TaskParams {
            w_velocity: 1.0,
            w_yaw: 0.5,
            w_energy: 0.05,
            w_stability: 0.2,
            w_fall: 10.0,
            velocity_width: 0.01,
            yaw_width: 0.25,
            height_scale: 100.0,
            fall_height_m: 0.04,
            fall_tilt_rad: 60f64.to_radians(),
            slope_tan: 0.0,
            stall_torque_nm: crate::servo::STALL_TORQUE_NM,
        }
    }
}

impl TaskParams {
    /// Checks the fields: finite, widths and the stall torque positive.
    pub fn validate(&self) -> Result<()> {
        let fields = [
            ("task.w_velocity", self.w_velocity),
            ("task.w_yaw", self.w_yaw),
            ("task.w_energy", self.w_energy),
            ("task.w_stability", self.w_stability),
            ("task.w_fall", self.w_fall),
            ("task.height_scale", self.height_scale),
            ("task.fall_height_m", self.fall_height_m),
            ("task.slope_tan", self.slope_tan),
        ];
        for (name, v) in fields {
            in_range(|| name.into(), v, -1e6, 1e6)?;
        }
        for (name, v) in [
            ("task.velocity_width", self.velocity_width),
            ("task.yaw_width", self.yaw_width),
            ("task.stall_torque_nm", self.stall_torque_nm),
        ] {
            in_range(|| name.into(), v, 1e-9, 1e6)?;
        }
        in_range(
            || "task.fall_tilt_rad".into(),
            self.fall_tilt_rad,
            0.0,
            core::f64::consts::PI,
        )?;
        Ok(())
    }
}

/// Where qpos and qvel sit in a physics state row (MuJoCo's `mjSTATE_FULLPHYSICS`:
/// time, qpos, qvel, act, ...). The body is a free joint first: position (3) and
/// orientation quaternion w, x, y, z (4) in qpos, linear (3) and angular (3) velocity in
/// qvel; the 18 joints follow, in servo order.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct StateLayout {
    /// Entries of a state row.
    pub state_size: usize,
    /// Index of qpos[0] in a row.
    pub qpos: usize,
    /// Index of qvel[0] in a row.
    pub qvel: usize,
}

/// Entries of the free joint in qpos.
const FREE_QPOS: usize = 7;
/// Entries of the free joint in qvel.
const FREE_QVEL: usize = 6;

impl StateLayout {
    /// The layout of a model with `nq` positions and `nv` velocities (time first).
    pub fn full_physics(nq: usize, nv: usize, state_size: usize) -> Result<Self> {
        if nq != FREE_QPOS + NUM_JOINTS || nv != FREE_QVEL + NUM_JOINTS || state_size < 1 + nq + nv
        {
            return Err(Error::InvalidConfig {
                field: "state layout".into(),
                reason: format!(
                    "nq = {nq}, nv = {nv}, state size {state_size}: expected a free body \
                     and 18 hinges (nq 25, nv 24) and a state of at least 1 + nq + nv"
                ),
            });
        }
        Ok(StateLayout {
            state_size,
            qpos: 1,
            qvel: 1 + nq,
        })
    }
}

/// The position actuators' parameters, per servo: `τ = clamp(gain · ctrl + b0 + b1 q + b2 q̇,
/// lo, hi)` (MuJoCo's position actuator with gear 1 and no activation).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Actuators {
    /// Gain [N·m/rad].
    pub gain: [f64; NUM_JOINTS],
    /// Bias b0 [N·m].
    pub bias0: [f64; NUM_JOINTS],
    /// Bias b1 [N·m/rad] (−kp).
    pub bias1: [f64; NUM_JOINTS],
    /// Bias b2 [N·m·s/rad] (−kv).
    pub bias2: [f64; NUM_JOINTS],
    /// Lower force limit [N·m].
    pub force_lo: [f64; NUM_JOINTS],
    /// Upper force limit [N·m].
    pub force_hi: [f64; NUM_JOINTS],
}

impl Default for Actuators {
    /// No torque at all (set them from the model before stepping).
    fn default() -> Self {
        Actuators {
            gain: [0.0; NUM_JOINTS],
            bias0: [0.0; NUM_JOINTS],
            bias1: [0.0; NUM_JOINTS],
            bias2: [0.0; NUM_JOINTS],
            force_lo: [0.0; NUM_JOINTS],
            force_hi: [0.0; NUM_JOINTS],
        }
    }
}

impl Actuators {
    /// The torque of servo `k` [N·m].
    #[inline]
    pub fn torque(&self, k: usize, q: f64, qd: f64, ctrl: f64) -> f64 {
        let mut tau = self.gain[k] * ctrl;
        tau += self.bias0[k];
        tau += self.bias1[k] * q;
        tau += self.bias2[k] * qd;
        tau.max(self.force_lo[k]).min(self.force_hi[k])
    }

    /// Checks every entry is finite and each force range ordered.
    pub fn validate(&self) -> Result<()> {
        for k in 0..NUM_JOINTS {
            for (name, v) in [
                ("gain", self.gain[k]),
                ("bias0", self.bias0[k]),
                ("bias1", self.bias1[k]),
                ("bias2", self.bias2[k]),
                ("force_lo", self.force_lo[k]),
            ] {
                in_range(|| format!("actuators.{name}[{k}]"), v, -1e9, 1e9)?;
            }
            in_range(
                || format!("actuators.force_hi[{k}]"),
                self.force_hi[k],
                self.force_lo[k],
                1e9,
            )?;
        }
        Ok(())
    }
}

/// Everything a [`PolicyStep`] is built from.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct EngineParams {
    /// The action table's ranges and mode.
    pub action: ActionSpec,
    /// The step's timings.
    pub timings: StepTimings,
    /// The task.
    pub task: TaskParams,
    /// Whether the observation carries the IMU block.
    pub use_imu: bool,
}

impl EngineParams {
    /// Checks the timings, the task and that the action table's ranges fit inside the
    /// controller's command limits.
    pub fn validate(&self, controller: &Controller) -> Result<()> {
        self.timings.validate()?;
        self.task.validate()?;
        let a = &self.action;
        let limits = &controller.params().limits;
        let h_max = controller.params().trajectory.max_step_height_m;
        let ranges = [
            (
                "action.step_size_range",
                a.step_size_range_m,
                0.0,
                limits.max_step_size_m,
            ),
            (
                "action.step_height_range",
                a.step_height_range_m,
                0.0,
                h_max,
            ),
            (
                "action.frequency_range",
                a.frequency_range_hz,
                limits.frequency_range_hz.0,
                limits.frequency_range_hz.1,
            ),
        ];
        for (name, (lo, hi), min, max) in ranges {
            in_range(|| format!("{name}[0]"), lo, min, max)?;
            in_range(|| format!("{name}[1]"), hi, lo, max)?;
        }
        in_range(
            || "action.gait_hysteresis".into(),
            a.gait_hysteresis,
            0.0,
            2.0,
        )?;
        Ok(())
    }

    /// Entries of the observation: the core's, then the task command.
    pub fn observation_len(&self) -> usize {
        ObservationLayout { imu: self.use_imu }.len() + TASK_COMMAND_LEN
    }
}

/// The reward terms of a step ([`TaskParams`]).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct RewardTerms {
    /// Velocity tracking.
    pub velocity: f64,
    /// Yaw-rate tracking.
    pub yaw: f64,
    /// Energy (≤ 0).
    pub energy: f64,
    /// Stability (≤ 0).
    pub stability: f64,
    /// Fall (≤ 0).
    pub fall: f64,
}

impl RewardTerms {
    /// In the order of [`REWARD_TERM_NAMES`].
    pub fn as_array(&self) -> [f64; NUM_REWARD_TERMS] {
        [
            self.velocity,
            self.yaw,
            self.energy,
            self.stability,
            self.fall,
        ]
    }

    /// The reward: the sum of the terms, in the order of [`REWARD_TERM_NAMES`].
    pub fn total(&self) -> f64 {
        self.as_array().iter().sum()
    }
}

/// What a step produced besides the observation.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct StepOutcome {
    /// The reward terms.
    pub terms: RewardTerms,
    /// Fallen or diverged: the episode terminates.
    pub terminated: bool,
    /// The physics diverged (a non-finite state or a MuJoCo warning).
    pub diverged: bool,
    /// Mechanical energy of the step [J].
    pub energy_j: f64,
    /// The measured v_x, v_y [m/s] in the body's heading frame and yaw rate [rad/s].
    pub velocity: [f64; 3],
    /// Horizontal distance from the episode's start [m].
    pub distance_m: f64,
    /// Energy of the episode so far / (m g distance) (0 before the body has moved).
    pub cost_of_transport: f64,
    /// Index of the gait in force in [`GaitKind::BUILT_IN`] (4: a custom gait).
    pub gait: usize,
}

/// The body's state read off a state row.
struct Body {
    x: f64,
    y: f64,
    z: f64,
    quat: [f64; 4],
    vx: f64,
    vy: f64,
    yaw_rate: f64,
}

impl Body {
    fn read(row: &[f64], layout: &StateLayout) -> Self {
        let p = &row[layout.qpos..layout.qpos + FREE_QPOS];
        let v = &row[layout.qvel..layout.qvel + FREE_QVEL];
        Body {
            x: p[0],
            y: p[1],
            z: p[2],
            quat: [p[3], p[4], p[5], p[6]],
            vx: v[0],
            vy: v[1],
            yaw_rate: v[5],
        }
    }

    /// Roll, pitch and yaw of the orientation [rad] (ZYX Euler angles).
    fn euler(&self) -> (f64, f64, f64) {
        let [qw, qx, qy, qz] = self.quat;
        let roll = libm::atan2(2.0 * (qw * qx + qy * qz), 1.0 - 2.0 * (qx * qx + qy * qy));
        let pitch = libm::asin((2.0 * (qw * qy - qz * qx)).clamp(-1.0, 1.0));
        let yaw = libm::atan2(2.0 * (qw * qz + qx * qy), 1.0 - 2.0 * (qy * qy + qz * qz));
        (roll, pitch, yaw)
    }
}

/// Writes the policy's observation into `out` (length `ObservationLayout::len() + 3`): the
/// core's observation of `controller` and `readings`, then the task command. The one place
/// the observation is assembled, for the simulation and the robot. `None` if `out` is too
/// short (then nothing is written).
pub fn assemble_observation(
    controller: &Controller,
    readings: &ServoReadings,
    imu: Option<&ImuReading>,
    task_command: &[f64; TASK_COMMAND_LEN],
    out: &mut [f64],
) -> Option<usize> {
    let n = ObservationLayout { imu: imu.is_some() }.len();
    if out.len() < n + TASK_COMMAND_LEN {
        return None;
    }
    observation::build(controller, controller.servos(), readings, imu, out)?;
    out[n..n + TASK_COMMAND_LEN].copy_from_slice(task_command);
    Some(n + TASK_COMMAND_LEN)
}

/// One simulated robot's policy step: controller, action decoder, command-latency queue,
/// simulated servos, task state and observation builder.
#[derive(Debug, Clone)]
pub struct PolicyStep {
    params: EngineParams,
    template: Controller,
    controller: Controller,
    decoder: ActionDecoder,
    bank: ServoBank,
    actuators: Actuators,
    /// A decoded command waiting for its latency to pass.
    pending: Option<Command>,
    latency_ticks: usize,
    /// How many physics steps old the servo readings of the observation are.
    observation_delay_steps: usize,
    tick: TickOutput,
    mass_kg: f64,
    start_xy: [f64; 2],
    h0: f64,
    episode_energy_j: f64,
}

impl PolicyStep {
    /// An engine for robots controlled by (clones of) `controller`, whose bodies weigh
    /// `mass_kg` in all.
    pub fn new(controller: Controller, params: EngineParams, mass_kg: f64) -> Result<Self> {
        params.validate(&controller)?;
        in_range(|| "mass_kg".into(), mass_kg, 1e-6, 1e6)?;
        let bank = ServoBank::new(controller.servos(), &[0.0; NUM_JOINTS]);
        Ok(PolicyStep {
            params,
            decoder: ActionDecoder::new(params.action),
            template: controller.clone(),
            controller,
            bank,
            actuators: Actuators::default(),
            pending: None,
            latency_ticks: 0,
            observation_delay_steps: 0,
            tick: TickOutput::default(),
            mass_kg,
            start_xy: [0.0; 2],
            h0: 0.0,
            episode_energy_j: 0.0,
        })
    }

    /// The parameters.
    pub fn params(&self) -> &EngineParams {
        &self.params
    }

    /// The controller.
    pub fn controller(&self) -> &Controller {
        &self.controller
    }

    /// The gait the action decoder holds (the hysteresis compares with it).
    pub fn decoder_gait(&self) -> GaitKind {
        self.decoder.gait()
    }

    /// Starts an episode: a fresh controller standing in tripod, the decoder back to tripod,
    /// the servos at rest at the joint angles of `qpos` (the free body's 7 entries, then the
    /// 18 joints), the actuators of this episode, `latency_ticks` of command latency (fewer
    /// than the ticks of a policy step). On error nothing changes.
    pub fn reset(
        &mut self,
        qpos: &[f64],
        actuators: &Actuators,
        latency_ticks: usize,
    ) -> Result<()> {
        if qpos.len() != FREE_QPOS + NUM_JOINTS {
            return Err(Error::InvalidConfig {
                field: "qpos".into(),
                reason: format!("has {} entries, expected 25", qpos.len()),
            });
        }
        if let Some(i) = qpos.iter().position(|v| !v.is_finite()) {
            return Err(Error::NotFinite {
                field: format!("qpos[{i}]"),
                value: qpos[i],
            });
        }
        actuators.validate()?;
        in_range(
            || "latency_ticks".into(),
            latency_ticks as f64,
            0.0,
            (self.params.timings.ticks_per_step - 1) as f64,
        )?;
        let mut angles = [0.0; NUM_JOINTS];
        angles.copy_from_slice(&qpos[FREE_QPOS..]);
        self.controller = self.template.clone();
        self.decoder = ActionDecoder::new(self.params.action);
        self.bank = ServoBank::new(self.controller.servos(), &angles);
        self.actuators = *actuators;
        self.pending = None;
        self.latency_ticks = latency_ticks;
        self.start_xy = [qpos[0], qpos[1]];
        self.h0 = self.height(qpos[0], qpos[2]);
        self.episode_energy_j = 0.0;
        Ok(())
    }

    /// Makes the servo readings of the observation `ticks` control ticks old (a slow
    /// telemetry link): they come from the physics state that many ticks before the end of
    /// the step. Fewer ticks than a policy step; 0 (the default) is the state reached.
    pub fn set_observation_delay(&mut self, ticks: usize) -> Result<()> {
        let t = self.params.timings;
        in_range(
            || "observation_delay_ticks".into(),
            ticks as f64,
            0.0,
            (t.ticks_per_step - 1) as f64,
        )?;
        self.observation_delay_steps = ticks * t.substeps;
        Ok(())
    }

    /// Replaces the actuators mid-episode (a servo that fails, a gain that changes).
    pub fn set_actuators(&mut self, actuators: &Actuators) -> Result<()> {
        actuators.validate()?;
        self.actuators = *actuators;
        Ok(())
    }

    /// The command `action` decodes to, and the decoder after it, without changing
    /// anything: the command is checked against the controller's limits.
    fn check(&self, action: &[f64]) -> Result<(ActionDecoder, Command)> {
        let mut decoder = self.decoder.clone();
        let cmd = decoder.decode(action)?;
        self.controller.check_command(&cmd)?;
        Ok((decoder, cmd))
    }

    /// Decodes `action` and queues its command: in force at once without latency, after
    /// `latency_ticks` ticks of the next [`drive`](Self::drive) otherwise. A rejected action
    /// (wrong length, NaN or infinite entries, a command outside the limits) changes nothing.
    pub fn apply(&mut self, action: &[f64]) -> Result<()> {
        let (decoder, cmd) = self.check(action)?;
        self.commit(decoder, cmd)
    }

    fn commit(&mut self, decoder: ActionDecoder, cmd: Command) -> Result<()> {
        self.decoder = decoder;
        if self.latency_ticks == 0 {
            self.controller.set_command(&cmd)?;
        } else {
            self.pending = Some(cmd);
        }
        Ok(())
    }

    /// Ticks the controller through one policy step and moves the servos; writes the
    /// set-points after every physics step into `out`, row-major
    /// `(ticks_per_step · substeps, 18)` [rad]. A pending command comes into force after
    /// `latency_ticks` ticks.
    pub fn drive(&mut self, out: &mut [f64]) -> Result<()> {
        let t = self.params.timings;
        if out.len() != t.physics_steps() * NUM_JOINTS {
            return Err(Error::InvalidConfig {
                field: "set-point buffer".into(),
                reason: format!(
                    "has {} entries, expected {}",
                    out.len(),
                    t.physics_steps() * NUM_JOINTS
                ),
            });
        }
        let mut angles = [0.0; NUM_JOINTS];
        let mut rows = out.chunks_exact_mut(NUM_JOINTS);
        for tick in 0..t.ticks_per_step {
            if tick == self.latency_ticks {
                if let Some(cmd) = self.pending.take() {
                    self.controller.set_command(&cmd)?;
                }
            }
            self.controller.tick(t.control_dt_s, &mut self.tick)?;
            for _ in 0..t.substeps {
                self.bank.follow(
                    self.controller.servos(),
                    &self.tick.servo_goals,
                    t.physics_dt_s,
                    &mut angles,
                );
                if let Some(row) = rows.next() {
                    row.copy_from_slice(&angles);
                }
            }
        }
        Ok(())
    }

    fn height(&self, x: f64, z: f64) -> f64 {
        z + x * self.params.task.slope_tan
    }

    /// Finishes a step from the physics: `states` are the state rows after each physics
    /// step (`(ticks_per_step · substeps, state_size)`, as `rollout` records them),
    /// `setpoints` the controls they were stepped with (from [`drive`](Self::drive)),
    /// `task_command` the command the task asks for now, `warned` whether the simulator
    /// warned during the step. Writes the observation into `obs`
    /// ([`EngineParams::observation_len`]; zeros if the physics diverged).
    #[allow(clippy::too_many_arguments)]
    pub fn finish(
        &mut self,
        states: &[f64],
        layout: &StateLayout,
        setpoints: &[f64],
        task_command: &[f64; TASK_COMMAND_LEN],
        imu: Option<&ImuReading>,
        warned: bool,
        obs: &mut [f64],
    ) -> Result<StepOutcome> {
        let steps = self.params.timings.physics_steps();
        let n_obs = self.params.observation_len();
        if states.len() != steps * layout.state_size
            || setpoints.len() != steps * NUM_JOINTS
            || obs.len() != n_obs
            || imu.is_some() != self.params.use_imu
        {
            return Err(Error::InvalidConfig {
                field: "finish buffers".into(),
                reason: format!(
                    "states {} (expected {}), setpoints {} (expected {}), observation {} \
                     (expected {n_obs}), IMU given {} (expected {})",
                    states.len(),
                    steps * layout.state_size,
                    setpoints.len(),
                    steps * NUM_JOINTS,
                    obs.len(),
                    imu.is_some(),
                    self.params.use_imu
                ),
            });
        }
        let last = &states[(steps - 1) * layout.state_size..];
        let diverged = warned || !last.iter().all(|v| v.is_finite());
        let gait = GaitKind::BUILT_IN
            .iter()
            .position(|g| *g == self.decoder.gait())
            .unwrap_or(GaitKind::BUILT_IN.len());
        let task = self.params.task;
        if diverged {
            obs.fill(0.0);
            return Ok(StepOutcome {
                terms: RewardTerms {
                    fall: -task.w_fall,
                    ..RewardTerms::default()
                },
                terminated: true,
                diverged: true,
                gait,
                ..StepOutcome::default()
            });
        }
        // Mechanical energy Σ|τ q̇| dt over the step.
        let mut energy = 0.0;
        for (row, ctrl) in states
            .chunks_exact(layout.state_size)
            .zip(setpoints.chunks_exact(NUM_JOINTS))
        {
            let q = &row[layout.qpos + FREE_QPOS..layout.qpos + FREE_QPOS + NUM_JOINTS];
            let qd = &row[layout.qvel + FREE_QVEL..layout.qvel + FREE_QVEL + NUM_JOINTS];
            let mut power = 0.0;
            for k in 0..NUM_JOINTS {
                power += (self.actuators.torque(k, q[k], qd[k], ctrl[k]) * qd[k]).abs();
            }
            energy += power;
        }
        energy *= self.params.timings.physics_dt_s;
        self.episode_energy_j += energy;

        // The observation: what the servos report of the state reached.
        let seen = steps - 1 - self.observation_delay_steps;
        let row = &states[seen * layout.state_size..(seen + 1) * layout.state_size];
        let q = &row[layout.qpos + FREE_QPOS..layout.qpos + FREE_QPOS + NUM_JOINTS];
        let qd = &row[layout.qvel + FREE_QVEL..layout.qvel + FREE_QVEL + NUM_JOINTS];
        let ctrl = &setpoints[seen * NUM_JOINTS..(seen + 1) * NUM_JOINTS];
        let mut angles = [0.0; NUM_JOINTS];
        let mut speeds = [0.0; NUM_JOINTS];
        let mut torques = [0.0; NUM_JOINTS];
        for k in 0..NUM_JOINTS {
            angles[k] = q[k];
            speeds[k] = qd[k];
            torques[k] = self.actuators.torque(k, q[k], qd[k], ctrl[k]);
        }
        let readings = readings_from_joints(
            self.controller.servos(),
            &angles,
            &speeds,
            &torques,
            task.stall_torque_nm,
        );
        assemble_observation(&self.controller, &readings, imu, task_command, obs).ok_or(
            Error::InvalidConfig {
                field: "observation buffer".into(),
                reason: "too short".into(),
            },
        )?;

        // The task.
        let body = Body::read(last, layout);
        let (roll, pitch, yaw) = body.euler();
        let height = self.height(body.x, body.z);
        let fell = height < task.fall_height_m
            || roll.abs() > task.fall_tilt_rad
            || pitch.abs() > task.fall_tilt_rad;
        let (s, c) = libm::sincos(yaw);
        let v_fwd = c * body.vx + s * body.vy;
        let v_side = -s * body.vx + c * body.vy;
        let (dx, dy) = (body.x - self.start_xy[0], body.y - self.start_xy[1]);
        let distance = libm::sqrt(dx * dx + dy * dy);
        let (ex, ey) = (v_fwd - task_command[0], v_side - task_command[1]);
        let eyaw = body.yaw_rate - task_command[2];
        let dh = height - self.h0;
        let terms = RewardTerms {
            velocity: task.w_velocity * libm::exp(-(ex * ex + ey * ey) / task.velocity_width),
            yaw: task.w_yaw * libm::exp(-(eyaw * eyaw) / task.yaw_width),
            energy: -task.w_energy * energy,
            stability: -task.w_stability
                * (roll * roll
                    + pitch * pitch
                    + (task.height_scale * dh) * (task.height_scale * dh)),
            fall: if fell { -task.w_fall } else { 0.0 },
        };
        let cot = if distance > 0.0 {
            self.episode_energy_j / (self.mass_kg * GRAVITY_M_S2 * distance)
        } else {
            0.0
        };
        Ok(StepOutcome {
            terms,
            terminated: fell,
            diverged: false,
            energy_j: energy,
            velocity: [v_fwd, v_side, body.yaw_rate],
            distance_m: distance,
            cost_of_transport: cot,
            gait,
        })
    }

    /// The observation at the start of an episode (after [`reset`](Self::reset)), from the
    /// joint positions and velocities and the controls in force.
    pub fn observe_reset(
        &self,
        qpos: &[f64],
        qvel: &[f64],
        ctrl: &[f64],
        task_command: &[f64; TASK_COMMAND_LEN],
        imu: Option<&ImuReading>,
        obs: &mut [f64],
    ) -> Result<()> {
        if qpos.len() != FREE_QPOS + NUM_JOINTS
            || qvel.len() != FREE_QVEL + NUM_JOINTS
            || ctrl.len() != NUM_JOINTS
            || obs.len() != self.params.observation_len()
            || imu.is_some() != self.params.use_imu
        {
            return Err(Error::InvalidConfig {
                field: "observe buffers".into(),
                reason: format!(
                    "qpos {}, qvel {}, ctrl {}, observation {}: expected 25, 24, 18, {}",
                    qpos.len(),
                    qvel.len(),
                    ctrl.len(),
                    obs.len(),
                    self.params.observation_len()
                ),
            });
        }
        let mut angles = [0.0; NUM_JOINTS];
        let mut speeds = [0.0; NUM_JOINTS];
        let mut torques = [0.0; NUM_JOINTS];
        for k in 0..NUM_JOINTS {
            angles[k] = qpos[FREE_QPOS + k];
            speeds[k] = qvel[FREE_QVEL + k];
            torques[k] = self.actuators.torque(k, angles[k], speeds[k], ctrl[k]);
        }
        let readings = readings_from_joints(
            self.controller.servos(),
            &angles,
            &speeds,
            &torques,
            self.params.task.stall_torque_nm,
        );
        assemble_observation(&self.controller, &readings, imu, task_command, obs).ok_or(
            Error::InvalidConfig {
                field: "observation buffer".into(),
                reason: "too short".into(),
            },
        )?;
        Ok(())
    }
}
