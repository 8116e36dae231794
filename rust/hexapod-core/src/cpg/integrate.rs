//! The fixed-step integrator: one explicit Runge–Kutta substep ([`Integrator`]) of the
//! network's state.

use super::network::CpgNetwork;
use super::params::Integrator;
use crate::angle::wrap_2pi;
use crate::NUM_LEGS;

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
