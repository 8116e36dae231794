//! The ground truth's thermal model on the bus: Present Temperature follows the winding,
//! the Temperature Limit raises the overheating alarm and turns the torque off, and the
//! servo cools again with its torque off.

use super::*;
use crate::truth::{ThermalParams, TruthError, TruthParams};
use dynamixel::control_table;
use dynamixel::protocol;
use dynamixel::StatusError;
use hexapod_core::kinematics::RobotGeometry;

fn bus() -> Emulator {
    let ids: Vec<u8> = (1..=18).collect();
    Emulator::with_truth(
        &ids,
        Faults::default(),
        TruthParams::default(),
        RobotGeometry::paper(),
    )
}

fn run(e: &mut Emulator, seconds: f64) {
    for _ in 0..(seconds / 0.01).round() as usize {
        e.advance(0.01);
    }
}

fn temperature(e: &Emulator, id: u8) -> u16 {
    e.servo(id)
        .map(|s| s.get(&control_table::PRESENT_TEMPERATURE))
        .unwrap_or(0)
}

#[test]
fn the_model_settles_at_the_copper_loss_over_the_thermal_resistance() {
    let p = ThermalParams::default();
    p.validate().unwrap();
    assert!((p.time_constant_s() - 300.0).abs() < 1e-9);
    let mut t = crate::truth::Thermal::<1>::new(p);
    // 0.5 A through 8 Ω: 2 W, 50 °C over the ambient at the end; 63 % of it after one
    // time constant.
    for _ in 0..3000 {
        t.step(0, 0.1, 0.5, 8.0);
    }
    assert!(
        (t.temperature_c(0) - (25.0 + 50.0 * 0.632)).abs() < 0.3,
        "{}",
        t.temperature_c(0)
    );
    for _ in 0..30_000 {
        t.step(0, 0.1, 0.5, 8.0);
    }
    assert!((t.temperature_c(0) - 75.0).abs() < 0.01);
    // No current: it cools back towards the ambient; the peak stays.
    for _ in 0..30_000 {
        t.step(0, 0.1, 0.0, 8.0);
    }
    assert!((t.temperature_c(0) - 25.0).abs() < 0.01);
    assert!((t.peak_c(0) - 75.0).abs() < 0.01);
}

#[test]
fn bad_thermal_parameters_name_the_field_and_change_nothing() {
    let mut e = bus();
    let bad = ThermalParams {
        heat_capacity_j_per_c: 0.0,
        ..ThermalParams::default()
    };
    let err = e.set_thermal(Some(bad)).unwrap_err();
    assert_eq!(
        err.to_string(),
        "truth: thermal.heat_capacity_j_per_c = 0 is out of range: allowed 0.1 ..= 1000"
    );
    assert!(e.truth().and_then(|t| t.thermal()).is_none());
    assert_eq!(temperature(&e, 2), 32, "the register's default, untouched");
    // A time scale that would make the time constant shorter than the integration allows.
    let fast = ThermalParams {
        time_scale: 1e5,
        ..ThermalParams::default()
    };
    let err = e.set_thermal(Some(fast)).unwrap_err().to_string();
    assert!(err.contains("thermal.time_scale = 100000"), "{err}");
    let mut plain = Emulator::new(&[1], Faults::default());
    assert_eq!(
        plain.set_thermal(Some(ThermalParams::default())),
        Err(TruthError::NoTruth)
    );
}

#[test]
fn a_loaded_servo_heats_to_its_limit_shuts_down_and_cools() {
    let mut e = bus();
    e.set_thermal(Some(ThermalParams {
        heat_scale: 500.0,
        time_scale: 20.0,
        ..ThermalParams::default()
    }))
    .unwrap();
    assert_eq!(temperature(&e, 2), 25, "the ambient from the start");
    // Servo 2 (a femur) holds its leg level against gravity; servo 1 (a coxa, no
    // gravity load) holds still.
    for id in [1u8, 2] {
        e.receive(&protocol::write(id, 24, &[1]).unwrap());
    }
    let mut shut_down_at = None;
    for i in 0..3000 {
        run(&mut e, 0.01);
        let s = e.servo(2).unwrap();
        if s.get(&control_table::TORQUE_ENABLE) == 0 {
            shut_down_at = Some(i);
            break;
        }
    }
    assert!(
        shut_down_at.is_some(),
        "never shut down: {} °C",
        temperature(&e, 2)
    );
    let s = e.servo(2).unwrap();
    // At its limit, not past it by much: the alarm comes within one step of 10 ms.
    let limit = s.get(&control_table::TEMPERATURE_LIMIT);
    assert!(
        (limit..=limit + 2).contains(&temperature(&e, 2)),
        "{}",
        temperature(&e, 2)
    );
    assert_ne!(s.error_bits() & StatusError::OVERHEATING, 0);
    assert_eq!(e.overheats(), 1);
    assert!(temperature(&e, 1) < 40, "{}", temperature(&e, 1));
    // Its torque off, it cools; the alarm clears below the limit.
    run(&mut e, 20.0);
    let s = e.servo(2).unwrap();
    assert!(temperature(&e, 2) < 60, "{}", temperature(&e, 2));
    assert_eq!(s.error_bits() & StatusError::OVERHEATING, 0);
    assert_eq!(e.overheats(), 1);
}
