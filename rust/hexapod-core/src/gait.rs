//! The gaits of Table 2 as data, and user-defined gaits from a phase vector.
//!
//! A gait is the phase of each leg's oscillator relative to leg 1 (`φ_i`), so that
//! `Δφ_ij = φ_j − φ_i` is the desired `θ_j − θ_i` of eq. (17), the number of leg groups
//! `M` (legs in one group move together), and the angle `ψ` of eq. (20)–(23) at which
//! swing and stance divide. Legs are numbered as in `crate::LEG_NAMES`.
//!
//! Table 2's matrices are exactly `Δφ_ij = φ_j − φ_i` for these phase vectors
//! (docs/paper.md, "Legs and gaits (Table 2)"; checked entry by entry in the tests below):
//!
//! | gait     | φ (units of the factor)  | factor | M | ψ    | swing fraction | duty factor |
//! |----------|--------------------------|--------|---|------|----------------|-------------|
//! | wave     | 0, −2, −4, −1, −3, −5    | π/3    | 6 | π/3  | 1/6            | 5/6         |
//! | tetrapod | 0, −3, −2, 0, −1, −2     | π/2    | 4 | π/4  | 1/4            | 3/4         |
//! | rice     | 0, −2, −1, 0, −2, −1     | 2π/3   | 3 | π/6  | 1/3            | 2/3         |
//! | tripod   | 0, 1, 0, 1, 0, 1         | π      | 2 | 0    | 1/2            | 1/2         |
//!
//! A leg swings while `sin θ > sin ψ`, i.e. for `θ ∈ (ψ, π − ψ)`: a swing fraction of
//! `(π − 2ψ)/(2π)`. For a user gait with `M` groups the default is the `ψ` that gives each
//! group an equal share of the cycle, `ψ = π/2 − π/M` (it reproduces all four rows above).

use crate::angle::wrap_pi;
use crate::error::{Error, Result};
use crate::NUM_LEGS;
use core::f64::consts::{FRAC_PI_2, PI, TAU};

/// Which gait: the four of Table 2, or one defined by the user.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum GaitKind {
    /// Wave gait, one leg at a time (M = 6).
    Wave,
    /// Tetrapod gait (M = 4).
    Tetrapod,
    /// "Rice" gait, diagonal pairs (1,4), (2,5), (3,6) (M = 3).
    Rice,
    /// Tripod gait, {1,3,5} against {2,4,6} (M = 2).
    Tripod,
    /// The four-leg wave of [`Gait::four_leg`]: two legs parked, the other four swinging
    /// one at a time.
    FourLeg,
    /// A gait built with [`Gait::from_phases`].
    Custom,
}

impl GaitKind {
    /// The four built-in gaits, in the order of Table 2.
    pub const BUILT_IN: [GaitKind; 4] = [
        GaitKind::Wave,
        GaitKind::Tetrapod,
        GaitKind::Rice,
        GaitKind::Tripod,
    ];

    /// Lower-case name, as accepted by [`Gait::by_name`].
    pub fn name(self) -> &'static str {
        match self {
            GaitKind::Wave => "wave",
            GaitKind::Tetrapod => "tetrapod",
            GaitKind::Rice => "rice",
            GaitKind::Tripod => "tripod",
            GaitKind::FourLeg => "four_leg",
            GaitKind::Custom => "custom",
        }
    }
}

/// A gait: leg phases, number of leg groups and the swing/stance angle ψ.
///
/// `Copy` and allocation-free, so it can travel inside a `Command`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Gait {
    kind: GaitKind,
    phases: [f64; NUM_LEGS],
    groups: u8,
    psi: f64,
    /// The parked legs of a [`GaitKind::FourLeg`] gait, in increasing order.
    parked: Option<[usize; 2]>,
}

/// Two phases closer than this \[rad] put legs into the same group.
pub const GROUP_TOLERANCE_RAD: f64 = 1e-6;

impl Gait {
    /// Wave gait of Table 2.
    pub fn wave() -> Self {
        Self::table(
            GaitKind::Wave,
            [0.0, -2.0, -4.0, -1.0, -3.0, -5.0],
            PI / 3.0,
            6,
        )
    }
    /// Tetrapod gait of Table 2.
    pub fn tetrapod() -> Self {
        Self::table(
            GaitKind::Tetrapod,
            [0.0, -3.0, -2.0, 0.0, -1.0, -2.0],
            FRAC_PI_2,
            4,
        )
    }
    /// Rice gait of Table 2.
    pub fn rice() -> Self {
        Self::table(
            GaitKind::Rice,
            [0.0, -2.0, -1.0, 0.0, -2.0, -1.0],
            TAU / 3.0,
            3,
        )
    }
    /// Tripod gait of Table 2.
    pub fn tripod() -> Self {
        Self::table(GaitKind::Tripod, [0.0, 1.0, 0.0, 1.0, 0.0, 1.0], PI, 2)
    }

    fn table(kind: GaitKind, units: [f64; NUM_LEGS], factor: f64, groups: u8) -> Self {
        let mut phases = [0.0; NUM_LEGS];
        for (p, u) in phases.iter_mut().zip(units) {
            *p = u * factor;
        }
        Gait {
            kind,
            phases,
            groups,
            psi: default_psi(groups),
            parked: None,
        }
    }

    /// A gait by its name: a built-in gait's lower-case name (`wave`, `tetrapod`, `rice`,
    /// `tripod`), `four_leg:A,B` for [`Gait::four_leg`] with the parked legs `A` and `B`, or
    /// `four_leg:A,B,C,D` for [`Gait::four_leg_in_order`] with the working legs in swing
    /// order; legs by name (`LF` …, [`crate::LEG_NAMES`]) or index (0–5), separated by `,`
    /// or `+`, e.g. `four_leg:LF+LM`. [`Gait::label`] gives the four-leg form back, with `+`
    /// (so it fits in a CSV field).
    pub fn by_name(name: &str) -> Result<Self> {
        match name {
            "wave" => Ok(Self::wave()),
            "tetrapod" => Ok(Self::tetrapod()),
            "rice" => Ok(Self::rice()),
            "tripod" => Ok(Self::tripod()),
            _ => {
                let unknown = || Error::UnknownGait {
                    name: name.to_owned(),
                };
                let legs = name.strip_prefix("four_leg:").ok_or_else(unknown)?;
                let leg = |t: &str| -> Option<usize> {
                    let t = t.trim();
                    crate::LEG_NAMES
                        .iter()
                        .position(|n| n.eq_ignore_ascii_case(t))
                        .or_else(|| t.parse::<usize>().ok().filter(|i| *i < NUM_LEGS))
                };
                let named: Vec<Option<usize>> = legs.split([',', '+']).map(leg).collect();
                match named.as_slice() {
                    [Some(a), Some(b)] => Self::four_leg([*a, *b]),
                    [Some(a), Some(b), Some(c), Some(d)] => {
                        Self::four_leg_in_order([*a, *b, *c, *d])
                    }
                    _ => Err(unknown()),
                }
            }
        }
    }

    /// The name [`Gait::by_name`] reads back: the built-in name, `four_leg:A+B+C+D` with the
    /// working legs' names in swing order, or `custom`.
    pub fn label(&self) -> String {
        match self.working_order() {
            Some(w) => format!(
                "four_leg:{}+{}+{}+{}",
                crate::LEG_NAMES[w[0]],
                crate::LEG_NAMES[w[1]],
                crate::LEG_NAMES[w[2]],
                crate::LEG_NAMES[w[3]]
            ),
            None => self.name().to_owned(),
        }
    }

    /// A four-leg gait's working legs in swing order (phases 0, −π/2, −π, −3π/2).
    pub fn working_order(&self) -> Option<[usize; 4]> {
        let parked = self.parked?;
        let mut w = [0usize; 4];
        for (k, leg) in (0..NUM_LEGS).filter(|l| !parked.contains(l)).enumerate() {
            w[k] = leg;
        }
        // Phase 0 first, then each a quarter cycle later.
        w.sort_by(|a, b| self.phases[*b].total_cmp(&self.phases[*a]));
        Some(w)
    }

    /// The parked legs of a four-leg gait.
    pub fn parked(&self) -> Option<[usize; 2]> {
        self.parked
    }

    /// The built-in gait of a kind; `None` for [`GaitKind::FourLeg`] (it needs its parked
    /// legs) and [`GaitKind::Custom`].
    pub fn built_in(kind: GaitKind) -> Option<Self> {
        match kind {
            GaitKind::Wave => Some(Self::wave()),
            GaitKind::Tetrapod => Some(Self::tetrapod()),
            GaitKind::Rice => Some(Self::rice()),
            GaitKind::Tripod => Some(Self::tripod()),
            GaitKind::FourLeg | GaitKind::Custom => None,
        }
    }

    /// A gait for a robot with two legs out of use: the `parked` legs (any two) keep the
    /// phase of a working neighbour and are meant to be commanded with zero step size, and
    /// the other four swing one at a time, each for a quarter of the cycle (M = 4, ψ = π/4,
    /// duty factor 3/4), so three feet carry the body at every instant. The working legs
    /// swing in [`four_leg_sequence`] order; [`Gait::four_leg_in_order`] takes any other.
    pub fn four_leg(parked: [usize; 2]) -> Result<Self> {
        for (k, leg) in parked.iter().enumerate() {
            if *leg >= NUM_LEGS {
                return Err(Error::OutOfRange {
                    field: format!("gait.parked[{k}]"),
                    value: *leg as f64,
                    min: 0.0,
                    max: (NUM_LEGS - 1) as f64,
                });
            }
        }
        if parked[0] == parked[1] {
            return Err(Error::InvalidGait {
                reason: format!("the two parked legs are the same leg ({})", parked[0]),
            });
        }
        Self::four_leg_in_order(four_leg_sequence(parked))
    }

    /// [`Gait::four_leg`] with the four working legs given in swing order (each lags the
    /// one before by a quarter cycle); the two legs not named are parked.
    pub fn four_leg_in_order(working: [usize; 4]) -> Result<Self> {
        for (k, leg) in working.iter().enumerate() {
            if *leg >= NUM_LEGS || working[..k].contains(leg) {
                return Err(Error::InvalidGait {
                    reason: format!(
                        "working legs {working:?}: expected four different legs 0 ..= 5"
                    ),
                });
            }
        }
        let mut phases = [0.0; NUM_LEGS];
        for (slot, leg) in working.iter().enumerate() {
            phases[*leg] = -(slot as f64) * FRAC_PI_2;
        }
        // A parked leg shares the phase of the next working leg clockwise (down the
        // indices), so it adds no group.
        for leg in (0..NUM_LEGS).filter(|l| !working.contains(l)) {
            let mut n = (leg + NUM_LEGS - 1) % NUM_LEGS;
            while !working.contains(&n) {
                n = (n + NUM_LEGS - 1) % NUM_LEGS;
            }
            phases[leg] = phases[n];
        }
        let mut parked = [0usize; 2];
        for (k, leg) in (0..NUM_LEGS).filter(|l| !working.contains(l)).enumerate() {
            parked[k] = leg;
        }
        Ok(Gait {
            kind: GaitKind::FourLeg,
            phases,
            groups: 4,
            psi: default_psi(4),
            parked: Some(parked),
        })
    }

    /// A user-defined gait from the six leg phases `φ_i` \[rad] (any finite values; only
    /// differences matter). `psi` \[rad] is the swing/stance angle; `None` takes
    /// `π/2 − π/M` from the number of distinct phases `M`.
    ///
    /// Rejected: non-finite phases, a gait with fewer than two leg groups (no leg would
    /// ever support the body while another swings), and `ψ` outside `[0, π/2)`.
    pub fn from_phases(phases: [f64; NUM_LEGS], psi: Option<f64>) -> Result<Self> {
        for (i, p) in phases.iter().enumerate() {
            crate::error::finite(|| format!("gait.phases[{i}]"), *p)?;
        }
        let groups = count_groups(&phases);
        if groups < 2 {
            return Err(Error::InvalidGait {
                reason: format!(
                    "all six phases are equal (within {GROUP_TOLERANCE_RAD} rad): a gait needs at least 2 leg groups"
                ),
            });
        }
        let psi = match psi {
            Some(p) => crate::error::in_range(
                || "gait.psi".to_owned(),
                p,
                0.0,
                FRAC_PI_2 - PSI_MARGIN_RAD,
            )?,
            None => default_psi(groups),
        };
        Ok(Gait {
            kind: GaitKind::Custom,
            phases,
            groups,
            psi,
            parked: None,
        })
    }

    /// Which gait this is.
    pub fn kind(&self) -> GaitKind {
        self.kind
    }
    /// Lower-case name (`custom` for a user gait).
    pub fn name(&self) -> &'static str {
        self.kind.name()
    }
    /// Phase of each leg relative to leg 1, `φ_i` \[rad].
    pub fn phases(&self) -> &[f64; NUM_LEGS] {
        &self.phases
    }
    /// Number of leg groups `M`.
    pub fn groups(&self) -> u8 {
        self.groups
    }
    /// Swing/stance angle `ψ` of eq. (20)–(23) \[rad].
    pub fn psi(&self) -> f64 {
        self.psi
    }
    /// Fraction of a cycle each leg spends in swing, `(π − 2ψ)/(2π)`.
    pub fn swing_fraction(&self) -> f64 {
        (PI - 2.0 * self.psi) / TAU
    }
    /// Fraction of a cycle each leg spends in stance (the duty factor), `(π + 2ψ)/(2π)`.
    pub fn duty_factor(&self) -> f64 {
        1.0 - self.swing_fraction()
    }
    /// `Δφ_ij = φ_j − φ_i`, the desired `θ_j − θ_i` (Table 2), wrapped to `[−π, π)`.
    pub fn phase_difference(&self, i: usize, j: usize) -> f64 {
        wrap_pi(self.phases[j % NUM_LEGS] - self.phases[i % NUM_LEGS])
    }
}

/// The four working legs of [`Gait::four_leg`] in swing order: clockwise around the body
/// as seen from above (down the indices, wrapping), starting at the working leg just
/// counter-clockwise of the parked ones (for LF and LM parked: LR, RF, RM, RR). The static
/// stability margin does not single out an order: with two neighbouring legs parked it is
/// negative in every order, even with the damage posture (`crate::analysis::damage_posture`;
/// docs/architecture.md, "Posture"), so the robot walks on them dynamically.
pub fn four_leg_sequence(parked: [usize; 2]) -> [usize; 4] {
    let mut out = [0usize; 4];
    let mut k = 0;
    // Start just before the parked legs (counter-clockwise side) and go clockwise.
    let start = (0..NUM_LEGS)
        .find(|l| !parked.contains(l) && parked.contains(&((l + NUM_LEGS - 1) % NUM_LEGS)))
        .unwrap_or(0);
    let mut leg = start;
    for _ in 0..NUM_LEGS {
        if !parked.contains(&leg) && k < 4 {
            out[k] = leg;
            k += 1;
        }
        leg = (leg + NUM_LEGS - 1) % NUM_LEGS;
    }
    out
}

/// `ψ` may not reach π/2 (no swing at all): it is kept this far below \[rad].
pub const PSI_MARGIN_RAD: f64 = 1e-3;

/// `ψ = π/2 − π/M`: every group swings for `1/M` of the cycle.
fn default_psi(groups: u8) -> f64 {
    FRAC_PI_2 - PI / f64::from(groups.max(2))
}

fn count_groups(phases: &[f64; NUM_LEGS]) -> u8 {
    let mut groups = 0u8;
    for i in 0..NUM_LEGS {
        let first_of_group =
            (0..i).all(|j| wrap_pi(phases[i] - phases[j]).abs() > GROUP_TOLERANCE_RAD);
        if first_of_group {
            groups += 1;
        }
    }
    groups
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Table 2 as printed: rows i, columns j, times the factor.
    fn table2(kind: GaitKind) -> ([[f64; 6]; 6], f64) {
        match kind {
            GaitKind::Wave => (
                [
                    [0., -2., -4., -1., -3., -5.],
                    [2., 0., -2., 1., -1., -3.],
                    [4., 2., 0., 3., 1., -1.],
                    [1., -1., -3., 0., -2., -4.],
                    [3., 1., -1., 2., 0., -2.],
                    [5., 3., 1., 4., 2., 0.],
                ],
                PI / 3.0,
            ),
            GaitKind::Tetrapod => (
                [
                    [0., -3., -2., 0., -1., -2.],
                    [3., 0., 1., 3., 2., 1.],
                    [2., -1., 0., 2., 1., 0.],
                    [0., -3., -2., 0., -1., -2.],
                    [1., -2., -1., 1., 0., -1.],
                    [2., -1., 0., 2., 1., 0.],
                ],
                FRAC_PI_2,
            ),
            GaitKind::Rice => (
                [
                    [0., -2., -1., 0., -2., -1.],
                    [2., 0., 1., 2., 0., 1.],
                    [1., -1., 0., 1., -1., 0.],
                    [0., -2., -1., 0., -2., -1.],
                    [2., 0., 1., 2., 0., 1.],
                    [1., -1., 0., 1., -1., 0.],
                ],
                TAU / 3.0,
            ),
            GaitKind::Tripod => (
                [
                    [0., 1., 0., 1., 0., 1.],
                    [1., 0., 1., 0., 1., 0.],
                    [0., 1., 0., 1., 0., 1.],
                    [1., 0., 1., 0., 1., 0.],
                    [0., 1., 0., 1., 0., 1.],
                    [1., 0., 1., 0., 1., 0.],
                ],
                PI,
            ),
            GaitKind::FourLeg | GaitKind::Custom => unreachable!(),
        }
    }

    #[test]
    fn phase_vectors_reproduce_table_2() {
        for kind in GaitKind::BUILT_IN {
            let gait = Gait::built_in(kind).unwrap();
            let (m, factor) = table2(kind);
            for i in 0..6 {
                for j in 0..6 {
                    let printed = m[i][j] * factor;
                    let ours = gait.phase_difference(i, j);
                    assert!(
                        wrap_pi(printed - ours).abs() < 1e-12,
                        "{} Δφ[{i}][{j}]: table {printed}, ours {ours}",
                        gait.name()
                    );
                }
            }
        }
    }

    #[test]
    fn groups_psi_and_duty_factors_match_notes() {
        let want = [
            ("wave", 6, PI / 3.0, 1.0 / 6.0),
            ("tetrapod", 4, PI / 4.0, 0.25),
            ("rice", 3, PI / 6.0, 1.0 / 3.0),
            ("tripod", 2, 0.0, 0.5),
        ];
        for (name, m, psi, swing) in want {
            let g = Gait::by_name(name).unwrap();
            assert_eq!(g.groups(), m, "{name}");
            assert!((g.psi() - psi).abs() < 1e-15, "{name}");
            assert!((g.swing_fraction() - swing).abs() < 1e-15, "{name}");
            assert!((g.duty_factor() - (1.0 - swing)).abs() < 1e-15, "{name}");
            // A user gait from the same phases gets the same groups and ψ.
            let u = Gait::from_phases(*g.phases(), None).unwrap();
            assert_eq!(u.groups(), m);
            assert!((u.psi() - psi).abs() < 1e-15);
            assert_eq!(u.kind(), GaitKind::Custom);
        }
    }

    #[test]
    fn bad_gaits_are_rejected_with_the_field() {
        assert!(matches!(
            Gait::by_name("gallop"),
            Err(Error::UnknownGait { name }) if name == "gallop"
        ));
        let e = Gait::from_phases([0.0, 1.0, f64::NAN, 0.0, 0.0, 0.0], None).unwrap_err();
        assert!(e.to_string().contains("gait.phases[2]"), "{e}");
        let e = Gait::from_phases([0.5; 6], None).unwrap_err();
        assert!(matches!(e, Error::InvalidGait { .. }), "{e}");
        let e = Gait::from_phases([0.0, PI, 0.0, PI, 0.0, PI], Some(2.0)).unwrap_err();
        assert!(e.to_string().contains("gait.psi = 2"), "{e}");
        // Phases equal modulo 2π are one group.
        let g = Gait::from_phases([0.0, TAU, PI, PI + TAU, 0.0, PI], None).unwrap();
        assert_eq!(g.groups(), 2);
    }

    #[test]
    fn the_four_leg_gait_swings_the_working_legs_one_at_a_time() {
        for parked in [[0, 1], [2, 3], [5, 0], [1, 4], [3, 0]] {
            let g = Gait::four_leg(parked).unwrap();
            assert_eq!(g.kind(), GaitKind::FourLeg);
            assert_eq!((g.groups(), g.duty_factor()), (4, 0.75));
            let mut p = parked;
            p.sort_unstable();
            assert_eq!(g.parked(), Some(p));
            let w = g.working_order().unwrap();
            // Four different working legs a quarter cycle apart, in four_leg_sequence order.
            assert_eq!(w, four_leg_sequence(parked));
            for (slot, leg) in w.iter().enumerate() {
                assert!(!parked.contains(leg));
                assert_eq!(g.phases()[*leg], -(slot as f64) * FRAC_PI_2);
            }
            // A parked leg shares a working leg's phase: no fifth group.
            for leg in parked {
                assert!(w.iter().any(|x| g.phases()[*x] == g.phases()[leg]));
            }
            // The label reads back to the same gait, by names and by indices.
            assert_eq!(Gait::by_name(&g.label()).unwrap(), g);
            let by_index = format!("four_leg:{},{}", parked[0], parked[1]);
            assert_eq!(Gait::by_name(&by_index).unwrap(), g);
        }
        assert_eq!(four_leg_sequence([0, 1]), [2, 5, 4, 3]);
        assert_eq!(
            Gait::four_leg([0, 1]).unwrap().label(),
            "four_leg:LR+RF+RM+RR"
        );
        assert_eq!(
            Gait::by_name("four_leg:LF+LM").unwrap(),
            Gait::four_leg([0, 1]).unwrap()
        );
        // Another order by its working legs.
        let g = Gait::by_name("four_leg:LR,RR,RM,RF").unwrap();
        assert_eq!(g.working_order(), Some([2, 3, 4, 5]));
        assert_eq!(g.parked(), Some([0, 1]));
        assert_eq!(Gait::four_leg([0, 1]).unwrap().name(), "four_leg");
        assert_eq!(Gait::built_in(GaitKind::FourLeg), None);
    }

    #[test]
    fn bad_four_leg_gaits_are_refused() {
        for bad in [
            "four_leg:LF",
            "four_leg:LF,LF",
            "four_leg:LF,XX",
            "four_leg:0,6",
            "four_leg:1,2,3",
            "four_leg:",
        ] {
            assert!(Gait::by_name(bad).is_err(), "{bad}");
        }
        let e = Gait::four_leg([2, 2]).unwrap_err().to_string();
        assert!(e.contains("same leg"), "{e}");
        let e = Gait::four_leg([0, 7]).unwrap_err().to_string();
        assert!(e.starts_with("gait.parked[1] = 7 is out of range"), "{e}");
        let e = Gait::four_leg_in_order([0, 1, 1, 2])
            .unwrap_err()
            .to_string();
        assert!(e.contains("four different legs"), "{e}");
        let e = Gait::by_name("gallop").unwrap_err().to_string();
        assert!(e.contains("four_leg:A,B"), "{e}");
    }
}
