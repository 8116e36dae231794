//! Measuring gait transitions and static stability: settle time, its ratio to the time-optimal bound, phase-rate
//! extremes and invalid turning points, as the paper's claims are stated (results/measure/claims.md).
//!
//! Definitions:
//! - **transition time**: the first time after the switch from which the largest pairwise
//!   phase error `|wrap(θ_j − θ_i − Δφ_ij)|` stays below [`SETTLE_RAD`] until the end of the
//!   run;
//! - **time-optimal bound**: with `θ̇` limited to `2πν ± πν`, a follower shifts its phase by at
//!   most `πν` per second relative to the leader, so no transition is faster than
//!   `max_i |needed shift_i| / (πν)`, the needed shift measured against leg 1 the short way;
//! - **invalid turning point**: a local extremum of some `r_i` sampled every `dt` that lies
//!   farther than `1e-3 · a_i` from `c_i ± a_i` (Section 4's third condition).

use crate::angle::wrap_pi;
use crate::controller::{Command, Controller, Posture, TickOutput, POSTURE_LEN};
use crate::cpg::{CpgNetwork, CpgParams};
use crate::error::Result;
use crate::gait::Gait;
use crate::NUM_LEGS;
use core::f64::consts::PI;
use nalgebra::Vector3;

/// Phase error below which a transition counts as done \[rad].
pub const SETTLE_RAD: f64 = 0.05;
/// Relative distance from `c ± a` beyond which an extremum is an invalid turning point.
pub const TURNING_POINT_TOLERANCE: f64 = 1e-3;

/// What one transition looked like.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TransitionStats {
    /// Transition time \[s] (NaN if it never settled within the run).
    pub settle_s: f64,
    /// The time-optimal bound \[s].
    pub bound_s: f64,
    /// Smallest phase rate of any leg during the run [rad/s].
    pub min_rate: f64,
    /// Largest phase rate of any leg during the run [rad/s].
    pub max_rate: f64,
    /// Number of invalid turning points.
    pub invalid_turning_points: usize,
}

/// The time-optimal bound for switching `net` (in its current phases) to `to` \[s].
pub fn time_optimal_bound(net: &CpgNetwork, to: &Gait) -> f64 {
    let th = net.phase();
    let nu = net.frequency()[0];
    (1..NUM_LEGS)
        .map(|i| wrap_pi(th[i] - th[0] - to.phase_difference(0, i)).abs() / (PI * nu))
        .fold(0.0, f64::max)
}

/// Switches a network started in `from` at `frequency_hz` to `to` and follows it for
/// `duration_s` in steps of `dt`.
pub fn measure_transition(
    params: CpgParams,
    from: Gait,
    to: Gait,
    frequency_hz: f64,
    duration_s: f64,
    dt: f64,
) -> Result<TransitionStats> {
    let net = CpgNetwork::new(params, from, frequency_hz)?;
    measure_switch(net, to, duration_s, dt)
}

/// Like [`measure_transition`], from a network in any state.
pub fn measure_switch(
    mut net: CpgNetwork,
    to: Gait,
    duration_s: f64,
    dt: f64,
) -> Result<TransitionStats> {
    let bound_s = time_optimal_bound(&net, &to);
    net.set_gait(to);
    let steps = (duration_s / dt).round() as usize;
    let mut settle_s = f64::NAN;
    let (mut min_rate, mut max_rate) = (f64::INFINITY, f64::NEG_INFINITY);
    let mut prev = [net.output(), net.output()];
    let mut invalid = 0;
    for k in 0..steps {
        net.step(dt)?;
        for r in net.phase_rate() {
            min_rate = min_rate.min(*r);
            max_rate = max_rate.max(*r);
        }
        if net.max_phase_error() < SETTLE_RAD {
            if settle_s.is_nan() {
                settle_s = (k + 1) as f64 * dt;
            }
        } else {
            settle_s = f64::NAN;
        }
        let r = net.output();
        if k >= 1 {
            for i in 0..NUM_LEGS {
                let (r0, r1, r2) = (prev[0][i], prev[1][i], r[i]);
                if (r1 - r0) * (r2 - r1) < 0.0 {
                    let (a, c) = (net.amplitude()[i], net.offset()[i]);
                    if ((r1 - c).abs() - a).abs() > TURNING_POINT_TOLERANCE * a {
                        invalid += 1;
                    }
                }
            }
        }
        prev = [prev[1], r];
    }
    Ok(TransitionStats {
        settle_s,
        bound_s,
        min_rate,
        max_rate,
        invalid_turning_points: invalid,
    })
}

/// The static stability margin of a support polygon \[m]: the smallest distance from the
/// centre of mass's ground projection `com` (x, y in the body frame) to an edge of the
/// convex hull of the stance feet, positive inside and negative outside; `-∞` with fewer
/// than three stance feet (or all of them on one line).
pub fn support_margin(
    feet: &[Vector3<f64>; NUM_LEGS],
    stance: &[bool; NUM_LEGS],
    com: [f64; 2],
) -> f64 {
    let mut pts = [[0.0; 2]; NUM_LEGS];
    let mut n = 0;
    for (f, s) in feet.iter().zip(stance) {
        if *s {
            pts[n] = [f.x, f.y];
            n += 1;
        }
    }
    if n < 3 {
        return f64::NEG_INFINITY;
    }
    let hull = convex_hull(&mut pts[..n]);
    if hull.len() < 3 {
        return f64::NEG_INFINITY;
    }
    let mut margin = f64::INFINITY;
    for k in 0..hull.len() {
        let (a, b) = (hull[k], hull[(k + 1) % hull.len()]);
        let (ex, ey) = (b[0] - a[0], b[1] - a[1]);
        let len = libm::hypot(ex, ey);
        // Counter-clockwise hull: the inside is to the left of every edge.
        let d = (ex * (com[1] - a[1]) - ey * (com[0] - a[0])) / len;
        margin = margin.min(d);
    }
    margin
}

/// The convex hull of `pts` counter-clockwise (Andrew's monotone chain), at most six points.
fn convex_hull(pts: &mut [[f64; 2]]) -> Vec<[f64; 2]> {
    pts.sort_by(|a, b| a[0].total_cmp(&b[0]).then(a[1].total_cmp(&b[1])));
    let cross = |o: [f64; 2], a: [f64; 2], b: [f64; 2]| {
        (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])
    };
    let mut hull: Vec<[f64; 2]> = Vec::with_capacity(2 * pts.len());
    for pass in 0..2 {
        let start = hull.len();
        let iter: Box<dyn Iterator<Item = &[f64; 2]>> = if pass == 0 {
            Box::new(pts.iter())
        } else {
            Box::new(pts.iter().rev())
        };
        for p in iter {
            while hull.len() >= start + 2
                && cross(hull[hull.len() - 2], hull[hull.len() - 1], *p) <= 1e-12
            {
                hull.pop();
            }
            hull.push(*p);
        }
        hull.pop();
    }
    hull
}

/// The static stability margin along a walk.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MarginStats {
    /// Smallest margin over the walk \[m].
    pub min_m: f64,
    /// Mean margin \[m].
    pub mean_m: f64,
    /// Share of the ticks with a negative margin (statically unstable).
    pub unstable_fraction: f64,
}

/// Walks `controller` with `command` for `settle_s` (not measured: the posture and the
/// gait settle), then `duration_s` in ticks of `dt`, and measures the static stability
/// margin of the stance feet other than `parked` (legs that carry nothing) around the
/// body centre, taken as the centre of mass. The feet are the controller's targets in
/// the body frame, so a body shift is in them.
pub fn margin_along(
    controller: &mut Controller,
    command: &Command,
    parked: &[usize],
    settle_s: f64,
    duration_s: f64,
    dt: f64,
) -> Result<MarginStats> {
    controller.set_command(command)?;
    let mut out = TickOutput::default();
    for _ in 0..(settle_s / dt).round() as usize {
        controller.tick(dt, &mut out)?;
    }
    let steps = ((duration_s / dt).round() as usize).max(1);
    let (mut min_m, mut sum, mut unstable) = (f64::INFINITY, 0.0, 0usize);
    for _ in 0..steps {
        controller.tick(dt, &mut out)?;
        let stance: [bool; NUM_LEGS] =
            core::array::from_fn(|i| !out.swing[i] && !parked.contains(&i));
        let m = support_margin(&out.foot_positions_m, &stance, [0.0, 0.0]);
        min_m = min_m.min(m);
        sum += m;
        if m < 0.0 {
            unstable += 1;
        }
    }
    Ok(MarginStats {
        min_m,
        mean_m: sum / steps as f64,
        unstable_fraction: unstable as f64 / steps as f64,
    })
}

/// The posture [`damage_posture`] found and the margin it gives.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DamagePosture {
    /// The posture.
    pub posture: Posture,
    /// The margin along one cycle of the walk with it.
    pub margin: MarginStats,
}

/// A posture for walking `command` with the `parked` legs carrying nothing: a coordinate
/// search over the body shift and the working legs' radial and tangential placements (the
/// body height stays the command's) in steps of 10, 5, 2 and 1 mm from the command's
/// posture, each step kept when it raises the smallest static stability margin over one
/// cycle ([`margin_along`] after 4 s of settling, ticks of 10 ms) and the controller accepts
/// the command. Deterministic; about 1 s of computation per call.
pub fn damage_posture(
    controller: &Controller,
    command: &Command,
    parked: &[usize],
) -> Result<DamagePosture> {
    let dt = 0.01;
    let cycle = 1.0 / command.frequency_hz;
    let eval = |p: &Posture| -> Option<MarginStats> {
        let mut c = *command;
        c.posture = *p;
        controller.check_command(&c).ok()?;
        let mut ctl = controller.clone();
        margin_along(&mut ctl, &c, parked, 4.0, cycle, dt).ok()
    };
    let mut best_p = command.posture;
    controller.check_command(command)?;
    let mut best = eval(&best_p).ok_or(crate::Error::InvalidConfig {
        field: "command".into(),
        reason: "the walk could not be evaluated".into(),
    })?;
    for step_mm in [10.0, 5.0, 2.0, 1.0] {
        let d = step_mm * 1e-3;
        loop {
            let mut improved = false;
            for k in 1..POSTURE_LEN {
                if k >= 3 && parked.contains(&((k - 3) % NUM_LEGS)) {
                    continue;
                }
                for sign in [-1.0, 1.0] {
                    let mut a = best_p.to_array();
                    a[k] += sign * d;
                    let q = Posture::from_array(&a);
                    if let Some(m) = eval(&q) {
                        if m.min_m > best.min_m + 1e-6 {
                            best = m;
                            best_p = q;
                            improved = true;
                        }
                    }
                }
            }
            if !improved {
                break;
            }
        }
    }
    Ok(DamagePosture {
        posture: best_p,
        margin: best,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn square() -> [Vector3<f64>; NUM_LEGS] {
        let p = |x, y| Vector3::new(x, y, -0.09);
        [
            p(1.0, 1.0),
            p(0.0, 1.0),
            p(-1.0, 1.0),
            p(-1.0, -1.0),
            p(0.0, -1.0),
            p(1.0, -1.0),
        ]
    }

    #[test]
    fn margin_of_a_rectangle() {
        let f = square();
        assert!((support_margin(&f, &[true; 6], [0.0, 0.0]) - 1.0).abs() < 1e-12);
        assert!((support_margin(&f, &[true; 6], [0.5, 0.0]) - 0.5).abs() < 1e-12);
        assert!((support_margin(&f, &[true; 6], [2.0, 0.0]) + 1.0).abs() < 1e-12);
        // The triangle LF, LR, RM: the centre is inside, 1/√5 from the edge LF–RM.
        let tri = [true, false, true, false, true, false];
        let m = support_margin(&f, &tri, [0.0, 0.0]);
        assert!((m - 1.0 / 5f64.sqrt()).abs() < 1e-12, "{m}");
        // One side only: a line, no polygon.
        let line = [true, true, true, false, false, false];
        assert_eq!(support_margin(&f, &line, [0.0, 0.0]), f64::NEG_INFINITY);
        assert_eq!(
            support_margin(&f, &[true, true, false, false, false, false], [0.0; 2]),
            f64::NEG_INFINITY
        );
    }

    #[test]
    fn the_tripod_is_statically_stable_and_two_lost_neighbours_are_not() {
        let walk = Command {
            step_size_m: [0.04; NUM_LEGS],
            step_height_m: [0.03; NUM_LEGS],
            gait: Gait::wave(),
            ..Command::default()
        };
        let mut c = Controller::paper().unwrap();
        let six = margin_along(&mut c, &walk, &[], 3.0, 2.0, 0.01).unwrap();
        assert!(six.min_m > 0.05, "{six:?}");
        let mut c = Controller::paper().unwrap();
        let lost = margin_along(&mut c, &walk, &[0, 1], 3.0, 2.0, 0.01).unwrap();
        assert!(lost.unstable_fraction > 0.0, "{lost:?}");
    }
}
