//! `hexapod`: the robot-side command.
//!
//! - `hexapod scan`: the servos on the bus (id, model, firmware, voltage, temperature).
//! - `hexapod pose stand|sit|relax`: move slowly to a pose from wherever the legs are.
//! - `hexapod walk`: the fixed CPG controller (flags, stdin lines, or a command script).
//! - `hexapod replay --policy FILE`: a policy exported by `train/` drives the core.
//! - `hexapod calibrate --out FILE`: mounting offsets and a sign check from two held poses.
//! - `hexapod sysid --log FILE`: chirps and steps, one leg at a time, for the servo fit.
//! - `hexapod emulate` opens a pseudo-terminal, prints its device path on the first line of
//!   stdout, and behaves as a bus of AX-12A servos until stopped (Ctrl-C, SIGTERM, or
//!   `--duration`).
//!
//! Exit codes: 0 stopped cleanly, 1 an error (config, port, a servo that does not answer the
//! start), 3 a servo fault (in the loop, or found by the start before any torque is on),
//! 4 the serial port failed during the start or the loop (an unplugged adapter, the
//! emulator gone): the log has a `fault` event and the summary, and the servos, which
//! nothing can reach any more, hold their last goal.

mod robot;
mod thermal_args;

use clap::{Args, Parser, Subcommand};
use hexapod_core::kinematics::RobotGeometry;
use hexapod_emulator::emulator::{
    BrownOut, BusStall, Emulator, Faults, HotServo, ServoMute, ServoReset,
};
use hexapod_emulator::pty::{serve_with, Pty, ServeOptions};
use hexapod_emulator::truth::{Hand, TruthParams};
use std::io::Write;
use std::path::PathBuf;
use std::process::ExitCode;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use thermal_args::ThermalArgs;

#[derive(Parser)]
#[command(
    name = "hexapod",
    version,
    about = "Hexapod robot tools (Dynamixel AX-12A)"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// List the servos on the bus; flag missing ids and factory-reset servos.
    Scan(robot::ScanArgs),
    /// Move slowly to a pose (stand, sit) or switch the torque off (relax).
    Pose(robot::PoseArgs),
    /// Walk with the fixed CPG controller.
    Walk(robot::WalkArgs),
    /// Run an exported policy on the robot.
    Replay(robot::ReplayArgs),
    /// Find each joint's mounting offset and check its sign; write the robot config.
    Calibrate(robot::CalibrateArgs),
    /// Excite the servos (chirps and steps, one leg at a time) for system identification.
    Sysid(robot::SysidArgs),
    /// Emulate a bus of AX-12A servos on a pseudo-terminal.
    Emulate(Box<EmulateArgs>),
}

#[derive(Args)]
struct EmulateArgs {
    /// Servo ids: ranges and lists, e.g. `1-18` or `1,2,7-9`.
    #[arg(long, default_value = "1-18")]
    ids: String,
    /// Also make a symlink to the device at this path.
    #[arg(long)]
    link: Option<PathBuf>,
    /// Write every packet received and every reply sent, as JSON lines, to this file.
    #[arg(long)]
    record: Option<PathBuf>,
    /// Fraction of replies to drop (0–1).
    #[arg(long, default_value_t = 0.0)]
    drop: f64,
    /// Fraction of replies to send with a corrupt checksum (0–1).
    #[arg(long, default_value_t = 0.0)]
    corrupt: f64,
    /// Extra delay before every reply \[µs].
    #[arg(long, default_value_t = 0)]
    delay_us: u64,
    /// Overload this servo: full load, alarm shutdown while its torque is on.
    #[arg(long)]
    overload: Option<u8>,
    /// Supply voltage \[V] (default 12, or the truth file's).
    #[arg(long)]
    voltage: Option<f64>,
    /// Answer nothing at all.
    #[arg(long)]
    silent: bool,
    /// One servo runs hot, `ID:CELSIUS` (from the start) or `ID:CELSIUS@SYNCS` (once the bus
    /// has carried SYNCS SYNC_WRITEs; the runtime sends one a cycle), e.g. `7:75@100`: at or
    /// above its Temperature Limit (70 °C by default) it reports overheating and turns its
    /// torque off.
    #[arg(long, value_parser = parse_hot)]
    hot: Option<HotServo>,
    /// One servo stops answering once the bus has carried SYNCS SYNC_WRITEs, `ID@SYNCS`,
    /// e.g. `7@125`.
    #[arg(long, value_parser = parse_mute)]
    mute: Option<ServoMute>,
    /// One servo resets once the bus has carried SYNCS SYNC_WRITEs (the runtime sends one a
    /// cycle), `ID@SYNCS`, e.g. `8@500`: torque off, RAM registers at their defaults, EEPROM
    /// kept. Repeat for more.
    #[arg(long, value_parser = parse_servo_reset)]
    reset: Vec<ServoReset>,
    /// A brown-out, `VOLTS@SYNCS+LENGTH`, e.g. `5@500+10`: the supply is VOLTS (under the
    /// servos' 6.0 V minimum) from the SYNCS-th SYNC_WRITE for LENGTH more, then every servo
    /// resets.
    #[arg(long, value_parser = parse_brownout)]
    brownout: Option<BrownOut>,
    /// One servo's EEPROM id becomes 1 as it resets, `ID@SYNCS` (as `--reset`), e.g.
    /// `8@0`: with a servo 1 on the bus, two servos answer id 1. Repeat for more.
    #[arg(long, value_parser = parse_servo_reset)]
    id_reset: Vec<ServoReset>,
    /// A stall of the whole bus, `SYNCS+LENGTH`, e.g. `500+150`: from the SYNCS-th
    /// SYNC_WRITE on, for LENGTH more, no servo answers; then every one answers again.
    #[arg(long, value_parser = parse_stall)]
    stall: Option<BusStall>,
    /// Seed of the fault generator.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Stop after this many seconds (default: run until stopped).
    #[arg(long, value_parser = robot::parse_duration)]
    duration: Option<f64>,
    /// Ground-truth servos (`hexapod_emulator::truth`): a TOML file of their parameters (an empty
    /// file: the sourced defaults). Without it the servos move with the simulation's model.
    #[arg(long)]
    truth: Option<PathBuf>,
    /// Time the wire at this baud rate (10 bits a byte; replies after the return delay
    /// plus their bytes). Default: an untimed wire.
    #[arg(long)]
    baud: Option<u32>,
    /// The ground truth's thermal model (`hexapod_emulator::truth::ThermalParams`).
    #[command(flatten)]
    thermal: ThermalArgs,
    /// Read a person's hand from stdin (with `--truth`), one line at a time:
    /// `hold COXA FEMUR TIBIA` (joint angles in degrees, every leg: the joints whose torque
    /// is off are held there) or `release`.
    #[arg(long, requires = "truth")]
    hand_stdin: bool,
}

/// One line of `--hand-stdin`.
fn parse_hand(line: &str) -> Result<Hand, String> {
    let words: Vec<&str> = line.split_whitespace().collect();
    match words.as_slice() {
        ["release"] => Ok(Hand::Off),
        ["hold", a, b, c] => {
            let mut q = [0.0; 3];
            for (k, w) in [a, b, c].iter().enumerate() {
                let v: f64 = w
                    .parse()
                    .ok()
                    .filter(|v: &f64| (-180.0..=180.0).contains(v))
                    .ok_or_else(|| {
                        format!("hand: {w:?} is not an angle in -180 ..= 180 degrees")
                    })?;
                q[k] = v.to_radians();
            }
            Ok(Hand::Hold(q))
        }
        _ => Err(format!(
            "hand: {line:?}: expected `hold COXA FEMUR TIBIA` (degrees) or `release`"
        )),
    }
}

/// Parses `1-18` or `1,2,7-9` into ids, each 0–253.
fn parse_ids(text: &str) -> Result<Vec<u8>, String> {
    let mut ids = Vec::new();
    for part in text.split(',').map(str::trim).filter(|p| !p.is_empty()) {
        let (a, b) = match part.split_once('-') {
            Some((a, b)) => (a.trim(), b.trim()),
            None => (part, part),
        };
        let parse = |s: &str| -> Result<u8, String> {
            s.parse::<u8>()
                .ok()
                .filter(|v| *v <= 253)
                .ok_or_else(|| format!("--ids: {s:?} is not an id in 0 ..= 253"))
        };
        let (a, b) = (parse(a)?, parse(b)?);
        if a > b {
            return Err(format!("--ids: range {part:?} is empty"));
        }
        ids.extend(a..=b);
    }
    ids.sort_unstable();
    ids.dedup();
    if ids.is_empty() {
        return Err("--ids: no ids given".into());
    }
    Ok(ids)
}

/// `ID<sep>VALUE` with the id in 0 ..= 253 and the value in `lo ..= hi`.
fn id_and_value(text: &str, sep: char, what: &str, lo: f64, hi: f64) -> Result<(u8, f64), String> {
    let (id, v) = text
        .split_once(sep)
        .ok_or_else(|| format!("{text:?}: expected ID{sep}{what}"))?;
    let id = id
        .trim()
        .parse::<u8>()
        .ok()
        .filter(|i| *i <= 253)
        .ok_or_else(|| format!("{text:?}: the id must be in 0 ..= 253"))?;
    let v = v
        .trim()
        .parse::<f64>()
        .ok()
        .filter(|v| (lo..=hi).contains(v))
        .ok_or_else(|| format!("{text:?}: {what} must be a number in {lo} ..= {hi}"))?;
    Ok((id, v))
}

/// Largest SYNC_WRITE count of a scheduled fault (over 230 days at 50 Hz).
const MAX_SYNCS: u64 = 1_000_000_000;

/// A SYNC_WRITE count in `0 ..= MAX_SYNCS`, `what` naming it in the message.
fn syncs(text: &str, what: &str, whole: &str) -> Result<u64, String> {
    text.trim()
        .parse::<u64>()
        .ok()
        .filter(|n| *n <= MAX_SYNCS)
        .ok_or_else(|| format!("{whole:?}: {what} must be a whole number in 0 ..= {MAX_SYNCS}"))
}

fn parse_servo_reset(text: &str) -> Result<ServoReset, String> {
    let (id, n) = text
        .split_once('@')
        .ok_or_else(|| format!("{text:?}: expected ID@SYNCS"))?;
    let id = id
        .trim()
        .parse::<u8>()
        .ok()
        .filter(|i| *i <= 253)
        .ok_or_else(|| format!("{text:?}: the id must be in 0 ..= 253"))?;
    Ok(ServoReset {
        id,
        after_syncs: syncs(n, "SYNCS", text)?,
    })
}

fn parse_hot(text: &str) -> Result<HotServo, String> {
    let (spec, after_syncs) = match text.split_once('@') {
        Some((spec, n)) => (spec, syncs(n, "SYNCS", text)?),
        None => (text, 0),
    };
    let (id, celsius) = id_and_value(spec, ':', "CELSIUS", 0.0, 255.0)?;
    Ok(HotServo {
        id,
        celsius,
        after_syncs,
    })
}

fn parse_mute(text: &str) -> Result<ServoMute, String> {
    let r = parse_servo_reset(text)?;
    Ok(ServoMute {
        id: r.id,
        after_syncs: r.after_syncs,
    })
}

/// Highest supply voltage of a brown-out \[V]: under the AX-12A's 6.0 V minimum.
const MAX_BROWNOUT_V: f64 = 5.9;

fn parse_brownout(text: &str) -> Result<BrownOut, String> {
    let expected = || format!("{text:?}: expected VOLTS@SYNCS+LENGTH");
    let (v, rest) = text.split_once('@').ok_or_else(expected)?;
    let (at, len) = rest.split_once('+').ok_or_else(expected)?;
    let volts = v
        .trim()
        .parse::<f64>()
        .ok()
        .filter(|v| (0.0..=MAX_BROWNOUT_V).contains(v))
        .ok_or_else(|| format!("{text:?}: VOLTS must be a number in 0 ..= {MAX_BROWNOUT_V}"))?;
    Ok(BrownOut {
        volts,
        after_syncs: syncs(at, "SYNCS", text)?,
        syncs: syncs(len, "LENGTH", text)?,
    })
}

fn parse_stall(text: &str) -> Result<BusStall, String> {
    let (at, len) = text
        .split_once('+')
        .ok_or_else(|| format!("{text:?}: expected SYNCS+LENGTH"))?;
    Ok(BusStall {
        after_syncs: syncs(at, "SYNCS", text)?,
        syncs: syncs(len, "LENGTH", text)?,
    })
}

fn fraction(name: &str, v: f64) -> Result<f64, String> {
    if (0.0..=1.0).contains(&v) {
        Ok(v)
    } else {
        Err(format!("--{name} = {v} is out of range: allowed 0 ..= 1"))
    }
}

fn emulate(a: EmulateArgs) -> Result<(), String> {
    let ids = parse_ids(&a.ids)?;
    if let Some(v) = a.voltage.filter(|v| !(0.0..=30.0).contains(v)) {
        return Err(format!("--voltage = {v} is out of range: allowed 0 ..= 30"));
    }
    if let Some(b) = a.baud.filter(|b| !(9_600..=4_500_000).contains(b)) {
        return Err(format!(
            "--baud = {b} is out of range: allowed 9600 ..= 4500000"
        ));
    }
    let truth = match &a.truth {
        Some(p) => {
            let text = hexapod_core::files::read_text(p)
                .map_err(|e| format!("--truth {}: {e}", p.display()))?;
            Some(
                TruthParams::from_toml_str(&text)
                    .map_err(|e| format!("--truth {}: {e}", p.display()))?,
            )
        }
        None => None,
    };
    let faults = Faults {
        drop_fraction: fraction("drop", a.drop)?,
        corrupt_fraction: fraction("corrupt", a.corrupt)?,
        delay_us: a.delay_us,
        overload_id: a.overload,
        supply_voltage: a
            .voltage
            .or(if truth.is_some() { None } else { Some(12.0) }),
        silent: a.silent,
        hot: a.hot,
        mute: a.mute,
        resets: a.reset,
        brownout: a.brownout,
        id_resets: a.id_reset,
        stall: a.stall,
        seed: a.seed,
    };
    let mut emu = match truth {
        Some(t) => Emulator::with_truth(&ids, faults, t, RobotGeometry::paper()),
        None => Emulator::new(&ids, faults),
    };
    emu.set_thermal(a.thermal.params())
        .map_err(|e| format!("--thermal: {e}"))?;
    let mut pty = Pty::open().map_err(|e| e.to_string())?;
    if let Some(link) = &a.link {
        let _ = std::fs::remove_file(link);
        std::os::unix::fs::symlink(&pty.path, link)
            .map_err(|e| format!("--link {}: {e}", link.display()))?;
    }
    let mut record = match &a.record {
        Some(p) => Some(std::io::BufWriter::new(
            std::fs::File::create(p).map_err(|e| format!("--record {}: {e}", p.display()))?,
        )),
        None => None,
    };
    {
        let mut out = std::io::stdout().lock();
        writeln!(out, "{}", pty.path).map_err(|e| e.to_string())?;
        out.flush().map_err(|e| e.to_string())?;
    }
    let stop = Arc::new(AtomicBool::new(false));
    let s = stop.clone();
    ctrlc::set_handler(move || s.store(true, Ordering::Relaxed)).map_err(|e| e.to_string())?;
    if let Some(d) = a.duration {
        let s = stop.clone();
        std::thread::spawn(move || {
            std::thread::sleep(std::time::Duration::from_secs_f64(d.max(0.0)));
            s.store(true, Ordering::Relaxed);
        });
    }
    let hand = Arc::new(Mutex::new(Hand::Off));
    if a.hand_stdin {
        let h = hand.clone();
        std::thread::spawn(move || {
            for line in std::io::stdin().lines() {
                let Ok(line) = line else { break };
                if line.trim().is_empty() {
                    continue;
                }
                match parse_hand(&line) {
                    Ok(v) => {
                        if let Ok(mut g) = h.lock() {
                            *g = v;
                        }
                        eprintln!("hand: {}", line.trim());
                    }
                    Err(e) => eprintln!("{e}"),
                }
            }
        });
    }
    let rec: Option<&mut dyn Write> = record.as_mut().map(|w| w as &mut dyn Write);
    let options = ServeOptions {
        baud: a.baud,
        hand: a.hand_stdin.then_some(&*hand),
    };
    let result =
        serve_with(&mut emu, &mut pty.master, &stop, rec, &options).map_err(|e| e.to_string());
    if let Some(link) = &a.link {
        let _ = std::fs::remove_file(link);
    }
    if let Some(t) = emu.truth() {
        if let Some(th) = t.thermal() {
            let (k, peak) = (0..t.params().ids.len())
                .map(|k| (k, th.peak_c(k)))
                .fold((0, f64::NEG_INFINITY), |a, b| if b.1 > a.1 { b } else { a });
            eprintln!(
                "hexapod emulate: thermal: {} overheating alarms, hottest servo {} at {peak:.1} °C",
                emu.overheats(),
                t.params().ids[k]
            );
        }
    }
    eprintln!("hexapod emulate: stopped");
    result
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Scan(a) => return robot::scan(a),
        Command::Pose(a) => return robot::pose(a),
        Command::Walk(a) => return robot::walk(a),
        Command::Replay(a) => return robot::replay(a),
        Command::Calibrate(a) => return robot::calibrate(a),
        Command::Sysid(a) => return robot::sysid(a),
        Command::Emulate(a) => emulate(*a),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("hexapod: {e}");
            ExitCode::FAILURE
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn id_lists() {
        assert_eq!(parse_ids("1-18").unwrap(), (1..=18).collect::<Vec<u8>>());
        assert_eq!(parse_ids("7, 1-3,2").unwrap(), vec![1, 2, 3, 7]);
        assert!(parse_ids("254").is_err());
        assert!(parse_ids("5-2").is_err());
        assert!(parse_ids("").is_err());
        assert!(fraction("drop", 1.5).is_err());
    }

    #[test]
    fn resets_and_brownouts_are_scheduled_by_sync_writes_and_bad_ones_name_the_part() {
        assert_eq!(
            parse_servo_reset("8@500"),
            Ok(ServoReset {
                id: 8,
                after_syncs: 500
            })
        );
        assert_eq!(
            parse_brownout("5@500+10"),
            Ok(BrownOut {
                volts: 5.0,
                after_syncs: 500,
                syncs: 10
            })
        );
        for (bad, why) in [
            ("8", "expected ID@SYNCS"),
            ("254@3", "the id must be in 0 ..= 253"),
            ("8@2.5", "SYNCS must be a whole number in 0 ..= 1000000000"),
            ("8@-1", "SYNCS must be a whole number"),
            ("8@1000000001", "SYNCS must be a whole number"),
        ] {
            let e = parse_servo_reset(bad).unwrap_err();
            assert!(e.contains(why), "{bad}: {e}");
        }
        for (bad, why) in [
            ("5@500", "expected VOLTS@SYNCS+LENGTH"),
            ("7@500+10", "VOLTS must be a number in 0 ..= 5.9"),
            ("nan@500+10", "VOLTS must be a number"),
            ("5@x+10", "SYNCS must be a whole number"),
            ("5@500+-3", "LENGTH must be a whole number"),
        ] {
            let e = parse_brownout(bad).unwrap_err();
            assert!(e.contains(why), "{bad}: {e}");
        }
        let cli = Cli::try_parse_from([
            "hexapod",
            "emulate",
            "--reset",
            "3@10",
            "--reset",
            "9@20",
            "--id-reset",
            "8@0",
            "--brownout",
            "4.5@30+5",
            "--stall",
            "40+150",
        ])
        .unwrap();
        let Command::Emulate(a) = cli.command else {
            panic!("not emulate")
        };
        assert_eq!(a.reset.len(), 2);
        assert_eq!(a.id_reset[0].id, 8);
        assert_eq!(a.brownout.map(|b| b.end_syncs()), Some(35));
        assert_eq!(
            a.stall,
            Some(BusStall {
                after_syncs: 40,
                syncs: 150
            })
        );
        for (bad, why) in [
            ("40", "expected SYNCS+LENGTH"),
            ("x+3", "SYNCS must be a whole number"),
            ("3+-1", "LENGTH must be a whole number"),
        ] {
            let e = parse_stall(bad).unwrap_err();
            assert!(e.contains(why), "{bad}: {e}");
        }
    }

    #[test]
    fn hot_and_mute_are_scheduled_by_sync_writes_and_bad_ones_name_the_part() {
        assert_eq!(
            parse_hot("8:75@150"),
            Ok(HotServo {
                id: 8,
                celsius: 75.0,
                after_syncs: 150
            })
        );
        assert_eq!(parse_hot("8:67").map(|h| h.after_syncs), Ok(0));
        assert_eq!(
            parse_mute("8@125"),
            Ok(ServoMute {
                id: 8,
                after_syncs: 125
            })
        );
        for (bad, why) in [
            ("8:75@2.5", "SYNCS must be a whole number"),
            ("8:300", "CELSIUS must be a number in 0 ..= 255"),
            ("8", "expected ID:CELSIUS"),
        ] {
            let e = parse_hot(bad).unwrap_err();
            assert!(e.contains(why), "{bad}: {e}");
        }
        for (bad, why) in [
            ("8@2.5", "SYNCS must be a whole number"),
            ("8", "expected ID@SYNCS"),
        ] {
            let e = parse_mute(bad).unwrap_err();
            assert!(e.contains(why), "{bad}: {e}");
        }
    }

    #[test]
    fn the_thermal_flags_need_truth_and_thermal_and_default_to_the_models() {
        let parse = |args: &[&str]| {
            let mut all = vec!["hexapod", "emulate"];
            all.extend_from_slice(args);
            Cli::try_parse_from(all).map(|cli| match cli.command {
                Command::Emulate(a) => a.thermal.params(),
                _ => panic!("not emulate"),
            })
        };
        assert_eq!(parse(&["--truth", "t.toml"]).unwrap(), None);
        assert_eq!(
            parse(&["--truth", "t.toml", "--thermal"]).unwrap(),
            Some(hexapod_emulator::truth::ThermalParams::default())
        );
        let p = parse(&[
            "--truth",
            "t.toml",
            "--thermal",
            "--ambient-c",
            "35",
            "--heat-scale",
            "40",
            "--thermal-time-scale",
            "10",
        ])
        .unwrap()
        .unwrap();
        assert_eq!(
            (p.ambient_c, p.heat_scale, p.time_scale),
            (35.0, 40.0, 10.0)
        );
        assert_eq!(
            p.heat_capacity_j_per_c,
            hexapod_emulator::truth::ThermalParams::default().heat_capacity_j_per_c
        );
        // No model without the ground truth; no parameter without the model.
        assert!(parse(&["--thermal"]).is_err());
        assert!(parse(&["--truth", "t.toml", "--heat-scale", "3"]).is_err());
    }

    #[test]
    fn durations_are_finite_and_bounded_and_scan_stops_below_the_broadcast_id() {
        assert_eq!(robot::parse_duration("2.5"), Ok(2.5));
        for bad in ["inf", "nan", "-1", "1e7", "x", ""] {
            let e = robot::parse_duration(bad).unwrap_err();
            assert!(
                e.contains("out of range: allowed 0 ..= 1000000"),
                "{bad}: {e}"
            );
        }
        for args in [
            &["hexapod", "emulate", "--duration", "inf"][..],
            &["hexapod", "walk", "--duration", "nan"][..],
            &["hexapod", "replay", "--policy", "p", "--duration", "inf"][..],
            &["hexapod", "scan", "--max-id", "254"][..],
        ] {
            assert!(Cli::try_parse_from(args).is_err(), "{args:?}");
        }
        assert!(Cli::try_parse_from(["hexapod", "scan", "--max-id", "253"]).is_ok());
    }
}
