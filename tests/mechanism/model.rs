//! The whole PaQuad PM model: matrix properties, symmetry, parameter influence, mesh
//! convergence, and substructure checks against hand-derived values.

use paquad::fe::FrameModel;
use paquad::mechanism::builder::Builder;
use paquad::mechanism::paper::TABLE2;
use paquad::mechanism::params::TABLE3;
use paquad::mechanism::{evaluate, reduced_system, translation, HJointMode, Mechanism, Pose};
use paquad::modal::{self, Method, ModalOptions};

fn dense(a: &faer::sparse::SparseColMat<usize, f64>) -> Vec<Vec<f64>> {
    let n = a.nrows();
    let mut d = vec![vec![0.0; n]; n];
    let cp = a.symbolic().col_ptr();
    let ri = a.symbolic().row_idx();
    for j in 0..n {
        for p in cp[j]..cp[j + 1] {
            d[ri[p]][j] += a.val()[p];
        }
    }
    d
}

#[test]
fn m_and_k_symmetric_and_no_zero_modes_at_every_table2_pose() {
    let m = Mechanism::default();
    for row in TABLE2 {
        let sys = reduced_system(&m, row.pose).unwrap();
        for (name, a) in [("K", &sys.k), ("M", &sys.m)] {
            let d = dense(a);
            let scale = d.iter().flatten().fold(0.0f64, |s, v| s.max(v.abs()));
            for i in 0..d.len() {
                for j in 0..i {
                    assert!((d[i][j] - d[j][i]).abs() <= 1e-12 * scale, "{name} not symmetric at pose {}", row.name);
                }
            }
        }
        // max_rigid_modes = 0: the solver fails on any zero-stiffness mode.
        let ev = evaluate(&m, &[], row.pose, 6).unwrap_or_else(|e| panic!("pose {}: {e}", row.name));
        assert!(ev.frequencies_hz[0] > 5.0, "pose {}: {:?}", row.name, ev.frequencies_hz);
    }
}

#[test]
fn mirrored_pose_gives_identical_frequencies() {
    // (-alpha, -beta) is the pose rotated by pi about z, which maps the mechanism onto itself
    // (limbs 1 <-> 3, 2 <-> 4), screw hands included.
    let m = Mechanism::default();
    for (a, b, g) in [(0.2, 0.1, 0.0), (0.0, 0.25, 0.5), (-0.15, 0.05, 3.0)] {
        let p = evaluate(&m, &[], Pose::new(0.95, a, b, g), 8).unwrap();
        let q = evaluate(&m, &[], Pose::new(0.95, -a, -b, g), 8).unwrap();
        for (x, y) in p.frequencies_hz.iter().zip(&q.frequencies_hz) {
            assert!((x - y).abs() <= 1e-8 * x, "{x} vs {y}");
        }
    }
}

#[test]
fn each_of_the_20_parameters_changes_the_frequencies() {
    let m = Mechanism::default();
    let pose = TABLE2[0].pose;
    let f0 = evaluate(&m, &[], pose, 6).unwrap().frequencies_hz;
    for p in TABLE3 {
        let f = evaluate(&m, &[(p.name, p.mean * 1.05)], pose, 6).unwrap().frequencies_hz;
        let change = f.iter().zip(&f0).map(|(a, b)| ((a - b) / b).abs()).fold(0.0, f64::max);
        assert!(change > 1e-5, "{} changes the first 6 frequencies by only {change:e}", p.name);
    }
}

#[test]
fn mesh_refinement_converges() {
    let pose = TABLE2[0].pose;
    let mut prev: Option<Vec<f64>> = None;
    let mut diffs = Vec::new();
    for k in [1usize, 2, 4] {
        let mut m = Mechanism::default();
        m.options.mesh = k;
        let f = evaluate(&m, &[], pose, 6).unwrap().frequencies_hz;
        if let Some(p) = &prev {
            diffs.push(f.iter().zip(p).map(|(a, b)| ((a - b) / b).abs()).fold(0.0, f64::max));
        }
        prev = Some(f);
    }
    // Refining converges: each halving moves the frequencies less than the previous one,
    // and by under 0.5 % (measured: 8.9e-5 then 8.0e-6 at pose I).
    assert!(diffs[1] < diffs[0] && diffs[0] < 0.005, "{diffs:?}");
}

/// Count eigenvalues of (near) zero frequency among the lowest `n`.
fn zero_modes(model: &FrameModel, n: usize) -> usize {
    let r = modal::solve(
        model,
        &ModalOptions { n_modes: n, method: Method::ShiftInvert, max_rigid_modes: n, want_shapes: false },
    )
    .unwrap();
    r.frequencies_hz.iter().filter(|f| **f < 1e-2).count()
}

#[test]
fn atp_alone_has_the_joint_mechanisms_its_joints_allow() {
    // Free-floating ATP: 6 rigid-body modes, plus the relative motions its joints leave:
    // locked R joint -> in-part 1 screwing along the central screw (1 mechanism);
    // faithful -> also the out-part turning against in-part 2 (2 mechanisms).
    for (mode, expected) in [(HJointMode::Locked, 7), (HJointMode::Faithful, 8)] {
        let mut m = Mechanism::default();
        m.options.h_joint = mode;
        let ik = m.kinematics().solve(TABLE2[0].pose).unwrap();
        let mut b = Builder::new(
            paquad::fe::Material { name: "steel".into(), e: m.material.e, g: m.material.g, rho: m.material.rho },
            1,
        );
        paquad::mechanism::atp::build(&mut b, &m, &ik);
        assert_eq!(zero_modes(&b.model, 12), expected, "{mode:?}");
    }
}

#[test]
fn bar_alone_is_a_free_body_with_the_hand_computed_mass() {
    let m = Mechanism::default();
    let ik = m.kinematics().solve(TABLE2[0].pose).unwrap();
    let mut b = Builder::new(
        paquad::fe::Material { name: "steel".into(), e: m.material.e, g: m.material.g, rho: m.material.rho },
        1,
    );
    let bar = paquad::mechanism::bar::build(&mut b, &m, &ik, 0);
    assert_eq!(b.model.beams.len(), 10);
    assert_eq!(b.model.nodes.len(), 9);
    assert_eq!(zero_modes(&b.model, 8), 6);
    // Translational mass = rho * sum(A L), by hand from the ladder's layout.
    let d = &m.design;
    let g = &m.geometry;
    let pos = |i: usize| b.pos(bar.n[i]);
    let len = |i: usize, j: usize| (pos(i) - pos(j)).norm();
    let members = len(0, 3) + len(2, 4) + len(3, 4) + len(3, 5) + len(4, 6) + len(5, 6) + len(5, 7) + len(6, 8);
    let hand = m.material.rho * (2.0 * d.l_sj * std::f64::consts::PI * d.d_sj * d.d_sj / 4.0 + d.b_b * d.h_b * members);
    assert!((len(5, 6) - 2.0 * g.bar_low_half_width).abs() < 1e-12);
    let asm = paquad::fe::assemble::assemble(&b.model).unwrap();
    let n = 6 * b.model.nodes.len();
    let mut ones = vec![0.0; n];
    for k in 0..b.model.nodes.len() {
        ones[6 * k] = 1.0;
    }
    let mut mass = 0.0;
    for &(i, j, v) in &asm.m {
        mass += ones[i] * v * ones[j];
    }
    assert!((mass - hand).abs() < 1e-9 * hand, "{mass} vs {hand}");
}

#[test]
fn translation_alone_vertical_compliance_matches_the_h_joint_energy() {
    // Static vertical load F on the nut iN5. With u5 = u2 + h (theta5 - theta2), h = p_h/(2 pi)
    // (eq. (15)), the energy 1/2 (k_ax u2^2 + k_t theta2^2 + k_y theta5^2) gives the compliance
    // u5/F = 1/k_ax + h^2/k_t + h^2/k_y with k_ax = EA (1/(L-q) + 1/q) (screw, iN1 and iN3
    // axially fixed), k_t = GJ/(L-q) (iN3 free about the axis) and k_y the carriage yaw
    // stiffness: two halves, each GJ_c/l_sd1 in series with the guide yaw spring k_g b^2/4.
    let mut m = Mechanism::default();
    m.options.column_top = paquad::mechanism::ColumnTop::Rigid;
    let ik = m.kinematics().solve(TABLE2[0].pose).unwrap();
    let mut b = Builder::new(
        paquad::fe::Material { name: "steel".into(), e: m.material.e, g: m.material.g, rho: m.material.rho },
        1,
    );
    let t = translation::build(&mut b, &m, &ik, 0);
    b.model.loads.push((t.n[4], [0.0, 0.0, 1.0, 0.0, 0.0, 0.0]));
    let u = modal::static_solve(&b.model).unwrap();
    let d = &m.design;
    let (e, g) = (m.material.e, m.material.g);
    let screw = paquad::fe::Section::solid_circle("s", d.d_sc);
    let carriage = paquad::fe::Section::solid_rectangle("c", d.b_sd1, d.h_sd1);
    let (l, q) = (m.geometry.screw_length, ik.q[0]);
    let h = m.geometry.p_h / (2.0 * std::f64::consts::PI);
    let k_ax = e * screw.a * (1.0 / (l - q) + 1.0 / q);
    let k_t = g * screw.j / (l - q);
    let half = 1.0 / (d.l_sd1 / (g * carriage.j) + 4.0 / (m.stiffness.guide_lateral * d.b_sd1 * d.b_sd1));
    let k_y = 2.0 * half;
    let hand = 1.0 / k_ax + h * h / k_t + h * h / k_y;
    let fe = u[6 * t.n[4] + 2];
    assert!((fe - hand).abs() < 1e-9 * hand, "{fe:e} vs {hand:e}");
}
