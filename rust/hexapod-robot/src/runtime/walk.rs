//! The walking loop as one state machine, driven two ways:
//! - pulled: [`Runtime::run`] polls a [`CommandSource`] every cycle (the `hexapod` binary);
//! - pushed: [`Runtime::step_cycles`] takes a command and a number of cycles
//!   (`hexapod_env.RealHexapodEnv` through the bindings), and [`Runtime::settle`] and
//!   [`Runtime::shutdown`] end a run.
//!
//! Both run the same [`Runtime::advance`]: in the settle phase the stand command (step sizes
//! and heights 0), one cycle, the resets (found and handled in every cycle, settling
//! included: [`super::resets`]), the fault check (a fault found while walking starts the
//! settle), and the end of the settle (settled in stance, or `settle_timeout_s` passed, after
//! at least two settle cycles). A fault found on the way is logged once and, when the settle
//! ends, the overload recovery runs for it. Without a fault, the thermal guard
//! ([`super::thermal`]) derates or restores the walking command. A port that fails in any cycle, settling
//! included, ends the run through [`Runtime::lost`].

use super::{Phase, Runtime};
use crate::cycle::{CommandSource, CycleView, Outcome, SourceEvent};
use crate::error::Error;
use crate::fault::Fault;
use hexapod_core::controller::Command;
use hexapod_core::engine::PolicyIo;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

/// Settle cycles before the settle may end: at least one sends the settling command.
const MIN_SETTLE_CYCLES: u64 = 2;

/// Where the loop is.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct LoopState {
    /// Walking or settling.
    phase: Phase,
    /// When the settle began [s since the port opened].
    settle_since_s: f64,
    /// Settle cycles run.
    settle_cycles: u64,
    /// The first fault found, if any.
    fault: Option<Fault>,
    /// Whether the cycles' reads are checked for faults (not in a settle asked for on its
    /// own: `settle`, `shutdown`, which end a run whose faults were reported already).
    watch_faults: bool,
}

impl LoopState {
    fn walking() -> Self {
        LoopState {
            phase: Phase::Walk,
            settle_since_s: 0.0,
            settle_cycles: 0,
            fault: None,
            watch_faults: true,
        }
    }

    /// A settle asked for on its own: the stand command is set before its first cycle, so
    /// that cycle counts as the second of a settle begun while walking, and faults are not
    /// checked.
    fn settling_alone() -> Self {
        LoopState {
            settle_cycles: 1,
            watch_faults: false,
            ..Self::walking()
        }
    }
}

impl Runtime {
    /// Seconds since the port opened: the log's time axis.
    fn now_s(&self) -> f64 {
        self.t0.elapsed().as_secs_f64()
    }

    fn period(&self) -> Duration {
        Duration::from_secs_f64(self.cfg.period_s())
    }

    /// Starts the settle (once).
    fn begin_settle(&self, st: &mut LoopState) {
        if st.phase != Phase::Settle {
            st.phase = Phase::Settle;
            st.settle_since_s = self.now_s();
        }
    }

    /// One cycle of the state machine; true when the settle has ended.
    fn advance(&mut self, st: &mut LoopState) -> Result<bool, Error> {
        if st.phase == Phase::Settle {
            let cmd = self.stand_command();
            if *self.ctl.command() != cmd {
                self.ctl.set_command(&cmd)?;
            }
        }
        if let Err(e) = self.cycle(st.phase, self.period()) {
            return Err(self.lost(e));
        }
        match self.check_stall() {
            Ok(true) => return Ok(false),
            Ok(false) => {}
            Err(e @ Error::BusStall { .. }) => return Err(e),
            Err(e) => return Err(self.lost(e)),
        }
        let reset = match self.handle_resets() {
            Ok(f) => f,
            Err(e) => return Err(self.lost(e)),
        };
        if st.watch_faults && st.fault.is_none() {
            let found = match reset.or_else(|| self.check_faults()) {
                Some(f) => match self.diagnose(f) {
                    Ok(f) => Some(f),
                    Err(e) => return Err(self.lost(e)),
                },
                None => None,
            };
            if let Some(f) = found {
                self.event("fault", &f.to_string());
                st.fault = Some(f);
                self.begin_settle(st);
            }
        }
        if st.fault.is_none() {
            self.guard_temperatures(st.phase == Phase::Walk);
        }
        if st.phase == Phase::Settle {
            st.settle_cycles += 1;
            let timed_out = self.now_s() - st.settle_since_s > self.cfg.settle_timeout_s;
            if st.settle_cycles >= MIN_SETTLE_CYCLES && (self.settled() || timed_out) {
                return Ok(true);
            }
        }
        Ok(false)
    }

    /// Cycles until the settle ends; then the overload recovery of a fault found, which is
    /// returned.
    fn settle_to_end(&mut self, st: &mut LoopState) -> Result<Option<Fault>, Error> {
        self.begin_settle(st);
        while !self.advance(st)? {
            self.wait(self.period());
        }
        if let Some(f) = &st.fault {
            let f = f.clone();
            self.recover(&f);
        }
        Ok(st.fault.take())
    }

    /// The deadline of the next cycle starts now unless the loop is already running.
    fn start_clock(&mut self) {
        if self.last_start.is_none() {
            self.next_deadline = Instant::now();
        }
    }

    /// The fixed-rate loop until the source ends, `stop` is set or a fault; then settles and
    /// applies the stop mode (a fault always ends holding, after the recovery).
    pub fn run(
        &mut self,
        source: &mut dyn CommandSource,
        stop: &AtomicBool,
    ) -> Result<Outcome, Error> {
        self.next_deadline = Instant::now();
        // One time axis for the whole log: events and cycles count from the port's opening.
        let loop_start = self.now_s();
        let mut last_alive = loop_start;
        let mut stalled = false;
        let mut st = LoopState::walking();
        loop {
            let t = self.now_s();
            if st.phase == Phase::Walk {
                if stop.load(Ordering::Relaxed) {
                    self.event("stop", "stop requested: settling in stance");
                    self.begin_settle(&mut st);
                } else {
                    let view = CycleView {
                        t_s: t - loop_start,
                        cycle: self.stats.cycles,
                        controller: &self.ctl,
                        map: &self.map,
                        readings: &self.readings,
                    };
                    let event = source.poll(&view);
                    self.task = source.task();
                    match event {
                        SourceEvent::Command(c) => {
                            // Only a command the controller takes is a sign of life: a
                            // source whose every command is refused trips the watchdog.
                            match self.set_walk_command(&c) {
                                Err(e) => self.event("rejected", &e.to_string()),
                                Ok(()) => {
                                    last_alive = t;
                                    if stalled {
                                        stalled = false;
                                        self.event("watchdog", "source alive again: walking");
                                    }
                                }
                            }
                        }
                        SourceEvent::Alive => last_alive = t,
                        SourceEvent::Idle => {}
                        SourceEvent::End => {
                            self.event("stop", "source ended: settling in stance");
                            self.begin_settle(&mut st);
                        }
                    }
                    if st.phase == Phase::Walk
                        && source.watched()
                        && !stalled
                        && t - last_alive > self.cfg.watchdog_s
                    {
                        stalled = true;
                        let cmd = self.stand_command();
                        self.ctl.set_command(&cmd)?;
                        self.event(
                            "watchdog",
                            &format!(
                                "no valid command or policy action for {:.2} s (limit {} s): gait stopped, settling",
                                t - last_alive,
                                self.cfg.watchdog_s
                            ),
                        );
                    }
                }
            }
            if self.advance(&mut st)? {
                break;
            }
            self.wait(self.period());
        }
        if let Some(f) = st.fault.take() {
            self.recover(&f);
            let mut how = if self.settled() {
                "holding in stance after the fault".to_string()
            } else {
                "holding after the fault (settle timed out)".to_string()
            };
            let held = self.held_ids();
            if !held.is_empty() {
                how.push_str(&format!(
                    "; servos {held:?} got no goal since they were found reset or colliding"
                ));
            }
            self.event("stop", &how);
            self.finish();
            return Ok(Outcome::Fault(f));
        }
        self.end_in_stop_mode()?;
        Ok(Outcome::Stopped)
    }

    /// Step-driven use (`hexapod_env.RealHexapodEnv`): applies `command` and runs `cycles`
    /// fixed-rate cycles. On a servo fault the gait stops, the robot settles, the overload
    /// recovery runs and the fault is returned. A refused command changes nothing.
    pub fn step_cycles(
        &mut self,
        command: &Command,
        cycles: u64,
        stop: &AtomicBool,
    ) -> Result<Option<Fault>, Error> {
        self.start_clock();
        self.set_walk_command(command)?;
        let mut st = LoopState::walking();
        for _ in 0..cycles {
            if stop.load(Ordering::Relaxed) {
                break;
            }
            self.advance(&mut st)?;
            if st.fault.is_some() {
                return self.settle_to_end(&mut st);
            }
            self.wait(self.period());
        }
        Ok(None)
    }

    /// One policy step of a step-driven policy (`hexapod_env.RealHexapodEnv`), through the
    /// core's [`PolicyIo`], the one the simulation steps with: `action` is decoded and
    /// checked against the controller's limits (a refused action changes nothing and runs
    /// no cycle), its command runs for `cycles` cycles with `task` as the logged task
    /// command, and the observation of the latest telemetry with `task` last goes into
    /// `obs`. Returns the fault that stopped the gait, if one did (the robot has settled).
    pub fn policy_step(
        &mut self,
        io: &mut PolicyIo,
        action: &[f64],
        task: &[f64; 3],
        cycles: u64,
        stop: &AtomicBool,
        obs: &mut [f64],
    ) -> Result<Option<Fault>, Error> {
        if obs.len() != io.observation_len() {
            return Err(Error::Core(hexapod_core::Error::InvalidConfig {
                field: "observation".into(),
                reason: format!(
                    "has {} entries, expected {}",
                    obs.len(),
                    io.observation_len()
                ),
            }));
        }
        let decision = io.check(&self.ctl, action)?;
        let command = io.commit(decision);
        self.task = Some(*task);
        let fault = self.step_cycles(&command, cycles, stop)?;
        io.observe(&self.ctl, &self.readings, None, task, obs)?;
        Ok(fault)
    }

    /// Stops the gait and runs cycles until the robot has settled in the stance (or
    /// `settle_timeout_s` has passed).
    pub fn settle(&mut self) -> Result<(), Error> {
        self.start_clock();
        let cmd = self.stand_command();
        self.ctl.set_command(&cmd)?;
        let mut st = LoopState::settling_alone();
        self.settle_to_end(&mut st)?;
        Ok(())
    }

    /// Settles and applies the configured stop mode; writes the log's summary.
    pub fn shutdown(&mut self) -> Result<(), Error> {
        if self.last_start.is_some() {
            self.settle()?;
        }
        self.end_in_stop_mode()
    }

    /// The loop cannot go on (the port failed mid-walk): a `fault` and a `stop` event and
    /// the summary go to the log. The servos keep their last goal: they hold it.
    pub(crate) fn lost(&mut self, e: Error) -> Error {
        self.event("fault", &format!("{e}: the loop cannot go on"));
        self.event("stop", "bus lost: the servos hold their last goal");
        self.finish();
        e
    }
}
