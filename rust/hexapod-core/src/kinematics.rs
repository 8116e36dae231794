//! Robot geometry, leg forward kinematics (eq. 5), inverse kinematics (eq. 6–11) and the
//! analytic leg Jacobian that replaces the garbled eq. (12)–(14).
//!
//! Frame and numbering: see the crate's top doc. All lengths in metres, angles in radians.
//!
//! FK, eq. (5), with `θ0` the leg's mounting angle, `C01 = cos(θ0 + θ1)`, `C23 = cos(θ2 + θ3)`:
//! ```text
//! x = L0 C0 + C01 (L1 + L2 C2 + L3 C23)
//! y = L0 S0 + S01 (L1 + L2 C2 + L3 C23)
//! z = L2 S2 + L3 S23
//! ```
//! IK, eq. (6)–(11), with one departure (docs/paper.md, "Eq. (8)–(11)"): (9)–(10) divide
//! `(x − L0 C0)` by `C01` to recover the horizontal reach, which fails for a leg pointing
//! sideways (`C01 = 0`); this code uses the reach `d − L1` of eq. (7) directly, which is the
//! same quantity. (8) takes the `θ3 ≤ 0` branch (knee above the hip–foot line).
//!
//! A target outside the reachable shell `|L2 − L3| ≤ √((d − L1)² + z²) ≤ L2 + L3` is moved
//! radially onto it, and joint angles outside the limits are clamped; both are reported in
//! [`IkReport`]. No input makes these functions return NaN: non-finite inputs are rejected
//! by the controller before they get here, and every square root and arccosine argument is
//! clamped to its domain.

use crate::angle::wrap_pi;
use crate::error::{in_range, Error, Result};
use crate::{JOINTS_PER_LEG, NUM_LEGS};
use ax12::HALF_TRAVEL_RAD;
use core::f64::consts::{FRAC_PI_2, FRAC_PI_6, PI};
use nalgebra::{Matrix3, Vector3};
use serde::{Deserialize, Serialize};

/// Joint angle limits of one joint role \[rad]: `[min, max]`.
pub type JointLimits = [f64; 2];

/// Geometry of the robot. `Default` (= [`RobotGeometry::paper`]) is the paper's robot.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RobotGeometry {
    /// L0: body centre to the coxa axis \[m] (100 mm, Section 4).
    pub hip_radius_m: f64,
    /// L1: coxa length, coxa axis to femur axis \[m] (53 mm).
    pub coxa_m: f64,
    /// L2: femur length \[m] (68 mm; printed "L3" in Section 4, docs/paper.md, "Link lengths").
    pub femur_m: f64,
    /// L3: tibia length \[m] (107 mm; printed "L4").
    pub tibia_m: f64,
    /// θ0: mounting angle of each leg around the body, from +x towards +y \[rad].
    /// Default: a regular hexagon, LF 30°, LM 90°, LR 150°, RR −150°, RM −90°, RF −30°
    /// (the paper gives no angles; its robot's body is a regular hexagon).
    pub mount_angles_rad: [f64; NUM_LEGS],
    /// Height of the hip above the ground when standing: the neutral feet are this far
    /// below the body frame's origin \[m].
    pub body_height_m: f64,
    /// Horizontal distance from the femur axis to the foot in the neutral stance \[m]
    /// (when `neutral_feet_m` is not given).
    pub neutral_reach_m: f64,
    /// Neutral foot points in the body frame \[m]; `None` derives them from the mounting
    /// angles: along the leg's mounting direction at `L0 + L1 + neutral_reach_m`, at
    /// `z = −body_height_m`.
    pub neutral_feet_m: Option<[[f64; 3]; NUM_LEGS]>,
    /// Joint limits per joint role (coxa, femur, tibia) \[rad], inside the AX-12A's 300°.
    pub joint_limits_rad: [JointLimits; JOINTS_PER_LEG],
}

impl Default for RobotGeometry {
    fn default() -> Self {
        Self::paper()
    }
}

/// The shortest length a geometry field accepts \[m]: a zero length (hips at the body's
/// centre, a leg without a coxa, a foot under the hip) is a typo, not a robot.
pub const MIN_LENGTH_M: f64 = 1e-3;

impl RobotGeometry {
    /// The paper's robot (Section 4, Table 1; docs/paper.md, "Link lengths").
    pub fn paper() -> Self {
        let deg = PI / 180.0;
        RobotGeometry {
            hip_radius_m: 0.100,
            coxa_m: 0.053,
            femur_m: 0.068,
            tibia_m: 0.107,
            mount_angles_rad: [
                FRAC_PI_6,
                FRAC_PI_2,
                5.0 * FRAC_PI_6,
                -5.0 * FRAC_PI_6,
                -FRAC_PI_2,
                -FRAC_PI_6,
            ],
            body_height_m: 0.090,
            neutral_reach_m: 0.100,
            neutral_feet_m: None,
            joint_limits_rad: [
                [-80.0 * deg, 80.0 * deg],
                [-100.0 * deg, 100.0 * deg],
                [-150.0 * deg, 20.0 * deg],
            ],
        }
    }

    /// Parses and validates a geometry from TOML text; missing fields take the paper's
    /// values. An array must have exactly its field's length (a longer one is refused,
    /// not cut).
    pub fn from_toml_str(text: &str) -> Result<Self> {
        /// Every array of `input` keeps its length in `parsed` (the typed value written
        /// back); `path` names the field.
        fn exact_lengths(input: &toml::Value, parsed: &toml::Value, path: &str) -> Result<()> {
            match (input, parsed) {
                (toml::Value::Table(a), toml::Value::Table(b)) => {
                    for (key, v) in a {
                        if let Some(w) = b.get(key) {
                            exact_lengths(v, w, &format!("{path}.{key}"))?;
                        }
                    }
                    Ok(())
                }
                (toml::Value::Array(a), toml::Value::Array(b)) => {
                    if a.len() != b.len() {
                        return Err(Error::InvalidConfig {
                            field: path.to_string(),
                            reason: format!("has {} values, expected {}", a.len(), b.len()),
                        });
                    }
                    for (i, (v, w)) in a.iter().zip(b).enumerate() {
                        exact_lengths(v, w, &format!("{path}[{i}]"))?;
                    }
                    Ok(())
                }
                _ => Ok(()),
            }
        }
        let toml_error = |e: &dyn std::fmt::Display| Error::Toml(e.to_string());
        let g: RobotGeometry = toml::from_str(text).map_err(|e| toml_error(&e))?;
        let input: toml::Table = toml::from_str(text).map_err(|e| toml_error(&e))?;
        let parsed = toml::Value::try_from(&g).map_err(|e| toml_error(&e))?;
        exact_lengths(&toml::Value::Table(input), &parsed, "geometry")?;
        g.validate()?;
        Ok(g)
    }

    /// Reads [`RobotGeometry::from_toml_str`] from a file.
    pub fn from_toml_file(path: &std::path::Path) -> Result<Self> {
        let text = crate::files::read_text(path).map_err(|e| Error::Io {
            path: path.display().to_string(),
            reason: e.to_string(),
        })?;
        Self::from_toml_str(&text)
    }

    /// Serialises to TOML.
    pub fn to_toml_string(&self) -> Result<String> {
        toml::to_string(self).map_err(|e| Error::Toml(e.to_string()))
    }

    /// Checks every field: finite lengths of at least [`MIN_LENGTH_M`], limits ordered and
    /// inside the AX-12A's travel, and every neutral foot reachable within the joint limits.
    pub fn validate(&self) -> Result<()> {
        in_range(
            || "geometry.hip_radius_m".into(),
            self.hip_radius_m,
            MIN_LENGTH_M,
            2.0,
        )?;
        in_range(|| "geometry.coxa_m".into(), self.coxa_m, MIN_LENGTH_M, 1.0)?;
        in_range(
            || "geometry.femur_m".into(),
            self.femur_m,
            MIN_LENGTH_M,
            1.0,
        )?;
        in_range(
            || "geometry.tibia_m".into(),
            self.tibia_m,
            MIN_LENGTH_M,
            1.0,
        )?;
        in_range(
            || "geometry.body_height_m".into(),
            self.body_height_m,
            MIN_LENGTH_M,
            2.0,
        )?;
        in_range(
            || "geometry.neutral_reach_m".into(),
            self.neutral_reach_m,
            MIN_LENGTH_M,
            2.0,
        )?;
        for (i, a) in self.mount_angles_rad.iter().enumerate() {
            in_range(
                || format!("geometry.mount_angles_rad[{i}]"),
                *a,
                -2.0 * PI,
                2.0 * PI,
            )?;
        }
        for (j, [lo, hi]) in self.joint_limits_rad.iter().enumerate() {
            let name = crate::JOINT_NAMES[j];
            in_range(
                || format!("geometry.joint_limits_rad[{j}] ({name}) min"),
                *lo,
                -HALF_TRAVEL_RAD,
                HALF_TRAVEL_RAD,
            )?;
            in_range(
                || format!("geometry.joint_limits_rad[{j}] ({name}) max"),
                *hi,
                *lo,
                HALF_TRAVEL_RAD,
            )?;
        }
        if let Some(feet) = &self.neutral_feet_m {
            for (i, p) in feet.iter().enumerate() {
                for (k, v) in p.iter().enumerate() {
                    in_range(
                        || format!("geometry.neutral_feet_m[{i}][{k}]"),
                        *v,
                        -2.0,
                        2.0,
                    )?;
                }
            }
        }
        for leg in 0..NUM_LEGS {
            let p = self.neutral_foot(leg);
            let (_, report) = self.inverse(leg, &p);
            if report.workspace_clamped || report.limit_clamped {
                return Err(Error::InvalidConfig {
                    field: format!("geometry neutral foot of leg {}", crate::LEG_NAMES[leg]),
                    reason: format!(
                        "({:.4}, {:.4}, {:.4}) m is not reachable within the joint limits",
                        p.x, p.y, p.z
                    ),
                });
            }
        }
        Ok(())
    }

    /// Position of leg `leg`'s coxa axis in the body frame \[m] (`L0 (C0, S0, 0)`).
    pub fn hip(&self, leg: usize) -> Vector3<f64> {
        let (s, c) = libm::sincos(self.mount_angles_rad[leg % NUM_LEGS]);
        Vector3::new(self.hip_radius_m * c, self.hip_radius_m * s, 0.0)
    }

    /// Neutral foot point of leg `leg` in the body frame \[m] (the origin of its `R_i`).
    pub fn neutral_foot(&self, leg: usize) -> Vector3<f64> {
        let leg = leg % NUM_LEGS;
        if let Some(feet) = &self.neutral_feet_m {
            let p = feet[leg];
            return Vector3::new(p[0], p[1], p[2]);
        }
        let (s, c) = libm::sincos(self.mount_angles_rad[leg]);
        let r = self.hip_radius_m + self.coxa_m + self.neutral_reach_m;
        Vector3::new(r * c, r * s, -self.body_height_m)
    }

    /// Forward kinematics, eq. (5): foot position in the body frame \[m].
    pub fn forward(&self, leg: usize, q: &[f64; 3]) -> Vector3<f64> {
        let (s0, c0) = libm::sincos(self.mount_angles_rad[leg % NUM_LEGS]);
        let (s01, c01) = libm::sincos(self.mount_angles_rad[leg % NUM_LEGS] + q[0]);
        let (s2, c2) = libm::sincos(q[1]);
        let (s23, c23) = libm::sincos(q[1] + q[2]);
        let reach = self.coxa_m + self.femur_m * c2 + self.tibia_m * c23;
        Vector3::new(
            self.hip_radius_m * c0 + c01 * reach,
            self.hip_radius_m * s0 + s01 * reach,
            self.femur_m * s2 + self.tibia_m * s23,
        )
    }

    /// Leg Jacobian `∂p/∂q` of eq. (5) [m/rad].
    pub fn jacobian(&self, leg: usize, q: &[f64; 3]) -> Matrix3<f64> {
        self.jacobian_from_trig(&self.trig(self.mount_angles_rad[leg % NUM_LEGS], q))
    }

    /// The sines and cosines of a leg's joint sums for mounting angle `theta0` and `q`.
    fn trig(&self, theta0: f64, q: &[f64; 3]) -> LegTrig {
        let (s01, c01) = libm::sincos(theta0 + q[0]);
        let (s2, c2) = libm::sincos(q[1]);
        let (s23, c23) = libm::sincos(q[1] + q[2]);
        LegTrig {
            s01,
            c01,
            s2,
            c2,
            s23,
            c23,
        }
    }

    fn jacobian_from_trig(&self, t: &LegTrig) -> Matrix3<f64> {
        let (l1, l2, l3) = (self.coxa_m, self.femur_m, self.tibia_m);
        let reach = l1 + l2 * t.c2 + l3 * t.c23;
        let dr2 = -(l2 * t.s2 + l3 * t.s23);
        let dr3 = -l3 * t.s23;
        Matrix3::new(
            -t.s01 * reach,
            t.c01 * dr2,
            t.c01 * dr3,
            t.c01 * reach,
            t.s01 * dr2,
            t.s01 * dr3,
            0.0,
            l2 * t.c2 + l3 * t.c23,
            l3 * t.c23,
        )
    }

    /// Inverse kinematics, eq. (6)–(11) (with the fix described in the module doc):
    /// joint angles for a foot target in the body frame, clamped to the workspace and the
    /// joint limits, with a report of what was clamped.
    pub fn inverse(&self, leg: usize, target: &Vector3<f64>) -> ([f64; 3], IkReport) {
        let mount = libm::sincos(self.mount_angles_rad[leg % NUM_LEGS]);
        let (q, _, report) = self.solve(leg, mount, target);
        (q, report)
    }

    /// Joint velocities `q̇ = J⁻¹ ṗ` [rad/s] for a foot velocity `ṗ` [m/s] at joint angles
    /// `q`; near a singularity (straight knee or foot over the coxa axis) a damped
    /// least-squares inverse with damping [`SINGULARITY_DAMPING_M`] keeps them finite.
    pub fn joint_velocities(
        &self,
        leg: usize,
        q: &[f64; 3],
        foot_velocity: &Vector3<f64>,
    ) -> [f64; 3] {
        self.velocities_from_trig(
            &self.trig(self.mount_angles_rad[leg % NUM_LEGS], q),
            foot_velocity,
        )
    }

    fn velocities_from_trig(&self, t: &LegTrig, v: &Vector3<f64>) -> [f64; 3] {
        let (l1, l2, l3) = (self.coxa_m, self.femur_m, self.tibia_m);
        let lam2 = SINGULARITY_DAMPING_M * SINGULARITY_DAMPING_M;
        // Tangential part: θ̇1 = v_t / reach, with v_t the velocity across the leg.
        let reach = l1 + l2 * t.c2 + l3 * t.c23;
        let v_t = -t.s01 * v.x + t.c01 * v.y;
        let dq1 = if reach.abs() >= SINGULARITY_DAMPING_M {
            v_t / reach
        } else {
            reach * v_t / (reach * reach + lam2)
        };
        // Radial and vertical part: [ρ̇, ż] = M [θ̇2, θ̇3], det M = L2 L3 sin θ3.
        let v_r = t.c01 * v.x + t.s01 * v.y;
        let m11 = -(l2 * t.s2 + l3 * t.s23);
        let m12 = -l3 * t.s23;
        let m21 = l2 * t.c2 + l3 * t.c23;
        let m22 = l3 * t.c23;
        let det = m11 * m22 - m12 * m21; // = L2 L3 sin θ3
        let (dq2, dq3) = if det.abs() >= SINGULARITY_DAMPING_M * (l2 + l3) {
            (
                (m22 * v_r - m12 * v.z) / det,
                (-m21 * v_r + m11 * v.z) / det,
            )
        } else {
            // q̇ = Mᵀ (M Mᵀ + λ² I)⁻¹ v.
            let a = m11 * m11 + m12 * m12 + lam2;
            let b = m11 * m21 + m12 * m22;
            let d = m21 * m21 + m22 * m22 + lam2;
            let det_n = a * d - b * b;
            let w1 = (d * v_r - b * v.z) / det_n;
            let w2 = (-b * v_r + a * v.z) / det_n;
            (m11 * w1 + m21 * w2, m12 * w1 + m22 * w2)
        };
        [dq1, dq2, dq3]
    }

    /// IK and the trigonometry the Jacobian needs, in one pass (the controller's hot path),
    /// with `mount` = `(sin θ0, cos θ0)` of the leg.
    pub(crate) fn solve(
        &self,
        leg: usize,
        mount: (f64, f64),
        target: &Vector3<f64>,
    ) -> ([f64; 3], LegTrig, IkReport) {
        let leg = leg % NUM_LEGS;
        let (l1, l2, l3) = (self.coxa_m, self.femur_m, self.tibia_m);
        let theta0 = self.mount_angles_rad[leg];
        let (s0, c0) = mount;
        // (6)–(7): direction and horizontal distance from the coxa axis.
        let dx = target.x - self.hip_radius_m * c0;
        let dy = target.y - self.hip_radius_m * s0;
        let d = (dx * dx + dy * dy).sqrt();
        let (mut q1, c01, s01) = if d > MIN_HORIZONTAL_DISTANCE_M {
            (wrap_pi(libm::atan2(dy, dx) - theta0), dx / d, dy / d)
        } else {
            (0.0, c0, s0) // foot over the coxa axis: keep the coxa at its zero.
        };
        let mut rho = d - l1;
        let mut z = target.z;
        // Reachable shell of the femur–tibia pair (compared squared: no root unless clamping).
        let r_max = l2 + l3;
        let r_min = (l2 - l3).abs();
        let r2 = rho * rho + z * z;
        let mut workspace_clamped = false;
        if r2 > r_max * r_max {
            let scale = r_max / r2.sqrt();
            rho *= scale;
            z *= scale;
            workspace_clamped = true;
        } else if r2 < r_min * r_min {
            if r2 > 0.0 {
                let scale = r_min / r2.sqrt();
                rho *= scale;
                z *= scale;
            } else {
                rho = r_min;
                z = 0.0;
            }
            workspace_clamped = true;
        }
        // (8): θ3 ≤ 0 branch.
        let k = ((rho * rho + z * z - l2 * l2 - l3 * l3) / (2.0 * l2 * l3)).clamp(-1.0, 1.0);
        let c3 = k;
        let s3 = -(1.0 - k * k).max(0.0).sqrt();
        let mut q3 = libm::atan2(s3, c3);
        // (9)–(11) with the reach ρ = d − L1 in place of (x − L0 C0)/C01 − L1.
        let p = l2 + l3 * c3;
        let q = l3 * s3;
        let s2n = p * z - q * rho;
        let c2n = q * z + p * rho;
        let mut q2 = libm::atan2(s2n, c2n);
        // Joint limits.
        let lim = &self.joint_limits_rad;
        let mut limit_clamped = false;
        for (angle, [lo, hi]) in [&mut q1, &mut q2, &mut q3].into_iter().zip(lim.iter()) {
            if *angle < *lo || *angle > *hi {
                *angle = angle.clamp(*lo, *hi);
                limit_clamped = true;
            }
        }
        let qv = [q1, q2, q3];
        let trig = if limit_clamped {
            self.trig(theta0, &[q1, q2, q3])
        } else {
            let n = (s2n * s2n + c2n * c2n).sqrt();
            let (s2, c2) = if n > 0.0 {
                (s2n / n, c2n / n)
            } else {
                (0.0, 1.0)
            };
            LegTrig {
                s01,
                c01,
                s2,
                c2,
                s23: s2 * c3 + c2 * s3,
                c23: c2 * c3 - s2 * s3,
            }
        };
        let reached = if workspace_clamped || limit_clamped {
            self.forward(leg, &qv)
        } else {
            *target
        };
        let report = IkReport {
            workspace_clamped,
            limit_clamped,
            error_m: (reached - target).norm(),
        };
        (qv, trig, report)
    }

    /// Joint velocities from the trigonometry of [`RobotGeometry::solve`].
    pub(crate) fn velocities(&self, t: &LegTrig, v: &Vector3<f64>) -> [f64; 3] {
        self.velocities_from_trig(t, v)
    }
}

/// Below this horizontal distance from the coxa axis the coxa angle is undefined \[m].
pub const MIN_HORIZONTAL_DISTANCE_M: f64 = 1e-9;
/// Damping of the least-squares inverse near a singularity \[m].
pub const SINGULARITY_DAMPING_M: f64 = 1e-4;

/// Sines and cosines of a leg's joint sums, shared by IK and the Jacobian.
#[derive(Debug, Clone, Copy)]
pub(crate) struct LegTrig {
    s01: f64,
    c01: f64,
    s2: f64,
    c2: f64,
    s23: f64,
    c23: f64,
}

/// What the IK had to change to produce joint angles.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct IkReport {
    /// The target was outside the reachable shell and was moved onto it.
    pub workspace_clamped: bool,
    /// A joint angle was outside its limits and was clamped.
    pub limit_clamped: bool,
    /// Distance between the target and the foot position the returned angles reach \[m].
    pub error_m: f64,
}

impl IkReport {
    /// Anything clamped.
    pub fn clamped(&self) -> bool {
        self.workspace_clamped || self.limit_clamped
    }
}

#[cfg(test)]
mod tests;
