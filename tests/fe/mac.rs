//! The MAC and assignment kernels of mode tracking (`paquad::modal::mac`): the Hungarian
//! assignment against brute force, a permutation of mode shapes recovered through the
//! mass-weighted MAC, and the subspace MAC of a rotated degenerate pair.

use faer::sparse::{SparseColMat, Triplet};
use faer::Mat;
use paquad::modal::mac::{assign_max, cross, m_orthonormalize, mac_matrix, mass_times, subspace_mac, without_zeros};
use proptest::prelude::*;

/// Best total weight over all permutations of the columns (rows <= columns).
fn brute_force(w: &[Vec<f64>]) -> f64 {
    fn go(w: &[Vec<f64>], i: usize, used: &mut Vec<bool>) -> f64 {
        if i == w.len() {
            return 0.0;
        }
        let mut best = f64::NEG_INFINITY;
        for j in 0..w[0].len() {
            if !used[j] {
                used[j] = true;
                best = best.max(w[i][j] + go(w, i + 1, used));
                used[j] = false;
            }
        }
        best
    }
    go(w, 0, &mut vec![false; w[0].len()])
}

proptest! {
    #[test]
    fn hungarian_matches_brute_force(n in 1usize..6, extra in 0usize..3, seed in 0u64..u64::MAX) {
        let m = n + extra;
        // weights from a small LCG, with ties (rounded) to exercise tie breaking
        let mut s = seed | 1;
        let mut next = || { s = s.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407); ((s >> 33) % 7) as f64 / 7.0 };
        let w: Vec<Vec<f64>> = (0..n).map(|_| (0..m).map(|_| next()).collect()).collect();
        let a = assign_max(&w);
        prop_assert_eq!(a.len(), n);
        let mut cols = a.clone();
        cols.sort_unstable();
        cols.dedup();
        prop_assert_eq!(cols.len(), n, "columns must be distinct: {:?}", a);
        let total: f64 = a.iter().enumerate().map(|(i, &j)| w[i][j]).sum();
        prop_assert!((total - brute_force(&w)).abs() < 1e-12, "{} vs {}", total, brute_force(&w));
    }
}

/// A random symmetric positive definite sparse mass matrix: a tridiagonal, diagonally dominant.
fn mass(n: usize) -> SparseColMat<usize, f64> {
    let mut t = Vec::new();
    for i in 0..n {
        t.push(Triplet::new(i, i, 2.0 + (i % 3) as f64));
        if i + 1 < n {
            t.push(Triplet::new(i, i + 1, 0.3));
            t.push(Triplet::new(i + 1, i, 0.3));
        }
    }
    SparseColMat::try_new_from_triplets(n, n, &t).unwrap()
}

fn vectors(n: usize, k: usize, seed: u64) -> Mat<f64> {
    let mut s = seed | 1;
    Mat::from_fn(n, k, |_, _| {
        s = s.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        ((s >> 11) as f64 / (1u64 << 53) as f64) - 0.5
    })
}

#[test]
fn a_permutation_of_shapes_is_recovered_and_mac_is_a_squared_cosine() {
    let (n, k) = (30, 8);
    let m = mass(n);
    let mut phi = vectors(n, k, 7);
    let mphi = m_orthonormalize(&m, &mut phi);
    // M-orthonormal: Phi^T M Phi = I
    let g = cross(&phi, &mphi);
    for i in 0..k {
        for j in 0..k {
            assert!((g[(i, j)] - if i == j { 1.0 } else { 0.0 }).abs() < 1e-12, "{i} {j} {}", g[(i, j)]);
        }
    }
    // The sample: the reference shapes permuted, scaled (any sign, any norm) and perturbed.
    let perm = [3usize, 0, 6, 1, 7, 2, 5, 4];
    let noise = vectors(n, k, 99);
    let psi = Mat::from_fn(n, k, |r, c| {
        let scale = if c % 2 == 0 { -2.5 } else { 0.7 };
        scale * (phi[(r, perm[c])] + 0.02 * noise[(r, c)])
    });
    let mpsi = mass_times(&m, &psi);
    let c = cross(&mphi, &psi);
    let na: Vec<f64> = (0..k).map(|i| g[(i, i)]).collect();
    let nb: Vec<f64> = (0..k).map(|j| cross(&psi, &mpsi)[(j, j)]).collect();
    let mac = mac_matrix(&c, &na, &nb);
    for i in 0..k {
        for j in 0..k {
            assert!((0.0..=1.0).contains(&mac[(i, j)]));
        }
    }
    let w: Vec<Vec<f64>> = (0..k).map(|i| (0..k).map(|j| mac[(i, j)]).collect()).collect();
    let a = assign_max(&w);
    for (c_, &p) in perm.iter().enumerate() {
        assert_eq!(a[p], c_, "reference mode {p} is sample mode {c_}");
        assert!(mac[(p, c_)] > 0.99, "{}", mac[(p, c_)]);
    }
    // A shape against itself (any scaling) has MAC exactly 1 up to rounding.
    let same = mac_matrix(&cross(&mphi, &phi), &na, &na);
    assert!((same[(2, 2)] - 1.0).abs() < 1e-12);
}

#[test]
fn a_rotated_degenerate_pair_keeps_a_subspace_mac_of_one() {
    let (n, k) = (20, 2);
    let m = mass(n);
    let mut phi = vectors(n, k, 3);
    let mphi = m_orthonormalize(&m, &mut phi);
    for theta in [0.0f64, 0.3, std::f64::consts::FRAC_PI_4, 1.2] {
        // any basis of the same subspace (rotated and scaled)
        let psi = Mat::from_fn(n, k, |r, c| {
            let (a, b) = (phi[(r, 0)], phi[(r, 1)]);
            if c == 0 {
                3.0 * (theta.cos() * a + theta.sin() * b)
            } else {
                -0.5 * (-theta.sin() * a + theta.cos() * b)
            }
        });
        let mpsi = mass_times(&m, &psi);
        let c = cross(&mphi, &psi);
        let gb = cross(&psi, &mpsi);
        let cab = nalgebra::DMatrix::from_fn(k, k, |i, j| c[(i, j)]);
        let gbm = nalgebra::DMatrix::from_fn(k, k, |i, j| gb[(i, j)]);
        assert!((subspace_mac(&cab, &gbm) - 1.0).abs() < 1e-10, "theta {theta}");
        // the individual MACs are the squared cosines of the rotation
        let mac = mac_matrix(&c, &[1.0, 1.0], &[gb[(0, 0)], gb[(1, 1)]]);
        assert!((mac[(0, 0)] - theta.cos().powi(2)).abs() < 1e-10);
        assert!((mac[(1, 0)] - theta.sin().powi(2)).abs() < 1e-10);
    }
    // A subspace tilted out of the reference's by an angle t has subspace MAC cos^2 t.
    let mut extra = vectors(n, 3, 11);
    let _ = m_orthonormalize(&m, &mut extra);
    let mut all = Mat::from_fn(n, 3, |r, c| if c < 2 { phi[(r, c)] } else { extra[(r, 2)] });
    let mall = m_orthonormalize(&m, &mut all);
    let t = 0.4f64;
    let psi =
        Mat::from_fn(n, 2, |r, c| if c == 0 { t.cos() * all[(r, 0)] + t.sin() * all[(r, 2)] } else { all[(r, 1)] });
    let mpsi = mass_times(&m, &psi);
    let c = cross(&mall, &psi);
    let cab = nalgebra::DMatrix::from_fn(2, 2, |i, j| c[(i, j)]);
    let gb = cross(&psi, &mpsi);
    let gbm = nalgebra::DMatrix::from_fn(2, 2, |i, j| gb[(i, j)]);
    assert!((subspace_mac(&cab, &gbm) - t.cos().powi(2)).abs() < 1e-10);
}

/// The reference mass matrix of a tracked study is stored without its exact zeros: fewer
/// entries, the same product with any block of vectors to the bit.
#[test]
fn a_mass_matrix_without_its_zeros_gives_the_same_products_bit_for_bit() {
    let n = 30;
    let mut t = Vec::new();
    for j in 0..n {
        for i in 0..n {
            if (i as i64 - j as i64).abs() <= 3 {
                // a band with every third off-diagonal entry an exact zero
                let v = if i == j {
                    4.0 + j as f64 * 0.1
                } else if (i + j) % 3 == 0 {
                    0.0
                } else {
                    0.3 / (1 + i + j) as f64
                };
                t.push(Triplet::new(i, j, v));
            }
        }
    }
    let m = SparseColMat::<usize, f64>::try_new_from_triplets(n, n, &t).unwrap();
    let z = without_zeros(&m).unwrap();
    assert!(z.val().len() < m.val().len() && z.val().iter().all(|v| *v != 0.0));
    let v = Mat::from_fn(n, 7, |i, j| ((i * 7 + j * 13) % 11) as f64 - 5.3);
    let (a, b) = (mass_times(&m, &v), mass_times(&z, &v));
    for j in 0..7 {
        for i in 0..n {
            assert_eq!(a[(i, j)].to_bits(), b[(i, j)].to_bits(), "({i}, {j})");
        }
    }
}
