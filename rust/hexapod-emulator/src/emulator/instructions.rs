//! Received packets: the Protocol 1.0 instructions executed by the servos they are for,
//! the status replies, and the collision of replies from servos that share an id.

use super::{Emulator, Servo};
use dynamixel::control_table;
use dynamixel::parser::Frame;
use dynamixel::protocol::{self, Instruction, BROADCAST_ID};
use dynamixel::StatusError;

/// What the emulator sends back for one received packet.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Reply {
    /// The bytes.
    pub bytes: Vec<u8>,
    /// Delay before sending \[µs]: the servo's return delay plus any injected delay.
    pub delay_us: u64,
}

/// A received packet and what was done with it, for recording.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Event {
    /// The packet as received.
    pub received: Frame,
    /// The reply, if one was sent.
    pub reply: Option<Reply>,
}

impl Emulator {
    /// Feeds received bytes; returns an event per complete packet.
    pub fn receive(&mut self, bytes: &[u8]) -> Vec<Event> {
        self.parser.push(bytes);
        let mut events = Vec::new();
        while let Some(frame) = self.parser.next_frame() {
            let muted = self
                .faults
                .mute
                .is_some_and(|m| m.id == frame.id && self.syncs >= m.after_syncs);
            let (reply, off_read) = self.execute(&frame);
            let unchanged = off_read.and(reply.as_ref()).map(|r| r.bytes.clone());
            let reply = reply.filter(|_| !muted).and_then(|r| self.inject(r));
            if let (Some(k), Some(sent), Some(bytes)) = (off_read, reply.as_ref(), unchanged) {
                if sent.bytes == bytes {
                    self.note_off_read(k);
                }
            }
            events.push(Event {
                received: frame,
                reply,
            });
        }
        events
    }

    /// Executes one instruction packet; the reply, if the servo sends one, and the servo
    /// whose reply, if it arrives intact, shows its Torque Enable 0 (for the reset records).
    fn execute(&mut self, f: &Frame) -> (Option<Reply>, Option<usize>) {
        let Some(instr) = Instruction::from_code(f.code) else {
            let replies = self
                .servos
                .iter()
                .filter(|s| s.id() == f.id)
                .filter_map(|s| Self::reply_from(s, f.id, StatusError::INSTRUCTION, &[], 2))
                .collect();
            return (collide(replies), None);
        };
        if instr == Instruction::SyncWrite {
            if f.id == BROADCAST_ID && f.params.len() >= 2 {
                let (addr, n) = (f.params[0], usize::from(f.params[1]));
                if n > 0 && (f.params.len() - 2) % (n + 1) == 0 {
                    let goal = covers(addr, n, control_table::GOAL_POSITION.addr);
                    for chunk in f.params[2..].chunks(n + 1) {
                        for k in 0..self.servos.len() {
                            if self.servos[k].id() == chunk[0] {
                                let err = self.servos[k].write(addr, &chunk[1..]);
                                if goal && err & StatusError::RANGE == 0 {
                                    self.note_sync_goal(k);
                                }
                            }
                        }
                    }
                    self.syncs += 1;
                    self.apply_scheduled();
                }
            }
            return (None, None);
        }
        // Every servo the packet is for, by its id now (a broadcast: all of them).
        let targets: Vec<usize> = (0..self.servos.len())
            .filter(|k| f.id == BROADCAST_ID || self.servos[*k].id() == f.id)
            .collect();
        let alone = f.id != BROADCAST_ID && targets.len() == 1;
        let mut off_read = None;
        let mut replies = Vec::new();
        for k in targets {
            let torque_before = self.servos[k].get(&control_table::TORQUE_ENABLE);
            let (err, data, level) = {
                let s = &mut self.servos[k];
                match instr {
                    Instruction::Ping => (0, Vec::new(), 0),
                    Instruction::Read => match f.params.as_slice() {
                        [addr, len] => match s.read(*addr, *len) {
                            Some(d) => (0, d, 1),
                            None => (StatusError::RANGE, Vec::new(), 1),
                        },
                        _ => (StatusError::INSTRUCTION, Vec::new(), 1),
                    },
                    Instruction::Write => match f.params.split_first() {
                        Some((addr, data)) => (s.write(*addr, data), Vec::new(), 2),
                        None => (StatusError::INSTRUCTION, Vec::new(), 2),
                    },
                    Instruction::RegWrite => match f.params.split_first() {
                        Some((addr, data)) => {
                            s.registered = Some((*addr, data.to_vec()));
                            s.put(&control_table::REGISTERED, 1);
                            (0, Vec::new(), 2)
                        }
                        None => (StatusError::INSTRUCTION, Vec::new(), 2),
                    },
                    Instruction::Action => match s.registered.take() {
                        Some((addr, data)) => {
                            s.put(&control_table::REGISTERED, 0);
                            (s.write(addr, &data), Vec::new(), 2)
                        }
                        None => (StatusError::INSTRUCTION, Vec::new(), 2),
                    },
                    Instruction::Reset => {
                        s.factory_reset();
                        (0, Vec::new(), 2)
                    }
                    Instruction::SyncWrite => continue,
                }
            };
            let torque = control_table::TORQUE_ENABLE.addr;
            match (instr, f.params.as_slice()) {
                (Instruction::Read, [addr, len])
                    if alone
                        && covers(*addr, usize::from(*len), torque)
                        && data.get(usize::from(torque - addr)) == Some(&0) =>
                {
                    off_read = Some(k);
                }
                (Instruction::Write, [addr, rest @ ..]) if err & StatusError::RANGE == 0 => {
                    let goal = covers(*addr, rest.len(), control_table::GOAL_POSITION.addr);
                    self.note_write(k, torque_before, goal);
                }
                _ => {}
            }
            if f.id != BROADCAST_ID {
                // The status carries the id the request was sent to (a servo that has just
                // taken a new id still answers this request from its old one).
                if let Some(r) = Self::reply_from(&self.servos[k], f.id, err, &data, level) {
                    replies.push(r);
                }
            }
        }
        (collide(replies), off_read)
    }

    /// A status packet from servo `s` as `id`, if its status return level allows one for
    /// an instruction of `level` (0 = PING, 1 = READ, 2 = others).
    fn reply_from(s: &Servo, id: u8, err: u8, data: &[u8], level: u8) -> Option<Reply> {
        if level > 0 && s.get(&control_table::STATUS_RETURN_LEVEL) < u16::from(level) {
            return None;
        }
        let bytes = protocol::status(id, err | s.error_bits(), data).ok()?;
        Some(Reply {
            bytes,
            delay_us: 2 * u64::from(s.get(&control_table::RETURN_DELAY_TIME)),
        })
    }
}

/// Whether `len` bytes from `addr` include address `at`.
fn covers(addr: u8, len: usize, at: u8) -> bool {
    addr <= at && usize::from(at) < usize::from(addr) + len
}

/// What the wire carries when several servos answer at once: nothing for none, the reply
/// for one; for more, the bytes driven together (a low bit wins on the open-drain bus, so
/// they are AND-ed) and a checksum that fails, so no client takes the mixture for a status.
fn collide(replies: Vec<Reply>) -> Option<Reply> {
    let mut it = replies.into_iter();
    let first = it.next()?;
    let mut bytes = first.bytes;
    let mut delay_us = first.delay_us;
    let mut collided = false;
    for r in it {
        collided = true;
        delay_us = delay_us.min(r.delay_us);
        if r.bytes.len() > bytes.len() {
            bytes.resize(r.bytes.len(), u8::MAX);
        }
        for (b, o) in bytes.iter_mut().zip(&r.bytes) {
            *b &= *o;
        }
    }
    if collided && bytes.len() > 3 {
        let n = bytes.len();
        bytes[n - 1] = !protocol::checksum(&bytes[2..n - 1]);
    }
    Some(Reply { bytes, delay_us })
}
