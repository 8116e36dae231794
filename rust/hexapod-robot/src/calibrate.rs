//! `hexapod calibrate`: each joint's mounting offset and a check of its sign, from two poses
//! a person holds the legs in, written into the robot config.
//!
//! 1. Every servo's torque goes off. The person puts the robot on a stand and holds every
//!    leg in the reference pose ([`CalibrationParams::reference_deg`]: coxa square to the
//!    body, femur level, tibia straight down), then presses Enter: each servo's present
//!    position is read `samples` times and averaged.
//! 2. The person holds every leg in the check pose ([`CalibrationParams::check_deg`]) and
//!    presses Enter: the positions are read again.
//!
//! Between the poses every servo must turn by the joint's change in angle, the way the
//! config's sign says. A servo that turns less than `min_travel_fraction` of it does not
//! move (a stripped gear, a slipped horn, the wrong servo in that place); one that turns the
//! other way is mounted the other way round from the config's sign; one that turns by more
//! than `1 / min_travel_fraction` of it is not in the pose. Each stops the calibration with
//! the servo's id and joint, and nothing is written. Otherwise the offset of each joint is
//! the mean over both poses of `servo angle − sign · joint angle`, and the config (the input
//! config, or the default) is written with the new offsets; a joint limit the servo cannot
//! reach with its offset is narrowed to the servo's travel (and said so); nothing else
//! changes.

use crate::config::RobotConfig;
use crate::error::Error;
use crate::fault::joint_label;
use crate::runtime::Runtime;
use ax12::{CENTER_TICK, HALF_TRAVEL_RAD, RAD_PER_TICK};
use dynamixel::control_table;
use hexapod_core::servo::ServoMap;
use hexapod_core::{JOINTS_PER_LEG, NUM_JOINTS};
use std::io::{BufRead, Write};

/// Pause between two rounds of position reads (the samples see different noise).
const SAMPLE_PAUSE: std::time::Duration = std::time::Duration::from_millis(5);

/// Attempts of one position read (each with the bus's own retries) before it fails.
const READ_ATTEMPTS: usize = 20;

/// The procedure's parameters.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CalibrationParams {
    /// The reference pose: coxa, femur, tibia joint angles \[degrees], every leg.
    pub reference_deg: [f64; JOINTS_PER_LEG],
    /// The check pose \[degrees], every joint some way from the reference.
    pub check_deg: [f64; JOINTS_PER_LEG],
    /// Reads of each servo's position per pose (averaged: the potentiometer is noisy).
    pub samples: usize,
    /// A servo must turn by at least this share of the joint's change (and at most its
    /// inverse).
    pub min_travel_fraction: f64,
}

impl Default for CalibrationParams {
    fn default() -> Self {
        CalibrationParams {
            reference_deg: [0.0, 0.0, -90.0],
            check_deg: [20.0, 30.0, -60.0],
            samples: 8,
            min_travel_fraction: 0.5,
        }
    }
}

fn ask(input: &mut dyn BufRead, out: &mut dyn Write, prompt: &str) -> Result<(), Error> {
    // The terminal is best effort; the answer is what matters.
    let _ = writeln!(out, "{prompt}");
    let _ = writeln!(out, "press Enter when ready");
    let _ = out.flush();
    let mut line = String::new();
    match input.read_line(&mut line) {
        Ok(0) | Err(_) => Err(Error::CalibrationAborted),
        Ok(_) => Ok(()),
    }
}

/// Mean servo angle [rad from the centre] of every joint over `samples` reads.
fn read_servo_angles(
    rt: &mut Runtime,
    ids: &[u8; NUM_JOINTS],
    samples: usize,
) -> Result<[f64; NUM_JOINTS], Error> {
    let mut sum = [0.0; NUM_JOINTS];
    for _ in 0..samples.max(1) {
        for k in 0..NUM_JOINTS {
            let id = ids[k];
            let mut last = None;
            // Nothing moves while the person holds the pose: a read may take its time.
            for _ in 0..READ_ATTEMPTS {
                match rt.bus().read_register(id, &control_table::PRESENT_POSITION) {
                    Ok(v) => {
                        last = Some(Ok(v));
                        break;
                    }
                    Err(e) => last = Some(Err(e)),
                }
                std::thread::sleep(std::time::Duration::from_millis(2));
            }
            let ticks = match last {
                Some(Ok(v)) => v,
                Some(Err(source)) => {
                    return Err(Error::Unreadable {
                        id,
                        joint: k,
                        start: false,
                        source,
                    })
                }
                None => 0,
            };
            sum[k] += (f64::from(ticks) - f64::from(CENTER_TICK)) * RAD_PER_TICK;
        }
        std::thread::sleep(SAMPLE_PAUSE);
    }
    Ok(sum.map(|s| s / samples.max(1) as f64))
}

/// Runs the procedure on `rt`'s robot, asking on `out` and waiting for lines on `input`;
/// returns the servo map with the offsets found (the config's map otherwise unchanged).
/// A servo that does not move, moves the wrong way or too far, and input that ends, are
/// errors of their own; any other error (the bus, the offsets found) comes as
/// [`Error::CalibrationStopped`]. Nothing is written in any case.
pub fn calibrate(
    rt: &mut Runtime,
    params: &CalibrationParams,
    input: &mut dyn BufRead,
    out: &mut dyn Write,
) -> Result<ServoMap, Error> {
    procedure(rt, params, input, out).map_err(|e| match e {
        e @ (Error::DoesNotMove { .. }
        | Error::WrongWay { .. }
        | Error::TooFar { .. }
        | Error::CalibrationAborted) => e,
        other => Error::CalibrationStopped(Box::new(other)),
    })
}

fn procedure(
    rt: &mut Runtime,
    params: &CalibrationParams,
    input: &mut dyn BufRead,
    out: &mut dyn Write,
) -> Result<ServoMap, Error> {
    let mut map = rt.config().servo_map();
    let ids: [u8; NUM_JOINTS] = core::array::from_fn(|k| map.joints[k].id);
    rt.torque(false)?;
    let [c, f, t] = params.reference_deg;
    ask(
        input,
        out,
        &format!(
            "calibrate 1/2: the torque is off. Put the robot on its stand and hold every leg in \
             the reference pose: coxa {c}° (square to the body), femur {f}° (level), tibia {t}° \
             (straight down)."
        ),
    )?;
    let a = read_servo_angles(rt, &ids, params.samples)?;
    let [c2, f2, t2] = params.check_deg;
    ask(
        input,
        out,
        &format!(
            "calibrate 2/2: hold every leg in the check pose: coxa {c2}° (forward on the left, \
             backward on the right), femur {f2}° (up), tibia {t2}°."
        ),
    )?;
    let b = read_servo_angles(rt, &ids, params.samples)?;
    let mut offsets = [0.0; NUM_JOINTS];
    for k in 0..NUM_JOINTS {
        let j = k % JOINTS_PER_LEG;
        let (qa, qb) = (
            params.reference_deg[j].to_radians(),
            params.check_deg[j].to_radians(),
        );
        let sign = map.joints[k].sign;
        let expected = sign * (qb - qa);
        let turned = b[k] - a[k];
        let (turned_deg, expected_deg) = (turned.to_degrees(), (qb - qa).to_degrees());
        let id = ids[k];
        if turned.abs() < params.min_travel_fraction * expected.abs() {
            return Err(Error::DoesNotMove {
                joint: k,
                id,
                turned_deg,
                expected_deg,
            });
        }
        if turned.signum() != expected.signum() {
            return Err(Error::WrongWay {
                joint: k,
                id,
                sign,
                turned_deg,
                expected_deg,
            });
        }
        if turned.abs() * params.min_travel_fraction > expected.abs() {
            return Err(Error::TooFar {
                joint: k,
                id,
                turned_deg,
                expected_deg,
            });
        }
        offsets[k] = 0.5 * ((a[k] - sign * qa) + (b[k] - sign * qb));
    }
    for k in 0..NUM_JOINTS {
        let j = &mut map.joints[k];
        j.offset_rad = offsets[k];
        // A limit the servo cannot reach with this offset is narrowed to its travel.
        let travel = HALF_TRAVEL_RAD - RAD_PER_TICK;
        let reach = [
            (-travel - j.offset_rad) / j.sign,
            (travel - j.offset_rad) / j.sign,
        ];
        let (lo, hi) = (reach[0].min(reach[1]), reach[0].max(reach[1]));
        let before = j.limits_rad;
        j.limits_rad = [before[0].max(lo), before[1].min(hi)];
        if j.limits_rad != before {
            let _ = writeln!(
                out,
                "{}: limits narrowed from [{:.1}°, {:.1}°] to [{:.1}°, {:.1}°], the servo's travel \
                 with this offset",
                joint_label(k),
                before[0].to_degrees(),
                before[1].to_degrees(),
                j.limits_rad[0].to_degrees(),
                j.limits_rad[1].to_degrees()
            );
        }
    }
    map.validate().map_err(Error::Offsets)?;
    let _ = writeln!(out, "joint        id  offset [ticks]  offset [rad]");
    for k in 0..NUM_JOINTS {
        let _ = writeln!(
            out,
            "{:<11} {:>3}  {:>14.1}  {:>12.4}",
            joint_label(k),
            ids[k],
            offsets[k] / RAD_PER_TICK,
            offsets[k]
        );
    }
    Ok(map)
}

/// `cfg` with `map` as its servos, as TOML.
pub fn config_with(cfg: &RobotConfig, map: ServoMap) -> Result<String, Error> {
    let new = RobotConfig {
        servos: Some(map),
        ..cfg.clone()
    };
    new.validate()?;
    Ok(toml::to_string(&new)?)
}
