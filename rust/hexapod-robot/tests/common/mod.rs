//! An emulated AX-12A bus on a pseudo-terminal, served by a thread of the test, the tests'
//! robot config, and the telemetry log read back.

#![allow(dead_code, missing_docs, clippy::unwrap_used, clippy::expect_used)] // test code

use hexapod_core::controller::Command;
use hexapod_core::gait::Gait;
use hexapod_emulator::emulator::{Emulator, Faults};
use hexapod_emulator::pty::{serve, Pty};
use hexapod_robot::config::RobotConfig;
use hexapod_robot::runtime::{CommandSource, CycleView, SourceEvent};
use serde_json::Value;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::thread::JoinHandle;

/// The runtime tests' adapter latency \[µs], added to every reply timeout: 5 ms, where the
/// product's default (`RobotConfig::default().latency_us`) is 2 ms. The emulator is a
/// thread on a shared machine, not a servo: on a loaded 2-core machine the scheduler can
/// wake it more than 2 ms late, and a late reply is a missed read, which the runtime rightly
/// counts (a fault after `max_missed_replies` in a row, a failed ID-collision probe). The
/// margin is bounded by the 50 Hz cycle the tests run at: a read starts only if its reply
/// timeout and the wait for a late reply fit before the cycle's reserve
/// (`runtime::telemetry`), 0.98 ms of SYNC_WRITE + 2 × (0.7 ms + latency) ≤ 18 ms, so reads
/// start in the first 5.6 ms of a cycle (about 9 of them on the emulator, 17 at 2 ms; at
/// 7.8 ms none would fit), and a missed one still ends inside the cycle.
pub const TEST_LATENCY_US: u64 = 5_000;

/// The config of the runtime tests: the defaults with [`TEST_LATENCY_US`].
pub fn robot_config() -> RobotConfig {
    RobotConfig {
        latency_us: TEST_LATENCY_US,
        ..RobotConfig::default()
    }
}

/// The adapter latency \[µs] of a test that never runs the loop (a start it refuses): the
/// start's reads and probes are not timed by the cycle, so nothing bounds the margin but
/// the test's length, and it is the bus driver's default (`BusConfig::default()`, an FTDI
/// adapter's 16 ms latency timer and more). An ID-collision probe needs every one of its
/// PINGs answered (garbled) within the reply timeout, and a loaded 2-core machine delays
/// up to about 0.5 % of the emulator thread's replies by more than 5 ms, far fewer by 20.
pub const UNTIMED_LATENCY_US: u64 = 20_000;

/// [`robot_config`] with [`UNTIMED_LATENCY_US`] and a 10 Hz loop (the config refuses a
/// latency at which a telemetry read cannot fit one cycle, `RobotConfig::max_latency_us`:
/// 7.56 ms at 50 Hz): for a test that never enters the loop.
pub fn untimed_config() -> RobotConfig {
    RobotConfig {
        latency_us: UNTIMED_LATENCY_US,
        loop_hz: 10.0,
        ..robot_config()
    }
}

/// A running emulator; stops when dropped, or hands itself back with [`Bus::finish`].
pub struct Bus {
    pub path: String,
    stop: Arc<AtomicBool>,
    thread: Option<JoinHandle<Emulator>>,
}

impl Bus {
    /// Servos 1–18 with `faults`.
    pub fn start(faults: Faults) -> Bus {
        let ids: Vec<u8> = (1..=18).collect();
        Bus::serve(Emulator::new(&ids, faults))
    }

    /// `emu` on a pseudo-terminal.
    pub fn serve(mut emu: Emulator) -> Bus {
        let mut pty = Pty::open().expect("a pseudo-terminal");
        let path = pty.path.clone();
        let stop = Arc::new(AtomicBool::new(false));
        let s = stop.clone();
        let thread = std::thread::spawn(move || {
            // Move the whole pair in: the slave side must stay open while the emulator runs,
            // or the master reads a hang-up (EIO) before the runtime opens the slave.
            let Pty { master, slave, .. } = &mut pty;
            let _keep_open = slave;
            if let Err(e) = serve(&mut emu, master, &s, None) {
                eprintln!("emulator: {e}");
            }
            emu
        });
        Bus {
            path,
            stop,
            thread: Some(thread),
        }
    }
}

impl Bus {
    /// Stops the emulator and returns it, with what it recorded (its resets).
    pub fn finish(mut self) -> Emulator {
        self.stop.store(true, Ordering::Relaxed);
        let thread = self.thread.take().expect("a running emulator");
        thread.join().expect("the emulator's thread")
    }
}

impl Drop for Bus {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

/// A fresh path for a test's log file.
pub fn temp_path(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("hexapod-cli-test-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("a temporary directory");
    dir.join(name)
}

/// The log's lines.
pub fn read_log(path: &Path) -> Vec<Value> {
    std::fs::read_to_string(path)
        .expect("the log")
        .lines()
        .map(|l| serde_json::from_str(l).expect("a JSON line"))
        .collect()
}

/// `(t, what, detail)` of every event.
pub fn events(lines: &[Value]) -> Vec<(f64, String, String)> {
    lines
        .iter()
        .filter(|l| l["type"] == "event")
        .map(|l| {
            (
                l["t"].as_f64().unwrap_or(f64::NAN),
                l["what"].as_str().unwrap_or("").to_string(),
                l["detail"].as_str().unwrap_or("").to_string(),
            )
        })
        .collect()
}

/// Walks the tripod with one command and ends after `end` cycles.
pub struct Cycles {
    /// The cycle at which the source ends.
    pub end: u64,
    /// Whether the command has been sent.
    pub sent: bool,
}

impl CommandSource for Cycles {
    fn poll(&mut self, view: &CycleView<'_>) -> SourceEvent {
        if view.cycle >= self.end {
            return SourceEvent::End;
        }
        if self.sent {
            return SourceEvent::Alive;
        }
        self.sent = true;
        SourceEvent::Command(Command {
            gait: Gait::tripod(),
            step_size_m: [0.04; 6],
            step_height_m: [0.03; 6],
            direction_rad: 0.0,
            turn: 0.0,
            frequency_hz: 1.0,
            ..Command::default()
        })
    }

    fn watched(&self) -> bool {
        false
    }
}
