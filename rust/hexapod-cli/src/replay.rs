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

use crate::runtime::{CommandSource, CycleView, SourceEvent};
use crate::source::FlagSource;
use hexapod_core::action::{ActionDecoder, ActionMode, ActionSpec};
use hexapod_core::observation::{build, ObservationLayout};
use hexapod_core::policy::Policy;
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
    /// Longest inference [µs].
    pub act_max_us: f64,
    /// Actions taken.
    pub actions: u64,
    /// Decisions without a valid action (refused actions, missing observations).
    pub failures: u64,
    /// Decisions without a valid action since the last valid one.
    streak: u64,
}

fn pair(v: &Value, key: &str, default: (f64, f64)) -> Result<(f64, f64), String> {
    match v.get(key) {
        None => Ok(default),
        Some(Value::Array(a)) if a.len() == 2 => match (a[0].as_f64(), a[1].as_f64()) {
            (Some(lo), Some(hi)) if lo <= hi => Ok((lo, hi)),
            _ => Err(format!("env_kwargs.{key} = {a:?}: expected [low, high]")),
        },
        Some(other) => Err(format!("env_kwargs.{key} = {other}: expected [low, high]")),
    }
}

fn number(v: &Value, key: &str, default: f64) -> Result<f64, String> {
    match v.get(key) {
        None => Ok(default),
        Some(x) => x
            .as_f64()
            .ok_or_else(|| format!("env_kwargs.{key} = {x}: expected a number")),
    }
}

impl PolicySource {
    /// Loads the policy and checks that it can run on this robot at `period_s`.
    pub fn new(
        policy: Policy,
        period_s: f64,
        input: FlagSource,
        duration_s: Option<f64>,
    ) -> Result<Self, String> {
        let kwargs: Value = match policy.metadata("env_kwargs") {
            Some(s) => serde_json::from_str(s).map_err(|e| format!("policy env_kwargs: {e}"))?,
            None => Value::Object(Default::default()),
        };
        for flag in ["use_imu", "privileged_obs"] {
            if kwargs.get(flag).and_then(Value::as_bool) == Some(true) {
                return Err(format!(
                    "the policy was trained with {flag}=True: the robot runtime has no IMU \
                     driver and no privileged state"
                ));
            }
        }
        let defaults = ActionSpec::default();
        let mode = match kwargs.get("action_mode").and_then(Value::as_str) {
            None | Some("per_leg") => ActionMode::PerLeg,
            Some("shared") => ActionMode::Shared,
            Some(other) => return Err(format!("env_kwargs.action_mode = {other:?}")),
        };
        let spec = ActionSpec {
            mode,
            step_size_range_m: pair(&kwargs, "step_size_range", defaults.step_size_range_m)?,
            step_height_range_m: pair(&kwargs, "step_height_range", defaults.step_height_range_m)?,
            frequency_range_hz: pair(&kwargs, "frequency_range", defaults.frequency_range_hz)?,
            gait_hysteresis: number(&kwargs, "gait_hysteresis", defaults.gait_hysteresis)?,
        };
        let control_dt = number(&kwargs, "control_dt", 0.02)?;
        let policy_dt = number(&kwargs, "policy_dt", 0.1)?;
        if (control_dt - period_s).abs() > 1e-9 {
            return Err(format!(
                "the policy was trained at control_dt = {control_dt} s; set loop_hz = {} in the config (now {})",
                1.0 / control_dt,
                1.0 / period_s
            ));
        }
        let every = (policy_dt / control_dt).round().max(1.0) as u64;
        Self::with_actor(Box::new(policy), spec, every, input, duration_s)
    }

    /// A source around any [`Actor`]: decides every `every` cycles and decodes with `spec`.
    pub fn with_actor(
        actor: Box<dyn Actor + Send>,
        spec: ActionSpec,
        every: u64,
        input: FlagSource,
        duration_s: Option<f64>,
    ) -> Result<Self, String> {
        let policy = actor;
        let obs_len = ObservationLayout { imu: false }.len() + 3;
        if policy.obs_dim() != obs_len {
            return Err(format!(
                "the policy takes {} observations; the robot provides {obs_len} (servos, CPG, command, task)",
                policy.obs_dim()
            ));
        }
        if policy.action_dim() != spec.len() {
            return Err(format!(
                "the policy returns {} actions; its action_mode needs {}",
                policy.action_dim(),
                spec.len()
            ));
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
}
