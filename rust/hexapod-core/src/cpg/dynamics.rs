//! The right-hand side of the network's equations: eq. (15), (17), (18), (19), the
//! traditional network and this project's variants, with the pair terms of eq. (17) by
//! angle addition and the half-angle identities.

use super::network::CpgNetwork;
use super::params::Variant;
use super::state::State;
use crate::angle::{wrap_2pi, wrap_pi};
use crate::NUM_LEGS;
use core::f64::consts::{PI, TAU};

/// By-products of a derivative evaluation kept for the current state.
#[derive(Debug, Clone, Copy, Default)]
pub(super) struct Extras {
    coupling: [f64; NUM_LEGS],
    sin_theta: [f64; NUM_LEGS],
    cos_theta: [f64; NUM_LEGS],
}

impl CpgNetwork {
    pub(super) fn refresh_rate(&mut self) {
        let y = self.state;
        let mut extra = Extras::default();
        self.rate = self.derivative(&y, Some(&mut extra));
        self.coupling_term = extra.coupling;
        self.sin_theta = extra.sin_theta;
        self.cos_theta = extra.cos_theta;
    }

    /// The right-hand side of eq. (15), (18), (19) (or the traditional network).
    #[inline]
    pub(super) fn derivative(&self, y: &State, extras: Option<&mut Extras>) -> State {
        let p = &self.params;
        let mut sin_t = [0.0; NUM_LEGS];
        let mut cos_t = [0.0; NUM_LEGS];
        for i in 0..NUM_LEGS {
            let (s, c) = libm::sincos(y.theta[i]);
            sin_t[i] = s;
            cos_t[i] = c;
        }
        let mut k = State::default();
        let mut coupling = [0.0; NUM_LEGS];
        let mut lag = [0.0; NUM_LEGS];
        let mut centre = 0.0;
        if p.variant == Variant::Consensus {
            for (i, l) in lag.iter_mut().enumerate() {
                *l = wrap_2pi(y.theta[i] - self.gait.phases()[i]);
            }
            centre = arc_centre(&lag);
        }
        for i in 0..NUM_LEGS {
            let nu = self.frequency_hz[i];
            match p.variant {
                Variant::Modified => {
                    let mut sum = 0.0;
                    for j in 0..i {
                        let (sx, cx) = self.pair(&sin_t, &cos_t, i, j);
                        sum += half_angle_sin(sx, cx);
                    }
                    let d = p.alpha / nu * sum;
                    coupling[i] = d;
                    k.theta[i] = 2.0 * nu * (PI + libm::atan(d));
                }
                Variant::LeaderLocked => {
                    let d = if i == 0 {
                        0.0
                    } else {
                        let (sx, cx) = self.pair(&sin_t, &cos_t, i, 0);
                        p.lock_gain * half_angle_sin(sx, cx)
                    };
                    coupling[i] = d;
                    k.theta[i] = 2.0 * nu * (PI + libm::atan(d));
                }
                Variant::Consensus => {
                    let d = p.lock_gain * libm::sin(0.5 * wrap_pi(centre - lag[i]));
                    coupling[i] = d;
                    k.theta[i] = 2.0 * nu * (PI + libm::atan(d));
                }
                Variant::Traditional => {
                    let mut sum = 0.0;
                    for j in 0..NUM_LEGS {
                        if j != i {
                            let (sx, _) = self.pair(&sin_t, &cos_t, i, j);
                            sum += p.coupling * (y.a[j] / p.coupling_amplitude_ref) * sx;
                        }
                    }
                    coupling[i] = sum;
                    k.theta[i] = TAU * nu + sum;
                }
            }
            k.a[i] = y.da[i];
            k.da[i] = p.mu_a * p.mu_a * (self.amplitude_target[i] - y.a[i])
                - p.damping * p.mu_a * y.da[i];
            k.c[i] = y.dc[i];
            k.dc[i] =
                p.mu_c * p.mu_c * (self.offset_target[i] - y.c[i]) - p.damping * p.mu_c * y.dc[i];
        }
        if let Some(out) = extras {
            out.coupling = coupling;
            out.sin_theta = sin_t;
            out.cos_theta = cos_t;
        }
        k
    }

    /// `sin x`, `cos x` of `x = θ_j − θ_i − Δφ_ij` by angle addition.
    #[inline]
    fn pair(&self, s: &[f64; NUM_LEGS], c: &[f64; NUM_LEGS], i: usize, j: usize) -> (f64, f64) {
        let s_ji = s[j] * c[i] - c[j] * s[i];
        let c_ji = c[j] * c[i] + s[j] * s[i];
        let sd = self.sin_dphi[i][j];
        let cd = self.cos_dphi[i][j];
        (s_ji * cd - c_ji * sd, c_ji * cd + s_ji * sd)
    }
}

/// The centre of the shortest arc of the circle that holds every angle of `x` (each in
/// `[0, 2π)`) [rad]: the arc that leaves out the largest gap between neighbours (the first
/// of equal gaps).
fn arc_centre(x: &[f64; NUM_LEGS]) -> f64 {
    let mut s = *x;
    s.sort_by(f64::total_cmp);
    let mut widest = (s[0] + TAU - s[NUM_LEGS - 1], 0);
    for k in 1..NUM_LEGS {
        let gap = s[k] - s[k - 1];
        if gap > widest.0 {
            widest = (gap, k);
        }
    }
    let (gap, start) = widest;
    s[start] + 0.5 * (TAU - gap)
}

/// Phase errors within this distance of ±π \[rad] count as +π (see `half_angle_sin`).
pub const WRAP_TIE: f64 = 1e-9;

/// `sin(wrap(x)/2)` from `sin x`, `cos x`: exact half-angle identities, without
/// cancellation near `x = 0`.
///
/// The wrap interval of eq. (17) is taken as `(−π + WRAP_TIE, π + WRAP_TIE]`. Eq. (17) is
/// discontinuous at ±π (the term jumps from +1 to −1), and the built-in gaits put some pair
/// errors exactly there when a transition starts (e.g. wave → tetrapod). With a plain
/// `[−π, π)` the side a follower takes would be decided by the rounding of `sin x ≈ ±1e-16`,
/// which differs between step sizes and turns one leg the other way around (a π difference
/// between runs at 10 ms and 20 ms). With the tie broken towards +π the follower always
/// speeds up, whatever the step.
#[inline]
pub(super) fn half_angle_sin(sx: f64, cx: f64) -> f64 {
    if cx > 0.0 {
        // sin(x/2) = sin x / (2 cos(x/2)), cos(x/2) = sqrt((1 + cos x)/2).
        sx / (2.0 * (1.0 + cx)).sqrt()
    } else {
        let m = (0.5 * (1.0 - cx)).max(0.0).sqrt();
        if sx >= -WRAP_TIE {
            m
        } else {
            -m
        }
    }
}
