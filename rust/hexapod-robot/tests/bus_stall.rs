//! Bus stalls (rust/hexapod-robot/src/runtime/stall.rs) on the emulated bus: every servo
//! falls silent for a number of SYNC_WRITEs (`Faults::stall`), and the runtime freezes the
//! gait, holds the goals and goes on once the bus answers within `bus_stall_grace_s`, or
//! ends with `Error::BusStall` after it. One silent servo stays a servo fault. The stalls
//! come at SYNC_WRITE counts and the walks end after a number of cycles.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)] // test code

mod common;

use common::{events, read_log, temp_path, Bus, Cycles};
use hexapod_emulator::emulator::{BusStall, Faults, ServoMute};
use hexapod_robot::config::RobotConfig;
use hexapod_robot::log::TelemetryLog;
use hexapod_robot::runtime::{Outcome, Runtime};
use hexapod_robot::{Error, FaultKind};
use serde_json::Value;
use std::sync::atomic::AtomicBool;
use std::sync::Mutex;

/// One walk at a time (a 2-core machine).
static ONE_AT_A_TIME: Mutex<()> = Mutex::new(());

/// The stall begins after this many SYNC_WRITEs (6 s of walking at 50 Hz).
const STALL_AFTER_SYNCS: u64 = 300;

fn walk(
    name: &str,
    faults: Faults,
    grace_s: f64,
    cycles: u64,
) -> (Result<Outcome, Error>, Vec<Value>) {
    let _one = ONE_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner());
    let bus = Bus::start(faults);
    let path = temp_path(&format!("bus_stall_{name}.jsonl"));
    let cfg = RobotConfig {
        bus_stall_grace_s: grace_s,
        ..common::robot_config()
    };
    let log = TelemetryLog::create(&path).unwrap();
    let mut rt = Runtime::open(cfg, Some(&bus.path), Some(log)).unwrap();
    let stop = AtomicBool::new(false);
    rt.start(&stop).unwrap();
    let mut src = Cycles {
        end: cycles,
        sent: false,
    };
    let outcome = rt.run(&mut src, &stop);
    drop(rt);
    drop(bus);
    (outcome, read_log(&path))
}

fn stall(syncs: u64) -> Faults {
    Faults {
        stall: Some(BusStall {
            after_syncs: STALL_AFTER_SYNCS,
            syncs,
        }),
        ..Faults::default()
    }
}

/// The walking cycles' lines.
fn walk_cycles(lines: &[Value]) -> Vec<&Value> {
    lines
        .iter()
        .filter(|l| l["type"] == "cycle" && l["phase"] == "walk")
        .collect()
}

#[test]
fn a_stall_within_the_grace_freezes_the_gait_holds_the_goals_and_the_walk_goes_on() {
    // 150 SYNC_WRITEs: 3 s at 50 Hz, within the default 5 s grace; the test gives 20 s, so
    // that a loaded machine's slower cycles do not make it a different test.
    let (outcome, lines) = walk("resumed", stall(150), 20.0, 800);
    assert!(matches!(outcome, Ok(Outcome::Stopped)), "{outcome:?}");
    let ev = events(&lines);
    assert!(ev.iter().all(|(_, what, _)| what != "fault"), "{ev:?}");
    let stalls: Vec<&(f64, String, String)> = ev
        .iter()
        .filter(|(_, what, _)| what == "bus stall")
        .collect();
    assert_eq!(stalls.len(), 2, "{ev:?}");
    assert!(
        stalls[0].2.starts_with("every servo stopped answering"),
        "{stalls:?}"
    );
    assert!(
        stalls[1].2.starts_with("the bus answers again after"),
        "{stalls:?}"
    );
    let lasted_s = stalls[1].0 - stalls[0].0;
    assert!(lasted_s > 2.0 && lasted_s < 20.0, "{lasted_s}");
    // While stalled, every cycle sent the same goals and the CPG did not move.
    let cycles = walk_cycles(&lines);
    let during: Vec<&&Value> = cycles
        .iter()
        .filter(|c| {
            let t = c["t"].as_f64().unwrap();
            t > stalls[0].0 && t < stalls[1].0
        })
        .collect();
    assert!(during.len() > 50, "{}", during.len());
    for c in &during {
        assert_eq!(c["goals"], during[0]["goals"]);
        assert_eq!(c["cpg_phase"], during[0]["cpg_phase"]);
    }
    // Afterwards the walk went on: the CPG moves again, to the source's end.
    let after: Vec<&&Value> = cycles
        .iter()
        .filter(|c| c["t"].as_f64().unwrap() > stalls[1].0)
        .collect();
    assert!(after.len() > 100, "{}", after.len());
    assert_ne!(after.last().unwrap()["cpg_phase"], during[0]["cpg_phase"]);
    assert!(ev
        .iter()
        .any(|(_, what, d)| what == "stop" && d.contains("source ended")));
}

#[test]
fn a_stall_past_the_grace_ends_the_run_as_a_bus_stall() {
    let (outcome, lines) = walk("ended", stall(1_000_000), 1.0, 3000);
    let Err(Error::BusStall { seconds, grace_s }) = outcome else {
        panic!("not a bus stall: {outcome:?}")
    };
    assert_eq!(grace_s, 1.0);
    assert!(seconds > 1.0 && seconds < 2.0, "{seconds}");
    let ev = events(&lines);
    let what: Vec<&str> = ev.iter().map(|e| e.1.as_str()).collect();
    let n = what.len();
    assert_eq!(&what[n - 3..], ["bus stall", "fault", "stop"], "{ev:?}");
    assert!(
        ev[n - 2].2.contains("longer than bus_stall_grace_s = 1 s"),
        "{ev:?}"
    );
    assert_eq!(lines.last().unwrap()["type"], "summary");
    // The run ended long before the source would have.
    assert!(walk_cycles(&lines).len() < 1000);
}

#[test]
fn one_silent_servo_is_still_a_servo_fault() {
    // Servo 8 falls silent 100 cycles into the walk.
    let faults = Faults {
        mute: Some(ServoMute {
            id: 8,
            after_syncs: 100,
        }),
        ..Faults::default()
    };
    let (outcome, lines) = walk("one", faults, 5.0, 1500);
    let Ok(Outcome::Fault(f)) = &outcome else {
        panic!("no fault: {outcome:?}")
    };
    assert_eq!(f.id, 8);
    assert!(matches!(f.kind, FaultKind::NoReply { .. }), "{f}");
    let ev = events(&lines);
    assert!(ev.iter().all(|(_, what, _)| what != "bus stall"), "{ev:?}");
}
