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
//! The `per_leg_posture` mode (35 entries) has a fifth gait score and a posture block
//! (beyond the paper; [`crate::controller::posture`]):
//!
//! | index | meaning | mapping from [-1, 1] |
//! |---|---|---|
//! | 0–4 | gait scores: wave, tetrapod, rice, tripod, four_leg | argmax with hysteresis |
//! | 5–10 | step size per leg | linear onto `step_size_range_m` |
//! | 11–16 | step height per leg | linear onto `step_height_range_m` |
//! | 17, 18, 19 | direction, turn, frequency | as above |
//! | 20 | body height change | linear onto `posture.body_height_range_m` |
//! | 21, 22 | body shift x, y | × `posture.max_body_shift_m` |
//! | 23–28 | radial foot placement per leg | linear onto `posture.foot_radial_range_m` |
//! | 29–34 | tangential foot placement per leg | × `posture.max_foot_tangential_m` |
//!
//! `four_leg` is [`Gait::four_leg`] parking the two legs with the shortest commanded steps;
//! the parked pair changes only when another leg's step is shorter than the longer of the
//! pair's by more than `gait_hysteresis` × half the step size range. A posture the
//! controller cannot reach is scaled towards the paper's stance until it can
//! ([`crate::controller::Controller::fit_posture`]), so every action is walkable.
//!
//! Values outside [-1, 1] are clipped; NaN or infinite entries are refused, naming the entry,
//! and change nothing. The gait changes only when the best score beats the current gait's
//! score by more than `gait_hysteresis`. Scores lie in [-1, 1], so `gait_hysteresis = 2`
//! (the largest allowed) locks the gait to the tripod every episode starts in: the policy
//! then modulates step, direction, turn and frequency without selecting a gait.

use crate::controller::{Command, Posture, PostureLimits, POSTURE_LEN};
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
    /// 35 entries: the per-leg action with the four-leg gait and the posture block.
    PerLegPosture,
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
    /// Posture ranges of the `per_leg_posture` mode (its `min_foot_gap_m` and
    /// `rate_per_s` are the controller's business and unused here).
    pub posture: PostureLimits,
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
            posture: PostureLimits::default(),
        }
    }
}

/// Entries at the start of an action: one score per built-in gait.
pub const GAIT_SCORES: usize = GaitKind::BUILT_IN.len();
/// The gaits the `per_leg_posture` mode scores: the built-in ones and the four-leg gait.
pub const POSTURE_GAITS: [GaitKind; 5] = [
    GaitKind::Wave,
    GaitKind::Tetrapod,
    GaitKind::Rice,
    GaitKind::Tripod,
    GaitKind::FourLeg,
];
/// Entries at the end of an action: direction, turn, frequency.
pub const MOTION_ENTRIES: usize = 3;

impl ActionMode {
    /// Step sizes (and step heights) in an action: one per leg, or one shared.
    pub fn step_entries(self) -> usize {
        match self {
            ActionMode::PerLeg | ActionMode::PerLegPosture => NUM_LEGS,
            ActionMode::Shared => 1,
        }
    }

    /// The gaits scored at the start of an action.
    pub fn gaits(self) -> &'static [GaitKind] {
        match self {
            ActionMode::PerLegPosture => &POSTURE_GAITS,
            _ => &GaitKind::BUILT_IN,
        }
    }

    /// Posture entries at the end of an action.
    pub fn posture_entries(self) -> usize {
        match self {
            ActionMode::PerLegPosture => POSTURE_LEN,
            _ => 0,
        }
    }

    /// The mode's name in specs and on the command line.
    pub fn name(self) -> &'static str {
        match self {
            ActionMode::PerLeg => "per_leg",
            ActionMode::Shared => "shared",
            ActionMode::PerLegPosture => "per_leg_posture",
        }
    }

    /// The mode of a name ([`ActionMode::name`]).
    pub fn by_name(name: &str) -> Result<Self> {
        match name {
            "per_leg" => Ok(ActionMode::PerLeg),
            "shared" => Ok(ActionMode::Shared),
            "per_leg_posture" => Ok(ActionMode::PerLegPosture),
            _ => Err(Error::UnknownName {
                what: "action mode",
                name: name.to_owned(),
                allowed: "per_leg, shared, per_leg_posture",
            }),
        }
    }
}

impl ActionSpec {
    /// Number of entries of an action: the gait scores, the step sizes, the step heights,
    /// direction, turn and frequency, and the posture (19 per leg, 9 shared, 35 per leg
    /// with posture).
    pub fn len(&self) -> usize {
        self.mode.gaits().len()
            + 2 * self.mode.step_entries()
            + MOTION_ENTRIES
            + self.mode.posture_entries()
    }

    /// Never empty.
    pub fn is_empty(&self) -> bool {
        false
    }
}

fn lin(a: f64, (lo, hi): (f64, f64)) -> f64 {
    lo + (a + 1.0) * 0.5 * (hi - lo)
}

/// The inverse of [`lin`], clipped to [-1, 1]; −1 for an empty range.
fn inv(x: f64, (lo, hi): (f64, f64)) -> f64 {
    if hi > lo {
        (2.0 * (x - lo) / (hi - lo) - 1.0).clamp(-1.0, 1.0)
    } else {
        -1.0
    }
}

impl ActionSpec {
    /// An action that decodes to `command` (up to the clipping of values outside the
    /// ranges, and with the direction wrapped into [−π, π]): score 1 for the command's gait and −1 for the others, every other entry
    /// the inverse of its mapping. A shared mode takes leg 0's step size and height.
    /// The baselines act through it, so they speak the policy's action table.
    pub fn encode(&self, command: &Command) -> Vec<f64> {
        let mode = self.mode;
        let mut out = Vec::with_capacity(self.len());
        let kind = command.gait.kind();
        out.extend(
            mode.gaits()
                .iter()
                .map(|g| if *g == kind { 1.0 } else { -1.0 }),
        );
        let legs = mode.step_entries();
        out.extend((0..legs).map(|i| inv(command.step_size_m[i], self.step_size_range_m)));
        out.extend((0..legs).map(|i| inv(command.step_height_m[i], self.step_height_range_m)));
        // An angle outside [−π, π] is wrapped (the action's entry spans one turn); one
        // inside, ±π included, is kept as it is.
        let d = command.direction_rad;
        out.push(
            if d.abs() > PI {
                crate::angle::wrap_pi(d)
            } else {
                d
            } / PI,
        );
        out.push(command.turn);
        out.push(inv(command.frequency_hz, self.frequency_range_hz));
        if mode.posture_entries() > 0 {
            let p = &self.posture;
            let q = &command.posture;
            let ratio = |x: f64, m: f64| {
                if m > 0.0 {
                    (x / m).clamp(-1.0, 1.0)
                } else {
                    0.0
                }
            };
            out.push(inv(q.body_height_m, p.body_height_range_m));
            out.push(ratio(q.body_shift_m[0], p.max_body_shift_m));
            out.push(ratio(q.body_shift_m[1], p.max_body_shift_m));
            out.extend(
                q.foot_radial_m
                    .iter()
                    .map(|x| inv(*x, p.foot_radial_range_m)),
            );
            out.extend(
                q.foot_tangential_m
                    .iter()
                    .map(|x| ratio(*x, p.max_foot_tangential_m)),
            );
        }
        out
    }
}

/// Decodes actions, keeping the current gait for the hysteresis.
#[derive(Debug, Clone)]
pub struct ActionDecoder {
    spec: ActionSpec,
    gait: GaitKind,
    /// The parked legs while the gait is the four-leg one.
    parked: [usize; 2],
}

impl ActionDecoder {
    /// A decoder starting in tripod, as the environment's episodes do.
    pub fn new(spec: ActionSpec) -> Self {
        ActionDecoder {
            spec,
            gait: GaitKind::Tripod,
            parked: [0, 1],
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
        let gaits = self.spec.mode.gaits();
        let scores = gaits.len();
        // The decoder holds one of the mode's gaits, so the position is always found.
        let current = gaits.iter().position(|g| *g == self.gait).unwrap_or(0);
        let mut best = 0;
        for i in 1..scores {
            if a(i) > a(best) {
                best = i;
            }
        }
        let mut gait = self.gait;
        if best != current && a(best) > a(current) + self.spec.gait_hysteresis {
            gait = gaits[best];
        }
        // Leg `i` reads entry `i` of a per-leg block and entry 0 of a shared one.
        let legs = self.spec.mode.step_entries();
        let heights = scores + legs;
        let rest = heights + legs;
        let size: [f64; NUM_LEGS] =
            core::array::from_fn(|i| lin(a(scores + i % legs), self.spec.step_size_range_m));
        let height: [f64; NUM_LEGS] =
            core::array::from_fn(|i| lin(a(heights + i % legs), self.spec.step_height_range_m));
        let mut posture = Posture::default();
        if self.spec.mode.posture_entries() > 0 {
            let p = &self.spec.posture;
            let base = rest + MOTION_ENTRIES;
            let mut x = [0.0; POSTURE_LEN];
            x[0] = lin(a(base), p.body_height_range_m);
            x[1] = a(base + 1) * p.max_body_shift_m;
            x[2] = a(base + 2) * p.max_body_shift_m;
            for i in 0..NUM_LEGS {
                x[3 + i] = lin(a(base + 3 + i), p.foot_radial_range_m);
                x[3 + NUM_LEGS + i] = a(base + 3 + NUM_LEGS + i) * p.max_foot_tangential_m;
            }
            posture = Posture::from_array(&x);
        }
        let mut parked = self.parked;
        let gait_now = if gait == GaitKind::FourLeg {
            let (lo, hi) = self.spec.step_size_range_m;
            let margin = self.spec.gait_hysteresis * 0.5 * (hi - lo);
            parked = choose_parked(
                &size,
                (self.gait == GaitKind::FourLeg).then_some(self.parked),
                margin,
            );
            Gait::four_leg(parked)?
        } else {
            Gait::built_in(gait).ok_or(Error::UnknownGait {
                name: gait.name().to_owned(),
            })?
        };
        self.gait = gait;
        self.parked = parked;
        Ok(Command {
            gait: gait_now,
            step_size_m: size,
            step_height_m: height,
            direction_rad: a(rest) * PI,
            turn: a(rest + 1),
            frequency_hz: lin(a(rest + 2), self.spec.frequency_range_hz),
            posture,
        })
    }
}

/// The two legs with the shortest steps (the lower index first on a tie), unless the pair
/// parked now (`current`) is within `margin` \[m]: it stays parked until another leg's step
/// is shorter than the longer of its two by more than `margin`.
fn choose_parked(size: &[f64; NUM_LEGS], current: Option<[usize; 2]>, margin: f64) -> [usize; 2] {
    let mut order: [usize; NUM_LEGS] = core::array::from_fn(|i| i);
    order.sort_by(|x, y| size[*x].total_cmp(&size[*y]).then(x.cmp(y)));
    let mut shortest = [order[0], order[1]];
    shortest.sort_unstable();
    match current {
        Some(cur) => {
            let longest_parked = size[cur[0]].max(size[cur[1]]);
            let beaten = (0..NUM_LEGS)
                .filter(|l| !cur.contains(l))
                .any(|l| size[l] < longest_parked - margin);
            if beaten {
                shortest
            } else {
                cur
            }
        }
        None => shortest,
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

    fn posture_spec() -> ActionSpec {
        ActionSpec {
            mode: ActionMode::PerLegPosture,
            ..ActionSpec::default()
        }
    }

    #[test]
    fn the_posture_mode_decodes_its_table() {
        let spec = posture_spec();
        assert_eq!(spec.len(), 35);
        let mut d = ActionDecoder::new(spec);
        let mut a = [0.0; 35];
        a[4] = 1.0; // four_leg
        a[5] = -1.0; // LF parked (step 0)
        a[6] = -0.9; // LM parked (step 0.004)
        a[7..11].fill(0.5);
        a[20] = 1.0; // body height +0.03
        a[21] = -0.5; // shift x −0.03
        a[22] = 0.25; // shift y +0.015
        a[23] = -1.0; // LF radial −0.05
        a[34] = 1.0; // RF tangential +0.06
        let c = d.decode(&a).unwrap();
        assert_eq!(c.gait.kind(), GaitKind::FourLeg);
        assert_eq!(c.gait.parked(), Some([0, 1]));
        assert_eq!(c.posture.body_height_m, 0.03);
        assert_eq!(c.posture.body_shift_m, [-0.03, 0.015]);
        assert_eq!(c.posture.foot_radial_m[0], -0.05);
        assert_eq!(c.posture.foot_tangential_m[5], 0.06);
        assert_eq!(c.posture.foot_radial_m[1], 0.0);
        // The encoder inverts it.
        let back = spec.encode(&c);
        assert_eq!(back.len(), 35);
        let mut again = ActionDecoder::new(spec);
        assert_eq!(again.decode(&back).unwrap(), c);
    }

    #[test]
    fn the_parked_pair_has_hysteresis() {
        let spec = posture_spec();
        let mut d = ActionDecoder::new(spec);
        let mut a = [0.0; 35];
        a[4] = 1.0;
        a[5..11].copy_from_slice(&[-1.0, -1.0, 0.5, 0.5, 0.5, 0.5]);
        assert_eq!(d.decode(&a).unwrap().gait.parked(), Some([0, 1]));
        // LR's step drops just below LM's: within the margin (0.1 × 0.04 m), the pair stays.
        a[6] = -0.95;
        a[7] = -0.96;
        assert_eq!(d.decode(&a).unwrap().gait.parked(), Some([0, 1]));
        // Clearly shorter: the pair changes.
        a[6] = 0.0;
        a[7] = -1.0;
        assert_eq!(d.decode(&a).unwrap().gait.parked(), Some([0, 2]));
    }

    #[test]
    fn the_encoder_inverts_the_other_modes() {
        for mode in [ActionMode::PerLeg, ActionMode::Shared] {
            let spec = ActionSpec {
                mode,
                ..ActionSpec::default()
            };
            let c = Command {
                gait: Gait::rice(),
                step_size_m: [0.04; NUM_LEGS],
                step_height_m: [0.025; NUM_LEGS],
                direction_rad: 0.5,
                turn: -0.25,
                frequency_hz: 1.25,
                ..Command::default()
            };
            let a = spec.encode(&c);
            assert_eq!(a.len(), spec.len());
            let got = ActionDecoder::new(spec).decode(&a).unwrap();
            assert_eq!(got.gait, c.gait);
            for i in 0..NUM_LEGS {
                assert!((got.step_size_m[i] - 0.04).abs() < 1e-15);
                assert!((got.step_height_m[i] - 0.025).abs() < 1e-15);
            }
            assert!((got.direction_rad - 0.5).abs() < 1e-15);
            assert!((got.frequency_hz - 1.25).abs() < 1e-15);
        }
        // A direction past ±π is wrapped into the action's one turn; ±π itself is kept.
        let spec = ActionSpec::default();
        for (d, want) in [(5.0 * PI / 3.0, -PI / 3.0), (-1.5 * PI, 0.5 * PI), (PI, PI)] {
            let c = Command {
                direction_rad: d,
                ..Command::default()
            };
            let got = ActionDecoder::new(spec).decode(&spec.encode(&c)).unwrap();
            assert!(
                (got.direction_rad - want).abs() < 1e-12,
                "{d}: {}",
                got.direction_rad
            );
        }
        assert_eq!(
            ActionMode::by_name("per_leg_posture").unwrap(),
            ActionMode::PerLegPosture
        );
        let e = ActionMode::by_name("legs").unwrap_err().to_string();
        assert!(e.contains("per_leg, shared, per_leg_posture"), "{e}");
    }
}
