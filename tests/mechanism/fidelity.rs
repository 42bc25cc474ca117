//! Issue 11: strain energy by part beside the kinetic energy (`mechanism::diagnostics`), and
//! the model readings of the slider's and the out-part's lateral support
//! (`options.slider_support`, `options.out_part_support`).

use paquad::mechanism::diagnostics::{describe_mode, energy_by_part, kinetic_energy, strain_energy_by_part};
use paquad::mechanism::paper::TABLE2;
use paquad::mechanism::{build, evaluate, BuiltMechanism, HJointMode, Mechanism, OutPartSupport, SliderSupport};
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

fn readings() -> Vec<Mechanism> {
    let mut out = Vec::new();
    for slider in [SliderSupport::Guides, SliderSupport::Screw] {
        for op in [OutPartSupport::Joint, OutPartSupport::Screw] {
            for hj in [HJointMode::Locked, HJointMode::Faithful] {
                let mut m = Mechanism::default();
                m.options.slider_support = slider;
                m.options.out_part_support = op;
                m.options.h_joint = hj;
                out.push(m);
            }
        }
    }
    out
}

/// For M-orthonormal shapes the strain energy by part adds up to omega^2 / 2 and the kinetic
/// energy to 1/2 (Rayleigh), for every reading; every part is labelled by its substructure.
#[test]
fn strain_energy_by_part_adds_up_to_omega_squared_over_two() {
    for m in readings() {
        let (built, f, shapes) = modes(&m, 0, 6);
        for (fk, phi) in f.iter().zip(&shapes) {
            let se = strain_energy_by_part(&built, phi).unwrap();
            let omega = 2.0 * std::f64::consts::PI * fk;
            let total: f64 = se.values().sum();
            assert!((total / (0.5 * omega * omega) - 1.0).abs() < 1e-6, "{:?}: {total} vs {}", m.options, omega);
            assert!(se.values().all(|v| *v >= -1e-9 * total));
            assert!(se.keys().all(|k| k.starts_with("limb ") || k.starts_with("ATP ")), "{:?}", se.keys());
            let ke: f64 = kinetic_energy(&built, phi).unwrap().values().sum();
            assert!((ke - 0.5).abs() < 1e-9);
            let parts = energy_by_part(&built, phi, 0.0).unwrap();
            let (s, k) = parts.iter().fold((0.0, 0.0), |a, p| (a.0 + p.1, a.1 + p.2));
            assert!((s - 1.0).abs() < 1e-9 && (k - 1.0).abs() < 1e-9, "{s} {k}");
            let d = describe_mode(&built, phi).unwrap();
            assert!(d.strain_parts.iter().map(|p| p.1).sum::<f64>() <= 1.0 + 1e-9);
            assert!(!d.strain_parts.is_empty());
        }
    }
}

/// The S-joint springs are labelled per limb, and at pose I the lowest (lateral) mode of the
/// default stores strain energy in them.
#[test]
fn s_joints_and_guides_are_named_in_the_strain_energy() {
    let (built, _, shapes) = modes(&Mechanism::default(), 0, 2);
    let se = strain_energy_by_part(&built, &shapes[0]).unwrap();
    let total: f64 = se.values().sum();
    let s_joints: f64 = (1..=4).map(|k| se.get(&format!("limb {k} S joint")).copied().unwrap_or(0.0)).sum();
    assert!(s_joints / total > 0.05, "{se:?}");
    assert!(se.keys().any(|k| k.ends_with("guide blocks")), "{se:?}");
}

/// With the sliders carried laterally by the ball screw, the guide springs carry no lateral
/// load (their strain energy is yaw and tilt only) and the lowest frequencies depend on the
/// slider height: lowering the sliders by 0.15 m (pose I -> V) stiffens the screw's support.
#[test]
fn screw_carried_sliders_depend_on_the_slider_height() {
    let mut m = Mechanism::default();
    m.options.slider_support = SliderSupport::Screw;
    let f_i = evaluate(&m, &[], TABLE2[0].pose, 6).unwrap().frequencies_hz;
    let f_v = evaluate(&m, &[], TABLE2[4].pose, 6).unwrap().frequencies_hz;
    assert!(f_i[0] > 1.0);
    assert!(f_v[0] / f_i[0] > 1.05, "{f_i:?} {f_v:?}");
}

/// With the out-part carried by the central screw, a thicker screw (d_hj) raises the lowest
/// frequency, and the screw stores strain energy in it.
#[test]
fn screw_carried_out_part_puts_d_hj_in_the_load_path() {
    let mut m = Mechanism::default();
    m.options.out_part_support = OutPartSupport::Screw;
    let f0 = evaluate(&m, &[], TABLE2[0].pose, 2).unwrap().frequencies_hz[0];
    let f1 = evaluate(&m, &[("d_hj", 0.022)], TABLE2[0].pose, 2).unwrap().frequencies_hz[0];
    assert!(f1 > f0 * 1.01, "{f0} {f1}");
    let (built, _, shapes) = modes(&m, 0, 1);
    let se = strain_energy_by_part(&built, &shapes[0]).unwrap();
    let total: f64 = se.values().sum();
    assert!(se.get("ATP central screw").copied().unwrap_or(0.0) / total > 0.1, "{se:?}");
}
