//! Analytical beam results and invariants: Euler-Bernoulli convergence (bending, axial,
//! torsion) at the expected rates, free-free rigid-body modes, rigid rotation invariance,
//! symmetric M and K with M positive definite, M-orthonormal mode shapes with small residuals,
//! exact static deflections.

use paquad::fe::{Beam, FrameModel, Material, NodalMass, Node, Section, Spring};
use paquad::modal::dense::{cholesky_lower, to_dense};
use paquad::modal::lanczos::matvec;
use paquad::modal::{solve, static_solve, Method, ModalError, ModalOptions, ReducedSystem};

use crate::common::rotation;

const PI: f64 = std::f64::consts::PI;

fn steel() -> Material {
    Material { name: "steel".into(), e: 2.1e11, g: 2.1e11 / 2.6, rho: 7800.0 }
}

/// Cantilever along X of length 1, `n` elements, section dy x dz, fixed at node 1; `free`
/// lists the DoFs left free at the other nodes.
fn cantilever(n: usize, dy: f64, dz: f64, free: &[usize]) -> FrameModel {
    let mut m = FrameModel {
        materials: vec![steel()],
        sections: vec![Section::solid_rectangle("s", dy, dz)],
        ..Default::default()
    };
    for i in 0..=n {
        m.nodes.push(Node { id: i + 1, xyz: [i as f64 / n as f64, 0.0, 0.0], frame: None });
        for d in 0..6 {
            if i == 0 || !free.contains(&d) {
                m.fixed.push((i + 1, d));
            }
        }
    }
    for i in 0..n {
        m.beams.push(Beam { id: i + 1, nodes: [i + 1, i + 2], section: 0, material: 0, vecxz: [0.0, 0.0, 1.0] });
    }
    m
}

fn f1(m: &FrameModel) -> f64 {
    solve(m, &ModalOptions { n_modes: 1, ..Default::default() }).unwrap().frequencies_hz[0]
}

fn order(errs: &[f64]) -> Vec<f64> {
    errs.windows(2).map(|w| (w[0] / w[1]).log2()).collect()
}

#[test]
fn cantilever_converges_at_expected_rates() {
    let (dy, dz) = (0.05, 0.03);
    let s = Section::solid_rectangle("s", dy, dz);
    let mat = steel();
    let meshes = [2, 4, 8, 16];
    // bending in x-y (v, rz) with EIz: beta1 L = 1.8751040687119611
    let b1 = 1.875_104_068_711_961_1_f64;
    let fb = b1 * b1 / (2.0 * PI) * (mat.e * s.iz / (mat.rho * s.a)).sqrt();
    let eb: Vec<f64> = meshes.iter().map(|&n| (f1(&cantilever(n, dy, dz, &[1, 5])) - fb) / fb).collect();
    // axial: f = 1/(4L) sqrt(E/rho)
    let fa = 0.25 * (mat.e / mat.rho).sqrt();
    let ea: Vec<f64> = meshes.iter().map(|&n| (f1(&cantilever(n, dy, dz, &[0])) - fa) / fa).collect();
    // torsion: f = 1/(4L) sqrt(G J / (rho Ip))
    let ft = 0.25 * (mat.g * s.j / (mat.rho * s.ip)).sqrt();
    let et: Vec<f64> = meshes.iter().map(|&n| (f1(&cantilever(n, dy, dz, &[3])) - ft) / ft).collect();
    println!("bending errors {eb:?} orders {:?}", order(&eb));
    println!("axial errors {ea:?} orders {:?}", order(&ea));
    println!("torsion errors {et:?} orders {:?}", order(&et));
    // consistent mass: upper bounds (Rayleigh-Ritz), errors positive and decreasing
    for e in eb.iter().chain(&ea).chain(&et) {
        assert!(*e > 0.0);
    }
    for p in order(&eb) {
        assert!((3.7..4.3).contains(&p), "bending order {p}");
    }
    for p in order(&ea).into_iter().chain(order(&et)) {
        assert!((1.9..2.1).contains(&p), "axial/torsion order {p}");
    }
    // bending in x-z (w, ry) uses EIy
    let fbz = b1 * b1 / (2.0 * PI) * (mat.e * s.iy / (mat.rho * s.a)).sqrt();
    let e = (f1(&cantilever(16, dy, dz, &[2, 4])) - fbz) / fbz;
    assert!(e > 0.0 && e < 1e-5, "bending x-z error {e}");
}

/// A 3D frame with every kind of part: beams in several directions, a lumped mass with an
/// offset, a spring, a constraint; nodes 1 and 2 fully fixed unless `free`.
fn frame3d(free: bool) -> FrameModel {
    let mut m = FrameModel {
        materials: vec![steel()],
        sections: vec![Section::solid_rectangle("a", 0.04, 0.03), Section::solid_circle("c", 0.03)],
        ..Default::default()
    };
    let xyz = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [1.0, 0.1, 1.1], [0.5, 0.5, 1.5], [0.5, 0.5, 1.5]];
    for (i, x) in xyz.iter().enumerate() {
        m.nodes.push(Node { id: i + 1, xyz: *x, frame: None });
    }
    let el = [
        (1, 3, 0, [1.0, 0.0, 0.0]),
        (2, 4, 0, [0.0, 1.0, 0.0]),
        (3, 4, 1, [0.0, 0.0, 1.0]),
        (3, 5, 0, [0.0, 0.0, 1.0]),
        (4, 6, 1, [0.0, 0.0, 1.0]),
    ];
    for (k, &(a, b, s, v)) in el.iter().enumerate() {
        m.beams.push(Beam { id: k + 1, nodes: [a, b], section: s, material: 0, vecxz: v });
    }
    m.masses.push(NodalMass {
        node: 5,
        mass: [4.0; 3],
        inertia: [[0.02, 0.001, 0.0], [0.001, 0.03, 0.0], [0.0, 0.0, 0.04]],
        offset: [0.05, -0.02, 0.1],
    });
    m.springs.push(Spring::diagonal(1, [5, 6], [1e6, 2e6, 3e6, 1e3, 2e3, 3e3]));
    // node 6 pinned to node 5 in translation
    m.constraints.extend(paquad::fe::joints::equal_dofs(&m, 5, 6, &[0, 1, 2]).unwrap());
    if !free {
        m.fixed.extend((0..6).flat_map(|d| [(1, d), (2, d)]));
    }
    m
}

#[test]
fn free_free_has_exactly_six_rigid_modes() {
    let m = frame3d(true);
    for method in [Method::Dense, Method::ShiftInvert] {
        let r = solve(&m, &ModalOptions { n_modes: 8, max_rigid_modes: 6, method, ..Default::default() }).unwrap();
        let fmax = r.frequencies_hz[7];
        for f in &r.frequencies_hz[..6] {
            assert!(*f < 1e-4 * fmax, "{method:?}: rigid mode at {f} Hz ({:?})", r.frequencies_hz);
        }
        assert!(r.frequencies_hz[6] > 1e-2 * fmax, "{method:?}: {:?}", r.frequencies_hz);
        let e = solve(&m, &ModalOptions { n_modes: 8, max_rigid_modes: 0, method, ..Default::default() }).unwrap_err();
        assert_eq!(e, ModalError::Mechanism { zero_modes: 6, allowed: 0 }, "{method:?}");
        let e = solve(&m, &ModalOptions { n_modes: 3, max_rigid_modes: 5, method, ..Default::default() }).unwrap_err();
        assert_eq!(e, ModalError::Mechanism { zero_modes: 6, allowed: 5 }, "{method:?}");
    }
    // the elastic modes of the two routes agree
    let a = solve(&m, &ModalOptions { n_modes: 12, max_rigid_modes: 6, method: Method::Dense, ..Default::default() })
        .unwrap();
    let b =
        solve(&m, &ModalOptions { n_modes: 12, max_rigid_modes: 6, method: Method::ShiftInvert, ..Default::default() })
            .unwrap();
    for (x, y) in a.frequencies_hz[6..].iter().zip(&b.frequencies_hz[6..]) {
        assert!(((x - y) / y).abs() < 1e-8, "{a:?} {b:?}");
    }
}

#[test]
fn rigid_rotation_changes_no_frequency() {
    let m = frame3d(false);
    let base = solve(&m, &ModalOptions { n_modes: 10, ..Default::default() }).unwrap().frequencies_hz;
    for (ax, ang) in [([0.3, -1.0, 0.4], 0.7), ([0.0, 0.0, 1.0], 2.5), ([1.0, 1.0, 1.0], -1.1)] {
        let rm = m.rotated(rotation(ax, ang), true);
        let f = solve(&rm, &ModalOptions { n_modes: 10, ..Default::default() }).unwrap().frequencies_hz;
        for (x, y) in f.iter().zip(&base) {
            assert!(((x - y) / y).abs() < 1e-9, "{f:?} vs {base:?}");
        }
    }
}

#[test]
fn matrices_symmetric_mass_positive_definite_shapes_orthonormal() {
    let m = frame3d(false);
    let sys = ReducedSystem::new(&m).unwrap();
    let (k, mm) = (to_dense(&sys.k), to_dense(&sys.m));
    let n = sys.n();
    let (mut ak, mut am, mut nk, mut nm) = (0.0f64, 0.0f64, 0.0f64, 0.0f64);
    for i in 0..n {
        for j in 0..n {
            ak = ak.max((k[(i, j)] - k[(j, i)]).abs());
            am = am.max((mm[(i, j)] - mm[(j, i)]).abs());
            nk = nk.max(k[(i, j)].abs());
            nm = nm.max(mm[(i, j)].abs());
        }
    }
    assert!(ak <= 1e-14 * nk && am <= 1e-14 * nm, "asymmetry {ak} {am}");
    assert!(cholesky_lower(&mm).is_some(), "M_r not positive definite");
    for method in [Method::Dense, Method::ShiftInvert] {
        let r = solve(&m, &ModalOptions { n_modes: 8, want_shapes: true, method, ..Default::default() }).unwrap();
        let shapes = r.shapes.unwrap();
        // back to reduced coordinates (free DoFs)
        let red: Vec<Vec<f64>> = shapes.iter().map(|s| sys.reduction.free.iter().map(|&i| s[i]).collect()).collect();
        let tol = 1e3 * f64::EPSILON * n as f64;
        for (a, pa) in red.iter().enumerate() {
            let mut mp = vec![0.0; n];
            matvec(&sys.m, pa, &mut mp);
            let mut kp = vec![0.0; n];
            matvec(&sys.k, pa, &mut kp);
            for (b, pb) in red.iter().enumerate() {
                let g: f64 = pb.iter().zip(&mp).map(|(x, y)| x * y).sum();
                let want = if a == b { 1.0 } else { 0.0 };
                assert!((g - want).abs() < tol, "{method:?}: phi{a}^T M phi{b} = {g}");
            }
            let lam = r.eigenvalues[a];
            let res: f64 = kp.iter().zip(&mp).map(|(x, y)| (x - lam * y).powi(2)).sum::<f64>().sqrt();
            let scale: f64 = kp.iter().map(|x| x * x).sum::<f64>().sqrt();
            assert!(res < 1e-9 * scale, "{method:?} mode {a}: residual {res:e} / {scale:e}");
        }
    }
}

#[test]
fn static_tip_load_and_gravity_are_exact() {
    let s = Section::solid_rectangle("s", 0.05, 0.03);
    let mat = steel();
    let mut m = cantilever(5, 0.05, 0.03, &[0, 1, 2, 3, 4, 5]);
    let p = -1000.0;
    m.loads.push((6, [0.0, p, 0.0, 0.0, 0.0, 0.0]));
    let u = static_solve(&m).unwrap();
    let exact = p / (3.0 * mat.e * s.iz); // L = 1
    assert!(((u[6 * 5 + 1] - exact) / exact).abs() < 1e-10, "{} vs {exact}", u[6 * 5 + 1]);
    // gravity along -z: tip deflection q L^4 / (8 E Iy), q = rho A g (exact at nodes)
    let mut m = cantilever(5, 0.05, 0.03, &[0, 1, 2, 3, 4, 5]);
    m.gravity = Some([0.0, 0.0, -9.81]);
    let u = static_solve(&m).unwrap();
    let q = -mat.rho * s.a * 9.81;
    let exact = q / (8.0 * mat.e * s.iy);
    assert!(((u[6 * 5 + 2] - exact) / exact).abs() < 1e-10, "{} vs {exact}", u[6 * 5 + 2]);
    // a free-free model has no static solution
    let mut m = frame3d(true);
    m.gravity = Some([0.0, 0.0, -9.81]);
    assert!(static_solve(&m).is_err());
}

#[test]
fn massless_dof_is_reported() {
    let mut m = cantilever(2, 0.05, 0.03, &[0, 1, 2, 3, 4, 5]);
    m.materials[0].rho = 0.0;
    m.masses.push(NodalMass { node: 3, mass: [1.0; 3], inertia: [[0.0; 3]; 3], offset: [0.0; 3] });
    for method in [Method::Dense, Method::ShiftInvert] {
        assert_eq!(
            solve(&m, &ModalOptions { method, ..Default::default() }).unwrap_err(),
            ModalError::MassNotPositiveDefinite
        );
    }
}

/// Static solve under gravity of a lumped mass with an offset hanging on a 6-DoF spring:
/// translation m g / kt and rotation (c x m g) / kr; the rigidly rotated model (with frames)
/// gives the same displacements in node axes.
#[test]
fn static_offset_mass_weight_and_rotation_invariance() {
    let (kt, kr, mass) = (1e5, 2e3, 3.0);
    let c = [0.1, -0.2, 0.3];
    let g = [0.0, 0.0, -9.81];
    let mut m = FrameModel::default();
    m.nodes.push(Node { id: 1, xyz: [0.0; 3], frame: None });
    m.nodes.push(Node { id: 2, xyz: [0.2, 0.3, 0.4], frame: None });
    m.fixed.extend((0..6).map(|d| (1, d)));
    m.springs.push(Spring::diagonal(1, [1, 2], [kt, kt, kt, kr, kr, kr]));
    m.masses.push(NodalMass {
        node: 2,
        mass: [mass; 3],
        inertia: [[0.01, 0.0, 0.0], [0.0, 0.01, 0.0], [0.0, 0.0, 0.01]],
        offset: c,
    });
    m.gravity = Some(g);
    let u = static_solve(&m).unwrap();
    let w = nalgebra::Vector3::from(g) * mass;
    let mom = nalgebra::Vector3::from(c).cross(&w);
    for d in 0..3 {
        assert!((u[6 + d] - w[d] / kt).abs() < 1e-14, "{u:?}");
        assert!((u[9 + d] - mom[d] / kr).abs() < 1e-14, "{u:?}");
    }
    let rm = m.rotated(rotation([0.2, 0.9, -0.3], 1.3), true);
    let ur = static_solve(&rm).unwrap();
    for (a, b) in u.iter().zip(&ur) {
        assert!((a - b).abs() < 1e-12 * (1.0 + a.abs()), "{u:?} vs {ur:?}");
    }
}
