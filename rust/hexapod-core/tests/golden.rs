//! The golden trace: the committed command script gives the same servo goals, bit for bit,
//! on every run and platform, and the same joint-angle bits (an FNV-1a digest).
//!
//! To re-bless after an intended change: `HEXAPOD_BLESS=1 cargo test -p hexapod-core --test golden`,
//! then review the diff of `tests/golden/` before committing it.

#![allow(clippy::unwrap_used, clippy::expect_used)] // test code

use hexapod_core::controller::Controller;
use hexapod_core::script;
use std::fmt::Write;
use std::path::PathBuf;

const DURATION_S: f64 = 12.0;
const DT_S: f64 = 0.02;

fn golden_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/golden")
}

fn fnv1a(hash: &mut u64, x: f64) {
    for b in x.to_bits().to_le_bytes() {
        *hash ^= u64::from(b);
        *hash = hash.wrapping_mul(0x100_0000_01b3);
    }
}

fn trace() -> (String, String) {
    let text = std::fs::read_to_string(golden_dir().join("script.csv")).unwrap();
    let entries = script::parse(&text).unwrap();
    let mut c = Controller::paper().unwrap();
    let mut goals = String::from("# tick, then position:speed for servos 1..18\n");
    let mut digest = 0xcbf2_9ce4_8422_2325u64;
    let mut tick = 0usize;
    script::run(&mut c, &entries, DURATION_S, DT_S, |o| {
        tick += 1;
        write!(goals, "{tick}").unwrap();
        for g in &o.servo_goals {
            write!(goals, ",{}:{}", g.position, g.speed).unwrap();
        }
        goals.push('\n');
        for leg in 0..6 {
            for j in 0..3 {
                fnv1a(&mut digest, o.joint_angles_rad[leg][j]);
                fnv1a(&mut digest, o.joint_velocities_rad_s[leg][j]);
            }
            for k in 0..3 {
                fnv1a(&mut digest, o.foot_positions_m[leg][k]);
            }
        }
    })
    .unwrap();
    (goals, format!("{digest:016x}\n"))
}

#[test]
fn golden_servo_goals_and_digest() {
    let (goals, digest) = trace();
    // Two runs in one process agree.
    assert_eq!(trace(), (goals.clone(), digest.clone()));
    let dir = golden_dir();
    if std::env::var_os("HEXAPOD_BLESS").is_some() {
        std::fs::write(dir.join("servo_goals.csv"), &goals).unwrap();
        std::fs::write(dir.join("digest.txt"), &digest).unwrap();
    }
    let want_goals = std::fs::read_to_string(dir.join("servo_goals.csv"))
        .expect("tests/golden/servo_goals.csv missing: run with HEXAPOD_BLESS=1 once");
    let want_digest = std::fs::read_to_string(dir.join("digest.txt")).unwrap();
    assert_eq!(goals.lines().count(), 1 + (DURATION_S / DT_S) as usize);
    for (n, (got, want)) in goals.lines().zip(want_goals.lines()).enumerate() {
        assert_eq!(got, want, "servo goals differ at line {n}");
    }
    assert_eq!(goals.lines().count(), want_goals.lines().count());
    assert_eq!(digest, want_digest, "joint-angle digest differs");
}

#[test]
fn bad_scripts_are_rejected_with_the_line() {
    let e = script::parse("0, tripod, 0.04, 0.02, 0, 0\n").unwrap_err();
    assert!(e.to_string().contains("script line 1"), "{e}");
    let e = script::parse("0, trot, 0.04, 0.02, 0, 0, 1\n").unwrap_err();
    assert!(e.to_string().contains("unknown gait \"trot\""), "{e}");
    let e = script::parse("1, tripod, 0.04, 0.02, 0, 0, 1\n0.5, tripod, 0.04, 0.02, 0, 0, 1\n")
        .unwrap_err();
    assert!(e.to_string().contains("script line 2"), "{e}");
    let e = script::parse("0, tripod, x, 0.02, 0, 0, 1\n").unwrap_err();
    assert!(e.to_string().contains("step_size_m = \"x\""), "{e}");
    // Parsed but out of range: run refuses before the first tick.
    let entries = script::parse("0, tripod, 0.5, 0.02, 0, 0, 1\n").unwrap();
    let mut c = Controller::paper().unwrap();
    let mut ticks = 0;
    let e = script::run(&mut c, &entries, 1.0, 0.02, |_| ticks += 1).unwrap_err();
    assert!(
        e.to_string().contains("command.step_size_m[0] = 0.5"),
        "{e}"
    );
    assert_eq!(ticks, 0);
}
