//! Joint helpers on tiny models whose frequencies are known by hand.

use nalgebra::{DMatrix, Matrix3, Vector3};
use paquad::fe::joints::{cylindrical, equal_dofs, helical, revolute, rigid_link, ALL_DOFS};
use paquad::fe::{Beam, FrameModel, Material, NodalMass, Node, Section, Spring};
use paquad::modal::{dense::to_dense, solve, Method, ModalOptions, ReducedSystem};

const TWO_PI: f64 = 2.0 * std::f64::consts::PI;

fn node(id: usize, xyz: [f64; 3]) -> Node {
    Node { id, xyz, frame: None }
}

/// Rotation taking global X to unit `a` (rows = frame axes with the first along a).
fn frame_along(a: Vector3<f64>) -> [[f64; 3]; 3] {
    let x = a.normalize();
    let t = if x.x.abs() < 0.9 { Vector3::x() } else { Vector3::y() };
    let y = x.cross(&t).normalize();
    let z = x.cross(&y);
    [[x.x, x.y, x.z], [y.x, y.y, y.z], [z.x, z.y, z.z]]
}

/// A 3x3 spring block `k a a^T` on rotations or translations (global), as a Spring.
fn axis_spring(id: usize, nodes: [usize; 2], a: Vector3<f64>, kt: f64, kr: f64) -> Spring {
    let mut k = [[0.0; 6]; 6];
    for i in 0..3 {
        for j in 0..3 {
            k[i][j] = kt * a[i] * a[j];
            k[3 + i][3 + j] = kr * a[i] * a[j];
        }
    }
    Spring { id, nodes, k }
}

fn gen_eigs(k: &DMatrix<f64>, m: &DMatrix<f64>) -> Vec<f64> {
    let l = m.clone().cholesky().unwrap().l();
    let li = l.clone().try_inverse().unwrap();
    let c = &li * k * li.transpose();
    let mut e: Vec<f64> = c.symmetric_eigenvalues().iter().copied().collect();
    e.sort_by(|a, b| a.partial_cmp(b).unwrap());
    e
}

fn rel(a: f64, b: f64) -> f64 {
    ((a - b) / b).abs()
}

/// A rigid body on node 2 hanging on the fixed ground node 1 by a revolute joint about an
/// arbitrary axis a, with a torsional spring kr about a: f = sqrt(kr / J_a) / 2 pi with
/// J_a = a^T (J + m S(c)^T S(c)) a (inertia about the axis through the node, offset c).
#[test]
fn revolute_single_dof_about_inclined_axis() {
    for frame in [false, true] {
        let a = Vector3::new(0.3, -0.5, 0.8).normalize();
        let mut m = FrameModel::default();
        m.nodes.push(node(1, [0.0; 3]));
        m.nodes.push(Node { id: 2, xyz: [0.0; 3], frame: frame.then(|| frame_along(Vector3::new(1.0, 2.0, 0.5))) });
        m.fixed.extend((0..6).map(|d| (1, d)));
        let j = [[0.4, 0.05, 0.0], [0.05, 0.3, 0.02], [0.0, 0.02, 0.5]];
        let c = [0.1, 0.2, -0.15];
        let mass = 3.0;
        m.masses.push(NodalMass { node: 2, mass: [mass; 3], inertia: j, offset: c });
        let kr = 250.0;
        m.springs.push(axis_spring(1, [1, 2], a, 0.0, kr));
        m.constraints.extend(revolute(&m, 1, 2, a.into()).unwrap());
        for method in [Method::Dense, Method::ShiftInvert] {
            let r = solve(&m, &ModalOptions { n_modes: 1, method, ..Default::default() }).unwrap();
            assert_eq!(r.n_free_dofs, 1);
            check_revolute(&r.frequencies_hz, j, c, mass, kr, a, frame);
        }
    }
}

fn check_revolute(fr: &[f64], j: [[f64; 3]; 3], c: [f64; 3], mass: f64, kr: f64, a: Vector3<f64>, frame: bool) {
    {
        let s = paquad::fe::assemble::skew(Vector3::from(c));
        let jm = Matrix3::from_fn(|r, c| j[r][c]) + mass * s.transpose() * s;
        let ja = (a.transpose() * jm * a)[(0, 0)];
        let f = (kr / ja).sqrt() / TWO_PI;
        assert!(rel(fr[0], f) < 1e-12, "frame {frame}: {} vs {f}", fr[0]);
    }
}

/// Cylindrical joint: translation along and rotation about the axis are free, giving the two
/// uncoupled frequencies sqrt(kt/m) and sqrt(kr/J_a) (no offset).
#[test]
fn cylindrical_two_dofs() {
    let a = Vector3::new(-0.2, 0.7, 0.4).normalize();
    let mut m = FrameModel::default();
    m.nodes.push(node(1, [0.0; 3]));
    m.nodes.push(node(2, [0.5, 0.1, 0.2]));
    m.fixed.extend((0..6).map(|d| (1, d)));
    let j = [[0.4, 0.0, 0.0], [0.0, 0.3, 0.0], [0.0, 0.0, 0.5]];
    m.masses.push(NodalMass { node: 2, mass: [2.0; 3], inertia: j, offset: [0.0; 3] });
    let (kt, kr) = (4000.0, 90.0);
    m.springs.push(axis_spring(1, [1, 2], a, kt, kr));
    m.constraints.extend(cylindrical(&m, 1, 2, a.into()).unwrap());
    let r = solve(&m, &ModalOptions { n_modes: 2, method: Method::ShiftInvert, ..Default::default() }).unwrap();
    assert_eq!(r.n_free_dofs, 2);
    let ja = (a.transpose() * Matrix3::from_fn(|r, c| j[r][c]) * a)[(0, 0)];
    let mut expect = [(kt / 2.0).sqrt() / TWO_PI, (kr / ja).sqrt() / TWO_PI];
    expect.sort_by(|x, y| x.partial_cmp(y).unwrap());
    for (g, e) in r.frequencies_hz.iter().zip(expect) {
        assert!(rel(*g, e) < 1e-12, "{g} vs {e}");
    }
}

/// H joint by energy: a screw (node 1: axial u and rotation theta, springs k and kr to ground,
/// mass ms, inertia Js) carries a rigid nut (node 2: rotation phi free, mass m, inertia J,
/// axial spring kn to ground). The nut's axial displacement is u + c (phi - theta),
/// c = lead / 2 pi, so in q = (u, theta, phi): T = 1/2 q'^T M q', V = 1/2 q^T K q with
/// M = diag(ms, Js, J) + m v v^T, K = diag(k, kr, 0) + kn v v^T, v = (1, -c, c).
/// The FE model's reduced eigenvalues must equal that 3x3 problem's, for any axis direction.
#[test]
fn helical_joint_matches_hand_derived_energy() {
    let lead = 0.01;
    let c = lead / TWO_PI;
    let (ms, js, mn, jn) = (1.5, 2e-4, 0.8, 3e-4);
    let (k, kr, kn) = (2e6, 50.0, 5e5);
    let v = nalgebra::DVector::from_vec(vec![1.0, -c, c]);
    let mh = DMatrix::from_diagonal(&nalgebra::DVector::from_vec(vec![ms, js, jn])) + mn * &v * v.transpose();
    let kh = DMatrix::from_diagonal(&nalgebra::DVector::from_vec(vec![k, kr, 0.0])) + kn * &v * v.transpose();
    let expect = gen_eigs(&kh, &mh);
    for (ai, frame) in [([1.0, 0.0, 0.0], false), ([0.2, -0.6, 0.77], false), ([0.2, -0.6, 0.77], true)] {
        let a = Vector3::from(ai).normalize();
        let mut m = FrameModel::default();
        m.nodes.push(node(0, [0.0; 3]));
        let fr = frame.then(|| frame_along(a));
        m.nodes.push(Node { id: 1, xyz: [0.1, 0.2, 0.3], frame: fr });
        m.nodes.push(Node { id: 2, xyz: [0.1, 0.2, 0.3], frame: fr });
        m.fixed.extend((0..6).map(|d| (0, d)));
        let iso = |mass: f64, jj: f64| {
            // rigid body with inertia jj about the axis and a tiny one across (massive enough to be PD)
            let i = Matrix3::identity() * (jj * 0.5) + a * a.transpose() * (jj * 0.5);
            (
                mass,
                [
                    [i[(0, 0)], i[(0, 1)], i[(0, 2)]],
                    [i[(1, 0)], i[(1, 1)], i[(1, 2)]],
                    [i[(2, 0)], i[(2, 1)], i[(2, 2)]],
                ],
            )
        };
        let (mass_s, is) = iso(ms, js);
        m.masses.push(NodalMass { node: 1, mass: [mass_s; 3], inertia: is, offset: [0.0; 3] });
        let (mass_n, inn) = iso(mn, jn);
        m.masses.push(NodalMass { node: 2, mass: [mass_n; 3], inertia: inn, offset: [0.0; 3] });
        m.springs.push(axis_spring(1, [0, 1], a, k, kr));
        m.springs.push(axis_spring(2, [0, 2], a, kn, 0.0));
        // the screw's transverse motion and tilts are held by stiff ground springs (known
        // frequencies far above) -> instead constrain them: fix them via a cylindrical-like
        // restraint: the screw's 4 other DoFs follow the fixed ground node
        let cyl = cylindrical(&m, 0, 1, a.into()).unwrap();
        m.constraints.extend(cyl);
        m.constraints.extend(helical(&m, 1, 2, a.into(), lead).unwrap());
        let sys = ReducedSystem::new(&m).unwrap();
        assert_eq!(sys.n(), 3, "axis {ai:?}");
        let (kd, md) = (to_dense_n(&sys.k), to_dense_n(&sys.m));
        if ai == [1.0, 0.0, 0.0] {
            // reduced coordinates are exactly (u, theta, phi): the matrices themselves match,
            // which also checks the sign of the lead term
            assert!((&kd - &kh).norm() < 1e-12 * kh.norm(), "K_r {kd} vs {kh}");
            assert!((&md - &mh).norm() < 1e-12 * mh.norm(), "M_r {md} vs {mh}");
        }
        let got = gen_eigs(&kd, &md);
        for (g, e) in got.iter().zip(&expect) {
            assert!(rel(*g, *e) < 1e-9, "axis {ai:?} frame {frame}: {got:?} vs {expect:?}");
        }
        let r = solve(&m, &ModalOptions { n_modes: 3, method: Method::Dense, ..Default::default() }).unwrap();
        for (g, e) in r.eigenvalues.iter().zip(&expect) {
            assert!(rel(*g, *e) < 1e-9);
        }
    }
}

fn to_dense_n(a: &faer::sparse::SparseColMat<usize, f64>) -> DMatrix<f64> {
    let d = to_dense(a);
    DMatrix::from_fn(d.nrows(), d.ncols(), |i, j| d[(i, j)])
}

/// Rigid link: a point mass on a slave node at offset r from the sprung master equals the
/// same mass lumped on the master with offset r (two independent code paths).
#[test]
fn rigid_link_equals_offset_mass() {
    let r = [0.3, -0.2, 0.5];
    let build = |link: bool| {
        let mut m = FrameModel::default();
        m.nodes.push(node(0, [0.0; 3]));
        m.nodes.push(Node { id: 1, xyz: [1.0, 1.0, 1.0], frame: Some(frame_along(Vector3::new(1.0, 1.0, 0.0))) });
        m.fixed.extend((0..6).map(|d| (0, d)));
        m.springs.push(Spring::diagonal(1, [0, 1], [1e4, 2e4, 3e4, 50.0, 70.0, 90.0]));
        let inertia = [[0.01, 0.0, 0.0], [0.0, 0.02, 0.0], [0.0, 0.0, 0.03]];
        if link {
            m.nodes.push(Node {
                id: 2,
                xyz: [1.0 + r[0], 1.0 + r[1], 1.0 + r[2]],
                frame: Some(frame_along(Vector3::new(0.0, 1.0, 1.0))),
            });
            m.masses.push(NodalMass { node: 2, mass: [2.0; 3], inertia, offset: [0.0; 3] });
            m.constraints.extend(rigid_link(&m, 1, 2, &ALL_DOFS).unwrap());
        } else {
            m.masses.push(NodalMass { node: 1, mass: [2.0; 3], inertia, offset: r });
        }
        solve(&m, &ModalOptions { n_modes: 6, ..Default::default() }).unwrap().frequencies_hz
    };
    let (a, b) = (build(true), build(false));
    for (x, y) in a.iter().zip(&b) {
        assert!(rel(*x, *y) < 1e-10, "{a:?} vs {b:?}");
    }
}

/// equal_dofs across nodes with different frames: a cantilever whose middle node is split
/// into two coincident nodes (one with a rotated frame) tied on all six DoFs has the
/// frequencies of the unsplit cantilever.
#[test]
fn equal_dofs_split_node_with_frames() {
    let mat = Material { name: "s".into(), e: 2.1e11, g: 8.1e10, rho: 7800.0 };
    let sec = Section::solid_rectangle("r", 0.04, 0.02);
    let build = |split: bool| {
        let mut m = FrameModel { materials: vec![mat.clone()], sections: vec![sec.clone()], ..Default::default() };
        m.nodes.push(node(1, [0.0; 3]));
        m.nodes.push(node(2, [0.5, 0.0, 0.1]));
        m.nodes.push(node(3, [1.0, 0.1, 0.2]));
        m.fixed.extend((0..6).map(|d| (1, d)));
        m.beams.push(Beam { id: 1, nodes: [1, 2], section: 0, material: 0, vecxz: [0.0, 0.0, 1.0] });
        if split {
            m.nodes.push(Node { id: 4, xyz: [0.5, 0.0, 0.1], frame: Some(frame_along(Vector3::new(0.3, 1.0, -0.4))) });
            m.beams.push(Beam { id: 2, nodes: [4, 3], section: 0, material: 0, vecxz: [0.0, 0.0, 1.0] });
            m.constraints.extend(equal_dofs(&m, 2, 4, &ALL_DOFS).unwrap());
        } else {
            m.beams.push(Beam { id: 2, nodes: [2, 3], section: 0, material: 0, vecxz: [0.0, 0.0, 1.0] });
        }
        solve(&m, &ModalOptions { n_modes: 8, ..Default::default() }).unwrap().frequencies_hz
    };
    let (a, b) = (build(true), build(false));
    for (x, y) in a.iter().zip(&b) {
        assert!(rel(*x, *y) < 1e-9, "{a:?} vs {b:?}");
    }
}
