//! One emulated servo's control table: every register with its factory default, and
//! READ and WRITE as the e-manual describes them.

use ax12::Ax12Motion;
use dynamixel::control_table::{self, Register, TABLE, TABLE_SIZE};
use dynamixel::StatusError;

/// One emulated servo.
#[derive(Debug, Clone)]
pub struct Servo {
    table: [u8; TABLE_SIZE],
    pub(super) motion: Ax12Motion,
    pub(super) registered: Option<(u8, Vec<u8>)>,
    pub(super) alarm: u8,
    /// Times its overheating alarm has been raised.
    pub(super) overheats: u32,
}

impl Servo {
    /// A servo with factory defaults and the given id, at the centre.
    pub fn new(id: u8) -> Self {
        let mut s = Servo {
            table: [0; TABLE_SIZE],
            motion: Ax12Motion::at(512),
            registered: None,
            alarm: 0,
            overheats: 0,
        };
        s.factory_reset();
        s.table[usize::from(control_table::ID.addr)] = id;
        s
    }

    pub(super) fn factory_reset(&mut self) {
        for r in TABLE.iter() {
            self.put(r, r.default);
        }
        let pos = self.motion.present_ticks();
        self.put(&control_table::PRESENT_POSITION, pos);
        self.put(&control_table::GOAL_POSITION, pos);
        self.registered = None;
        self.alarm = 0;
    }

    /// A power-on reset, as a supply dip gives one: the torque off, every RAM register
    /// (address 24 on) back to its default, Torque Limit from Max Torque (as at power-on),
    /// the goal at the present position, no alarm; the EEPROM (id, limits, return delay,
    /// status return level) kept, and so are the present position, voltage and temperature.
    pub(super) fn power_reset(&mut self) {
        for r in TABLE.iter() {
            if r.addr >= control_table::TORQUE_ENABLE.addr && r.access == control_table::Access::Rw
            {
                self.put(r, r.default);
            }
        }
        self.put(
            &control_table::TORQUE_LIMIT,
            self.get(&control_table::MAX_TORQUE),
        );
        let pos = self.get(&control_table::PRESENT_POSITION);
        self.put(&control_table::GOAL_POSITION, pos);
        for r in [
            &control_table::PRESENT_SPEED,
            &control_table::PRESENT_LOAD,
            &control_table::REGISTERED,
            &control_table::MOVING,
        ] {
            self.put(r, 0);
        }
        self.registered = None;
        self.alarm = 0;
    }

    pub(super) fn put(&mut self, r: &Register, v: u16) {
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

    /// Times its overheating alarm has been raised (each a thermal shutdown when its
    /// Shutdown register has the overheating bit, as by default).
    pub fn overheats(&self) -> u32 {
        self.overheats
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
    pub(super) fn write(&mut self, addr: u8, data: &[u8]) -> u8 {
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

    pub(super) fn limits(&self) -> (u16, u16) {
        (
            self.get(&control_table::CW_ANGLE_LIMIT),
            self.get(&control_table::CCW_ANGLE_LIMIT),
        )
    }

    pub(super) fn read(&self, addr: u8, len: u8) -> Option<Vec<u8>> {
        let end = usize::from(addr) + usize::from(len);
        if len == 0 || end > TABLE_SIZE {
            return None;
        }
        Some(self.table[usize::from(addr)..end].to_vec())
    }

    pub(super) fn torque_on(&self) -> bool {
        self.get(&control_table::TORQUE_ENABLE) == 1 && self.get(&control_table::TORQUE_LIMIT) > 0
    }
}
