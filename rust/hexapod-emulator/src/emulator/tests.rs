use super::*;
use dynamixel::control_table;
use dynamixel::parser::Parser;
use dynamixel::protocol::{self, BROADCAST_ID};
use dynamixel::StatusError;

fn one(e: &mut Emulator, packet: Vec<u8>) -> Option<Reply> {
    let mut ev = e.receive(&packet);
    assert_eq!(ev.len(), 1);
    ev.remove(0).reply
}

fn status(r: Option<Reply>) -> (u8, u8, Vec<u8>) {
    let r = r.expect("a reply");
    let mut p = Parser::new();
    p.push(&r.bytes);
    let f = p.next_frame().expect("a valid status packet");
    (f.id, f.code, f.params)
}

#[test]
fn ping_read_write_and_defaults() {
    let mut e = Emulator::new(&[1, 2], Faults::default());
    let r = one(&mut e, protocol::ping(2).unwrap());
    assert_eq!(r.as_ref().map(|r| r.delay_us), Some(500)); // return delay 250 × 2 µs
    assert_eq!(status(r), (2, 0, vec![]));
    assert_eq!(
        status(one(&mut e, protocol::read(1, 0, 3).unwrap())),
        (1, 0, vec![12, 0, 24])
    );
    assert_eq!(one(&mut e, protocol::ping(9).unwrap()), None);
    // Write goal + speed, torque on, move.
    assert_eq!(
        status(one(&mut e, protocol::write(1, 24, &[1]).unwrap())).1,
        0
    );
    assert_eq!(
        status(one(
            &mut e,
            protocol::write(1, 30, &[0x00, 0x03, 0x64, 0x00]).unwrap()
        ))
        .1,
        0
    );
    for _ in 0..100 {
        e.advance(0.01);
    }
    // 100 units = 227 ticks/s: 1 s from 512 reaches 739.
    let pos = e.servo(1).unwrap().get(&control_table::PRESENT_POSITION);
    assert!((pos as i32 - 739).abs() <= 1, "{pos}");
    assert_eq!(e.servo(1).unwrap().get(&control_table::MOVING), 1);
    // Out of range and read-only writes: range error, nothing written.
    assert_eq!(
        status(one(&mut e, protocol::write(1, 30, &[0x00, 0x04]).unwrap())).1,
        StatusError::RANGE
    );
    assert_eq!(
        status(one(&mut e, protocol::write(1, 36, &[0, 0]).unwrap())).1,
        StatusError::RANGE
    );
    assert_eq!(e.servo(1).unwrap().get(&control_table::GOAL_POSITION), 768);
    // Unknown instruction.
    let mut bad = Vec::new();
    protocol::encode_into(&mut bad, 1, 0x42, &[]).unwrap();
    assert_eq!(status(one(&mut e, bad)).1, StatusError::INSTRUCTION);
}

#[test]
fn sync_write_broadcast_reg_write_action_and_reset() {
    let mut e = Emulator::new(&[1, 2, 3], Faults::default());
    let s = protocol::sync_write(30, 2, &[(1, &[0x10, 0x01]), (3, &[0x20, 0x02])]).unwrap();
    assert_eq!(one(&mut e, s), None);
    assert_eq!(
        e.servo(1).unwrap().get(&control_table::GOAL_POSITION),
        0x110
    );
    assert_eq!(e.servo(2).unwrap().get(&control_table::GOAL_POSITION), 512);
    assert_eq!(
        e.servo(3).unwrap().get(&control_table::GOAL_POSITION),
        0x220
    );
    assert_eq!(
        one(&mut e, protocol::write(BROADCAST_ID, 25, &[1]).unwrap()),
        None
    );
    assert!(e
        .ids()
        .iter()
        .all(|id| e.servo(*id).unwrap().get(&control_table::LED) == 1));
    assert_eq!(
        status(one(&mut e, protocol::reg_write(2, 30, &[0, 1]).unwrap())).1,
        0
    );
    assert_eq!(e.servo(2).unwrap().get(&control_table::REGISTERED), 1);
    assert_eq!(e.servo(2).unwrap().get(&control_table::GOAL_POSITION), 512);
    assert_eq!(one(&mut e, protocol::action(BROADCAST_ID).unwrap()), None);
    assert_eq!(e.servo(2).unwrap().get(&control_table::GOAL_POSITION), 256);
    // ACTION without REG_WRITE: instruction error.
    assert_eq!(
        status(one(&mut e, protocol::action(2).unwrap())).1,
        StatusError::INSTRUCTION
    );
    // RESET: factory defaults, id 1.
    assert_eq!(
        status(one(&mut e, protocol::write(3, 5, &[0]).unwrap())).1,
        0
    );
    let r = one(&mut e, protocol::reset(3).unwrap());
    assert_eq!(status(r).0, 3);
    assert_eq!(e.ids(), vec![1, 2]);
    assert_eq!(
        e.servo(1).unwrap().get(&control_table::RETURN_DELAY_TIME),
        250
    );
}

#[test]
fn status_return_level_and_corrupt_packets() {
    let mut e = Emulator::new(&[1], Faults::default());
    // Level 1: the write that sets it is already not answered; READ still is.
    assert_eq!(one(&mut e, protocol::write(1, 16, &[1]).unwrap()), None);
    assert_eq!(one(&mut e, protocol::write(1, 25, &[1]).unwrap()), None);
    assert_eq!(
        status(one(&mut e, protocol::read(1, 25, 1).unwrap())).2,
        vec![1]
    );
    // Level 0: only PING.
    assert_eq!(one(&mut e, protocol::write(1, 16, &[0]).unwrap()), None);
    assert_eq!(one(&mut e, protocol::read(1, 25, 1).unwrap()), None);
    assert!(one(&mut e, protocol::ping(1).unwrap()).is_some());
    let mut p = protocol::ping(1).unwrap();
    *p.last_mut().unwrap() ^= 1;
    assert!(e.receive(&p).is_empty());
}

#[test]
fn faults() {
    let mut e = Emulator::new(
        &[1, 2],
        Faults {
            overload_id: Some(2),
            supply_voltage: Some(5.5),
            ..Faults::default()
        },
    );
    for id in [1, 2] {
        assert_eq!(
            status(one(&mut e, protocol::write(id, 24, &[1]).unwrap())).1,
            StatusError::INPUT_VOLTAGE
        );
    }
    e.advance(0.01);
    let s2 = e.servo(2).unwrap();
    assert_eq!(
        s2.get(&control_table::TORQUE_ENABLE),
        0,
        "alarm shutdown turns torque off"
    );
    assert_eq!(s2.get(&control_table::TORQUE_LIMIT), 0);
    assert_eq!(s2.get(&control_table::PRESENT_VOLTAGE), 55);
    let (_, err, _) = status(one(&mut e, protocol::ping(2).unwrap()));
    assert_eq!(err, StatusError::OVERLOAD | StatusError::INPUT_VOLTAGE);
    assert_eq!(e.servo(1).unwrap().get(&control_table::TORQUE_ENABLE), 1);
    // Writing the torque limit revives it.
    one(&mut e, protocol::write(2, 34, &[0xFF, 0x03]).unwrap());
    assert_eq!(e.servo(2).unwrap().error_bits() & StatusError::OVERLOAD, 0);

    let mut e = Emulator::new(
        &[1],
        Faults {
            drop_fraction: 0.5,
            corrupt_fraction: 0.2,
            seed: 7,
            ..Faults::default()
        },
    );
    let (mut none, mut bad, mut good) = (0, 0, 0);
    for _ in 0..1000 {
        match one(&mut e, protocol::ping(1).unwrap()) {
            None => none += 1,
            Some(r) => {
                let mut p = Parser::new();
                p.push(&r.bytes);
                if p.next_frame().is_some() {
                    good += 1
                } else {
                    bad += 1
                }
            }
        }
    }
    assert!((400..600).contains(&none), "{none}");
    assert!((50..160).contains(&bad), "{bad}");
    assert_eq!(none + bad + good, 1000);
    let mut e = Emulator::new(
        &[1],
        Faults {
            silent: true,
            ..Faults::default()
        },
    );
    assert_eq!(one(&mut e, protocol::ping(1).unwrap()), None);
}

#[test]
fn a_hot_servo_shuts_down_and_a_muted_one_falls_silent() {
    let mut e = Emulator::new(
        &[1, 2],
        Faults {
            hot: Some(HotServo {
                id: 2,
                celsius: 75.0,
                after_syncs: 0,
            }),
            mute: Some(ServoMute {
                id: 1,
                after_syncs: 2,
            }),
            ..Faults::default()
        },
    );
    one(&mut e, protocol::write(2, 24, &[1]).unwrap());
    e.advance(0.01);
    let s2 = e.servo(2).unwrap();
    assert_eq!(s2.get(&control_table::PRESENT_TEMPERATURE), 75);
    assert_eq!(
        s2.get(&control_table::TORQUE_ENABLE),
        0,
        "overheating shutdown"
    );
    assert_eq!(
        e.servo(1).unwrap().get(&control_table::PRESENT_TEMPERATURE),
        32
    );
    let (_, err, _) = status(one(&mut e, protocol::ping(2).unwrap()));
    assert_eq!(err, StatusError::OVERHEATING);
    // Below the limit (raised to 80 °C) the alarm clears.
    one(&mut e, protocol::write(2, 11, &[80]).unwrap());
    e.advance(0.01);
    assert_eq!(e.servo(2).unwrap().error_bits(), 0);
    // Servo 1 answers until the bus has carried two SYNC_WRITEs, however much time has
    // passed, then never again; servo 2 still does.
    e.advance(10.0);
    sync_goals(&mut e, &[1, 2], 600);
    assert!(one(&mut e, protocol::ping(1).unwrap()).is_some());
    sync_goals(&mut e, &[1, 2], 600);
    assert_eq!(one(&mut e, protocol::ping(1).unwrap()), None);
    assert!(one(&mut e, protocol::ping(2).unwrap()).is_some());
    // It still takes what is sent: the second SYNC_WRITE's goal.
    assert_eq!(e.servo(1).unwrap().get(&control_table::GOAL_POSITION), 600);
}

#[test]
fn a_write_of_the_id_rekeys_at_once_and_colliding_ids_garble_their_replies() {
    let mut e = Emulator::new(&[1, 2, 3], Faults::default());
    // WRITE ID 3 → 5: the status of that write still comes as 3, then 5 answers, 3 not.
    assert_eq!(
        status(one(&mut e, protocol::write(3, 3, &[5]).unwrap())),
        (3, 0, vec![])
    );
    assert_eq!(e.ids(), vec![1, 2, 5]);
    assert_eq!(status(one(&mut e, protocol::ping(5).unwrap())).0, 5);
    assert_eq!(one(&mut e, protocol::ping(3).unwrap()), None);
    // RESET gives servo 5 the factory id 1, which servo 1 has: two servos, one id.
    one(&mut e, protocol::reset(5).unwrap());
    assert_eq!(e.ids(), vec![1, 2]);
    assert_eq!(e.count(1), 2);
    // Both answer a PING at once: the reply is garbled, not one servo's.
    let r = one(&mut e, protocol::ping(1).unwrap()).unwrap();
    let mut p = Parser::new();
    p.push(&r.bytes);
    assert!(p.next_frame().is_none(), "{:02x?}", r.bytes);
    // Both execute what is sent to id 1.
    one(&mut e, protocol::write(1, 25, &[1]).unwrap());
    assert!(e
        .servos
        .iter()
        .filter(|s| s.id() == 1)
        .all(|s| s.get(&control_table::LED) == 1));
    // Giving them different ids is impossible by id (both take it), as on a real bus.
    one(&mut e, protocol::write(1, 3, &[7]).unwrap());
    assert_eq!(e.count(7), 2);
}

/// One SYNC_WRITE of goal position and speed to every servo of `ids`.
fn sync_goals(e: &mut Emulator, ids: &[u8], goal: u16) {
    let data = [goal.to_le_bytes()[0], goal.to_le_bytes()[1], 100, 0];
    let entries: Vec<(u8, &[u8])> = ids.iter().map(|id| (*id, &data[..])).collect();
    assert_eq!(one(e, protocol::sync_write(30, 4, &entries).unwrap()), None);
}

#[test]
fn a_reset_at_its_sync_write_turns_the_torque_off_and_keeps_the_eeprom() {
    let mut e = Emulator::new(
        &[1, 2],
        Faults {
            resets: vec![ServoReset {
                id: 2,
                after_syncs: 3,
            }],
            ..Faults::default()
        },
    );
    // EEPROM and RAM settings the reset must keep or restore.
    one(&mut e, protocol::write(2, 5, &[10]).unwrap()); // return delay 20 µs
    one(&mut e, protocol::write(2, 6, &[100, 0]).unwrap()); // CW angle limit 100
    one(&mut e, protocol::write(2, 14, &[0x00, 0x02]).unwrap()); // Max Torque 512
    one(&mut e, protocol::write(2, 26, &[4, 4, 64, 64]).unwrap()); // compliance
    one(&mut e, protocol::write(2, 34, &[0xFF, 0x03]).unwrap()); // torque limit 1023
    one(&mut e, protocol::write(2, 24, &[1]).unwrap());
    one(&mut e, protocol::write(1, 24, &[1]).unwrap());
    for n in 1..=2 {
        sync_goals(&mut e, &[1, 2], 600);
        e.advance(0.05);
        assert_eq!(e.sync_writes(), n);
        assert!(e.resets().is_empty());
    }
    sync_goals(&mut e, &[1, 2], 600);
    let s = e.servo(2).unwrap();
    let present = s.get(&control_table::PRESENT_POSITION);
    assert!(present > 512, "it had moved: {present}");
    assert_eq!(s.get(&control_table::TORQUE_ENABLE), 0);
    assert_eq!(s.get(&control_table::GOAL_POSITION), present);
    assert_eq!(s.get(&control_table::MOVING_SPEED), 0);
    assert_eq!(s.get(&control_table::CW_COMPLIANCE_MARGIN), 1);
    assert_eq!(s.get(&control_table::CW_COMPLIANCE_SLOPE), 32);
    assert_eq!(s.get(&control_table::TORQUE_LIMIT), 512, "from Max Torque");
    assert_eq!(s.get(&control_table::RETURN_DELAY_TIME), 10);
    assert_eq!(s.get(&control_table::CW_ANGLE_LIMIT), 100);
    assert_eq!(s.id(), 2);
    assert_eq!(e.servo(1).unwrap().get(&control_table::TORQUE_ENABLE), 1);
    let r = &e.resets()[0];
    assert_eq!((r.id, r.cause, r.at_syncs), (2, ResetCause::Reset, 3));
    assert_eq!(r.off_read_at_syncs, None);
    // A goal before anyone read its torque, one after, a goal write, the torque on.
    sync_goals(&mut e, &[1, 2], 610);
    assert_eq!(
        status(one(&mut e, protocol::read(2, 24, 1).unwrap())).2,
        vec![0]
    );
    sync_goals(&mut e, &[1, 2], 620);
    one(&mut e, protocol::write(2, 30, &[0x20, 0x02]).unwrap());
    one(&mut e, protocol::write(2, 24, &[1]).unwrap());
    sync_goals(&mut e, &[1, 2], 630);
    let r = &e.resets()[0];
    assert_eq!(r.off_read_at_syncs, Some(4));
    assert_eq!(r.torque_on_at_syncs, Some(5));
    assert_eq!((r.sync_goals, r.sync_goals_after_off_read), (2, 1));
    assert_eq!(r.last_sync_goal_at_syncs, Some(5));
    let present = e.servo(2).unwrap().get(&control_table::PRESENT_POSITION);
    assert_eq!(r.goal_writes_after_off_read, vec![(0x220, present)]);
    assert!(!r.open());
}

#[test]
fn a_brownout_dips_the_supply_then_resets_every_servo() {
    let mut e = Emulator::new(
        &[1, 2],
        Faults {
            brownout: Some(BrownOut {
                volts: 5.0,
                after_syncs: 1,
                syncs: 2,
            }),
            ..Faults::default()
        },
    );
    for id in [1, 2] {
        one(&mut e, protocol::write(id, 24, &[1]).unwrap());
    }
    sync_goals(&mut e, &[1, 2], 600);
    // In the dip: 5.0 V, under the 6.0 V minimum, in every status; the torque still on.
    let (_, err, data) = status(one(&mut e, protocol::read(1, 42, 1).unwrap()));
    assert_eq!((err, data), (StatusError::INPUT_VOLTAGE, vec![50]));
    e.advance(0.01);
    assert_eq!(e.servo(2).unwrap().get(&control_table::TORQUE_ENABLE), 1);
    sync_goals(&mut e, &[1, 2], 600);
    assert!(e.resets().is_empty());
    sync_goals(&mut e, &[1, 2], 600);
    // Back to 12 V, every servo reset.
    let (_, err, data) = status(one(&mut e, protocol::read(2, 42, 1).unwrap()));
    assert_eq!((err, data), (0, vec![120]));
    assert_eq!(e.resets().len(), 2);
    for (r, id) in e.resets().iter().zip([1, 2]) {
        assert_eq!((r.id, r.cause, r.at_syncs), (id, ResetCause::BrownOut, 3));
        assert_eq!(e.servo(id).unwrap().get(&control_table::TORQUE_ENABLE), 0);
    }
}

#[test]
fn an_id_reset_gives_id_1_and_two_servos_answering_it_garble_their_replies() {
    let mut e = Emulator::new(
        &[1, 2, 3],
        Faults {
            id_resets: vec![ServoReset {
                id: 3,
                after_syncs: 0,
            }],
            ..Faults::default()
        },
    );
    assert_eq!(e.ids(), vec![1, 2]);
    assert_eq!(e.count(1), 2);
    let r = &e.resets()[0];
    assert_eq!((r.id, r.cause, r.at_syncs), (3, ResetCause::IdReset, 0));
    assert_eq!(one(&mut e, protocol::ping(3).unwrap()), None);
    let garbled = one(&mut e, protocol::read(1, 24, 1).unwrap()).unwrap();
    let mut p = Parser::new();
    p.push(&garbled.bytes);
    assert!(p.next_frame().is_none());
    // A collided read is no reading of the reset servo's torque.
    assert_eq!(e.resets()[0].off_read_at_syncs, None);
    // Servo 1's goals reach the reset servo too.
    sync_goals(&mut e, &[1, 2], 700);
    assert_eq!(e.resets()[0].sync_goals, 1);
    assert_eq!(e.resets()[0].last_sync_goal_at_syncs, Some(1));
}

#[test]
fn a_stalled_bus_answers_nothing_for_its_sync_writes_then_answers_again() {
    let mut e = Emulator::new(
        &[1, 2],
        Faults {
            stall: Some(BusStall {
                after_syncs: 1,
                syncs: 2,
            }),
            ..Faults::default()
        },
    );
    let sync = |e: &mut Emulator| {
        let goal = protocol::word(600);
        e.receive(&protocol::sync_write(30, 2, &[(1, &goal[..]), (2, &goal[..])]).unwrap());
    };
    assert!(one(&mut e, protocol::ping(1).unwrap()).is_some());
    sync(&mut e);
    assert_eq!(one(&mut e, protocol::ping(1).unwrap()), None);
    assert_eq!(one(&mut e, protocol::read(2, 30, 2).unwrap()), None);
    sync(&mut e);
    assert_eq!(one(&mut e, protocol::ping(2).unwrap()), None);
    sync(&mut e);
    // Back, and the goals sent during the stall were taken.
    assert_eq!(
        status(one(&mut e, protocol::read(2, 30, 2).unwrap())).2,
        protocol::word(600).to_vec()
    );
}
