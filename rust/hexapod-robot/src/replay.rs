//! `hexapod replay`: a policy exported by `train/` runs in Rust on the robot.
//!
//! Every policy step (the `[timings]` of the pipeline spec in the policy file: 5 cycles of
//! 0.02 s by default) the core's [`PolicyIo`], the one the simulation steps with, turns the
//! latest servo telemetry and the task command (v_x, v_y, yaw rate: flags or stdin `vx= vy=
//! yaw=`) into the observation the policy saw in simulation, the policy acts, and the same
//! [`PolicyIo`] decodes the action into the command and checks it against the controller's
//! limits, exactly as the environment does. The action table comes from the spec too; the
//! loop rate must be the spec's control rate.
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
use hexapod_core::action::ActionSpec;
use hexapod_core::engine::PolicyIo;
use hexapod_core::policy::Policy;
use hexapod_core::spec::PipelineSpec;
use std::time::Instant;

/// The task command a replay starts with unless told another: v_x 0.05 m/s forward, v_y 0
/// and yaw rate 0 (`hexapod replay --vx --vy --yaw`, `RealHexapodEnv(task_command=...)`).
pub const DEFAULT_TASK_COMMAND: [f64; 3] = [0.05, 0.0, 0.0];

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
    io: PolicyIo,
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

/// How close the policy's control period must be to the loop's (relative).
const PERIOD_TOLERANCE: f64 = 1e-9;

/// The metadata key of a policy file's pipeline spec (TOML, `hexapod_core::spec`).
pub const SPEC_KEY: &str = "pipeline_spec";

/// The pipeline spec a policy was trained with: the metadata every file `train.export`
/// writes carries, checked by the core. A file without one is refused, naming its format.
pub fn trained_spec(policy: &Policy) -> Result<PipelineSpec, Error> {
    let Some(text) = policy.metadata(SPEC_KEY) else {
        return Err(Error::PolicyWithoutSpec {
            version: policy.metadata("version").unwrap_or("?").to_string(),
        });
    };
    let spec = PipelineSpec::from_toml(text).map_err(Error::PolicySpec)?;
    spec.validate().map_err(Error::PolicySpec)?;
    Ok(spec)
}

/// The pipeline spec a policy trained with `trained` runs with on this robot: `trained`
/// itself, once the config agrees with it on the controller, the servo encoding and the
/// action table (else the error names the first field where they differ), it needs no IMU,
/// and its control period is the config's loop period.
pub fn runnable_spec(trained: &PipelineSpec, cfg: &RobotConfig) -> Result<PipelineSpec, Error> {
    if let Some(difference) = trained.first_difference(&cfg.pipeline_spec(trained)) {
        return Err(Error::PipelineDiffers { difference });
    }
    if trained.use_imu {
        return Err(Error::PolicyNeeds { flag: "use_imu" });
    }
    let (trained_dt, period) = (trained.timings.control_dt_s, cfg.period_s());
    if ((trained_dt - period) / period).abs() > PERIOD_TOLERANCE {
        return Err(Error::ControlDt {
            trained: trained_dt,
            loop_hz: 1.0 / period,
        });
    }
    Ok(*trained)
}

impl PolicySource {
    /// Loads the policy and checks that it can run on the robot of `cfg`: its action table,
    /// observation and policy period are those of the pipeline spec it carries (the one
    /// carrier of how it was trained, [`runnable_spec`]).
    pub fn new(
        policy: Policy,
        cfg: &RobotConfig,
        input: FlagSource,
        duration_s: Option<f64>,
    ) -> Result<Self, Error> {
        let spec = runnable_spec(&trained_spec(&policy)?, cfg)?;
        Self::with_actor(
            Box::new(policy),
            spec.action,
            spec.timings.ticks_per_step as u64,
            input,
            duration_s,
        )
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
        let io = PolicyIo::new(spec, false);
        let obs_len = io.observation_len();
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
            io,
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
        let observed = self.io.observe(
            view.controller,
            view.readings,
            None,
            &self.input.task,
            &mut self.obs,
        );
        if observed.is_err() {
            self.failures += 1;
            self.streak += 1;
            return SourceEvent::Idle;
        }
        let result = self
            .actor
            .act(&self.obs, &mut self.action)
            .and_then(|_| self.io.decide(view.controller, &self.action));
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
