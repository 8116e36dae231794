//! The cycle's telemetry: the watch's Torque Enable read and the round-robin reads in the
//! cycle's remaining budget, the fault check of the reads, and the overload recovery.

use super::{
    Runtime, CYCLE_RESERVE_FRACTION, MAX_READS_PER_CYCLE, SYNC_WRITE_ENTRY_BYTES,
    SYNC_WRITE_OVERHEAD_BYTES,
};
use crate::cycle::ReadResult;
use crate::error::Error;
use crate::fault::{Fault, FaultKind};
use dynamixel::control_table;
use dynamixel::telemetry::{Block, Read};
use dynamixel::StatusError;
use hexapod_core::NUM_JOINTS;
use std::time::{Duration, Instant};

impl Runtime {
    /// Telemetry reads for the rest of the cycle that began at `start`: first the watch's
    /// (one servo's Torque Enable, [`super::resets`]; a read not answered is made again next
    /// cycle, until the servo has missed `max_missed_replies` in a row), then round-robin
    /// reads. A read starts when one whole attempt of it fits before the cycle's reserve (its
    /// reply timeout and, for a missed reply, the wait for a late one), and the bus ends it
    /// there ([`dynamixel::bus::Bus::read_status_until`]): the timeout, that wait and the
    /// retries of a missed or corrupt reply count against the cycle's budget, a retry that
    /// does not fit is not made, and the reads that do not fit move to the next cycle, so a
    /// failing bus cannot make the cycle overrun.
    pub(crate) fn telemetry(&mut self, start: Instant, period: Duration) -> Result<(), Error> {
        let config = *self.bus.config();
        // The SYNC_WRITE may still be on the wire when the first request is queued.
        let write = Duration::from_secs_f64(
            config.wire_time_us(SYNC_WRITE_OVERHEAD_BYTES + SYNC_WRITE_ENTRY_BYTES * NUM_JOINTS)
                * 1e-6,
        );
        let end = start + period.mul_f64(1.0 - CYCLE_RESERVE_FRACTION);
        // A whole first attempt must fit: its reply timeout and, if the reply is missed,
        // the wait for a late one; only retries can be cut short by the cycle's end.
        let fits = |r: Read| {
            let (tx, rx) = r.block.request_reply_bytes();
            let attempt = Duration::from_micros(2 * config.reply_timeout_us(tx, rx));
            Instant::now() + write + attempt <= end
        };
        self.results.clear();
        if let Some(r) = self.sched.peek_watch().filter(|r| fits(*r)) {
            let res = self.read(r, Some(end))?;
            let stuck = self
                .joint_of(r.id)
                .is_some_and(|k| self.missed[k] >= self.cfg.max_missed_replies);
            if !matches!(res, ReadResult::Missed { .. }) || stuck {
                self.sched.advance_watch();
            }
            self.results.push(res);
        }
        let most = MAX_READS_PER_CYCLE.min(self.results.len() + self.sched.len());
        while self.results.len() < most {
            let Some(r) = self.sched.peek() else { break };
            if !fits(r) {
                break;
            }
            self.sched.advance();
            let res = self.read(r, Some(end))?;
            self.results.push(res);
        }
        Ok(())
    }

    /// One telemetry read. A missing or corrupt reply, or a request the port did not take
    /// in time (a frozen bus), is a [`ReadResult::Missed`]; a port that failed is an error
    /// (the loop cannot go on).
    pub(crate) fn read(&mut self, r: Read, deadline: Option<Instant>) -> Result<ReadResult, Error> {
        let (addr, len) = r.block.span();
        let Some(k) = self.joint_of(r.id) else {
            return Ok(ReadResult::Missed { id: r.id });
        };
        let status = match deadline {
            Some(d) => self.bus.read_status_until(r.id, addr, len, d),
            None => self.bus.read_status(r.id, addr, len),
        };
        Ok(match status {
            Ok(s) if s.params.len() == usize::from(len) => {
                self.missed[k] = 0;
                let p = &s.params;
                match r.block {
                    Block::Motion => {
                        let w = |i: usize| u16::from_le_bytes([p[i], p[i + 1]]);
                        self.readings.position[k] = w(0);
                        self.readings.speed[k] = w(2);
                        self.readings.load[k] = w(4);
                        ReadResult::Motion {
                            id: r.id,
                            position: w(0),
                            speed: w(2),
                            load: w(4),
                            error: s.error.0,
                        }
                    }
                    Block::Health => ReadResult::Health {
                        id: r.id,
                        voltage_v: ax12::volts(p[0]),
                        temperature_c: ax12::celsius(p[1]),
                        error: s.error.0,
                    },
                    Block::Torque => ReadResult::Torque {
                        id: r.id,
                        enabled: p[0],
                        error: s.error.0,
                    },
                }
            }
            Err(e) if e.is_port_failure() && !super::stall::write_blocked(&e) => {
                return Err(Error::Bus(e))
            }
            _ => {
                self.missed[k] += 1;
                ReadResult::Missed { id: r.id }
            }
        })
    }

    /// The first fault in this cycle's reads, if any.
    pub(crate) fn check_faults(&self) -> Option<Fault> {
        for r in &self.results {
            let (id, error) = match *r {
                ReadResult::Motion { id, error, .. } | ReadResult::Torque { id, error, .. } => {
                    (id, error)
                }
                ReadResult::Health {
                    id,
                    voltage_v,
                    temperature_c,
                    error,
                } => {
                    let joint = self.joint_of(id)?;
                    let [lo, hi] = self.cfg.voltage_range_v;
                    if temperature_c > self.cfg.max_temperature_c {
                        return Some(Fault {
                            joint,
                            id,
                            kind: FaultKind::Temperature {
                                celsius: temperature_c,
                                max_celsius: self.cfg.max_temperature_c,
                            },
                        });
                    }
                    if voltage_v < lo || voltage_v > hi {
                        return Some(Fault {
                            joint,
                            id,
                            kind: FaultKind::Voltage {
                                volts: voltage_v,
                                min_volts: lo,
                                max_volts: hi,
                            },
                        });
                    }
                    (id, error)
                }
                ReadResult::Missed { .. } => continue,
            };
            let bad = error
                & (StatusError::OVERLOAD | StatusError::OVERHEATING | StatusError::INPUT_VOLTAGE);
            if bad != 0 {
                return Some(Fault {
                    joint: self.joint_of(id)?,
                    id,
                    kind: FaultKind::Status(StatusError(bad)),
                });
            }
        }
        for k in 0..NUM_JOINTS {
            if self.missed[k] >= self.cfg.max_missed_replies {
                return Some(Fault {
                    joint: k,
                    id: self.ids[k],
                    kind: FaultKind::NoReply {
                        reads: self.missed[k],
                        max_reads: self.cfg.max_missed_replies,
                    },
                });
            }
        }
        None
    }

    /// Recovery where the e-manual allows: after an overload shutdown the firmware sets the
    /// torque limit to 0; writing it back (from Max Torque) and enabling the torque revives
    /// the servo. Other faults are reported and left to the user.
    pub(crate) fn recover(&mut self, f: &Fault) {
        if !f.kind.is_overload() {
            return;
        }
        let id = f.id;
        let max = self
            .bus
            .read_register(id, &control_table::MAX_TORQUE)
            .unwrap_or(control_table::MAX_TORQUE.default);
        let ok = self
            .write_patiently(id, &control_table::TORQUE_LIMIT, max)
            .and_then(|_| self.write_patiently(id, &control_table::TORQUE_ENABLE, 1));
        match ok {
            Ok(()) => {
                self.torque_back_on(id);
                self.event(
                    "recovered",
                    &format!("servo {id}: torque limit reset to {max}, torque on"),
                );
            }
            Err(e) => self.event("recovery failed", &format!("servo {id}: {e}")),
        }
    }
}
