//! The fixed-step integrator: the integrated [`State`], one explicit Runge–Kutta substep
//! ([`Integrator`]) and the number of substeps a step takes.

use super::network::CpgNetwork;
use super::params::{Integrator, MAX_SUBSTEPS};
use crate::angle::wrap_2pi;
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

impl CpgNetwork {
    pub(super) fn substep(&mut self, h: f64) {
        let y = self.state;
        let k1 = self.rate;
        let next = match self.params.integrator {
            Integrator::Euler => y.add_scaled(h, &k1),
            Integrator::Heun => {
                let k2 = self.derivative(&y.add_scaled(h, &k1), None);
                let mut out = y.add_scaled(0.5 * h, &k1);
                out = out.add_scaled(0.5 * h, &k2);
                out
            }
            Integrator::Rk4 => {
                let k2 = self.derivative(&y.add_scaled(0.5 * h, &k1), None);
                let k3 = self.derivative(&y.add_scaled(0.5 * h, &k2), None);
                let k4 = self.derivative(&y.add_scaled(h, &k3), None);
                let mut out = y;
                for i in 0..NUM_LEGS {
                    macro_rules! rk {
                        ($f:ident) => {
                            out.$f[i] = y.$f[i]
                                + h / 6.0 * (k1.$f[i] + 2.0 * k2.$f[i] + 2.0 * k3.$f[i] + k4.$f[i]);
                        };
                    }
                    rk!(theta);
                    rk!(a);
                    rk!(da);
                    rk!(c);
                    rk!(dc);
                }
                out
            }
        };
        self.state = next;
        for t in self.state.theta.iter_mut() {
            *t = wrap_2pi(*t);
        }
        self.refresh_rate();
    }
}

/// `ceil(dt / max)` substeps, at least one.
pub(crate) fn substeps(dt: f64, max: f64) -> u32 {
    let n = (dt / max - 1e-9).ceil();
    if n <= 1.0 {
        1
    } else if n >= f64::from(MAX_SUBSTEPS) {
        MAX_SUBSTEPS
    } else {
        n as u32
    }
}
