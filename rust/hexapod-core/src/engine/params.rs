//! The engine's parameters and results: timings, the task, the state layout, the actuators,
//! the reward terms and a step's outcome.

use crate::action::ActionSpec;
use crate::controller::Controller;
use crate::error::{in_range, Error, Result};
use crate::observation::ObservationLayout;
use crate::NUM_JOINTS;
use serde::{Deserialize, Serialize};

use super::{MAX_STEPS_PER_POLICY_STEP, NUM_REWARD_TERMS, TASK_COMMAND_LEN};

/// Longest policy step \[s].
pub const MAX_POLICY_DT_S: f64 = 10.0;

/// Timings of a policy step.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct StepTimings {
    /// Servo command period: one controller tick \[s] (the robot runtime's cycle).
    pub control_dt_s: f64,
    /// Physics step \[s].
    pub physics_dt_s: f64,
    /// Controller ticks per policy step (`policy_dt_s / control_dt_s`).
    pub ticks_per_step: usize,
    /// Physics steps per controller tick (`control_dt_s / physics_dt_s`).
    pub substeps: usize,
}

impl Default for StepTimings {
    /// 50 Hz servo commands, 2.5 ms physics, a policy decision every 0.1 s. The physics
    /// step is the coarsest that keeps every held command of `scripts/physics_accuracy.py`
    /// within its check against 2 ms (`results/physics_accuracy/physics_accuracy.md`);
    /// `physics_dt_s = 0.002` is that reference.
    fn default() -> Self {
        StepTimings {
            control_dt_s: 0.02,
            physics_dt_s: 0.0025,
            ticks_per_step: 5,
            substeps: 8,
        }
    }
}

impl StepTimings {
    /// The timings of `physics_dt_s`, `control_dt_s` and `policy_dt_s` \[s]: `control_dt_s` must be a
    /// whole multiple of `physics_dt_s` and `policy_dt_s` of `control_dt_s`.
    pub fn from_periods(physics_dt_s: f64, control_dt_s: f64, policy_dt_s: f64) -> Result<Self> {
        in_range(|| "timings.physics_dt_s".into(), physics_dt_s, 1e-5, 0.1)?;
        in_range(
            || "timings.control_dt_s".into(),
            control_dt_s,
            physics_dt_s,
            1.0,
        )?;
        in_range(
            || "policy_dt_s".into(),
            policy_dt_s,
            control_dt_s,
            MAX_POLICY_DT_S,
        )?;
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
            substeps: whole(
                ("timings.control_dt_s", control_dt_s),
                ("timings.physics_dt_s", physics_dt_s),
            )?,
            ticks_per_step: whole(
                ("policy_dt_s", policy_dt_s),
                ("timings.control_dt_s", control_dt_s),
            )?,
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
        let control = self.substeps as f64 * self.physics_dt_s;
        if (control - self.control_dt_s).abs() > 1e-9 * self.control_dt_s {
            return Err(Error::InvalidConfig {
                field: "timings.substeps".into(),
                reason: format!(
                    "substeps ({}) × physics_dt_s ({}) = {control} must equal control_dt_s ({})",
                    self.substeps, self.physics_dt_s, self.control_dt_s
                ),
            });
        }
        Ok(())
    }

    /// Physics steps per policy step.
    pub fn physics_steps(&self) -> usize {
        self.ticks_per_step * self.substeps
    }

    /// The policy period \[s].
    pub fn policy_dt_s(&self) -> f64 {
        self.control_dt_s * self.ticks_per_step as f64
    }
}

/// The command-tracking task: reward weights and kernel widths, the fall test.
///
/// | term | value |
/// |---|---|
/// | `reward_velocity` | `w_velocity · exp(−‖v̄_xy − v_cmd‖² / velocity_width)` |
/// | `reward_yaw` | `w_yaw · exp(−(ω̄_z − ω_cmd)² / yaw_width)` |
/// | `reward_energy` | `−w_energy · ∫ Σ P_k dt` over the step \[J], `P_k` the electrical power of servo k (`ax12::power`, from its drive: the actuator's torque less the actuator's own velocity term, the joint's damping being the back-EMF line) |
/// | `reward_stability` | `−w_stability · (roll² + pitch² + (height_scale · Δh)²)` |
/// | `reward_fall` | `−w_fall` on the step that ends in a fall |
///
/// `v̄` and `ω̄` are the body's velocity in its yaw frame and its yaw rate averaged over the
/// policy step's physics states (what a user measures as distance over time; a stride's
/// own oscillation does not count as a tracking error); roll, pitch and `Δh`, the height
/// change since the episode's start, are taken at the step's end.
///
/// ## Kernel widths from the command envelope
/// A tracking kernel `exp(−e²/σ²)` only tells controllers apart if `σ` is small against the
/// commands: a robot that stands still while asked for `v` keeps `exp(−v²/σ²)` of the term.
/// Averaged over commands uniform in `[0, v_max]` that is
/// `(σ/v_max) · (√π/2) · erf(v_max/σ)`; legged_gym and Isaac Lab use `σ² = 0.25 · v_max²`
/// (0.25 (m/s)² for ±1 m/s), where a standing robot keeps 44 % and a robot that reaches half
/// the commanded speed 75 %. The defaults take the same ratio of this robot's envelope, the
/// env's default command ranges (speeds 0–0.15 m/s, yaw rates ±0.4 rad/s):
/// `velocity_width = 0.25 · 0.15² = 0.005625 (m/s)²` (σ = 0.075 m/s) and
/// `yaw_width = 0.25 · 0.4² = 0.04 (rad/s)²` (σ = 0.2 rad/s), so ignoring a 0.3 rad/s
/// turn keeps only `exp(−2.25)` = 11 % of the yaw term. Narrower or wider command ranges
/// should scale both by the square of their largest command.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TaskParams {
    /// Weight of the velocity-tracking term.
    pub w_velocity: f64,
    /// Weight of the yaw-rate-tracking term.
    pub w_yaw: f64,
    /// Weight of the energy term [1/J] (electrical energy).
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
    /// A fall: the body below this height above the ground \[m] ...
    pub fall_height_m: f64,
    /// ... or tilted (roll or pitch) beyond this angle \[rad].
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
            w_energy: 0.02,
            w_stability: 0.2,
            w_fall: 10.0,
            // 0.25 · 0.15² and 0.25 · 0.4² (the struct's doc).
            velocity_width: 0.005625,
            yaw_width: 0.04,
            height_scale: 100.0,
            fall_height_m: 0.04,
            fall_tilt_rad: 60f64.to_radians(),
            slope_tan: 0.0,
            stall_torque_nm: ax12::STALL_TORQUE_NM,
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
    /// Index of qpos\[0] in a row.
    pub qpos: usize,
    /// Index of qvel\[0] in a row.
    pub qvel: usize,
}

/// Entries of the free joint in qpos.
pub(super) const FREE_QPOS: usize = 7;
/// Entries of the free joint in qvel.
pub(super) const FREE_QVEL: usize = 6;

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

/// Everything a [`PolicyStep`](crate::engine::PolicyStep) is built from.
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
                "action.step_size_range_m",
                a.step_size_range_m,
                0.0,
                limits.max_step_size_m,
            ),
            (
                "action.step_height_range_m",
                a.step_height_range_m,
                0.0,
                h_max,
            ),
            (
                "action.frequency_range_hz",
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
    /// In the order of [`REWARD_TERM_NAMES`](crate::engine::REWARD_TERM_NAMES).
    pub fn as_array(&self) -> [f64; NUM_REWARD_TERMS] {
        [
            self.velocity,
            self.yaw,
            self.energy,
            self.stability,
            self.fall,
        ]
    }

    /// The reward: the sum of the terms, in the order of [`REWARD_TERM_NAMES`](crate::engine::REWARD_TERM_NAMES).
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
    /// Electrical energy of the step \[J] (`ax12::power`).
    pub energy_j: f64,
    /// The measured v_x, v_y [m/s] in the body's yaw frame (x forward, z up, rotated by
    /// the body's yaw only) and yaw rate [rad/s], averaged over the step's physics states.
    pub velocity: [f64; 3],
    /// Horizontal distance from the episode's start \[m].
    pub distance_m: f64,
    /// Electrical energy of the episode so far / (m g distance) (0 before the body has
    /// moved).
    pub cost_of_transport: f64,
    /// Index of the gait in force in [`POSTURE_GAITS`](crate::action::POSTURE_GAITS): the
    /// built-in gaits of Table 2, then 4 for the four-leg gait (5: a custom gait).
    pub gait: usize,
}

impl StepOutcome {
    /// The names of [`StepOutcome::stats_row`]'s columns: the reward terms, the reward, the
    /// termination and divergence flags (0 or 1), the energy \[J], v_x, v_y [m/s], the yaw
    /// rate [rad/s], the distance \[m], the cost of transport and the gait's index.
    pub const STATS_NAMES: [&'static str; 15] = [
        "reward_velocity",
        "reward_yaw",
        "reward_energy",
        "reward_stability",
        "reward_fall",
        "reward",
        "terminated",
        "sim_diverged",
        "energy",
        "velocity_x",
        "velocity_y",
        "yaw_rate",
        "distance",
        "cost_of_transport",
        "gait",
    ];

    /// The outcome as one row of numbers, in the order of [`StepOutcome::STATS_NAMES`].
    pub fn stats_row(&self) -> [f64; 15] {
        let t = self.terms.as_array();
        [
            t[0],
            t[1],
            t[2],
            t[3],
            t[4],
            self.terms.total(),
            f64::from(u8::from(self.terminated)),
            f64::from(u8::from(self.diverged)),
            self.energy_j,
            self.velocity[0],
            self.velocity[1],
            self.velocity[2],
            self.distance_m,
            self.cost_of_transport,
            self.gait as f64,
        ]
    }
}
