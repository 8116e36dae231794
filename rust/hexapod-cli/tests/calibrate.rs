//! `hexapod calibrate` against `hexapod emulate --truth --hand-stdin`: the person's part
//! (holding the legs in the poses, pressing Enter) goes through the two programs' stdin.

#![allow(missing_docs, clippy::unwrap_used, clippy::expect_used, clippy::panic)] // test code

use ax12::RAD_PER_TICK;
use hexapod_robot::config::RobotConfig;
use std::io::{BufRead, BufReader, Write};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};

const HEXAPOD: &str = env!("CARGO_BIN_EXE_hexapod");

fn dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("hexapod-calibrate-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Offsets of up to ±12 ticks, different for every joint.
fn offsets() -> [f64; 18] {
    core::array::from_fn(|k| ((k * 7 % 25) as f64 - 12.0 + 0.37 * (k % 3) as f64) * RAD_PER_TICK)
}

struct Emulator {
    child: Child,
    path: String,
}

impl Emulator {
    fn start(truth: &Path) -> Emulator {
        let mut child = Command::new(HEXAPOD)
            .args(["emulate", "--hand-stdin", "--baud", "1000000", "--truth"])
            .arg(truth)
            .stdin(Stdio::piped())
            .stdout(Stdio::piped())
            .stderr(Stdio::null())
            .spawn()
            .unwrap();
        let mut line = String::new();
        BufReader::new(child.stdout.take().unwrap())
            .read_line(&mut line)
            .unwrap();
        Emulator {
            child,
            path: line.trim().to_string(),
        }
    }

    fn hand(&mut self, line: &str) {
        let stdin = self.child.stdin.as_mut().unwrap();
        writeln!(stdin, "{line}").unwrap();
        stdin.flush().unwrap();
        // The emulator takes the hand before its next packet; let the legs settle there.
        std::thread::sleep(std::time::Duration::from_millis(200));
    }
}

impl Drop for Emulator {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

/// Runs the calibration, the person answering every prompt: holds the pose it names, then
/// presses Enter. Returns (success, stdout, stderr).
fn calibrate(truth_toml: &str, config: Option<&str>, out: &Path) -> (bool, String, String) {
    let d = out.parent().unwrap().to_path_buf();
    let truth = d.join("truth.toml");
    std::fs::write(&truth, truth_toml).unwrap();
    let mut emu = Emulator::start(&truth);
    let mut cmd = Command::new(HEXAPOD);
    cmd.args(["calibrate", "--port", &emu.path, "--out"])
        .arg(out);
    if let Some(text) = config {
        let c = d.join("in.toml");
        std::fs::write(&c, text).unwrap();
        cmd.arg("--config").arg(c);
    }
    let mut child = cmd
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut stdin = child.stdin.take().unwrap();
    let stdout = BufReader::new(child.stdout.take().unwrap());
    let mut seen = String::new();
    for line in stdout.lines() {
        let line = line.unwrap();
        seen.push_str(&line);
        seen.push('\n');
        if line.starts_with("calibrate 1/2") {
            emu.hand("hold 0 0 -90");
        } else if line.starts_with("calibrate 2/2") {
            emu.hand("hold 20 30 -60");
        } else if line.starts_with("press Enter") {
            writeln!(stdin,).unwrap();
            stdin.flush().unwrap();
        }
    }
    let out = child.wait_with_output().unwrap();
    (
        out.status.success(),
        seen,
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

#[test]
fn injected_offsets_are_recovered_within_a_tick_and_the_rest_of_the_config_is_kept() {
    let d = dir("ok");
    let out = d.join("calibrated.toml");
    let truth = format!("mounting_offsets_rad = {:?}\n", offsets());
    let (ok, stdout, stderr) = calibrate(&truth, Some("loop_hz = 100.0\n"), &out);
    assert!(ok, "{stdout}\n{stderr}");
    let cfg = RobotConfig::load(Some(&out)).unwrap();
    assert_eq!(cfg.loop_hz, 100.0);
    let map = cfg.servo_map();
    let want = offsets();
    let mut worst: f64 = 0.0;
    for k in 0..18 {
        let err = (map.joints[k].offset_rad - want[k]).abs() / RAD_PER_TICK;
        assert!(err <= 1.0, "joint {k}: {err:.2} ticks off\n{stdout}");
        worst = worst.max(err);
    }
    eprintln!("largest offset error: {worst:.2} ticks");
    // The tibia's lower limit (−150°) is narrowed where a negative offset leaves the travel.
    assert!(stdout.contains("limits narrowed"), "{stdout}");
}

#[test]
fn a_servo_that_does_not_move_or_moves_the_wrong_way_stops_it_and_nothing_is_written() {
    for (name, truth, servo) in [
        (
            "jammed",
            "jammed_ids = [5]\n".to_string(),
            "servo 5 (LM femur) does not move",
        ),
        (
            "reversed",
            {
                let mut signs = [1.0; 18];
                signs[6] = -1.0;
                format!("signs = {signs:?}\n")
            },
            "servo 7 (LR coxa) moves the wrong way",
        ),
    ] {
        let d = dir(name);
        let out = d.join("calibrated.toml");
        std::fs::write(&out, "untouched").unwrap();
        let (ok, stdout, stderr) = calibrate(&truth, None, &out);
        assert!(!ok, "{name}: {stdout}");
        assert!(stderr.contains(servo), "{name}: {stderr}");
        assert!(stderr.contains("nothing written"), "{name}: {stderr}");
        assert_eq!(std::fs::read_to_string(&out).unwrap(), "untouched");
    }
}
