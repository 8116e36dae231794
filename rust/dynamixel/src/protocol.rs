//! Dynamixel Protocol 1.0 as pure functions, tested against exact bytes.
//!
//! Packet: `FF FF ID LEN INSTR|ERR PARAM… CHK`, with `LEN = number of params + 2` and
//! `CHK = !(ID + LEN + INSTR + Σ PARAM) & 0xFF` (ROBOTIS e-manual, "Protocol 1.0").
//! Instruction packets go to servos; status packets come back, with the error bits in place
//! of the instruction. Broadcast id 0xFE gets no reply.

use crate::error::{Error, Result, StatusError};

/// Packet header.
pub const HEADER: [u8; 2] = [0xFF, 0xFF];
/// Broadcast id: every servo executes, none replies.
pub const BROADCAST_ID: u8 = 0xFE;
/// Largest servo id.
pub const MAX_ID: u8 = 0xFD;
/// Largest value of the LEN byte (so that a packet fits the firmware's buffer).
pub const MAX_LEN: usize = 0xFD;

/// Protocol 1.0 instructions (AX-12A: no Sync Read, no Bulk Read).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u8)]
pub enum Instruction {
    /// 0x01: is the servo there?
    Ping = 0x01,
    /// 0x02: read `len` bytes from `addr`.
    Read = 0x02,
    /// 0x03: write bytes from `addr`.
    Write = 0x03,
    /// 0x04: write on the next ACTION.
    RegWrite = 0x04,
    /// 0x05: apply the registered writes.
    Action = 0x05,
    /// 0x06: factory reset (id becomes 1).
    Reset = 0x06,
    /// 0x83: one packet writing the same registers of several servos.
    SyncWrite = 0x83,
}

impl Instruction {
    /// The instruction of a code byte.
    pub fn from_code(code: u8) -> Option<Self> {
        Some(match code {
            0x01 => Instruction::Ping,
            0x02 => Instruction::Read,
            0x03 => Instruction::Write,
            0x04 => Instruction::RegWrite,
            0x05 => Instruction::Action,
            0x06 => Instruction::Reset,
            0x83 => Instruction::SyncWrite,
            _ => return None,
        })
    }
    /// Upper-case name as in the manual.
    pub fn name(self) -> &'static str {
        match self {
            Instruction::Ping => "PING",
            Instruction::Read => "READ",
            Instruction::Write => "WRITE",
            Instruction::RegWrite => "REG_WRITE",
            Instruction::Action => "ACTION",
            Instruction::Reset => "RESET",
            Instruction::SyncWrite => "SYNC_WRITE",
        }
    }
}

/// `!(Σ bytes) & 0xFF` over id, length, instruction/error and parameters.
pub fn checksum(body: &[u8]) -> u8 {
    !body.iter().fold(0u8, |s, b| s.wrapping_add(*b))
}

/// Appends one packet (`FF FF id len code params chk`) to `out`.
pub fn encode_into(out: &mut Vec<u8>, id: u8, code: u8, params: &[u8]) -> Result<()> {
    if id > MAX_ID && id != BROADCAST_ID {
        return Err(Error::InvalidPacket(format!(
            "id {id} is out of range: allowed 0 ..= 253 or 254 (broadcast)"
        )));
    }
    let len = params.len() + 2;
    if len > MAX_LEN {
        return Err(Error::InvalidPacket(format!(
            "{} parameters: at most {}",
            params.len(),
            MAX_LEN - 2
        )));
    }
    let start = out.len();
    out.extend_from_slice(&HEADER);
    out.push(id);
    out.push(len as u8);
    out.push(code);
    out.extend_from_slice(params);
    let chk = checksum(&out[start + 2..]);
    out.push(chk);
    Ok(())
}

fn packet(id: u8, code: u8, params: &[u8]) -> Result<Vec<u8>> {
    let mut out = Vec::with_capacity(params.len() + 6);
    encode_into(&mut out, id, code, params)?;
    Ok(out)
}

/// PING.
pub fn ping(id: u8) -> Result<Vec<u8>> {
    packet(id, Instruction::Ping as u8, &[])
}

/// READ `len` bytes from `addr`.
pub fn read(id: u8, addr: u8, len: u8) -> Result<Vec<u8>> {
    packet(id, Instruction::Read as u8, &[addr, len])
}

fn addr_and_data(addr: u8, data: &[u8]) -> Vec<u8> {
    let mut p = Vec::with_capacity(data.len() + 1);
    p.push(addr);
    p.extend_from_slice(data);
    p
}

/// WRITE `data` from `addr`.
pub fn write(id: u8, addr: u8, data: &[u8]) -> Result<Vec<u8>> {
    packet(id, Instruction::Write as u8, &addr_and_data(addr, data))
}

/// REG_WRITE `data` from `addr` (applied on ACTION).
pub fn reg_write(id: u8, addr: u8, data: &[u8]) -> Result<Vec<u8>> {
    packet(id, Instruction::RegWrite as u8, &addr_and_data(addr, data))
}

/// ACTION (usually broadcast).
pub fn action(id: u8) -> Result<Vec<u8>> {
    packet(id, Instruction::Action as u8, &[])
}

/// RESET to factory defaults.
pub fn reset(id: u8) -> Result<Vec<u8>> {
    packet(id, Instruction::Reset as u8, &[])
}

/// SYNC_WRITE: the same `data_len` bytes at `addr` for each `(id, data)`, broadcast.
pub fn sync_write_into(
    out: &mut Vec<u8>,
    addr: u8,
    data_len: u8,
    entries: &[(u8, &[u8])],
) -> Result<()> {
    let n = usize::from(data_len);
    let len = 2 + 2 + entries.len() * (n + 1);
    if len > MAX_LEN {
        return Err(Error::InvalidPacket(format!(
            "sync write of {} servos × {n} bytes is too long",
            entries.len()
        )));
    }
    let start = out.len();
    out.extend_from_slice(&HEADER);
    out.push(BROADCAST_ID);
    out.push(len as u8);
    out.push(Instruction::SyncWrite as u8);
    out.push(addr);
    out.push(data_len);
    for (id, data) in entries {
        if *id > MAX_ID || data.len() != n {
            out.truncate(start);
            return Err(Error::InvalidPacket(format!(
                "sync write entry for id {id} has {} bytes, expected {n}",
                data.len()
            )));
        }
        out.push(*id);
        out.extend_from_slice(data);
    }
    let chk = checksum(&out[start + 2..]);
    out.push(chk);
    Ok(())
}

/// [`sync_write_into`] into a new buffer.
pub fn sync_write(addr: u8, data_len: u8, entries: &[(u8, &[u8])]) -> Result<Vec<u8>> {
    let mut out = Vec::with_capacity(8 + entries.len() * (usize::from(data_len) + 1));
    sync_write_into(&mut out, addr, data_len, entries)?;
    Ok(out)
}

/// A status packet (a servo's reply).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Status {
    /// The servo's id.
    pub id: u8,
    /// Error bits.
    pub error: StatusError,
    /// Parameters (the data of a READ).
    pub params: Vec<u8>,
}

impl Status {
    /// The status as `Ok(params)` or the typed error.
    pub fn into_result(self) -> Result<Vec<u8>> {
        if self.error.is_ok() {
            Ok(self.params)
        } else {
            Err(Error::Status {
                id: self.id,
                error: self.error,
            })
        }
    }
}

/// Encodes a status packet (what a servo sends).
pub fn status(id: u8, error: u8, params: &[u8]) -> Result<Vec<u8>> {
    packet(id, error, params)
}

/// Little-endian 16-bit word.
pub fn word(x: u16) -> [u8; 2] {
    x.to_le_bytes()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn exact_bytes_of_every_instruction() {
        // From the AX-12A e-manual and ROBOTIS's dynamixel-sdk (tests/sdk_packets.txt holds
        // the bytes the SDK sends).
        assert_eq!(
            write(1, 30, &word(512)).unwrap(),
            [0xff, 0xff, 0x01, 0x05, 0x03, 0x1e, 0x00, 0x02, 0xd6]
        );
        let a = word(0x010);
        let b = word(0x220);
        let s = sync_write(
            30,
            4,
            &[
                (1, &[a[0], a[1], 0x50, 0x01]),
                (2, &[b[0], b[1], 0x60, 0x03]),
            ],
        )
        .unwrap();
        // e-manual example: ids 0..3 at 30 with 4 bytes; here the dynamixel-sdk's example:
        let sdk = sync_write(
            30,
            4,
            &[
                (1, &[0x00, 0x02, 0x00, 0x02]),
                (2, &[0xff, 0x03, 0x00, 0x01]),
            ],
        )
        .unwrap();
        assert_eq!(
            sdk,
            [
                0xff, 0xff, 0xfe, 0x0e, 0x83, 0x1e, 0x04, 0x01, 0x00, 0x02, 0x00, 0x02, 0x02, 0xff,
                0x03, 0x00, 0x01, 0x44
            ]
        );
        assert_eq!(s.len(), 18);
        assert_eq!(ping(1).unwrap(), [0xff, 0xff, 0x01, 0x02, 0x01, 0xfb]);
        // e-manual: read the internal temperature of id 1: FF FF 01 04 02 2B 01 CC.
        assert_eq!(
            read(1, 0x2b, 1).unwrap(),
            [0xff, 0xff, 0x01, 0x04, 0x02, 0x2b, 0x01, 0xcc]
        );
        // e-manual: set id 1 → 0xFE broadcast write of address 3: FF FF FE 04 03 03 01 F6.
        assert_eq!(
            write(BROADCAST_ID, 3, &[1]).unwrap(),
            [0xff, 0xff, 0xfe, 0x04, 0x03, 0x03, 0x01, 0xf6]
        );
        assert_eq!(
            reg_write(1, 30, &[0x00, 0x02]).unwrap(),
            [0xff, 0xff, 0x01, 0x05, 0x04, 0x1e, 0x00, 0x02, 0xd5]
        );
        assert_eq!(
            action(BROADCAST_ID).unwrap(),
            [0xff, 0xff, 0xfe, 0x02, 0x05, 0xfa]
        );
        assert_eq!(reset(0).unwrap(), [0xff, 0xff, 0x00, 0x02, 0x06, 0xf7]);
        // e-manual status: FF FF 01 03 00 20 DB (temperature 32 °C).
        assert_eq!(
            status(1, 0, &[0x20]).unwrap(),
            [0xff, 0xff, 0x01, 0x03, 0x00, 0x20, 0xdb]
        );
    }

    #[test]
    fn bad_packets_are_refused() {
        assert!(ping(0xFF).is_err());
        assert!(write(1, 0, &[0; 252]).is_err());
        assert!(sync_write(30, 2, &[(1, &[1, 2, 3])]).is_err());
        let zeros = [0u8; 4];
        let many: Vec<(u8, &[u8])> = (0..60).map(|k| (k as u8, &zeros[..])).collect();
        assert!(sync_write(30, 4, &many).is_err());
    }

    #[test]
    fn status_errors_are_typed() {
        let s = Status {
            id: 3,
            error: StatusError(StatusError::OVERLOAD | StatusError::INPUT_VOLTAGE),
            params: vec![],
        };
        let e = s.into_result().unwrap_err();
        assert_eq!(e.to_string(), "servo 3 reported: input voltage, overload");
    }
}
