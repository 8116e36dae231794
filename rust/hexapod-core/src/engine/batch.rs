//! [`BatchEngine`]: N [`PolicyStep`]s stepped in one call, spread over threads with rayon.
//! Each robot's numbers equal those of a [`PolicyStep`] stepped alone, bit for bit: the
//! robots share nothing and each is stepped by exactly the same code.

use super::{Decision, PolicyStep, StateLayout, StepOutcome, TASK_COMMAND_LEN};
use crate::error::{Error, Result};
use crate::observation::{ImuReading, ObservationLayout};
use crate::NUM_JOINTS;
use rayon::prelude::*;

/// N simulated robots' policy steps.
#[derive(Debug, Clone)]
pub struct BatchEngine {
    engines: Vec<PolicyStep>,
    /// The checked actions of the step under way (kept to avoid an allocation per step).
    checked: Vec<Option<Decision>>,
}

/// Names the robot an error belongs to.
fn in_env(index: usize) -> impl FnOnce(Error) -> Error {
    move |e| Error::InEnv {
        index,
        source: Box::new(e),
    }
}

impl BatchEngine {
    /// `n` copies of `engine`.
    pub fn new(engine: PolicyStep, n: usize) -> Result<Self> {
        if n == 0 {
            return Err(Error::OutOfRange {
                field: "num_envs".into(),
                value: 0.0,
                min: 1.0,
                max: f64::INFINITY,
            });
        }
        Ok(BatchEngine {
            engines: vec![engine; n],
            checked: vec![None; n],
        })
    }

    /// Number of robots.
    pub fn len(&self) -> usize {
        self.engines.len()
    }

    /// Never empty.
    pub fn is_empty(&self) -> bool {
        self.engines.is_empty()
    }

    /// Robot `i`.
    pub fn get(&self, i: usize) -> Option<&PolicyStep> {
        self.engines.get(i)
    }

    /// Robot `i`, to reset it or change its actuators.
    pub fn get_mut(&mut self, i: usize) -> Option<&mut PolicyStep> {
        self.engines.get_mut(i)
    }

    /// Applies one action per robot (`actions`: row-major `(n, action_len)`) and drives
    /// every robot through the policy step, writing the set-points into `setpoints`
    /// (`(n, ticks · substeps, 18)`). Every action is checked before any is applied: an
    /// error names the robot and the entry, and then no robot's state has changed.
    pub fn act(&mut self, actions: &[f64], setpoints: &mut [f64]) -> Result<()> {
        let n = self.engines.len();
        let first = &self.engines[0];
        let a_len = first.params.action.len();
        let s_len = first.params.timings.physics_steps() * NUM_JOINTS;
        if actions.len() != n * a_len || setpoints.len() != n * s_len {
            return Err(Error::InvalidConfig {
                field: "actions".into(),
                reason: format!(
                    "{} entries for {n} robots of {a_len} actions (expected {}), set-point \
                     buffer {} (expected {})",
                    actions.len(),
                    n * a_len,
                    setpoints.len(),
                    n * s_len
                ),
            });
        }
        for (i, (engine, row)) in self
            .engines
            .iter()
            .zip(actions.chunks_exact(a_len))
            .enumerate()
        {
            self.checked[i] = Some(engine.check(row).map_err(in_env(i))?);
        }
        self.engines
            .par_iter_mut()
            .zip(self.checked.par_iter_mut())
            .zip(setpoints.par_chunks_exact_mut(s_len))
            .enumerate()
            .try_for_each(|(i, ((engine, checked), out))| -> Result<()> {
                if let Some(decision) = checked.take() {
                    engine.commit(decision).map_err(in_env(i))?;
                }
                engine.drive(out).map_err(in_env(i))
            })
    }

    /// Finishes the step of every robot ([`PolicyStep::finish`]): `states`
    /// `(n, steps, state_size)`, `setpoints` `(n, steps, 18)`, `task_commands` `(n, 3)`,
    /// `imu` `(n, 10)` when the observation carries the IMU block, `warned` one flag per
    /// robot; writes the observations `(n, observation_len)` and one outcome per robot.
    #[allow(clippy::too_many_arguments)]
    pub fn finish(
        &mut self,
        states: &[f64],
        layout: &StateLayout,
        setpoints: &[f64],
        task_commands: &[f64],
        imu: Option<&[f64]>,
        warned: &[bool],
        obs: &mut [f64],
        outcomes: &mut [StepOutcome],
    ) -> Result<()> {
        let n = self.engines.len();
        let p = self.engines[0].params;
        let steps = p.timings.physics_steps();
        let n_obs = p.observation_len();
        let imu_len = ObservationLayout::IMU;
        let ok = states.len() == n * steps * layout.state_size
            && setpoints.len() == n * steps * NUM_JOINTS
            && task_commands.len() == n * TASK_COMMAND_LEN
            && imu.is_none_or(|m| m.len() == n * imu_len)
            && warned.len() == n
            && obs.len() == n * n_obs
            && outcomes.len() == n;
        if !ok {
            return Err(Error::InvalidConfig {
                field: "finish buffers".into(),
                reason: format!(
                    "for {n} robots: states {}, setpoints {}, task commands {}, warned {}, \
                     observations {}, outcomes {}",
                    states.len(),
                    setpoints.len(),
                    task_commands.len(),
                    warned.len(),
                    obs.len(),
                    outcomes.len()
                ),
            });
        }
        self.engines
            .par_iter_mut()
            .zip(states.par_chunks_exact(steps * layout.state_size))
            .zip(setpoints.par_chunks_exact(steps * NUM_JOINTS))
            .zip(task_commands.par_chunks_exact(TASK_COMMAND_LEN))
            .zip(obs.par_chunks_exact_mut(n_obs))
            .zip(outcomes.par_iter_mut())
            .enumerate()
            .try_for_each(
                |(i, (((((engine, st), sp), cmd), ob), outcome))| -> Result<()> {
                    let mut command = [0.0; TASK_COMMAND_LEN];
                    command.copy_from_slice(cmd);
                    let reading = imu.map(|m| imu_reading(&m[i * imu_len..(i + 1) * imu_len]));
                    *outcome = engine
                        .finish(st, layout, sp, &command, reading.as_ref(), warned[i], ob)
                        .map_err(in_env(i))?;
                    Ok(())
                },
            )
    }
}

/// An IMU sample from its 10 entries: gyro (3), accelerometer (3), quaternion w, x, y, z (4).
pub fn imu_reading(v: &[f64]) -> ImuReading {
    let mut m = ImuReading::default();
    m.gyro.copy_from_slice(&v[0..3]);
    m.accel.copy_from_slice(&v[3..6]);
    m.quat.copy_from_slice(&v[6..10]);
    m
}
