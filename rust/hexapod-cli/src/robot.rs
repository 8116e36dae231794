//! The robot subcommands: `scan`, `pose`, `walk`, `replay`.

use clap::{Args, ValueEnum};
use dynamixel::bus::Probe;
use dynamixel::control_table;
use hexapod_core::controller::{Command, Posture};
use hexapod_core::gait::Gait;
use hexapod_core::policy::Policy;
use hexapod_core::{JOINT_NAMES, LEG_NAMES};
use hexapod_robot::config::RobotConfig;
use hexapod_robot::excitation;
use hexapod_robot::log::TelemetryLog;
use hexapod_robot::replay::{PolicySource, DEFAULT_TASK_COMMAND};
use hexapod_robot::runtime::{pose_angles, CommandSource, Outcome, Runtime};
use hexapod_robot::source::{stdin_lines, FlagSource, ScriptSource};
use hexapod_robot::Error;
use std::path::PathBuf;
use std::process::ExitCode;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

/// Exit code of a servo fault (in the loop, or found by the start before any torque).
pub const EXIT_FAULT: u8 = 3;
/// Exit code of a serial port that failed (unplugged adapter, emulator gone) during the
/// start or the loop: nothing more can be sent, the servos hold their last goal.
pub const EXIT_BUS_LOST: u8 = 4;

/// Longest `--duration` \[s] (about 11.6 days); leave the flag out to run until stopped.
pub const MAX_DURATION_S: f64 = 1.0e6;

/// `--duration`: a number of seconds in `0 ..= MAX_DURATION_S` (not NaN, not infinite).
pub fn parse_duration(text: &str) -> Result<f64, String> {
    match text.trim().parse::<f64>() {
        Ok(v) if (0.0..=MAX_DURATION_S).contains(&v) => Ok(v),
        _ => Err(format!(
            "{text:?} is out of range: allowed 0 ..= {MAX_DURATION_S} seconds \
             (leave --duration out to run until stopped)"
        )),
    }
}

/// Attempts per register read of `scan`, and PINGs of an id before it counts as silent (or,
/// every one garbled, as an ID collision).
const SCAN_ATTEMPTS: usize = 3;

/// Options of every robot subcommand.
#[derive(Args, Clone)]
pub struct Common {
    /// Serial device (a U2D2 or USB2AX adapter, an HC-05 link, or `hexapod emulate`'s pty);
    /// overrides the config's `port`.
    #[arg(long)]
    pub port: Option<String>,
    /// Robot config (TOML); default: the paper's robot.
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Write the telemetry log (JSON lines) to this file.
    #[arg(long)]
    pub log: Option<PathBuf>,
}

/// `hexapod scan`.
#[derive(Args)]
pub struct ScanArgs {
    #[command(flatten)]
    common: Common,
    /// Highest id to ping (0–253; 254 is the broadcast id, which no servo answers).
    #[arg(long, default_value_t = 253, value_parser = clap::value_parser!(u8).range(0..=253))]
    max_id: u8,
}

/// The poses.
#[derive(Clone, Copy, ValueEnum)]
pub enum PoseName {
    /// The stance of the gait (the geometry's body height).
    Stand,
    /// Body lowered to `sit_height_m`.
    Sit,
    /// Torque off.
    Relax,
}

/// `hexapod pose`.
#[derive(Args)]
pub struct PoseArgs {
    /// Which pose.
    pose: PoseName,
    #[command(flatten)]
    common: Common,
}

/// The command flags of `walk`.
#[derive(Args, Clone)]
pub struct CommandArgs {
    /// Gait: wave, tetrapod, rice, tripod, or four_leg:A,B (legs A and B parked, e.g.
    /// four_leg:LF,LM).
    #[arg(long, default_value = "tripod")]
    gait: String,
    /// Step size \[m] (all legs).
    #[arg(long, default_value_t = 0.04)]
    step_size: f64,
    /// Step height \[m].
    #[arg(long, default_value_t = 0.03)]
    step_height: f64,
    /// Direction of travel \[rad] (0 forward, π/2 left).
    #[arg(long, default_value_t = 0.0, allow_hyphen_values = true)]
    direction: f64,
    /// Turn, −1 (right on the spot) … 1 (left on the spot).
    #[arg(long, default_value_t = 0.0, allow_hyphen_values = true)]
    turn: f64,
    /// Stepping frequency \[Hz].
    #[arg(long, default_value_t = 1.0)]
    frequency: f64,
    /// Body height change \[m] (+ raises the body).
    #[arg(long, default_value_t = 0.0, allow_hyphen_values = true)]
    body_height: f64,
    /// Body shift `X,Y` \[m] in the body frame (the feet move the other way).
    #[arg(long, value_parser = parse_pair, default_value = "0,0", allow_hyphen_values = true)]
    body_shift: [f64; 2],
    /// Radial foot placement \[m]: one value for all legs or six comma-separated.
    #[arg(long, value_parser = parse_legs, default_value = "0", allow_hyphen_values = true)]
    foot_radial: [f64; 6],
    /// Tangential foot placement \[m] (counter-clockwise about the body): one or six values.
    #[arg(long, value_parser = parse_legs, default_value = "0", allow_hyphen_values = true)]
    foot_tangential: [f64; 6],
}

/// Comma-separated numbers.
fn numbers(v: &str) -> Result<Vec<f64>, String> {
    v.split(',')
        .map(|t| {
            t.trim()
                .parse::<f64>()
                .map_err(|_| format!("{t:?} is not a number"))
        })
        .collect()
}

/// `X,Y` as two numbers.
fn parse_pair(v: &str) -> Result<[f64; 2], String> {
    match numbers(v)?.as_slice() {
        [x, y] => Ok([*x, *y]),
        _ => Err(format!("{v:?}: expected two comma-separated numbers X,Y")),
    }
}

/// One number for all six legs, or six comma-separated.
fn parse_legs(v: &str) -> Result<[f64; 6], String> {
    match numbers(v)?.as_slice() {
        [x] => Ok([*x; 6]),
        [a, b, c, d, e, f] => Ok([*a, *b, *c, *d, *e, *f]),
        _ => Err(format!(
            "{v:?}: expected one or six comma-separated numbers"
        )),
    }
}

/// `hexapod walk`.
#[derive(Args)]
pub struct WalkArgs {
    #[command(flatten)]
    common: Common,
    #[command(flatten)]
    command: CommandArgs,
    /// Also read commands from stdin, one per line: `key=value` pairs (gait, step_size,
    /// step_height, direction, direction_deg, turn, frequency, body_height, body_shift (x,y),
    /// foot_radial, foot_tangential; six comma-separated values for per-leg values), e.g. `gait=wave step_size=0.03 frequency=0.8`; an empty line keeps alive; `stop` stops. The
    /// watchdog then applies and EOF stops.
    #[arg(long)]
    stdin: bool,
    /// Run a command script (CSV, `hexapod_core::script`) instead of the flags.
    #[arg(long, conflicts_with = "stdin")]
    script: Option<PathBuf>,
    /// Stop after this many seconds (a script's default: its last time + 2 s).
    #[arg(long, value_parser = parse_duration)]
    duration: Option<f64>,
}

/// `hexapod calibrate`.
#[derive(Args)]
pub struct CalibrateArgs {
    #[command(flatten)]
    common: Common,
    /// Write the calibrated robot config here (the input config with the offsets found).
    #[arg(long)]
    out: PathBuf,
    /// Position reads per servo and pose.
    #[arg(long, default_value_t = 8, value_parser = clap::value_parser!(u16).range(1..=100))]
    samples: u16,
}

/// `hexapod calibrate`: offsets and sign check from two held poses (see
/// `hexapod_robot::calibrate`); writes `--out` only when every servo passed.
pub fn calibrate(a: CalibrateArgs) -> ExitCode {
    let run = || -> Result<Outcome, Error> {
        let cfg = config(&a.common)?;
        let mut rt = open_with(cfg.clone(), &a.common)?;
        rt.read_positions()?;
        let params = hexapod_robot::calibrate::CalibrationParams {
            samples: usize::from(a.samples),
            ..Default::default()
        };
        let stdin = std::io::stdin();
        let mut input = stdin.lock();
        let mut out = std::io::stdout();
        let map = hexapod_robot::calibrate::calibrate(&mut rt, &params, &mut input, &mut out)
            .map_err(|e| Error::input("calibration", e))?;
        let text = hexapod_robot::calibrate::config_with(&cfg, map)?;
        let tmp = a.out.with_extension("toml.partial");
        std::fs::write(&tmp, text)
            .and_then(|()| std::fs::rename(&tmp, &a.out))
            .map_err(|e| Error::input(format!("--out {}", a.out.display()), e))?;
        println!("calibrated config written to {}", a.out.display());
        Ok(Outcome::Stopped)
    };
    exit(run())
}

/// `hexapod sysid`.
#[derive(Args)]
pub struct SysidArgs {
    #[command(flatten)]
    common: Common,
    /// Legs to excite, one at a time: names (LF, LM, LR, RR, RM, RF), comma-separated.
    #[arg(long, default_value = "LF,LM,LR,RR,RM,RF")]
    legs: String,
    /// Amplitude of the chirps and steps \[degrees] (1–25).
    #[arg(long, default_value_t = excitation::DEFAULT_AMPLITUDE_DEG)]
    amplitude_deg: f64,
    /// Largest moving speed sent [rad/s] (0.1–6).
    #[arg(long, default_value_t = excitation::DEFAULT_MAX_SPEED_RAD_S)]
    max_speed: f64,
    /// Chirp length per joint \[s].
    #[arg(long, default_value_t = excitation::DEFAULT_CHIRP_S)]
    chirp_s: f64,
    /// Steps per joint.
    #[arg(long, default_value_t = excitation::DEFAULT_STEPS)]
    steps: usize,
}

/// `hexapod sysid`: chirps and steps, one leg at a time, with the body on a stand; the
/// telemetry log (`--log`) is what `python -m hexapod_env.sysid` fits.
pub fn sysid(a: SysidArgs) -> ExitCode {
    let run = || -> Result<Outcome, Error> {
        let mut legs = Vec::new();
        for name in a.legs.split(',').map(str::trim).filter(|n| !n.is_empty()) {
            let leg = LEG_NAMES
                .iter()
                .position(|l| l.eq_ignore_ascii_case(name))
                .ok_or_else(|| {
                    Error::input(
                        "--legs",
                        format!("{name:?} is not a leg: allowed {LEG_NAMES:?}"),
                    )
                })?;
            legs.push(leg);
        }
        let params = excitation::SysidParams {
            legs,
            amplitude_deg: a.amplitude_deg,
            max_speed_rad_s: a.max_speed,
            chirp_s: a.chirp_s,
            steps: a.steps,
            ..Default::default()
        };
        // Checked before the port is opened: a bad flag moves nothing.
        params.validate()?;
        if a.common.log.is_none() {
            return Err(Error::input(
                "sysid",
                "--log FILE is required (the fit reads it)",
            ));
        }
        let stop = stop_flag()?;
        let mut rt = open(&a.common)?;
        match rt.sysid(&params, &stop)? {
            Some(f) => Ok(Outcome::Fault(f)),
            None => Ok(Outcome::Stopped),
        }
    };
    exit(run())
}

/// `hexapod replay`.
#[derive(Args)]
pub struct ReplayArgs {
    #[command(flatten)]
    common: Common,
    /// Policy file written by `python -m train.export`.
    #[arg(long)]
    policy: PathBuf,
    /// Task command: forward speed [m/s] in the body frame.
    #[arg(long, default_value_t = DEFAULT_TASK_COMMAND[0], allow_hyphen_values = true)]
    vx: f64,
    /// Task command: left speed [m/s].
    #[arg(long, default_value_t = DEFAULT_TASK_COMMAND[1], allow_hyphen_values = true)]
    vy: f64,
    /// Task command: yaw rate [rad/s].
    #[arg(long, default_value_t = DEFAULT_TASK_COMMAND[2], allow_hyphen_values = true)]
    yaw: f64,
    /// Also read `vx= vy= yaw=` (and `stop`) from stdin; EOF stops.
    #[arg(long)]
    stdin: bool,
    /// Stop after this many seconds.
    #[arg(long, value_parser = parse_duration)]
    duration: Option<f64>,
}

fn stop_flag() -> Result<Arc<AtomicBool>, Error> {
    let stop = Arc::new(AtomicBool::new(false));
    let s = stop.clone();
    // Ctrl-C and SIGTERM (the `termination` feature) both ask for a clean stop.
    ctrlc::set_handler(move || s.store(true, Ordering::Relaxed))
        .map_err(|e| Error::input("signal handler", e))?;
    Ok(stop)
}

fn config(common: &Common) -> Result<RobotConfig, Error> {
    RobotConfig::load(common.config.as_deref())
}

fn open(common: &Common) -> Result<Runtime, Error> {
    open_with(config(common)?, common)
}

/// Opens the port with a config already loaded (and checked against the arguments).
fn open_with(cfg: RobotConfig, common: &Common) -> Result<Runtime, Error> {
    let log = match &common.log {
        Some(p) => Some(TelemetryLog::create(p).map_err(Error::Log)?),
        None => None,
    };
    Runtime::open(cfg, common.port.as_deref(), log)
}

fn exit(outcome: Result<Outcome, Error>) -> ExitCode {
    match outcome {
        Ok(Outcome::Stopped) => ExitCode::SUCCESS,
        Ok(Outcome::Fault(f)) => {
            eprintln!("hexapod: stopped by a fault: {f}");
            ExitCode::from(EXIT_FAULT)
        }
        Err(e @ Error::StartFault(_)) => {
            eprintln!("hexapod: {e}");
            ExitCode::from(EXIT_FAULT)
        }
        Err(e @ Error::BusStall { .. }) => {
            eprintln!("hexapod: {e}");
            ExitCode::from(EXIT_BUS_LOST)
        }
        Err(Error::Bus(e)) if e.is_port_failure() => {
            eprintln!("hexapod: bus lost: {e}; the servos hold their last goal");
            ExitCode::from(EXIT_BUS_LOST)
        }
        Err(e) => {
            eprintln!("hexapod: {e}");
            ExitCode::FAILURE
        }
    }
}

/// `hexapod scan`: every id that answers, with model, firmware, voltage and temperature, and
/// every id that more than one servo answers (an ID collision: each PING garbled).
pub fn scan(a: ScanArgs) -> ExitCode {
    let run = || -> Result<Outcome, Error> {
        let mut rt = open(&a.common)?;
        let expected: Vec<u8> = rt
            .config()
            .servo_map()
            .joints
            .iter()
            .map(|j| j.id)
            .collect();
        let mut found = Vec::new();
        let mut collisions = Vec::new();
        println!("id  model  firmware  voltage  temperature  joint");
        for id in 0..=a.max_id {
            match rt.bus().probe(id, SCAN_ATTEMPTS)? {
                Probe::Answers(_) => {}
                Probe::Silent => continue,
                Probe::Collision => {
                    println!(
                        "{id:>3}  ID collision: more than one servo answers id {id} (every reply garbled)"
                    );
                    collisions.push(id);
                    continue;
                }
            }
            // Scanning is not timed: each register gets a few attempts.
            let bus = rt.bus();
            let mut read = |r: &control_table::Register| {
                (0..SCAN_ATTEMPTS).find_map(|_| bus.read_register(id, r).ok())
            };
            let model = read(&control_table::MODEL_NUMBER);
            let fw = read(&control_table::FIRMWARE_VERSION);
            let volts = read(&control_table::PRESENT_VOLTAGE);
            let temp = read(&control_table::PRESENT_TEMPERATURE);
            let delay = read(&control_table::RETURN_DELAY_TIME);
            let cw = read(&control_table::CW_ANGLE_LIMIT);
            let ccw = read(&control_table::CCW_ANGLE_LIMIT);
            let joint = expected
                .iter()
                .position(|e| *e == id)
                .map(|k| format!("{} {}", LEG_NAMES[k / 3], JOINT_NAMES[k % 3]))
                .unwrap_or_else(|| "not in the config".into());
            let show = |v: Option<u16>| v.map_or("?".to_string(), |v| v.to_string());
            println!(
                "{id:>3}  {:>5}  {:>8}  {:>6}  {:>11}  {joint}",
                match model {
                    Some(12) => "AX-12A".to_string(),
                    other => show(other),
                },
                show(fw),
                volts.map_or("?".into(), |v| format!("{:.1} V", ax12::volts(v as u8))),
                temp.map_or("?".into(), |v| format!("{} °C", v)),
            );
            found.push((id, delay, cw, ccw));
        }
        let missing: Vec<u8> = expected
            .iter()
            .copied()
            .filter(|e| !found.iter().any(|f| f.0 == *e))
            .collect();
        println!(
            "found {} servo(s); expected {}",
            found.len(),
            expected.len()
        );
        if let Some(&id) = collisions.first() {
            if !missing.is_empty() {
                println!("missing ids: {missing:?}");
            }
            return Err(Error::IdCollision { id, start: false });
        }
        if !missing.is_empty() {
            println!("missing ids: {missing:?}");
            // A brownout resets an AX-12A to factory defaults: id 1, return delay 250
            // (500 µs), angle limits 0 and 1023.
            if let Some(f) = found.iter().find(|f| f.0 == 1) {
                if f.1 == Some(250) && f.2 == Some(0) && f.3 == Some(1023) {
                    println!(
                        "id 1 has factory-default registers (return delay 250, angle limits 0–1023): \
                         one of the missing servos may have been reset by a brownout"
                    );
                }
            }
            return Err(Error::MissingServos {
                count: missing.len(),
            });
        }
        Ok(Outcome::Stopped)
    };
    exit(run())
}

/// `hexapod pose`: move slowly to a pose from wherever the legs are.
pub fn pose(a: PoseArgs) -> ExitCode {
    let run = || -> Result<Outcome, Error> {
        let stop = stop_flag()?;
        let mut rt = open(&a.common)?;
        match a.pose {
            PoseName::Relax => rt.torque(false)?,
            PoseName::Stand | PoseName::Sit => {
                let h = match a.pose {
                    PoseName::Sit => rt.config().sit_height_m,
                    _ => rt.config().geometry.body_height_m,
                };
                let q = pose_angles(rt.config(), h);
                rt.read_positions()?;
                rt.torque_on_and_move_to(&q, &stop)?;
            }
        }
        Ok(Outcome::Stopped)
    };
    exit(run())
}

fn command_from(c: &CommandArgs) -> Result<Command, Error> {
    Ok(Command {
        gait: Gait::by_name(&c.gait).map_err(|e| Error::input("--gait", e))?,
        step_size_m: [c.step_size; 6],
        step_height_m: [c.step_height; 6],
        direction_rad: c.direction,
        turn: c.turn,
        frequency_hz: c.frequency,
        posture: Posture {
            body_height_m: c.body_height,
            body_shift_m: c.body_shift,
            foot_radial_m: c.foot_radial,
            foot_tangential_m: c.foot_tangential,
        },
    })
}

fn drive(mut rt: Runtime, source: &mut dyn CommandSource) -> Result<Outcome, Error> {
    let stop = stop_flag()?;
    rt.start(&stop)?;
    rt.run(source, &stop)
}

/// `hexapod walk`: the fixed CPG controller on the robot.
pub fn walk(a: WalkArgs) -> ExitCode {
    let run = || -> Result<Outcome, Error> {
        // Flags are checked before the port is opened: a bad command moves nothing.
        let cfg = config(&a.common)?;
        let check = hexapod_core::controller::Controller::new(
            cfg.geometry.clone(),
            cfg.servo_map(),
            hexapod_core::controller::ControllerParams::default(),
        )?;
        if a.script.is_none() {
            check
                .check_command(&command_from(&a.command)?)
                .map_err(|e| Error::input("flags", e))?;
        }
        let rt = open_with(cfg, &a.common)?;
        if let Some(path) = &a.script {
            let text = hexapod_core::files::read_text(path)
                .map_err(|e| Error::input(format!("--script {}", path.display()), e))?;
            let entries = hexapod_core::script::parse(&text)?;
            for (k, e) in entries.iter().enumerate() {
                rt.controller()
                    .check_command(&e.command)
                    .map_err(|err| Error::input(format!("--script entry {k}"), err))?;
            }
            let last = entries.last().map_or(0.0, |e| e.t_s);
            let duration = a.duration.unwrap_or(last + 2.0);
            let mut src = ScriptSource::new(entries, rt.config().period_s(), duration);
            return drive(rt, &mut src);
        }
        let cmd = command_from(&a.command)?;
        let lines = a.stdin.then(stdin_lines);
        let mut src = FlagSource::new(cmd, lines, a.duration);
        drive(rt, &mut src)
    };
    exit(run())
}

/// `hexapod replay`: a trained policy on the robot.
pub fn replay(a: ReplayArgs) -> ExitCode {
    let run = || -> Result<Outcome, Error> {
        // The policy is checked against the config before the port is opened.
        let policy = Policy::load(&a.policy)?;
        let cfg = config(&a.common)?;
        let mut input = FlagSource::new(Command::default(), a.stdin.then(stdin_lines), None);
        input.task = [a.vx, a.vy, a.yaw];
        let mut src = PolicySource::new(policy, &cfg, input, a.duration)
            .map_err(|e| Error::input(format!("--policy {}", a.policy.display()), e))?;
        let rt = open_with(cfg, &a.common)?;
        let out = drive(rt, &mut src);
        eprintln!(
            "policy: {} actions, {} decisions without a valid action, longest inference {:.1} µs",
            src.actions, src.failures, src.act_max_us
        );
        out
    };
    exit(run())
}
