use super::*;
use crate::LEG_NAMES;

fn geo() -> RobotGeometry {
    RobotGeometry::paper()
}

#[test]
fn reach_120_mm_foot_80_mm_below() {
    // docs/paper.md, "Eq. (8)–(11)": reach (d − L1) 120 mm, foot 80 mm below the hip:
    // θ2 = 10.87°, θ3 = −71.05°.
    let g = geo();
    for leg in 0..6 {
        let th0 = g.mount_angles_rad[leg];
        let d = g.coxa_m + 0.120;
        let p = g.hip(leg) + Vector3::new(d * th0.cos(), d * th0.sin(), -0.080);
        let (q, report) = g.inverse(leg, &p);
        assert!(!report.clamped(), "{report:?}");
        assert!(q[0].abs() < 1e-12, "{}: θ1 {}", LEG_NAMES[leg], q[0]);
        assert!(
            (q[1].to_degrees() - 10.87).abs() < 0.01,
            "θ2 {}",
            q[1].to_degrees()
        );
        assert!(
            (q[2].to_degrees() + 71.05).abs() < 0.01,
            "θ3 {}",
            q[2].to_degrees()
        );
        assert!((g.forward(leg, &q) - p).norm() < 1e-12);
    }
}

/// FK∘IK over a Cartesian grid around every leg: every target the IK reports reachable is
/// reached within 1e-9 m (the middle legs point along ±y, where the printed eq. 9–10 would
/// divide by cos(θ0 + θ1) = 0).
#[test]
fn fk_of_ik_round_trip_over_the_workspace() {
    let g = geo();
    let mut checked = 0;
    for leg in 0..6 {
        let hip = g.hip(leg);
        let (s0, c0) = libm::sincos(g.mount_angles_rad[leg]);
        for i in 0..=20 {
            for j in -10..=10 {
                for k in -10..=10 {
                    let radial = g.coxa_m + 0.01 * i as f64;
                    let lateral = 0.012 * j as f64;
                    let z = 0.015 * k as f64;
                    let p = hip
                        + Vector3::new(radial * c0 - lateral * s0, radial * s0 + lateral * c0, z);
                    let (q, report) = g.inverse(leg, &p);
                    assert!(q.iter().all(|x| x.is_finite()));
                    if report.clamped() {
                        // Clamped: the reported error is the true distance.
                        let reached = g.forward(leg, &q);
                        assert!(((reached - p).norm() - report.error_m).abs() < 1e-12);
                        assert!(report.error_m > 0.0 || report.limit_clamped);
                        continue;
                    }
                    let err = (g.forward(leg, &q) - p).norm();
                    assert!(err < 1e-9, "leg {leg} {p:?}: {err}");
                    assert_eq!(report.error_m, 0.0);
                    checked += 1;
                }
            }
        }
    }
    assert!(checked > 20_000, "only {checked} reachable grid points");
}

/// IK∘FK over a grid of joint space inside the limits gives back the angles.
#[test]
fn ik_of_fk_recovers_the_joint_angles() {
    let g = geo();
    let [c, f, t] = g.joint_limits_rad;
    for leg in 0..6 {
        for a in 0..=8 {
            for b in 0..=8 {
                for e in 1..=8 {
                    let q = [
                        c[0] + (c[1] - c[0]) * a as f64 / 8.0,
                        f[0] + (f[1] - f[0]) * b as f64 / 8.0,
                        // θ3 ≤ 0 branch, away from the straight knee.
                        t[0] + (0.0 - 0.05 - t[0]) * e as f64 / 8.0,
                    ];
                    let p = g.forward(leg, &q);
                    let (back, report) = g.inverse(leg, &p);
                    if report.clamped() {
                        continue;
                    }
                    for m in 0..3 {
                        assert!(
                            (back[m] - q[m]).abs() < 1e-8,
                            "leg {leg} q {q:?} back {back:?}"
                        );
                    }
                }
            }
        }
    }
}

#[test]
fn jacobian_matches_finite_differences_of_fk() {
    let g = geo();
    let h = 1e-6;
    for leg in 0..6 {
        for q in [
            [0.1, 0.3, -1.2],
            [-0.5, -0.4, -0.6],
            [0.7, 1.0, -2.0],
            [0.0, 0.0, -0.3],
        ] {
            let j = g.jacobian(leg, &q);
            for col in 0..3 {
                let mut qp = q;
                let mut qm = q;
                qp[col] += h;
                qm[col] -= h;
                let fd = (g.forward(leg, &qp) - g.forward(leg, &qm)) / (2.0 * h);
                for row in 0..3 {
                    assert!(
                        (j[(row, col)] - fd[row]).abs() < 1e-8,
                        "leg {leg} {q:?} ({row},{col})"
                    );
                }
            }
        }
    }
}

/// Joint velocities from the Jacobian equal finite differences of the IK along a foot
/// velocity, including the sideways middle legs.
#[test]
fn joint_velocities_match_finite_differences_of_ik() {
    let g = geo();
    let h = 1e-7;
    for leg in 0..6 {
        let p0 = g.neutral_foot(leg);
        for v in [
            Vector3::new(0.1, 0.0, 0.0),
            Vector3::new(0.0, -0.2, 0.05),
            Vector3::new(-0.05, 0.07, -0.3),
        ] {
            for offset in [Vector3::zeros(), Vector3::new(0.03, -0.02, 0.02)] {
                let p = p0 + offset;
                let (q, _) = g.inverse(leg, &p);
                let qd = g.joint_velocities(leg, &q, &v);
                let (qp, _) = g.inverse(leg, &(p + v * h));
                let (qm, _) = g.inverse(leg, &(p - v * h));
                for m in 0..3 {
                    let fd = (qp[m] - qm[m]) / (2.0 * h);
                    assert!(
                        (qd[m] - fd).abs() < 1e-6 * (1.0 + fd.abs()),
                        "leg {leg} j{m}: {} vs {fd}",
                        qd[m]
                    );
                }
                // And J q̇ gives back the foot velocity.
                let back = g.jacobian(leg, &q) * Vector3::new(qd[0], qd[1], qd[2]);
                assert!((back - v).norm() < 1e-12);
            }
        }
    }
}

#[test]
fn unreachable_targets_are_clamped_reported_and_finite() {
    let g = geo();
    let far = Vector3::new(1.0, 1.0, -1.0);
    let (q, r) = g.inverse(0, &far);
    assert!(r.workspace_clamped);
    assert!(q.iter().all(|x| x.is_finite()));
    assert!((r.error_m - (g.forward(0, &q) - far).norm()).abs() < 1e-12);
    // The clamped foot lies on the shell L2 + L3 from the femur axis (when no limit hit).
    for p in [
        Vector3::zeros(),
        g.hip(1),
        g.hip(1) + Vector3::new(0.0, g.coxa_m, 0.0),
        Vector3::new(0.0, 0.3, 0.3),
        Vector3::new(1e9, -1e9, 1e9),
    ] {
        let (q, r) = g.inverse(1, &p);
        assert!(q.iter().all(|x| x.is_finite()), "{p:?}");
        assert!(r.clamped(), "{p:?}");
        assert!(r.error_m.is_finite());
        let qd = g.joint_velocities(1, &q, &Vector3::new(1.0, 1.0, 1.0));
        assert!(qd.iter().all(|x| x.is_finite()), "{p:?} {qd:?}");
    }
    // Joint limits hold for any clamped output.
    for leg in 0..6 {
        let (q, _) = g.inverse(leg, &Vector3::new(-0.5, 0.0, 0.5));
        for (m, lim) in g.joint_limits_rad.iter().enumerate() {
            assert!(q[m] >= lim[0] && q[m] <= lim[1]);
        }
    }
}

#[test]
fn singular_straight_knee_gives_finite_velocities() {
    let g = geo();
    let q = [0.0, 0.2, 0.0]; // straight knee: det = L2 L3 sin θ3 = 0
    let qd = g.joint_velocities(2, &q, &Vector3::new(0.0, 0.0, 0.1));
    assert!(qd.iter().all(|x| x.is_finite() && x.abs() < 1e4), "{qd:?}");
}

#[test]
fn geometry_toml_round_trip_and_errors() {
    let g = geo();
    let text = g.to_toml_string().unwrap();
    assert_eq!(RobotGeometry::from_toml_str(&text).unwrap(), g);
    // Missing fields take the paper's values.
    let partial = RobotGeometry::from_toml_str("tibia_m = 0.110\n").unwrap();
    assert_eq!(partial.tibia_m, 0.110);
    assert_eq!(partial.femur_m, 0.068);
    let e = RobotGeometry::from_toml_str("tibia_m = \"long\"").unwrap_err();
    assert!(matches!(e, Error::Toml(_)), "{e}");
    let e = RobotGeometry::from_toml_str("tibai_m = 0.1").unwrap_err();
    assert!(e.to_string().contains("tibai_m"), "{e}");
    let e = RobotGeometry::from_toml_str("femur_m = -0.068").unwrap_err();
    assert!(e.to_string().contains("geometry.femur_m = -0.068"), "{e}");
    let e = RobotGeometry::from_toml_str("body_height_m = nan").unwrap_err();
    assert!(
        e.to_string().contains("geometry.body_height_m = NaN"),
        "{e}"
    );
    let e = RobotGeometry::from_toml_str("neutral_reach_m = 0.5").unwrap_err();
    assert!(e.to_string().contains("not reachable"), "{e}");
    let e =
        RobotGeometry::from_toml_str("joint_limits_rad = [[-1.0, 1.0], [1.0, -1.0], [-2.0, 0.3]]")
            .unwrap_err();
    assert!(
        e.to_string().contains("joint_limits_rad[1] (femur) max"),
        "{e}"
    );
    let e =
        RobotGeometry::from_toml_file(std::path::Path::new("/nonexistent/robot.toml")).unwrap_err();
    assert!(matches!(e, Error::Io { .. }), "{e}");
}

#[test]
fn geometry_toml_arrays_must_have_their_exact_length() {
    let e = RobotGeometry::from_toml_str("mount_angles_rad = [0, 1, 2, 3, 4, 5, 6]").unwrap_err();
    assert_eq!(
        e.to_string(),
        "invalid configuration: geometry.mount_angles_rad: has 7 values, expected 6"
    );
    let e = RobotGeometry::from_toml_str(
        "joint_limits_rad = [[-1.0, 1.0, 2.0], [-1.0, 1.0], [-2.0, 0.3]]",
    )
    .unwrap_err();
    assert_eq!(
        e.to_string(),
        "invalid configuration: geometry.joint_limits_rad[0]: has 3 values, expected 2"
    );
    let e = RobotGeometry::from_toml_str(
        "joint_limits_rad = [[-1.0, 1.0], [-1.0, 1.0], [-2.0, 0.3], [0.0, 0.1]]",
    )
    .unwrap_err();
    assert!(e.to_string().contains("has 4 values, expected 3"), "{e}");
    let mut feet = String::from("neutral_feet_m = [");
    for _ in 0..6 {
        feet.push_str("[0.2, 0.1, -0.09, 0.0], ");
    }
    feet.push(']');
    let e = RobotGeometry::from_toml_str(&feet).unwrap_err();
    assert!(
        e.to_string()
            .contains("geometry.neutral_feet_m[0]: has 4 values, expected 3"),
        "{e}"
    );
}

/// Eq. (2)'s link transform with Table 1's columns: twist `α_j`, link length `d_j`, joint
/// angle `θ_j`, offset `r_j` (the modified Denavit–Hartenberg convention).
fn dh(alpha: f64, d: f64, theta: f64, r: f64) -> nalgebra::Matrix4<f64> {
    let (st, ct) = theta.sin_cos();
    let (sa, ca) = alpha.sin_cos();
    nalgebra::Matrix4::new(
        ct,
        -st,
        0.0,
        d,
        ca * st,
        ca * ct,
        -sa,
        -r * sa,
        sa * st,
        sa * ct,
        ca,
        r * ca,
        0.0,
        0.0,
        0.0,
        1.0,
    )
}

/// The foot by eq. (3): `BT0` (the hip at `L0` along `θ0`, turned by `θ0`) times the four
/// transforms of Table 1, with the twist π/2 on joint 2 or on joint 3.
fn dh_foot(g: &RobotGeometry, leg: usize, q: &[f64; 3], twist_on_joint: usize) -> Vector3<f64> {
    let th0 = g.mount_angles_rad[leg];
    let mut b = dh(0.0, 0.0, th0, 0.0);
    b[(0, 3)] = g.hip_radius_m * th0.cos();
    b[(1, 3)] = g.hip_radius_m * th0.sin();
    let twist = |j: usize| if j == twist_on_joint { FRAC_PI_2 } else { 0.0 };
    let t = b
        * dh(twist(1), 0.0, q[0], 0.0)
        * dh(twist(2), g.coxa_m, q[1], 0.0)
        * dh(twist(3), g.femur_m, q[2], 0.0)
        * dh(0.0, g.tibia_m, 0.0, 0.0);
    Vector3::new(t[(0, 3)], t[(1, 3)], t[(2, 3)])
}

/// Table 1 as printed puts α = π/2 on joint 3: chained by eq. (2)–(3) it does not give
/// eq. (5). With the twist on joint 2 (the femur's axis is horizontal, the coxa's vertical)
/// it gives eq. (5), and [`RobotGeometry::forward`], exactly (docs/paper.md, "Table 1").
#[test]
fn table_1_gives_eq_5_with_the_twist_on_joint_2_not_3() {
    let g = geo();
    let mut worst_printed: f64 = 0.0;
    for leg in 0..6 {
        for q in [
            [0.0, 0.2, -1.2],
            [0.3, -0.4, -0.5],
            [-0.6, 0.9, -2.0],
            [0.1, 0.0, 0.0],
        ] {
            let fk = g.forward(leg, &q);
            let corrected = dh_foot(&g, leg, &q, 2);
            assert!((corrected - fk).norm() < 1e-12, "{leg} {q:?}");
            worst_printed = worst_printed.max((dh_foot(&g, leg, &q, 3) - fk).norm());
        }
    }
    // As printed the femur swings in the horizontal plane: the foot misses by centimetres.
    assert!(worst_printed > 0.05, "{worst_printed}");
}

/// A zero length is refused, naming the field, its value and the range, and the geometry
/// the error came from is left as it was.
#[test]
fn degenerate_lengths_are_refused_with_field_value_and_range() {
    for field in [
        "hip_radius_m",
        "coxa_m",
        "femur_m",
        "tibia_m",
        "body_height_m",
        "neutral_reach_m",
    ] {
        let mut g = RobotGeometry::default();
        match field {
            "hip_radius_m" => g.hip_radius_m = 0.0,
            "coxa_m" => g.coxa_m = 0.0,
            "femur_m" => g.femur_m = 0.0,
            "tibia_m" => g.tibia_m = 0.0,
            "body_height_m" => g.body_height_m = 0.0,
            _ => g.neutral_reach_m = 0.0,
        }
        let e = g.validate().unwrap_err().to_string();
        assert!(e.contains(&format!("geometry.{field}")), "{e}");
        assert!(e.contains(&format!("{MIN_LENGTH_M}")), "{e}");
    }
    RobotGeometry::default().validate().unwrap();
}
