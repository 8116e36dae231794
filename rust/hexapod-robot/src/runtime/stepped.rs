//! Step-driven use of the runtime (`hexapod_env.RealHexapodEnv` through the bindings): the
//! caller sets a command and asks for a number of cycles, instead of a command source.

use super::{Phase, Runtime};
use crate::error::Error;
use crate::fault::Fault;
use hexapod_core::controller::Command;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

impl Runtime {
    /// Step-driven use (`hexapod_env.RealHexapodEnv`): applies `command` and runs `cycles`
    /// fixed-rate cycles. On a servo fault the gait stops, the robot settles, the overload
    /// recovery runs and the fault is returned. A refused command changes nothing.
    pub fn step_cycles(
        &mut self,
        command: &Command,
        cycles: u64,
        stop: &AtomicBool,
    ) -> Result<Option<Fault>, Error> {
        let period = Duration::from_secs_f64(self.cfg.period_s());
        if self.last_start.is_none() {
            self.next_deadline = Instant::now();
        }
        self.ctl.set_command(command)?;
        for _ in 0..cycles {
            if stop.load(Ordering::Relaxed) {
                break;
            }
            if let Err(e) = self.cycle(Phase::Walk, period) {
                return Err(self.lost(e));
            }
            if let Some(f) = self.check_faults() {
                self.event("fault", &f.to_string());
                self.settle()?;
                self.recover(&f);
                return Ok(Some(f));
            }
            self.wait(period);
        }
        Ok(None)
    }

    /// Stops the gait and runs cycles until the robot has settled in the stance (or
    /// `settle_timeout_s` has passed).
    pub fn settle(&mut self) -> Result<(), Error> {
        let period = Duration::from_secs_f64(self.cfg.period_s());
        let cmd = self.stand_command();
        self.ctl.set_command(&cmd)?;
        let since = Instant::now();
        loop {
            self.cycle(Phase::Settle, period)?;
            if self.settled() || since.elapsed().as_secs_f64() > self.cfg.settle_timeout_s {
                return Ok(());
            }
            self.wait(period);
        }
    }

    /// Settles and applies the configured stop mode; writes the log's summary.
    pub fn shutdown(&mut self) -> Result<(), Error> {
        if self.last_start.is_some() {
            self.settle()?;
        }
        self.end_in_stop_mode()
    }
}
