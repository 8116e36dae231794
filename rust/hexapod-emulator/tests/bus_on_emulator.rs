//! The bus driver against the emulated bus over a real pseudo-terminal.

#![allow(clippy::unwrap_used, clippy::expect_used)] // test code

use dynamixel::bus::{Bus, BusConfig, Probe};
use dynamixel::control_table;
use dynamixel::Error;
use hexapod_emulator::emulator::{Emulator, Faults, ServoReset};
use hexapod_emulator::pty::{serve, Pty};
use std::io::Write;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

struct Running {
    path: String,
    stop: Arc<AtomicBool>,
    thread: Option<JoinHandle<Vec<u8>>>,
}

impl Drop for Running {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

/// Starts an emulator thread; the thread returns its JSON-lines record.
fn start(ids: &[u8], faults: Faults) -> Running {
    let mut pty = Pty::open().unwrap();
    let path = pty.path.clone();
    let stop = Arc::new(AtomicBool::new(false));
    let s = stop.clone();
    let ids = ids.to_vec();
    let thread = std::thread::spawn(move || {
        // Move the whole pair in: the slave side must stay open while the emulator runs.
        let pty = &mut pty;
        let mut emu = Emulator::new(&ids, faults);
        let mut rec = Vec::new();
        serve(&mut emu, &mut pty.master, &s, Some(&mut rec)).unwrap();
        rec
    });
    Running {
        path,
        stop,
        thread: Some(thread),
    }
}

fn bus(path: &str) -> Bus {
    Bus::open(
        path,
        BusConfig {
            latency_us: 50_000,
            ..BusConfig::default()
        },
    )
    .unwrap()
}

#[test]
fn ping_read_write_move_and_sync_write() {
    let emu = start(&(1..=18).collect::<Vec<u8>>(), Faults::default());
    let mut b = bus(&emu.path);
    for id in 1..=18 {
        b.ping(id).unwrap();
        assert_eq!(
            b.read_register(id, &control_table::MODEL_NUMBER).unwrap(),
            12
        );
    }
    assert!(matches!(
        b.ping(19),
        Err(Error::Timeout {
            id: 19,
            attempts: 3,
            ..
        })
    ));
    b.write_register(4, &control_table::TORQUE_ENABLE, 1)
        .unwrap();
    b.write_register(4, &control_table::MOVING_SPEED, 200)
        .unwrap();
    b.write_register(4, &control_table::GOAL_POSITION, 700)
        .unwrap();
    std::thread::sleep(std::time::Duration::from_millis(600));
    let pos = b
        .read_register(4, &control_table::PRESENT_POSITION)
        .unwrap();
    // 200 units = 454.6 ticks/s: 188 ticks take ~0.41 s.
    assert_eq!(pos, 700);
    // One SYNC_WRITE for all 18 (no reply), then read back.
    b.write_register(0xFE, &control_table::TORQUE_ENABLE, 1)
        .unwrap();
    let goals: Vec<(u8, u16, u16)> = (1..=18)
        .map(|id| (id, 300 + u16::from(id) * 10, 0))
        .collect();
    b.sync_write_goals(&goals).unwrap();
    for id in [1u8, 9, 18] {
        assert_eq!(
            b.read_register(id, &control_table::GOAL_POSITION).unwrap(),
            300 + u16::from(id) * 10
        );
    }
    // Out of range: rejected before any byte is sent.
    let e = b
        .write_register(2, &control_table::GOAL_POSITION, 2000)
        .unwrap_err();
    assert_eq!(
        e.to_string(),
        "servo 2: Goal Position = 2000 is out of range: allowed 0 ..= 1023"
    );
    let e = b
        .sync_write_goals(&[(1, 512, 0), (2, 512, 5000)])
        .unwrap_err();
    assert!(e.to_string().starts_with("servo 2: Moving Speed = 5000"));
    drop(b);
    let mut emu = emu;
    emu.stop.store(true, Ordering::Relaxed);
    let rec = String::from_utf8(emu.thread.take().unwrap().join().unwrap()).unwrap();
    assert!(
        !rec.contains("\"bytes\":\"ff ff 02 05 03 1e d0 07"),
        "the rejected write reached the bus"
    );
    assert!(rec.lines().count() > 80);
    assert!(rec
        .lines()
        .all(|l| l.starts_with('{') && l.contains("\"dir\"")));
}

#[test]
fn status_return_level_and_retries() {
    let emu = start(
        &[1, 2],
        Faults {
            drop_fraction: 0.3,
            seed: 3,
            ..Faults::default()
        },
    );
    let mut b = bus(&emu.path);
    b.config();
    let mut ok = 0;
    for _ in 0..40 {
        if b.read_register(1, &control_table::PRESENT_VOLTAGE).is_ok() {
            ok += 1;
        }
    }
    // 30 % dropped, 3 attempts: a read fails with probability 2.7 %.
    assert!(ok >= 35, "{ok}");
    assert!(b.missed_replies > 0);
    let emu2 = start(&[1], Faults::default());
    let mut b = bus(&emu2.path);
    b.write_register(1, &control_table::STATUS_RETURN_LEVEL, 1)
        .unwrap_or(()); // its own reply is not sent
    b.set_status_return_level(1);
    b.write_register(1, &control_table::LED, 1).unwrap(); // no reply expected, none waited for
    assert_eq!(b.read_register(1, &control_table::LED).unwrap(), 1);
    drop(emu);
}

#[test]
fn silent_bus_times_out_and_corrupt_replies_are_retried() {
    let emu = start(
        &[1],
        Faults {
            silent: true,
            ..Faults::default()
        },
    );
    let mut b = Bus::open(
        &emu.path,
        BusConfig {
            latency_us: 2_000,
            retries: 1,
            ..BusConfig::default()
        },
    )
    .unwrap();
    let e = b.ping(1).unwrap_err();
    assert!(e.to_string().contains("no reply"), "{e}");
    let emu = start(
        &[1],
        Faults {
            corrupt_fraction: 0.3,
            seed: 11,
            ..Faults::default()
        },
    );
    let mut b = bus(&emu.path);
    // 30 % corrupt, 3 attempts: a ping fails with probability 2.7 %.
    let ok = (0..30).filter(|_| b.ping(1).is_ok()).count();
    assert!(ok >= 26, "{ok}");
    assert!(b.missed_replies > 0);
}

#[test]
fn overload_is_reported_with_the_servo_and_reason() {
    let emu = start(
        &[1, 5],
        Faults {
            overload_id: Some(5),
            ..Faults::default()
        },
    );
    let mut b = bus(&emu.path);
    b.write_register(5, &control_table::TORQUE_ENABLE, 1)
        .unwrap();
    std::thread::sleep(std::time::Duration::from_millis(50));
    let e = b.ping(5).unwrap_err();
    assert_eq!(e.to_string(), "servo 5 reported: overload");
    assert_eq!(
        b.ping_status(5).unwrap().error.0,
        dynamixel::StatusError::OVERLOAD
    );
    b.ping(1).unwrap();
}

#[test]
fn a_read_with_a_deadline_ends_there_and_skips_the_retries_that_do_not_fit() {
    let emu = start(
        &[1],
        Faults {
            silent: true,
            ..Faults::default()
        },
    );
    let config = BusConfig {
        latency_us: 2_000,
        retries: 3,
        ..BusConfig::default()
    };
    let mut b = Bus::open(&emu.path, config).unwrap();
    let timeout = Duration::from_micros(config.reply_timeout_us(8, 12));
    // Without a deadline: 4 attempts, each its timeout and the wait for a late reply.
    let t = Instant::now();
    assert!(b.read_status(1, 36, 6).is_err());
    assert!(t.elapsed() >= 8 * timeout, "{:?}", t.elapsed());
    // With one: the first attempt is cut at the deadline, no retry starts after it.
    let t = Instant::now();
    let deadline = t + timeout.mul_f64(1.5);
    match b.read_status_until(1, 36, 6, deadline) {
        Err(Error::Timeout { attempts: 1, .. }) => {}
        other => panic!("{other:?}"),
    }
    // The only overshoot is the port's read timeout (and the scheduler's wake-up): printed,
    // not asserted, since a loaded machine's wake-ups stretch it; no retry started is the
    // test (`attempts: 1` above).
    let over = Instant::now().saturating_duration_since(deadline);
    println!(
        "{}",
        serde_json::json!({"deadline_overshoot_us": over.as_micros() as u64})
    );
}

#[test]
fn the_emulator_outlives_a_client_that_does_not_read_its_replies() {
    let emu = start(&[1], Faults::default());
    let mut raw = serialport::new(&emu.path, 1_000_000)
        .timeout(Duration::from_millis(50))
        .open()
        .unwrap();
    let ping = dynamixel::protocol::ping(1).unwrap();
    // 3 s of requests whose replies nobody reads: the pseudo-terminal's buffer fills.
    let until = Instant::now() + Duration::from_secs(3);
    while Instant::now() < until {
        for _ in 0..50 {
            let _ = raw.write_all(&ping);
        }
        std::thread::sleep(Duration::from_millis(5));
    }
    assert!(
        !emu.thread.as_ref().unwrap().is_finished(),
        "the emulator stopped"
    );
    drop(raw);
    let mut b = bus(&emu.path);
    b.ping(1).unwrap();
}

#[test]
fn a_probe_tells_two_servos_on_one_id_from_one_servo_and_from_none() {
    // Servo 3 reset to id 1: servos 1 and 3 both answer id 1.
    let emu = start(
        &[1, 2, 3],
        Faults {
            id_resets: vec![ServoReset {
                id: 3,
                after_syncs: 0,
            }],
            ..Faults::default()
        },
    );
    let mut b = bus(&emu.path);
    assert_eq!(b.probe(1, 3).unwrap(), Probe::Collision);
    assert!(matches!(b.probe(2, 3).unwrap(), Probe::Answers(s) if s.id == 2));
    assert_eq!(b.probe(3, 2).unwrap(), Probe::Silent);
    assert_eq!(b.probe(1, 0).unwrap(), Probe::Silent);
    // A plain ping to id 1 sees only a missing reply.
    assert!(matches!(b.ping(1), Err(Error::Timeout { id: 1, .. })));
    // Randomly corrupt replies are not a collision: some reply of three comes clean.
    let emu = start(
        &[1],
        Faults {
            corrupt_fraction: 0.3,
            seed: 5,
            ..Faults::default()
        },
    );
    let mut b = bus(&emu.path);
    let collisions = (0..30)
        .filter(|_| b.probe(1, 3).unwrap() == Probe::Collision)
        .count();
    // 0.3³ = 2.7 % of probes: at most a few of 30.
    assert!(collisions <= 3, "{collisions}");
}
