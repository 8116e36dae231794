//! The observation a policy sees, built from what the real robot can sense, so that the
//! MuJoCo environment and the robot runtime feed a policy the same numbers.
//!
//! Layout ([`ObservationLayout`]; `k` = servo 3·leg + joint, `i` = leg):
//!
//! | slice | size | entry | unit |
//! |---|---|---|---|
//! | `joint_position` | 18 | present position → joint angle (servo sign/offset undone) | rad |
//! | `joint_speed` | 18 | present speed register (0.111 rpm steps) → joint speed | rad/s |
//! | `joint_load` | 18 | present load register / 1023, signed like the joint | 1 |
//! | `contact` | 6 | foot on the ground, 1 or 0, from the loads and the pose ([`crate::estimate`]) | 1 |
//! | `odometry` | 3 | v_x, v_y [m/s] in the body frame and the yaw rate [rad/s], from the stance feet's motion ([`crate::estimate`]) | |
//! | `imu` (optional) | 10 | gyro (3) [rad/s], accelerometer (3) [m/s²], orientation quaternion w, x, y, z (4) | |
//! | `phase` | 12 | sin θ_i (6), cos θ_i (6) | 1 |
//! | `amplitude` | 6 | a_i, the CPG step size state | m |
//! | `offset` | 6 | c_i, the CPG offset state (encodes step height) | m |
//! | `gait` | 4 | one-hot of wave, tetrapod, rice, tripod (all 0 for a custom gait) | 1 |
//! | `command` | 16 | step size (6) \[m], step height (6) \[m], cos δ, sin δ of the direction, turn, frequency \[Hz] | |
//!
//! Speeds come from the present-speed register, as the robot reads them (no finite
//! differences of positions, which the round-robin telemetry would make irregular). The
//! `contact` and `odometry` blocks are computed from the same three registers, so they need
//! no sensor an AX-12A robot lacks; the IMU block is for robots that carry one.

use crate::controller::Controller;
use crate::estimate::{estimate, Estimate, ODOMETRY_LEN};
use crate::gait::GaitKind;
use crate::servo::{ServoMap, ServoReadings};
use crate::{NUM_JOINTS, NUM_LEGS};
use ax12::load_fraction;

/// An IMU sample.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ImuReading {
    /// Angular velocity in the body frame [rad/s].
    pub gyro: [f64; 3],
    /// Specific force in the body frame [m/s²].
    pub accel: [f64; 3],
    /// Orientation quaternion (w, x, y, z).
    pub quat: [f64; 4],
}

/// Sizes of the observation's parts.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ObservationLayout {
    /// Whether the IMU block is present.
    pub imu: bool,
}

impl ObservationLayout {
    /// Position, speed and load of every servo.
    pub const SERVO: usize = 3 * NUM_JOINTS;
    /// The state estimate: contact per leg, then v_x, v_y and the yaw rate.
    pub const ESTIMATE: usize = NUM_LEGS + ODOMETRY_LEN;
    /// The IMU block: gyro (3), accelerometer (3), orientation quaternion (4).
    pub const IMU: usize = 3 + 3 + 4;
    /// The CPG phases: sin θ_i and cos θ_i of every leg.
    pub const PHASE: usize = 2 * NUM_LEGS;
    /// The gait one-hot: one entry per built-in gait.
    pub const GAIT: usize = GaitKind::BUILT_IN.len();
    /// The command: step sizes and heights of every leg, cos δ, sin δ, turn, frequency.
    pub const COMMAND: usize = 2 * NUM_LEGS + 4;
    /// Entries after the IMU block.
    pub const CPG_AND_COMMAND: usize =
        Self::PHASE + NUM_LEGS + NUM_LEGS + Self::GAIT + Self::COMMAND;

    /// The named slices in order with their sizes (the module's table); `imu` only when
    /// the layout has it.
    pub fn slices(&self) -> impl Iterator<Item = (&'static str, usize)> {
        let imu = if self.imu { Self::IMU } else { 0 };
        [
            ("joint_position", NUM_JOINTS),
            ("joint_speed", NUM_JOINTS),
            ("joint_load", NUM_JOINTS),
            ("contact", NUM_LEGS),
            ("odometry", ODOMETRY_LEN),
            ("imu", imu),
            ("phase", Self::PHASE),
            ("amplitude", NUM_LEGS),
            ("offset", NUM_LEGS),
            ("gait", Self::GAIT),
            ("command", Self::COMMAND),
        ]
        .into_iter()
        .filter(|(_, n)| *n > 0)
    }

    /// Total length.
    pub fn len(&self) -> usize {
        Self::SERVO + Self::ESTIMATE + if self.imu { Self::IMU } else { 0 } + Self::CPG_AND_COMMAND
    }

    /// Never empty.
    pub fn is_empty(&self) -> bool {
        false
    }
}

/// Joint angles [rad], speeds [rad/s] and loads (signed fractions of the stall torque) of
/// `readings`, the servo signs and offsets of `servos` undone.
#[allow(clippy::type_complexity)]
fn joint_state(
    servos: &ServoMap,
    readings: &ServoReadings,
) -> ([f64; NUM_JOINTS], [f64; NUM_JOINTS], [f64; NUM_JOINTS]) {
    (
        core::array::from_fn(|k| servos.angle_from_ticks(k, readings.position[k])),
        core::array::from_fn(|k| servos.speed_from_present(k, readings.speed[k])),
        core::array::from_fn(|k| load_fraction(readings.load[k]) * servos.joints[k].sign),
    )
}

/// The observation's `contact` and `odometry` blocks of `readings` ([`crate::estimate`]),
/// with `controller`'s geometry and estimator parameters: what the robot runtime logs.
pub fn estimate_readings(
    controller: &Controller,
    servos: &ServoMap,
    readings: &ServoReadings,
) -> Estimate {
    let (angles, speeds, loads) = joint_state(servos, readings);
    estimate(
        controller.geometry(),
        &controller.params().estimator,
        &angles,
        &speeds,
        &loads,
    )
}

/// Writes the observation into `out` (length [`ObservationLayout::len`]); returns the number
/// of entries written, or `None` if `out` is too short (nothing is written then).
pub fn build(
    controller: &Controller,
    servos: &ServoMap,
    readings: &ServoReadings,
    imu: Option<&ImuReading>,
    out: &mut [f64],
) -> Option<usize> {
    let layout = ObservationLayout { imu: imu.is_some() };
    if out.len() < layout.len() {
        return None;
    }
    let (angles, speeds, loads) = joint_state(servos, readings);
    let est = estimate(
        controller.geometry(),
        &controller.params().estimator,
        &angles,
        &speeds,
        &loads,
    );
    let mut n = 0;
    let mut push = |x: f64| {
        out[n] = x;
        n += 1;
    };
    for x in angles.iter().chain(&speeds).chain(&loads) {
        push(*x);
    }
    for c in est.contact {
        push(if c { 1.0 } else { 0.0 });
    }
    for v in est.velocity {
        push(v);
    }
    if let Some(m) = imu {
        for x in m.gyro.iter().chain(&m.accel).chain(&m.quat) {
            push(*x);
        }
    }
    let cpg = controller.cpg();
    let (s, c) = cpg.phase_sin_cos();
    for x in s
        .iter()
        .chain(c.iter())
        .chain(cpg.amplitude())
        .chain(cpg.offset())
    {
        push(*x);
    }
    let kind = cpg.gait().kind();
    for g in GaitKind::BUILT_IN {
        push(if g == kind { 1.0 } else { 0.0 });
    }
    let cmd = controller.command();
    for x in cmd.step_size_m.iter().chain(&cmd.step_height_m) {
        push(*x);
    }
    let (sd, cd) = libm::sincos(cmd.direction_rad);
    push(cd);
    push(sd);
    push(cmd.turn);
    push(cmd.frequency_hz);
    Some(n)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::controller::{Command, TickOutput};
    use crate::gait::Gait;
    use ax12::RAD_S_PER_SPEED_UNIT;

    #[test]
    fn layout_and_values() {
        let mut c = Controller::paper().unwrap();
        c.set_command(&Command {
            gait: Gait::rice(),
            step_size_m: [0.04; 6],
            step_height_m: [0.02; 6],
            direction_rad: 0.5,
            turn: 0.1,
            frequency_hz: 1.5,
            ..Command::default()
        })
        .unwrap();
        let mut o = TickOutput::default();
        c.tick(0.02, &mut o).unwrap();
        let servos = c.servos().clone();
        let mut r = ServoReadings::default();
        for k in 0..18 {
            r.position[k] = o.servo_goals[k].position;
            r.speed[k] = 100 | if k % 2 == 0 { 0x400 } else { 0 };
            r.load[k] = 512;
        }
        let mut out = [0.0; 200];
        assert_eq!(ObservationLayout { imu: false }.len(), 54 + 9 + 44);
        for imu in [false, true] {
            let layout = ObservationLayout { imu };
            assert_eq!(layout.slices().map(|(_, n)| n).sum::<usize>(), layout.len());
        }
        let n = build(&c, &servos, &r, None, &mut out).unwrap();
        assert_eq!(n, 107);
        assert!((out[0] - servos.angle_from_ticks(0, o.servo_goals[0].position)).abs() < 1e-15);
        assert!((out[18] + 100.0 * RAD_S_PER_SPEED_UNIT).abs() < 1e-12);
        assert!((out[19] - 100.0 * RAD_S_PER_SPEED_UNIT).abs() < 1e-12);
        assert!((out[36] - 512.0 / 1023.0).abs() < 1e-15);
        // gait one-hot: rice is the third built-in gait.
        assert_eq!(&out[63 + 24..63 + 28], &[0.0, 0.0, 1.0, 0.0]);
        assert_eq!(out[106], 1.5);
        assert!((out[103] - 0.5f64.cos()).abs() < 1e-15);
        let imu = ImuReading {
            gyro: [0.1, 0.2, 0.3],
            accel: [0.0, 0.0, 9.81],
            quat: [1.0, 0.0, 0.0, 0.0],
        };
        assert_eq!(build(&c, &servos, &r, Some(&imu), &mut out), Some(117));
        assert_eq!(&out[63..67], &[0.1, 0.2, 0.3, 0.0]);
        let mut short = [7.0; 50];
        assert_eq!(build(&c, &servos, &r, None, &mut short), None);
        assert!(short.iter().all(|x| *x == 7.0));
    }
}
