//! Servo resets on the emulated bus (rust/hexapod-robot/src/runtime/resets.rs): a single
//! reset, a brown-out and an ID reset to 1, each found within its bound in cycles, then
//! re-initialised (`on_servo_reset = "reinit"`) or ending the walk (`"stop"`), logged, and
//! no goal sent to a reset servo between its finding and its re-initialisation, counted on
//! the emulator's side (`Emulator::resets`). The faults come at SYNC_WRITE counts and the
//! walks end after a number of cycles: nothing here waits on the clock.
//!
//! The bound: a reset is found within `RESET_DETECT_CYCLES` = 18 cycles, the cycle of the
//! reset included (0.36 s at the default 50 Hz, inside the 0.5 s = 25 cycles asked), plus one
//! cycle for every watch read in between that was not made or not answered (a loaded
//! machine); the log shows those (a cycle without reads, or whose first read was missed).

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)] // test code

mod common;

use ax12::RAD_PER_TICK;
use common::{read_log, temp_path, Bus, Cycles};
use dynamixel::control_table;
use hexapod_emulator::emulator::{BrownOut, Emulator, Faults, ResetCause, ResetRecord, ServoReset};
use hexapod_robot::config::{ResetAction, RobotConfig};
use hexapod_robot::log::TelemetryLog;
use hexapod_robot::runtime::resets::RESET_DETECT_CYCLES;
use hexapod_robot::runtime::{Outcome, Runtime};
use hexapod_robot::{Error, FaultKind};
use serde_json::Value;
use std::sync::atomic::AtomicBool;
use std::sync::Mutex;

/// One walk at a time: the walks are timed by the loop, and several at once on a 2-core
/// machine skip more watch reads (which the bound allows, but the test would prove less).
static ONE_AT_A_TIME: Mutex<()> = Mutex::new(());

/// A minute at the default loop rate.
const MINUTE_CYCLES: u64 = 3000;

/// A walk that ran: its outcome, its log, the emulator after it.
struct Walk {
    outcome: Outcome,
    lines: Vec<Value>,
    emu: Emulator,
    cfg: RobotConfig,
}

/// Servos 1–18 with `faults`; start, then walk `cycles` cycles at the default 50 Hz.
fn walk(name: &str, faults: Faults, action: ResetAction, cycles: u64) -> Walk {
    let _one = ONE_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner());
    let bus = Bus::start(faults);
    let path = temp_path(&format!("servo_resets_{name}.jsonl"));
    let cfg = RobotConfig {
        on_servo_reset: action,
        ..common::robot_config()
    };
    let log = TelemetryLog::create(&path).unwrap();
    let mut rt = Runtime::open(cfg.clone(), Some(&bus.path), Some(log)).unwrap();
    let stop = AtomicBool::new(false);
    rt.start(&stop).unwrap();
    let mut src = Cycles {
        end: cycles,
        sent: false,
    };
    let outcome = rt.run(&mut src, &stop).unwrap();
    drop(rt);
    let emu = bus.finish();
    Walk {
        outcome,
        lines: read_log(&path),
        emu,
        cfg,
    }
}

impl Walk {
    fn cycles(&self) -> Vec<&Value> {
        self.lines.iter().filter(|l| l["type"] == "cycle").collect()
    }

    /// SYNC_WRITEs before the loop's first: the start's pose moves, a `pose` line each.
    fn pose_syncs(&self) -> u64 {
        self.cycles()
            .iter()
            .filter(|c| c["phase"] == "pose")
            .count() as u64
    }

    /// The loop cycle that sent SYNC_WRITE number `n` (counted from 1).
    fn cycle_of_sync(&self, n: u64) -> u64 {
        n - self.pose_syncs()
    }

    /// The loop cycle line `i`.
    fn cycle(&self, i: u64) -> &Value {
        self.cycles()
            .into_iter()
            .find(|c| c["phase"] != "pose" && c["i"] == i)
            .unwrap_or_else(|| panic!("no cycle {i}"))
    }

    /// Cycles `from ..= to` whose watch read (the first of the cycle) was not made or not
    /// answered.
    fn watch_misses(&self, from: u64, to: u64) -> u64 {
        (from..=to)
            .filter(|i| {
                let reads = self.cycle(*i)["reads"].as_array().unwrap();
                reads.first().is_none_or(|r| r["missed"] == true)
            })
            .count() as u64
    }

    /// Every event with the loop cycle whose line it follows: (cycle, what, detail).
    fn events(&self) -> Vec<(u64, String, String)> {
        let mut i = 0;
        let mut out = Vec::new();
        for l in &self.lines {
            if l["type"] == "cycle" && l["phase"] != "pose" {
                i = l["i"].as_u64().unwrap();
            }
            if l["type"] == "event" {
                let s = |k: &str| l[k].as_str().unwrap().to_string();
                out.push((i, s("what"), s("detail")));
            }
        }
        out
    }

    /// Events `what` about servo `id` logged after cycle line `i`.
    fn events_at(&self, i: u64, what: &str, id: u8) -> usize {
        let servo = format!("servo {id} (");
        self.events()
            .iter()
            .filter(|(c, w, d)| *c == i && w == what && d.starts_with(&servo))
            .count()
    }

    fn count(&self, what: &str) -> usize {
        self.events().iter().filter(|(_, w, _)| w == what).count()
    }

    /// The cycle that found reset `r` (its torque read off), checked against the bound and
    /// against the log's `reset` event, which follows that cycle's line.
    fn found(&self, r: &ResetRecord) -> u64 {
        let off = r
            .off_read_at_syncs
            .unwrap_or_else(|| panic!("servo {}: its torque was never read off", r.id));
        let (from, to) = (self.cycle_of_sync(r.at_syncs), self.cycle_of_sync(off));
        let cycles = to - from + 1;
        let misses = self.watch_misses(from, to);
        eprintln!(
            "servo {} reset in cycle {from}, found in cycle {to}: {cycles} cycles, {misses} \
             watch reads missed",
            r.id
        );
        assert!(
            cycles <= RESET_DETECT_CYCLES + misses,
            "servo {}: {cycles} cycles > {RESET_DETECT_CYCLES} + {misses}",
            r.id
        );
        assert_eq!(self.events_at(to, "reset", r.id), 1, "servo {}", r.id);
        to
    }

    /// A re-initialised reset: in the cycle that found it, before the next SYNC_WRITE, with
    /// its goal at its present position, and the goal after it one ramp step from there.
    fn reinitialised(&self, r: &ResetRecord, found: u64) {
        assert_eq!(r.torque_on_at_syncs, r.off_read_at_syncs, "servo {}", r.id);
        assert_eq!(r.sync_goals_after_off_read, 0, "servo {}", r.id);
        // One goal write, or the same one again: a write whose status reply is late on a
        // loaded machine is retried, which is the driver's design, not a second goal.
        let writes = &r.goal_writes_after_off_read;
        assert!(!writes.is_empty(), "servo {}: no goal written", r.id);
        let (goal, present) = writes[0];
        assert!(
            writes.iter().all(|w| *w == (goal, present)),
            "servo {}: different goals written before its torque was on: {writes:?}",
            r.id
        );
        assert_eq!(
            goal, present,
            "servo {}: its goal is its present position",
            r.id
        );
        assert_eq!(
            self.events_at(found, "recovered", r.id),
            1,
            "servo {}",
            r.id
        );
        let k = usize::from(r.id - 1);
        let next = self.cycle(found + 1)["goals"][k][0].as_u64().unwrap();
        let step = self.cfg.pose_speed_rad_s * self.cfg.period_s() / RAD_PER_TICK;
        assert!(
            (next as f64 - f64::from(goal)).abs() <= step.ceil() + 1.0,
            "servo {}: goal {goal}, then {next}: a jump",
            r.id
        );
        assert!(self.cycle(found + 1).get("held").is_none());
    }

    /// A reset left limp: no goal after the cycle that found it, to the end of the run, and
    /// its joint named as held in every cycle after it.
    fn left_limp(&self, r: &ResetRecord, found: u64) {
        assert_eq!(r.torque_on_at_syncs, None, "servo {}", r.id);
        assert_eq!(r.sync_goals_after_off_read, 0, "servo {}", r.id);
        assert!(r.goal_writes_after_off_read.is_empty(), "servo {}", r.id);
        let k = u64::from(r.id - 1);
        let after: Vec<&Value> = self
            .cycles()
            .into_iter()
            .filter(|c| c["phase"] != "pose" && c["i"].as_u64().unwrap() > found)
            .collect();
        assert!(!after.is_empty(), "the settle ran");
        for c in after {
            let held = c["held"].as_array().expect("held joints");
            assert!(held.iter().any(|j| j.as_u64() == Some(k)), "{c}");
        }
    }
}

#[test]
fn the_bound_is_inside_half_a_second_at_the_default_loop_rate() {
    let cfg = RobotConfig::default();
    assert_eq!(RESET_DETECT_CYCLES, 18);
    assert_eq!((0.5 / cfg.period_s()).round() as u64, 25);
    assert!(RESET_DETECT_CYCLES as f64 * cfg.period_s() <= 0.5);
}

#[test]
fn resets_on_a_minute_walk_are_found_within_the_bound_and_reinitialised() {
    let at = |id, after_syncs| ServoReset { id, after_syncs };
    // Eight resets: servo 8 twice, servos 11 and 5 at the same SYNC_WRITE.
    let resets = vec![
        at(8, 300),
        at(3, 700),
        at(14, 1100),
        at(1, 1500),
        at(18, 1900),
        at(11, 2300),
        at(5, 2300),
        at(8, 2700),
    ];
    let faults = Faults {
        resets: resets.clone(),
        ..Faults::default()
    };
    let w = walk("minute", faults, ResetAction::Reinit, MINUTE_CYCLES);
    assert_eq!(w.outcome, Outcome::Stopped);
    let last = w.cycles().last().unwrap()["i"].as_u64().unwrap();
    assert!(last >= MINUTE_CYCLES, "{last}");
    let records = w.emu.resets();
    assert_eq!(records.len(), resets.len());
    for (r, want) in records.iter().zip(&resets) {
        assert_eq!((r.id, r.cause), (want.id, ResetCause::Reset));
        let found = w.found(r);
        w.reinitialised(r, found);
    }
    assert_eq!(w.count("reset"), resets.len(), "{:?}", w.events());
    assert_eq!(w.count("recovered"), resets.len());
    assert_eq!(w.count("fault"), 0, "{:?}", w.events());
    // The re-initialised servos walk on: torque on at the end.
    for id in 1..=18 {
        let s = w.emu.servo(id).unwrap();
        assert_eq!(s.get(&control_table::TORQUE_ENABLE), 1, "servo {id}");
    }
}

#[test]
fn a_reset_with_on_servo_reset_stop_ends_the_walk_and_the_servo_gets_no_goal() {
    let faults = Faults {
        resets: vec![ServoReset {
            id: 8,
            after_syncs: 100,
        }],
        ..Faults::default()
    };
    let w = walk("stop", faults, ResetAction::Stop, 600);
    let Outcome::Fault(f) = &w.outcome else {
        panic!("{:?}", w.outcome)
    };
    assert_eq!((f.id, f.joint, f.kind), (8, 7, FaultKind::Reset));
    let r = &w.emu.resets()[0];
    let found = w.found(r);
    w.left_limp(r, found);
    assert_eq!(w.events_at(found, "fault", 8), 1, "{:?}", w.events());
    let stop = w.events().last().unwrap().clone();
    assert_eq!(stop.1, "stop");
    assert!(stop.2.contains("servos [8] got no goal"), "{stop:?}");
    assert_eq!(w.cycles().last().unwrap()["phase"], "settle");
    assert_eq!(w.count("recovered"), 0);
}

/// The dip: 5 V, under the servos' 6 V minimum, from the 100th SYNC_WRITE for 5.
fn brownout() -> Faults {
    Faults {
        brownout: Some(BrownOut {
            volts: 5.0,
            after_syncs: 100,
            syncs: 5,
        }),
        ..Faults::default()
    }
}

/// The voltage fault of the dip, found before the resets.
fn voltage_fault_in_the_dip(w: &Walk) {
    let Outcome::Fault(f) = &w.outcome else {
        panic!("{:?}", w.outcome)
    };
    let low = match f.kind {
        FaultKind::Voltage { volts, .. } => volts < 6.0,
        FaultKind::Status(bits) => bits.0 & dynamixel::StatusError::INPUT_VOLTAGE != 0,
        other => panic!("{other:?}"),
    };
    assert!(low, "{f}");
    let (at, _, _) = w
        .events()
        .into_iter()
        .find(|(_, what, _)| what == "fault")
        .unwrap();
    assert!(at < w.cycle_of_sync(105), "found in the dip: cycle {at}");
    let records = w.emu.resets();
    assert_eq!(records.len(), 18);
    for (r, id) in records.iter().zip(1..=18) {
        assert_eq!((r.id, r.cause, r.at_syncs), (id, ResetCause::BrownOut, 105));
    }
}

#[test]
fn a_brownout_is_a_voltage_fault_and_with_reinit_every_servo_comes_back_in_stance() {
    let w = walk("brownout_reinit", brownout(), ResetAction::Reinit, 600);
    voltage_fault_in_the_dip(&w);
    for r in w.emu.resets() {
        let found = w.found(r);
        w.reinitialised(r, found);
    }
    assert_eq!(w.count("recovered"), 18);
    let stop = w.events().last().unwrap().clone();
    assert_eq!(
        (stop.1.as_str(), stop.2.as_str()),
        ("stop", "holding in stance after the fault")
    );
    for id in 1..=18 {
        let s = w.emu.servo(id).unwrap();
        assert_eq!(s.get(&control_table::TORQUE_ENABLE), 1, "servo {id}");
    }
}

#[test]
fn a_brownout_with_on_servo_reset_stop_ends_with_every_servo_limp_and_without_goals() {
    let w = walk("brownout_stop", brownout(), ResetAction::Stop, 600);
    voltage_fault_in_the_dip(&w);
    for r in w.emu.resets() {
        let found = w.found(r);
        w.left_limp(r, found);
    }
    assert_eq!(w.count("reset"), 18);
    let stop = w.events().last().unwrap().clone();
    assert!(stop.2.contains("got no goal"), "{stop:?}");
    // Every joint held: the SYNC_WRITEs go on, empty.
    let last = w.cycles().last().unwrap()["held"].clone();
    assert_eq!(last, serde_json::json!((0..18).collect::<Vec<u64>>()));
}

#[test]
fn an_id_reset_to_1_mid_walk_is_an_id_collision_that_stops_even_with_reinit() {
    let faults = Faults {
        id_resets: vec![ServoReset {
            id: 8,
            after_syncs: 100,
        }],
        ..Faults::default()
    };
    let w = walk("id_reset", faults, ResetAction::Reinit, 600);
    let Outcome::Fault(f) = &w.outcome else {
        panic!("{:?}", w.outcome)
    };
    assert_eq!((f.id, f.joint), (1, 0), "{f}");
    let FaultKind::IdCollision { silent_id } = f.kind else {
        panic!("{f}")
    };
    assert!(matches!(silent_id, None | Some(8)), "{f}");
    let r = &w.emu.resets()[0];
    assert_eq!((r.id, r.cause, r.at_syncs), (8, ResetCause::IdReset, 100));
    // Found by the missed reads of servo 1 (garbled) or 8 (silent): one turn of the watch,
    // then `max_missed_replies` reads in a row, plus a cycle per watch read not made.
    let (found, _, detail) = w
        .events()
        .into_iter()
        .find(|(_, what, _)| what == "fault")
        .unwrap();
    assert!(detail.contains("ID collision"), "{detail}");
    let from = w.cycle_of_sync(100);
    let skipped = (from..=found)
        .filter(|i| w.cycle(*i)["reads"].as_array().unwrap().is_empty())
        .count() as u64;
    let bound = RESET_DETECT_CYCLES + u64::from(w.cfg.max_missed_replies) + skipped;
    let cycles = found - from + 1;
    eprintln!("id reset in cycle {from}, found in cycle {found}: {cycles} cycles");
    assert!(cycles <= bound, "{cycles} > {bound}");
    // No goal reached the reset servo after the SYNC_WRITE of the cycle that found it,
    // though the settle sent more.
    let found_sync = found + w.pose_syncs();
    assert!(r.last_sync_goal_at_syncs.unwrap() <= found_sync, "{r:?}");
    assert!(w.emu.sync_writes() > found_sync + 1);
    assert_eq!(r.torque_on_at_syncs, None);
    assert_eq!(w.count("recovered"), 0);
    let last = w.cycles().last().unwrap()["held"].clone();
    assert!(
        last.as_array().unwrap().contains(&serde_json::json!(0)),
        "{last}"
    );
}

#[test]
fn an_id_collision_refuses_the_start_before_any_torque() {
    let faults = Faults {
        id_resets: vec![ServoReset {
            id: 8,
            after_syncs: 0,
        }],
        ..Faults::default()
    };
    let _one = ONE_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner());
    let bus = Bus::start(faults);
    // The start only, which the loop's cycle does not time (`common::untimed_config`).
    let mut rt = Runtime::open(common::untimed_config(), Some(&bus.path), None).unwrap();
    let e = rt.start(&AtomicBool::new(false)).unwrap_err();
    assert!(
        matches!(e, Error::IdCollision { id: 1, start: true }),
        "{e}"
    );
    assert!(
        e.to_string()
            .starts_with("start refused: ID collision at id 1: more than one servo answers it"),
        "{e}"
    );
    drop(rt);
    let emu = bus.finish();
    assert_eq!(emu.sync_writes(), 0);
    assert_eq!(
        emu.resets()[0].torque_on_at_syncs,
        None,
        "the reset servo's torque"
    );
    for id in emu.ids() {
        let s = emu.servo(id).unwrap();
        assert_eq!(s.get(&control_table::TORQUE_ENABLE), 0, "servo {id}");
    }
}
