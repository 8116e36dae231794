//! `hexapod scan` and `hexapod walk` against `hexapod emulate --id-reset 8@0`: servo 8 has
//! taken id 1, so two servos answer id 1 and their replies collide. The scan and the start
//! report an ID collision at id 1, not a missing or unreadable servo.

#![allow(missing_docs, clippy::unwrap_used, clippy::expect_used, clippy::panic)] // test code

use std::io::{BufRead, BufReader};
use std::process::{Child, Command, Output, Stdio};

const HEXAPOD: &str = env!("CARGO_BIN_EXE_hexapod");

struct Emulator {
    child: Child,
    path: String,
}

impl Emulator {
    fn start(faults: &[&str]) -> Emulator {
        let mut child = Command::new(HEXAPOD)
            .arg("emulate")
            .args(faults)
            .stdout(Stdio::piped())
            .stderr(Stdio::null())
            .spawn()
            .unwrap();
        let mut line = String::new();
        BufReader::new(child.stdout.take().unwrap())
            .read_line(&mut line)
            .unwrap();
        assert!(line.starts_with("/dev/"), "{line:?}");
        Emulator {
            child,
            path: line.trim().to_string(),
        }
    }

    fn run(&self, args: &[&str]) -> Output {
        Command::new(HEXAPOD)
            .args(args)
            .args(["--port", &self.path])
            .output()
            .unwrap()
    }
}

impl Drop for Emulator {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

fn text(b: &[u8]) -> String {
    String::from_utf8_lossy(b).into_owned()
}

#[test]
fn scan_names_the_id_that_two_servos_answer() {
    let emu = Emulator::start(&["--id-reset", "8@0"]);
    let out = emu.run(&["scan", "--max-id", "20"]);
    let (stdout, stderr) = (text(&out.stdout), text(&out.stderr));
    assert_eq!(out.status.code(), Some(1), "{stdout}{stderr}");
    assert!(
        stdout
            .contains("  1  ID collision: more than one servo answers id 1 (every reply garbled)"),
        "{stdout}"
    );
    assert!(
        stdout.contains("found 16 servo(s); expected 18"),
        "{stdout}"
    );
    assert!(stdout.contains("missing ids: [1, 8]"), "{stdout}");
    assert!(
        stderr.contains("hexapod: ID collision at id 1: more than one servo answers it"),
        "{stderr}"
    );
    // Only id 1 collides.
    assert_eq!(stdout.matches("ID collision").count(), 1, "{stdout}");
}

#[test]
fn scan_of_a_sound_bus_reports_no_collision() {
    let emu = Emulator::start(&[]);
    let out = emu.run(&["scan", "--max-id", "20"]);
    let stdout = text(&out.stdout);
    assert_eq!(out.status.code(), Some(0), "{stdout}{}", text(&out.stderr));
    assert!(
        stdout.contains("found 18 servo(s); expected 18"),
        "{stdout}"
    );
    assert!(!stdout.contains("collision"), "{stdout}");
}

#[test]
fn walk_refuses_the_start_with_the_collision() {
    let emu = Emulator::start(&["--id-reset", "8@0"]);
    let out = emu.run(&["walk", "--duration", "1"]);
    let stderr = text(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{stderr}");
    assert!(
        stderr.contains("hexapod: start refused: ID collision at id 1"),
        "{stderr}"
    );
    assert!(!stderr.contains("torque on"), "{stderr}");
}
