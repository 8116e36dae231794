//! The thermal guard (rust/hexapod-robot/src/runtime/thermal.rs) on the emulated bus with
//! the ground truth's thermal model (rust/hexapod-emulator/src/truth/thermal.rs), sped up
//! (`HEAT_SCALE`, `TIME_SCALE`) so that a walk that overheats its femurs does so within
//! seconds: without the guard it stops at `max_temperature_c`; with it, it derates step by
//! step, walks on with every servo below the limit, and restores the full command once a
//! gentler walk has let the servos cool. The walks end on what the controller does (its
//! command derated, then restored) or after a number of cycles: nothing waits on the clock.
//!
//! The full target (a 10-minute emulated walk, 0 thermal shutdowns) is the soak
//! `scripts/soak_heat.py`, not run here.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)] // test code

mod common;

use common::{events, read_log, temp_path, Bus};
use hexapod_core::controller::Command;
use hexapod_core::gait::Gait;
use hexapod_core::kinematics::RobotGeometry;
use hexapod_emulator::emulator::{Emulator, Faults};
use hexapod_emulator::truth::{ThermalParams, TruthParams};
use hexapod_robot::config::RobotConfig;
use hexapod_robot::log::TelemetryLog;
use hexapod_robot::runtime::{CommandSource, CycleView, Outcome, Runtime, SourceEvent};
use hexapod_robot::FaultKind;
use serde_json::Value;
use std::sync::atomic::AtomicBool;
use std::sync::Mutex;

/// One walk at a time (a 2-core machine).
static ONE_AT_A_TIME: Mutex<()> = Mutex::new(());

/// Copper loss × 20: the femurs of this walk on the stand would settle near 120 °C, the
/// gentlest derated walk near 50 °C.
const HEAT_SCALE: f64 = 20.0;
/// Time × 30: the 300 s time constant is 10 s.
const TIME_SCALE: f64 = 30.0;
/// The unguarded walk must stop before this many cycles (10 s at 50 Hz; the model puts it
/// near 6 s) ...
const UNGUARDED_FAULT_BY_CYCLES: u64 = 500;
/// ... and the guarded one walks this many cycles derated before it walks gently.
const DERATED_CYCLES: u64 = 500;
/// Longest walk (a safety net: the guarded walk ends on the restore).
const MAX_CYCLES: u64 = 3000;

fn hot_command() -> Command {
    Command {
        gait: Gait::tripod(),
        step_size_m: [0.04; 6],
        step_height_m: [0.03; 6],
        direction_rad: 0.0,
        turn: 0.0,
        frequency_hz: 1.0,
        ..Command::default()
    }
}

/// Walks [`hot_command`]; once the controller's command is derated, walks it on for
/// [`DERATED_CYCLES`], then stands (step sizes and heights 0) until the controller's command
/// is the full one again; ends then (or at `end`).
struct HotThenGentle {
    end: u64,
    sent: bool,
    derated_at: Option<u64>,
    gentle_at: Option<u64>,
    restored_at: Option<u64>,
}

impl CommandSource for HotThenGentle {
    fn poll(&mut self, view: &CycleView<'_>) -> SourceEvent {
        if view.cycle >= self.end {
            return SourceEvent::End;
        }
        let full = view.controller.command().frequency_hz == 1.0;
        if !full && self.derated_at.is_none() {
            self.derated_at = Some(view.cycle);
        }
        if !self.sent {
            self.sent = true;
            return SourceEvent::Command(hot_command());
        }
        match (self.derated_at, self.gentle_at) {
            (Some(d), None) if view.cycle >= d + DERATED_CYCLES => {
                self.gentle_at = Some(view.cycle);
                SourceEvent::Command(Command {
                    step_size_m: [0.0; 6],
                    step_height_m: [0.0; 6],
                    ..hot_command()
                })
            }
            (_, Some(_)) if full => {
                self.restored_at = Some(view.cycle);
                SourceEvent::End
            }
            _ => SourceEvent::Alive,
        }
    }

    fn watched(&self) -> bool {
        false
    }
}

struct Walk {
    outcome: Outcome,
    lines: Vec<Value>,
    emu: Emulator,
    src: HotThenGentle,
}

fn walk(name: &str, thermal_guard: bool) -> Walk {
    let _one = ONE_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner());
    let ids: Vec<u8> = (1..=18).collect();
    let mut emu = Emulator::with_truth(
        &ids,
        Faults::default(),
        TruthParams::default(),
        RobotGeometry::paper(),
    );
    emu.set_thermal(Some(ThermalParams {
        heat_scale: HEAT_SCALE,
        time_scale: TIME_SCALE,
        ..ThermalParams::default()
    }))
    .unwrap();
    let bus = Bus::serve(emu);
    let path = temp_path(&format!("thermal_guard_{name}.jsonl"));
    let cfg = RobotConfig {
        thermal_guard,
        ..common::robot_config()
    };
    let log = TelemetryLog::create(&path).unwrap();
    let mut rt = Runtime::open(cfg, Some(&bus.path), Some(log)).unwrap();
    let stop = AtomicBool::new(false);
    rt.start(&stop).unwrap();
    let mut src = HotThenGentle {
        end: MAX_CYCLES,
        sent: false,
        derated_at: None,
        gentle_at: None,
        restored_at: None,
    };
    let outcome = rt.run(&mut src, &stop).unwrap();
    drop(rt);
    Walk {
        outcome,
        lines: read_log(&path),
        emu: bus.finish(),
        src,
    }
}

/// Every servo's highest temperature in the ground truth [°C].
fn peaks(emu: &Emulator) -> Vec<f64> {
    let t = emu.truth().unwrap().thermal().unwrap();
    (0..18).map(|k| t.peak_c(k)).collect()
}

/// The `(step L/N)` of a derate or restore event; 0 for the full restore.
fn step_of(detail: &str) -> u32 {
    detail
        .split("(step ")
        .nth(1)
        .and_then(|s| s.split('/').next())
        .map_or(0, |s| s.parse().unwrap())
}

#[test]
fn without_the_guard_a_hot_walk_stops_at_the_temperature_limit() {
    let w = walk("off", false);
    let Outcome::Fault(f) = &w.outcome else {
        panic!("no fault: {:?}", w.outcome)
    };
    match f.kind {
        FaultKind::Temperature {
            celsius,
            max_celsius,
        } => assert!(celsius > max_celsius && max_celsius == 65.0, "{f}"),
        other => panic!("not a temperature fault: {other:?}"),
    }
    let cycles = w.lines.iter().filter(|l| l["type"] == "cycle").count() as u64;
    assert!(cycles < UNGUARDED_FAULT_BY_CYCLES, "{cycles} cycles");
    let ev = events(&w.lines);
    assert!(ev.iter().all(|(_, what, _)| what != "derate"), "{ev:?}");
    assert!(w.src.derated_at.is_none());
    // A femur, and hotter than the runtime's limit in the truth too.
    assert_eq!(f.joint % 3, 1, "{f}");
    assert!(peaks(&w.emu)[f.joint] > 65.0);
}

#[test]
fn with_the_guard_the_hot_walk_goes_on_below_the_limit_derating_and_restoring() {
    let w = walk("on", true);
    assert!(matches!(w.outcome, Outcome::Stopped), "{:?}", w.outcome);
    let (derated, gentle) = (w.src.derated_at.unwrap(), w.src.gentle_at.unwrap());
    let restored = w.src.restored_at.expect("restored before the cycle limit");
    assert!(gentle >= derated + DERATED_CYCLES && restored > gentle);
    // Derated walking went on longer than the unguarded walk may last in all.
    const { assert!(DERATED_CYCLES >= UNGUARDED_FAULT_BY_CYCLES) };
    // Every servo below the limits all along, and no thermal shutdown.
    let p = peaks(&w.emu);
    assert!(p.iter().all(|t| *t < 65.0), "{p:?}");
    assert!(
        p.iter().any(|t| *t > 55.0),
        "the guard was not needed: {p:?}"
    );
    assert_eq!(w.emu.overheats(), 0);
    let ev = events(&w.lines);
    assert!(ev.iter().all(|(_, what, _)| what != "fault"), "{ev:?}");
    // Each step logged with the servo and its temperature, up one at a time or more, down
    // one at a time, back to 100 % at the end.
    let steps: Vec<(&str, &str)> = ev
        .iter()
        .filter(|(_, what, _)| what == "derate" || what == "restore")
        .map(|(_, what, d)| (what.as_str(), d.as_str()))
        .collect();
    assert!(steps.len() >= 3, "{steps:?}");
    let mut level = 0;
    for (what, d) in &steps {
        let celsius: f64 = d
            .split(" at ")
            .nth(1)
            .and_then(|s| s.split(" °C").next())
            .unwrap()
            .parse()
            .unwrap();
        assert!(d.starts_with("servo "), "{d}");
        let step = step_of(d);
        if *what == "derate" {
            assert!(step > level && (55.0..=65.0).contains(&celsius), "{d}");
        } else {
            assert!(step < level && celsius < 65.0, "{d}");
        }
        level = step;
    }
    assert_eq!(steps.last().map(|s| s.0), Some("restore"), "{steps:?}");
    assert!(steps.last().unwrap().1.contains("back to 100 %"));
    // The derated commands were the controller's: within the limits, lower than asked.
    let walking: Vec<&Value> = w
        .lines
        .iter()
        .filter(|l| l["type"] == "cycle" && l["phase"] == "walk")
        .collect();
    let freqs: Vec<f64> = walking
        .iter()
        .map(|c| c["command"]["frequency"].as_f64().unwrap())
        .collect();
    assert!(freqs.iter().all(|f| (0.1..=1.0).contains(f)), "{freqs:?}");
    let lowest = freqs.iter().copied().fold(f64::INFINITY, f64::min);
    assert!(lowest < 0.9, "{lowest}");
    for c in &walking {
        let f = c["command"]["frequency"].as_f64().unwrap();
        for h in c["command"]["step_height"].as_array().unwrap() {
            // The step height derated with the frequency (the hot command's 3 cm at 1 Hz).
            assert!(h.as_f64().unwrap() <= 0.03 * f + 1e-9, "{c}");
        }
    }
}
