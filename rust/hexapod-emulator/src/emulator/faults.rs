//! Injected faults ([`Faults`], [`HotServo`], [`ServoMute`], [`ServoReset`], [`BrownOut`],
//! [`BusStall`]), each scheduled at a bus event (a SYNC_WRITE count), not at a time; the replies
//! they drop, corrupt or delay, the resets on their bus events, and the record of each reset
//! ([`ResetRecord`]).

use super::{Emulator, Reply};
use dynamixel::control_table;

/// Faults to inject.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Faults {
    /// Fraction of replies not sent (0–1).
    pub drop_fraction: f64,
    /// Fraction of replies sent with a wrong checksum (0–1).
    pub corrupt_fraction: f64,
    /// Extra delay before every reply \[µs].
    pub delay_us: u64,
    /// This servo reports full load and trips its overload alarm while its torque is on.
    pub overload_id: Option<u8>,
    /// Supply voltage \[V] (default 12.0).
    pub supply_voltage: Option<f64>,
    /// Answer nothing at all.
    pub silent: bool,
    /// One servo that runs hot (the others stay at 32 °C).
    pub hot: Option<HotServo>,
    /// One servo that stops answering at a bus event.
    pub mute: Option<ServoMute>,
    /// Servos that reset (torque off, RAM registers at their defaults, EEPROM kept), each
    /// at its bus event.
    pub resets: Vec<ServoReset>,
    /// A brown-out of the whole bus: the supply dips, then every servo resets.
    pub brownout: Option<BrownOut>,
    /// Servos whose EEPROM id becomes 1 as they reset, each at its bus event: with a servo 1
    /// on the bus, two servos answer id 1 and their replies collide.
    pub id_resets: Vec<ServoReset>,
    /// A stall of the whole bus: no servo answers for a number of SYNC_WRITEs, then every
    /// one answers again (a frozen adapter or emulator: nothing resets).
    pub stall: Option<BusStall>,
    /// Seed of the fault generator.
    pub seed: u64,
}

/// A bus stall: from the `after_syncs`-th SYNC_WRITE on, for `syncs` SYNC_WRITEs, no reply
/// leaves the bus (the servos still take what is sent, as if only their replies were cut).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct BusStall {
    /// SYNC_WRITEs received before it.
    pub after_syncs: u64,
    /// SYNC_WRITEs it lasts.
    pub syncs: u64,
}

impl BusStall {
    /// Whether the bus is stalled at a SYNC_WRITE count.
    pub fn covers(&self, syncs: u64) -> bool {
        syncs >= self.after_syncs && syncs < self.after_syncs.saturating_add(self.syncs)
    }
}

/// One servo's reset at a bus event: once the bus has carried `after_syncs` SYNC_WRITEs
/// (the runtime sends one a cycle; 0: before the first packet), not at a time, so that it
/// comes at the same point of a walk however loaded the machine is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ServoReset {
    /// Servo id (before the reset).
    pub id: u8,
    /// SYNC_WRITEs received before it.
    pub after_syncs: u64,
}

/// A brown-out: the supply is `volts` (under the servos' Min Voltage Limit, 6.0 V by
/// default, so every status reports an input voltage error) from the `after_syncs`-th
/// SYNC_WRITE on, for `syncs` SYNC_WRITEs; as it comes back, every servo resets.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BrownOut {
    /// Supply voltage during the dip \[V].
    pub volts: f64,
    /// SYNC_WRITEs received before the dip.
    pub after_syncs: u64,
    /// SYNC_WRITEs the dip lasts.
    pub syncs: u64,
}

impl BrownOut {
    /// The SYNC_WRITE count at which the supply comes back and the servos reset.
    pub fn end_syncs(&self) -> u64 {
        self.after_syncs.saturating_add(self.syncs)
    }
}

/// What reset a servo.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ResetCause {
    /// [`Faults::resets`].
    Reset,
    /// [`Faults::brownout`].
    BrownOut,
    /// [`Faults::id_resets`]: its id is 1 now.
    IdReset,
}

/// A reset the emulator injected and what the bus did to that servo after it, until its
/// Torque Enable was written 1 again: what a test checks the runtime against. SYNC_WRITE
/// counts are the bus's (the runtime's cycles).
#[derive(Debug, Clone, PartialEq)]
pub struct ResetRecord {
    /// The servo (its index on the bus).
    pub(super) servo: usize,
    /// Its id before the reset.
    pub id: u8,
    /// What reset it.
    pub cause: ResetCause,
    /// SYNC_WRITEs received before the reset.
    pub at_syncs: u64,
    /// SYNC_WRITEs received when a READ of its Torque Enable was first answered 0 after the
    /// reset, by it alone and intact: from then on its reader could know.
    pub off_read_at_syncs: Option<u64>,
    /// SYNC_WRITEs received when its Torque Enable was written 1 again.
    pub torque_on_at_syncs: Option<u64>,
    /// Goal entries of SYNC_WRITEs it took after the reset, before its torque was on again.
    pub sync_goals: u32,
    /// Of those, the ones after [`ResetRecord::off_read_at_syncs`].
    pub sync_goals_after_off_read: u32,
    /// The SYNC_WRITE count of the last SYNC_WRITE that gave it a goal while its torque was
    /// off after the reset.
    pub last_sync_goal_at_syncs: Option<u64>,
    /// Goal Position WRITEs after [`ResetRecord::off_read_at_syncs`], before its torque was
    /// on: (goal, present position then) \[ticks].
    pub goal_writes_after_off_read: Vec<(u16, u16)>,
}

impl ResetRecord {
    /// Still waiting for its torque to be written on.
    pub fn open(&self) -> bool {
        self.torque_on_at_syncs.is_none()
    }
}

/// A servo whose temperature is `celsius` once the bus has carried `after_syncs`
/// SYNC_WRITEs (32 °C before; 0: from the start): at or above its Temperature Limit it
/// raises the overheating alarm and, as its Shutdown register says (the default does),
/// turns its torque off; the alarm clears when it is cooler again.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HotServo {
    /// Servo id.
    pub id: u8,
    /// Its temperature \[°C].
    pub celsius: f64,
    /// SYNC_WRITEs received before it turns hot.
    pub after_syncs: u64,
}

/// A servo that answers nothing once the bus has carried `after_syncs` SYNC_WRITEs (0: it
/// never answers); it still takes what is sent.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ServoMute {
    /// Servo id.
    pub id: u8,
    /// SYNC_WRITEs received before it falls silent.
    pub after_syncs: u64,
}

impl Emulator {
    /// The supply voltage now \[V]: a brown-out's during its dip, else the configured one.
    pub(super) fn supply_v(&self) -> f64 {
        match self.faults.brownout {
            Some(b) if self.syncs >= b.after_syncs && self.syncs < b.end_syncs() => b.volts,
            _ => self.faults.supply_voltage.unwrap_or(12.0),
        }
    }

    /// Applies the faults scheduled at the present SYNC_WRITE count (each comes once: the
    /// count only grows).
    pub(super) fn apply_scheduled(&mut self) {
        let n = self.syncs;
        let resets: Vec<ServoReset> = self.faults.resets.clone();
        for r in resets.iter().filter(|r| r.after_syncs == n) {
            self.reset_servos(r.id, ResetCause::Reset);
        }
        let id_resets: Vec<ServoReset> = self.faults.id_resets.clone();
        for r in id_resets.iter().filter(|r| r.after_syncs == n) {
            self.reset_servos(r.id, ResetCause::IdReset);
        }
        if let Some(b) = self.faults.brownout {
            if n == b.after_syncs || n == b.end_syncs() {
                // The present voltage follows the supply at once, not at the next step.
                let v = (self.supply_v() * 10.0).round().clamp(0.0, 255.0) as u16;
                for s in self.servos.iter_mut() {
                    s.put(&control_table::PRESENT_VOLTAGE, v);
                }
            }
            if n == b.end_syncs() {
                for k in 0..self.servos.len() {
                    self.reset_one(k, ResetCause::BrownOut);
                }
            }
        }
    }

    /// Resets every servo with `id` (an id reset also gives it id 1).
    fn reset_servos(&mut self, id: u8, cause: ResetCause) {
        for k in 0..self.servos.len() {
            if self.servos[k].id() == id {
                self.reset_one(k, cause);
            }
        }
    }

    fn reset_one(&mut self, k: usize, cause: ResetCause) {
        let s = &mut self.servos[k];
        let id = s.id();
        s.power_reset();
        if cause == ResetCause::IdReset {
            s.put(&control_table::ID, control_table::ID.default);
        }
        self.records.push(ResetRecord {
            servo: k,
            id,
            cause,
            at_syncs: self.syncs,
            off_read_at_syncs: None,
            torque_on_at_syncs: None,
            sync_goals: 0,
            sync_goals_after_off_read: 0,
            last_sync_goal_at_syncs: None,
            goal_writes_after_off_read: Vec::new(),
        });
    }

    /// Servo `k` took a goal of the SYNC_WRITE now being counted.
    pub(super) fn note_sync_goal(&mut self, k: usize) {
        let n = self.syncs + 1;
        for r in self.records.iter_mut().filter(|r| r.servo == k && r.open()) {
            r.sync_goals += 1;
            r.last_sync_goal_at_syncs = Some(n);
            if r.off_read_at_syncs.is_some() {
                r.sync_goals_after_off_read += 1;
            }
        }
    }

    /// Servo `k` answered, alone and intact, a READ that showed its Torque Enable 0.
    pub(super) fn note_off_read(&mut self, k: usize) {
        let n = self.syncs;
        for r in self.records.iter_mut().filter(|r| r.servo == k && r.open()) {
            r.off_read_at_syncs.get_or_insert(n);
        }
    }

    /// Servo `k` took a WRITE: its Torque Enable went from `torque_before` to what it is
    /// now, and `goal` says whether the write set its Goal Position.
    pub(super) fn note_write(&mut self, k: usize, torque_before: u16, goal: bool) {
        let n = self.syncs;
        let s = &self.servos[k];
        let on = torque_before == 0 && s.get(&control_table::TORQUE_ENABLE) == 1;
        let g = (
            s.get(&control_table::GOAL_POSITION),
            s.get(&control_table::PRESENT_POSITION),
        );
        for r in self.records.iter_mut().filter(|r| r.servo == k && r.open()) {
            if goal && r.off_read_at_syncs.is_some() {
                r.goal_writes_after_off_read.push(g);
            }
            if on {
                r.torque_on_at_syncs = Some(n);
            }
        }
    }

    fn random(&mut self) -> f64 {
        // xorshift64*: deterministic for a seed.
        self.rng ^= self.rng >> 12;
        self.rng ^= self.rng << 25;
        self.rng ^= self.rng >> 27;
        (self.rng.wrapping_mul(0x2545_F491_4F6C_DD1D) >> 11) as f64 / (1u64 << 53) as f64
    }

    pub(super) fn inject(&mut self, mut r: Reply) -> Option<Reply> {
        if self.faults.silent || self.faults.stall.is_some_and(|b| b.covers(self.syncs)) {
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
}
