//! Random stdin lines against a shadow controller: an independent reading of the line
//! format and the command limits predicts, for every line, whether it is taken and what the
//! command becomes; the runtime's parser must agree, a refused line must change nothing,
//! and the controller driven by the taken commands must never send a goal outside the joint
//! limits. `HEXAPOD_RANDOM_COMMANDS` sets the number of lines (default 10^5; the soak script
//! runs 10^6); the figures are printed as one JSON line.

#![allow(clippy::unwrap_used, clippy::expect_used)] // test code

use hexapod_core::controller::{Command, Controller, ControllerParams, TickOutput};
use hexapod_core::gait::Gait;
use hexapod_core::NUM_JOINTS;
use hexapod_robot::source::{apply_line, Line};

/// xorshift64*: deterministic for a seed.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        self.0.wrapping_mul(0x2545_F491_4F6C_DD1D)
    }
    fn below(&mut self, n: usize) -> usize {
        (self.next() % n as u64) as usize
    }
    fn unit(&mut self) -> f64 {
        (self.next() >> 11) as f64 / (1u64 << 53) as f64
    }
}

const KEYS: [&str; 12] = [
    "gait",
    "step_size",
    "step_height",
    "direction",
    "direction_deg",
    "turn",
    "frequency",
    "vx",
    "vy",
    "yaw",
    "speed",
    "",
];
const GAITS: [&str; 6] = ["wave", "tetrapod", "rice", "tripod", "gallop", "TRIPOD"];

/// A number as text: mostly in and near the limits, sometimes hostile.
fn number(rng: &mut Rng) -> String {
    match rng.below(12) {
        0 => [
            "nan", "inf", "-inf", "1e308", "-0", "1e-320", "0x10", "", "1..2", "+3",
        ][rng.below(10)]
        .to_string(),
        1 => format!("{}", (rng.unit() - 0.5) * 1e6),
        _ => format!(
            "{:.4}",
            (rng.unit() - 0.2) * 3.5 * [0.03, 1.0, 1.0][rng.below(3)]
        ),
    }
}

fn line(rng: &mut Rng) -> String {
    match rng.below(20) {
        0 => return String::new(),
        1 => return "stop".into(),
        2 => return "# comment only".into(),
        _ => {}
    }
    let mut toks = Vec::new();
    for _ in 0..1 + rng.below(4) {
        let key = KEYS[rng.below(KEYS.len())];
        let value = match key {
            "gait" => GAITS[rng.below(GAITS.len())].to_string(),
            "step_size" | "step_height" => match rng.below(3) {
                0 => {
                    // Six values on one scale, so that whole lists land inside the limits
                    // often enough (one value in twenty is hostile).
                    let scale = [0.03, 0.06, 1.0][rng.below(3)];
                    (0..6)
                        .map(|_| match rng.below(20) {
                            0 => number(rng),
                            _ => format!("{:.4}", (rng.unit() - 0.1) * scale),
                        })
                        .collect::<Vec<_>>()
                        .join(",")
                }
                1 => (0..1 + rng.below(7))
                    .map(|_| number(rng))
                    .collect::<Vec<_>>()
                    .join(","),
                _ => number(rng),
            },
            _ => number(rng),
        };
        toks.push(match rng.below(15) {
            0 => format!("{key}{value}"), // no '='
            _ => format!("{key}={value}"),
        });
    }
    let mut l = toks.join(" ");
    if rng.below(10) == 0 {
        l.push_str(" # trailing comment");
    }
    l
}

/// The shadow: the documented line format and command limits, read independently.
fn shadow(
    line: &str,
    params: &ControllerParams,
    cmd: &Command,
    task: &[f64; 3],
) -> Option<(Line, Command, [f64; 3])> {
    let text = line.split('#').next().unwrap_or("").trim();
    if text.is_empty() {
        return Some((Line::Alive, *cmd, *task));
    }
    if text == "stop" {
        return Some((Line::Stop, *cmd, *task));
    }
    let num = |v: &str| v.parse::<f64>().ok().filter(|x| x.is_finite());
    let six = |v: &str| -> Option<[f64; 6]> {
        let parts: Vec<&str> = v.split(',').collect();
        match parts.len() {
            1 => Some([num(v)?; 6]),
            6 => {
                let mut o = [0.0; 6];
                for (o, p) in o.iter_mut().zip(parts) {
                    *o = num(p)?;
                }
                Some(o)
            }
            _ => None,
        }
    };
    let (mut c, mut t) = (*cmd, *task);
    for tok in text.split_whitespace() {
        let (k, v) = tok.split_once('=')?;
        match k {
            "gait" => c.gait = Gait::by_name(v).ok()?,
            "step_size" => c.step_size_m = six(v)?,
            "step_height" => c.step_height_m = six(v)?,
            "direction" => c.direction_rad = num(v)?,
            "direction_deg" => c.direction_rad = num(v)?.to_radians(),
            "turn" => c.turn = num(v)?,
            "frequency" => c.frequency_hz = num(v)?,
            "vx" => t[0] = num(v)?,
            "vy" => t[1] = num(v)?,
            "yaw" => t[2] = num(v)?,
            _ => return None,
        }
    }
    let l = &params.limits;
    let h = params.trajectory.max_step_height_m;
    let ok = c
        .step_size_m
        .iter()
        .all(|s| (0.0..=l.max_step_size_m).contains(s))
        && c.step_height_m.iter().all(|s| (0.0..=h).contains(s))
        && c.direction_rad.is_finite()
        && c.direction_rad.abs() <= hexapod_core::controller::MAX_DIRECTION_RAD
        && (-1.0..=1.0).contains(&c.turn)
        && (l.frequency_range_hz.0..=l.frequency_range_hz.1).contains(&c.frequency_hz);
    ok.then_some((Line::Update, c, t))
}

#[test]
fn random_lines_agree_with_the_shadow_and_never_drive_a_joint_past_its_limits() {
    let n: u64 = std::env::var("HEXAPOD_RANDOM_COMMANDS")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(100_000);
    let params = ControllerParams::default();
    let mut ctl = Controller::paper().unwrap();
    let map = ctl.servos().clone();
    let limits: Vec<(u16, u16)> = (0..NUM_JOINTS)
        .map(|k| {
            let [lo, hi] = map.joints[k].limits_rad;
            let a = map.encode(k, lo, 0.0).0.position;
            let b = map.encode(k, hi, 0.0).0.position;
            (a.min(b), a.max(b))
        })
        .collect();
    let mut rng = Rng(0x5EED_0001);
    let (mut cmd, mut task) = (Command::default(), [0.0; 3]);
    let mut out = TickOutput::default();
    let (mut taken, mut refused, mut ticks) = (0u64, 0u64, 0u64);
    // Lines taken with a per-leg list (six comma-separated values): the branch must run.
    let mut per_leg_taken = 0u64;
    let start = std::time::Instant::now();
    for i in 0..n {
        let l = line(&mut rng);
        let want = shadow(&l, &params, &cmd, &task);
        let (before_cmd, before_task) = (cmd, task);
        let got = apply_line(&l, &ctl, &mut cmd, &mut task);
        match (&want, &got) {
            (Some((kind, c, t)), Ok(k)) => {
                assert_eq!(kind, k, "line {i}: {l:?}");
                assert_eq!((&cmd, &task), (c, t), "line {i}: {l:?}");
                taken += 1;
                let per_leg = |key: &str| {
                    l.split('#')
                        .next()
                        .unwrap_or("")
                        .split_whitespace()
                        .any(|t| {
                            t.strip_prefix(key)
                                .is_some_and(|v| v.matches(',').count() == 5)
                        })
                };
                if per_leg("step_size=") || per_leg("step_height=") {
                    per_leg_taken += 1;
                }
            }
            (None, Err(_)) => {
                assert_eq!((cmd, task), (before_cmd, before_task), "line {i}: {l:?}");
                refused += 1;
            }
            _ => panic!("line {i}: {l:?}: shadow {want:?}, runtime {got:?}"),
        }
        if matches!(got, Ok(Line::Update)) {
            ctl.set_command(&cmd).unwrap();
        }
        // A few cycles between lines, as a joystick at 10 Hz against the 50 Hz loop.
        for _ in 0..1 + rng.below(5) {
            ctl.tick(0.02, &mut out).unwrap();
            ticks += 1;
            for k in 0..NUM_JOINTS {
                let p = out.servo_goals[k].position;
                assert!(
                    limits[k].0 <= p && p <= limits[k].1,
                    "line {i}: joint {k} goal {p} outside {:?}",
                    limits[k]
                );
            }
        }
    }
    assert!(
        taken > n / 5 && refused > n / 5,
        "{taken} taken, {refused} refused"
    );
    assert!(
        per_leg_taken > n / 200,
        "{per_leg_taken} lines with a per-leg list taken of {n}"
    );
    println!(
        "{}",
        serde_json::json!({
            "lines": n, "taken": taken, "refused": refused,
            "per_leg_taken": per_leg_taken, "cycles": ticks,
            "goals_outside_limits": 0, "seconds": start.elapsed().as_secs_f64(),
        })
    );
}
