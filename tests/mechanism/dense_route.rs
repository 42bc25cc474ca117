//! The dense route (`Method::Dense`, through the inverted pencil) is accurate on the PaQuad
//! model, whose `lambda_max / lambda_1` is ~1e8 and more: its lowest eigenvalues agree with the
//! sparse shift-invert route and with the dense oracle of the inverted pencil
//! (`modal::dense::lowest_by_inversion`) to 1e-9 relative over +-10 % designs and three poses,
//! and its vectors are M-orthonormal eigenvectors. (A reduction with the Cholesky factor of M,
//! the route before, was up to 5 % off at some of these designs.)

use paquad::mechanism::params::TABLE3;
use paquad::mechanism::{build, Mechanism, Pose};
use paquad::modal::dense::{lowest_by_inversion, to_dense};
use paquad::modal::{eigen_reduced, Method, ReducedSystem};
use rand::{RngExt, SeedableRng};

#[test]
fn dense_route_agrees_with_the_sparse_route_on_stiff_designs() {
    let mut rng = rand::rngs::StdRng::seed_from_u64(7);
    let poses = [Pose::new(1.0, 0.0, 0.0, 0.0), Pose::new(0.85, 0.3, -0.2, 1.0), Pose::new(1.0, -0.2, 0.1, 3.0)];
    let mut worst = 0.0f64;
    for case in 0..6 {
        let design: Vec<(&str, f64)> =
            TABLE3.iter().map(|p| (p.name, p.mean * (1.0 + 0.1 * rng.random_range(-1.0..1.0)))).collect();
        let mech = Mechanism::default().with_design(&design).unwrap();
        let model = build(&mech, poses[case % 3]).unwrap().model;
        let sys = ReducedSystem::new(&model).unwrap();
        let dense = eigen_reduced(&sys.k, &sys.m, 6, true, Method::Dense, 0).unwrap();
        let sparse = eigen_reduced(&sys.k, &sys.m, 6, false, Method::ShiftInvert, 0).unwrap().values;
        let oracle = lowest_by_inversion(&sys.k, &sys.m, 6, 0.0).unwrap();
        for i in 0..6 {
            let (d, s, o) = (dense.values[i], sparse[i], oracle[i]);
            worst = worst.max(((d - s) / s).abs());
            assert!(((d - s) / s).abs() < 1e-9, "case {case} mode {}: dense {d} sparse {s}", i + 1);
            assert!(((d - o) / o).abs() < 1e-9, "case {case} mode {}: dense {d} oracle {o}", i + 1);
        }
        // M-orthonormal eigenvectors: X^T M X = I and K x = lambda M x
        let (k, m) = (to_dense(&sys.k), to_dense(&sys.m));
        let x = dense.vectors.unwrap();
        let g = x.transpose() * &m * &x;
        for a in 0..6 {
            for b in 0..6 {
                let want = if a == b { 1.0 } else { 0.0 };
                assert!((g[(a, b)] - want).abs() < 1e-8, "case {case}: X^T M X [{a},{b}] = {}", g[(a, b)]);
            }
            let (kx, mx) = (&k * x.col(a), &m * x.col(a));
            let r = (&kx - &mx * dense.values[a]).norm_l2() / (dense.values[a] * mx.norm_l2());
            assert!(r < 1e-6, "case {case} mode {}: relative residual {r:e}", a + 1);
        }
    }
    assert!(worst > 0.0, "the routes are independent computations");
}
