//! Bus stalls: every servo stops answering at once (a frozen adapter, a paused emulator),
//! which is the bus's failure, not a servo's. Found when a servo reaches
//! `max_missed_replies` misses in a row while no read of any servo has been answered for at
//! least as many reads, of at least two servos; then, instead of a no-reply fault:
//! - a `bus stall` event; the gait is frozen (the controller does not tick) and every cycle
//!   sends the last goals again, so that the servos hold where they are (no settle is
//!   possible without a bus), and the telemetry reads go on;
//! - the first read answered within `bus_stall_grace_s` ends the stall (a `bus stall` event
//!   with its length), the missed-reply counts start again from 0, and the walk goes on
//!   where it was frozen;
//! - after `bus_stall_grace_s` without an answer the run ends with [`Error::BusStall`]
//!   (exit code 4 of `hexapod`, as a lost bus), after a `fault` and a `stop` event and the
//!   summary; the servos hold their last goal.
//!
//! A goal or request write that the port does not take in time (a paused emulator stops
//! reading its side, and the pseudo-terminal's buffer fills) counts as part of it: the
//! goals are not sent that cycle, the read is missed.

use super::Runtime;
use crate::cycle::ReadResult;
use crate::error::Error;
use dynamixel::telemetry::{Block, Read};
use hexapod_core::NUM_JOINTS;

/// The bus's run of missed reads since any servo last answered.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub(crate) struct Silence {
    /// Reads missed in a row, every servo's together.
    reads: u32,
    /// The joints among them.
    servos: [bool; NUM_JOINTS],
}

/// A port that did not take the bytes in time (its other side does not read them: a paused
/// emulator, a frozen adapter): part of a stall, unlike a port that failed.
pub(crate) fn write_blocked(e: &dynamixel::Error) -> bool {
    matches!(e, dynamixel::Error::Io(io) if matches!(
        io.kind(),
        std::io::ErrorKind::TimedOut | std::io::ErrorKind::WouldBlock
    ))
}

impl Runtime {
    /// Whether the loop is in a bus stall (the controller does not tick).
    pub fn stalled(&self) -> bool {
        self.stall_since_s.is_some()
    }

    /// Counts this cycle's reads into the bus's run of misses (any servo's answer ends it).
    fn count_silence(&mut self) {
        for r in &self.results {
            match *r {
                ReadResult::Missed { id } => {
                    let s = &mut self.silence;
                    s.reads = s.reads.saturating_add(1);
                    if let Some(k) = self.ids.iter().position(|i| *i == id) {
                        s.servos[k] = true;
                    }
                }
                _ => self.silence = Silence::default(),
            }
        }
    }

    /// The whole bus silent: a servo at `max_missed_replies` misses in a row, and no read
    /// of any servo answered since at least that many reads, of at least two servos (a
    /// single silent servo is that servo's fault). When the misses are one servo's only (its
    /// repeated watch reads can fill the cycles), one other servo is read to tell.
    fn bus_silent(&mut self) -> Result<bool, Error> {
        let max = self.cfg.max_missed_replies;
        if !self.missed.iter().any(|m| *m >= max) || self.silence.reads < max {
            return Ok(false);
        }
        if self.silence.servos.iter().filter(|s| **s).count() < 2 {
            let Some(k) = (0..NUM_JOINTS).find(|k| !self.silence.servos[*k]) else {
                return Ok(false);
            };
            let probe = Read {
                id: self.ids[k],
                block: Block::Torque,
            };
            match self.read(probe, None)? {
                ReadResult::Missed { .. } => self.silence.servos[k] = true,
                _ => {
                    self.silence = Silence::default();
                    return Ok(false);
                }
            }
        }
        Ok(true)
    }

    /// After a cycle's reads: starts, goes on with or ends a bus stall. `Ok(true)` while
    /// stalled (the cycle checks nothing else); [`Error::BusStall`] once the grace has
    /// passed, or the port's failure of the probe read (not yet logged).
    pub(crate) fn check_stall(&mut self) -> Result<bool, Error> {
        self.count_silence();
        let now = self.t0.elapsed().as_secs_f64();
        let Some(since) = self.stall_since_s else {
            if !self.bus_silent()? {
                return Ok(false);
            }
            self.stall_since_s = Some(now);
            let detail = format!(
                "every servo stopped answering ({} reads missed in a row): gait frozen, the \
                 servos hold their last goal; waiting up to {} s for the bus",
                self.missed.iter().max().copied().unwrap_or(0),
                self.cfg.bus_stall_grace_s
            );
            self.event("bus stall", &detail);
            return Ok(true);
        };
        let answered = self
            .results
            .iter()
            .any(|r| !matches!(r, ReadResult::Missed { .. }));
        if answered {
            self.stall_since_s = None;
            self.missed = [0; NUM_JOINTS];
            self.event(
                "bus stall",
                &format!("the bus answers again after {:.2} s: going on", now - since),
            );
            return Ok(false);
        }
        if now - since > self.cfg.bus_stall_grace_s {
            let e = Error::BusStall {
                seconds: now - since,
                grace_s: self.cfg.bus_stall_grace_s,
            };
            self.event("fault", &e.to_string());
            self.event("stop", "bus stalled: the servos hold their last goal");
            self.finish();
            return Err(e);
        }
        Ok(true)
    }
}
