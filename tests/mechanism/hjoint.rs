//! The out-part rotation through the H joint (issue 3, the faithful out-part rotation): energy bookkeeping of the
//! first mode and the physical bound on the faithful treatment's first frequency.

use paquad::mechanism::diagnostics::strain_energy;
use paquad::mechanism::paper::TABLE2;
use paquad::mechanism::{build, evaluate, HJointMode, Mechanism};
use paquad::modal::{self, Method, ModalOptions};
use std::f64::consts::PI;

/// The stiffened mechanism file (the default when this analysis was made, docs/mechanism.md
/// "The faithful first mode"): its constants give the faithful chain the numbers quoted there.
fn stiffened_file() -> Mechanism {
    Mechanism::from_file(&crate::common::root().join("mechanisms/paquad-stiffened.toml")).unwrap()
}

fn mode1(
    m: &Mechanism,
    pose: usize,
) -> (f64, paquad::mechanism::diagnostics::EnergyShares, paquad::mechanism::BuiltMechanism, Vec<f64>) {
    let built = build(m, TABLE2[pose].pose).unwrap();
    let res = modal::solve(
        &built.model,
        &ModalOptions { n_modes: 2, want_shapes: true, method: Method::ShiftInvert, max_rigid_modes: 2 },
    )
    .unwrap();
    let phi = res.shapes.unwrap()[0].clone();
    let e = strain_energy(&built.model, &phi).unwrap();
    (res.eigenvalues[0], e, built, phi)
}

/// For an M-orthonormal mode the strain energy is omega^2 / 2 (the split by part must add up
/// to the Rayleigh quotient of the solver's eigenvalue).
#[test]
fn strain_energy_split_adds_up_to_omega_squared_over_two() {
    for mode in [HJointMode::Faithful, HJointMode::Stiffened, HJointMode::Locked] {
        let mut m = Mechanism::default();
        m.options.h_joint = mode;
        for pose in [0, 3] {
            let (lam, e, _, _) = mode1(&m, pose);
            let parts: f64 = e.beams.values().sum::<f64>() + e.springs.iter().sum::<f64>();
            assert!((parts - e.total).abs() <= 1e-12 * e.total);
            assert!((e.total - 0.5 * lam).abs() <= 1e-6 * lam, "{mode:?} pose {pose}: {} vs {}", e.total, 0.5 * lam);
            // element stiffnesses are positive semi-definite (the springs need not be one by
            // one: the condensed rail-column coupling between two blocks has negative terms)
            assert!(e.beams.values().all(|v| *v >= -1e-9 * e.total), "{:?}", e.beams);
        }
    }
}

/// Stiffened treatment: mode 1 is the out-part turning about w, its strain energy sits in the
/// H-joint torsional spring (the last spring added, between R8 and R5), not in the structure.
#[test]
fn stiffened_mode1_lives_in_the_h_joint_spring() {
    let mut m = stiffened_file();
    m.options.h_joint = HJointMode::Stiffened;
    let (_, e, built, phi) = mode1(&m, 0);
    let hs =
        built.model.springs.iter().position(|s| s.nodes == [built.atp.r7[2], built.atp.r5]).expect("H-joint spring");
    assert!(e.springs[hs] > 0.9 * e.total, "H-joint spring share {}", e.springs[hs] / e.total);
    // R8's rotation about w (DoF 3 of its (w, u, v) frame) dominates the shape.
    let r8 = 6 * built.atp.r7[2];
    assert!(phi[r8 + 3].abs() > 1.0);
}

/// Faithful treatment: a Rayleigh quotient bounds f1 from above. Trial motion: the out-part
/// (and the screw top R7N3) turns by 1 rad about w, everything else at rest; the H joint's
/// nut R7N2 does not turn, so the only strain is the torsion of the screw element R7E2
/// (GJ / l, l = out_part_height + e) and the kinetic energy is the out-part's J_w plus the
/// element's consistent torsional mass rho I_p l / 3. With d_hj = 0.02 m this caps f1 near
/// 17.6 Hz, whatever the rest of the chain: the faithful chain cannot give the paper's
/// 41 Hz unless d_hj is larger or R7E2 shorter.
#[test]
fn faithful_f1_is_bounded_by_the_central_screw_torsion() {
    let mut m = stiffened_file();
    m.options.h_joint = HJointMode::Faithful;
    for (pose, row) in TABLE2.iter().enumerate() {
        let ik = m.kinematics().solve(row.pose).unwrap();
        let l = m.geometry.out_part_height + ik.e;
        let ip = PI * m.design.d_hj.powi(4) / 32.0;
        let k = m.material.g * ip / l;
        let j = m.masses.out_part_inertia[2] + m.material.rho * ip * l / 3.0;
        let bound = (k / j).sqrt() / (2.0 * PI);
        let f1 = evaluate(&m, &[], row.pose, 1).unwrap().frequencies_hz[0];
        assert!(f1 <= bound * (1.0 + 1e-9), "pose {}: f1 {f1} above the bound {bound}", row.name);
        let _ = pose;
        // and the bound follows d_hj^2: thicker screw, higher cap
        let f1_thick = evaluate(&m, &[("d_hj", 0.03)], row.pose, 1).unwrap().frequencies_hz[0];
        assert!(f1_thick > f1, "pose {}: d_hj 0.03 -> {f1_thick} <= {f1}", row.name);
    }
}

/// Faithful mode 1 is the out-part rotation resisted through the H joint: the relative axial
/// motion of in-part 1 (R6) against in-part 2 (R5) equals lead / 2 pi times the relative
/// rotation of the nut R7N2 (eq. (25)), and the structure (screw, in-parts, limbs) carries
/// the energy, no spring of the H joint.
#[test]
fn faithful_mode1_obeys_the_helical_relation_and_loads_the_structure() {
    let mut m = stiffened_file();
    m.options.h_joint = HJointMode::Faithful;
    let (_, e, built, phi) = mode1(&m, 0);
    let a = built.atp;
    let (r5, r6, n2) = (6 * a.r5, 6 * a.r6, 6 * a.r7[1]);
    // nut axial = R6 axial + h (nut rot - R6 rot), all along w (DoF 0 / 3 of the (w, u, v) frames)
    let h = m.geometry.p_hc / (2.0 * PI);
    assert!((phi[n2] - (phi[r6] + h * (phi[n2 + 3] - phi[r6 + 3]))).abs() < 1e-9 * phi[n2 + 3].abs());
    // the screw is axially tied to the out-part and so to in-part 2
    assert!((phi[n2] - phi[r5]).abs() > 0.1 * h * phi[n2 + 3].abs());
    assert!(e.beams["central screw"] > 0.05 * e.total && e.beams["in-part 1"] > 0.05 * e.total);
}

/// The calibration keys of the screw geometry reach the model, and move the faithful mode 1
/// the way the torsion path says: a longer screw element R7E2 (out-part higher above in-part
/// 2, or in-part 1 further below it) lowers f1.
#[test]
fn faithful_f1_falls_as_the_screw_torsion_path_grows() {
    use paquad::mechanism::calibrate::{get, set};
    let mut m = stiffened_file();
    m.options.h_joint = HJointMode::Faithful;
    m.geometry.p_hc = 0.08;
    m.stiffness.guide_rotation = 1e6;
    let pose = TABLE2[0].pose;
    let f = |m: &Mechanism| evaluate(m, &[], pose, 1).unwrap().frequencies_hz[0];
    let f_ref = f(&m);
    for key in ["geometry.out_part_height", "geometry.e0"] {
        let mut longer = m.clone();
        let v = get(&longer, key).unwrap();
        assert!(set(&mut longer, key, v + 0.03));
        assert_eq!(get(&longer, key), Some(v + 0.03));
        longer.validate("test").unwrap();
        let f_long = f(&longer);
        assert!(f_long < 0.97 * f_ref, "{key}: {f_long} vs {f_ref}");
    }
}
