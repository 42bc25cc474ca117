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

/// Relative difference of two frequency lists, the largest.
fn max_rel(a: &[f64], b: &[f64]) -> f64 {
    assert_eq!(a.len(), b.len());
    a.iter().zip(b).map(|(x, y)| ((x - y) / y).abs()).fold(0.0, f64::max)
}

/// `X^T M X - I` (largest entry) and the largest relative residual `|K x - lambda M x| /
/// |K x|` of eigenpairs in reduced coordinates.
fn pair_errors(sys: &ReducedSystem, values: &[f64], x: &faer::Mat<f64>) -> (f64, f64) {
    use paquad::modal::lanczos::matvec;
    let n = sys.k.ncols();
    let cols: Vec<Vec<f64>> = (0..x.ncols()).map(|c| (0..n).map(|r| x[(r, c)]).collect()).collect();
    let mut orth = 0.0f64;
    let mut res = 0.0f64;
    let (mut kx, mut mx) = (vec![0.0; n], vec![0.0; n]);
    for (i, xi) in cols.iter().enumerate() {
        matvec(&sys.k, xi, &mut kx);
        matvec(&sys.m, xi, &mut mx);
        let r: f64 = kx.iter().zip(&mx).map(|(k, m)| (k - values[i] * m).powi(2)).sum::<f64>().sqrt();
        res = res.max(r / kx.iter().map(|v| v * v).sum::<f64>().sqrt());
        for (j, xj) in cols.iter().enumerate() {
            let g: f64 = xj.iter().zip(&mx).map(|(a, b)| a * b).sum();
            orth = orth.max((g - if i == j { 1.0 } else { 0.0 }).abs());
        }
    }
    (orth, res)
}

/// Today's solver as the reference: the cold, unshifted single-vector Lanczos at the vector
/// tolerance (1e-12 relative residual), frequencies in Hz.
fn reference_hz(sys: &ReducedSystem, nev: usize, max_rigid_modes: usize) -> Vec<f64> {
    let e = ShiftInvert::new().eigen(&sys.k, &sys.m, nev, true, max_rigid_modes).unwrap();
    e.values.iter().map(|l| l.max(0.0).sqrt() / (2.0 * std::f64::consts::PI)).collect()
}

fn hz(values: &[f64]) -> Vec<f64> {
    values.iter().map(|l| l.max(0.0).sqrt() / (2.0 * std::f64::consts::PI)).collect()
}

#[test]
fn shifted_warm_start_agrees_with_the_unshifted_solver_over_random_designs_and_poses() {
    use paquad::mechanism::{evaluate_with_start, reduced_system, warm_start, EvalOptions};
    let mech = Mechanism::default();
    let opts = |want_shapes, method| EvalOptions { n_modes: 6, want_shapes, method };
    for (p, pose) in poses().into_iter().enumerate() {
        let warm = warm_start(&mech, pose, 6).unwrap();
        // the shift lies below the nominal lowest eigenvalue
        let nominal = reference_hz(&reduced_system(&mech, pose).unwrap(), 6, 6);
        let l1 = (2.0 * std::f64::consts::PI * nominal[0]).powi(2);
        assert!(warm.shift > 0.5 * l1 && warm.shift < l1, "shift {} of {l1}", warm.shift);
        for d in paquad::workbench::bench::random_designs(&mech, 10, 11 + p as u64, 0.1) {
            let names: Vec<(&str, f64)> =
                paquad::mechanism::params::TABLE3.iter().zip(&d).map(|(q, &v)| (q.name, v)).collect();
            let sys = reduced_system(&mech.with_design(&names).unwrap(), pose).unwrap();
            let reference = reference_hz(&sys, 6, 6);
            let values = evaluate_with_start(&mech, &names, pose, opts(false, Method::ShiftInvert), Some(&warm))
                .unwrap()
                .frequencies_hz;
            let shapes = evaluate_with_start(&mech, &names, pose, opts(true, Method::ShiftInvert), Some(&warm))
                .unwrap()
                .frequencies_hz;
            assert!(max_rel(&values, &reference) <= 1e-10, "{pose:?} values only: {values:?} vs {reference:?}");
            assert!(max_rel(&shapes, &reference) <= 1e-10, "{pose:?} with shapes: {shapes:?} vs {reference:?}");
            // the dense oracle of stiff models (the inverted pencil; `Method::Dense`, which
            // reduces with the Cholesky factor of M, is off by up to 5 % at +-10 % designs)
            let oracle = hz(&paquad::modal::dense::lowest_by_inversion(&sys.k, &sys.m, 6, 0.0).unwrap());
            assert!(max_rel(&values, &oracle) <= 1e-10, "{pose:?}: {values:?} vs oracle {oracle:?}");
            assert!(max_rel(&shapes, &oracle) <= 1e-10, "{pose:?}: {shapes:?} vs oracle {oracle:?}");
            // and the inertia of K - mu M between and just above the values found
            let l: Vec<f64> = values.iter().map(|f| (2.0 * std::f64::consts::PI * f).powi(2)).collect();
            // a +-10 % design keeps its lowest eigenvalue above the study's shift (the shifted
            // operator is used, not the unshifted fallback)
            assert!(l[0] > warm.shift, "{pose:?}: lambda_1 {} below the shift {}", l[0], warm.shift);
            let mut si = ShiftInvert::new();
            for i in 1..6 {
                if l[i] - l[i - 1] > 1e-6 * l[i] {
                    assert_eq!(si.count_below(&sys.k, &sys.m, 0.5 * (l[i - 1] + l[i])).unwrap(), i);
                }
            }
            assert_eq!(si.count_below(&sys.k, &sys.m, l[5] * (1.0 + 1e-6)).unwrap(), 6);
            // the vectors of the general route: M-orthonormal eigenpairs
            let e = ShiftInvert::new().eigen_from(&sys.k, &sys.m, 6, true, 6, Some(&warm)).unwrap();
            assert!(max_rel(&hz(&e.values), &reference) <= 1e-10);
            let (orth, res) = pair_errors(&sys, &e.values, e.vectors.as_ref().unwrap());
            assert!(orth < 1e-10 && res < 1e-6, "{pose:?}: X^T M X - I {orth:e}, residual {res:e}");
        }
    }
}

#[test]
fn block_route_agrees_with_the_dense_route_from_good_and_poor_start_blocks() {
    use paquad::mechanism::reduced_system;
    use paquad::modal::lanczos::BlockUse;
    use paquad::modal::WarmStart;
    let mech = Mechanism::default();
    let [pose, other, _] = poses();
    let nominal = reduced_system(&mech, pose).unwrap();
    let n = nominal.k.ncols();
    let good = WarmStart::from_nominal_with_block(&nominal.k, &nominal.m, 6, 6, 8).unwrap();
    assert_eq!(good.block.len(), 8 * n);
    // a poor block: another pose's nominal modes (the same topology), and a pseudo-random one
    let o = reduced_system(&mech, other).unwrap();
    assert_eq!(o.k.ncols(), n);
    let from_other = WarmStart::from_nominal_with_block(&o.k, &o.m, 6, 6, 8).unwrap();
    let mut rnd = xorshift(0x2545_f491_4f6c_dd1du64);
    let random = WarmStart {
        vector: (0..n).map(|_| rnd()).collect(),
        block: (0..8 * n).map(|_| rnd()).collect(),
        shift: 0.0,
        gap_shift: 0.0,
        gap_nev: 0,
    };
    let mut si = ShiftInvert::new();
    let mut accepted = 0;
    for d in paquad::workbench::bench::random_designs(&mech, 6, 5, 0.1) {
        let names: Vec<(&str, f64)> =
            paquad::mechanism::params::TABLE3.iter().zip(&d).map(|(q, &v)| (q.name, v)).collect();
        let sys = reduced_system(&mech.with_design(&names).unwrap(), pose).unwrap();
        let reference = reference_hz(&sys, 6, 6);
        let oracle = hz(&paquad::modal::dense::lowest_by_inversion(&sys.k, &sys.m, 6, 0.0).unwrap());
        assert!(max_rel(&reference, &oracle) <= 1e-10);
        for (name, warm) in [("nominal", &good), ("other pose", &from_other), ("random", &random)] {
            for vectors in [false, true] {
                let e = si.eigen_from(&sys.k, &sys.m, 6, vectors, 6, Some(warm)).unwrap();
                let f = hz(&e.values);
                assert!(max_rel(&f, &reference) <= 1e-10, "{name}: {f:?} vs {reference:?}");
                assert!(max_rel(&f, &oracle) <= 1e-10, "{name}: {f:?} vs oracle {oracle:?}");
                assert_ne!(si.last_block, BlockUse::NotTried);
                accepted += (si.last_block == BlockUse::Accepted) as usize;
                if vectors {
                    let (orth, res) = pair_errors(&sys, &e.values, e.vectors.as_ref().unwrap());
                    assert!(orth < 1e-10 && res < 1e-6, "{name}: X^T M X - I {orth:e}, residual {res:e}");
                }
            }
        }
        // the nominal block converges on its own (no fallback)
        si.eigen_from(&sys.k, &sys.m, 6, false, 6, Some(&good)).unwrap();
        assert_eq!(si.last_block, BlockUse::Accepted);
    }
    assert!(accepted >= 12, "the block route was accepted {accepted} times of 36");
}

#[test]
fn block_route_finds_every_copy_of_a_double_eigenvalue_and_the_sturm_count_catches_a_miss() {
    use paquad::modal::lanczos::BlockUse;
    use paquad::modal::WarmStart;
    let model = square_cantilever();
    let sys = ReducedSystem::new(&model).unwrap();
    let n = sys.k.ncols();
    let reference = reference_hz(&sys, 4, 0);
    let dense = hz(&paquad::modal::dense::lowest_by_inversion(&sys.k, &sys.m, 4, 0.0).unwrap());
    assert!(max_rel(&reference, &dense) <= 1e-10, "{reference:?} vs dense {dense:?}");
    assert!((reference[1] - reference[0]).abs() <= 1e-12 * reference[0]);
    assert!((reference[3] - reference[2]).abs() <= 1e-12 * reference[2]);
    let mut rnd = xorshift(0x9e37_79b9_7f4a_7c15u64);
    let vector: Vec<f64> = (0..n).map(|_| rnd()).collect();
    // a pseudo-random block of 6 finds both copies of each of the two lowest frequencies
    let random = WarmStart {
        vector: vector.clone(),
        block: (0..6 * n).map(|_| rnd()).collect(),
        shift: 0.0,
        gap_shift: 0.0,
        gap_nev: 0,
    };
    let mut si = ShiftInvert::new();
    let e = si.eigen_from(&sys.k, &sys.m, 4, true, 0, Some(&random)).unwrap();
    assert_eq!(si.last_block, BlockUse::Accepted);
    assert!(max_rel(&hz(&e.values), &reference) <= 1e-10, "{:?} vs {reference:?}", e.values);
    let (orth, res) = pair_errors(&sys, &e.values, e.vectors.as_ref().unwrap());
    assert!(orth < 1e-10 && res < 1e-6, "X^T M X - I {orth:e}, residual {res:e}");
    // a block in the x-y bending DoFs only (u_y, r_z: an invariant subspace of the pencil)
    // converges to x-y bending modes alone; the Sturm count finds the x-z copies it missed
    // and the single-vector route with deflation returns them
    let dof: Vec<usize> = sys.reduction.free.iter().map(|&g| g % 6).collect();
    let planar: Vec<f64> =
        (0..6).flat_map(|_| (0..n).map(|r| r)).map(|r| if dof[r] == 1 || dof[r] == 5 { rnd() } else { 0.0 }).collect();
    let blind = WarmStart { vector, block: planar, shift: 0.0, gap_shift: 0.0, gap_nev: 0 };
    let e = si.eigen_from(&sys.k, &sys.m, 4, false, 0, Some(&blind)).unwrap();
    assert_eq!(si.last_block, BlockUse::Rejected);
    assert!(max_rel(&hz(&e.values), &reference) <= 1e-10, "{:?} vs {reference:?}", e.values);
}

/// The gap shift's acceptance and Lanczos steps over 100 +-10 % designs at each pose (a
/// measurement: `cargo test --release --test mechanism gap_route_statistics -- --ignored
/// --nocapture`), each result checked against the reference solver.
#[test]
#[ignore]
fn gap_route_statistics() {
    use paquad::mechanism::{reduced_system, warm_start};
    use paquad::modal::lanczos::GapUse;
    let mech = Mechanism::default();
    for pose in poses() {
        let warm = warm_start(&mech, pose, 6).unwrap();
        let (mut acc, mut steps_acc, mut steps_all) = (0, 0, 0);
        let mut si = ShiftInvert::new();
        let mut counts = std::collections::BTreeMap::new();
        for d in paquad::workbench::bench::random_designs(&mech, 100, 1, 0.1) {
            let names: Vec<(&str, f64)> =
                paquad::mechanism::params::TABLE3.iter().zip(&d).map(|(q, &v)| (q.name, v)).collect();
            let sys = reduced_system(&mech.with_design(&names).unwrap(), pose).unwrap();
            let v = si.eigen_from(&sys.k, &sys.m, 6, false, 6, Some(&warm)).unwrap().values;
            steps_all += si.last_steps;
            if si.last_gap == GapUse::Accepted {
                acc += 1;
                steps_acc += si.last_steps;
            }
            *counts.entry(si.count_below(&sys.k, &sys.m, warm.gap_shift).unwrap()).or_insert(0) += 1;
            assert!(max_rel(&hz(&v), &reference_hz(&sys, 6, 6)) <= 1e-10);
        }
        eprintln!(
            "{pose:?}: gap route accepted {acc} of 100, {:.2} steps there, {:.2} over all; eigenvalues below the gap shift: {counts:?}",
            steps_acc as f64 / acc.max(1) as f64,
            steps_all as f64 / 100.0
        );
    }
}

/// The true relative residual `|K x - lambda M x| / (lambda |M x|)`, the largest.
fn relative_residual(sys: &ReducedSystem, values: &[f64], x: &faer::Mat<f64>) -> f64 {
    use paquad::modal::lanczos::matvec;
    let n = sys.k.ncols();
    let (mut kx, mut mx) = (vec![0.0; n], vec![0.0; n]);
    (0..x.ncols())
        .map(|c| {
            let xi: Vec<f64> = (0..n).map(|r| x[(r, c)]).collect();
            matvec(&sys.k, &xi, &mut kx);
            matvec(&sys.m, &xi, &mut mx);
            let r: f64 = kx.iter().zip(&mx).map(|(k, m)| (k - values[c] * m).powi(2)).sum::<f64>().sqrt();
            r / (values[c] * mx.iter().map(|v| v * v).sum::<f64>().sqrt())
        })
        .fold(0.0, f64::max)
}

/// The largest M-norm of `x_i - Y Y^T M x_i` over the columns of `x` (M-orthonormal `Y`): how
/// far the modes found lie outside the reference's span (the PaQuad's close pairs make single
/// vectors sensitive, their span is not).
fn outside_span(sys: &ReducedSystem, x: &faer::Mat<f64>, y: &faer::Mat<f64>) -> f64 {
    use paquad::modal::lanczos::matvec;
    let n = sys.k.ncols();
    let col = |a: &faer::Mat<f64>, c: usize| -> Vec<f64> { (0..n).map(|r| a[(r, c)]).collect() };
    let mut mx = vec![0.0; n];
    (0..x.ncols())
        .map(|c| {
            let mut xi = col(x, c);
            matvec(&sys.m, &xi, &mut mx);
            for k in 0..y.ncols() {
                let yk = col(y, k);
                let g: f64 = yk.iter().zip(&mx).map(|(a, b)| a * b).sum();
                xi.iter_mut().zip(&yk).for_each(|(v, w)| *v -= g * w);
            }
            matvec(&sys.m, &xi, &mut mx);
            xi.iter().zip(&mx).map(|(a, b)| a * b).sum::<f64>().max(0.0).sqrt()
        })
        .fold(0.0, f64::max)
}

#[test]
fn gap_shift_route_agrees_with_the_dense_oracle_over_random_designs_and_poses() {
    use paquad::mechanism::{evaluate_with_start, reduced_system, warm_start, EvalOptions};
    use paquad::modal::lanczos::GapUse;
    let mech = Mechanism::default();
    let mut accepted = 0;
    for (p, pose) in poses().into_iter().enumerate() {
        let warm = warm_start(&mech, pose, 6).unwrap();
        // the gap shift lies between the nominal 6th and 7th eigenvalues
        let nominal = reduced_system(&mech, pose).unwrap();
        let l = paquad::modal::dense::lowest_by_inversion(&nominal.k, &nominal.m, 7, 0.0).unwrap();
        assert!(warm.gap_shift > l[5] && warm.gap_shift < l[6], "{} not in ({}, {})", warm.gap_shift, l[5], l[6]);
        assert_eq!(warm.gap_nev, 6);
        let mut si = ShiftInvert::new();
        for d in paquad::workbench::bench::random_designs(&mech, 8, 41 + p as u64, 0.1) {
            let names: Vec<(&str, f64)> =
                paquad::mechanism::params::TABLE3.iter().zip(&d).map(|(q, &v)| (q.name, v)).collect();
            let sys = reduced_system(&mech.with_design(&names).unwrap(), pose).unwrap();
            let oracle = hz(&paquad::modal::dense::lowest_by_inversion(&sys.k, &sys.m, 6, 0.0).unwrap());
            let reference = reference_hz(&sys, 6, 6);
            for shapes in [false, true] {
                // the evaluator's route (the cached plan)
                let opts = EvalOptions { n_modes: 6, want_shapes: shapes, method: Method::ShiftInvert };
                let f = evaluate_with_start(&mech, &names, pose, opts, Some(&warm)).unwrap().frequencies_hz;
                assert!(max_rel(&f, &oracle) <= 1e-10, "{pose:?}: {f:?} vs oracle {oracle:?}");
                assert!(max_rel(&f, &reference) <= 1e-10, "{pose:?}: {f:?} vs {reference:?}");
                // the general route, with its counts
                let e = si.eigen_from(&sys.k, &sys.m, 6, shapes, 6, Some(&warm)).unwrap();
                assert!(max_rel(&hz(&e.values), &oracle) <= 1e-10);
                let below = si.count_below(&sys.k, &sys.m, warm.gap_shift).unwrap();
                // the gap route runs exactly when 6 to 9 eigenvalues lie below the gap shift
                let expect = if (6..=9).contains(&below) { GapUse::Accepted } else { GapUse::Fallback };
                assert_eq!(si.last_gap, expect, "{below} below the gap shift");
                accepted += (si.last_gap == GapUse::Accepted) as usize;
                if let Some(x) = e.vectors.as_ref() {
                    let (orth, _) = pair_errors(&sys, &e.values, x);
                    let res = relative_residual(&sys, &e.values, x);
                    // today's solver's residuals on these designs reach 3e-8 as well
                    let r = ShiftInvert::new().eigen(&sys.k, &sys.m, 6, true, 6).unwrap();
                    let span = outside_span(&sys, x, r.vectors.as_ref().unwrap());
                    assert!(span < 1e-6, "{pose:?}: modes {span:e} outside the reference's span");
                    assert!(orth < 1e-10 && res < 1e-7, "{pose:?}: X^T M X - I {orth:e}, residual {res:e}");
                }
            }
        }
    }
    assert!(accepted >= 24, "the gap route was accepted {accepted} times of 48");
}

#[test]
fn gap_shift_falls_back_when_the_count_is_not_the_wanted_one() {
    use paquad::mechanism::{reduced_system, warm_start};
    use paquad::modal::lanczos::GapUse;
    let mech = Mechanism::default();
    let pose = poses()[0];
    let warm = warm_start(&mech, pose, 6).unwrap();
    // a design far from the nominal one (every parameter +-40 %)
    let d = &paquad::workbench::bench::random_designs(&mech, 1, 3, 0.4)[0];
    let names: Vec<(&str, f64)> = paquad::mechanism::params::TABLE3.iter().zip(d).map(|(q, &v)| (q.name, v)).collect();
    let sys = reduced_system(&mech.with_design(&names).unwrap(), pose).unwrap();
    let all = paquad::modal::dense::lowest_by_inversion(&sys.k, &sys.m, 12, 0.0).unwrap();
    let oracle = hz(&all[..6]);
    let mut si = ShiftInvert::new();
    // gap shifts below the sample's 6th eigenvalue (5 below), above its 10th (10 below), and
    // between its 7th and 8th (7 below: accepted, all 7 converge, the lowest 6 returned)
    let cases = [(0.5 * (all[4] + all[5]), GapUse::Fallback), (0.5 * (all[9] + all[10]), GapUse::Fallback)];
    let cases = cases.into_iter().chain([(0.5 * (all[6] + all[7]), GapUse::Accepted)]);
    for (gap_shift, expect) in cases {
        let w = paquad::modal::WarmStart { gap_shift, ..warm.clone() };
        for vectors in [false, true] {
            let e = si.eigen_from(&sys.k, &sys.m, 6, vectors, 6, Some(&w)).unwrap();
            assert_eq!(si.last_gap, expect, "gap shift {gap_shift}");
            assert!(max_rel(&hz(&e.values), &oracle) <= 1e-10, "{:?} vs oracle {oracle:?}", hz(&e.values));
            assert_eq!(e.values.len(), 6);
        }
    }
    // the study's own gap shift on that design: whatever it counts, the oracle's values
    let e = si.eigen_from(&sys.k, &sys.m, 6, false, 6, Some(&warm)).unwrap();
    assert!(max_rel(&hz(&e.values), &oracle) <= 1e-10);
}

/// An eigenvalue right next to the gap shift (the count is the wanted one and every pivot
/// passes the guard): the rounding of the gap operator would cost the lowest eigenvalues
/// about `eps max|theta| / (theta^2 lambda)` relative (1e-9 here, above `GAP_ROUNDING`), so the
/// route falls back to the positive definite shift and keeps the oracle's values (1.2e-11
/// off it, as the positive definite shift alone; 9.6e-12 mid-gap). Without that test, the gap
/// route returned them 5.3e-10 (values only) and 3.9e-10 (with vectors) off at 1e-6 above
/// lambda_10.
#[test]
fn gap_shift_next_to_an_eigenvalue_falls_back_and_keeps_the_accuracy() {
    use paquad::mechanism::reduced_system;
    use paquad::modal::lanczos::GapUse;
    use paquad::modal::WarmStart;
    let sys = reduced_system(&Mechanism::default(), poses()[0]).unwrap();
    let l = paquad::modal::dense::lowest_by_inversion(&sys.k, &sys.m, 11, 0.0).unwrap();
    // the nominal PaQuad's lambda_10 and lambda_11 are 0.2 % apart: 10 pairs below the shift
    assert!(l[10] > 1.0015 * l[9], "{l:?}");
    let warm = WarmStart::from_nominal(&sys.k, &sys.m, 10, 0).unwrap();
    let mut si = ShiftInvert::new();
    // 1e-6 above lambda_10 (relative): falls back; 1e-3 (mid-gap, an estimated 1.2e-12): kept
    for (above, expect) in [(1e-6, GapUse::Fallback), (1e-3, GapUse::Accepted)] {
        let w = WarmStart { gap_shift: l[9] * (1.0 + above), gap_nev: 10, ..warm.clone() };
        for vectors in [false, true] {
            let e = si.eigen_from(&sys.k, &sys.m, 10, vectors, 0, Some(&w)).unwrap();
            assert_eq!(si.last_gap, expect, "{above} above lambda_10, vectors {vectors}");
            let err = max_rel(&e.values, &l[..10]);
            assert!(err <= 1e-10, "{above} above lambda_10, vectors {vectors}: {err:e}");
        }
    }
}

#[test]
fn gap_shift_finds_both_copies_of_a_double_eigenvalue_at_the_gap() {
    use paquad::modal::lanczos::GapUse;
    use paquad::modal::WarmStart;
    let model = square_cantilever();
    let sys = ReducedSystem::new(&model).unwrap();
    let l = paquad::modal::dense::lowest_by_inversion(&sys.k, &sys.m, 6, 0.0).unwrap();
    assert!((l[3] - l[2]).abs() <= 1e-12 * l[2] && l[4] > 1.01 * l[3], "{l:?}");
    // the study's warm start from this model itself: no gap shift inside a double eigenvalue
    let own = WarmStart::from_nominal(&sys.k, &sys.m, 3, 0).unwrap();
    assert_eq!(own.gap_shift, 0.0);
    let mut si = ShiftInvert::new();
    // 3 wanted, the 3rd and 4th equal, the gap shift above both: 4 below it, both copies
    // are needed; and 4 wanted with the gap shift between the double pair and the 5th
    for (nev, gap_shift) in [(3, 0.5 * (l[3] + l[4])), (4, 0.5 * (l[3] + l[4]))] {
        let w = WarmStart::from_nominal(&sys.k, &sys.m, nev, 0).unwrap();
        let w = WarmStart { gap_shift, gap_nev: nev, ..w };
        for vectors in [false, true] {
            let e = si.eigen_from(&sys.k, &sys.m, nev, vectors, 0, Some(&w)).unwrap();
            assert_ne!(si.last_gap, GapUse::NotTried);
            assert!(max_rel(&e.values, &l[..nev]) <= 1e-10, "{:?} vs oracle {:?}", e.values, &l[..nev]);
            if let Some(x) = e.vectors.as_ref() {
                let (orth, _) = pair_errors(&sys, &e.values, x);
                // against the span of both copies (any vector of a double eigenspace is a mode)
                let r = ShiftInvert::new().eigen(&sys.k, &sys.m, 4, true, 0).unwrap();
                assert!(orth < 1e-10 && relative_residual(&sys, &e.values, x) < 1e-7);
                assert!(outside_span(&sys, x, r.vectors.as_ref().unwrap()) < 1e-6);
            }
        }
    }
}

#[test]
fn gap_shift_results_do_not_depend_on_history_or_thread() {
    let mech = Mechanism::default();
    let warm = paquad::mechanism::warm_start(&mech, poses()[1], 6).unwrap();
    assert_history_and_thread_independent(&mech, &warm, 9);
}

/// Four +-10 % designs (seed `seed`) at pose II with `warm`, evaluated forward, backward after
/// another topology, and on a fresh thread in a third order: bit-identical frequencies.
fn assert_history_and_thread_independent(mech: &Mechanism, warm: &paquad::modal::WarmStart, seed: u64) {
    use paquad::mechanism::{evaluate_with_start, EvalOptions};
    let pose = poses()[1];
    let designs: Vec<Vec<(&str, f64)>> = paquad::workbench::bench::random_designs(mech, 4, seed, 0.1)
        .iter()
        .map(|d| paquad::mechanism::params::TABLE3.iter().zip(d).map(|(q, &v)| (q.name, v)).collect())
        .collect();
    let opts = EvalOptions { n_modes: 6, want_shapes: false, method: Method::Auto };
    let run = |order: &[usize]| -> Vec<Vec<u64>> {
        order
            .iter()
            .map(|&i| {
                let f = evaluate_with_start(mech, &designs[i], pose, opts, Some(warm)).unwrap().frequencies_hz;
                f.iter().map(|v| v.to_bits()).collect()
            })
            .collect()
    };
    let forward = run(&[0, 1, 2, 3]);
    let _ = evaluate(mech, &[("h_ip2", 0.38)], poses()[2], 6).unwrap(); // another topology between
    let backward = run(&[3, 2, 1, 0]);
    let fresh = std::thread::scope(|s| s.spawn(|| run(&[2, 0, 3, 1])).join().unwrap());
    for i in 0..4 {
        assert_eq!(forward[i], backward[3 - i], "design {i} depends on the evaluation order");
    }
    assert_eq!((&fresh[1], &fresh[3], &fresh[0], &fresh[2]), (&forward[0], &forward[1], &forward[2], &forward[3]));
}

/// A 20-element cantilever of square section, fixed at node 0: every bending frequency is
/// double (y and z).
fn square_cantilever() -> paquad::fe::FrameModel {
    use paquad::fe::{Beam, FrameModel, Material, Node, Section};
    let mut model = FrameModel {
        materials: vec![Material { name: "s".into(), e: 2.1e11, g: 8.1e10, rho: 7800.0 }],
        sections: vec![Section::solid_rectangle("sq", 0.04, 0.04)],
        ..Default::default()
    };
    for i in 0..=20 {
        model.nodes.push(Node { id: i, xyz: [0.1 * i as f64, 0.0, 0.0], frame: None });
    }
    for i in 0..20 {
        model.beams.push(Beam { id: i, nodes: [i, i + 1], section: 0, material: 0, vecxz: [0.0, 0.0, 1.0] });
    }
    model.fixed.extend((0..6).map(|d| (0, d)));
    model
}

/// Pseudo-random numbers in [-0.5, 0.5) from a xorshift64 stream started at `seed`.
fn xorshift(mut s: u64) -> impl FnMut() -> f64 {
    move || {
        s ^= s << 13;
        s ^= s >> 7;
        s ^= s << 17;
        (s >> 11) as f64 / (1u64 << 53) as f64 - 0.5
    }
}

/// The small-block route (`modal::block`, b = 2, 3 or 4 columns, each a fixed sum of the
/// nominal design's modes): on the gap route and on the positive definite shift, with and
/// without vectors, through the general solver and the evaluator's cached plan (multi-RHS
/// solves), the frequencies agree with the dense oracle, with today's single-vector solver and
/// with the cold start to 1e-10 relative; the vectors are M-orthonormal eigenvectors.
#[test]
fn small_block_route_agrees_with_the_oracle_and_the_single_vector_solver_over_designs_and_poses() {
    use paquad::mechanism::{reduced_system, warm_start};
    use paquad::modal::evaluator::Evaluator;
    use paquad::modal::lanczos::{BlockUse, GapUse};
    use paquad::modal::{ModalOptions, WarmStart};
    let mech = Mechanism::default();
    let (mut runs, mut accepted, mut gap_accepted) = (0, 0, 0);
    let mut si = ShiftInvert::new();
    let mut ev = Evaluator::new();
    for (p, pose) in poses().into_iter().enumerate() {
        let nominal = reduced_system(&mech, pose).unwrap();
        let n = nominal.n();
        // the study's default start has no block (the block route is opt-in)
        assert!(warm_start(&mech, pose, 6).unwrap().block.is_empty());
        let single = WarmStart::from_nominal_with_block(&nominal.k, &nominal.m, 6, 6, 0).unwrap();
        assert!(single.block.is_empty());
        for b in [2, 3, 4] {
            let warm = WarmStart::from_nominal_with_block(&nominal.k, &nominal.m, 6, 6, b).unwrap();
            assert_eq!((warm.block.len(), &warm.vector, warm.gap_shift), (b * n, &single.vector, single.gap_shift));
            let pd = WarmStart { gap_shift: 0.0, ..warm.clone() };
            for d in paquad::workbench::bench::random_designs(&mech, 3, 61 + 7 * p as u64 + b as u64, 0.1) {
                let names: Vec<(&str, f64)> =
                    paquad::mechanism::params::TABLE3.iter().zip(&d).map(|(q, &v)| (q.name, v)).collect();
                let design = mech.with_design(&names).unwrap();
                let sys = reduced_system(&design, pose).unwrap();
                let model = build(&design, pose).unwrap().model;
                let oracle = hz(&paquad::modal::dense::lowest_by_inversion(&sys.k, &sys.m, 6, 0.0).unwrap());
                let reference = reference_hz(&sys, 6, 6);
                let today =
                    hz(&ShiftInvert::new().eigen_from(&sys.k, &sys.m, 6, false, 6, Some(&single)).unwrap().values);
                for (route, w) in [("gap", &warm), ("pd", &pd)] {
                    for shapes in [false, true] {
                        let e = si.eigen_from(&sys.k, &sys.m, 6, shapes, 6, Some(w)).unwrap();
                        let f = hz(&e.values);
                        let what = format!("{pose:?} b {b} {route} shapes {shapes}");
                        assert!(max_rel(&f, &oracle) <= 1e-10, "{what}: {f:?} vs oracle {oracle:?}");
                        assert!(max_rel(&f, &reference) <= 1e-10, "{what}: {f:?} vs {reference:?}");
                        assert!(max_rel(&f, &today) <= 1e-10, "{what}: {f:?} vs single-vector {today:?}");
                        assert_ne!(si.last_block, BlockUse::NotTried, "{what}");
                        runs += 1;
                        accepted += (si.last_block == BlockUse::Accepted) as usize;
                        gap_accepted +=
                            (si.last_block == BlockUse::Accepted && si.last_gap == GapUse::Accepted) as usize;
                        if let Some(x) = e.vectors.as_ref() {
                            let (orth, _) = pair_errors(&sys, &e.values, x);
                            let res = relative_residual(&sys, &e.values, x);
                            let r = ShiftInvert::new().eigen(&sys.k, &sys.m, 6, true, 6).unwrap();
                            let span = outside_span(&sys, x, r.vectors.as_ref().unwrap());
                            assert!(orth < 1e-10 && res < 1e-7, "{what}: X^T M X - I {orth:e}, residual {res:e}");
                            assert!(span < 1e-6, "{what}: modes {span:e} outside the reference's span");
                        }
                        // the evaluator's route: the block solves of the cached factor
                        let opts = ModalOptions {
                            n_modes: 6,
                            want_shapes: shapes,
                            method: Method::ShiftInvert,
                            max_rigid_modes: 6,
                        };
                        let g = ev.solve(&model, &opts, Some(w)).unwrap().frequencies_hz;
                        assert!(max_rel(&g, &oracle) <= 1e-10, "{what} evaluator: {g:?} vs oracle {oracle:?}");
                        assert!(max_rel(&g, &today) <= 1e-10, "{what} evaluator: {g:?} vs {today:?}");
                        assert_ne!(ev.last_block, BlockUse::NotTried);
                    }
                }
            }
        }
    }
    // the block route itself (not its fallback) gave most of these, on both routes
    assert!(accepted * 10 >= runs * 9, "the block route was accepted {accepted} times of {runs}");
    assert!(gap_accepted * 4 >= runs, "the block route on the gap shift: {gap_accepted} of {runs}");
}

/// The small block finds both copies of the square cantilever's double eigenvalues directly,
/// with the shift below the spectrum (confirmed by the Sturm count) and with the gap shift
/// between a double pair and the next eigenvalue (4 below it: both copies are needed).
#[test]
fn small_block_finds_both_copies_of_double_eigenvalues() {
    use paquad::modal::lanczos::{BlockUse, GapUse};
    use paquad::modal::WarmStart;
    let sys = ReducedSystem::new(&square_cantilever()).unwrap();
    let l = paquad::modal::dense::lowest_by_inversion(&sys.k, &sys.m, 6, 0.0).unwrap();
    assert!((l[1] - l[0]).abs() <= 1e-12 * l[0] && (l[3] - l[2]).abs() <= 1e-12 * l[2] && l[4] > 1.01 * l[3]);
    let mut si = ShiftInvert::new();
    for b in [2, 3] {
        // from the model's own modes (as a study would) and from a pseudo-random block
        let own = WarmStart::from_nominal_with_block(&sys.k, &sys.m, 4, 0, b).unwrap();
        let mut rnd = xorshift(0x5851_f42d_4c95_7f2du64 + b as u64);
        let random = WarmStart { block: (0..b * sys.n()).map(|_| rnd()).collect(), ..own.clone() };
        for (name, w) in [("own", &own), ("random", &random)] {
            for gap_shift in [0.0, 0.5 * (l[3] + l[4])] {
                let w = WarmStart { gap_shift, gap_nev: 4, ..w.clone() };
                for vectors in [false, true] {
                    let e = si.eigen_from(&sys.k, &sys.m, 4, vectors, 0, Some(&w)).unwrap();
                    let what = format!("b {b} {name} gap shift {gap_shift}");
                    assert_eq!(si.last_block, BlockUse::Accepted, "{what}");
                    let route = if gap_shift > 0.0 { GapUse::Accepted } else { GapUse::NotTried };
                    assert_eq!(si.last_gap, route, "{what}");
                    assert!(max_rel(&e.values, &l[..4]) <= 1e-10, "{what}: {:?} vs oracle {:?}", e.values, &l[..4]);
                    if let Some(x) = e.vectors.as_ref() {
                        let (orth, _) = pair_errors(&sys, &e.values, x);
                        let r = ShiftInvert::new().eigen(&sys.k, &sys.m, 4, true, 0).unwrap();
                        // the residual test is on the shift-inverted operator: near the gap
                        // shift the pencil's relative residual is looser (2.4e-7 for b = 3)
                        let res = relative_residual(&sys, &e.values, x);
                        assert!(orth < 1e-10 && res < 1e-6, "{what}: X^T M X - I {orth:e}, residual {res:e}");
                        assert!(outside_span(&sys, x, r.vectors.as_ref().unwrap()) < 1e-6, "{what}");
                    }
                }
            }
        }
    }
}

/// Every fallback of the small-block route returns the oracle's values: a start block in an
/// invariant subspace (x-y bending only) converges to the wrong modes with the shift below the
/// spectrum (the Sturm count rejects it, the single-vector route with deflation runs) and never
/// reaches the gap shift's count (the single-vector gap route runs); a block of two equal
/// columns is rank deficient (the single-vector route runs at once).
#[test]
fn small_block_falls_back_when_it_fails() {
    use paquad::modal::lanczos::{BlockUse, GapUse};
    use paquad::modal::WarmStart;
    let sys = ReducedSystem::new(&square_cantilever()).unwrap();
    let n = sys.n();
    let l = paquad::modal::dense::lowest_by_inversion(&sys.k, &sys.m, 6, 0.0).unwrap();
    let own = WarmStart::from_nominal_with_block(&sys.k, &sys.m, 4, 0, 0).unwrap();
    let dof: Vec<usize> = sys.reduction.free.iter().map(|&g| g % 6).collect();
    let mut rnd = xorshift(0x2545_f491_4f6c_dd1du64);
    let planar: Vec<f64> =
        (0..3).flat_map(|_| 0..n).map(|r| if dof[r] == 1 || dof[r] == 5 { rnd() } else { 0.0 }).collect();
    let col: Vec<f64> = (0..n).map(|_| rnd()).collect();
    let twice: Vec<f64> = col.iter().chain(&col).copied().collect();
    let gap_shift = 0.5 * (l[3] + l[4]);
    let cases = [
        (planar.clone(), 0.0, BlockUse::Rejected, GapUse::NotTried),
        (planar, gap_shift, BlockUse::Unconverged, GapUse::Accepted),
        (twice.clone(), 0.0, BlockUse::Unconverged, GapUse::NotTried),
        (twice, gap_shift, BlockUse::Unconverged, GapUse::Accepted),
    ];
    let mut si = ShiftInvert::new();
    for (block, gap_shift, block_use, gap_use) in cases {
        let w = WarmStart { block, gap_shift, gap_nev: 4, ..own.clone() };
        for vectors in [false, true] {
            let e = si.eigen_from(&sys.k, &sys.m, 4, vectors, 0, Some(&w)).unwrap();
            assert_eq!((si.last_block, si.last_gap), (block_use, gap_use), "gap shift {gap_shift}");
            assert!(max_rel(&e.values, &l[..4]) <= 1e-10, "{:?} vs oracle {:?}", e.values, &l[..4]);
        }
    }
}

/// The block route's solves per evaluation and how often each route ran, over 100 +-10 %
/// designs at each pose, for b = 2, 3, 4 (a measurement: `cargo test --release --test
/// mechanism block_route_statistics -- --ignored --nocapture`), each result checked against
/// today's single-vector solver.
#[test]
#[ignore]
fn block_route_statistics() {
    use paquad::mechanism::reduced_system;
    use paquad::modal::evaluator::Evaluator;
    use paquad::modal::{ModalOptions, WarmStart};
    let mech = Mechanism::default();
    let opts = ModalOptions { n_modes: 6, want_shapes: false, method: Method::ShiftInvert, max_rigid_modes: 6 };
    for pose in poses() {
        let nominal = reduced_system(&mech, pose).unwrap();
        let designs = paquad::workbench::bench::random_designs(&mech, 100, 1, 0.1);
        let models: Vec<_> = designs
            .iter()
            .map(|d| {
                let names: Vec<(&str, f64)> =
                    paquad::mechanism::params::TABLE3.iter().zip(d).map(|(q, &v)| (q.name, v)).collect();
                build(&mech.with_design(&names).unwrap(), pose).unwrap().model
            })
            .collect();
        let single = WarmStart::from_nominal_with_block(&nominal.k, &nominal.m, 6, 6, 0).unwrap();
        let mut ev = Evaluator::new();
        let today: Vec<Vec<f64>> =
            models.iter().map(|m| ev.solve(m, &opts, Some(&single)).unwrap().frequencies_hz).collect();
        for b in [0, 2, 3, 4] {
            let warm = WarmStart::from_nominal_with_block(&nominal.k, &nominal.m, 6, 6, b).unwrap();
            let (mut solves, mut counts) = (0, std::collections::BTreeMap::new());
            for (m, t) in models.iter().zip(&today) {
                let f = ev.solve(m, &opts, Some(&warm)).unwrap().frequencies_hz;
                assert!(max_rel(&f, t) <= 1e-10, "b {b}: {f:?} vs {t:?}");
                solves += ev.last_steps;
                *counts.entry(format!("{:?}/{:?}", ev.last_gap, ev.last_block)).or_insert(0) += 1;
            }
            eprintln!("{pose:?} b {b}: {:.2} solves per evaluation; gap/block: {counts:?}", solves as f64 / 100.0);
        }
    }
}

/// The block route's results are bit-identical whatever the evaluation order, what was
/// evaluated before (another topology) or the thread.
#[test]
fn small_block_results_do_not_depend_on_history_or_thread() {
    let mech = Mechanism::default();
    let nominal = paquad::mechanism::reduced_system(&mech, poses()[1]).unwrap();
    let warm = paquad::modal::WarmStart::from_nominal_with_block(&nominal.k, &nominal.m, 6, 6, 2).unwrap();
    assert_history_and_thread_independent(&mech, &warm, 19);
}
