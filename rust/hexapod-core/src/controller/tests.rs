use super::*;
use ax12::MAX_TICK;
use core::f64::consts::PI;
use proptest::prelude::*;

fn walking(step: f64, height: f64) -> Command {
    Command {
        gait: Gait::tripod(),
        step_size_m: [step; NUM_LEGS],
        step_height_m: [height; NUM_LEGS],
        direction_rad: 0.0,
        turn: 0.0,
        frequency_hz: 1.0,
        posture: Posture::default(),
    }
}

fn run(
    c: &mut Controller,
    seconds: f64,
    dt: f64,
    out: &mut TickOutput,
    mut f: impl FnMut(&TickOutput),
) {
    for _ in 0..(seconds / dt).round() as usize {
        c.tick(dt, out).unwrap();
        f(out);
    }
}

#[test]
fn standing_keeps_the_feet_at_their_neutral_points() {
    let mut c = Controller::paper().unwrap();
    let mut out = TickOutput::default();
    run(&mut c, 1.0, 0.02, &mut out, |o| {
        for leg in 0..NUM_LEGS {
            let n = c_neutral(leg);
            assert!((o.foot_positions_m[leg] - n).norm() < 1e-12);
            assert!(o.ik[leg].error_m == 0.0);
        }
        assert_eq!(o.clamp_count(), 0);
    });
    assert!((out.time_s - 1.0).abs() < 1e-12);
}

fn c_neutral(leg: usize) -> Vector3<f64> {
    RobotGeometry::paper().neutral_foot(leg)
}

/// Stride and lift per leg, measured from the foot targets over `seconds`.
fn measure(c: &mut Controller, seconds: f64) -> ([f64; 6], [f64; 6]) {
    let mut out = TickOutput::default();
    let mut lo = [f64::MAX; 6];
    let mut hi = [f64::MIN; 6];
    let mut lift = [0.0f64; 6];
    run(c, seconds, 0.005, &mut out, |o| {
        for leg in 0..6 {
            let d = o.foot_positions_m[leg] - c_neutral(leg);
            lo[leg] = lo[leg].min(d.x);
            hi[leg] = hi[leg].max(d.x);
            lift[leg] = lift[leg].max(d.z);
        }
    });
    let mut stride = [0.0; 6];
    for leg in 0..6 {
        stride[leg] = hi[leg] - lo[leg];
    }
    (stride, lift)
}

/// Step size and step height are independent: changing one online leaves the other's
/// measured value within 2 % (measured every cycle, through the transient).
#[test]
fn step_size_and_step_height_are_independent() {
    let mut c = Controller::paper().unwrap();
    c.set_command(&walking(0.05, 0.03)).unwrap();
    measure(&mut c, 6.0); // settle
    let (stride, lift) = measure(&mut c, 1.0);
    for leg in 0..6 {
        assert!((stride[leg] - 0.05).abs() < 0.001, "{stride:?}");
        assert!((lift[leg] - 0.03).abs() < 0.0006, "{lift:?}");
    }
    // Step size 50 → 20 mm: the height stays at 30 mm in every cycle.
    c.set_command(&walking(0.02, 0.03)).unwrap();
    for _ in 0..6 {
        let (_, lift) = measure(&mut c, 1.0);
        for l in lift {
            assert!((l - 0.03).abs() < 0.02 * 0.03, "{lift:?}");
        }
    }
    let (stride, _) = measure(&mut c, 1.0);
    for s in stride {
        assert!((s - 0.02).abs() < 0.02 * 0.02, "{stride:?}");
    }
    // Height 30 → 10 mm: the stride stays at 20 mm in every cycle.
    c.set_command(&walking(0.02, 0.01)).unwrap();
    for _ in 0..6 {
        let (stride, _) = measure(&mut c, 1.0);
        for s in stride {
            assert!((s - 0.02).abs() < 0.02 * 0.02, "{stride:?}");
        }
    }
    let (_, lift) = measure(&mut c, 1.0);
    for l in lift {
        assert!((l - 0.01).abs() < 0.02 * 0.01, "{lift:?}");
    }
}

#[test]
fn walking_forward_pushes_stance_feet_backwards() {
    let mut c = Controller::paper().unwrap();
    c.set_command(&walking(0.04, 0.02)).unwrap();
    let mut out = TickOutput::default();
    run(&mut c, 5.0, 0.01, &mut out, |_| {});
    run(&mut c, 2.0, 0.01, &mut out, |o| {
        for leg in 0..6 {
            let v = o.foot_velocities_m_s[leg];
            if o.swing[leg] {
                assert!(v.x >= -1e-5, "swing leg {leg} moves back: {v:?}");
            } else {
                // Tripod, 40 mm stride at 1 Hz, stance half the cycle: 80 mm/s backwards.
                assert!((v.x + 0.08).abs() < 1e-3, "stance leg {leg}: {v:?}");
                assert!(v.y.abs() < 1e-9 && v.z == 0.0);
                assert!((o.foot_positions_m[leg].z - c_neutral(leg).z).abs() < 1e-12);
            }
        }
        // Tripods alternate: {1,3,5} against {2,4,6}.
        assert_eq!(o.swing[0], o.swing[2]);
        assert_eq!(o.swing[2], o.swing[4]);
        assert_eq!(o.swing[1], o.swing[3]);
    });
}

#[test]
fn turning_on_the_spot_moves_stance_feet_around_the_centre() {
    let mut c = Controller::paper().unwrap();
    let cmd = Command {
        turn: 1.0,
        ..walking(0.03, 0.02)
    };
    c.set_command(&cmd).unwrap();
    let mut out = TickOutput::default();
    run(&mut c, 6.0, 0.01, &mut out, |_| {});
    run(&mut c, 1.0, 0.01, &mut out, |o| {
        for leg in 0..6 {
            if !o.swing[leg] {
                // A left turn: stance feet sweep clockwise around the body centre.
                let p = o.foot_positions_m[leg];
                let v = o.foot_velocities_m_s[leg];
                let yaw_rate = (p.x * v.y - p.y * v.x) / (p.x * p.x + p.y * p.y);
                assert!(yaw_rate < 0.0, "leg {leg}: {yaw_rate}");
            }
        }
    });
    for h in c.headings() {
        assert!((h.angle() - h.target()).abs() < 1e-3);
    }
}

#[test]
fn rejected_commands_change_nothing() {
    let mut c = Controller::paper().unwrap();
    c.set_command(&walking(0.04, 0.02)).unwrap();
    let mut out = TickOutput::default();
    run(&mut c, 0.7, 0.02, &mut out, |_| {});
    let twin = c.clone();
    let bad = [
        (
            Command {
                step_size_m: [0.04, 0.04, 0.09, 0.04, 0.04, 0.04],
                ..walking(0.04, 0.02)
            },
            "command.step_size_m[2] = 0.09 is out of range: allowed 0 ..= 0.08",
        ),
        (
            Command {
                step_height_m: [f64::NAN; 6],
                ..walking(0.04, 0.02)
            },
            "command.step_height_m[0] = NaN is out of range: allowed 0 ..= 0.06",
        ),
        (
            Command {
                direction_rad: f64::INFINITY,
                ..walking(0.04, 0.02)
            },
            "command.direction_rad = inf is not finite",
        ),
        (
            Command {
                direction_rad: 5000.0,
                ..walking(0.04, 0.02)
            },
            "command.direction_rad = 5000 is out of range: allowed -1000 ..= 1000",
        ),
        (
            Command {
                turn: 1.5,
                ..walking(0.04, 0.02)
            },
            "command.turn = 1.5 is out of range: allowed -1 ..= 1",
        ),
        (
            Command {
                frequency_hz: 0.0,
                ..walking(0.04, 0.02)
            },
            "command.frequency_hz = 0 is out of range: allowed 0.1 ..= 3",
        ),
        (
            Command {
                gait: Gait::wave(),
                frequency_hz: -1.0,
                ..walking(0.04, 0.02)
            },
            "command.frequency_hz = -1",
        ),
    ];
    for (cmd, msg) in bad {
        let e = c.set_command(&cmd).unwrap_err();
        assert!(e.to_string().starts_with(msg), "{e}");
    }
    assert!(c.tick(f64::NAN, &mut out).is_err());
    assert!(c.tick(-0.01, &mut out).is_err());
    // The controller is exactly its twin: same command, same future.
    assert_eq!(c.command(), twin.command());
    let mut twin = twin;
    let (mut a, mut b) = (TickOutput::default(), TickOutput::default());
    for _ in 0..100 {
        c.tick(0.02, &mut a).unwrap();
        twin.tick(0.02, &mut b).unwrap();
        assert_eq!(a, b);
    }
}

/// Largest foot displacement in one tick [m] over `seconds`.
fn largest_tick_move(c: &mut Controller, seconds: f64, dt: f64) -> f64 {
    let mut out = TickOutput::default();
    c.evaluate(&mut out);
    let mut prev = out;
    let mut worst: f64 = 0.0;
    run(c, seconds, dt, &mut out, |o| {
        for leg in 0..6 {
            worst = worst.max((o.foot_positions_m[leg] - prev.foot_positions_m[leg]).norm());
        }
        prev = *o;
    });
    worst
}

/// Through every gait change the feet move no faster than in the faster of the two gaits'
/// steady states with the phase rate at its ceiling 3πν (1.5 × the nominal 2πν): no jumps.
#[test]
fn gait_changes_through_the_controller_are_smooth() {
    let kinds = crate::gait::GaitKind::BUILT_IN;
    let start = |kind| {
        let mut c = Controller::paper().unwrap();
        c.set_command(&Command {
            gait: Gait::built_in(kind).unwrap(),
            ..walking(0.05, 0.03)
        })
        .unwrap();
        largest_tick_move(&mut c, 5.0, 0.01);
        c
    };
    let steady: Vec<f64> = kinds
        .iter()
        .map(|k| largest_tick_move(&mut start(*k), 2.0, 0.01))
        .collect();
    for (a, from) in kinds.iter().enumerate() {
        for (b, to) in kinds.iter().enumerate() {
            if a == b {
                continue;
            }
            let mut c = start(*from);
            c.set_command(&Command {
                gait: Gait::built_in(*to).unwrap(),
                ..walking(0.05, 0.03)
            })
            .unwrap();
            let during = largest_tick_move(&mut c, 3.0, 0.01);
            let bound = 1.5 * steady[a].max(steady[b]);
            assert!(during <= bound, "{from:?} -> {to:?}: {during} vs {bound}");
            assert!(c.cpg().max_phase_error() < 0.05);
        }
    }
}

fn any_command() -> impl Strategy<Value = Command> {
    (
        0usize..4,
        prop::array::uniform6(0.0f64..=0.08),
        prop::array::uniform6(0.0f64..=0.06),
        -10.0f64..10.0,
        -1.0f64..=1.0,
        0.1f64..=3.0,
    )
        .prop_map(|(g, s, h, d, t, f)| Command {
            gait: Gait::built_in(crate::gait::GaitKind::BUILT_IN[g]).unwrap(),
            step_size_m: s,
            step_height_m: h,
            direction_rad: d,
            turn: t,
            frequency_hz: f,
            posture: Posture::default(),
        })
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 64, ..ProptestConfig::default() })]

    /// Any sequence of valid commands at any tick rate: every output finite, every servo goal
    /// inside its joint's limits and a moving speed that is never 0.
    #[test]
    fn outputs_stay_finite_and_inside_the_servo_limits(
        cmds in prop::collection::vec(any_command(), 1..6),
        dt in 0.001f64..0.1,
    ) {
        let mut c = Controller::paper().unwrap();
        let servos = c.servos().clone();
        let mut out = TickOutput::default();
        for cmd in &cmds {
            c.set_command(cmd).unwrap();
            for _ in 0..(1.0 / dt) as usize {
                c.tick(dt, &mut out).unwrap();
                for leg in 0..6 {
                    prop_assert!(out.foot_positions_m[leg].iter().all(|x| x.is_finite()));
                    prop_assert!(out.joint_velocities_rad_s[leg].iter().all(|x| x.is_finite()));
                }
                for (k, g) in out.servo_goals.iter().enumerate() {
                    let j = &servos.joints[k];
                    let lo = servos.encode(k, j.limits_rad[0], 1.0).0.position;
                    let hi = servos.encode(k, j.limits_rad[1], 1.0).0.position;
                    prop_assert!(g.position >= lo.min(hi) && g.position <= lo.max(hi) && g.position <= MAX_TICK);
                    prop_assert!(g.speed >= 1 && g.speed <= 1023);
                }
            }
        }
    }
}

#[test]
fn custom_gaits_walk_too() {
    // A "ripple"-like gait from a phase vector: three groups, ψ from M.
    let g = Gait::from_phases(
        [
            0.0,
            2.0 * PI / 3.0,
            4.0 * PI / 3.0,
            0.0,
            2.0 * PI / 3.0,
            4.0 * PI / 3.0,
        ],
        None,
    )
    .unwrap();
    let mut c = Controller::paper().unwrap();
    c.set_command(&Command {
        gait: g,
        ..walking(0.04, 0.02)
    })
    .unwrap();
    let mut out = TickOutput::default();
    run(&mut c, 5.0, 0.02, &mut out, |_| {});
    assert!(c.cpg().max_phase_error() < 0.05);
    assert_eq!(c.cpg().gait().name(), "custom");
}

fn any_f64() -> impl Strategy<Value = f64> {
    prop_oneof![
        Just(f64::NAN),
        Just(f64::INFINITY),
        Just(f64::NEG_INFINITY),
        Just(-0.0),
        -1e6f64..1e6,
        -0.1f64..0.1,
        0.0f64..5.0,
    ]
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 256, ..ProptestConfig::default() })]

    /// Any command, valid or not: no panic; a rejection leaves the controller's future exactly
    /// as it was, and an acceptance means every value was inside its range.
    #[test]
    fn arbitrary_commands_never_panic_or_corrupt(
        s in prop::array::uniform6(any_f64()),
        h in prop::array::uniform6(any_f64()),
        d in any_f64(),
        t in any_f64(),
        f in any_f64(),
        dt in any_f64(),
    ) {
        let mut c = Controller::paper().unwrap();
        c.set_command(&walking(0.04, 0.02)).unwrap();
        let mut out = TickOutput::default();
        c.tick(0.02, &mut out).unwrap();
        let twin = c.clone();
        let cmd = Command { gait: Gait::rice(), step_size_m: s, step_height_m: h, direction_rad: d, turn: t, frequency_hz: f, posture: Default::default() };
        match c.set_command(&cmd) {
            Ok(()) => {
                prop_assert!(s.iter().all(|x| (0.0..=0.08).contains(x)));
                prop_assert!(h.iter().all(|x| (0.0..=0.06).contains(x)));
                prop_assert!(d.is_finite() && (-1.0..=1.0).contains(&t) && (0.1..=3.0).contains(&f));
            }
            Err(_) => {
                let (mut a, mut b) = (TickOutput::default(), TickOutput::default());
                let mut twin = twin;
                c.tick(0.02, &mut a).unwrap();
                twin.tick(0.02, &mut b).unwrap();
                prop_assert_eq!(a, b);
            }
        }
        let before = c.clone();
        if c.tick(dt, &mut out).is_err() {
            prop_assert!(!(1e-6..=1.0).contains(&dt));
            prop_assert_eq!(c.cpg().phase(), before.cpg().phase());
        }
    }

    /// Any text as a geometry file: an error or a valid geometry, never a panic.
    #[test]
    fn arbitrary_toml_never_panics(text in "\\PC{0,200}") {
        if let Ok(g) = RobotGeometry::from_toml_str(&text) {
            prop_assert!(g.validate().is_ok());
        }
    }

    /// Numbers in the right fields but any values: an error or a valid geometry. A valid
    /// geometry walks, or refuses the walk with the posture out of its reach (a geometry
    /// whose neutral stance it cannot reach: femur 0.168 m, tibia 0.097 m, body 0.049 m
    /// high reaches foot_radial_m in 0.003 ..= 0.05 only), never a panic or a non-finite
    /// angle.
    #[test]
    fn arbitrary_geometry_values_never_panic(l in any_f64(), m in any_f64(), b in any_f64()) {
        let text = format!("femur_m = {l:?}\ntibia_m = {m:?}\nbody_height_m = {b:?}\n")
            .replace("NaN", "nan");
        if let Ok(g) = RobotGeometry::from_toml_str(&text) {
            let mut c = Controller::new(g.clone(), ServoMap::for_geometry(&g), ControllerParams::default()).unwrap();
            let mut out = TickOutput::default();
            match c.set_command(&walking(0.04, 0.02)) {
                Ok(()) => {
                    c.tick(0.02, &mut out).unwrap();
                    prop_assert!(out.joint_angles_rad.iter().flatten().all(|x| x.is_finite()));
                }
                Err(e) => prop_assert!(
                    matches!(&e, Error::OutOfReach { field, .. } if field.starts_with("command.posture")),
                    "{e}"
                ),
            }
        }
    }
}

#[test]
fn a_stop_lowers_the_lift_smoothly_to_the_stance() {
    // Eq. (21)'s ratio alone would keep lifting by the old height while a and c decay, then
    // drop the feet at once; the blend below `height_blend_amplitude_m` fades the lift.
    let mut c = Controller::paper().unwrap();
    let walk = Command {
        gait: Gait::wave(),
        step_size_m: [0.05; 6],
        step_height_m: [0.03; 6],
        ..Command::default()
    };
    c.set_command(&walk).unwrap();
    let mut o = TickOutput::default();
    let mut walking_jump: f64 = 0.0;
    let mut prev = o.foot_positions_m;
    for k in 0..600 {
        c.tick(0.005, &mut o).unwrap();
        for leg in 0..6 {
            if k >= 400 {
                walking_jump = walking_jump.max((o.foot_positions_m[leg].z - prev[leg].z).abs());
            }
        }
        prev = o.foot_positions_m;
    }
    c.set_command(&Command {
        step_size_m: [0.0; 6],
        step_height_m: [0.0; 6],
        ..walk
    })
    .unwrap();
    let mut last = o.foot_positions_m;
    let mut biggest_jump: f64 = 0.0;
    let mut lift_late: f64 = 0.0;
    for k in 0..1200 {
        c.tick(0.005, &mut o).unwrap();
        for leg in 0..6 {
            biggest_jump = biggest_jump.max((o.foot_positions_m[leg].z - last[leg].z).abs());
            if k >= 800 {
                let z0 = c.geometry().neutral_foot(leg).z;
                lift_late = lift_late.max(o.foot_positions_m[leg].z - z0);
            }
        }
        last = o.foot_positions_m;
    }
    // The feet never move faster vertically than while walking (a drop would be ~30 mm).
    assert!(
        biggest_jump <= walking_jump * 1.01,
        "jump {biggest_jump} vs walking {walking_jump}"
    );
    assert!(
        lift_late < 1e-3,
        "still lifting {lift_late} m 4 s after the stop"
    );
}

/// One command that changes the gait and the frequency together ramps ψ over one period of
/// the new frequency.
#[test]
fn a_gait_and_frequency_change_ramps_psi_over_the_new_period() {
    let mut c = Controller::paper().unwrap();
    let mut cmd = walking(0.04, 0.02);
    cmd.gait = Gait::wave();
    c.set_command(&cmd).unwrap();
    let mut out = TickOutput::default();
    run(&mut c, 3.0, 0.005, &mut out, |_| {});
    cmd.gait = Gait::tripod();
    cmd.frequency_hz = 2.5;
    c.set_command(&cmd).unwrap();
    // One period of 2.5 Hz is 0.4 s: ψ is half-way at 0.2 s and at the tripod's 0 at 0.4 s.
    run(&mut c, 0.2, 0.005, &mut out, |_| {});
    assert!(
        (c.cpg().psi()[0] - PI / 6.0).abs() < 1e-9,
        "{}",
        c.cpg().psi()[0]
    );
    run(&mut c, 0.2, 0.005, &mut out, |_| {});
    assert!(c.cpg().psi()[0].abs() < 1e-9, "{}", c.cpg().psi()[0]);
}
