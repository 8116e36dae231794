//! The bus of emulated servos, with or without a ground truth, and what it tells of them.

use super::{Faults, ResetRecord, Servo};
use crate::truth::{Hand, ThermalParams, TruthBus, TruthError, TruthParams};
use dynamixel::parser::Parser;
use hexapod_core::kinematics::RobotGeometry;

/// The bus of emulated servos. Each servo answers to the id in its control table, at once
/// after a WRITE of its ID register or a RESET; servos that share an id all execute what is
/// sent to it and answer together, so their replies collide on the wire and arrive garbled
/// (see [`Emulator::receive`]), as on a real bus.
#[derive(Debug, Clone)]
pub struct Emulator {
    pub(super) servos: Vec<Servo>,
    pub(super) parser: Parser,
    pub(super) faults: Faults,
    pub(super) rng: u64,
    pub(super) clock_s: f64,
    pub(super) truth: Option<TruthBus>,
    /// SYNC_WRITEs received: the clock of the scheduled resets.
    pub(super) syncs: u64,
    /// Every reset injected so far.
    pub(super) records: Vec<ResetRecord>,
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
            syncs: 0,
            records: Vec::new(),
        };
        e.advance(0.0); // present values (voltage, load) from the start
        e.apply_scheduled(); // the faults at 0 SYNC_WRITEs: before the first packet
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

    /// Switches the ground truth's thermal model on with `params` (Present Temperature
    /// reports it; at the Temperature Limit a servo raises its overheating alarm and, as its
    /// Shutdown register says, turns its torque off) or off (`None`). Refused, changing
    /// nothing, for parameters out of range or a bus without a ground truth.
    pub fn set_thermal(&mut self, params: Option<ThermalParams>) -> Result<(), TruthError> {
        match self.truth.as_mut() {
            Some(t) => t.set_thermal(params)?,
            None if params.is_some() => return Err(TruthError::NoTruth),
            None => {}
        }
        self.advance(0.0);
        Ok(())
    }

    /// Overheating alarms raised so far, every servo together (thermal shutdowns, by
    /// default).
    pub fn overheats(&self) -> u32 {
        self.servos.iter().map(Servo::overheats).sum()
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

    /// Emulated time \[s].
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

    /// SYNC_WRITEs received so far (one a cycle of the runtime).
    pub fn sync_writes(&self) -> u64 {
        self.syncs
    }

    /// Every reset injected so far ([`Faults::resets`], [`Faults::brownout`],
    /// [`Faults::id_resets`]), in order, with what the bus did to each servo after it.
    pub fn resets(&self) -> &[ResetRecord] {
        &self.records
    }
}
