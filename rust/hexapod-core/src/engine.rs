//! The policy-step engine: everything of one simulated policy step that is not physics, in
//! one place, for one robot ([`PolicyStep`]) or many stepped together ([`BatchEngine`]).
//!
//! A policy step of the simulation is three calls:
//! 1. [`PolicyStep::apply`] and [`PolicyStep::drive`] (one call for a batch:
//!    [`BatchEngine::act`]): the action is decoded ([`crate::action`]), checked against the
//!    controller's limits, queued for the command latency, and the controller ticks
//!    `ticks_per_step` times; after each tick the simulated AX-12A servos
//!    ([`crate::servo::ServoBank`]) move their set-points for `substeps` physics steps. The
//!    set-points of the whole step come out, `(ticks_per_step · substeps, 18)` \[rad]: the core
//!    is open-loop within a policy step, so they are known before the physics runs.
//! 2. the physics steps the set-points (MuJoCo's `rollout`, outside this crate);
//! 3. [`PolicyStep::finish`] ([`BatchEngine::finish`]): from the recorded physics states,
//!    the electrical energy of the step (`ax12::power`), the body's velocity averaged over
//!    the step, its height and tilt at the end, the reward
//!    terms ([`TaskParams`]), the fall test, and the observation: the servo readings the
//!    simulated servos report ([`crate::servo::readings_from_joints`]), the core's
//!    observation ([`crate::observation`]) and the task command after it.
//!
//! The observation a policy sees and the command its action decodes to come from one place,
//! [`PolicyIo`], for the simulation and the robot.

use crate::controller::{Command, Controller, TickOutput};
use crate::error::{in_range, Error, Result};
use crate::gait::GaitKind;
use crate::observation::ImuReading;
use crate::servo::{readings_from_joints, ServoBank};
use crate::NUM_JOINTS;

mod batch;
mod params;
mod policy_io;
#[cfg(test)]
mod tests;

pub use batch::{imu_reading, BatchEngine};
pub use params::{
    Actuators, EngineParams, RewardTerms, StateLayout, StepOutcome, StepTimings, TaskParams,
    MAX_POLICY_DT_S,
};
use params::{FREE_QPOS, FREE_QVEL};
pub use policy_io::{Decision, PolicyIo};

/// Length of the task command appended to the core observation: v_x, v_y [m/s] in the
/// body's yaw frame (x forward, z up, rotated by the body's yaw only) and the yaw rate [rad/s].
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

/// One simulated robot's policy step: controller, action decoder, command-latency queue,
/// simulated servos, task state and observation builder.
///
/// Built from a pipeline spec; an action in, the step's servo set-points out:
/// ```
/// use hexapod_core::controller::Controller;
/// use hexapod_core::engine::{Actuators, PolicyStep};
/// use hexapod_core::kinematics::RobotGeometry;
/// use hexapod_core::spec::PipelineSpec;
///
/// let spec = PipelineSpec::default();
/// let controller = spec.controller(&RobotGeometry::paper())?;
/// let params = spec.engine_params();
/// let mut step = PolicyStep::new(controller, params, 1.4)?;
/// let mut qpos = [0.0; 25]; // the free body (position, unit quaternion), then 18 joints
/// qpos[2] = 0.1;
/// qpos[3] = 1.0;
/// step.reset(&qpos, &Actuators::default(), 0)?;
///
/// // Per-leg mode: 4 gait scores, 6 step sizes, 6 step heights, direction, turn, frequency.
/// let mut action = vec![0.0; params.action.len()];
/// action[3] = 1.0; // the gait scores: wave, tetrapod, rice, tripod
/// step.apply(&action)?;
/// let mut setpoints = vec![0.0; params.timings.physics_steps() * 18];
/// step.drive(&mut setpoints)?; // [rad], one row of 18 per physics step
/// assert!(setpoints.iter().all(|q| q.is_finite()));
///
/// // A rejected action (here a NaN) names the entry and changes nothing.
/// action[4] = f64::NAN;
/// assert!(step.apply(&action).is_err());
/// # Ok::<(), hexapod_core::Error>(())
/// ```
#[derive(Debug, Clone)]
pub struct PolicyStep {
    params: EngineParams,
    template: Controller,
    controller: Controller,
    io: PolicyIo,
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
            io: PolicyIo::new(params.action, params.use_imu),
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
        self.io.gait()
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
        self.io.reset();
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

    /// The command `action` decodes to, checked against the controller's limits, without
    /// changing anything ([`PolicyIo::check`]).
    fn check(&self, action: &[f64]) -> Result<Decision> {
        self.io.check(&self.controller, action)
    }

    /// Decodes `action` and queues its command: in force at once without latency, after
    /// `latency_ticks` ticks of the next [`drive`](Self::drive) otherwise. A rejected action
    /// (wrong length, NaN or infinite entries, a command outside the limits) changes nothing.
    pub fn apply(&mut self, action: &[f64]) -> Result<()> {
        let decision = self.check(action)?;
        self.commit(decision)
    }

    fn commit(&mut self, decision: Decision) -> Result<()> {
        let cmd = self.io.commit(decision);
        if self.latency_ticks == 0 {
            self.controller.set_command(&cmd)?;
        } else {
            self.pending = Some(cmd);
        }
        Ok(())
    }

    /// Ticks the controller through one policy step and moves the servos; writes the
    /// set-points after every physics step into `out`, row-major
    /// `(ticks_per_step · substeps, 18)` \[rad]. A pending command comes into force after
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
        // Every state of the step counts: the task averages the velocity over all of them.
        let diverged = warned || !states.iter().all(|v| v.is_finite());
        let gait = crate::action::POSTURE_GAITS
            .iter()
            .position(|g| *g == self.io.gait())
            .unwrap_or(crate::action::POSTURE_GAITS.len());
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
        // Electrical energy Σ P(τ, q̇) dt over the step (the AX-12A's motor model,
        // `ax12::power`), and the body's velocity averaged over the step's states.
        let mut energy = 0.0;
        let mut mean_velocity = [0.0; 3];
        for (row, ctrl) in states
            .chunks_exact(layout.state_size)
            .zip(setpoints.chunks_exact(NUM_JOINTS))
        {
            let q = &row[layout.qpos + FREE_QPOS..layout.qpos + FREE_QPOS + NUM_JOINTS];
            let qd = &row[layout.qvel + FREE_QVEL..layout.qvel + FREE_QVEL + NUM_JOINTS];
            let mut power = 0.0;
            for k in 0..NUM_JOINTS {
                // The actuator's torque less its own velocity term is the motor's drive
                // (the joint's damping is the back-EMF line): `ax12::power`.
                let drive = self.actuators.torque(k, q[k], qd[k], ctrl[k])
                    - self.actuators.bias2[k] * qd[k];
                power += ax12::electrical_power_of_drive_w(drive, qd[k]);
            }
            energy += power;
            let b = Body::read(row, layout);
            let (s, c) = libm::sincos(b.euler().2);
            mean_velocity[0] += c * b.vx + s * b.vy;
            mean_velocity[1] += -s * b.vx + c * b.vy;
            mean_velocity[2] += b.yaw_rate;
        }
        energy *= self.params.timings.physics_dt_s;
        self.episode_energy_j += energy;
        for v in mean_velocity.iter_mut() {
            *v /= steps as f64;
        }

        // The observation: what the servos report of the state reached.
        let seen = steps - 1 - self.observation_delay_steps;
        let row = &states[seen * layout.state_size..(seen + 1) * layout.state_size];
        self.observe(
            &row[layout.qpos + FREE_QPOS..layout.qpos + FREE_QPOS + NUM_JOINTS],
            &row[layout.qvel + FREE_QVEL..layout.qvel + FREE_QVEL + NUM_JOINTS],
            &setpoints[seen * NUM_JOINTS..(seen + 1) * NUM_JOINTS],
            task_command,
            imu,
            obs,
        )?;

        // The task.
        let body = Body::read(last, layout);
        let (roll, pitch, _) = body.euler();
        let height = self.height(body.x, body.z);
        let fell = height < task.fall_height_m
            || roll.abs() > task.fall_tilt_rad
            || pitch.abs() > task.fall_tilt_rad;
        let [v_fwd, v_side, yaw_rate] = mean_velocity;
        let (dx, dy) = (body.x - self.start_xy[0], body.y - self.start_xy[1]);
        let distance = libm::sqrt(dx * dx + dy * dy);
        let (ex, ey) = (v_fwd - task_command[0], v_side - task_command[1]);
        let eyaw = yaw_rate - task_command[2];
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
            velocity: mean_velocity,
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
        self.observe(
            &qpos[FREE_QPOS..],
            &qvel[FREE_QVEL..],
            ctrl,
            task_command,
            imu,
            obs,
        )
    }

    /// The observation of joint angles `q`, speeds `qd` (18 each) under the controls
    /// `ctrl`: the readings the simulated servos report (loads from the actuators'
    /// torques), the core's observation and the task command, into `obs`.
    fn observe(
        &self,
        q: &[f64],
        qd: &[f64],
        ctrl: &[f64],
        task_command: &[f64; TASK_COMMAND_LEN],
        imu: Option<&ImuReading>,
        obs: &mut [f64],
    ) -> Result<()> {
        let angles: [f64; NUM_JOINTS] = core::array::from_fn(|k| q[k]);
        let speeds: [f64; NUM_JOINTS] = core::array::from_fn(|k| qd[k]);
        let torques: [f64; NUM_JOINTS] =
            core::array::from_fn(|k| self.actuators.torque(k, q[k], qd[k], ctrl[k]));
        let readings = readings_from_joints(
            self.controller.servos(),
            &angles,
            &speeds,
            &torques,
            self.params.task.stall_torque_nm,
        );
        self.io
            .observe(&self.controller, &readings, imu, task_command, obs)?;
        Ok(())
    }
}
