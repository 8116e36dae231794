//! Servo resets and ID collisions.
//!
//! A supply dip resets an AX-12A: its torque goes off, its RAM registers return to their
//! defaults, and it answers as before, so temperature, voltage, alarm bits and missed
//! replies do not show it. The telemetry's watch reads one servo's Torque Enable a cycle,
//! servo after servo (`dynamixel::telemetry::Scheduler::peek_watch`), first in the cycle's
//! budget. Torque Enable 0 without a shutdown alarm (overload, overheating: those are the
//! alarm faults', and an overload is recovered by the runtime itself) while the runtime had
//! the torque on is a reset, found within [`RESET_DETECT_CYCLES`] cycles of it (0.36 s at
//! the default 50 Hz) while the watch's reads are answered; a watch read that is not answered
//! is made again the next cycle, so each one missed adds a cycle. Then, in the same cycle:
//! - every other servo's Torque Enable is read (a brown-out resets them all at once);
//! - the reset servos get no goal: they are left out of the SYNC_WRITE (a goal taken while
//!   the torque is off is where the servo jumps when it comes back on); the log's `held`
//!   names them;
//! - `on_servo_reset = "reinit"`: each is re-initialised before the next SYNC_WRITE with
//!   what the start writes: the goal and moving speed (its present position, within the
//!   joint's limits, at `pose_speed_rad_s`) and Torque Enable 1; every other RAM register the
//!   start leaves at its power-on default, which the reset restored. Its goal then ramps to
//!   the controller's at `pose_speed_rad_s`, so the leg does not jump, and the walk goes on
//!   (`reset` and `recovered` events). A re-initialisation that fails is a fault;
//! - `on_servo_reset = "stop"`: a [`FaultKind::Reset`] fault ends the walk as the other
//!   faults do (settle, hold, exit code 3); the reset servos stay limp.
//!
//! The sweep and the re-initialisation are not timed: the cycle that finds a reset overruns
//! by them (on the emulator 14 ms at most for one servo, 65 ms for all 18 after a brown-out).
//!
//! A servo that stops answering ([`FaultKind::NoReply`]) is probed for an ID collision: if
//! its id, or the factory id 1 behind it, answers every PING garbled, more than one servo
//! answers that id (a servo reset to id 1 by a brown-out) and the fault is an
//! [`FaultKind::IdCollision`]; both ids are held. The start refuses such an id the same way.

use super::Runtime;
use crate::cycle::ReadResult;
use crate::error::Error;
use crate::fault::{joint_label, Fault, FaultKind};
use dynamixel::bus::Probe;
use dynamixel::control_table;
use dynamixel::telemetry::{Block, Read};
use dynamixel::Error as BusError;
use dynamixel::StatusError;
use hexapod_core::NUM_JOINTS;

/// Cycles within which a reset is found, the cycle of the reset included, while the watch's
/// reads are answered: one turn of the watch, a read per servo.
pub const RESET_DETECT_CYCLES: u64 = NUM_JOINTS as u64;

/// PINGs of an id before it is called an ID collision (every one garbled).
const COLLISION_PINGS: usize = 3;

/// Alarm bits after which a servo's torque is off by its own shutdown (the default
/// Shutdown register), not by a reset.
const SHUTDOWN_ALARMS: u8 = StatusError::OVERLOAD | StatusError::OVERHEATING;

/// What the runtime knows of one joint's servo.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub(crate) struct JointState {
    /// The runtime switched its torque on and has not switched it off.
    torque_expected: bool,
    /// It reported a shutdown alarm since: its torque off is the alarm's.
    alarmed: bool,
    /// No goal is sent to it: reset and not (yet) re-initialised, or an id that more than
    /// one servo answers.
    pub(crate) held: bool,
    /// Re-initialised: its goal \[rad] on the way back to the controller's.
    rejoin_rad: Option<f64>,
}

impl JointState {
    /// The runtime wrote its torque on or off.
    pub(crate) fn set_torque(&mut self, on: bool) {
        self.torque_expected = on;
        self.alarmed = false;
        self.rejoin_rad = None;
        if on {
            self.held = false;
        }
    }

    /// Its goal is still ramping back to the controller's.
    pub(crate) fn rejoining(&self) -> bool {
        self.rejoin_rad.is_some()
    }

    /// A torque read 0 with `error` means a reset.
    fn reset_if_off(&self, error: u8) -> bool {
        self.torque_expected && !self.alarmed && !self.held && error & SHUTDOWN_ALARMS == 0
    }
}

impl Runtime {
    /// Joint `k`'s goal (position, moving speed) this cycle: the controller's, or, after a
    /// re-initialisation, one step of `pose_speed_rad_s` from the last towards it, until
    /// it is within a step.
    pub(crate) fn goal_of(&mut self, k: usize) -> (u16, u16) {
        let g = self.out.servo_goals[k];
        let Some(at) = self.joints[k].rejoin_rad else {
            return (g.position, g.speed);
        };
        let target = self.map.angle_from_ticks(k, g.position);
        let step = self.cfg.pose_speed_rad_s * self.cfg.period_s();
        let gap = target - at;
        if gap.abs() <= step {
            self.joints[k].rejoin_rad = None;
            return (g.position, g.speed);
        }
        let next = at + step.copysign(gap);
        self.joints[k].rejoin_rad = Some(next);
        let (r, _) = self.map.encode(k, next, self.cfg.pose_speed_rad_s);
        (r.position, r.speed)
    }

    /// The shutdown alarms and the resets in this cycle's reads. A reset found is logged,
    /// held out of the goals and, as the config says, re-initialised or returned as the
    /// fault to raise. An error only for a port that failed.
    pub(crate) fn handle_resets(&mut self) -> Result<Option<Fault>, Error> {
        let mut found = Vec::new();
        for r in &self.results {
            let (id, error, off) = match *r {
                ReadResult::Motion { id, error, .. } | ReadResult::Health { id, error, .. } => {
                    (id, error, false)
                }
                ReadResult::Torque { id, enabled, error } => (id, error, enabled == 0),
                ReadResult::Missed { .. } => continue,
            };
            let Some(k) = self.ids.iter().position(|i| *i == id) else {
                continue;
            };
            if error & SHUTDOWN_ALARMS != 0 {
                self.joints[k].alarmed = true;
            }
            if off && self.joints[k].reset_if_off(error) && !found.contains(&k) {
                found.push(k);
            }
        }
        if found.is_empty() {
            return Ok(None);
        }
        self.sweep(&mut found)?;
        let reinit = self.cfg.on_servo_reset == crate::config::ResetAction::Reinit;
        for &k in &found {
            self.joints[k].held = true;
            self.joints[k].rejoin_rad = None;
            let then = if reinit {
                "until it is re-initialised"
            } else {
                "any more (on_servo_reset = stop)"
            };
            self.event(
                "reset",
                &format!(
                    "servo {} ({}): Torque Enable 0 without an alarm while the torque was on: \
                     the servo has reset; no goal is sent to it {then}",
                    self.ids[k],
                    joint_label(k)
                ),
            );
        }
        let fault = |k: usize, ids: &[u8; NUM_JOINTS]| Fault {
            joint: k,
            id: ids[k],
            kind: FaultKind::Reset,
        };
        if !reinit {
            return Ok(Some(fault(found[0], &self.ids)));
        }
        let mut failed = None;
        for &k in &found {
            match self.reinit(k) {
                Ok(detail) => self.event("recovered", &detail),
                Err(e) if e.is_port_failure() => return Err(Error::Bus(e)),
                Err(e) => {
                    let detail = format!(
                        "servo {} ({}): re-initialisation after its reset: {e}; no goal is sent \
                         to it",
                        self.ids[k],
                        joint_label(k)
                    );
                    self.event("recovery failed", &detail);
                    failed.get_or_insert(fault(k, &self.ids));
                }
            }
        }
        Ok(failed)
    }

    /// The Torque Enable of every servo not in `found` that should be on, read now; the
    /// ones reset are added to `found`.
    fn sweep(&mut self, found: &mut Vec<usize>) -> Result<(), Error> {
        for k in 0..NUM_JOINTS {
            if found.contains(&k) || !self.joints[k].reset_if_off(0) {
                continue;
            }
            let read = Read {
                id: self.ids[k],
                block: Block::Torque,
            };
            if let ReadResult::Torque { enabled, error, .. } = self.read(read, None)? {
                if error & SHUTDOWN_ALARMS != 0 {
                    self.joints[k].alarmed = true;
                } else if enabled == 0 {
                    found.push(k);
                }
            }
        }
        Ok(())
    }

    /// Re-initialises joint `k`'s reset servo as the start does: its goal at its present
    /// position (within the joint's limits) at `pose_speed_rad_s`, then the torque on; its
    /// goal ramps back to the controller's from there. The `recovered` event's detail.
    fn reinit(&mut self, k: usize) -> Result<String, BusError> {
        let id = self.ids[k];
        let present = self.patiently(|rt| rt.present_position(id))?;
        self.readings.position[k] = present;
        let [lo, hi] = self.map.joints[k].limits_rad;
        let at = self.map.angle_from_ticks(k, present).clamp(lo, hi);
        let (hold, _) = self.map.encode(k, at, self.cfg.pose_speed_rad_s);
        self.write_patiently(id, &control_table::GOAL_POSITION, hold.position)?;
        self.write_patiently(id, &control_table::MOVING_SPEED, hold.speed)?;
        self.write_patiently(id, &control_table::TORQUE_ENABLE, 1)?;
        let j = &mut self.joints[k];
        j.set_torque(true);
        j.rejoin_rad = Some(at);
        Ok(format!(
            "servo {id} ({}): re-initialised after its reset: goal {} (present position \
             {present}) at moving speed {}, torque on; its goal returns to the gait's at {} rad/s",
            joint_label(k),
            hold.position,
            hold.speed,
            self.cfg.pose_speed_rad_s
        ))
    }

    /// The runtime switched `id`'s torque back on (the overload recovery): expected on,
    /// its alarm over.
    pub(crate) fn torque_back_on(&mut self, id: u8) {
        if let Some(k) = self.joint_of(id) {
            self.joints[k].set_torque(true);
        }
    }

    /// An id that more than one servo answers, behind `id` that did not answer: `id`
    /// itself, or the factory id 1 (where a reset servo goes) if another joint has it.
    pub(crate) fn collision_behind(&mut self, id: u8) -> Result<Option<u8>, Error> {
        if self.bus.probe(id, COLLISION_PINGS)? == Probe::Collision {
            return Ok(Some(id));
        }
        let factory = u8::try_from(control_table::ID.default).unwrap_or(1);
        if id != factory
            && self.ids.contains(&factory)
            && self.bus.probe(factory, COLLISION_PINGS)? == Probe::Collision
        {
            return Ok(Some(factory));
        }
        Ok(None)
    }

    /// A fault found by the loop, looked at once more: a servo that stopped answering with
    /// an ID collision behind it is that collision, and both ids are held out of the goals.
    pub(crate) fn diagnose(&mut self, f: Fault) -> Result<Fault, Error> {
        if !matches!(f.kind, FaultKind::NoReply { .. }) {
            return Ok(f);
        }
        let Some(id) = self.collision_behind(f.id)? else {
            return Ok(f);
        };
        let Some(joint) = self.joint_of(id) else {
            return Ok(f);
        };
        self.joints[joint].held = true;
        self.joints[f.joint].held = true;
        Ok(Fault {
            joint,
            id,
            kind: FaultKind::IdCollision {
                silent_id: (id != f.id).then_some(f.id),
            },
        })
    }

    /// The ids held out of the goals now.
    pub(crate) fn held_ids(&self) -> Vec<u8> {
        (0..NUM_JOINTS)
            .filter(|k| self.joints[*k].held)
            .map(|k| self.ids[k])
            .collect()
    }
}
