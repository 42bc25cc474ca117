//! The fast evaluation path gives the same answers as the straightforward one: the reduced
//! matrices assembled directly (per-topology plan) equal `T^T K T` from the global triplets to
//! the last bits, the sparse `L D L^T` shift-invert route agrees with the dense route on a
//! well-conditioned model and counts eigenvalues (Sturm) consistently, and no per-thread cache
//! makes a result depend on what was evaluated before or on which thread.

use paquad::fe::{assemble, DofMap, Reduction};
use paquad::mechanism::{build, evaluate, Mechanism, Pose};
use paquad::modal::dense::to_dense;
use paquad::modal::lanczos::ShiftInvert;
use paquad::modal::{eigen_reduced, Method, ReducedSystem};

fn poses() -> [Pose; 3] {
    [Pose::new(1.0, 0.0, 0.0, 0.0), Pose::new(0.85, 0.3, -0.2, 1.0), Pose::new(1.0, -0.2, 0.1, 3.0)]
}

#[test]
fn direct_reduced_assembly_equals_the_triplet_route() {
    let mech = Mechanism::default();
    for design in [vec![], vec![("h_ip2", 0.38)], vec![("d_hj", 0.022), ("l_b", 0.21)]] {
        let m = mech.with_design(&design).unwrap();
        for pose in poses() {
            let model = build(&m, pose).unwrap().model;
            let sys = ReducedSystem::new(&model).unwrap();
            let asm = assemble(&model).unwrap();
            let red = Reduction::new(&model, &DofMap::new(&model).unwrap()).unwrap();
            for (fast, slow) in [(&sys.k, red.reduce_matrix(&asm.k)), (&sys.m, red.reduce_matrix(&asm.m))] {
                let (a, b) = (to_dense(fast), to_dense(&slow));
                let scale = b.norm_max();
                let diff = (&a - &b).norm_max();
                // only the summation order of the contributions differs: a few ulps of the
                // largest entry
                assert!(diff <= 1e-15 * scale, "{design:?} {pose:?}: {diff:e} of {scale:e}");
                assert!((a.transpose() - &a).norm_max() <= 1e-15 * scale, "not symmetric");
            }
            let f = red.reduce_vector(&asm.f);
            assert_eq!(sys.f, f);
        }
    }
}

#[test]
fn shift_invert_matches_dense_and_sturm_counts() {
    // the 40-element cantilever of the reference set (the dense route's error there is ~3e-9,
    // tests/fe/reference.rs)
    let path = crate::common::data("a_cantilever_40el.json");
    let model = paquad::io::frame_json::read_frame(&path).unwrap();
    let sys = ReducedSystem::new(&model).unwrap();
    let dense = eigen_reduced(&sys.k, &sys.m, 12, false, Method::Dense, 0).unwrap().values;
    let sparse = eigen_reduced(&sys.k, &sys.m, 12, false, Method::ShiftInvert, 0).unwrap().values;
    for (a, b) in sparse.iter().zip(&dense) {
        assert!(((a - b) / b).abs() < 2e-8, "{a} vs {b}");
    }
    // Sylvester: the count below a value between two eigenvalues is the index
    let mut si = ShiftInvert::new();
    for i in 1..12 {
        let mu = 0.5 * (dense[i - 1] + dense[i]);
        if dense[i] - dense[i - 1] > 1e-6 * dense[i] {
            assert_eq!(si.count_below(&sys.k, &sys.m, mu).unwrap(), i, "between modes {i} and {}", i + 1);
        }
    }
    // PaQuad at pose I: the 7 lowest (what evaluate asks for) and nothing missed below them
    let sys = ReducedSystem::new(&build(&Mechanism::default(), poses()[0]).unwrap().model).unwrap();
    let e = si.eigen(&sys.k, &sys.m, 7, false, 0).unwrap().values;
    assert_eq!(si.count_below(&sys.k, &sys.m, 0.5 * (e[5] + e[6])).unwrap(), 6);
    assert_eq!(si.count_below(&sys.k, &sys.m, 0.5 * e[0]).unwrap(), 0);
}

#[test]
fn results_do_not_depend_on_history_or_thread() {
    let mech = Mechanism::default();
    let designs: Vec<Vec<(&str, f64)>> = vec![vec![], vec![("h_ip2", 0.38)], vec![("d_sj", 0.045), ("b_b", 0.09)]];
    let run = |order: &[usize], pose: Pose| -> Vec<Vec<u64>> {
        order
            .iter()
            .map(|&i| {
                evaluate(&mech, &designs[i], pose, 6).unwrap().frequencies_hz.iter().map(|f| f.to_bits()).collect()
            })
            .collect()
    };
    for pose in [poses()[0], poses()[1]] {
        let forward = run(&[0, 1, 2], pose);
        // another order, a pose change in between (a different cached topology), a new thread
        let _ = run(&[2], poses()[2]);
        let backward = run(&[2, 1, 0], pose);
        let fresh = std::thread::scope(|s| s.spawn(|| run(&[1, 0, 2], pose)).join().unwrap());
        for i in 0..3 {
            assert_eq!(forward[i], backward[2 - i], "design {i} depends on the evaluation order");
        }
        assert_eq!(fresh[1], forward[0]);
        assert_eq!(fresh[0], forward[1]);
        assert_eq!(fresh[2], forward[2]);
    }
}

#[test]
fn zero_modes_beyond_the_wanted_ones_are_counted() {
    use paquad::fe::{Beam, FrameModel, Material, Node, Section};
    use paquad::modal::{solve, ModalError, ModalOptions};
    // a free-free beam: 6 rigid-body modes
    let mut m = FrameModel {
        materials: vec![Material { name: "s".into(), e: 2.1e11, g: 8.1e10, rho: 7800.0 }],
        sections: vec![Section::solid_rectangle("r", 0.05, 0.03)],
        ..Default::default()
    };
    for i in 0..5 {
        m.nodes.push(Node { id: i + 1, xyz: [0.25 * i as f64, 0.0, 0.0], frame: None });
    }
    for i in 0..4 {
        m.beams.push(Beam { id: i + 1, nodes: [i + 1, i + 2], section: 0, material: 0, vecxz: [0.0, 0.0, 1.0] });
    }
    let opts = |n_modes, max_rigid_modes| ModalOptions {
        n_modes,
        want_shapes: false,
        method: Method::ShiftInvert,
        max_rigid_modes,
    };
    // 3 wanted, 3 allowed: the 3 found are all zero, the Sturm count finds the other 3
    assert_eq!(solve(&m, &opts(3, 3)).unwrap_err(), ModalError::Mechanism { zero_modes: 6, allowed: 3 });
    // 6 allowed: fine, the 7th is the first elastic mode
    let r = solve(&m, &opts(7, 6)).unwrap();
    assert!(r.frequencies_hz[..6].iter().all(|&f| f < 1e-2 * r.frequencies_hz[6]));
    assert!(solve(&m, &opts(3, 6)).is_ok());
    assert!(matches!(solve(&m, &opts(8, 5)), Err(ModalError::Mechanism { zero_modes: 6, allowed: 5 })));
}
