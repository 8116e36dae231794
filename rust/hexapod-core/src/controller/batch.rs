//! `n` controllers commanded and stepped together: every command checked before any is
//! applied, so a rejected batch changes no controller.

use super::{Command, Controller, TickOutput};
use crate::error::{Error, Result};

/// The largest batch [`BatchController::new`] builds.
pub const MAX_BATCH: usize = 1_000_000;

/// `n` controllers that take their commands as one batch. Each steps exactly as a lone
/// [`Controller`] would, bit for bit.
///
/// ```
/// use hexapod_core::controller::{BatchController, Controller, TickOutput};
///
/// let mut batch = BatchController::new(Controller::paper()?, 3)?;
/// let mut cmds = batch.commands();
/// cmds[2].step_size_m = [0.5; 6]; // too long a step: the whole batch is refused
/// let e = batch.set_commands(&cmds).unwrap_err();
/// assert!(e.to_string().starts_with("controller 2: command.step_size_m[0] = 0.5"));
/// let mut times = Vec::new();
/// batch.tick(0.02, |_, out: &TickOutput| times.push(out.time_s))?;
/// assert_eq!(times.len(), 3);
/// # Ok::<(), hexapod_core::Error>(())
/// ```
#[derive(Debug, Clone)]
pub struct BatchController {
    inner: Vec<Controller>,
}

impl BatchController {
    /// `n` copies of `one` (1 ..= [`MAX_BATCH`]).
    pub fn new(one: Controller, n: usize) -> Result<Self> {
        if n == 0 || n > MAX_BATCH {
            return Err(Error::OutOfRange {
                field: "n".into(),
                value: n as f64,
                min: 1.0,
                max: MAX_BATCH as f64,
            });
        }
        Ok(BatchController {
            inner: vec![one; n],
        })
    }

    /// Number of controllers.
    pub fn len(&self) -> usize {
        self.inner.len()
    }

    /// Always false: a batch holds at least one controller.
    pub fn is_empty(&self) -> bool {
        self.inner.is_empty()
    }

    /// Controller `k`, if there is one.
    pub fn get(&self, k: usize) -> Option<&Controller> {
        self.inner.get(k)
    }

    /// Every controller's current command.
    pub fn commands(&self) -> Vec<Command> {
        self.inner.iter().map(|c| *c.command()).collect()
    }

    /// Gives controller `k` command `cmds[k]`. Every command is checked first; the first
    /// rejected one is an [`Error::InController`] naming its controller, and then no
    /// controller changes.
    pub fn set_commands(&mut self, cmds: &[Command]) -> Result<()> {
        if cmds.len() != self.inner.len() {
            return Err(Error::InvalidConfig {
                field: "commands".into(),
                reason: format!(
                    "{} commands for {} controllers",
                    cmds.len(),
                    self.inner.len()
                ),
            });
        }
        let in_controller = |index: usize| {
            move |e: Error| Error::InController {
                index,
                source: Box::new(e),
            }
        };
        for (k, (ctl, c)) in self.inner.iter().zip(cmds).enumerate() {
            ctl.check_command(c).map_err(in_controller(k))?;
        }
        for (k, (ctl, c)) in self.inner.iter_mut().zip(cmds).enumerate() {
            ctl.set_command(c).map_err(in_controller(k))?;
        }
        Ok(())
    }

    /// Advances every controller by `dt` \[s], handing each tick's outputs to
    /// `each(k, &out)` in order; `dt` is checked once, before any controller moves.
    pub fn tick(&mut self, dt: f64, mut each: impl FnMut(usize, &TickOutput)) -> Result<()> {
        crate::error::in_range(
            || "dt".into(),
            dt,
            crate::cpg::DT_RANGE_S.0,
            crate::cpg::DT_RANGE_S.1,
        )?;
        let mut out = TickOutput::default();
        for (k, c) in self.inner.iter_mut().enumerate() {
            c.tick(dt, &mut out).map_err(|e| Error::InController {
                index: k,
                source: Box::new(e),
            })?;
            each(k, &out);
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_batch_steps_as_lone_controllers_and_a_refused_batch_changes_nothing() {
        let one = Controller::paper().unwrap();
        let mut batch = BatchController::new(one.clone(), 3).unwrap();
        let mut lone = [one.clone(), one.clone(), one];
        let mut cmds = batch.commands();
        for (k, c) in cmds.iter_mut().enumerate() {
            c.step_size_m = [0.01 * (k + 1) as f64; 6];
        }
        batch.set_commands(&cmds).unwrap();
        for (l, c) in lone.iter_mut().zip(&cmds) {
            l.set_command(c).unwrap();
        }
        let before = batch.commands();
        let mut bad = before.clone();
        bad[0].turn = 0.5;
        bad[1].frequency_hz = 1e9;
        let e = batch.set_commands(&bad).unwrap_err().to_string();
        assert!(e.starts_with("controller 1: command.frequency_hz"), "{e}");
        assert_eq!(batch.commands(), before);
        assert!(batch.set_commands(&before[..2]).is_err());
        assert!(batch
            .tick(-1.0, |_, _| panic!("no controller may move"))
            .is_err());
        let mut out = TickOutput::default();
        for _ in 0..50 {
            let mut got = Vec::new();
            batch
                .tick(0.02, |_, o: &TickOutput| got.push(o.servo_goals))
                .unwrap();
            for (l, g) in lone.iter_mut().zip(&got) {
                l.tick(0.02, &mut out).unwrap();
                assert_eq!(&out.servo_goals, g);
            }
        }
        assert!(BatchController::new(Controller::paper().unwrap(), 0).is_err());
    }
}
