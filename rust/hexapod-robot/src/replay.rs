//! `hexapod replay`: a policy exported by `train/` runs in Rust on the robot.
//!
//! Every `policy_dt` (from the policy file's env options; 0.1 s by default) the core's
//! observation builder turns the latest servo telemetry into the observation the policy saw
//! in simulation, the task command (v_x, v_y, yaw rate: flags or stdin `vx= vy= yaw=`) is
//! appended, the policy acts, and `hexapod_core::action` decodes the action into the command
//! exactly as the environment does. The loop rate must be the env's `control_dt`.
//!
//! Watchdog: only a valid action resets the runtime's watchdog. The cycles between two
//! decisions, a decision whose action is refused (not finite, wrong length) and a decision
//! without an observation report nothing, so a policy that produces no valid action for
//! `watchdog_s` stops the gait like a stalled stdin does, within `watchdog_s` plus one
//! policy period of its last valid action; its next valid action resumes the walk.

use crate::config::RobotConfig;
use crate::error::Error;
use crate::runtime::{CommandSource, CycleView, SourceEvent};
use crate::source::FlagSource;
use hexapod_core::action::{ActionDecoder, ActionMode, ActionSpec};
use hexapod_core::controller::ControllerParams;
use hexapod_core::engine::{StepTimings, MAX_POLICY_DT_S, TASK_COMMAND_LEN};
use hexapod_core::observation::{build, ObservationLayout};
use hexapod_core::policy::Policy;
use hexapod_core::spec::PipelineSpec;
use serde_json::Value;
use std::time::Instant;

/// What turns an observation into an action in [-1, 1]: an exported [`Policy`], or a
/// stand-in (a test's failing policy).
pub trait Actor {
    /// Length of the observation it takes.
    fn obs_dim(&self) -> usize;
    /// Length of the action it returns.
    fn action_dim(&self) -> usize;
    /// Writes the action for `obs` into `action`; an error leaves the command in force.
    fn act(&mut self, obs: &[f64], action: &mut [f64]) -> hexapod_core::Result<()>;
}

impl Actor for Policy {
    fn obs_dim(&self) -> usize {
        Policy::obs_dim(self)
    }
    fn action_dim(&self) -> usize {
        Policy::action_dim(self)
    }
    fn act(&mut self, obs: &[f64], action: &mut [f64]) -> hexapod_core::Result<()> {
        Policy::act(self, obs, action)
    }
}

/// The policy as a command source.
pub struct PolicySource {
    actor: Box<dyn Actor + Send>,
    decoder: ActionDecoder,
    every: u64,
    obs: Vec<f64>,
    action: Vec<f64>,
    /// The task command and the stdin lines.
    pub input: FlagSource,
    duration_s: Option<f64>,
    /// Longest inference \[µs].
    pub act_max_us: f64,
    /// Actions taken.
    pub actions: u64,
    /// Decisions without a valid action (refused actions, missing observations).
    pub failures: u64,
    /// Decisions without a valid action since the last valid one.
    streak: u64,
}

/// Largest gait hysteresis (action scores lie in [-1, 1], so 2 never switches).
const MAX_GAIT_HYSTERESIS: f64 = 2.0;
/// How close `policy_dt` must be to a whole number of control periods (relative).
const PERIOD_TOLERANCE: f64 = 1e-9;

/// `[low, high]` inside `lo ..= hi` (the controller's limits), low ≤ high.
fn pair(v: &Value, key: &str, default: (f64, f64), lo: f64, hi: f64) -> Result<(f64, f64), Error> {
    let bad = |shown: &Value| Error::PolicyKwarg {
        key: key.into(),
        value: shown.to_string(),
        expected: format!("[low, high] with {lo} <= low <= high <= {hi}"),
    };
    match v.get(key) {
        None => Ok(default),
        Some(Value::Array(a)) if a.len() == 2 => match (a[0].as_f64(), a[1].as_f64()) {
            (Some(l), Some(h)) if lo <= l && l <= h && h <= hi => Ok((l, h)),
            _ => Err(bad(&Value::Array(a.clone()))),
        },
        Some(other) => Err(bad(other)),
    }
}

/// A number in `lo ..= hi`.
fn number(v: &Value, key: &str, default: f64, lo: f64, hi: f64) -> Result<f64, Error> {
    match v.get(key) {
        None => Ok(default),
        Some(x) => match x.as_f64() {
            Some(n) if lo <= n && n <= hi => Ok(n),
            _ => Err(Error::PolicyKwargRange {
                key: key.into(),
                value: x.to_string(),
                min: lo,
                max: hi,
            }),
        },
    }
}

/// The metadata key of a policy file's pipeline spec (TOML, `hexapod_core::spec`).
pub const SPEC_KEY: &str = "pipeline_spec";

/// Checks the pipeline spec a policy was trained with (if its file carries one) against the
/// robot config: they must agree on the controller, the servo encoding and the action table,
/// or the error names the first field where they differ.
pub fn check_spec(policy: &Policy, cfg: &RobotConfig) -> Result<(), Error> {
    let Some(text) = policy.metadata(SPEC_KEY) else {
        return Ok(());
    };
    let trained = PipelineSpec::from_toml(text).map_err(Error::PolicySpec)?;
    match trained.first_difference(&cfg.pipeline_spec(&trained)) {
        None => Ok(()),
        Some(difference) => Err(Error::PipelineDiffers { difference }),
    }
}

impl PolicySource {
    /// Loads the policy and checks that it can run on this robot at `period_s`.
    pub fn new(
        policy: Policy,
        period_s: f64,
        input: FlagSource,
        duration_s: Option<f64>,
    ) -> Result<Self, Error> {
        let kwargs: Value = match policy.metadata("env_kwargs") {
            Some(s) => serde_json::from_str(s).map_err(Error::PolicyKwargs)?,
            None => Value::Object(Default::default()),
        };
        let Value::Object(options) = &kwargs else {
            return Err(Error::PolicyKwarg {
                key: String::new(),
                value: kwargs.to_string(),
                expected: "an object".into(),
            });
        };
        for flag in ["use_imu", "privileged_obs"] {
            match options.get(flag) {
                None | Some(Value::Bool(false)) => {}
                Some(Value::Bool(true)) => return Err(Error::PolicyNeeds { flag }),
                Some(other) => {
                    return Err(Error::PolicyKwarg {
                        key: flag.into(),
                        value: other.to_string(),
                        expected: "a bool".into(),
                    })
                }
            }
        }
        let defaults = ActionSpec::default();
        let mode = match options.get("action_mode") {
            None => ActionMode::PerLeg,
            Some(Value::String(m)) if m == "per_leg" => ActionMode::PerLeg,
            Some(Value::String(m)) if m == "shared" => ActionMode::Shared,
            Some(other) => {
                return Err(Error::PolicyKwarg {
                    key: "action_mode".into(),
                    value: other.to_string(),
                    expected: "\"per_leg\" or \"shared\"".into(),
                })
            }
        };
        let params = ControllerParams::default();
        let max_step = params.limits.max_step_size_m;
        let max_height = params.trajectory.max_step_height_m;
        let (f_lo, f_hi) = params.limits.frequency_range_hz;
        let spec = ActionSpec {
            mode,
            step_size_range_m: pair(
                &kwargs,
                "step_size_range",
                defaults.step_size_range_m,
                0.0,
                max_step,
            )?,
            step_height_range_m: pair(
                &kwargs,
                "step_height_range",
                defaults.step_height_range_m,
                0.0,
                max_height,
            )?,
            frequency_range_hz: pair(
                &kwargs,
                "frequency_range",
                defaults.frequency_range_hz,
                f_lo,
                f_hi,
            )?,
            gait_hysteresis: number(
                &kwargs,
                "gait_hysteresis",
                defaults.gait_hysteresis,
                0.0,
                MAX_GAIT_HYSTERESIS,
            )?,
        };
        let (dt_lo, dt_hi) = (
            period_s * (1.0 - PERIOD_TOLERANCE),
            period_s * (1.0 + PERIOD_TOLERANCE),
        );
        let control_dt = number(&kwargs, "control_dt", period_s, dt_lo, dt_hi).map_err(|_| {
            Error::ControlDt {
                trained: kwargs
                    .get("control_dt")
                    .map_or(Value::Null, Clone::clone)
                    .to_string(),
                loop_hz: 1.0 / period_s,
            }
        })?;
        let default_policy_dt = StepTimings::default().policy_dt_s();
        let policy_dt = number(
            &kwargs,
            "policy_dt",
            default_policy_dt,
            control_dt,
            MAX_POLICY_DT_S,
        )?;
        let ticks = policy_dt / control_dt;
        if (ticks - ticks.round()).abs() > PERIOD_TOLERANCE * ticks {
            return Err(Error::PolicyDt {
                policy_dt,
                control_dt,
            });
        }
        let every = ticks.round() as u64;
        Self::with_actor(Box::new(policy), spec, every, input, duration_s)
    }

    /// A source around any [`Actor`]: decides every `every` cycles and decodes with `spec`.
    pub fn with_actor(
        actor: Box<dyn Actor + Send>,
        spec: ActionSpec,
        every: u64,
        input: FlagSource,
        duration_s: Option<f64>,
    ) -> Result<Self, Error> {
        let policy = actor;
        let obs_len = ObservationLayout { imu: false }.len() + TASK_COMMAND_LEN;
        if policy.obs_dim() != obs_len {
            return Err(Error::ObservationSize {
                policy: policy.obs_dim(),
                robot: obs_len,
            });
        }
        if policy.action_dim() != spec.len() {
            return Err(Error::ActionSize {
                policy: policy.action_dim(),
                spec: spec.len(),
            });
        }
        Ok(PolicySource {
            action: vec![0.0; policy.action_dim()],
            obs: vec![0.0; obs_len],
            actor: policy,
            decoder: ActionDecoder::new(spec),
            every: every.max(1),
            input,
            duration_s,
            act_max_us: 0.0,
            actions: 0,
            failures: 0,
            streak: 0,
        })
    }
}

impl CommandSource for PolicySource {
    fn poll(&mut self, view: &CycleView<'_>) -> SourceEvent {
        if self.duration_s.is_some_and(|d| view.t_s >= d) {
            return SourceEvent::End;
        }
        let lines = self.input.drain(view.controller);
        if lines == SourceEvent::End {
            return SourceEvent::End;
        }
        if view.cycle % self.every != 0 {
            // Between decisions: nothing new, and not a sign of life (the watchdog counts
            // from the last valid action).
            return SourceEvent::Idle;
        }
        let t0 = Instant::now();
        let n = ObservationLayout { imu: false }.len();
        if build(
            view.controller,
            view.map,
            view.readings,
            None,
            &mut self.obs[..n],
        )
        .is_none()
        {
            self.failures += 1;
            self.streak += 1;
            return SourceEvent::Idle;
        }
        self.obs[n..n + 3].copy_from_slice(&self.input.task);
        let result = self
            .actor
            .act(&self.obs, &mut self.action)
            .and_then(|_| self.decoder.decode(&self.action));
        self.act_max_us = self.act_max_us.max(t0.elapsed().as_secs_f64() * 1e6);
        match result {
            Ok(cmd) => {
                if self.streak > 0 {
                    eprintln!("policy: a valid action again after {} refused", self.streak);
                    self.streak = 0;
                }
                self.actions += 1;
                SourceEvent::Command(cmd)
            }
            Err(e) => {
                // A refused action leaves the command in force and is not a sign of life:
                // the watchdog stops a policy that keeps failing. Only the first refusal
                // of a streak is printed.
                self.failures += 1;
                self.streak += 1;
                if self.streak == 1 {
                    eprintln!("policy: action refused: {e}");
                }
                SourceEvent::Idle
            }
        }
    }
    fn task(&self) -> Option<[f64; 3]> {
        Some(self.input.task)
    }
}
