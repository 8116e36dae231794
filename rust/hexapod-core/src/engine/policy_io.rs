//! [`PolicyIo`]: the policy's side of a policy step, one implementation for every driver:
//! the simulation's [`PolicyStep`](super::PolicyStep) and
//! [`BatchEngine`](super::BatchEngine), `hexapod replay` and `RealHexapodEnv` on the robot.
//! It builds the observation a policy sees from servo readings, and turns the policy's action
//! into the command it decodes to, checked against the controller's limits, so that the
//! robot computes from the same readings and actions exactly what the simulation computes.

use super::TASK_COMMAND_LEN;
use crate::action::{ActionDecoder, ActionSpec};
use crate::controller::{Command, Controller};
use crate::error::{Error, Result};
use crate::gait::GaitKind;
use crate::observation::{self, ImuReading, ObservationLayout};
use crate::servo::ServoReadings;

/// A checked action, not yet in force: the command it decodes to and the decoder after it
/// ([`PolicyIo::check`], then [`PolicyIo::commit`]).
#[derive(Debug, Clone)]
pub struct Decision {
    decoder: ActionDecoder,
    command: Command,
}

impl Decision {
    /// The command the action decodes to.
    pub fn command(&self) -> &Command {
        &self.command
    }
}

/// The observation a policy sees and the command its action decodes to.
///
/// ```
/// use hexapod_core::action::ActionSpec;
/// use hexapod_core::controller::Controller;
/// use hexapod_core::engine::PolicyIo;
/// use hexapod_core::servo::ServoReadings;
///
/// let controller = Controller::paper()?;
/// let mut io = PolicyIo::new(ActionSpec::default(), false);
/// let mut obs = vec![0.0; io.observation_len()];
/// io.observe(&controller, &ServoReadings::default(), None, &[0.05, 0.0, 0.0], &mut obs)?;
/// assert_eq!(obs[obs.len() - 3], 0.05); // the task command comes last
///
/// let mut action = vec![0.0; io.action_len()];
/// action[1] = 1.0; // the gait scores: wave, tetrapod, rice, tripod
/// let command = io.decide(&controller, &action)?;
/// assert_eq!(command.gait.kind(), hexapod_core::gait::GaitKind::Tetrapod);
/// action[0] = f64::NAN; // refused, naming the entry; the decoder is unchanged
/// assert!(io.decide(&controller, &action).is_err());
/// assert_eq!(io.gait(), hexapod_core::gait::GaitKind::Tetrapod);
/// # Ok::<(), hexapod_core::Error>(())
/// ```
#[derive(Debug, Clone)]
pub struct PolicyIo {
    action: ActionSpec,
    use_imu: bool,
    decoder: ActionDecoder,
}

impl PolicyIo {
    /// The interface of the action table `action`, with the IMU block in the observation if
    /// `use_imu`; the decoder starts in tripod, as every episode does.
    pub fn new(action: ActionSpec, use_imu: bool) -> Self {
        PolicyIo {
            action,
            use_imu,
            decoder: ActionDecoder::new(action),
        }
    }

    /// The action table.
    pub fn action_spec(&self) -> &ActionSpec {
        &self.action
    }

    /// Whether the observation carries the IMU block.
    pub fn use_imu(&self) -> bool {
        self.use_imu
    }

    /// Entries of an action.
    pub fn action_len(&self) -> usize {
        self.action.len()
    }

    /// Entries of the observation: the core's observation, then the task command.
    pub fn observation_len(&self) -> usize {
        ObservationLayout { imu: self.use_imu }.len() + TASK_COMMAND_LEN
    }

    /// The gait the decoder holds (its hysteresis compares with it).
    pub fn gait(&self) -> GaitKind {
        self.decoder.gait()
    }

    /// Back to tripod, as every episode starts.
    pub fn reset(&mut self) {
        self.decoder = ActionDecoder::new(self.action);
    }

    /// Decodes `action` and checks its command against `controller`'s limits, changing
    /// nothing: an action of the wrong length, with NaN or infinite entries, or whose
    /// command is outside the limits is refused, naming the entry or the field.
    pub fn check(&self, controller: &Controller, action: &[f64]) -> Result<Decision> {
        let mut decoder = self.decoder.clone();
        let command = controller.fit_posture(&decoder.decode(action)?);
        controller.check_command(&command)?;
        Ok(Decision { decoder, command })
    }

    /// Puts a checked action's decoder in place; returns its command.
    pub fn commit(&mut self, decision: Decision) -> Command {
        self.decoder = decision.decoder;
        decision.command
    }

    /// [`check`](Self::check), then [`commit`](Self::commit): the command of `action`, or
    /// an error and nothing changed.
    pub fn decide(&mut self, controller: &Controller, action: &[f64]) -> Result<Command> {
        let decision = self.check(controller, action)?;
        Ok(self.commit(decision))
    }

    /// The observation of `readings` (and `imu`, which must be given exactly when the
    /// observation has the IMU block) with the task command last, into `out`
    /// ([`observation_len`](Self::observation_len) entries); returns that length.
    pub fn observe(
        &self,
        controller: &Controller,
        readings: &ServoReadings,
        imu: Option<&ImuReading>,
        task_command: &[f64; TASK_COMMAND_LEN],
        out: &mut [f64],
    ) -> Result<usize> {
        let n = self.observation_len();
        if out.len() != n || imu.is_some() != self.use_imu {
            return Err(Error::InvalidConfig {
                field: "observation".into(),
                reason: format!(
                    "buffer of {} entries with imu {}: expected {n} with imu {}",
                    out.len(),
                    imu.is_some(),
                    self.use_imu
                ),
            });
        }
        let core = n - TASK_COMMAND_LEN;
        observation::build(
            controller,
            controller.servos(),
            readings,
            imu,
            &mut out[..core],
        )
        .ok_or(Error::InvalidConfig {
            field: "observation".into(),
            reason: "buffer too short".into(),
        })?;
        out[core..].copy_from_slice(task_command);
        Ok(n)
    }
}
