//! Symmetries of the workspace maps implied by the PaQuad PM's geometry, and determinism of the
//! parallel map over thread counts (library level, small grids).
//!
//! Geometry: the four limbs sit on the x and y axes, so the mechanism is symmetric under the
//! reflections y -> -y (which maps the pose (alpha, beta) to (-alpha, beta), since
//! S Rx(a) Ry(b) S = Rx(-a) Ry(b)) and x -> -x ((alpha, beta) -> (alpha, -beta)), except that a
//! reflection turns a right-handed ball screw into a left-handed one. Their product, the half
//! turn about the vertical axis, keeps the hand: f(-alpha, -beta) = f(alpha, beta) must hold to
//! rounding. A single mirror holds only with the screws' hand mirrored too (lead p_h -> -p_h).

use paquad::io::progress::Silent;
use paquad::mechanism::{evaluate, Mechanism, Pose};
use paquad::workbench::map::{axis_deg, compute_map, MapSpec, PointStatus, WorkspaceMap};

fn spec(alpha: (f64, f64, f64), beta: (f64, f64, f64)) -> MapSpec {
    MapSpec {
        z: 1.0,
        gamma: 0.0,
        alpha_deg: axis_deg("alpha", alpha.0, alpha.1, alpha.2).unwrap(),
        beta_deg: axis_deg("beta", beta.0, beta.1, beta.2).unwrap(),
        n_modes: 6,
        matching: paquad::mechanism::paper::Matching::Order,
    }
}

fn small_map(mech: &Mechanism) -> WorkspaceMap {
    compute_map(mech, &spec((-20.0, 20.0, 10.0), (-10.0, 10.0, 5.0)), 2, &Silent).unwrap()
}

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / a.abs().max(b.abs())
}

fn max_rel(a: &[f64], b: &[f64]) -> f64 {
    assert_eq!(a.len(), b.len());
    a.iter().zip(b).map(|(x, y)| rel(*x, *y)).fold(0.0, f64::max)
}

#[test]
fn half_turn_symmetry_holds_to_rounding() {
    let m = small_map(&Mechanism::default());
    let (na, nb) = (m.spec.alpha_deg.len(), m.spec.beta_deg.len());
    let mut checked = 0;
    for ia in 0..na {
        for ib in 0..nb {
            let p = m.at(ia, ib);
            let q = m.at(na - 1 - ia, nb - 1 - ib);
            assert_eq!(p.alpha_deg, -q.alpha_deg);
            assert_eq!(p.beta_deg, -q.beta_deg);
            assert_eq!(p.status, PointStatus::Ok, "grid point ({}, {}) should be reachable", p.alpha_deg, p.beta_deg);
            let d = max_rel(&p.frequencies_hz, &q.frequencies_hz);
            assert!(
                d < 1e-9,
                "f({}, {}) vs f({}, {}): rel. diff {d:e}",
                p.alpha_deg,
                p.beta_deg,
                q.alpha_deg,
                q.beta_deg
            );
            // The actuator travels are permuted: limb i <-> limb i + 2.
            let (qa, qb) = (p.actuators_m.unwrap(), q.actuators_m.unwrap());
            for i in 0..4 {
                assert!((qa[i] - qb[(i + 2) % 4]).abs() < 1e-12);
            }
            checked += 1;
        }
    }
    assert_eq!(checked, 25);
}

#[test]
fn single_mirrors_fail_with_one_screw_hand() {
    // Off the axes, f(alpha, -beta) != f(alpha, beta) by well over rounding for a fixed hand.
    let mech = Mechanism::default();
    let f = |a: f64, b: f64| {
        evaluate(&mech, &[], Pose::new(1.0, a.to_radians(), b.to_radians(), 0.0), 6).unwrap().frequencies_hz
    };
    let d_beta = max_rel(&f(15.0, 10.0), &f(15.0, -10.0));
    let d_alpha = max_rel(&f(15.0, 10.0), &f(-15.0, 10.0));
    assert!(d_beta > 1e-4, "beta mirror unexpectedly holds: {d_beta:e}");
    assert!(d_alpha > 1e-4, "alpha mirror unexpectedly holds: {d_alpha:e}");
}

#[test]
fn single_mirrors_hold_with_the_screw_hand_mirrored() {
    // Reflect the mechanism: same geometry, ball screws (and central screw) of the other hand.
    let right = Mechanism::default();
    let mut left = right.clone();
    left.geometry.p_h = -right.geometry.p_h;
    left.geometry.p_hc = -right.geometry.p_hc;
    let f = |m: &Mechanism, a: f64, b: f64| {
        evaluate(m, &[], Pose::new(1.0, f64::to_radians(a), f64::to_radians(b), 0.0), 6).unwrap().frequencies_hz
    };
    for (a, b) in [(15.0, 10.0), (20.0, -5.0), (-10.0, 10.0), (5.0, 5.0)] {
        let r = f(&right, a, b);
        let d_beta = max_rel(&r, &f(&left, a, -b));
        let d_alpha = max_rel(&r, &f(&left, -a, b));
        assert!(d_beta < 1e-9, "x-mirror at ({a}, {b}): {d_beta:e}");
        assert!(d_alpha < 1e-9, "y-mirror at ({a}, {b}): {d_alpha:e}");
    }
}

#[test]
fn map_identical_for_any_thread_count_and_in_grid_order() {
    let mech = Mechanism::default();
    // z = 1.36 m: the default geometry reaches the whole +-40 deg grid at z = 1 m, so the
    // grid is raised until alpha = +-30 deg needs q > 0.818 m.
    let s = MapSpec { z: 1.36, ..spec((-30.0, 30.0, 10.0), (-20.0, 20.0, 10.0)) };
    let m1 = compute_map(&mech, &s, 1, &Silent).unwrap();
    for t in [2, 3, 5] {
        let mt = compute_map(&mech, &s, t, &Silent).unwrap();
        assert_eq!(m1, mt, "{t} threads differ from 1");
    }
    for (i, p) in m1.points.iter().enumerate() {
        assert_eq!((p.alpha_deg, p.beta_deg), s.point_deg(i));
    }
    // alpha = +-30 deg is outside the stroke at z = 1.36 m: recorded, not an error.
    let un: Vec<_> = m1.points.iter().filter(|p| p.status == PointStatus::Unreachable).collect();
    assert!(!un.is_empty());
    for p in un {
        assert!(p.frequencies_hz.is_empty() && p.error.as_deref().unwrap().contains("inverse kinematics"));
    }
}

#[test]
fn map_points_equal_single_evaluations() {
    let mech = Mechanism::default();
    let m = small_map(&mech);
    let p = m.at(3, 1);
    let ev = evaluate(&mech, &[], Pose::new(1.0, p.alpha(), p.beta(), 0.0), 6).unwrap();
    assert_eq!(ev.frequencies_hz, p.frequencies_hz);
    assert_eq!(Some(ev.actuators_m), p.actuators_m);
}

#[test]
fn axis_rejects_bad_ranges() {
    assert!(axis_deg("a", 10.0, -10.0, 5.0).is_err());
    assert!(axis_deg("a", -10.0, 10.0, 0.0).is_err());
    assert!(axis_deg("a", -10.0, 10.0, 3.0).is_err());
    assert_eq!(axis_deg("a", -10.0, 10.0, 5.0).unwrap(), vec![-10.0, -5.0, 0.0, 5.0, 10.0]);
    assert_eq!(axis_deg("a", 0.0, 0.0, 5.0).unwrap(), vec![0.0]);
    // A symmetric range gives an exactly symmetric grid, also for a step that is not a binary
    // fraction.
    let g = axis_deg("a", -1.3, 1.3, 0.1).unwrap();
    assert_eq!(g.len(), 27);
    for i in 0..g.len() {
        assert_eq!(g[i], -g[g.len() - 1 - i]);
    }
    assert_eq!(g[13], 0.0);
}

mod random_poses {
    use super::*;
    use proptest::prelude::*;

    proptest! {
        #![proptest_config(ProptestConfig { cases: 24, ..ProptestConfig::default() })]

        /// Half turn about z at random reachable orientations, heights and spins gamma = 0;
        /// and the single mirrors with the screws' hand mirrored.
        #[test]
        fn symmetries_at_random_poses(z in 0.8f64..1.0, a in -0.3f64..0.3, b in -0.2f64..0.2) {
            let right = Mechanism::default();
            let mut left = right.clone();
            left.geometry.p_h = -right.geometry.p_h;
            left.geometry.p_hc = -right.geometry.p_hc;
            let f = |m: &Mechanism, a: f64, b: f64| evaluate(m, &[], Pose::new(z, a, b, 0.0), 6).map(|e| e.frequencies_hz);
            if let Ok(r) = f(&right, a, b) {
                prop_assert!(max_rel(&r, &f(&right, -a, -b).unwrap()) < 1e-9);
                prop_assert!(max_rel(&r, &f(&left, a, -b).unwrap()) < 1e-9);
                prop_assert!(max_rel(&r, &f(&left, -a, b).unwrap()) < 1e-9);
            } else {
                // Unreachable poses are unreachable in the image too.
                prop_assert!(f(&right, -a, -b).is_err());
            }
        }
    }
}

/// Maps paired by family (`--match family`): every point equals the Table 2 pairing at its
/// pose, the half-turn symmetry f(-alpha, -beta) = f(alpha, beta) holds column by column (the
/// families are defined by geometric patterns that the half-turn maps onto themselves), and
/// the result does not depend on the thread count.
#[test]
fn family_map_follows_the_table2_pairing_and_keeps_the_half_turn_symmetry() {
    use paquad::mechanism::paper::{family_frequencies_widening, matched_frequencies, Matching};
    let m = Mechanism::default();
    let s = MapSpec { matching: Matching::Family, ..spec((-20.0, 20.0, 20.0), (-20.0, 20.0, 20.0)) };
    assert_eq!(s.columns()[0], "lateral_1");
    let one = compute_map(&m, &s, 1, &Silent).unwrap();
    let two = compute_map(&m, &s, 2, &Silent).unwrap();
    assert_eq!(one.points, two.points);
    for p in &one.points {
        assert_eq!(p.status, PointStatus::Ok);
        let pose = paquad::mechanism::Pose::new(1.0, p.alpha_deg.to_radians(), p.beta_deg.to_radians(), 0.0);
        assert_eq!(p.frequencies_hz, family_frequencies_widening(&m, pose).unwrap().to_vec());
        // where the Table 2 search (16 modes) succeeds, it gives the same numbers
        if let Ok(f) = matched_frequencies(&m, pose, Matching::Family) {
            assert_eq!(p.frequencies_hz, f.to_vec());
        }
    }
    let nb = s.beta_deg.len();
    for ia in 0..s.alpha_deg.len() {
        for ib in 0..nb {
            let (a, b) = (one.at(ia, ib), one.at(s.alpha_deg.len() - 1 - ia, nb - 1 - ib));
            assert!(max_rel(&a.frequencies_hz, &b.frequencies_hz) < 1e-8, "{a:?} vs {b:?}");
        }
    }
    // a family map has exactly the six paired columns
    let bad = MapSpec { n_modes: 8, ..s.clone() };
    assert!(compute_map(&m, &bad, 1, &Silent).is_err());
}
