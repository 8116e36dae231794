//! `hexapod walk` against `hexapod emulate` paused with SIGSTOP for about 3 s, then SIGCONT:
//! a bus stall (rust/hexapod-robot/src/runtime/stall.rs), not a servo fault; the walk goes on
//! after it and ends as asked (exit code 0). The pause is timed by the walk's own log: it
//! starts after 150 walking cycles and ends 150 cycles after the `bus stall` event.

#![allow(missing_docs, clippy::unwrap_used, clippy::expect_used, clippy::panic)] // test code

use serde_json::Value;
use std::io::{BufRead, BufReader};
use std::path::Path;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

const HEXAPOD: &str = env!("CARGO_BIN_EXE_hexapod");

/// The longest wait for a line in the log (a safety net: the test waits on the log).
const MAX_WAIT: Duration = Duration::from_secs(60);

struct Child2(Child);

impl Drop for Child2 {
    fn drop(&mut self) {
        let _ = signal(self.0.id(), "CONT");
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

fn signal(pid: u32, sig: &str) -> std::io::Result<std::process::ExitStatus> {
    Command::new("kill")
        .args([&format!("-{sig}"), &pid.to_string()])
        .status()
}

fn lines(log: &Path) -> Vec<Value> {
    std::fs::read_to_string(log)
        .unwrap_or_default()
        .lines()
        .filter_map(|l| serde_json::from_str(l).ok())
        .collect()
}

/// Waits until `done` holds for the log's lines; returns them.
fn wait_for(log: &Path, what: &str, done: impl Fn(&[Value]) -> bool) -> Vec<Value> {
    let t0 = Instant::now();
    loop {
        let l = lines(log);
        if done(&l) {
            return l;
        }
        assert!(t0.elapsed() < MAX_WAIT, "no {what} in the log");
        std::thread::sleep(Duration::from_millis(20));
    }
}

fn walk_cycles(l: &[Value]) -> usize {
    l.iter()
        .filter(|x| x["type"] == "cycle" && x["phase"] == "walk")
        .count()
}

fn stall_events(l: &[Value]) -> Vec<&Value> {
    l.iter()
        .filter(|x| x["type"] == "event" && x["what"] == "bus stall")
        .collect()
}

#[test]
fn a_paused_emulator_is_a_bus_stall_and_the_walk_goes_on_after_it() {
    let mut emu = Command::new(HEXAPOD)
        .arg("emulate")
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let mut port = String::new();
    BufReader::new(emu.stdout.take().unwrap())
        .read_line(&mut port)
        .unwrap();
    let emu = Child2(emu);
    let dir = std::env::temp_dir().join(format!("hexapod-cli-pause-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let log = dir.join("walk.jsonl");
    // A grace longer than the default 5 s: the pause is 150 cycles, longer in seconds on a
    // loaded machine.
    let config = dir.join("robot.toml");
    std::fs::write(&config, "bus_stall_grace_s = 20.0\n").unwrap();
    let walk = Command::new(HEXAPOD)
        .args(["walk", "--port", port.trim(), "--duration", "16", "--log"])
        .arg(&log)
        .arg("--config")
        .arg(&config)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut walk = Child2(walk);
    wait_for(&log, "150 walking cycles", |l| walk_cycles(l) >= 150);
    signal(emu.0.id(), "STOP").unwrap();
    let l = wait_for(&log, "bus stall", |l| !stall_events(l).is_empty());
    let at = walk_cycles(&l);
    wait_for(&log, "150 cycles of stall", |l| walk_cycles(l) >= at + 150);
    signal(emu.0.id(), "CONT").unwrap();
    let status = walk.0.wait().unwrap();
    let mut err = String::new();
    std::io::Read::read_to_string(walk.0.stderr.as_mut().unwrap(), &mut err).unwrap();
    assert!(status.success(), "{status}: {err}");
    let l = lines(&log);
    // Stalls come in pairs (stopped, answers again). The pause is the first pair; after the
    // SIGCONT the emulator drains the requests queued while it slept, and replies late to
    // a few of them, which may show as a further short stall that the walk also rides out.
    let stalls = stall_events(&l);
    let detail = |v: &Value| v["detail"].as_str().unwrap().to_string();
    assert!(
        stalls.len() >= 2 && stalls.len() % 2 == 0,
        "{} stall events: {err}",
        stalls.len()
    );
    for pair in stalls.chunks(2) {
        assert!(
            detail(pair[0]).starts_with("every servo stopped answering"),
            "{err}"
        );
        assert!(
            detail(pair[1]).starts_with("the bus answers again after"),
            "{err}"
        );
    }
    let paused_s = stalls[1]["t"].as_f64().unwrap() - stalls[0]["t"].as_f64().unwrap();
    assert!(paused_s > 2.0, "{paused_s}");
    assert!(
        l.iter().all(|x| x["what"] != "fault"),
        "a fault in the log: {err}"
    );
    // Walking after the last stall, to the end of the duration.
    let resumed = stalls[stalls.len() - 1]["t"].as_f64().unwrap();
    let after = l
        .iter()
        .filter(|x| x["type"] == "cycle" && x["phase"] == "walk")
        .filter(|x| x["t"].as_f64().unwrap() > resumed)
        .count();
    assert!(after > 50, "{after} walking cycles after the pause");
    let _ = std::fs::remove_dir_all(&dir);
}
