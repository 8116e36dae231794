//! `hexapod replay`'s watchdog: a policy that stops producing valid actions stops the gait
//! (never before `watchdog_s`), and the event is logged; the latency is printed for
//! scripts/measure.py, which reports it.

#![allow(clippy::unwrap_used, clippy::expect_used)] // test code

mod common;

use common::{events, read_log, temp_path, Bus};
use hexapod_core::action::{ActionMode, ActionSpec};
use hexapod_core::controller::Command;
use hexapod_core::observation::ObservationLayout;
use hexapod_emulator::emulator::Faults;
use hexapod_robot::config::RobotConfig;
use hexapod_robot::log::TelemetryLog;
use hexapod_robot::replay::{Actor, PolicySource};
use hexapod_robot::runtime::{Outcome, Runtime};
use hexapod_robot::source::FlagSource;
use std::sync::atomic::AtomicBool;

/// Valid, changing actions for its first `valid` decisions, then NaN forever.
struct FailingActor {
    valid: u64,
    calls: u64,
    action_dim: usize,
}

impl Actor for FailingActor {
    fn obs_dim(&self) -> usize {
        ObservationLayout { imu: false }.len() + 3
    }
    fn action_dim(&self) -> usize {
        self.action_dim
    }
    fn act(&mut self, _obs: &[f64], action: &mut [f64]) -> hexapod_core::Result<()> {
        self.calls += 1;
        // Every valid action differs from the last, so each one changes the command.
        let v = if self.calls <= self.valid {
            0.5 * (self.calls as f64).sin()
        } else {
            f64::NAN
        };
        action.fill(v);
        Ok(())
    }
}

const WATCHDOG_S: f64 = 0.2;
/// The decision period of the source below: every 5 cycles at 50 Hz.
const POLICY_DT_S: f64 = 0.1;

#[test]
fn a_policy_without_valid_actions_trips_the_watchdog_within_one_policy_period() {
    let bus = Bus::start(Faults::default());
    let log_path = temp_path("replay_watchdog.jsonl");
    let cfg = RobotConfig {
        watchdog_s: WATCHDOG_S,
        ..common::robot_config()
    };
    let period = cfg.period_s();
    let log = TelemetryLog::create(&log_path).unwrap();
    let mut rt = Runtime::open(cfg, Some(&bus.path), Some(log)).unwrap();
    let spec = ActionSpec {
        mode: ActionMode::Shared,
        ..ActionSpec::default()
    };
    let actor = FailingActor {
        valid: 10,
        calls: 0,
        action_dim: spec.len(),
    };
    let every = (POLICY_DT_S / period).round() as u64;
    let input = FlagSource::new(Command::default(), None, None);
    let mut src = PolicySource::with_actor(Box::new(actor), spec, every, input, Some(3.0)).unwrap();
    let stop = AtomicBool::new(false);
    rt.start(&stop).unwrap();
    assert_eq!(rt.run(&mut src, &stop).unwrap(), Outcome::Stopped);
    assert_eq!(src.actions, 10);
    assert!(src.failures >= 15, "{}", src.failures);

    let lines = read_log(&log_path);
    let ev = events(&lines);
    let (t_watchdog, _, detail) = ev
        .iter()
        .find(|(_, what, _)| what == "watchdog")
        .cloned()
        .unwrap_or_else(|| panic!("no watchdog event: {ev:?}"));
    assert!(detail.contains("gait stopped"), "{detail}");
    let walk: Vec<&serde_json::Value> = lines
        .iter()
        .filter(|l| l["type"] == "cycle" && l["phase"] == "walk")
        .collect();
    // The cycle of the last valid action: the last change of the command before the stall.
    let last_valid = (1..walk.len())
        .rfind(|k| {
            walk[*k]["t"].as_f64().unwrap() < t_watchdog
                && walk[*k]["command"] != walk[*k - 1]["command"]
        })
        .map(|k| walk[k]["t"].as_f64().unwrap())
        .unwrap();
    let latency = t_watchdog - last_valid;
    println!(
        "{}",
        serde_json::json!({"watchdog_s": WATCHDOG_S, "policy_dt_s": POLICY_DT_S,
                           "latency_s": latency})
    );
    // Never early: a loaded machine can only make it later. How late it comes (within one
    // policy period on an idle machine) is a benchmark figure: scripts/measure.py's
    // `replay_watchdog` reports this test's latency, and no wall-clock bound is asserted.
    assert!(
        latency > WATCHDOG_S - period,
        "watchdog {latency:.3} s after the last valid action: before watchdog_s"
    );
    // The gait stopped: every walk cycle after the event commands step size 0.
    let after: Vec<_> = walk
        .iter()
        .filter(|c| c["t"].as_f64().unwrap() > t_watchdog)
        .collect();
    assert!(after.len() > 50, "{}", after.len());
    let zero = serde_json::json!([0.0, 0.0, 0.0, 0.0, 0.0, 0.0]);
    assert!(after.iter().all(|c| c["command"]["step_size"] == zero));
    let _ = std::fs::remove_file(&log_path);
}
