//! Measuring gait transitions: settle time, its ratio to the time-optimal bound, phase-rate
//! extremes and invalid turning points, as the paper's claims are stated (docs/measured/claims.md).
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
use crate::cpg::{CpgNetwork, CpgParams};
use crate::error::Result;
use crate::gait::Gait;
use crate::NUM_LEGS;
use core::f64::consts::PI;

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
