use super::*;
use crate::angle::wrap_pi;
use crate::gait::{Gait, GaitKind};
use core::f64::consts::{PI, TAU};
use proptest::prelude::*;

/// Measured worst case: 2.31 periods, tetrapod → tripod at 3 Hz (one follower starts
/// exactly opposite its target and the tie of eq. 17 sends it the long way for the others).
const MAX_SETTLE_PERIODS: f64 = 2.4;

fn net(variant: Variant, gait: Gait, nu: f64) -> CpgNetwork {
    let params = CpgParams {
        variant,
        ..CpgParams::default()
    };
    CpgNetwork::new(params, gait, nu).unwrap()
}

/// Switches `n` to `to` and measures the transition (`crate::analysis`: settle time,
/// phase-rate extremes, invalid turning points, sampled every `dt`).
fn run_transition(
    n: CpgNetwork,
    to: Gait,
    duration_s: f64,
    dt: f64,
) -> crate::analysis::TransitionStats {
    crate::analysis::measure_switch(n, to, duration_s, dt).unwrap()
}

fn gait(k: usize) -> Gait {
    Gait::built_in(GaitKind::BUILT_IN[k % 4]).unwrap()
}

#[test]
fn steady_state_phase_advances_exactly_two_pi_nu_dt() {
    for dt in [1e-3f64, 0.01, 0.02, 0.05] {
        let mut n = net(Variant::Modified, Gait::tripod(), 1.5);
        let steps = (2.0 / dt).round() as usize;
        for _ in 0..steps {
            n.step(dt).unwrap();
        }
        // 2 s at 1.5 Hz is exactly 3 cycles: back to the start.
        for (i, th) in n.phase().iter().enumerate() {
            let want = Gait::tripod().phases()[i];
            assert!(wrap_pi(th - want).abs() < 1e-9, "dt {dt} leg {i}: {th}");
        }
        for r in n.phase_rate() {
            assert!((r - TAU * 1.5).abs() < 1e-9);
        }
        assert!(n.max_phase_error() < 1e-9);
    }
}

#[test]
fn leader_is_uncoupled_and_coupling_is_causal() {
    let mut n = net(Variant::Modified, Gait::wave(), 1.0);
    n.set_gait(Gait::tripod());
    for _ in 0..300 {
        n.step(1e-3).unwrap();
        // D_1 = 0: oscillator 1 leads at exactly 2πν.
        assert_eq!(n.coupling_term()[0], 0.0);
        assert!((n.phase_rate()[0] - TAU).abs() < 1e-12);
    }
    // Leg 2 is pulled only by leg 1, so its D is α/ν sin(e/2) of their error.
    let e = wrap_pi(n.phase()[0] - n.phase()[1] - Gait::tripod().phase_difference(1, 0));
    let want = 15.0 * libm::sin(e / 2.0);
    assert!(
        (n.coupling_term()[1] - want).abs() < 1e-9,
        "{} vs {want}",
        n.coupling_term()[1]
    );
}

/// The paper's claims for every ordered pair at the frequencies of Fig. 9 and the
/// project's range: rates inside (πν, 3πν), no invalid turning point, settled below 0.05
/// rad within [`MAX_SETTLE_PERIODS`].
#[test]
fn every_ordered_pair_transitions_smoothly() {
    for nu in [0.5, 1.0, 2.0, 3.0] {
        for a in 0..4 {
            for b in 0..4 {
                if a == b {
                    continue;
                }
                let t =
                    run_transition(net(Variant::Modified, gait(a), nu), gait(b), 4.0 / nu, 1e-3);
                let label = format!("{} -> {} at {nu} Hz: {t:?}", gait(a).name(), gait(b).name());
                assert!(
                    t.min_rate > PI * nu && t.max_rate < 3.0 * PI * nu,
                    "{label}"
                );
                assert_eq!(t.invalid_turning_points, 0, "{label}");
                assert!(t.settle_s * nu <= MAX_SETTLE_PERIODS, "{label}");
            }
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 48, ..ProptestConfig::default() })]

    /// The same claims for random frequencies in [0.5, 3] Hz, random amplitude and offset
    /// and a switch at a random moment of the cycle.
    #[test]
    fn transitions_are_smooth_for_any_frequency(
        a in 0usize..4,
        b in 1usize..4,
        nu in 0.5f64..3.0,
        warmup in 0.0f64..1.0,
        amp in 0.01f64..2.0,
        off in -1.0f64..1.0,
    ) {
        let to = gait(a + b); // never equal to `a`
        let mut n = net(Variant::Modified, gait(a), nu);
        n.set_amplitudes([amp; 6]).unwrap();
        n.set_offsets([off; 6]).unwrap();
        n.settle_amplitude_and_offset();
        let warm_steps = (warmup / nu / 1e-3) as usize;
        for _ in 0..warm_steps {
            n.step(1e-3).unwrap();
        }
        let t = run_transition(n, to, 4.0 / nu, 1e-3);
        prop_assert!(t.min_rate > PI * nu, "{t:?}");
        prop_assert!(t.max_rate < 3.0 * PI * nu, "{t:?}");
        prop_assert_eq!(t.invalid_turning_points, 0);
        prop_assert!(t.settle_s * nu <= MAX_SETTLE_PERIODS, "{t:?}");
    }
}

/// A traditional network in rice gait with leg k's phase moved by k mrad. Exactly in rice
/// phases, every all-to-all coupling sum towards tripod is zero by symmetry (an unstable
/// equilibrium of the Kuramoto network) and only rounding noise would start the transition;
/// the paper's robot, switching after 4 s of walking, is never exactly there.
fn traditional_rice(params: CpgParams, nu: f64) -> CpgNetwork {
    let mut n = CpgNetwork::new(params, Gait::rice(), nu).unwrap();
    let mut p = *Gait::rice().phases();
    for (k, x) in p.iter_mut().enumerate() {
        *x += 1e-3 * k as f64;
    }
    n.set_phases(p).unwrap();
    n
}

/// Fig. 11: the traditional network (λ = 15) transitions by running oscillators backwards,
/// which the modified network never does; with λ = 5 (Fig. 12) it still reverses and, at
/// 3 Hz, takes several periods.
#[test]
fn traditional_network_distorts_rice_to_tripod() {
    for (lambda, nu) in [(15.0, 1.0), (5.0, 1.0), (5.0, 3.0)] {
        let params = CpgParams {
            variant: Variant::Traditional,
            coupling: lambda,
            ..CpgParams::default()
        };
        let t = run_transition(traditional_rice(params, nu), Gait::tripod(), 8.0, 1e-3);
        assert!(t.min_rate < 0.0, "λ={lambda}: {t:?}");
        assert!(t.invalid_turning_points > 0, "λ={lambda}: {t:?}");
        let m = run_transition(
            net(Variant::Modified, Gait::rice(), nu),
            Gait::tripod(),
            8.0,
            1e-3,
        );
        assert_eq!(m.invalid_turning_points, 0);
        assert!(m.min_rate > PI * nu);
    }
    // Fig. 12: a weaker coupling distorts less but lags: measured 0.198 s at λ = 15 and
    // 0.593 s at λ = 5 at every frequency, with 4–6 and 2–4 invalid turning points.
    for nu in [0.5, 1.0, 2.0, 3.0] {
        let run = |lambda: f64| {
            let params = CpgParams {
                variant: Variant::Traditional,
                coupling: lambda,
                ..CpgParams::default()
            };
            run_transition(traditional_rice(params, nu), Gait::tripod(), 8.0, 1e-3)
        };
        let (strong, weak) = (run(15.0), run(5.0));
        assert!(
            weak.settle_s > 2.5 * strong.settle_s,
            "{nu}: {strong:?} {weak:?}"
        );
        assert!(weak.invalid_turning_points > 0, "{nu}: {weak:?}");
        assert!(weak.invalid_turning_points <= strong.invalid_turning_points);
    }
}

/// Phases sampled every 0.1 s of a transition `from → to` at `nu`, simulated for 4 s.
fn sampled(from: Gait, to: Gait, nu: f64, dt: f64, integrator: Integrator) -> Vec<[f64; 6]> {
    let params = CpgParams {
        integrator,
        ..CpgParams::default()
    };
    let mut n = CpgNetwork::new(params, from, nu).unwrap();
    n.set_gait(to);
    let every = (0.1 / dt).round() as usize;
    let steps = (4.0 / dt).round() as usize;
    let mut out = Vec::new();
    for k in 0..steps {
        n.step(dt).unwrap();
        if (k + 1) % every == 0 {
            out.push(*n.phase());
        }
    }
    out
}

fn worst_difference(a: &[[f64; 6]], b: &[[f64; 6]]) -> (f64, f64) {
    assert_eq!(a.len(), b.len());
    let mut during: f64 = 0.0;
    for (p, q) in a.iter().zip(b) {
        for i in 0..6 {
            during = during.max(wrap_pi(p[i] - q[i]).abs());
        }
    }
    let (p, q) = (a[a.len() - 1], b[b.len() - 1]);
    let end = (0..6)
        .map(|i| wrap_pi(p[i] - q[i]).abs())
        .fold(0.0, f64::max);
    (during, end)
}

/// The integrator's stated accuracy (module doc), over all 12 ordered pairs at 1 and 3 Hz:
/// - ticks of 5, 10, 20 and 50 ms all integrate in 5 ms substeps and give the same bits;
/// - during a transition they stay within 0.03 rad of a 0.1 ms reference (1 ms ticks:
///   0.005 rad); the error comes from eq. (17)'s jump at ±π, which a fixed step cannot
///   locate exactly;
/// - once the gait has settled (4 s) they agree with the reference within 1e-6 rad.
#[test]
fn result_does_not_depend_on_the_step() {
    for nu in [1.0, 3.0] {
        for a in 0..4 {
            for b in 0..4 {
                if a == b {
                    continue;
                }
                let (g0, g1) = (gait(a), gait(b));
                let label = format!("{} -> {} at {nu} Hz", g0.name(), g1.name());
                let reference = sampled(g0, g1, nu, 1e-4, Integrator::Rk4);
                let five = sampled(g0, g1, nu, 0.005, Integrator::Rk4);
                for dt in [0.01, 0.02, 0.05] {
                    assert_eq!(
                        sampled(g0, g1, nu, dt, Integrator::Rk4),
                        five,
                        "{label}, dt {dt}"
                    );
                }
                let (during, end) = worst_difference(&five, &reference);
                assert!(during < 0.03 && end < 1e-6, "{label}: {during} {end}");
                let one = sampled(g0, g1, nu, 1e-3, Integrator::Rk4);
                let (during, end) = worst_difference(&one, &reference);
                assert!(during < 0.005 && end < 1e-6, "{label} 1 ms: {during} {end}");
            }
        }
    }
    // Forward Euler at 5 ms substeps is first order: several times worse.
    let euler = sampled(Gait::rice(), Gait::wave(), 3.0, 0.005, Integrator::Euler);
    let reference = sampled(Gait::rice(), Gait::wave(), 3.0, 1e-4, Integrator::Rk4);
    let (during, _) = worst_difference(&euler, &reference);
    assert!(during > 0.05, "euler: {during}");
}

#[test]
fn psi_ramps_linearly_over_one_period() {
    let nu = 2.0;
    let mut n = net(Variant::Modified, Gait::wave(), nu);
    n.set_gait(Gait::tripod());
    let dt = 1e-3;
    let start = PI / 3.0;
    for k in 1..=600 {
        n.step(dt).unwrap();
        let t = k as f64 * dt;
        let want = (start * (1.0 - t * nu)).max(0.0);
        for psi in n.psi() {
            assert!((psi - want).abs() < 1e-12, "t {t}: {psi} vs {want}");
        }
    }
    assert_eq!(n.psi_rate(), [0.0; 6]);
}

/// ψ ramps over one period of the frequency in force, whatever the order of the gait and
/// frequency changes and however the frequency changes during the ramp.
#[test]
fn psi_ramp_follows_the_frequency_in_force() {
    let dt = 1e-3;
    let start = PI / 3.0;
    // Gait first, then the frequency (the order `Controller::set_command` uses): 1 → 2 Hz,
    // so the ramp must end after 0.5 s, not after the old period of 1 s.
    let mut n = net(Variant::Modified, Gait::wave(), 1.0);
    n.set_gait(Gait::tripod());
    n.set_frequency(2.0).unwrap();
    for k in 1..=600 {
        n.step(dt).unwrap();
        let t = k as f64 * dt;
        let want = (start * (1.0 - t * 2.0)).max(0.0);
        for psi in n.psi() {
            assert!((psi - want).abs() < 1e-9, "t {t}: {psi} vs {want}");
        }
        if k < 500 {
            for r in n.psi_rate() {
                assert!((r + start * 2.0).abs() < 1e-9, "t {t}: rate {r}");
            }
        }
    }
    assert_eq!(n.psi_rate(), [0.0; 6]);
    // A frequency change half-way through: 0.25 s at 1 Hz covers a quarter of the ramp,
    // the remaining three quarters take 0.75 periods of 3 Hz = 0.25 s.
    let mut n = net(Variant::Modified, Gait::wave(), 1.0);
    n.set_gait(Gait::tripod());
    for _ in 0..250 {
        n.step(dt).unwrap();
    }
    assert!((n.psi()[0] - 0.75 * start).abs() < 1e-9, "{}", n.psi()[0]);
    n.set_frequency(3.0).unwrap();
    for _ in 0..249 {
        n.step(dt).unwrap();
    }
    assert!(
        n.psi()[0] > 0.0 && n.psi()[0] < 0.01 * start,
        "{}",
        n.psi()[0]
    );
    n.step(dt).unwrap();
    n.step(dt).unwrap();
    assert_eq!(n.psi(), &[0.0; 6]);
}

#[test]
fn amplitude_overshoots_by_the_damping_ratio() {
    // ζ/2 = 0.75 → overshoot exp(−π 0.75/√(1 − 0.75²)) = 2.84 %.
    let mut n = net(Variant::Modified, Gait::tripod(), 1.0);
    n.set_amplitudes([0.0; 6]).unwrap();
    n.settle_amplitude_and_offset();
    n.set_amplitudes([1.0; 6]).unwrap();
    n.set_offsets([-0.5; 6]).unwrap();
    let (mut peak_a, mut low_c) = (0.0f64, 0.0f64);
    for _ in 0..5000 {
        n.step(1e-3).unwrap();
        peak_a = peak_a.max(n.amplitude()[0]);
        low_c = low_c.min(n.offset()[0]);
    }
    let z: f64 = 0.75;
    let want = libm::exp(-PI * z / (1.0 - z * z).sqrt());
    assert!((peak_a - 1.0 - want).abs() < 1e-4, "{peak_a}");
    assert!((low_c + 0.5 * (1.0 + want)).abs() < 1e-4, "{low_c}");
    assert!((n.amplitude()[3] - 1.0).abs() < 1e-4);
}

#[test]
fn rejected_input_changes_nothing() {
    let mut n = net(Variant::Modified, Gait::rice(), 1.0);
    n.step(0.1).unwrap();
    let before = n.clone();
    let e = n
        .set_frequencies([1.0, 1.0, f64::NAN, 1.0, 1.0, 1.0])
        .unwrap_err();
    assert!(e.to_string().contains("cpg.frequency_hz[2] = NaN"), "{e}");
    let e = n.set_frequency(11.0).unwrap_err();
    assert!(e.to_string().contains("allowed 0.05 ..= 10"), "{e}");
    assert!(n.set_amplitudes([1.0, 1.0, 1.0, 1.0, 1.0, -0.1]).is_err());
    assert!(n.set_offsets([f64::INFINITY; 6]).is_err());
    assert!(n.set_phases([0.0, 0.0, 0.0, 0.0, 0.0, f64::NAN]).is_err());
    assert!(n.step(0.0).is_err());
    assert!(n.step(f64::NAN).is_err());
    assert!(n.step(2.0).is_err());
    assert_eq!(n.phase(), before.phase());
    assert_eq!(n.amplitude_target(), before.amplitude_target());
    assert_eq!(n.frequency(), before.frequency());
    assert_eq!(n.time_s(), before.time_s());
    let bad = CpgParams {
        alpha: -1.0,
        ..CpgParams::default()
    };
    assert!(CpgNetwork::new(bad, Gait::rice(), 1.0)
        .unwrap_err()
        .to_string()
        .contains("cpg.alpha"));
    assert!(Variant::by_name("hopf").is_err());
}

/// Every one of the 12 ordered gait transitions at `nu` [Hz] for `params`: asserts the phase
/// rates stay inside (πν, 3πν) with no invalid turning point, and returns the worst ratio
/// of the settling time to `bound(from, to, stats)` [s].
fn worst_settle_ratio(
    params: CpgParams,
    nu: f64,
    bound: impl Fn(Gait, Gait, &crate::analysis::TransitionStats) -> f64,
) -> f64 {
    let mut worst: f64 = 0.0;
    for a in 0..4 {
        for b in 0..4 {
            if a == b {
                continue;
            }
            let s =
                crate::analysis::measure_transition(params, gait(a), gait(b), nu, 4.0 / nu, 1e-3)
                    .unwrap();
            assert!(s.min_rate > PI * nu && s.max_rate < 3.0 * PI * nu, "{s:?}");
            assert_eq!(s.invalid_turning_points, 0);
            worst = worst.max(s.settle_s / bound(gait(a), gait(b), &s));
        }
    }
    worst
}

/// The project's leader-locked variant (not the paper's): the same smoothness properties
/// and, over all 12 ordered pairs at every frequency tested, within 1.2× the time-optimal
/// bound (measured worst: 1.01×).
#[test]
fn leader_locked_variant_is_near_time_optimal_and_smooth() {
    let params = CpgParams {
        variant: Variant::LeaderLocked,
        ..CpgParams::default()
    };
    for nu in [0.5, 1.0, 2.0, 3.0] {
        let worst = worst_settle_ratio(params, nu, |_, _, s| s.bound_s);
        assert!(worst <= 1.2, "{nu}: {worst}");
    }
    // The ψ ramp is the network's, whatever the variant.
    let mut n = CpgNetwork::new(params, Gait::wave(), 1.0).unwrap();
    n.set_gait(Gait::tripod());
    n.step(0.5).unwrap();
    assert!((n.psi()[3] - PI / 6.0).abs() < 1e-12);
}

/// The free-leader bound (docs/paper.md, "The time-optimal bound"): every leg, the leader
/// too, shifts by a common `s` plus its needed shift `e_i` against leg 1, at most π per
/// period: `min_s max_i |wrap(e_i − s)| / (πν)`, searched on a 0.05 mrad grid [s].
fn free_leader_bound(from: Gait, to: Gait, nu: f64) -> f64 {
    let e: Vec<f64> = (0..6)
        .map(|i| wrap_pi(to.phases()[i] - from.phases()[i]))
        .collect();
    let n = 125_664;
    (0..=n)
        .map(|k| {
            let s = -PI + TAU * k as f64 / n as f64;
            e.iter().map(|x| wrap_pi(x - s).abs()).fold(0.0, f64::max)
        })
        .fold(f64::INFINITY, f64::min)
        / (PI * nu)
}

/// The project's consensus variant (not the paper's): every transition within 1.1× the
/// free-leader bound (measured worst: 1.04×), phase rates inside (πν, 3πν), no invalid
/// turning point.
#[test]
fn consensus_variant_is_within_1_1_of_the_free_leader_bound_and_smooth() {
    let params = CpgParams {
        variant: Variant::Consensus,
        ..CpgParams::default()
    };
    for nu in [0.5, 1.0, 3.0] {
        let worst = worst_settle_ratio(params, nu, |a, b, _| free_leader_bound(a, b, nu));
        assert!(worst <= 1.1, "{nu}: {worst}");
        assert!(worst > 1.0, "{nu}: {worst} beats the bound");
    }
    // Tetrapod → tripod: half a period, where the leader-fixed bound is one period.
    let b = free_leader_bound(Gait::tetrapod(), Gait::tripod(), 1.0);
    assert!((b - 0.5).abs() < 1e-4, "{b}");
    assert_eq!(Variant::by_name("consensus").unwrap(), Variant::Consensus);
    assert!(Variant::by_name("consenus")
        .unwrap_err()
        .to_string()
        .contains("consensus"));
}
