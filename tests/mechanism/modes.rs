//! Mode descriptions and families (`mechanism::diagnostics`): energy bookkeeping, exact
//! classification of rigid motions, and the pairing of our modes with the paper's Table 2
//! columns by family (`mechanism::paper::Matching::Family`).

use nalgebra::{Matrix3, Vector3};
use paquad::mechanism::diagnostics::{classify_mode, describe_mode, kinetic_energy, ModeFamily};
use paquad::mechanism::paper::{matched_with_unmatched, Matching, TABLE2};
use paquad::mechanism::{build, BuiltMechanism, HJointMode, Mechanism};
use paquad::modal::{self, Method, ModalOptions};

fn modes(m: &Mechanism, pose: usize, n: usize) -> (BuiltMechanism, Vec<f64>, Vec<Vec<f64>>) {
    let built = build(m, TABLE2[pose].pose).unwrap();
    let res = modal::solve(
        &built.model,
        &ModalOptions { n_modes: n, want_shapes: true, method: Method::ShiftInvert, max_rigid_modes: n },
    )
    .unwrap();
    (built, res.frequencies_hz, res.shapes.unwrap())
}

/// A rigid motion u(x) = t + theta x (x - c) of every node, in each node's DoF axes.
fn rigid_shape(built: &BuiltMechanism, t: Vector3<f64>, theta: Vector3<f64>, c: Vector3<f64>) -> Vec<f64> {
    let mut out = vec![0.0; 6 * built.model.nodes.len()];
    for (p, n) in built.model.nodes.iter().enumerate() {
        let x = Vector3::from(n.xyz);
        let u = t + theta.cross(&(x - c));
        let (ul, rl) = match n.frame {
            // frame rows are the node axes in global coordinates: u_node = F u_global
            Some(f) => {
                let fm = Matrix3::from_fn(|i, j| f[i][j]);
                (fm * u, fm * theta)
            }
            None => (u, theta),
        };
        for i in 0..3 {
            out[6 * p + i] = ul[i];
            out[6 * p + 3 + i] = rl[i];
        }
    }
    out
}

#[test]
fn kinetic_energy_of_m_orthonormal_modes_is_one_half() {
    for mode in [HJointMode::Stiffened, HJointMode::Locked, HJointMode::Faithful] {
        let mut m = Mechanism::default();
        m.options.h_joint = mode;
        let (built, _, shapes) = modes(&m, 3, 6);
        for phi in &shapes {
            let ke = kinetic_energy(&built, phi).unwrap();
            let total: f64 = ke.values().sum();
            assert!((total - 0.5).abs() < 1e-9, "{mode:?}: {total}");
            assert!(ke.values().all(|v| *v >= -1e-12));
            // every part of the model is labelled with its substructure
            assert!(ke.keys().all(|k| k.starts_with("limb ") || k.starts_with("ATP ")), "{:?}", ke.keys());
            let d = describe_mode(&built, phi).unwrap();
            let s: f64 = d.limb_share.iter().sum::<f64>() + d.atp_share;
            assert!((s - 1.0).abs() < 1e-9);
            assert!((d.family_shares.iter().sum::<f64>() - 1.0).abs() < 1e-9);
            assert!(d.family_shares.iter().all(|v| (-1e-12..=1.0 + 1e-12).contains(v)));
        }
    }
}

/// Rigid motions of the whole model have known families: translation along x or y and
/// rocking about x or y are lateral, rotation about the vertical through the ATP centre is
/// torsion, translation along z is vertical, at the symmetric pose and at tilted ones. At
/// pose I the translations and the rotation about z are exact; rocking is not quite, because
/// in-part 1's ends sit e = 0.05 m below in-part 2's, so rocking also moves the two pairs
/// horizontally in opposite senses (a shear, "other").
#[test]
fn rigid_motions_are_classified_exactly() {
    let m = Mechanism::default();
    for pose in [0, 3, 6] {
        let built = build(&m, TABLE2[pose].pose).unwrap();
        let c = built.ik.d.iter().fold(Vector3::zeros(), |a, d| a + d) / 4.0;
        let z = Vector3::zeros();
        let cases = [
            (Vector3::x(), z, ModeFamily::Lateral, 0, 1e-12),
            (Vector3::y(), z, ModeFamily::Lateral, 0, 1e-12),
            (z, Vector3::x(), ModeFamily::Lateral, 0, 0.03),
            (z, Vector3::y(), ModeFamily::Lateral, 0, 0.03),
            (z, Vector3::z(), ModeFamily::Torsion, 1, 1e-12),
            (Vector3::z(), z, ModeFamily::Vertical, 2, 1e-12),
        ];
        for (t, th, fam, i, tol) in cases {
            let phi = rigid_shape(&built, t, th, c);
            let (f, shares) = classify_mode(&built, &phi).unwrap();
            // tilted poses mix the patterns a little
            let tol = if pose == 0 { tol } else { 0.1 };
            assert_eq!(f, fam, "pose {pose}: {t:?} {th:?} -> {shares:?}");
            assert!(shares[i] > 1.0 - tol, "pose {pose}: {t:?} {th:?} -> {shares:?}");
        }
        // the out-part turning alone about w is a spin, whatever else is at rest
        let mut phi = vec![0.0; 6 * built.model.nodes.len()];
        phi[6 * built.atp.r7[2] + 3] = 1.0;
        assert_eq!(classify_mode(&built, &phi).unwrap().0, ModeFamily::Spin);
    }
}

/// The stiffened treatment's first mode is the out-part's spin; it is left out of the
/// family pairing and reported as unmatched. Paired frequencies are modes of the model,
/// ascending within each family.
#[test]
fn family_pairing_skips_the_spin_mode_and_keeps_order_within_families() {
    let mut m = Mechanism::default();
    m.options.h_joint = HJointMode::Stiffened;
    let (built, f, shapes) = modes(&m, 0, paquad::mechanism::paper::FAMILY_SEARCH_MODES);
    assert_eq!(classify_mode(&built, &shapes[0]).unwrap().0, ModeFamily::Spin);
    let (paired, unmatched) = matched_with_unmatched(&m, TABLE2[0].pose, Matching::Family).unwrap();
    assert!(unmatched.iter().any(|(x, fam)| (x - f[0]).abs() < 1e-9 && fam == "spin"), "{unmatched:?}");
    for pair in paired.chunks(2) {
        assert!(pair[0] <= pair[1]);
    }
    for p in paired {
        assert!(f.iter().any(|x| (x - p).abs() <= 1e-9 * p), "{p} not among {f:?}");
    }
    // paired by order, the first column gets the spin mode
    let (by_order, none) = matched_with_unmatched(&m, TABLE2[0].pose, Matching::Order).unwrap();
    assert!((by_order[0] - f[0]).abs() < 1e-9 && none.is_empty());
}

/// Near-degenerate modes: the solver may return any rotation of a cluster's basis. Two pure
/// motions (along x: lateral; along z: vertical) mixed by a rotation are classified as mixed
/// one by one, and separated again when classified as a cluster.
#[test]
fn a_mixed_degenerate_pair_is_separated_into_its_families() {
    use paquad::mechanism::diagnostics::classify_modes;
    let m = Mechanism::default();
    let built = build(&m, TABLE2[0].pose).unwrap();
    let c = built.ik.d.iter().fold(Vector3::zeros(), |a, d| a + d) / 4.0;
    let z = Vector3::zeros();
    let lat = rigid_shape(&built, Vector3::x(), z, c);
    // scale the second one: cluster members need not have equal D_i norms
    let ver: Vec<f64> = rigid_shape(&built, Vector3::z(), z, c).iter().map(|v| 0.3 * v).collect();
    let (co, si) = (0.6f64, 0.8f64);
    let a: Vec<f64> = lat.iter().zip(&ver).map(|(l, v)| co * l + si * v).collect();
    let b: Vec<f64> = lat.iter().zip(&ver).map(|(l, v)| -si * l + co * v).collect();
    let one_by_one = [classify_mode(&built, &a).unwrap(), classify_mode(&built, &b).unwrap()];
    assert!(one_by_one.iter().all(|(_, s)| s[0] < 0.99 && s[2] < 0.99), "{one_by_one:?}");
    let shapes = vec![a, b];
    let fams = classify_modes(&built, &[100.0, 100.1], &shapes, 0.005).unwrap();
    let mut got: Vec<ModeFamily> = fams.iter().map(|f| f.0).collect();
    got.sort();
    assert_eq!(got, vec![ModeFamily::Lateral, ModeFamily::Vertical]);
    for (f, s) in &fams {
        let i = if *f == ModeFamily::Lateral { 0 } else { 2 };
        assert!(s[i] > 1.0 - 1e-9, "{f:?}: {s:?}");
    }
    // apart by more than the tolerance they are classified one by one (and stay mixed)
    let apart = classify_modes(&built, &[100.0, 110.0], &shapes, 0.005).unwrap();
    assert!(apart.iter().all(|(_, s)| s[0] < 0.99 && s[2] < 0.99));
}

/// A family's name is its serialized form (the JSON of `freq --describe` and `table2`).
#[test]
fn family_names_are_their_serialized_form() {
    for f in [ModeFamily::Lateral, ModeFamily::Torsion, ModeFamily::Vertical, ModeFamily::Spin, ModeFamily::Other] {
        assert_eq!(serde_json::to_value(f).unwrap(), serde_json::Value::String(f.name().to_string()));
    }
}
