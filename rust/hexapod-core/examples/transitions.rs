//! Prints, for every ordered pair of gaits and several frequencies, the transition time of
//! the CPG network (all phase errors below 0.05 rad and staying there), its ratio to the
//! time-optimal bound, and the extreme phase rates.
//!
//! `cargo run --release -p hexapod-core --example transitions`

use hexapod_core::angle::wrap_pi;
use hexapod_core::cpg::{CpgNetwork, CpgParams, Variant};
use hexapod_core::gait::{Gait, GaitKind};
use std::f64::consts::PI;

fn main() -> Result<(), hexapod_core::Error> {
    for variant in [Variant::Modified, Variant::Traditional] {
        println!("variant {}", variant.name());
        for nu in [0.5, 1.0, 2.0, 3.0] {
            let mut worst_ratio: f64 = 0.0;
            let mut worst_periods: f64 = 0.0;
            for from in GaitKind::BUILT_IN {
                for to in GaitKind::BUILT_IN {
                    if from == to {
                        continue;
                    }
                    let g0 = Gait::built_in(from).ok_or(hexapod_core::Error::Toml("x".into()))?;
                    let g1 = Gait::built_in(to).ok_or(hexapod_core::Error::Toml("x".into()))?;
                    let params = CpgParams {
                        variant,
                        ..CpgParams::default()
                    };
                    let mut net = CpgNetwork::new(params, g0, nu)?;
                    net.set_gait(g1);
                    // needed shift per leg relative to leg 1
                    let mut bound: f64 = 0.0;
                    for i in 0..6 {
                        let need =
                            wrap_pi((net.phase()[i] - net.phase()[0]) - g1.phase_difference(0, i));
                        bound = bound.max(need.abs() / (PI * nu));
                    }
                    let dt = 1e-3;
                    let mut settled_at = f64::NAN;
                    let mut min_rate = f64::INFINITY;
                    let mut max_rate = f64::NEG_INFINITY;
                    let steps = (10.0 / nu / dt) as usize;
                    for k in 0..steps {
                        net.step(dt)?;
                        for r in net.phase_rate() {
                            min_rate = min_rate.min(*r);
                            max_rate = max_rate.max(*r);
                        }
                        let e = net.max_phase_error();
                        if e < 0.05 {
                            if settled_at.is_nan() {
                                settled_at = (k + 1) as f64 * dt;
                            }
                        } else {
                            settled_at = f64::NAN;
                        }
                    }
                    let ratio = settled_at / bound;
                    worst_ratio = worst_ratio.max(ratio);
                    worst_periods = worst_periods.max(settled_at * nu);
                    println!(
                        "  nu={nu} {:>8} -> {:<8} t={:.3}s ({:.2} periods) bound={:.3}s ratio={:.2} rate/(pi nu) in [{:.3}, {:.3}]",
                        g0.name(),
                        g1.name(),
                        settled_at,
                        settled_at * nu,
                        bound,
                        ratio,
                        min_rate / (PI * nu),
                        max_rate / (PI * nu)
                    );
                }
            }
            println!("  nu={nu}: worst {worst_periods:.2} periods, worst ratio {worst_ratio:.2}");
        }
    }
    Ok(())
}
