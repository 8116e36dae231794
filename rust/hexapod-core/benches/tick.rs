//! One control tick for all six legs: CPG + trajectory + IK + Jacobian + servo goals.
//!
//! `cargo bench -p hexapod-core --bench tick`

#![allow(clippy::expect_used)] // benchmark harness: a failure should abort it

use criterion::{criterion_group, criterion_main, Criterion};
use hexapod_core::controller::{Command, Controller, TickOutput};
use hexapod_core::cpg::{CpgNetwork, CpgParams, Integrator};
use hexapod_core::gait::Gait;
use hexapod_core::kinematics::RobotGeometry;
use std::hint::black_box;

fn walking(gait: Gait) -> Command {
    Command {
        gait,
        step_size_m: [0.05; 6],
        step_height_m: [0.03; 6],
        direction_rad: 0.2,
        turn: 0.1,
        frequency_hz: 1.5,
        ..Command::default()
    }
}

fn bench_tick(c: &mut Criterion) {
    let mut group = c.benchmark_group("controller_tick");
    for (name, dt) in [
        ("1ms", 0.001),
        ("5ms", 0.005),
        ("10ms", 0.010),
        ("20ms", 0.020),
    ] {
        let mut ctl = Controller::paper().expect("paper controller");
        ctl.set_command(&walking(Gait::tripod())).expect("command");
        let mut out = TickOutput::default();
        group.bench_function(name, |b| {
            b.iter(|| {
                ctl.tick(black_box(dt), &mut out).expect("tick");
                black_box(&out);
            })
        });
    }
    let params = hexapod_core::controller::ControllerParams {
        cpg: CpgParams {
            integrator: Integrator::Euler,
            ..CpgParams::default()
        },
        ..Default::default()
    };
    let g = RobotGeometry::paper();
    let servos = hexapod_core::servo::ServoMap::for_geometry(&g);
    let mut ctl = Controller::new(g, servos, params).expect("euler controller");
    ctl.set_command(&walking(Gait::tripod())).expect("command");
    let mut out = TickOutput::default();
    group.bench_function("1ms_euler", |b| {
        b.iter(|| {
            ctl.tick(black_box(0.001), &mut out).expect("tick");
            black_box(&out);
        })
    });
    group.finish();
}

fn bench_parts(c: &mut Criterion) {
    let mut group = c.benchmark_group("parts");
    for (name, integrator) in [
        ("cpg_rk4_5ms", Integrator::Rk4),
        ("cpg_euler_5ms", Integrator::Euler),
    ] {
        let params = CpgParams {
            integrator,
            ..CpgParams::default()
        };
        let mut net = CpgNetwork::new(params, Gait::wave(), 1.5).expect("cpg");
        group.bench_function(name, |b| {
            b.iter(|| net.step(black_box(0.005)).expect("step"))
        });
    }
    let ctl = {
        let mut c = Controller::paper().expect("paper controller");
        c.set_command(&walking(Gait::tripod())).expect("command");
        c
    };
    let mut out = TickOutput::default();
    group.bench_function("trajectory_ik_jacobian_servo_6_legs", |b| {
        b.iter(|| {
            ctl.evaluate(&mut out);
            black_box(&out);
        })
    });
    let g = RobotGeometry::paper();
    let p = g.neutral_foot(1);
    group.bench_function("ik_one_leg", |b| {
        b.iter(|| black_box(g.inverse(1, black_box(&p))))
    });
    group.finish();
}

criterion_group!(benches, bench_tick, bench_parts);
criterion_main!(benches);
