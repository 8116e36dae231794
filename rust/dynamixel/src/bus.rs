//! A Dynamixel bus over any serial port (a U2D2 or USB2AX adapter, an HC-05 link, or the
//! emulator's pseudo-terminal).
//!
//! Every request waits for its status packet at most the reply timeout: the time to send the
//! request and receive the reply at the baud rate (10 bits a byte), plus the servos' return
//! delay, plus the adapter's latency ([`BusConfig::latency_us`]; an FTDI adapter's latency
//! timer is 16 ms by default). A missing or corrupt reply is retried up to
//! [`BusConfig::retries`] times. With status return level 1 only READ and PING are answered,
//! with 0 only PING, and the bus does not wait for replies that will not come.

use crate::control_table::Register;
use crate::error::{Error, Result};
use crate::parser::Parser;
use crate::protocol::{self, Instruction, Status, BROADCAST_ID};
use crate::StatusError;
use serialport::SerialPort;
use std::io::{Read, Write};
use std::time::{Duration, Instant};

/// Read timeout of the port: how long one read call may block while a reply is awaited,
/// and so the most a wait can overshoot its deadline.
pub const PORT_POLL: Duration = Duration::from_millis(1);

/// Settings of the bus.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct BusConfig {
    /// Baud rate [bit/s] (the AX-12A's default register value 1 means 1 Mbps).
    pub baud: u32,
    /// Extra attempts after a missing or corrupt reply.
    pub retries: u32,
    /// Adapter and operating-system latency added to every reply timeout \[µs].
    pub latency_us: u64,
    /// The servos' return delay \[µs] (register 5 × 2 µs; default 250 × 2 = 500 µs).
    pub return_delay_us: u64,
    /// The servos' status return level (0, 1 or 2).
    pub status_return_level: u8,
}

impl Default for BusConfig {
    fn default() -> Self {
        BusConfig {
            baud: 1_000_000,
            retries: 2,
            latency_us: 20_000,
            return_delay_us: 500,
            status_return_level: 2,
        }
    }
}

impl BusConfig {
    /// Time on the wire of `bytes` bytes \[µs] (8N1: 10 bits a byte).
    pub fn wire_time_us(&self, bytes: usize) -> f64 {
        bytes as f64 * 10.0 * 1e6 / f64::from(self.baud)
    }

    /// Reply timeout for a request of `tx` bytes and a reply of `rx` bytes \[µs].
    pub fn reply_timeout_us(&self, tx: usize, rx: usize) -> u64 {
        self.wire_time_us(tx + rx).ceil() as u64 + self.return_delay_us + self.latency_us
    }
}

/// Who answers an id ([`Bus::probe`]).
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Probe {
    /// No reply to any PING.
    Silent,
    /// One servo: its status (error bits included).
    Answers(Status),
    /// Every PING got a garbled reply or more than one status: more than one servo answers
    /// the id, and their replies collide on the wire (random corruption garbles every one
    /// of `attempts` replies only rarely).
    Collision,
}

/// What came back for one PING in its whole reply timeout.
enum Echo {
    Silent,
    One(Status),
    /// Bytes that made no valid status (a failed checksum, a broken header), or several
    /// statuses from the id.
    Garbled,
}

/// The bus.
pub struct Bus {
    port: Box<dyn SerialPort>,
    config: BusConfig,
    parser: Parser,
    buf: Vec<u8>,
    /// Replies that never came or came corrupt, over the bus's life.
    pub missed_replies: u64,
}

impl Bus {
    /// Opens a serial device at the configured baud rate.
    pub fn open(path: &str, config: BusConfig) -> Result<Self> {
        let port = serialport::new(path, config.baud)
            .timeout(PORT_POLL)
            .open()?;
        Ok(Self::new(port, config))
    }

    /// A bus on an already open port.
    pub fn new(mut port: Box<dyn SerialPort>, config: BusConfig) -> Self {
        let _ = port.set_timeout(PORT_POLL);
        Bus {
            port,
            config,
            parser: Parser::new(),
            buf: Vec::with_capacity(256),
            missed_replies: 0,
        }
    }

    /// The settings.
    pub fn config(&self) -> &BusConfig {
        &self.config
    }

    /// Changes the status return level the bus expects (after writing it to the servos).
    pub fn set_status_return_level(&mut self, level: u8) {
        self.config.status_return_level = level.min(2);
    }

    fn expects_reply(&self, id: u8, instr: Instruction) -> bool {
        if id == BROADCAST_ID || instr == Instruction::SyncWrite {
            return false;
        }
        match instr {
            Instruction::Ping => true,
            Instruction::Read => self.config.status_return_level >= 1,
            _ => self.config.status_return_level >= 2,
        }
    }

    /// Sends `packet` to `id` and returns its status (None when no reply is expected).
    fn transact(
        &mut self,
        id: u8,
        instr: Instruction,
        packet: &[u8],
        rx_len: usize,
    ) -> Result<Option<Status>> {
        self.transact_until(id, instr, packet, rx_len, None)
    }

    /// [`Bus::transact`], ending by `deadline` if one is given: no attempt starts that
    /// could not wait its whole reply timeout before it, and the waits stop there (the
    /// port's read timeout, [`PORT_POLL`], is the only overshoot).
    fn transact_until(
        &mut self,
        id: u8,
        instr: Instruction,
        packet: &[u8],
        rx_len: usize,
        deadline: Option<Instant>,
    ) -> Result<Option<Status>> {
        let expect = self.expects_reply(id, instr);
        let timeout = Duration::from_micros(self.config.reply_timeout_us(packet.len(), rx_len));
        let attempts = 1 + if expect { self.config.retries } else { 0 };
        let mut made = 0;
        for attempt in 0..attempts {
            let start = Instant::now();
            let mut wait_end = start + timeout;
            if let Some(d) = deadline {
                if attempt > 0 && wait_end > d {
                    break;
                }
                wait_end = wait_end.min(d);
            }
            made += 1;
            let _ = self.port.clear(serialport::ClearBuffer::Input);
            self.parser.clear();
            self.port.write_all(packet)?;
            self.port.flush()?;
            if !expect {
                return Ok(None);
            }
            if let Some(s) = self.wait_status(id, rx_len, wait_end)? {
                return Ok(Some(s));
            }
            self.missed_replies += 1;
            // A reply that comes after its timeout would otherwise be taken for the answer to
            // the next request to this servo (Protocol 1.0 statuses do not say which request
            // they answer): wait it out once more and throw it away.
            let mut discard_end = Instant::now() + timeout;
            if let Some(d) = deadline {
                discard_end = discard_end.min(d);
            }
            self.discard_until(discard_end)?;
        }
        Err(Error::Timeout {
            id,
            timeout_us: timeout.as_micros() as u64,
            attempts: made,
        })
    }

    /// Reads and drops whatever arrives until `deadline`.
    fn discard_until(&mut self, deadline: Instant) -> Result<()> {
        let mut chunk = [0u8; 256];
        while Instant::now() < deadline {
            match self.port.read(&mut chunk) {
                Ok(_) => {}
                Err(e) if e.kind() == std::io::ErrorKind::TimedOut => {}
                Err(e) if e.kind() == std::io::ErrorKind::Interrupted => {}
                Err(e) => return Err(e.into()),
            }
        }
        self.parser.clear();
        Ok(())
    }

    /// The status from `id` of the expected length (`rx_len` bytes on the wire), or None at
    /// `deadline`; frames of another servo or another length are not the answer.
    fn wait_status(&mut self, id: u8, rx_len: usize, deadline: Instant) -> Result<Option<Status>> {
        let mut chunk = [0u8; 256];
        let params = rx_len.saturating_sub(6);
        loop {
            while let Some(f) = self.parser.next_frame() {
                if f.id == id && (f.params.len() == params || f.code != 0) {
                    return Ok(Some(Status {
                        id: f.id,
                        error: StatusError(f.code),
                        params: f.params,
                    }));
                }
            }
            if Instant::now() >= deadline {
                return Ok(None);
            }
            match self.port.read(&mut chunk) {
                Ok(n) => self.parser.push(&chunk[..n]),
                Err(e) if e.kind() == std::io::ErrorKind::TimedOut => {}
                Err(e) if e.kind() == std::io::ErrorKind::Interrupted => {}
                Err(e) => return Err(e.into()),
            }
        }
    }

    fn checked(status: Option<Status>) -> Result<Vec<u8>> {
        match status {
            Some(s) => s.into_result(),
            None => Ok(Vec::new()),
        }
    }

    /// PING; `Ok` if the servo answered without error bits.
    pub fn ping(&mut self, id: u8) -> Result<()> {
        let p = protocol::ping(id)?;
        Self::checked(self.transact(id, Instruction::Ping, &p, 6)?).map(|_| ())
    }

    /// PING, returning the status with its error bits instead of failing on them.
    pub fn ping_status(&mut self, id: u8) -> Result<Status> {
        let p = protocol::ping(id)?;
        self.transact(id, Instruction::Ping, &p, 6)?
            .ok_or(Error::BadReply {
                id,
                reason: "no status for PING".into(),
            })
    }

    /// PING, listening for the whole reply timeout: one status, none, or garbage.
    fn ping_echo(&mut self, id: u8) -> Result<Echo> {
        let p = protocol::ping(id)?;
        let timeout = Duration::from_micros(self.config.reply_timeout_us(p.len(), 6));
        let _ = self.port.clear(serialport::ClearBuffer::Input);
        self.parser.clear();
        let before = self.parser.stats();
        self.port.write_all(&p)?;
        self.port.flush()?;
        let end = Instant::now() + timeout;
        let mut chunk = [0u8; 256];
        let mut statuses = Vec::new();
        loop {
            while let Some(f) = self.parser.next_frame() {
                if f.id == id {
                    statuses.push(Status {
                        id: f.id,
                        error: StatusError(f.code),
                        params: f.params,
                    });
                }
            }
            if Instant::now() >= end {
                break;
            }
            match self.port.read(&mut chunk) {
                Ok(n) => self.parser.push(&chunk[..n]),
                Err(e) if e.kind() == std::io::ErrorKind::TimedOut => {}
                Err(e) if e.kind() == std::io::ErrorKind::Interrupted => {}
                Err(e) => return Err(e.into()),
            }
        }
        let after = self.parser.stats();
        let garbage = after.bad_checksum > before.bad_checksum
            || after.skipped > before.skipped
            || self.parser.pending() > 0;
        self.parser.clear();
        let echo = match (statuses.len(), garbage) {
            (0, false) => Echo::Silent,
            (1, false) => Echo::One(statuses.remove(0)),
            _ => Echo::Garbled,
        };
        if !matches!(echo, Echo::One(_)) {
            self.missed_replies += 1;
        }
        Ok(echo)
    }

    /// Who answers `id`: up to `attempts` PINGs, each listened to for its whole reply
    /// timeout; the first clean status ends it. Every PING garbled (a failed checksum, a
    /// broken header, or two statuses to one PING) is a [`Probe::Collision`]; a mix of
    /// silence and garbage is [`Probe::Silent`]. For the untimed scan and start, not the
    /// loop.
    pub fn probe(&mut self, id: u8, attempts: usize) -> Result<Probe> {
        let mut garbled = 0;
        for _ in 0..attempts {
            match self.ping_echo(id)? {
                Echo::One(s) => return Ok(Probe::Answers(s)),
                Echo::Garbled => garbled += 1,
                Echo::Silent => {}
            }
        }
        Ok(if attempts > 0 && garbled == attempts {
            Probe::Collision
        } else {
            Probe::Silent
        })
    }

    /// READ, returning the status with its error bits (an overloaded servo still reports
    /// its registers) instead of failing on them.
    pub fn read_status(&mut self, id: u8, addr: u8, len: u8) -> Result<Status> {
        let p = protocol::read(id, addr, len)?;
        self.transact(id, Instruction::Read, &p, 6 + usize::from(len))?
            .ok_or(Error::BadReply {
                id,
                reason: "no status for READ (status return level 0)".into(),
            })
    }

    /// [`Bus::read_status`] that ends by `deadline`: retries that could not wait their
    /// whole reply timeout before it are not made, and waits stop there (a [`Error::Timeout`]
    /// then). For a fixed-rate loop whose reads must not overrun the cycle.
    pub fn read_status_until(
        &mut self,
        id: u8,
        addr: u8,
        len: u8,
        deadline: Instant,
    ) -> Result<Status> {
        let p = protocol::read(id, addr, len)?;
        self.transact_until(
            id,
            Instruction::Read,
            &p,
            6 + usize::from(len),
            Some(deadline),
        )?
        .ok_or(Error::BadReply {
            id,
            reason: "no status for READ (status return level 0)".into(),
        })
    }

    /// READ `len` bytes from `addr`.
    pub fn read(&mut self, id: u8, addr: u8, len: u8) -> Result<Vec<u8>> {
        let p = protocol::read(id, addr, len)?;
        let data =
            Self::checked(self.transact(id, Instruction::Read, &p, 6 + usize::from(len))?)?;
        if data.len() != usize::from(len) {
            return Err(Error::BadReply {
                id,
                reason: format!("asked for {len} bytes, got {}", data.len()),
            });
        }
        Ok(data)
    }

    /// Reads one register.
    pub fn read_register(&mut self, id: u8, r: &Register) -> Result<u16> {
        let d = self.read(id, r.addr, r.size)?;
        Ok(if r.size == 2 {
            u16::from_le_bytes([d[0], d[1]])
        } else {
            u16::from(d[0])
        })
    }

    /// WRITE raw bytes from `addr` (no range check: prefer [`Bus::write_register`]).
    pub fn write(&mut self, id: u8, addr: u8, data: &[u8]) -> Result<()> {
        let p = protocol::write(id, addr, data)?;
        Self::checked(self.transact(id, Instruction::Write, &p, 6)?).map(|_| ())
    }

    /// Writes one register, rejected before any byte is sent if the value is out of range.
    pub fn write_register(&mut self, id: u8, r: &Register, value: u16) -> Result<()> {
        r.check(id, value)?;
        self.write(id, r.addr, &r.bytes(value))
    }

    /// REG_WRITE one register (applied by [`Bus::action`]), range-checked first.
    pub fn reg_write_register(&mut self, id: u8, r: &Register, value: u16) -> Result<()> {
        r.check(id, value)?;
        let p = protocol::reg_write(id, r.addr, &r.bytes(value))?;
        Self::checked(self.transact(id, Instruction::RegWrite, &p, 6)?).map(|_| ())
    }

    /// ACTION.
    pub fn action(&mut self, id: u8) -> Result<()> {
        let p = protocol::action(id)?;
        Self::checked(self.transact(id, Instruction::Action, &p, 6)?).map(|_| ())
    }

    /// RESET to factory defaults (the servo's id becomes 1).
    pub fn reset(&mut self, id: u8) -> Result<()> {
        let p = protocol::reset(id)?;
        Self::checked(self.transact(id, Instruction::Reset, &p, 6)?).map(|_| ())
    }

    /// One SYNC_WRITE of goal position and moving speed for each `(id, position, speed)`;
    /// every value is checked against the register's range before any byte is sent.
    pub fn sync_write_goals(&mut self, goals: &[(u8, u16, u16)]) -> Result<()> {
        encode_goals(&mut self.buf, goals)?;
        self.port.write_all(&self.buf)?;
        self.port.flush()?;
        Ok(())
    }
}

/// Encodes the SYNC_WRITE of goal position (30) and moving speed (32) for
/// `(id, position, speed)` into `out` (cleared first), range-checked first.
pub fn encode_goals(out: &mut Vec<u8>, goals: &[(u8, u16, u16)]) -> Result<()> {
    use crate::control_table::{GOAL_POSITION, MOVING_SPEED};
    for (id, pos, speed) in goals {
        GOAL_POSITION.check(*id, *pos)?;
        MOVING_SPEED.check(*id, *speed)?;
    }
    out.clear();
    let len = 4 + goals.len() * 5;
    if len > protocol::MAX_LEN {
        return Err(Error::InvalidPacket(format!(
            "{} servos do not fit one SYNC_WRITE",
            goals.len()
        )));
    }
    out.extend_from_slice(&protocol::HEADER);
    out.push(BROADCAST_ID);
    out.push(len as u8);
    out.push(Instruction::SyncWrite as u8);
    out.push(GOAL_POSITION.addr);
    out.push(4);
    for (id, pos, speed) in goals {
        if *id > protocol::MAX_ID {
            return Err(Error::InvalidPacket(format!(
                "id {id} is out of range: allowed 0 ..= 253"
            )));
        }
        let p = pos.to_le_bytes();
        let s = speed.to_le_bytes();
        out.extend_from_slice(&[*id, p[0], p[1], s[0], s[1]]);
    }
    let chk = protocol::checksum(&out[2..]);
    out.push(chk);
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn goal_sync_write_matches_the_generic_encoder_and_checks_ranges() {
        let goals: Vec<(u8, u16, u16)> = (1..=18)
            .map(|k| (k, 500 + u16::from(k), 100 + u16::from(k)))
            .collect();
        let mut out = Vec::new();
        encode_goals(&mut out, &goals).unwrap();
        let data: Vec<[u8; 4]> = goals
            .iter()
            .map(|(_, p, s)| {
                [
                    p.to_le_bytes()[0],
                    p.to_le_bytes()[1],
                    s.to_le_bytes()[0],
                    s.to_le_bytes()[1],
                ]
            })
            .collect();
        let entries: Vec<(u8, &[u8])> = goals
            .iter()
            .zip(&data)
            .map(|((id, _, _), d)| (*id, &d[..]))
            .collect();
        assert_eq!(out, protocol::sync_write(30, 4, &entries).unwrap());
        assert_eq!(out.len(), 98);
        let e = encode_goals(&mut out, &[(1, 512, 100), (5, 1024, 100)]).unwrap_err();
        assert_eq!(
            e.to_string(),
            "servo 5: Goal Position = 1024 is out of range: allowed 0 ..= 1023"
        );
        let e = encode_goals(&mut out, &[(3, 512, 2000)]).unwrap_err();
        assert!(e.to_string().contains("servo 3: Moving Speed = 2000"));
    }

    #[test]
    fn reply_timeout_from_baud_and_length() {
        let c = BusConfig {
            latency_us: 0,
            ..BusConfig::default()
        };
        // PING: 6 bytes out, 6 back at 1 Mbps = 120 µs, plus 500 µs return delay.
        assert_eq!(c.reply_timeout_us(6, 6), 620);
        let slow = BusConfig {
            baud: 57_600,
            latency_us: 0,
            return_delay_us: 0,
            ..c
        };
        assert_eq!(slow.reply_timeout_us(8, 8), 2778);
        // The 18-servo goal SYNC_WRITE (98 bytes) at 1 Mbps: 980 µs on the wire.
        assert!((c.wire_time_us(98) - 980.0).abs() < 1e-9);
    }
}
