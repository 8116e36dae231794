//! Body posture and foot placement: a part of the command beyond the paper's, so the body
//! can move over the legs that still carry it (docs/architecture.md, "Posture").
//!
//! A [`Posture`] moves every leg's neutral foot point `p_i` (the origin of the stride,
//! eq. 25) in the body frame:
//!
//! `p_i' = p_i − (s_x, s_y, 0) + r_i (cos θ0_i, sin θ0_i, 0) + t_i (−sin θ0_i, cos θ0_i, 0) − (0, 0, Δh)`
//!
//! with the body shift `s` (the body moves by `s` over feet that stay where they are), the
//! radial (outward along the leg's mounting direction) and tangential (counter-clockwise
//! about the body) placements `r_i`, `t_i`, and the body height change `Δh` (+ raises the
//! body). The turning tangents (eq. 24) keep the unshifted neutral points, so `turn` means
//! the same rotation about the body centre in every posture.
//!
//! The posture in force follows the commanded one with a first-order convergence at
//! [`PostureLimits::rate_per_s`], integrated exactly over each tick, so the foot targets
//! and the servo goals move continuously when the posture changes; the foot velocities
//! include the posture's rate, so the servos' moving speeds follow it too.
//!
//! A command's posture is checked as a whole with the rest of the command
//! ([`super::Controller::check_command`]): each value within its range
//! ([`PostureLimits`]), every leg's stride (the commanded step size around the moved
//! neutral point, at the ground and at the commanded step height) reachable within the
//! joint limits, and neighbouring legs' strides at least [`PostureLimits::min_foot_gap_m`]
//! apart.

use crate::error::{in_range, Error, Result};
use crate::kinematics::RobotGeometry;
use crate::{LEG_NAMES, NUM_LEGS};
use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

/// Number of numbers in a posture: body height, shift x and y, six radial and six
/// tangential placements.
pub const POSTURE_LEN: usize = 3 + 2 * NUM_LEGS;

/// Names of a posture's numbers in [`Posture::to_array`] order.
pub const POSTURE_NAMES: [&str; POSTURE_LEN] = [
    "body_height_m",
    "body_shift_x_m",
    "body_shift_y_m",
    "foot_radial_m[0]",
    "foot_radial_m[1]",
    "foot_radial_m[2]",
    "foot_radial_m[3]",
    "foot_radial_m[4]",
    "foot_radial_m[5]",
    "foot_tangential_m[0]",
    "foot_tangential_m[1]",
    "foot_tangential_m[2]",
    "foot_tangential_m[3]",
    "foot_tangential_m[4]",
    "foot_tangential_m[5]",
];

/// How the body sits over the feet. `Default` (all zero) is the paper's stance.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Posture {
    /// Body height change from the geometry's standing height \[m]; + raises the body.
    pub body_height_m: f64,
    /// Body shift in the body frame (x forward, y left) \[m]: every neutral foot point
    /// moves the other way.
    pub body_shift_m: [f64; 2],
    /// Per-leg placement outward along the leg's mounting direction \[m].
    pub foot_radial_m: [f64; NUM_LEGS],
    /// Per-leg placement counter-clockwise about the body, across the mounting direction \[m].
    pub foot_tangential_m: [f64; NUM_LEGS],
}

impl Posture {
    /// The posture as [`POSTURE_LEN`] numbers ([`POSTURE_NAMES`] order).
    pub fn to_array(&self) -> [f64; POSTURE_LEN] {
        let mut a = [0.0; POSTURE_LEN];
        a[0] = self.body_height_m;
        a[1] = self.body_shift_m[0];
        a[2] = self.body_shift_m[1];
        a[3..3 + NUM_LEGS].copy_from_slice(&self.foot_radial_m);
        a[3 + NUM_LEGS..].copy_from_slice(&self.foot_tangential_m);
        a
    }

    /// The posture of [`POSTURE_LEN`] numbers ([`POSTURE_NAMES`] order).
    pub fn from_array(a: &[f64; POSTURE_LEN]) -> Self {
        Posture {
            body_height_m: a[0],
            body_shift_m: [a[1], a[2]],
            foot_radial_m: core::array::from_fn(|i| a[3 + i]),
            foot_tangential_m: core::array::from_fn(|i| a[3 + NUM_LEGS + i]),
        }
    }

    /// The displacement of leg `leg`'s neutral point \[m], for its mounting angle's
    /// `(sin θ0, cos θ0)`.
    pub fn foot_offset(&self, leg: usize, mount: (f64, f64)) -> Vector3<f64> {
        let (s, c) = mount;
        let (r, t) = (self.foot_radial_m[leg], self.foot_tangential_m[leg]);
        Vector3::new(
            -self.body_shift_m[0] + r * c - t * s,
            -self.body_shift_m[1] + r * s + t * c,
            -self.body_height_m,
        )
    }

    /// One tick of the first-order convergence towards `target` at `rate` \[1/s] over `dt`
    /// \[s], exact for a constant target; returns the posture's rate of change after it
    /// (per number, [`POSTURE_NAMES`] order).
    pub(crate) fn converge(&mut self, target: &Posture, rate: f64, dt: f64) -> [f64; POSTURE_LEN] {
        let k = 1.0 - libm::exp(-rate * dt);
        let mut x = self.to_array();
        let t = target.to_array();
        let mut d = [0.0; POSTURE_LEN];
        for i in 0..POSTURE_LEN {
            x[i] += k * (t[i] - x[i]);
            d[i] = rate * (t[i] - x[i]);
        }
        *self = Posture::from_array(&x);
        d
    }
}

/// Allowed ranges of a [`Posture`] and the speed at which it changes.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PostureLimits {
    /// Body height change range \[m].
    pub body_height_range_m: (f64, f64),
    /// Largest |body shift| along x and along y \[m].
    pub max_body_shift_m: f64,
    /// Radial placement range \[m].
    pub foot_radial_range_m: (f64, f64),
    /// Largest |tangential placement| \[m].
    pub max_foot_tangential_m: f64,
    /// Smallest horizontal gap between neighbouring legs' strides \[m]: the distance of
    /// their moved neutral points less half of each commanded step size.
    pub min_foot_gap_m: f64,
    /// Rate of the first-order convergence of the posture in force to the commanded one
    /// \[1/s] (a time constant of 1/rate).
    pub rate_per_s: f64,
}

impl Default for PostureLimits {
    fn default() -> Self {
        PostureLimits {
            body_height_range_m: (-0.03, 0.03),
            max_body_shift_m: 0.06,
            foot_radial_range_m: (-0.05, 0.05),
            max_foot_tangential_m: 0.06,
            min_foot_gap_m: 0.03,
            rate_per_s: 4.0,
        }
    }
}

impl PostureLimits {
    /// Checks the limits themselves.
    pub fn validate(&self) -> Result<()> {
        let f = "limits.posture";
        let (lo, hi) = self.body_height_range_m;
        in_range(|| format!("{f}.body_height_range_m.0"), lo, -0.5, 0.0)?;
        in_range(|| format!("{f}.body_height_range_m.1"), hi, 0.0, 0.5)?;
        in_range(
            || format!("{f}.max_body_shift_m"),
            self.max_body_shift_m,
            0.0,
            0.5,
        )?;
        let (lo, hi) = self.foot_radial_range_m;
        in_range(|| format!("{f}.foot_radial_range_m.0"), lo, -0.5, 0.0)?;
        in_range(|| format!("{f}.foot_radial_range_m.1"), hi, 0.0, 0.5)?;
        in_range(
            || format!("{f}.max_foot_tangential_m"),
            self.max_foot_tangential_m,
            0.0,
            0.5,
        )?;
        in_range(
            || format!("{f}.min_foot_gap_m"),
            self.min_foot_gap_m,
            0.0,
            1.0,
        )?;
        in_range(|| format!("{f}.rate_per_s"), self.rate_per_s, 0.1, 100.0)?;
        Ok(())
    }

    /// Checks each value of `p` against its range.
    pub fn check(&self, p: &Posture) -> Result<()> {
        let f = "command.posture";
        let (lo, hi) = self.body_height_range_m;
        in_range(|| format!("{f}.body_height_m"), p.body_height_m, lo, hi)?;
        let s = self.max_body_shift_m;
        for (k, v) in p.body_shift_m.iter().enumerate() {
            in_range(|| format!("{f}.body_shift_m[{k}]"), *v, -s, s)?;
        }
        let (lo, hi) = self.foot_radial_range_m;
        for (i, v) in p.foot_radial_m.iter().enumerate() {
            in_range(|| format!("{f}.foot_radial_m[{i}]"), *v, lo, hi)?;
        }
        let t = self.max_foot_tangential_m;
        for (i, v) in p.foot_tangential_m.iter().enumerate() {
            in_range(|| format!("{f}.foot_tangential_m[{i}]"), *v, -t, t)?;
        }
        Ok(())
    }
}

/// Points of a stride checked for reach: eight around the ground circle of radius half
/// the step size, and the apex above the neutral point.
const REACH_DIRECTIONS: usize = 8;

/// Whether leg `leg`'s whole stride around `neutral` (half the step size `step_m` in every
/// direction on the ground, and `height_m` above the neutral point) is reachable within
/// the joint limits.
pub(crate) fn stride_reachable(
    geometry: &RobotGeometry,
    leg: usize,
    neutral: &Vector3<f64>,
    step_m: f64,
    height_m: f64,
) -> bool {
    let half = 0.5 * step_m;
    let apex = Vector3::new(neutral.x, neutral.y, neutral.z + height_m);
    let ok = |p: &Vector3<f64>| !geometry.inverse(leg, p).1.clamped();
    ok(neutral)
        && ok(&apex)
        && (0..REACH_DIRECTIONS).all(|k| {
            let a = core::f64::consts::TAU * k as f64 / REACH_DIRECTIONS as f64;
            let (s, c) = libm::sincos(a);
            ok(&Vector3::new(
                neutral.x + half * c,
                neutral.y + half * s,
                neutral.z,
            ))
        })
}

/// The moved neutral points of a posture.
pub(crate) fn moved_neutrals(
    neutral: &[Vector3<f64>; NUM_LEGS],
    mount: &[(f64, f64); NUM_LEGS],
    p: &Posture,
) -> [Vector3<f64>; NUM_LEGS] {
    core::array::from_fn(|i| neutral[i] + p.foot_offset(i, mount[i]))
}

/// Checks reach and neighbour gaps of posture `p` with step sizes `step` and heights
/// `height`; on failure the error names the leg's radial placement (or, if no radial
/// placement would do, the body height) and the interval of it that would be reachable
/// with the rest of the command, found by a scan in 1 mm steps.
#[allow(clippy::too_many_arguments)]
pub(crate) fn check_reach(
    geometry: &RobotGeometry,
    limits: &PostureLimits,
    neutral: &[Vector3<f64>; NUM_LEGS],
    mount: &[(f64, f64); NUM_LEGS],
    p: &Posture,
    step: &[f64; NUM_LEGS],
    height: &[f64; NUM_LEGS],
) -> Result<()> {
    let moved = moved_neutrals(neutral, mount, p);
    for leg in 0..NUM_LEGS {
        if stride_reachable(geometry, leg, &moved[leg], step[leg], height[leg]) {
            continue;
        }
        let leg_ok = |q: &Posture| {
            let n = neutral[leg] + q.foot_offset(leg, mount[leg]);
            stride_reachable(geometry, leg, &n, step[leg], height[leg])
        };
        let radial = scan(limits.foot_radial_range_m, p.foot_radial_m[leg], |v| {
            let mut q = *p;
            q.foot_radial_m[leg] = v;
            leg_ok(&q)
        });
        let (field, value, range) = match radial {
            Some(r) => (
                format!("command.posture.foot_radial_m[{leg}]"),
                p.foot_radial_m[leg],
                r,
            ),
            None => {
                let h = scan(limits.body_height_range_m, p.body_height_m, |v| {
                    let mut q = *p;
                    q.body_height_m = v;
                    leg_ok(&q)
                })
                .unwrap_or((f64::NAN, f64::NAN));
                (
                    "command.posture.body_height_m".to_owned(),
                    p.body_height_m,
                    h,
                )
            }
        };
        return Err(Error::OutOfReach {
            field,
            value,
            min: range.0,
            max: range.1,
            leg: LEG_NAMES[leg],
        });
    }
    for i in 0..NUM_LEGS {
        let j = (i + 1) % NUM_LEGS;
        let d = (moved[i] - moved[j]).xy().norm();
        let gap = d - 0.5 * (step[i] + step[j]);
        if gap < limits.min_foot_gap_m {
            return Err(Error::InvalidConfig {
                field: format!("command.posture (legs {} and {})", LEG_NAMES[i], LEG_NAMES[j]),
                reason: format!(
                    "their strides come {gap:.4} m apart, closer than limits.posture.min_foot_gap_m = {}",
                    limits.min_foot_gap_m
                ),
            });
        }
    }
    Ok(())
}

/// The interval of `range` around `at` (or, if `at` itself fails, the largest) in which
/// `ok` holds, scanned in 1 mm steps; `None` if it holds nowhere.
fn scan(range: (f64, f64), at: f64, ok: impl Fn(f64) -> bool) -> Option<(f64, f64)> {
    const STEP_M: f64 = 1e-3;
    let n = ((range.1 - range.0) / STEP_M).round() as usize;
    let xs: Vec<f64> = (0..=n).map(|k| range.0 + k as f64 * STEP_M).collect();
    let good: Vec<bool> = xs.iter().map(|x| ok(*x)).collect();
    let mut best: Option<(usize, usize)> = None;
    let mut k = 0;
    while k <= n {
        if !good[k] {
            k += 1;
            continue;
        }
        let start = k;
        while k < n && good[k + 1] {
            k += 1;
        }
        let contains = xs[start] <= at && at <= xs[k];
        let longer = best.is_none_or(|(a, b)| k - start > b - a);
        if contains || longer {
            best = Some((start, k));
            if contains {
                break;
            }
        }
        k += 1;
    }
    // Whole millimetres, without the scan's rounding noise.
    let mm = |x: f64| (x * 1e3).round() * 1e-3;
    best.map(|(a, b)| (mm(xs[a]), mm(xs[b])))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::controller::{Command, Controller, TickOutput};
    use crate::gait::Gait;
    use crate::Error;
    use ax12::{NO_LOAD_SPEED_RAD_S, RAD_PER_TICK};

    fn walking(posture: Posture) -> Command {
        Command {
            gait: Gait::tripod(),
            step_size_m: [0.04; NUM_LEGS],
            step_height_m: [0.03; NUM_LEGS],
            posture,
            ..Command::default()
        }
    }

    /// A posture that shifts the body right and back over the rear and right legs, the
    /// front left legs drawn in so they still reach.
    fn shifted() -> Posture {
        Posture {
            body_height_m: -0.01,
            body_shift_m: [-0.02, -0.03],
            foot_radial_m: [-0.04, -0.03, 0.0, 0.01, 0.02, 0.0],
            foot_tangential_m: [0.0, 0.0, 0.02, 0.0, 0.0, -0.02],
        }
    }

    #[test]
    fn array_round_trip_and_names() {
        let p = shifted();
        assert_eq!(Posture::from_array(&p.to_array()), p);
        assert_eq!(POSTURE_NAMES.len(), POSTURE_LEN);
    }

    #[test]
    fn the_posture_converges_and_moves_the_neutral_points() {
        let mut c = Controller::paper().unwrap();
        let p = shifted();
        c.set_command(&walking(p)).unwrap();
        let mut out = TickOutput::default();
        // After about 1/rate the posture has covered about 1 − 1/e of the way.
        let rate = c.params().limits.posture.rate_per_s;
        let ticks = (1.0 / rate / 0.02).round() as usize;
        for _ in 0..ticks {
            c.tick(0.02, &mut out).unwrap();
        }
        let covered = out.posture.body_shift_m[1] / p.body_shift_m[1];
        let want = 1.0 - (-rate * ticks as f64 * 0.02).exp();
        assert!((covered - want).abs() < 1e-9, "{covered} against {want}");
        for _ in 0..500 {
            c.tick(0.02, &mut out).unwrap();
        }
        let mount: [(f64, f64); NUM_LEGS] =
            core::array::from_fn(|i| libm::sincos(c.geometry().mount_angles_rad[i]));
        let moved = moved_neutrals(
            &core::array::from_fn(|i| c.geometry().neutral_foot(i)),
            &mount,
            &p,
        );
        // Standing still at the end: every foot at its moved neutral point.
        c.set_command(&Command {
            posture: p,
            ..Command::default()
        })
        .unwrap();
        for _ in 0..500 {
            c.tick(0.02, &mut out).unwrap();
        }
        for leg in 0..NUM_LEGS {
            let d = (out.foot_positions_m[leg] - moved[leg]).norm();
            assert!(d < 1e-6, "leg {leg}: {d}");
        }
        assert_eq!(out.clamp_count(), 0);
    }

    #[test]
    fn goals_move_continuously_within_the_servo_speed_across_posture_changes() {
        let mut c = Controller::paper().unwrap();
        let mut out = TickOutput::default();
        let dt = 0.02;
        let mut prev: Option<[u16; 18]> = None;
        let mut largest_step = 0u16;
        // Walk, jump the commanded posture to the shifted one, back, and to another.
        let postures = [Posture::default(), shifted(), Posture::default(), {
            let mut q = shifted();
            q.body_shift_m = [0.03, 0.03];
            q.foot_radial_m = [0.0, 0.0, -0.03, -0.03, -0.03, 0.0];
            q.body_height_m = 0.02;
            q
        }];
        for p in postures {
            c.set_command(&walking(p)).unwrap();
            for _ in 0..150 {
                c.tick(dt, &mut out).unwrap();
                let goals: [u16; 18] = core::array::from_fn(|k| out.servo_goals[k].position);
                if let Some(g) = prev {
                    for k in 0..18 {
                        largest_step = largest_step.max(goals[k].abs_diff(g[k]));
                    }
                }
                prev = Some(goals);
                for leg in &out.joint_velocities_rad_s {
                    for w in leg {
                        assert!(w.abs() < NO_LOAD_SPEED_RAD_S, "{w} rad/s");
                    }
                }
                assert_eq!(out.clamp_count(), 0);
            }
        }
        // The largest tick-to-tick goal change stays within what the servo turns in a tick.
        let reachable = (NO_LOAD_SPEED_RAD_S * dt / RAD_PER_TICK).floor() as u16;
        assert!(largest_step <= reachable, "{largest_step} > {reachable}");
        // The same walk with the posture jump but without its smoothing would step further:
        // the shifted posture moves the feet by several centimetres at once.
        assert!(largest_step < 40, "{largest_step}");
    }

    #[test]
    fn a_refused_posture_names_its_field_and_changes_nothing() {
        let mut c = Controller::paper().unwrap();
        c.set_command(&walking(shifted())).unwrap();
        let before = *c.command();
        let mut bad = shifted();
        bad.body_shift_m[0] = 0.5;
        let e = c.set_command(&walking(bad)).unwrap_err().to_string();
        assert_eq!(
            e,
            "command.posture.body_shift_m[0] = 0.5 is out of range: allowed -0.06 ..= 0.06"
        );
        let mut nan = shifted();
        nan.foot_tangential_m[4] = f64::NAN;
        let e = c.set_command(&walking(nan)).unwrap_err().to_string();
        assert!(
            e.starts_with("command.posture.foot_tangential_m[4] = NaN"),
            "{e}"
        );
        assert_eq!(*c.command(), before);
    }

    #[test]
    fn a_stride_out_of_reach_is_refused_with_the_range_that_would_reach() {
        let c = Controller::paper().unwrap();
        // Lowered body, feet far out and a long, high step: the legs cannot stretch so far.
        let mut p = Posture {
            body_height_m: -0.03,
            ..Posture::default()
        };
        p.foot_radial_m[2] = 0.05;
        let cmd = Command {
            step_size_m: [0.08; NUM_LEGS],
            step_height_m: [0.06; NUM_LEGS],
            ..walking(p)
        };
        match c.check_command(&cmd).unwrap_err() {
            Error::OutOfReach {
                field,
                value,
                min,
                max,
                leg,
            } => {
                assert_eq!(field, "command.posture.foot_radial_m[2]");
                assert_eq!((value, leg), (0.05, "LR"));
                assert!(min < max && max < 0.05, "{min} ..= {max}");
                // The reported range is what the check accepts.
                let mut ok = cmd;
                ok.posture.foot_radial_m[2] = max;
                assert!(c.check_command(&ok).is_ok());
                ok.posture.foot_radial_m[2] = max + 2e-3;
                assert!(c.check_command(&ok).is_err());
            }
            other => panic!("{other}"),
        }
    }

    #[test]
    fn neighbouring_strides_may_not_overlap() {
        // The paper's legs stand 0.253 m apart, so the default 0.03 m gap binds only in
        // extreme postures; a stricter gap of 0.18 m shows the check.
        let mut params = crate::controller::ControllerParams::default();
        params.limits.posture.min_foot_gap_m = 0.18;
        let g = RobotGeometry::paper();
        let c =
            Controller::new(g.clone(), crate::servo::ServoMap::for_geometry(&g), params).unwrap();
        let mut p = Posture::default();
        // LF moves clockwise and RF counter-clockwise: about 0.166 m apart.
        p.foot_tangential_m[0] = -0.05;
        p.foot_tangential_m[5] = 0.05;
        let mut cmd = walking(p);
        cmd.step_size_m = [0.0; NUM_LEGS];
        let e = c.check_command(&cmd).unwrap_err().to_string();
        assert!(
            e.starts_with("invalid configuration: command.posture (legs RF and LF)"),
            "{e}"
        );
        p.foot_tangential_m[5] = 0.0;
        assert!(c.check_command(&walking(p)).is_err());
        p.foot_tangential_m[0] = -0.01;
        assert!(c
            .check_command(&Command {
                step_size_m: [0.0; NUM_LEGS],
                ..walking(p)
            })
            .is_ok());
    }

    #[test]
    fn fit_posture_scales_an_unreachable_posture_into_reach() {
        let c = Controller::paper().unwrap();
        let mut far = Posture {
            body_height_m: -0.03,
            ..Posture::default()
        };
        far.foot_radial_m = [0.05; NUM_LEGS];
        let cmd = Command {
            step_size_m: [0.08; NUM_LEGS],
            step_height_m: [0.06; NUM_LEGS],
            ..walking(far)
        };
        assert!(c.check_command(&cmd).is_err());
        let fit = c.fit_posture(&cmd);
        assert!(c.check_command(&fit).is_ok());
        // The same direction, shorter, and nothing else changed.
        let k = fit.posture.body_height_m / far.body_height_m;
        assert!(k > 0.0 && k < 1.0, "{k}");
        assert_eq!(fit.posture.foot_radial_m[3], k * 0.05);
        assert_eq!((fit.step_size_m, fit.gait), (cmd.step_size_m, cmd.gait));
        // A reachable posture is kept as it is; a command wrong elsewhere stays wrong.
        let ok = walking(shifted());
        assert_eq!(c.fit_posture(&ok), ok);
        let bad = Command {
            frequency_hz: 9.0,
            ..walking(shifted())
        };
        assert!(c.check_command(&c.fit_posture(&bad)).is_err());
    }
}
