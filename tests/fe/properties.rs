//! Property tests on random small frames (random geometry, sections, orientations, masses):
//! both eigen routes agree, M and K are symmetric with M positive definite, the frequencies
//! are invariant under rigid rotation, mode shapes are M-orthonormal, and a free-free frame
//! has exactly six rigid-body modes.

use nalgebra::Vector3;
use paquad::fe::{Beam, FrameModel, Material, NodalMass, Node, Section};
use paquad::modal::dense::{cholesky_lower, to_dense};
use paquad::modal::{solve, Method, ModalOptions, ReducedSystem};
use proptest::prelude::*;

use crate::common::rotation;

/// Build a frame from a pool of numbers in [-1, 1]: `n` nodes, a random tree of beams, one
/// lumped mass. `None` when the draw is degenerate (short element, vecxz near the axis).
fn frame(n: usize, p: &[f64], fixed: bool) -> Option<FrameModel> {
    let mut it = p.iter().copied().cycle();
    let mut next = move || it.next().unwrap();
    let mut m = FrameModel {
        materials: vec![Material { name: "m".into(), e: 2e11, g: 7.7e10, rho: 7850.0 }],
        ..Default::default()
    };
    for i in 0..n {
        m.nodes.push(Node { id: 10 + i, xyz: [next(), next(), next()], frame: None });
    }
    for i in 1..n {
        let j = ((next() + 1.0) * 0.5 * i as f64).floor().min(i as f64 - 1.0) as usize;
        let (a, b) = (Vector3::from(m.nodes[j].xyz), Vector3::from(m.nodes[i].xyz));
        let x = b - a;
        if x.norm() < 0.2 {
            return None;
        }
        let v = Vector3::new(next(), next(), next());
        if v.norm() < 0.1 || v.normalize().cross(&x.normalize()).norm() < 0.2 {
            return None;
        }
        let dy = 0.01 + 0.035 * (next() + 1.0);
        let dz = 0.01 + 0.035 * (next() + 1.0);
        m.sections.push(Section::solid_rectangle(format!("s{i}"), dy, dz));
        m.beams.push(Beam { id: i, nodes: [10 + j, 10 + i], section: i - 1, material: 0, vecxz: v.into() });
    }
    let k = ((next() + 1.0) * 0.5 * n as f64).floor().min(n as f64 - 1.0) as usize;
    let mass = 1.0 + 4.0 * (next() + 1.0);
    let ii = 0.01 * (next() + 1.5);
    m.masses.push(NodalMass {
        node: 10 + k,
        mass: [mass; 3],
        inertia: [[ii, 0.0, 0.0], [0.0, 1.3 * ii, 0.0], [0.0, 0.0, 0.7 * ii]],
        offset: [0.1 * next(), 0.1 * next(), 0.1 * next()],
    });
    if fixed {
        m.fixed.extend((0..6).map(|d| (10, d)));
    }
    Some(m)
}

fn close(a: &[f64], b: &[f64], tol: f64) -> bool {
    a.iter().zip(b).all(|(x, y)| (x - y).abs() <= tol * y.abs().max(1e-300))
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 48, ..ProptestConfig::default() })]

    #[test]
    fn random_fixed_frames(n in 3usize..7, pool in prop::collection::vec(-1.0f64..1.0, 64), ax in prop::array::uniform3(-1.0f64..1.0), ang in -3.0f64..3.0) {
        let m = frame(n, &pool, true);
        prop_assume!(m.is_some());
        let m = m.unwrap();
        prop_assume!(Vector3::from(ax).norm() > 0.1);
        let sys = ReducedSystem::new(&m).unwrap();
        let (k, mm) = (to_dense(&sys.k), to_dense(&sys.m));
        let nn = sys.n();
        for i in 0..nn {
            for j in 0..nn {
                prop_assert!((k[(i, j)] - k[(j, i)]).abs() <= 1e-13 * k[(i, i)].abs().max(k[(j, j)].abs()));
                prop_assert!((mm[(i, j)] - mm[(j, i)]).abs() <= 1e-13 * mm[(i, i)].abs().max(mm[(j, j)].abs()));
            }
        }
        prop_assert!(cholesky_lower(&mm).is_some());
        let nm = 6.min(nn);
        let d = solve(&m, &ModalOptions { n_modes: nm, want_shapes: true, method: Method::Dense, ..Default::default() }).unwrap();
        let s = solve(&m, &ModalOptions { n_modes: nm, want_shapes: true, method: Method::ShiftInvert, ..Default::default() }).unwrap();
        prop_assert!(close(&d.frequencies_hz, &s.frequencies_hz, 1e-7), "{:?} vs {:?}", d.frequencies_hz, s.frequencies_hz);
        prop_assert!(d.frequencies_hz.windows(2).all(|w| w[0] <= w[1]));
        // M-orthonormal shapes (full DoF vectors; check with the reduced M at the free DoFs)
        for r in [&d, &s] {
            let red: Vec<Vec<f64>> = r.shapes.as_ref().unwrap().iter().map(|v| sys.reduction.free.iter().map(|&i| v[i]).collect()).collect();
            for a in 0..nm {
                for b in 0..nm {
                    let g: f64 = (0..nn).map(|i| (0..nn).map(|j| red[a][i] * mm[(i, j)] * red[b][j]).sum::<f64>()).sum();
                    let want = if a == b { 1.0 } else { 0.0 };
                    prop_assert!((g - want).abs() < 1e-8, "phi{}^T M phi{} = {}", a, b, g);
                }
            }
        }
        // rigid rotation: with frames (exact for everything) and with global DoFs (node 10 fully fixed)
        for frames in [true, false] {
            let rm = m.rotated(rotation(ax, ang), frames);
            let f = solve(&rm, &ModalOptions { n_modes: nm, ..Default::default() }).unwrap();
            prop_assert!(close(&f.frequencies_hz, &d.frequencies_hz, 1e-7), "{:?} vs {:?}", f.frequencies_hz, d.frequencies_hz);
        }
    }

    #[test]
    fn random_free_frames_have_six_rigid_modes(n in 3usize..7, pool in prop::collection::vec(-1.0f64..1.0, 64)) {
        let m = frame(n, &pool, false);
        prop_assume!(m.is_some());
        let m = m.unwrap();
        for method in [Method::Dense, Method::ShiftInvert] {
            let r = solve(&m, &ModalOptions { n_modes: 7, max_rigid_modes: 6, method, ..Default::default() }).unwrap();
            let f7 = r.frequencies_hz[6];
            prop_assert!(f7 > 0.0);
            for f in &r.frequencies_hz[..6] {
                prop_assert!(*f < 1e-4 * f7, "{:?}: {:?}", method, r.frequencies_hz);
            }
            let err = solve(&m, &ModalOptions { n_modes: 7, max_rigid_modes: 0, method, ..Default::default() });
            prop_assert!(matches!(err, Err(paquad::modal::ModalError::Mechanism { zero_modes: 6, .. })), "{:?}: {:?}", method, err);
        }
    }
}
