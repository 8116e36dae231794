//! Round-robin telemetry: AX-12A firmware has no Sync Read or Bulk Read, so each cycle,
//! after its SYNC_WRITE, reads as many servos as fit in the remaining budget, one read per
//! servo, and the next cycle continues where this one stopped.
//!
//! Besides the round, a watch: one servo's Torque Enable per cycle, servo after servo
//! ([`Scheduler::peek_watch`]). A servo that resets (a supply dip) comes back with its torque
//! off and answers as before; the watch sees it within one turn, as many cycles as there
//! are servos, however long the round is.

use crate::bus::BusConfig;
use crate::control_table;

/// Bytes of a READ request: header (2), id, length, instruction, address, count, checksum.
const READ_REQUEST_BYTES: usize = 8;
/// Bytes of a status packet besides its parameters: header (2), id, length, error, checksum.
const STATUS_OVERHEAD_BYTES: usize = 6;

/// A block of registers read with one READ.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Block {
    /// Present position, speed and load (36, 6 bytes).
    Motion,
    /// Present voltage and temperature (42, 2 bytes).
    Health,
    /// Torque Enable (24, 1 byte): 0 after a reset, whatever the runtime wrote.
    Torque,
}

impl Block {
    /// Start address and length.
    pub fn span(self) -> (u8, u8) {
        match self {
            Block::Motion => (control_table::PRESENT_POSITION.addr, 6),
            Block::Health => (control_table::PRESENT_VOLTAGE.addr, 2),
            Block::Torque => (control_table::TORQUE_ENABLE.addr, 1),
        }
    }

    /// Bytes on the wire for the request and the reply.
    pub fn wire_bytes(self) -> usize {
        let (tx, rx) = self.request_reply_bytes();
        tx + rx
    }

    /// Bytes of the READ request and of the status that answers it.
    pub fn request_reply_bytes(self) -> (usize, usize) {
        (
            READ_REQUEST_BYTES,
            STATUS_OVERHEAD_BYTES + usize::from(self.span().1),
        )
    }
}

/// One planned read.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Read {
    /// Servo id.
    pub id: u8,
    /// What to read.
    pub block: Block,
}

/// The round-robin schedule: every servo's motion block, and every `health_every`-th round
/// each servo's health block; and the watch, every servo's torque block in turn.
#[derive(Debug, Clone)]
pub struct Scheduler {
    ring: Vec<Read>,
    cursor: usize,
    watch: Vec<Read>,
    watch_cursor: usize,
}

impl Scheduler {
    /// A schedule over `ids`; health is read once every `health_every` rounds (≥ 1).
    pub fn new(ids: &[u8], health_every: usize) -> Self {
        let mut ring = Vec::new();
        for round in 0..health_every.max(1) {
            for id in ids {
                ring.push(Read {
                    id: *id,
                    block: Block::Motion,
                });
                if round == 0 {
                    ring.push(Read {
                        id: *id,
                        block: Block::Health,
                    });
                }
            }
        }
        let watch = ids
            .iter()
            .map(|id| Read {
                id: *id,
                block: Block::Torque,
            })
            .collect();
        Scheduler {
            ring,
            cursor: 0,
            watch,
            watch_cursor: 0,
        }
    }

    /// The watch's read of this cycle (one servo's torque block), without advancing.
    pub fn peek_watch(&self) -> Option<Read> {
        self.watch.get(self.watch_cursor).copied()
    }

    /// Moves the watch to the next servo. A caller that leaves it (the read failed) reads
    /// the same servo again next cycle.
    pub fn advance_watch(&mut self) {
        if !self.watch.is_empty() {
            self.watch_cursor = (self.watch_cursor + 1) % self.watch.len();
        }
    }

    /// Servos the watch goes through: the cycles of one turn when every read succeeds.
    pub fn watch_len(&self) -> usize {
        self.watch.len()
    }

    /// Expected time of one read \[µs]: wire time, return delay and latency.
    pub fn cost_us(config: &BusConfig, block: Block) -> u64 {
        config.wire_time_us(block.wire_bytes()).ceil() as u64
            + config.return_delay_us
            + config.latency_us
    }

    /// The next read in round-robin order, without advancing.
    pub fn peek(&self) -> Option<Read> {
        self.ring.get(self.cursor).copied()
    }

    /// Moves past the read [`Scheduler::peek`] returned.
    pub fn advance(&mut self) {
        if !self.ring.is_empty() {
            self.cursor = (self.cursor + 1) % self.ring.len();
        }
    }

    /// Reads in one round (every servo's motion block `health_every` times, its health
    /// block once).
    pub fn len(&self) -> usize {
        self.ring.len()
    }

    /// No servo to read.
    pub fn is_empty(&self) -> bool {
        self.ring.is_empty()
    }

    /// The reads that fit in `budget_us`, in round-robin order, advancing the cursor.
    pub fn plan(&mut self, config: &BusConfig, budget_us: u64, out: &mut Vec<Read>) {
        out.clear();
        if self.ring.is_empty() {
            return;
        }
        let mut left = budget_us;
        for _ in 0..self.ring.len() {
            let r = self.ring[self.cursor];
            let c = Self::cost_us(config, r.block);
            if c > left {
                break;
            }
            left -= c;
            out.push(r);
            self.cursor = (self.cursor + 1) % self.ring.len();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn plans_fit_the_budget_and_cover_every_servo_in_turn() {
        let cfg = BusConfig {
            latency_us: 100,
            return_delay_us: 20,
            ..BusConfig::default()
        };
        let ids: Vec<u8> = (1..=18).collect();
        let mut s = Scheduler::new(&ids, 5);
        let mut plan = Vec::new();
        let mut seen = std::collections::BTreeMap::new();
        // 50 Hz: 20 ms cycle, 1 ms for the SYNC_WRITE, the rest for reads.
        for _ in 0..50 {
            s.plan(&cfg, 19_000, &mut plan);
            let used: u64 = plan.iter().map(|r| Scheduler::cost_us(&cfg, r.block)).sum();
            assert!(used <= 19_000);
            assert!(!plan.is_empty());
            for r in &plan {
                *seen.entry((r.id, r.block == Block::Motion)).or_insert(0) += 1;
            }
        }
        for id in 1..=18u8 {
            assert!(seen[&(id, true)] > 10, "motion of {id}");
            assert!(seen[&(id, false)] >= 2, "health of {id}");
        }
        // A budget smaller than one read plans nothing.
        s.plan(&cfg, 10, &mut plan);
        assert!(plan.is_empty());
    }

    #[test]
    fn the_watch_reads_every_torque_enable_in_one_turn_and_stays_where_it_is_left() {
        let ids: Vec<u8> = (1..=18).collect();
        let mut s = Scheduler::new(&ids, 10);
        assert_eq!(s.watch_len(), 18);
        assert_eq!(Block::Torque.span(), (24, 1));
        assert_eq!(Block::Torque.request_reply_bytes(), (8, 7));
        let mut seen = Vec::new();
        for _ in 0..18 {
            let r = s.peek_watch().unwrap();
            assert_eq!(r.block, Block::Torque);
            seen.push(r.id);
            s.advance_watch();
        }
        assert_eq!(seen, ids);
        // Not advanced (a failed read): the same servo again; the round is not touched.
        let before = s.peek();
        assert_eq!(s.peek_watch().unwrap().id, 1);
        assert_eq!(s.peek_watch().unwrap().id, 1);
        assert_eq!(s.peek(), before);
        assert!(Scheduler::new(&[], 1).peek_watch().is_none());
    }
}
