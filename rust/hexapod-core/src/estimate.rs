//! Proprioceptive state estimation: which feet are on the ground and how the body moves,
//! from nothing but the 18 servos' present position, speed and load. One implementation for
//! the simulation and the robot: [`crate::observation::build`] calls it, so every driver
//! computes the same estimate from the same servo readings.
//!
//! ## Contact: foot height, foot speed and the femur's load
//! Each foot's position `p_i` (eq. 5) and velocity `ṗ_i = J(q_i) q̇_i` come from the joint
//! angles and speeds ([`RobotGeometry::forward`], [`RobotGeometry::jacobian`]). A foot counts
//! as on the ground when all three hold:
//! - it is within [`EstimatorParams::contact_height_m`] of the lowest foot (a swing lifts
//!   the foot; the stance feet share the ground);
//! - it moves vertically slower than [`EstimatorParams::contact_speed_m_s`] (a foot that
//!   lifts off or comes down is in the air);
//! - its femur servo does not pull the foot up harder than
//!   [`EstimatorParams::max_femur_lift_load`] of the stall torque: a stance leg's femur
//!   pushes the foot down to carry the body (a negative load along the femur's positive,
//!   raising direction), a leg that accelerates upwards pulls it up.
//!
//! The joint loads alone do not tell stance from swing on these servos: a swinging leg's
//! servos saturate while they accelerate it, so the foot force the loads would imply
//! through `J⁻ᵀ` is larger in the air than on the ground. The thresholds' defaults are
//! chosen against the simulator's contacts; `scripts/estimator_accuracy.py` reports the
//! precision and recall.
//!
//! ## Body velocity: leg odometry
//! A foot on the ground does not move in the world, so in the body frame it moves against
//! the body's motion: `ṗ_i = −v − ω × p_i`, with `p_i` the foot's position (eq. 5) and
//! `ṗ_i = J(q_i) q̇_i` its velocity from the joint speeds. The planar rigid motion
//! `(v_x, v_y, ω_z)` that best fits the stance feet's horizontal velocities in least squares
//! is the estimate: two equations per foot in contact,
//! `ṗ_x = −v_x + ω p_y`, `ṗ_y = −v_y − ω p_x`, solved through their 3×3 normal equations.
//! With one foot in contact `ω_z = 0` and `v = −ṗ`; with none the estimate is zero. The
//! frame is the body frame (x forward, y left), which is the yaw frame of the task command
//! up to the body's roll and pitch.

use crate::kinematics::RobotGeometry;
use crate::{JOINTS_PER_LEG, NUM_JOINTS, NUM_LEGS};
use nalgebra::{Matrix3, Vector3};
use serde::{Deserialize, Serialize};

use crate::error::{in_range, Result};

/// Entries of the body-velocity estimate: v_x, v_y [m/s] and the yaw rate [rad/s].
pub const ODOMETRY_LEN: usize = 3;

/// Parameters of the estimate.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct EstimatorParams {
    /// A foot on the ground is at most this far above the lowest foot \[m].
    pub contact_height_m: f64,
    /// A foot on the ground moves vertically slower than this [m/s].
    pub contact_speed_m_s: f64,
    /// A foot on the ground has a femur load below this signed fraction of the stall
    /// torque (positive raises the femur).
    pub max_femur_lift_load: f64,
}

impl Default for EstimatorParams {
    fn default() -> Self {
        EstimatorParams {
            contact_height_m: 0.012,
            contact_speed_m_s: 0.08,
            max_femur_lift_load: 0.2,
        }
    }
}

impl EstimatorParams {
    /// Checks the fields (finite, in range).
    pub fn validate(&self) -> Result<()> {
        in_range(
            || "estimator.contact_height_m".into(),
            self.contact_height_m,
            0.0,
            1.0,
        )?;
        in_range(
            || "estimator.contact_speed_m_s".into(),
            self.contact_speed_m_s,
            0.0,
            100.0,
        )?;
        in_range(
            || "estimator.max_femur_lift_load".into(),
            self.max_femur_lift_load,
            -1.0,
            1.0,
        )?;
        Ok(())
    }
}

/// The estimate of one instant.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Estimate {
    /// Whether each leg's foot is on the ground.
    pub contact: [bool; NUM_LEGS],
    /// v_x, v_y [m/s] in the body frame and the yaw rate [rad/s].
    pub velocity: [f64; ODOMETRY_LEN],
}

/// The estimate from joint angles \[rad], joint speeds [rad/s] and joint loads (signed
/// fractions of the stall torque, positive along the joint's positive direction), each in
/// servo order (`3·leg + joint`). Allocation-free.
pub fn estimate(
    geometry: &RobotGeometry,
    params: &EstimatorParams,
    angles: &[f64; NUM_JOINTS],
    speeds: &[f64; NUM_JOINTS],
    loads: &[f64; NUM_JOINTS],
) -> Estimate {
    let mut out = Estimate::default();
    let mut feet = [Vector3::<f64>::zeros(); NUM_LEGS];
    let mut feet_v = [Vector3::<f64>::zeros(); NUM_LEGS];
    let mut lowest = f64::INFINITY;
    for leg in 0..NUM_LEGS {
        let k = JOINTS_PER_LEG * leg;
        let q = [angles[k], angles[k + 1], angles[k + 2]];
        feet[leg] = geometry.forward(leg, &q);
        feet_v[leg] =
            geometry.jacobian(leg, &q) * Vector3::new(speeds[k], speeds[k + 1], speeds[k + 2]);
        if feet[leg].z < lowest {
            lowest = feet[leg].z;
        }
    }
    // Normal equations of the stance feet's rigid-motion fit (module doc).
    let mut ata = Matrix3::<f64>::zeros();
    let mut atb = Vector3::<f64>::zeros();
    let mut on_ground = 0usize;
    for leg in 0..NUM_LEGS {
        let (p, u) = (feet[leg], feet_v[leg]);
        let femur_load = loads[JOINTS_PER_LEG * leg + 1];
        // Written so that NaN fails every test.
        let contact = p.z - lowest <= params.contact_height_m
            && u.z.abs() < params.contact_speed_m_s
            && femur_load < params.max_femur_lift_load;
        if !contact {
            continue;
        }
        out.contact[leg] = true;
        // Rows (−1, 0, p_y)·x = u_x and (0, −1, −p_x)·x = u_y.
        let (px, py) = (p.x, p.y);
        ata += Matrix3::new(1.0, 0.0, -py, 0.0, 1.0, px, -py, px, px * px + py * py);
        atb += Vector3::new(-u.x, -u.y, py * u.x - px * u.y);
        on_ground += 1;
    }
    out.velocity = match on_ground {
        0 => [0.0; ODOMETRY_LEN],
        1 => [atb.x, atb.y, 0.0],
        _ => match ata.try_inverse() {
            Some(inv) => {
                let x = inv * atb;
                [x.x, x.y, x.z]
            }
            None => [0.0; ODOMETRY_LEN],
        },
    };
    if !out.velocity.iter().all(|v| v.is_finite()) {
        out.velocity = [0.0; ODOMETRY_LEN];
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Joint angles that put every foot at `feet` (body frame), by the core's IK.
    fn angles_for(g: &RobotGeometry, feet: &[Vector3<f64>; NUM_LEGS]) -> [f64; NUM_JOINTS] {
        let mut q = [0.0; NUM_JOINTS];
        for leg in 0..NUM_LEGS {
            let (a, report) = g.inverse(leg, &feet[leg]);
            assert!(!report.clamped(), "leg {leg} out of reach");
            q[3 * leg..3 * leg + 3].copy_from_slice(&a);
        }
        q
    }

    /// Joint speeds that move each stance foot as a planar body motion (v, ω) requires, and
    /// each other foot at `swing_v`.
    fn speeds_for(
        g: &RobotGeometry,
        q: &[f64; NUM_JOINTS],
        v: [f64; 3],
        stance: &[usize],
        swing_v: Vector3<f64>,
    ) -> [f64; NUM_JOINTS] {
        let mut qd = [0.0; NUM_JOINTS];
        for leg in 0..NUM_LEGS {
            let ql = [q[3 * leg], q[3 * leg + 1], q[3 * leg + 2]];
            let p = g.forward(leg, &ql);
            let u = if stance.contains(&leg) {
                Vector3::new(-v[0] + v[2] * p.y, -v[1] - v[2] * p.x, 0.0)
            } else {
                swing_v
            };
            let s = g.jacobian(leg, &ql).try_inverse().unwrap() * u;
            qd[3 * leg..3 * leg + 3].copy_from_slice(s.as_slice());
        }
        qd
    }

    /// Feet at their neutral points, those not in `stance` lifted by `lift` [m].
    fn pose(g: &RobotGeometry, stance: &[usize], lift: f64) -> [f64; NUM_JOINTS] {
        let feet: [Vector3<f64>; NUM_LEGS] = core::array::from_fn(|l| {
            let mut p = g.neutral_foot(l);
            if !stance.contains(&l) {
                p.z += lift;
            }
            p
        });
        angles_for(g, &feet)
    }

    #[test]
    fn finds_the_stance_feet_and_recovers_a_planar_motion_exactly() {
        let g = RobotGeometry::paper();
        let p = EstimatorParams::default();
        let stance = [0usize, 2, 4];
        let q = pose(&g, &stance, 0.03);
        let v = [0.08, -0.03, 0.25];
        let qd = speeds_for(&g, &q, v, &stance, Vector3::new(0.1, 0.0, 0.0));
        // Stance femurs push down, swing femurs carry their leg.
        let loads: [f64; NUM_JOINTS] = core::array::from_fn(|k| {
            if k % 3 == 1 {
                if stance.contains(&(k / 3)) {
                    -0.2
                } else {
                    0.05
                }
            } else {
                0.0
            }
        });
        let e = estimate(&g, &p, &q, &qd, &loads);
        for leg in 0..NUM_LEGS {
            assert_eq!(e.contact[leg], stance.contains(&leg), "leg {leg}: {e:?}");
        }
        for i in 0..3 {
            assert!(
                (e.velocity[i] - v[i]).abs() < 1e-9,
                "{:?} against {v:?}",
                e.velocity
            );
        }
        // A swing foot low but rising fast, or low but with its femur pulling up hard, is
        // in the air; the stance estimate does not move.
        let q_low = pose(&g, &stance, 0.005);
        let qd_up = speeds_for(&g, &q_low, v, &stance, Vector3::new(0.0, 0.0, 0.2));
        let e_up = estimate(&g, &p, &q_low, &qd_up, &loads);
        assert_eq!(e_up.contact, e.contact);
        for i in 0..3 {
            assert!(
                (e_up.velocity[i] - v[i]).abs() < 1e-9,
                "{:?}",
                e_up.velocity
            );
        }
        let qd_slow = speeds_for(&g, &q_low, v, &stance, Vector3::zeros());
        let mut pulling = loads;
        for leg in [1usize, 3, 5] {
            pulling[3 * leg + 1] = 0.6;
        }
        assert_eq!(
            estimate(&g, &p, &q_low, &qd_slow, &pulling).contact,
            e.contact
        );
        // The same low, slow foot with a carrying femur is on the ground.
        let all = estimate(&g, &p, &q_low, &qd_slow, &loads);
        assert_eq!(all.contact, [true; NUM_LEGS]);
    }

    #[test]
    fn one_foot_gives_translation_only_and_none_gives_zero() {
        let g = RobotGeometry::paper();
        let p = EstimatorParams::default();
        let q = pose(&g, &[1], 0.03);
        let qd = speeds_for(&g, &q, [0.05, 0.02, 0.0], &[1], Vector3::zeros());
        let e = estimate(&g, &p, &q, &qd, &[0.0; NUM_JOINTS]);
        assert_eq!(e.contact, [false, true, false, false, false, false]);
        assert!((e.velocity[0] - 0.05).abs() < 1e-9 && (e.velocity[1] - 0.02).abs() < 1e-9);
        assert_eq!(e.velocity[2], 0.0);
        let lifting = [0.5; NUM_JOINTS];
        let e = estimate(&g, &p, &q, &qd, &lifting);
        assert_eq!(e.contact, [false; NUM_LEGS]);
        assert_eq!(e.velocity, [0.0; 3]);
    }

    #[test]
    fn non_finite_readings_give_no_contact_and_a_finite_estimate() {
        let g = RobotGeometry::paper();
        let p = EstimatorParams::default();
        let e = estimate(
            &g,
            &p,
            &[f64::NAN; NUM_JOINTS],
            &[f64::INFINITY; NUM_JOINTS],
            &[f64::NAN; NUM_JOINTS],
        );
        assert_eq!(e.contact, [false; NUM_LEGS]);
        assert!(e.velocity.iter().all(|v| v.is_finite()));
        assert!(EstimatorParams {
            contact_height_m: -1.0,
            ..p
        }
        .validate()
        .unwrap_err()
        .to_string()
        .contains("estimator.contact_height_m"));
    }
}
