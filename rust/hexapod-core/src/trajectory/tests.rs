use super::*;
use crate::gait::{Gait, GaitKind};
use core::f64::consts::{PI, TAU};

fn osc(theta: f64, a: f64, c: f64, psi: f64) -> LegOscillator {
    LegOscillator {
        theta,
        theta_rate: TAU,
        a,
        c,
        psi,
        ..LegOscillator::default()
    }
}

fn params(profile: StanceProfile) -> TrajectoryParams {
    TrajectoryParams {
        stance_profile: profile,
        ..TrajectoryParams::default()
    }
}

#[test]
fn swing_and_stance_cover_the_stride_as_eq_23_says() {
    let h_max = TrajectoryParams::default().max_step_height_m;
    for profile in [StanceProfile::Cubic, StanceProfile::Linear] {
        let p = params(profile);
        for kind in GaitKind::BUILT_IN {
            let psi = Gait::built_in(kind).unwrap().psi();
            let a = 0.06;
            let h = 0.03;
            let c = offset_for_height(h, a, h_max);
            let at = |theta: f64| step_point(&p, &osc(theta, a, c, psi));
            // Lift-off at θ = ψ: u = −a/2; top at π/2: u = 0, z = h; touchdown at π − ψ: +a/2.
            let eps = 1e-9;
            assert!((at(psi + eps).u + a / 2.0).abs() < 1e-6);
            assert!(at(psi + eps).swing && !at(psi - eps).swing);
            assert!(at(FRAC_PI_2).u.abs() < 1e-12);
            assert!((at(FRAC_PI_2).z - h).abs() < 1e-12, "{kind:?}");
            assert!((at(PI - psi - eps).u - a / 2.0).abs() < 1e-6);
            // Stance: +a/2 → 0 at 3π/2 → −a/2, on the ground.
            assert!((at(PI - psi + eps).u - a / 2.0).abs() < 1e-6);
            assert!(at(1.5 * PI).u.abs() < 1e-12);
            assert!((at(TAU + psi - eps).u + a / 2.0).abs() < 1e-6);
            for k in 0..1000 {
                let theta = k as f64 * TAU / 1000.0;
                let s = at(theta);
                assert!(s.u.abs() <= a / 2.0 + 1e-12);
                if s.swing {
                    assert!(s.z >= 0.0 && s.z <= h + 1e-12);
                } else {
                    assert_eq!(s.z, 0.0);
                }
                // Swing fraction (π − 2ψ)/(2π) of the cycle.
            }
            let swing = (0..100_000)
                .filter(|k| at(*k as f64 * TAU / 100_000.0).swing)
                .count() as f64
                / 100_000.0;
            let want = Gait::built_in(kind).unwrap().swing_fraction();
            assert!((swing - want).abs() < 1e-4, "{kind:?}: {swing} vs {want}");
        }
    }
}

#[test]
fn foot_path_is_continuous() {
    for profile in [StanceProfile::Cubic, StanceProfile::Linear] {
        let p = params(profile);
        for psi in [0.0, PI / 6.0, PI / 4.0, PI / 3.0] {
            let n = 20_000;
            let mut prev = step_point(&p, &osc(0.0, 0.07, 0.0, psi));
            for k in 1..=n {
                let s = step_point(&p, &osc(k as f64 * TAU / n as f64, 0.07, 0.0, psi));
                assert!(
                    (s.u - prev.u).abs() < 1e-4,
                    "ψ {psi} k {k}: {} {}",
                    prev.u,
                    s.u
                );
                assert!((s.z - prev.z).abs() < 1e-4);
                prev = s;
            }
        }
    }
}

/// The analytic rates equal finite differences along a trajectory where phase, amplitude,
/// offset and ψ all change.
#[test]
fn analytic_rates_match_finite_differences() {
    for profile in [StanceProfile::Cubic, StanceProfile::Linear] {
        let p = params(profile);
        let state = |t: f64| LegOscillator {
            theta: 0.3 + 7.0 * t + 0.5 * t * t,
            theta_rate: 7.0 + t,
            a: 0.05 + 0.01 * t,
            a_rate: 0.01,
            c: -0.01 + 0.004 * t,
            c_rate: 0.004,
            psi: 0.4 - 0.1 * t,
            psi_rate: -0.1,
            height_ratio_fallback: 0.0,
        };
        let h = 1e-7;
        for k in 0..400 {
            let t = k as f64 * 0.0025;
            let (sm, s0, sp) = (
                step_point(&p, &state(t - h)),
                step_point(&p, &state(t)),
                step_point(&p, &state(t + h)),
            );
            if sm.swing != sp.swing {
                continue; // straddles lift-off or touchdown
            }
            let du = (sp.u - sm.u) / (2.0 * h);
            let dz = (sp.z - sm.z) / (2.0 * h);
            assert!(
                (s0.u_rate - du).abs() < 1e-5,
                "{profile:?} t {t}: {} vs {du}",
                s0.u_rate
            );
            assert!(
                (s0.z_rate - dz).abs() < 1e-5,
                "{profile:?} t {t}: {} vs {dz}",
                s0.z_rate
            );
        }
    }
}

/// Why the default is linear: with the printed cubic stance, legs in stance at the same
/// instant move at different speeds (they must slip); with the linear one they move together.
/// Spread = (max − min)/mean of the stance-foot speeds at one instant, worst over a cycle.
#[test]
fn stance_speed_spread() {
    let spread = |profile: StanceProfile, gait: Gait| {
        let p = params(profile);
        let mut worst: f64 = 0.0;
        for k in 0..1000 {
            let t = k as f64 / 1000.0;
            let speeds: Vec<f64> = (0..6)
                .map(|i| {
                    let theta = TAU * t + gait.phases()[i];
                    step_point(&p, &osc(theta, 0.06, 0.0, gait.psi()))
                })
                .filter(|s| !s.swing)
                .map(|s| s.u_rate.abs())
                .collect();
            let max = speeds.iter().cloned().fold(f64::MIN, f64::max);
            let min = speeds.iter().cloned().fold(f64::MAX, f64::min);
            let mean = speeds.iter().sum::<f64>() / speeds.len() as f64;
            worst = worst.max((max - min) / mean);
        }
        worst
    };
    for kind in [GaitKind::Wave, GaitKind::Tetrapod, GaitKind::Rice] {
        let g = Gait::built_in(kind).unwrap();
        assert!(spread(StanceProfile::Linear, g) < 1e-9, "{kind:?}");
        assert!(
            spread(StanceProfile::Cubic, g) > 1.0,
            "{kind:?}: {}",
            spread(StanceProfile::Cubic, g)
        );
    }
    // Tripod: its three stance legs share one phase, so even the cubic has no spread.
    assert!(spread(StanceProfile::Cubic, Gait::tripod()) < 1e-9);
    // Linear stance speed is a θ̇/(π + 2ψ).
    let s = step_point(
        &params(StanceProfile::Linear),
        &osc(4.0, 0.06, 0.0, PI / 6.0),
    );
    assert!((s.u_rate + 0.06 * TAU / (PI + PI / 3.0)).abs() < 1e-12);
}

#[test]
fn step_height_comes_from_the_offset() {
    let h_max = 0.06;
    for (a, h) in [(0.02, 0.01), (0.07, 0.05), (0.05, 0.0), (0.05, 0.06)] {
        let c = offset_for_height(h, a, h_max);
        assert!(((a + c) / (2.0 * a) * h_max - h).abs() < 1e-15);
        let s = step_point(&TrajectoryParams::default(), &osc(FRAC_PI_2, a, c, 0.0));
        assert!((s.z - h).abs() < 1e-12);
    }
    // Zero step size: the foot still lifts to the commanded height.
    let mut o = osc(FRAC_PI_2, 0.0, 0.0, 0.0);
    o.height_ratio_fallback = 0.5;
    let s = step_point(&TrajectoryParams::default(), &o);
    assert_eq!(s.u, 0.0);
    assert!((s.z - 0.03).abs() < 1e-15);
}

#[test]
fn heading_dynamics_and_unwrapping() {
    let p = TrajectoryParams::default();
    let mut h = Heading::at(179f64.to_radians());
    h.set_target(-179f64.to_radians());
    assert!((h.target() - 181f64.to_radians()).abs() < 1e-12);
    for _ in 0..500 {
        h.step(&p, 0.01, 2);
    }
    assert!((h.angle() - 181f64.to_radians()).abs() < 1e-4);
    // Eq. (24) is the same second-order system as eq. (15): ~2.84 % overshoot.
    let mut h = Heading::at(0.0);
    h.set_target(1.0);
    let mut peak: f64 = 0.0;
    for _ in 0..1000 {
        h.step(&p, 0.005, 1);
        peak = peak.max(h.angle());
    }
    assert!((peak - 1.0284).abs() < 1e-3, "{peak}");
}

#[test]
fn turning_headings_are_tangent_to_a_circle() {
    // A foot at +y (left middle) moves the body towards −x for a left (CCW) turn.
    assert!((turn_direction(&Vector3::new(0.0, 0.25, -0.09)) - PI).abs() < 1e-12);
    assert!(turn_direction(&Vector3::new(0.0, -0.25, -0.09)).abs() < 1e-12);
    // Blends.
    assert!((heading_target(0.3, 0.0, 2.0) - 0.3).abs() < 1e-15);
    assert!((heading_target(0.3, 1.0, 2.0) - 2.0).abs() < 1e-12);
    assert!((heading_target(0.3, -1.0, 2.0) - (2.0 - PI)).abs() < 1e-12);
    let mid = heading_target(0.0, 0.5, FRAC_PI_2);
    assert!((mid - PI / 4.0).abs() < 1e-12);
    // Degenerate blend falls back to the direction.
    assert_eq!(heading_target(0.0, 0.5, PI), 0.0);
    assert!(StanceProfile::by_name("quintic").is_err());
}
