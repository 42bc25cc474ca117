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

/// Max |a - b| over the entries and the largest |b|.
fn max_diff(a: &faer::Mat<f64>, b: &faer::Mat<f64>) -> (f64, f64) {
    let (mut d, mut s) = (0.0f64, 0.0f64);
    for j in 0..b.ncols() {
        for i in 0..b.nrows() {
            d = d.max((a[(i, j)] - b[(i, j)]).abs());
            s = s.max(b[(i, j)].abs());
        }
    }
    (d, s)
}

#[test]
fn fast_reduce_equals_the_general_reduction_entry_by_entry() {
    // K_r, M_r of the fast route (upper triangles of the element blocks, mirrored) against
    // ReducedSystem::new (every entry of every block through T), random designs and poses
    let mut ev = Evaluator::new();
    let mut worst = 0.0f64;
    for (pose, model) in models(18, 77) {
        ev.reduce_stage(&model).unwrap();
        let (k, m) = ev.reduced_dense();
        let sys = ReducedSystem::new(&model).unwrap();
        for (fast, general) in [(&k, dense::to_dense(&sys.k)), (&m, dense::to_dense(&sys.m))] {
            let (d, scale) = max_diff(fast, &general);
            worst = worst.max(d / scale);
            // only the summation order and the block rotation's rounding differ
            assert!(d <= 1e-15 * scale, "{pose:?}: {d:e} of {scale:e}");
            // exactly symmetric (the lower triangle is the upper one)
            assert_eq!(max_diff(fast, &fast.transpose().to_owned()).0, 0.0);
        }
    }
    eprintln!("fast reduce vs ReducedSystem::new: worst {worst:.1e} of the largest entry");
}

#[test]
fn a_changed_topology_never_reuses_a_stale_plan() {
    let base = build(&Mechanism::default(), poses()[1]).unwrap().model;
    // variants with the same numbers of nodes, elements, fixed DoFs and constraints but
    // another pattern of K_r, M_r or T
    let mut variants = Vec::new();
    let mut v = base.clone();
    let free_node = (0..v.nodes.len()).find(|&n| !v.fixed.iter().any(|f| f.0 == n)).unwrap();
    let f0 = v.fixed[0];
    v.fixed[0] = (free_node, (f0.1 + 1) % 6);
    variants.push(("a fixed DoF moved", v));
    // a constraint term's coefficient exactly zero: the entry drops out of T's row
    let c = base.constraints.iter().position(|c| c.terms.len() >= 2).expect("a two-term constraint");
    let mut v = base.clone();
    v.constraints[c].terms[1].coef = 0.0;
    variants.push(("a constraint coefficient zero", v));
    // a spring between other nodes
    let mut v = base.clone();
    let s = v.springs[0].nodes;
    v.springs[0].nodes = [s[0], v.springs[1].nodes[1]];
    variants.push(("a spring reconnected", v));
    // a lumped mass on another node
    let mut v = base.clone();
    v.masses[0].node = free_node;
    variants.push(("a mass moved", v));
    // the same pattern of T with another DoF free: a slave of node 1 and node 2's first
    // rotation, or the reverse (T's rows `[(0, t)]` either way)
    let pair = |slave: usize| {
        let mut m = paquad::fe::FrameModel {
            nodes: (0..3).map(|i| paquad::fe::Node { id: i, xyz: [0.3 * i as f64, 0.0, 0.0], frame: None }).collect(),
            materials: base.materials.clone(),
            sections: base.sections.clone(),
            beams: (0..2)
                .map(|i| paquad::fe::Beam { id: i, nodes: [i, i + 1], section: 0, material: 0, vecxz: [0.0, 0.0, 1.0] })
                .collect(),
            ..Default::default()
        };
        m.fixed = (0..18).filter(|&d| d != 9 && d != 15).map(|d| (d / 6, d % 6)).collect();
        let (s, f) = if slave == 0 { (9, 15) } else { (15, 9) };
        m.fixed.retain(|&(n, d)| 6 * n + d != s && 6 * n + d != f);
        m.constraints.push(paquad::fe::Constraint {
            slave_node: s / 6,
            slave_dof: s % 6,
            terms: std::iter::once(paquad::fe::Term { node: f / 6, dof: f % 6, coef: 0.5 }).collect(),
        });
        m
    };
    let mut ev = Evaluator::new();
    ev.reduce_stage(&pair(0)).unwrap();
    let hits = ev.hits;
    ev.reduce_stage(&pair(1)).unwrap();
    assert_eq!(ev.hits, hits, "another free DoF: the cached plan was reused");
    let mut fresh = Evaluator::new();
    fresh.reduce_stage(&pair(1)).unwrap();
    assert!(ev.reduced_dense() == fresh.reduced_dense());
    ev.reduce_stage(&base).unwrap();
    let (kb, mb) = ev.reduced_dense();
    for (what, model) in &variants {
        let hits = ev.hits;
        ev.reduce_stage(model).unwrap();
        assert_eq!(ev.hits, hits, "{what}: the cached plan was reused");
        let (k, m) = ev.reduced_dense();
        let mut fresh = Evaluator::new();
        fresh.reduce_stage(model).unwrap();
        let (kf, mf) = fresh.reduced_dense();
        assert!(k == kf && m == mf, "{what}: not what a new evaluator gives");
        let sys = ReducedSystem::new(model).unwrap();
        for (fast, general) in [(&k, dense::to_dense(&sys.k)), (&m, dense::to_dense(&sys.m))] {
            let (d, scale) = max_diff(fast, &general);
            assert!(d <= 1e-15 * scale, "{what}: {d:e} of {scale:e}");
        }
        // and back: the base model's plan again, the same matrices bit for bit
        ev.reduce_stage(&base).unwrap();
        let (k, m) = ev.reduced_dense();
        assert!(k == kb && m == mb, "{what}: the base model changed after it");
    }
    // the same model again: a hit
    let hits = ev.hits;
    ev.reduce_stage(&base).unwrap();
    assert_eq!(ev.hits, hits + 1);
}
