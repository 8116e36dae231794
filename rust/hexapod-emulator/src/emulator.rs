//! An emulated bus of AX-12A servos: full control tables with their defaults, the
//! Protocol 1.0 instructions as the manual describes them, servo motion, and fault
//! injection. Transport-free: [`Emulator::receive`] takes bytes and returns the replies to
//! send; [`crate::pty`] puts it on a pseudo-terminal.
//!
//! Two motion models: by default the servos move with `ax12::Ax12Motion`
//! (the model the MuJoCo environment uses for its set-points); with a ground truth
//! ([`Emulator::with_truth`], `hexapod emulate --truth FILE`) they are the physical model of
//! [`crate::truth`], which shares no code with the simulation's servos.

use crate::truth::{Drive, Hand, TruthBus, TruthParams};
use ax12::{Ax12Motion, RAD_PER_TICK};
use dynamixel::control_table::{self, Register, TABLE, TABLE_SIZE};
use dynamixel::parser::{Frame, Parser};
use dynamixel::protocol::{self, Instruction, BROADCAST_ID};
use dynamixel::StatusError;
use hexapod_core::kinematics::RobotGeometry;
use hexapod_core::NUM_JOINTS;

/// Faults to inject.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Faults {
    /// Fraction of replies not sent (0–1).
    pub drop_fraction: f64,
    /// Fraction of replies sent with a wrong checksum (0–1).
    pub corrupt_fraction: f64,
    /// Extra delay before every reply [µs].
    pub delay_us: u64,
    /// This servo reports full load and trips its overload alarm while its torque is on.
    pub overload_id: Option<u8>,
    /// Supply voltage [V] (default 12.0).
    pub supply_voltage: Option<f64>,
    /// Answer nothing at all.
    pub silent: bool,
    /// One servo that runs hot (the others stay at 32 °C).
    pub hot: Option<HotServo>,
    /// This servo stops answering once the emulated time reaches this many seconds.
    pub mute: Option<(u8, f64)>,
    /// Seed of the fault generator.
    pub seed: u64,
}

/// A servo whose temperature is `celsius` once the emulated time reaches `after_s` (32 °C
/// before): at or above its Temperature Limit it raises the overheating alarm and, as its
/// Shutdown register says (the default does), turns its torque off; the alarm clears when it
/// is cooler again.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HotServo {
    /// Servo id.
    pub id: u8,
    /// Its temperature [°C].
    pub celsius: f64,
    /// From this emulated time on [s].
    pub after_s: f64,
}

/// One emulated servo.
#[derive(Debug, Clone)]
pub struct Servo {
    table: [u8; TABLE_SIZE],
    motion: Ax12Motion,
    registered: Option<(u8, Vec<u8>)>,
    alarm: u8,
}

impl Servo {
    /// A servo with factory defaults and the given id, at the centre.
    pub fn new(id: u8) -> Self {
        let mut s = Servo {
            table: [0; TABLE_SIZE],
            motion: Ax12Motion::at(512),
            registered: None,
            alarm: 0,
        };
        s.factory_reset();
        s.table[usize::from(control_table::ID.addr)] = id;
        s
    }

    fn factory_reset(&mut self) {
        for r in TABLE.iter() {
            self.put(r, r.default);
        }
        let pos = self.motion.present_ticks();
        self.put(&control_table::PRESENT_POSITION, pos);
        self.put(&control_table::GOAL_POSITION, pos);
        self.registered = None;
        self.alarm = 0;
    }

    fn put(&mut self, r: &Register, v: u16) {
        let a = usize::from(r.addr);
        self.table[a] = v.to_le_bytes()[0];
        if r.size == 2 {
            self.table[a + 1] = v.to_le_bytes()[1];
        }
    }

    /// A register's value.
    pub fn get(&self, r: &Register) -> u16 {
        let a = usize::from(r.addr);
        if r.size == 2 {
            u16::from_le_bytes([self.table[a], self.table[a + 1]])
        } else {
            u16::from(self.table[a])
        }
    }

    /// The servo's id.
    pub fn id(&self) -> u8 {
        self.table[usize::from(control_table::ID.addr)]
    }

    /// The error bits it reports now.
    pub fn error_bits(&self) -> u8 {
        let mut e = self.alarm;
        let v = self.get(&control_table::PRESENT_VOLTAGE);
        if v < self.get(&control_table::MIN_VOLTAGE_LIMIT)
            || v > self.get(&control_table::MAX_VOLTAGE_LIMIT)
        {
            e |= StatusError::INPUT_VOLTAGE;
        }
        e
    }

    /// Writes `data` from `addr` as WRITE does: every byte must land on a writable
    /// register and every value inside its range, or nothing is written (range error).
    fn write(&mut self, addr: u8, data: &[u8]) -> u8 {
        let end = usize::from(addr) + data.len();
        if data.is_empty() || end > TABLE_SIZE {
            return StatusError::RANGE;
        }
        let mut k = 0;
        let mut updates = Vec::new();
        while k < data.len() {
            let a = addr + k as u8;
            let Some(r) = control_table::register_at(a) else {
                return StatusError::RANGE;
            };
            if r.access == control_table::Access::R || k + usize::from(r.size) > data.len() {
                return StatusError::RANGE;
            }
            let v = if r.size == 2 {
                u16::from_le_bytes([data[k], data[k + 1]])
            } else {
                u16::from(data[k])
            };
            if v < r.min || v > r.max {
                return StatusError::RANGE;
            }
            updates.push((*r, v));
            k += usize::from(r.size);
        }
        let mut err = 0;
        for (r, v) in updates {
            if r.addr == control_table::GOAL_POSITION.addr {
                let (lo, hi) = self.limits();
                if v < lo || v > hi {
                    err |= StatusError::ANGLE_LIMIT;
                }
            }
            if r.addr == control_table::TORQUE_LIMIT.addr && v > 0 {
                // Writing the torque limit revives a servo after an alarm shutdown.
                self.alarm &= !StatusError::OVERLOAD;
            }
            self.put(&r, v);
        }
        err
    }

    fn limits(&self) -> (u16, u16) {
        (
            self.get(&control_table::CW_ANGLE_LIMIT),
            self.get(&control_table::CCW_ANGLE_LIMIT),
        )
    }

    fn read(&self, addr: u8, len: u8) -> Option<Vec<u8>> {
        let end = usize::from(addr) + usize::from(len);
        if len == 0 || end > TABLE_SIZE {
            return None;
        }
        Some(self.table[usize::from(addr)..end].to_vec())
    }

    fn torque_on(&self) -> bool {
        self.get(&control_table::TORQUE_ENABLE) == 1 && self.get(&control_table::TORQUE_LIMIT) > 0
    }

    /// An overloaded servo with its torque on raises the alarm and, as its Shutdown
    /// register says (the default does), shuts down: torque off, torque limit 0 (e-manual).
    fn overload_shutdown(&mut self, overloaded: bool) {
        if overloaded {
            self.alarm |= StatusError::OVERLOAD;
            if self.get(&control_table::SHUTDOWN) & u16::from(StatusError::OVERLOAD) != 0 {
                self.put(&control_table::TORQUE_ENABLE, 0);
                self.put(&control_table::TORQUE_LIMIT, 0);
            }
        }
    }

    /// The registers the ground-truth model's drive reads.
    fn drive(&self) -> Drive {
        Drive {
            torque_on: self.torque_on(),
            goal: self.get(&control_table::GOAL_POSITION),
            moving_speed: self.get(&control_table::MOVING_SPEED),
            torque_limit: self.get(&control_table::TORQUE_LIMIT),
            margin: [
                self.get(&control_table::CW_COMPLIANCE_MARGIN),
                self.get(&control_table::CCW_COMPLIANCE_MARGIN),
            ],
            slope: [
                self.get(&control_table::CW_COMPLIANCE_SLOPE),
                self.get(&control_table::CCW_COMPLIANCE_SLOPE),
            ],
            punch: self.get(&control_table::PUNCH),
            limits: [
                self.get(&control_table::CW_ANGLE_LIMIT),
                self.get(&control_table::CCW_ANGLE_LIMIT),
            ],
        }
    }

    /// Advances the servo by `dt` [s] with `overloaded`, `supply` [V] and, when given,
    /// `temperature` [°C] conditions; with a ground truth, its motion is `truth`'s reading.
    fn advance(
        &mut self,
        dt: f64,
        overloaded: bool,
        supply: f64,
        temperature: Option<f64>,
        truth: Option<crate::truth::Reading>,
    ) {
        if let Some(t) = temperature {
            let c = t.round().clamp(0.0, 255.0) as u16;
            self.put(&control_table::PRESENT_TEMPERATURE, c);
            if c >= self.get(&control_table::TEMPERATURE_LIMIT) {
                self.alarm |= StatusError::OVERHEATING;
                if self.get(&control_table::SHUTDOWN) & u16::from(StatusError::OVERHEATING) != 0 {
                    self.put(&control_table::TORQUE_ENABLE, 0);
                }
            } else {
                self.alarm &= !StatusError::OVERHEATING;
            }
        }
        self.put(
            &control_table::PRESENT_VOLTAGE,
            (supply * 10.0).round().clamp(0.0, 255.0) as u16,
        );
        let torque = self.torque_on();
        let goal = self.get(&control_table::GOAL_POSITION);
        let (lo, hi) = self.limits();
        if let Some(r) = truth {
            let load = if overloaded && torque {
                1023 | (r.load & 0x400)
            } else {
                r.load
            };
            self.overload_shutdown(overloaded && torque);
            self.put(&control_table::PRESENT_POSITION, r.position);
            self.put(&control_table::PRESENT_SPEED, r.speed);
            self.put(&control_table::PRESENT_LOAD, load);
            self.put(&control_table::MOVING, u16::from(torque && r.moving));
            return;
        }
        let speed_ticks = if torque {
            self.motion
                .step(dt, goal, self.get(&control_table::MOVING_SPEED), lo, hi)
        } else {
            0.0
        };
        let speed_rad_s = speed_ticks * RAD_PER_TICK;
        let speed = ax12::rad_s_to_speed(speed_rad_s);
        let units = f64::from(speed & 0x3FF);
        let dir = speed & 0x400;
        let load = if overloaded && torque {
            1023 | dir
        } else if torque {
            // Inferred load: grows with speed; a model, not a measurement.
            ((units * 0.3).round() as u16).min(1023) | dir
        } else {
            0
        };
        self.overload_shutdown(overloaded && torque);
        let pos = self.motion.present_ticks();
        self.put(&control_table::PRESENT_POSITION, pos);
        self.put(&control_table::PRESENT_SPEED, speed);
        self.put(&control_table::PRESENT_LOAD, load);
        let moving = torque
            && (f64::from(goal.clamp(lo.min(hi), hi.max(lo))) - self.motion.position_ticks).abs()
                > 0.5;
        self.put(&control_table::MOVING, u16::from(moving));
    }
}

/// What the emulator sends back for one received packet.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Reply {
    /// The bytes.
    pub bytes: Vec<u8>,
    /// Delay before sending [µs]: the servo's return delay plus any injected delay.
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

/// The bus of emulated servos. Each servo answers to the id in its control table, at once
/// after a WRITE of its ID register or a RESET; servos that share an id all execute what is
/// sent to it and answer together, so their replies collide on the wire and arrive garbled
/// (see [`Emulator::receive`]), as on a real bus.
#[derive(Debug, Clone)]
pub struct Emulator {
    servos: Vec<Servo>,
    parser: Parser,
    faults: Faults,
    rng: u64,
    clock_s: f64,
    truth: Option<TruthBus>,
}

impl Emulator {
    /// Servos with the given ids at factory defaults.
    pub fn new(ids: &[u8], faults: Faults) -> Self {
        let servos = ids.iter().map(|id| Servo::new(*id)).collect();
        let rng = faults.seed ^ 0x9E37_79B9_7F4A_7C15;
        let mut e = Emulator {
            servos,
            parser: Parser::new(),
            faults,
            rng,
            clock_s: 0.0,
            truth: None,
        };
        e.advance(0.0); // present values (voltage, load) from the start
        e
    }

    /// Servos with the given ids whose motion is the ground-truth model of
    /// [`crate::truth`] with `params` on a robot of `geometry` (the servos of
    /// `params.ids`; others on the bus do not move). The supply voltage is the truth's
    /// (unless `faults` sets one).
    pub fn with_truth(
        ids: &[u8],
        mut faults: Faults,
        params: TruthParams,
        geometry: RobotGeometry,
    ) -> Self {
        faults.supply_voltage = faults.supply_voltage.or(Some(params.supply_voltage_v));
        let mut e = Emulator::new(ids, faults);
        e.truth = Some(TruthBus::new(params, geometry));
        e.advance(0.0);
        e
    }

    /// The ground truth, if the servos have one.
    pub fn truth(&self) -> Option<&TruthBus> {
        self.truth.as_ref()
    }

    /// What a person's hand does to the legs (only with a ground truth).
    pub fn set_hand(&mut self, hand: Hand) {
        if let Some(t) = self.truth.as_mut() {
            t.set_hand(hand);
        }
    }

    /// Emulated time [s].
    pub fn clock_s(&self) -> f64 {
        self.clock_s
    }

    /// The servo with `id`, if present.
    pub fn servo(&self, id: u8) -> Option<&Servo> {
        self.servos.iter().find(|s| s.id() == id)
    }

    /// Ids on the bus.
    pub fn ids(&self) -> Vec<u8> {
        let mut ids: Vec<u8> = self.servos.iter().map(Servo::id).collect();
        ids.sort_unstable();
        ids.dedup();
        ids
    }

    /// How many servos answer to `id` (more than one: their replies collide).
    pub fn count(&self, id: u8) -> usize {
        self.servos.iter().filter(|s| s.id() == id).count()
    }

    /// Advances every servo by `dt` [s].
    pub fn advance(&mut self, dt: f64) {
        self.clock_s += dt;
        let supply = self.faults.supply_voltage.unwrap_or(12.0);
        let hot = self.faults.hot;
        if let Some(truth) = self.truth.as_mut() {
            let mut drives = [None; NUM_JOINTS];
            for (k, d) in drives.iter_mut().enumerate() {
                let id = truth.params().ids[k];
                *d = self.servos.iter().find(|s| s.id() == id).map(Servo::drive);
            }
            truth.advance(dt, &drives);
        }
        for s in self.servos.iter_mut() {
            let id = s.id();
            let temperature = hot
                .filter(|h| h.id == id && self.clock_s >= h.after_s)
                .map(|h| h.celsius);
            let reading = self.truth.as_ref().and_then(|t| {
                t.joint_of(id)
                    .map(|k| t.reading(k, s.get(&control_table::GOAL_POSITION)))
            });
            s.advance(
                dt,
                self.faults.overload_id == Some(id),
                supply,
                temperature,
                reading,
            );
        }
    }

    fn random(&mut self) -> f64 {
        // xorshift64*: deterministic for a seed.
        self.rng ^= self.rng >> 12;
        self.rng ^= self.rng << 25;
        self.rng ^= self.rng >> 27;
        (self.rng.wrapping_mul(0x2545_F491_4F6C_DD1D) >> 11) as f64 / (1u64 << 53) as f64
    }

    /// Feeds received bytes; returns an event per complete packet.
    pub fn receive(&mut self, bytes: &[u8]) -> Vec<Event> {
        self.parser.push(bytes);
        let mut events = Vec::new();
        while let Some(frame) = self.parser.next_frame() {
            let muted =
                matches!(self.faults.mute, Some((id, t)) if id == frame.id && self.clock_s >= t);
            let reply = self
                .execute(&frame)
                .filter(|_| !muted)
                .and_then(|r| self.inject(r));
            events.push(Event {
                received: frame,
                reply,
            });
        }
        events
    }

    fn inject(&mut self, mut r: Reply) -> Option<Reply> {
        if self.faults.silent {
            return None;
        }
        if self.faults.drop_fraction > 0.0 && self.random() < self.faults.drop_fraction {
            return None;
        }
        if self.faults.corrupt_fraction > 0.0 && self.random() < self.faults.corrupt_fraction {
            if let Some(last) = r.bytes.last_mut() {
                *last ^= 0x5A;
            }
        }
        r.delay_us += self.faults.delay_us;
        Some(r)
    }

    /// Executes one instruction packet; the reply, if the servo sends one.
    fn execute(&mut self, f: &Frame) -> Option<Reply> {
        let Some(instr) = Instruction::from_code(f.code) else {
            let replies = self
                .servos
                .iter()
                .filter(|s| s.id() == f.id)
                .filter_map(|s| Self::reply_from(s, f.id, StatusError::INSTRUCTION, &[], 2))
                .collect();
            return collide(replies);
        };
        if instr == Instruction::SyncWrite {
            if f.id == BROADCAST_ID && f.params.len() >= 2 {
                let (addr, n) = (f.params[0], usize::from(f.params[1]));
                if n > 0 && (f.params.len() - 2) % (n + 1) == 0 {
                    for chunk in f.params[2..].chunks(n + 1) {
                        for s in self.servos.iter_mut().filter(|s| s.id() == chunk[0]) {
                            s.write(addr, &chunk[1..]);
                        }
                    }
                }
            }
            return None;
        }
        // Every servo the packet is for, by its id now (a broadcast: all of them).
        let targets: Vec<usize> = (0..self.servos.len())
            .filter(|k| f.id == BROADCAST_ID || self.servos[*k].id() == f.id)
            .collect();
        let mut replies = Vec::new();
        for k in targets {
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
            if f.id != BROADCAST_ID {
                // The status carries the id the request was sent to (a servo that has just
                // taken a new id still answers this request from its old one).
                if let Some(r) = Self::reply_from(&self.servos[k], f.id, err, &data, level) {
                    replies.push(r);
                }
            }
        }
        collide(replies)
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

#[cfg(test)]
mod tests {
    use super::*;

    fn one(e: &mut Emulator, packet: Vec<u8>) -> Option<Reply> {
        let mut ev = e.receive(&packet);
        assert_eq!(ev.len(), 1);
        ev.remove(0).reply
    }

    fn status(r: Option<Reply>) -> (u8, u8, Vec<u8>) {
        let r = r.expect("a reply");
        let mut p = Parser::new();
        p.push(&r.bytes);
        let f = p.next_frame().expect("a valid status packet");
        (f.id, f.code, f.params)
    }

    #[test]
    fn ping_read_write_and_defaults() {
        let mut e = Emulator::new(&[1, 2], Faults::default());
        let r = one(&mut e, protocol::ping(2).unwrap());
        assert_eq!(r.as_ref().map(|r| r.delay_us), Some(500)); // return delay 250 × 2 µs
        assert_eq!(status(r), (2, 0, vec![]));
        assert_eq!(
            status(one(&mut e, protocol::read(1, 0, 3).unwrap())),
            (1, 0, vec![12, 0, 24])
        );
        assert_eq!(one(&mut e, protocol::ping(9).unwrap()), None);
        // Write goal + speed, torque on, move.
        assert_eq!(
            status(one(&mut e, protocol::write(1, 24, &[1]).unwrap())).1,
            0
        );
        assert_eq!(
            status(one(
                &mut e,
                protocol::write(1, 30, &[0x00, 0x03, 0x64, 0x00]).unwrap()
            ))
            .1,
            0
        );
        for _ in 0..100 {
            e.advance(0.01);
        }
        // 100 units = 227 ticks/s: 1 s from 512 reaches 739.
        let pos = e.servo(1).unwrap().get(&control_table::PRESENT_POSITION);
        assert!((pos as i32 - 739).abs() <= 1, "{pos}");
        assert_eq!(e.servo(1).unwrap().get(&control_table::MOVING), 1);
        // Out of range and read-only writes: range error, nothing written.
        assert_eq!(
            status(one(&mut e, protocol::write(1, 30, &[0x00, 0x04]).unwrap())).1,
            StatusError::RANGE
        );
        assert_eq!(
            status(one(&mut e, protocol::write(1, 36, &[0, 0]).unwrap())).1,
            StatusError::RANGE
        );
        assert_eq!(e.servo(1).unwrap().get(&control_table::GOAL_POSITION), 768);
        // Unknown instruction.
        let mut bad = Vec::new();
        protocol::encode_into(&mut bad, 1, 0x42, &[]).unwrap();
        assert_eq!(status(one(&mut e, bad)).1, StatusError::INSTRUCTION);
    }

    #[test]
    fn sync_write_broadcast_reg_write_action_and_reset() {
        let mut e = Emulator::new(&[1, 2, 3], Faults::default());
        let s = protocol::sync_write(30, 2, &[(1, &[0x10, 0x01]), (3, &[0x20, 0x02])]).unwrap();
        assert_eq!(one(&mut e, s), None);
        assert_eq!(
            e.servo(1).unwrap().get(&control_table::GOAL_POSITION),
            0x110
        );
        assert_eq!(e.servo(2).unwrap().get(&control_table::GOAL_POSITION), 512);
        assert_eq!(
            e.servo(3).unwrap().get(&control_table::GOAL_POSITION),
            0x220
        );
        assert_eq!(
            one(&mut e, protocol::write(BROADCAST_ID, 25, &[1]).unwrap()),
            None
        );
        assert!(e
            .ids()
            .iter()
            .all(|id| e.servo(*id).unwrap().get(&control_table::LED) == 1));
        assert_eq!(
            status(one(&mut e, protocol::reg_write(2, 30, &[0, 1]).unwrap())).1,
            0
        );
        assert_eq!(e.servo(2).unwrap().get(&control_table::REGISTERED), 1);
        assert_eq!(e.servo(2).unwrap().get(&control_table::GOAL_POSITION), 512);
        assert_eq!(one(&mut e, protocol::action(BROADCAST_ID).unwrap()), None);
        assert_eq!(e.servo(2).unwrap().get(&control_table::GOAL_POSITION), 256);
        // ACTION without REG_WRITE: instruction error.
        assert_eq!(
            status(one(&mut e, protocol::action(2).unwrap())).1,
            StatusError::INSTRUCTION
        );
        // RESET: factory defaults, id 1.
        assert_eq!(
            status(one(&mut e, protocol::write(3, 5, &[0]).unwrap())).1,
            0
        );
        let r = one(&mut e, protocol::reset(3).unwrap());
        assert_eq!(status(r).0, 3);
        assert_eq!(e.ids(), vec![1, 2]);
        assert_eq!(
            e.servo(1).unwrap().get(&control_table::RETURN_DELAY_TIME),
            250
        );
    }

    #[test]
    fn status_return_level_and_corrupt_packets() {
        let mut e = Emulator::new(&[1], Faults::default());
        // Level 1: the write that sets it is already not answered; READ still is.
        assert_eq!(one(&mut e, protocol::write(1, 16, &[1]).unwrap()), None);
        assert_eq!(one(&mut e, protocol::write(1, 25, &[1]).unwrap()), None);
        assert_eq!(
            status(one(&mut e, protocol::read(1, 25, 1).unwrap())).2,
            vec![1]
        );
        // Level 0: only PING.
        assert_eq!(one(&mut e, protocol::write(1, 16, &[0]).unwrap()), None);
        assert_eq!(one(&mut e, protocol::read(1, 25, 1).unwrap()), None);
        assert!(one(&mut e, protocol::ping(1).unwrap()).is_some());
        let mut p = protocol::ping(1).unwrap();
        *p.last_mut().unwrap() ^= 1;
        assert!(e.receive(&p).is_empty());
    }

    #[test]
    fn faults() {
        let mut e = Emulator::new(
            &[1, 2],
            Faults {
                overload_id: Some(2),
                supply_voltage: Some(5.5),
                ..Faults::default()
            },
        );
        for id in [1, 2] {
            assert_eq!(
                status(one(&mut e, protocol::write(id, 24, &[1]).unwrap())).1,
                StatusError::INPUT_VOLTAGE
            );
        }
        e.advance(0.01);
        let s2 = e.servo(2).unwrap();
        assert_eq!(
            s2.get(&control_table::TORQUE_ENABLE),
            0,
            "alarm shutdown turns torque off"
        );
        assert_eq!(s2.get(&control_table::TORQUE_LIMIT), 0);
        assert_eq!(s2.get(&control_table::PRESENT_VOLTAGE), 55);
        let (_, err, _) = status(one(&mut e, protocol::ping(2).unwrap()));
        assert_eq!(err, StatusError::OVERLOAD | StatusError::INPUT_VOLTAGE);
        assert_eq!(e.servo(1).unwrap().get(&control_table::TORQUE_ENABLE), 1);
        // Writing the torque limit revives it.
        one(&mut e, protocol::write(2, 34, &[0xFF, 0x03]).unwrap());
        assert_eq!(e.servo(2).unwrap().error_bits() & StatusError::OVERLOAD, 0);

        let mut e = Emulator::new(
            &[1],
            Faults {
                drop_fraction: 0.5,
                corrupt_fraction: 0.2,
                seed: 7,
                ..Faults::default()
            },
        );
        let (mut none, mut bad, mut good) = (0, 0, 0);
        for _ in 0..1000 {
            match one(&mut e, protocol::ping(1).unwrap()) {
                None => none += 1,
                Some(r) => {
                    let mut p = Parser::new();
                    p.push(&r.bytes);
                    if p.next_frame().is_some() {
                        good += 1
                    } else {
                        bad += 1
                    }
                }
            }
        }
        assert!((400..600).contains(&none), "{none}");
        assert!((50..160).contains(&bad), "{bad}");
        assert_eq!(none + bad + good, 1000);
        let mut e = Emulator::new(
            &[1],
            Faults {
                silent: true,
                ..Faults::default()
            },
        );
        assert_eq!(one(&mut e, protocol::ping(1).unwrap()), None);
    }

    #[test]
    fn a_hot_servo_shuts_down_and_a_muted_one_falls_silent() {
        let mut e = Emulator::new(
            &[1, 2],
            Faults {
                hot: Some(HotServo {
                    id: 2,
                    celsius: 75.0,
                    after_s: 0.0,
                }),
                mute: Some((1, 0.5)),
                ..Faults::default()
            },
        );
        one(&mut e, protocol::write(2, 24, &[1]).unwrap());
        e.advance(0.01);
        let s2 = e.servo(2).unwrap();
        assert_eq!(s2.get(&control_table::PRESENT_TEMPERATURE), 75);
        assert_eq!(
            s2.get(&control_table::TORQUE_ENABLE),
            0,
            "overheating shutdown"
        );
        assert_eq!(
            e.servo(1).unwrap().get(&control_table::PRESENT_TEMPERATURE),
            32
        );
        let (_, err, _) = status(one(&mut e, protocol::ping(2).unwrap()));
        assert_eq!(err, StatusError::OVERHEATING);
        // Below the limit (raised to 80 °C) the alarm clears.
        one(&mut e, protocol::write(2, 11, &[80]).unwrap());
        e.advance(0.01);
        assert_eq!(e.servo(2).unwrap().error_bits(), 0);
        // Servo 1 answers until 0.5 s of emulated time, then never again; servo 2 still does.
        assert!(one(&mut e, protocol::ping(1).unwrap()).is_some());
        e.advance(0.5);
        assert_eq!(one(&mut e, protocol::ping(1).unwrap()), None);
        assert!(one(&mut e, protocol::ping(2).unwrap()).is_some());
    }

    #[test]
    fn a_write_of_the_id_rekeys_at_once_and_colliding_ids_garble_their_replies() {
        let mut e = Emulator::new(&[1, 2, 3], Faults::default());
        // WRITE ID 3 → 5: the status of that write still comes as 3, then 5 answers, 3 not.
        assert_eq!(
            status(one(&mut e, protocol::write(3, 3, &[5]).unwrap())),
            (3, 0, vec![])
        );
        assert_eq!(e.ids(), vec![1, 2, 5]);
        assert_eq!(status(one(&mut e, protocol::ping(5).unwrap())).0, 5);
        assert_eq!(one(&mut e, protocol::ping(3).unwrap()), None);
        // RESET gives servo 5 the factory id 1, which servo 1 has: two servos, one id.
        one(&mut e, protocol::reset(5).unwrap());
        assert_eq!(e.ids(), vec![1, 2]);
        assert_eq!(e.count(1), 2);
        // Both answer a PING at once: the reply is garbled, not one servo's.
        let r = one(&mut e, protocol::ping(1).unwrap()).unwrap();
        let mut p = Parser::new();
        p.push(&r.bytes);
        assert!(p.next_frame().is_none(), "{:02x?}", r.bytes);
        // Both execute what is sent to id 1.
        one(&mut e, protocol::write(1, 25, &[1]).unwrap());
        assert!(e
            .servos
            .iter()
            .filter(|s| s.id() == 1)
            .all(|s| s.get(&control_table::LED) == 1));
        // Giving them different ids is impossible by id (both take it), as on a real bus.
        one(&mut e, protocol::write(1, 3, &[7]).unwrap());
        assert_eq!(e.count(7), 2);
    }
}
