use super::*;
use ax12::RAD_PER_TICK;
use hexapod_core::kinematics::RobotGeometry;
use hexapod_core::NUM_JOINTS;

fn drive(goal: u16, speed: u16) -> Drive {
    Drive {
        torque_on: true,
        goal,
        moving_speed: speed,
        torque_limit: 1023,
        margin: [1, 1],
        slope: [32, 32],
        punch: 32,
        limits: [0, 1023],
    }
}

fn run(bus: &mut TruthBus, d: &[Option<Drive>; NUM_JOINTS], seconds: f64) {
    let n = (seconds / 0.001).round() as usize;
    for _ in 0..n {
        bus.advance(0.001, d);
    }
}

#[test]
fn defaults_are_valid_and_bad_values_name_the_field() {
    TruthParams::default().validate().unwrap();
    let e = TruthParams::from_toml_str("backlash_rad = 0.2").unwrap_err();
    assert_eq!(
        e.to_string(),
        "truth: backlash_rad = 0.2 is out of range: allowed 0 ..= 0.05"
    );
    let e = TruthParams::from_toml_str("backlash = 0.01").unwrap_err();
    assert!(e.to_string().contains("unknown field `backlash`"), "{e}");
    let e = TruthParams::from_toml_str("static_nm = 0.01\ncoulomb_nm = 0.02").unwrap_err();
    assert!(e.to_string().contains("static_nm = 0.01"), "{e}");
    let mut offsets = [0.0; NUM_JOINTS];
    offsets[4] = 0.7;
    let text = format!("mounting_offsets_rad = {offsets:?}");
    let e = TruthParams::from_toml_str(&text).unwrap_err();
    assert!(
        e.to_string().contains("mounting_offsets_rad[4] = 0.7"),
        "{e}"
    );
    let e = TruthParams::from_toml_str("signs = [1.0]").unwrap_err();
    assert!(matches!(e, TruthError::Parse(_)), "{e}");
}

#[test]
fn the_servo_reaches_its_goal_at_the_voltage_dependent_speed_and_holds_within_the_margin() {
    let geometry = RobotGeometry::paper();
    let mut speeds = Vec::new();
    for volts in [12.0, 9.0] {
        let p = TruthParams {
            supply_voltage_v: volts,
            encoder_noise_ticks: 0.0,
            ..TruthParams::default()
        };
        let mut bus = TruthBus::new(p, geometry.clone());
        // Coxa of leg 0 (no gravity): full speed from 312 to 712 ticks.
        let mut d = [None; NUM_JOINTS];
        d[0] = Some(drive(312, 0));
        run(&mut bus, &d, 1.0);
        d[0] = Some(drive(712, 0));
        // After the rotor has spun up (its time constant is the reflected inertia over
        // the back-EMF slope, about 27 ms), the speed over 50 ms.
        run(&mut bus, &d, 0.12);
        let start = bus.servo_angle(0);
        run(&mut bus, &d, 0.05);
        speeds.push((bus.servo_angle(0) - start) / 0.05);
        run(&mut bus, &d, 1.5);
        let r = bus.reading(0, 712);
        assert!(r.position.abs_diff(712) <= 3, "{volts} V: {r:?}");
    }
    // Free running at 12 V near the no-load speed (59 rpm = 6.18 rad/s less friction
    // and the load of accelerating), and slower in proportion at 9 V.
    assert!((4.5..6.2).contains(&speeds[0]), "{speeds:?}");
    let ratio = speeds[1] / speeds[0];
    assert!((0.68..0.82).contains(&ratio), "{speeds:?}");
}

#[test]
fn gravity_loads_the_femur_and_the_moving_speed_bounds_the_profile() {
    let geometry = RobotGeometry::paper();
    let p = TruthParams {
        encoder_noise_ticks: 0.0,
        ..TruthParams::default()
    };
    let mut bus = TruthBus::new(p, geometry);
    let mut d = [None; NUM_JOINTS];
    // The femur level (joint angle 0) holds with a drive against gravity: the load
    // register points up (counter-clockwise for sign +1).
    d[1] = Some(drive(512, 100));
    d[2] = Some(drive(512, 100));
    run(&mut bus, &d, 1.0);
    let r = bus.reading(1, 512);
    assert!(r.load > 0 && r.load < 0x400, "{r:?}");
    // Sagging: below the goal by the margin and the drive the load needs.
    assert!((508..=512).contains(&r.position), "{r:?}");
    // 100 units = 1.162 rad/s = 227 ticks/s: 0.5 s moves about 114 ticks.
    d[1] = Some(drive(712, 100));
    run(&mut bus, &d, 0.5);
    let moved = bus.reading(1, 712).position as f64 - 512.0;
    assert!((100.0..=122.0).contains(&moved), "{moved}");
}

#[test]
fn a_jammed_servo_does_not_move_and_the_hand_holds_a_servo_without_torque() {
    let p = TruthParams {
        jammed_ids: vec![3],
        mounting_offsets_rad: core::array::from_fn(|k| 0.01 * k as f64),
        encoder_noise_ticks: 0.0,
        ..TruthParams::default()
    };
    let mut bus = TruthBus::new(p, RobotGeometry::paper());
    let mut d = [Some(drive(700, 0)); NUM_JOINTS];
    run(&mut bus, &d, 0.5);
    assert_eq!(bus.reading(2, 700).position, 512);
    assert!(bus.reading(0, 700).position > 690);
    for x in d.iter_mut() {
        *x = Some(Drive {
            torque_on: false,
            ..drive(512, 0)
        });
    }
    bus.set_hand(Hand::Hold([0.0, 0.0, -0.5]));
    run(&mut bus, &d, 0.01);
    // Joint 4 (LM femur) held at joint angle 0: servo angle = its offset 0.04 rad.
    assert!((bus.servo_angle(4) - 0.04).abs() < 1e-12);
    assert_eq!(
        bus.reading(4, 512).position,
        (512.0 + 0.04 / RAD_PER_TICK).round() as u16
    );
    assert!((bus.joint_angle(5) + 0.5).abs() < 1e-12);
}

/// The core's electrical power of a servo is the ground truth's DC motor's `V d I`, wherever
/// the supply gives power (the core counts none back): from the output torque the drive
/// gives at that speed (`ax12::electrical_power_w`) and from the drive itself
/// (`ax12::electrical_power_of_drive_w`, what the simulation's engine computes).
#[test]
fn the_cores_electrical_power_is_the_truth_motors() {
    let p = TruthParams::default();
    let (stall, emf) = (p.stall_torque_at_supply_nm(), p.back_emf_nm_s_rad());
    let mut compared = 0;
    for i in -10..=10 {
        let d = f64::from(i) / 10.0;
        for j in -12..=12 {
            let w = f64::from(j) * p.no_load_speed_rad_s / 10.0;
            let torque = stall * d - emf * w;
            let truth = p.electrical_power_w(d, w);
            let core = ax12::electrical_power_w(torque, w);
            // The simulation's form: from the drive (its actuator's torque), not the output.
            let sim = ax12::electrical_power_of_drive_w(stall * d, w);
            assert!(
                (sim - truth.max(0.0)).abs() < 1e-9,
                "d {d}, w {w}: {sim} against {truth}"
            );
            assert!(
                (core - truth.max(0.0)).abs() < 1e-9,
                "d {d}, w {w}: {core} against {truth}"
            );
            compared += usize::from(truth > 0.0);
        }
    }
    assert!(compared > 200, "{compared}");
    // At stall, 18 W at 12 V.
    assert!((p.electrical_power_w(1.0, 0.0) - 18.0).abs() < 1e-9);
}
