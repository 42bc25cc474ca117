//! Inverse kinematics (paper eqs. (1)-(6)): closed loop, constraint (3), symmetries, errors.

use paquad::kinematics::{rotation, IkError, KinematicParams, Pose};
use paquad::mechanism::Mechanism;
use proptest::prelude::*;

/// The default mechanism's constants with a wide stroke, so that the math is tested over the
/// whole reachable workspace.
fn params() -> KinematicParams {
    let mut k = Mechanism::default().kinematics();
    k.q_min = -10.0;
    k.q_max = 10.0;
    k
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(400))]

    /// Eq. (5): r_O' + d'_i = a_i + q_i s_1 + l s_3,i with |s_3,i| = 1, and eq. (3):
    /// d_i . s_2,i = 0, to 1e-12, across the workspace.
    #[test]
    fn closed_loop_and_constraint_hold(z in 0.8f64..1.1, a in -0.7f64..0.7, b in -0.7f64..0.7, g in -3.2f64..3.2) {
        let k = params();
        let s = match k.solve(Pose::new(z, a, b, g)) {
            Ok(s) => s,
            Err(IkError::OutOfReach { .. }) => return Ok(()),
            Err(e) => panic!("{e}"),
        };
        for i in 0..4 {
            let lhs = s.r_o + s.r * s.d_local[i];
            let rhs = s.a_pts[i] + nalgebra::Vector3::z() * s.q[i] + s.s3[i] * k.l;
            prop_assert!((lhs - rhs).norm() < 1e-12, "limb {} loop error {}", i + 1, (lhs - rhs).norm());
            prop_assert!((s.s3[i].norm() - 1.0).abs() < 1e-12);
            prop_assert!(s.d[i].dot(&s.s2[i]).abs() < 1e-12, "constraint (3) limb {}: {}", i + 1, s.d[i].dot(&s.s2[i]));
            prop_assert!(s.s3[i].z > 0.0);
        }
        // Eq. (4): e and gamma_1.
        prop_assert!((s.e - (k.e0 + k.p_hc * g / (2.0 * std::f64::consts::PI))).abs() < 1e-15);
        prop_assert!((s.gamma1.tan() - a.tan() * b.sin()).abs() < 1e-12);
        // Eq. (1) with the typo fixed: R(1,1) = cos(beta) cos(gamma).
        prop_assert!((rotation(a, b, g)[(0, 0)] - b.cos() * g.cos()).abs() < 1e-15);
    }

    /// Symmetric poses give symmetric actuator travels: alpha = beta = 0 gives q1 = q3 and
    /// q2 = q4; a pure alpha tilt swaps limbs 1 and 3 under alpha -> -alpha (q2 = q4); a pure
    /// beta tilt swaps limbs 2 and 4 under beta -> -beta (q1 = q3).
    #[test]
    fn symmetric_poses_give_symmetric_travels(z in 0.8f64..1.1, t in -0.3f64..0.3, g in -3.2f64..3.2) {
        let k = params();
        // Skip tilts the bars cannot reach (the remaining cases still cover |t| up to ~0.2).
        for p in [Pose::new(z, t, 0.0, 0.0), Pose::new(z, -t, 0.0, 0.0), Pose::new(z, 0.0, t, 0.0), Pose::new(z, 0.0, -t, 0.0)] {
            prop_assume!(k.solve(p).is_ok());
        }
        let h = k.solve(Pose::new(z, 0.0, 0.0, g)).unwrap();
        prop_assert!((h.q[0] - h.q[2]).abs() < 1e-12 && (h.q[1] - h.q[3]).abs() < 1e-12);
        let p = k.solve(Pose::new(z, t, 0.0, 0.0)).unwrap();
        let m = k.solve(Pose::new(z, -t, 0.0, 0.0)).unwrap();
        prop_assert!((p.q[0] - m.q[2]).abs() < 1e-12 && (p.q[2] - m.q[0]).abs() < 1e-12);
        prop_assert!((p.q[1] - p.q[3]).abs() < 1e-12);
        let p = k.solve(Pose::new(z, 0.0, t, 0.0)).unwrap();
        let m = k.solve(Pose::new(z, 0.0, -t, 0.0)).unwrap();
        prop_assert!((p.q[1] - m.q[3]).abs() < 1e-12 && (p.q[3] - m.q[1]).abs() < 1e-12);
        prop_assert!((p.q[0] - p.q[2]).abs() < 1e-12);
        // Raising the platform raises every slider by the same amount.
        let up = k.solve(Pose::new(z + 0.01, 0.0, 0.0, g)).unwrap();
        for i in 0..4 {
            prop_assert!((up.q[i] - h.q[i] - 0.01).abs() < 1e-12);
        }
    }
}

#[test]
fn unreachable_and_non_finite_poses_are_typed_errors() {
    let k = Mechanism::default().kinematics();
    match k.solve(Pose::new(3.0, 0.0, 0.0, 0.0)) {
        Err(IkError::OutOfStroke { limb, q, .. }) => assert!(limb >= 1 && limb <= 4 && q > k.q_max),
        other => panic!("{other:?}"),
    }
    match k.solve(Pose::new(1.0, 1.4, 0.0, 0.0)) {
        Err(IkError::OutOfReach { limb, discriminant, .. }) => assert!(limb >= 1 && discriminant < 0.0),
        Err(IkError::OutOfStroke { .. }) => {}
        other => panic!("{other:?}"),
    }
    assert!(matches!(k.solve(Pose::new(1.0, f64::INFINITY, 0.0, 0.0)), Err(IkError::NonFinite("alpha"))));
}

#[test]
fn every_table2_pose_is_reachable_with_the_default_mechanism() {
    let m = Mechanism::default();
    for row in paquad::mechanism::paper::TABLE2 {
        let s = m.kinematics().solve(row.pose).unwrap_or_else(|e| panic!("pose {}: {e}", row.name));
        for q in s.q {
            assert!(q >= m.geometry.stroke_min && q <= m.geometry.stroke_max);
        }
    }
}
