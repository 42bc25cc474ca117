//! The fast evaluation route (`modal::evaluator`: a structure cached per topology, the factor
//! on a precomputed pattern, the Lanczos in the factor's order) against two independent
//! references over random +-10 % designs at several poses: the general sparse route
//! (`modal::solve_general`, the solver as it was) and a dense oracle on the inverted pencil
//! (`modal::dense::lowest_by_inversion`, accurate to ~eps lambda_6 / lambda_1 relative); the
//! mode shapes are eigenvectors (residual) and M-orthonormal; nothing is missed (Sturm count);
//! and the results are bit-identical whatever the evaluator's history.

use paquad::mechanism::params::TABLE3;
use paquad::mechanism::{build, warm_start, Mechanism, Pose};
use paquad::modal::evaluator::Evaluator;
use paquad::modal::lanczos::{matvec, ShiftInvert};
use paquad::modal::{dense, lambda_scale, solve_from, solve_general, Method, ModalOptions, ReducedSystem};
use paquad::workbench::bench::random_designs;

fn poses() -> [Pose; 3] {
    [Pose::new(1.0, 0.0, 0.0, 0.0), Pose::new(0.85, 0.3, -0.2, 1.0), Pose::new(1.1, -0.25, 0.15, -2.0)]
}

fn opts(want_shapes: bool) -> ModalOptions {
    // as mechanism::evaluate asks (zero modes allowed, checked on the frequencies there)
    ModalOptions { n_modes: 6, want_shapes, method: Method::ShiftInvert, max_rigid_modes: 6 }
}

fn models(n: usize, seed: u64) -> Vec<(Pose, paquad::fe::FrameModel)> {
    let mech = Mechanism::default();
    let mut out = Vec::new();
    for (i, d) in random_designs(&mech, n, seed, 0.1).iter().enumerate() {
        let names: Vec<(&str, f64)> = TABLE3.iter().zip(d).map(|(p, &v)| (p.name, v)).collect();
        let m = mech.with_design(&names).unwrap();
        let pose = poses()[i % 3];
        if let Ok(b) = build(&m, pose) {
            out.push((pose, b.model));
        }
    }
    out
}

#[test]
fn fast_route_agrees_with_the_general_route_and_the_dense_oracle() {
    let mech = Mechanism::default();
    let warm: Vec<_> = poses().iter().map(|&p| warm_start(&mech, p, 6).unwrap()).collect();
    let list = models(24, 31);
    assert!(list.len() >= 20);
    let (mut worst_general, mut worst_oracle) = (0.0f64, 0.0f64);
    for (pose, model) in &list {
        let w = &warm[poses().iter().position(|p| p == pose).unwrap()];
        let fast = solve_from(model, &opts(false), Some(w)).unwrap().eigenvalues;
        let general = solve_general(model, &opts(false), Some(w)).unwrap().eigenvalues;
        let cold = solve_from(model, &opts(false), None).unwrap().eigenvalues;
        let sys = ReducedSystem::new(model).unwrap();
        let oracle = dense::lowest_by_inversion(&sys.k, &sys.m, 6, 0.0).unwrap();
        for i in 0..6 {
            let rg = ((fast[i] - general[i]) / general[i]).abs();
            let ro = ((fast[i] - oracle[i]) / oracle[i]).abs();
            worst_general = worst_general.max(rg);
            worst_oracle = worst_oracle.max(ro);
            assert!(rg <= 1e-10, "{pose:?} mode {}: fast {} general {}", i + 1, fast[i], general[i]);
            assert!(ro <= 1e-10, "{pose:?} mode {}: fast {} oracle {}", i + 1, fast[i], oracle[i]);
            assert!(((cold[i] - fast[i]) / fast[i]).abs() <= 1e-10, "cold start {} vs {}", cold[i], fast[i]);
        }
        // Sylvester: exactly six eigenvalues below just above the sixth found
        let mut si = ShiftInvert::new();
        assert_eq!(si.count_below(&sys.k, &sys.m, fast[5] * (1.0 + 1e-6)).unwrap(), 6);
    }
    eprintln!("fast route vs general: {worst_general:.1e}, vs dense oracle: {worst_oracle:.1e} (max relative)");
}

#[test]
fn fast_route_shapes_are_m_orthonormal_eigenvectors() {
    let mut ev = Evaluator::new();
    for (_, model) in models(6, 5) {
        let (eig, reduction) = ev.eigen(&model, &opts(true), None).unwrap();
        let sys = ReducedSystem::new(&model).unwrap();
        let v = eig.vectors.unwrap();
        let n = reduction.n_reduced;
        assert_eq!((v.nrows(), v.ncols()), (n, 6));
        let col = |c: usize| (0..n).map(|r| v[(r, c)]).collect::<Vec<f64>>();
        let scale = lambda_scale(&sys.k, &sys.m);
        for c in 0..6 {
            let x = col(c);
            let (mut kx, mut mx) = (vec![0.0; n], vec![0.0; n]);
            matvec(&sys.k, &x, &mut kx);
            matvec(&sys.m, &x, &mut mx);
            let lam = eig.values[c];
            let res: f64 = kx.iter().zip(&mx).map(|(a, b)| (a - lam * b).powi(2)).sum::<f64>().sqrt();
            let knorm: f64 = kx.iter().map(|a| a * a).sum::<f64>().sqrt();
            // the solver converges on `||Op y - theta y||_M <= 1e-12 theta` for the shift-inverted
            // operator; in K's terms that residual grows by up to lambda_max / lambda (~1e8 here)
            assert!(res <= 1e-6 * knorm, "mode {c}: residual {res:e} of {knorm:e}");
            for d in 0..6 {
                let y = col(d);
                let g: f64 = y.iter().zip(&mx).map(|(a, b)| a * b).sum();
                let expect = if c == d { 1.0 } else { 0.0 };
                assert!((g - expect).abs() <= 1e-9, "M-inner product ({c}, {d}) = {g}");
            }
            assert!(lam > 1e-10 * scale);
        }
        // the expanded shapes of solve_from are T times these
        let full = solve_from(&model, &opts(true), None).unwrap().shapes.unwrap();
        for c in 0..6 {
            let e = reduction.expand(&col(c));
            let s = if e.iter().zip(&full[c]).map(|(a, b)| a * b).sum::<f64>() < 0.0 { -1.0 } else { 1.0 };
            let diff = e.iter().zip(&full[c]).map(|(a, b)| (a - s * b).abs()).fold(0.0, f64::max);
            let big = e.iter().map(|a| a.abs()).fold(0.0, f64::max);
            assert!(diff <= 1e-12 * big, "mode {c}: {diff:e}");
        }
    }
}

#[test]
fn fast_route_results_do_not_depend_on_the_evaluators_history() {
    let list = models(9, 77);
    let run = |ev: &mut Evaluator, i: usize| -> Vec<u64> {
        ev.solve(&list[i].1, &opts(false), None).unwrap().eigenvalues.iter().map(|v| v.to_bits()).collect()
    };
    let mut a = Evaluator::new();
    let forward: Vec<Vec<u64>> = (0..list.len()).map(|i| run(&mut a, i)).collect();
    let mut b = Evaluator::new();
    for i in (0..list.len()).rev() {
        assert_eq!(run(&mut b, i), forward[i], "model {i}, reversed order");
    }
    for (i, f) in forward.iter().enumerate() {
        assert_eq!(&run(&mut Evaluator::new(), i), f, "model {i}, fresh evaluator");
    }
    // two designs at one pose share a topology: the second reuses the plan
    let mut c = Evaluator::new();
    run(&mut c, 0);
    assert_eq!(run(&mut c, 3), forward[3]);
    assert_eq!(c.hits, 1, "the plan is reused within a pose");
}

/// Mode tracking's per-sample path (`mechanism::modes::reduced_modes` without `reference`: the
/// fast route) against its reference path (the general route, which also gives M_r): the same
/// ten frequencies to 1e-10 and the same shapes (mass-weighted MAC 1 to 1e-8, mode by mode; the
/// spectrum here has no pair closer than the tolerance moves them), in the same reduced
/// coordinates.
#[test]
fn tracking_samples_take_the_fast_route_in_the_reference_coordinates() {
    use paquad::mechanism::modes::reduced_modes;
    use paquad::modal::mac::{cross, mac_matrix, mass_times};
    let mech = Mechanism::default();
    let mut checked = 0;
    for (i, d) in random_designs(&mech, 6, 17, 0.1).iter().enumerate() {
        let names: Vec<(&str, f64)> = TABLE3.iter().zip(d).map(|(p, &v)| (p.name, v)).collect();
        let m = mech.with_design(&names).unwrap();
        let pose = poses()[i % 3];
        let general = reduced_modes(&m, pose, 10, None, true).unwrap();
        let fast = reduced_modes(&m, pose, 10, None, false).unwrap();
        assert!(fast.mass.is_none() && fast.families.is_none());
        for (a, b) in general.frequencies_hz.iter().zip(&fast.frequencies_hz) {
            assert!((a - b).abs() <= 1e-10 * a, "design {i}: {a} vs {b}");
        }
        let mass = general.mass.as_ref().unwrap();
        let (mg, mf) = (mass_times(mass, &general.vectors), mass_times(mass, &fast.vectors));
        let norms = |v: &faer::Mat<f64>, mv: &faer::Mat<f64>| {
            (0..v.ncols())
                .map(|c| v.col_as_slice(c).iter().zip(mv.col_as_slice(c)).map(|(a, b)| a * b).sum())
                .collect::<Vec<f64>>()
        };
        let mac = mac_matrix(&cross(&general.vectors, &mf), &norms(&general.vectors, &mg), &norms(&fast.vectors, &mf));
        for k in 0..10 {
            let gap =
                |j: usize| (general.frequencies_hz[j] - general.frequencies_hz[k]).abs() / general.frequencies_hz[k];
            let isolated = (0..10).filter(|&j| j != k).all(|j| gap(j) > 1e-6);
            if isolated {
                checked += 1;
                assert!((mac[(k, k)] - 1.0).abs() < 1e-8, "design {i} mode {k}: MAC {}", mac[(k, k)]);
            }
        }
    }
    assert!(checked >= 40, "only {checked} isolated modes compared");
}
