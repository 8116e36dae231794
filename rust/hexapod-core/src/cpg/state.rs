//! The integrated state of the network, one entry per leg.

use crate::NUM_LEGS;

/// The integrated state, one entry per leg.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub(super) struct State {
    pub(super) theta: [f64; NUM_LEGS],
    pub(super) a: [f64; NUM_LEGS],
    pub(super) da: [f64; NUM_LEGS],
    pub(super) c: [f64; NUM_LEGS],
    pub(super) dc: [f64; NUM_LEGS],
}

impl State {
    /// `self + h * k`.
    #[inline]
    pub(super) fn add_scaled(&self, h: f64, k: &State) -> State {
        let mut out = *self;
        for i in 0..NUM_LEGS {
            out.theta[i] += h * k.theta[i];
            out.a[i] += h * k.a[i];
            out.da[i] += h * k.da[i];
            out.c[i] += h * k.c[i];
            out.dc[i] += h * k.dc[i];
        }
        out
    }
}
