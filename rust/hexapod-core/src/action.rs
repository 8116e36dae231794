//! A policy's action in [-1, 1] → a [`Command`]: the action interface of the Gymnasium
//! environment (`hexapod_env.envs.cpg_env`, whose class docstring holds the same table), so
//! the robot runtime decodes a trained policy's action exactly as the simulation did.
//!
//! | index (per_leg) | index (shared) | meaning | mapping from [-1, 1] |
//! |---|---|---|---|
//! | 0–3 | 0–3 | gait scores: wave, tetrapod, rice, tripod | argmax with hysteresis |
//! | 4–9 | 4 | step size per leg (shared: one for all) | linear onto `step_size_range_m` |
//! | 10–15 | 5 | step height per leg (shared: one) | linear onto `step_height_range_m` |
//! | 16 | 6 | direction of travel | × π \[rad] |
//! | 17 | 7 | turn | × 1 |
//! | 18 | 8 | frequency | linear onto `frequency_range_hz` |
//!
//! Values outside [-1, 1] are clipped; NaN or infinite entries are refused, naming the entry,
//! and change nothing. The gait changes only when the best score beats the current gait's
//! score by more than `gait_hysteresis`. Scores lie in [-1, 1], so `gait_hysteresis = 2`
//! (the largest allowed) locks the gait to the tripod every episode starts in: the policy
//! then modulates step, direction, turn and frequency without selecting a gait.

use crate::controller::Command;
use crate::error::{Error, Result};
use crate::gait::{Gait, GaitKind};
use crate::NUM_LEGS;
use core::f64::consts::PI;
use serde::{Deserialize, Serialize};

/// Per-leg or shared step sizes and heights.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ActionMode {
    /// 19 entries: six step sizes and six step heights.
    PerLeg,
    /// 9 entries: one step size and one step height for all legs.
    Shared,
}

/// The physical ranges of an action (the environment's constructor arguments).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ActionSpec {
    /// Per-leg or shared.
    pub mode: ActionMode,
    /// Step size range \[m].
    pub step_size_range_m: (f64, f64),
    /// Step height range \[m].
    pub step_height_range_m: (f64, f64),
    /// Frequency range \[Hz].
    pub frequency_range_hz: (f64, f64),
    /// Score margin a new gait needs over the current one.
    pub gait_hysteresis: f64,
}

impl Default for ActionSpec {
    /// The environment's defaults.
    fn default() -> Self {
        ActionSpec {
            mode: ActionMode::PerLeg,
            step_size_range_m: (0.0, 0.08),
            step_height_range_m: (0.0, 0.05),
            frequency_range_hz: (0.5, 2.0),
            gait_hysteresis: 0.1,
        }
    }
}

/// Entries at the start of an action: one score per built-in gait.
pub const GAIT_SCORES: usize = GaitKind::BUILT_IN.len();
/// Entries at the end of an action: direction, turn, frequency.
pub const MOTION_ENTRIES: usize = 3;

impl ActionMode {
    /// Step sizes (and step heights) in an action: one per leg, or one shared.
    pub fn step_entries(self) -> usize {
        match self {
            ActionMode::PerLeg => NUM_LEGS,
            ActionMode::Shared => 1,
        }
    }
}

impl ActionSpec {
    /// Number of entries of an action: the gait scores, the step sizes, the step heights,
    /// direction, turn and frequency (19 per leg, 9 shared).
    pub fn len(&self) -> usize {
        GAIT_SCORES + 2 * self.mode.step_entries() + MOTION_ENTRIES
    }

    /// Never empty.
    pub fn is_empty(&self) -> bool {
        false
    }
}

fn lin(a: f64, (lo, hi): (f64, f64)) -> f64 {
    lo + (a + 1.0) * 0.5 * (hi - lo)
}

/// Decodes actions, keeping the current gait for the hysteresis.
#[derive(Debug, Clone)]
pub struct ActionDecoder {
    spec: ActionSpec,
    gait: GaitKind,
}

impl ActionDecoder {
    /// A decoder starting in tripod, as the environment's episodes do.
    pub fn new(spec: ActionSpec) -> Self {
        ActionDecoder {
            spec,
            gait: GaitKind::Tripod,
        }
    }

    /// The spec.
    pub fn spec(&self) -> &ActionSpec {
        &self.spec
    }

    /// The gait the decoder holds (the hysteresis compares new scores with it).
    pub fn gait(&self) -> GaitKind {
        self.gait
    }

    /// The command of `action`; on error nothing changes.
    pub fn decode(&mut self, action: &[f64]) -> Result<Command> {
        let n = self.spec.len();
        if action.len() != n {
            return Err(Error::InvalidConfig {
                field: "action".into(),
                reason: format!("has {} entries, expected {n}", action.len()),
            });
        }
        if let Some(i) = action.iter().position(|v| !v.is_finite()) {
            return Err(Error::NotFinite {
                field: format!("action[{i}]"),
                value: action[i],
            });
        }
        let a = |i: usize| action[i].clamp(-1.0, 1.0);
        // The decoder holds built-in gaits only, so the position is always found.
        let current = GaitKind::BUILT_IN
            .iter()
            .position(|g| *g == self.gait)
            .unwrap_or(0);
        let mut best = 0;
        for i in 1..GAIT_SCORES {
            if a(i) > a(best) {
                best = i;
            }
        }
        if best != current && a(best) > a(current) + self.spec.gait_hysteresis {
            self.gait = GaitKind::BUILT_IN[best];
        }
        // Leg `i` reads entry `i` of a per-leg block and entry 0 of a shared one.
        let legs = self.spec.mode.step_entries();
        let heights = GAIT_SCORES + legs;
        let rest = heights + legs;
        let size: [f64; NUM_LEGS] =
            core::array::from_fn(|i| lin(a(GAIT_SCORES + i % legs), self.spec.step_size_range_m));
        let height: [f64; NUM_LEGS] =
            core::array::from_fn(|i| lin(a(heights + i % legs), self.spec.step_height_range_m));
        Ok(Command {
            gait: Gait::by_name(self.gait.name())?,
            step_size_m: size,
            step_height_m: height,
            direction_rad: a(rest) * PI,
            turn: a(rest + 1),
            frequency_hz: lin(a(rest + 2), self.spec.frequency_range_hz),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn decodes_the_table() {
        let mut d = ActionDecoder::new(ActionSpec::default());
        let mut a = [0.0; 19];
        a[0] = 1.0; // wave beats tripod's 0 by more than 0.1
        a[4] = -1.0;
        a[9] = 1.0;
        a[10] = 0.0;
        a[16] = 0.5;
        a[17] = -2.0; // clipped
        a[18] = 1.0;
        let c = d.decode(&a).unwrap();
        assert_eq!(c.gait.kind(), GaitKind::Wave);
        assert_eq!(c.step_size_m[0], 0.0);
        assert_eq!(c.step_size_m[5], 0.08);
        assert_eq!(c.step_height_m[0], 0.025);
        assert_eq!(c.direction_rad, 0.5 * PI);
        assert_eq!(c.turn, -1.0);
        assert_eq!(c.frequency_hz, 2.0);
    }

    #[test]
    fn hysteresis_keeps_the_gait() {
        let mut d = ActionDecoder::new(ActionSpec {
            mode: ActionMode::Shared,
            ..ActionSpec::default()
        });
        let mut a = [0.0; 9];
        a[2] = 0.05; // rice beats tripod (0) by less than 0.1
        assert_eq!(d.decode(&a).unwrap().gait.kind(), GaitKind::Tripod);
        a[2] = 0.15;
        assert_eq!(d.decode(&a).unwrap().gait.kind(), GaitKind::Rice);
        a[3] = 0.2; // tripod back above rice, but by 0.05 only
        assert_eq!(d.decode(&a).unwrap().gait.kind(), GaitKind::Rice);
    }

    #[test]
    fn the_largest_hysteresis_locks_the_tripod() {
        let mut d = ActionDecoder::new(ActionSpec {
            mode: ActionMode::Shared,
            gait_hysteresis: 2.0,
            ..ActionSpec::default()
        });
        for k in 0..GAIT_SCORES {
            let mut a = [0.0; 9];
            a[..GAIT_SCORES].fill(-5.0); // clipped to -1
            a[k] = 7.0; // clipped to 1
            assert_eq!(d.decode(&a).unwrap().gait.kind(), GaitKind::Tripod, "{k}");
        }
    }

    #[test]
    fn refuses_bad_actions_and_keeps_state() {
        let mut d = ActionDecoder::new(ActionSpec::default());
        let mut a = [0.0; 19];
        a[1] = 1.0;
        a[7] = f64::NAN;
        let e = d.decode(&a).unwrap_err().to_string();
        assert!(e.contains("action[7]"), "{e}");
        a[7] = 0.0;
        a[1] = 0.0;
        assert_eq!(d.decode(&a).unwrap().gait.kind(), GaitKind::Tripod);
        assert!(d.decode(&[0.0; 9]).is_err());
    }
}
