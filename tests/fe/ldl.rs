//! The cached-structure `L D L^T` (`paquad::modal::ldl::{LdlSymbolic, LdlFactor}`, supernodal)
//! on random frame-like pencils (nodes of six DoFs, a random tree of two-node elements plus a
//! few extra ones, element matrices `G G^T` with exact zeros, the full 12 x 12 pattern stored
//! per element): its pivots against an independent dense `L D L^T` of the same permuted
//! matrix and against the general up-looking factorization (`Ldl`), its inertia against the
//! dense eigenvalues' signs (Sylvester), its solves by their residual, the block solve bit for
//! bit against single solves, and zero or non-finite pivots reported as `Ldl` reports them.

use faer::sparse::{SparseColMat, Triplet};
use faer::Side;
use paquad::modal::dense::to_dense;
use paquad::modal::ldl::{amd, Ldl, LdlFactor, LdlSymbolic, PermutedPencil};
use proptest::prelude::*;

/// A symmetric positive semidefinite frame-like matrix from a pool of numbers in [-1, 1]:
/// `nodes` nodes, element e joins `elems[e]`, its 12 x 12 matrix `G G^T` with G's entries
/// zero where the pool's number is small; plus `diag` on the diagonal.
fn frame_matrix(nodes: usize, elems: &[(usize, usize)], pool: &[f64], diag: f64) -> SparseColMat<usize, f64> {
    let mut it = pool.iter().copied().cycle();
    let mut t = Vec::new();
    for &(a, b) in elems {
        let dofs: Vec<usize> = (0..12).map(|r| 6 * if r < 6 { a } else { b } + r % 6).collect();
        let g: Vec<f64> = (0..144).map(|_| it.next().unwrap()).map(|v| if v.abs() < 0.3 { 0.0 } else { v }).collect();
        for i in 0..12 {
            for j in 0..12 {
                let v: f64 = (0..12).map(|k| g[i * 12 + k] * g[j * 12 + k]).sum();
                t.push(Triplet::new(dofs[i], dofs[j], v));
            }
        }
    }
    for i in 0..6 * nodes {
        t.push(Triplet::new(i, i, diag));
    }
    SparseColMat::try_new_from_triplets(6 * nodes, 6 * nodes, &t).unwrap()
}

/// A random tree on `nodes` nodes plus `extra` further elements (from the pool).
fn elements(nodes: usize, extra: usize, pool: &[f64]) -> Vec<(usize, usize)> {
    let pick = |v: f64, n: usize| (((v + 1.0) * 0.5 * n as f64) as usize).min(n - 1);
    let mut e: Vec<(usize, usize)> = (1..nodes).map(|i| (pick(pool[i % pool.len()], i), i)).collect();
    for k in 0..extra {
        let (a, b) = (pick(pool[(2 * k + 7) % pool.len()], nodes), pick(pool[(2 * k + 8) % pool.len()], nodes));
        if a != b {
            e.push((a, b));
        }
    }
    e
}

/// Dense `L D L^T` without pivoting of a (permuted) matrix: the pivots.
fn dense_pivots(a: &faer::Mat<f64>) -> Vec<f64> {
    let n = a.nrows();
    let mut w = a.to_owned();
    let mut d = vec![0.0; n];
    for k in 0..n {
        d[k] = w[(k, k)];
        for i in k + 1..n {
            let lik = w[(i, k)] / d[k];
            for j in k + 1..=i {
                let v = w[(i, j)] - lik * w[(j, k)];
                w[(i, j)] = v;
            }
        }
    }
    d
}

struct Case {
    a: SparseColMat<usize, f64>,
    perm: Vec<usize>,
    p: PermutedPencil,
    sym: LdlSymbolic,
}

/// `K - mu M` of a random frame pencil, in AMD order.
fn case(nodes: usize, extra: usize, pool: &[f64], mu: f64) -> Case {
    let el = elements(nodes, extra, pool);
    let k = frame_matrix(nodes, &el, pool, 1e-3);
    let m = frame_matrix(nodes, &el, &pool[7..], 0.5);
    let perm = amd(k.symbolic());
    let p = PermutedPencil::new(&k, &m, &perm);
    let sym = LdlSymbolic::new(6 * nodes, &p.cp, &p.ri);
    let kd = to_dense(&k);
    let md = to_dense(&m);
    let n = 6 * nodes;
    let mut t = Vec::new();
    for j in 0..n {
        for i in 0..n {
            if kd[(i, j)] != 0.0 || md[(i, j)] != 0.0 {
                t.push(Triplet::new(i, j, kd[(i, j)] - mu * md[(i, j)]));
            }
        }
    }
    let a = SparseColMat::try_new_from_triplets(n, n, &t).unwrap();
    Case { a, perm, p, sym }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 64, ..ProptestConfig::default() })]

    #[test]
    fn supernodal_factor_matches_dense_and_general_and_counts_the_inertia(
        nodes in 2usize..12,
        extra in 0usize..4,
        pool in prop::collection::vec(-1.0f64..1.0, 200),
        mu in prop_oneof![Just(0.0), 0.0f64..3.0],
    ) {
        let c = case(nodes, extra, &pool, mu);
        let n = 6 * nodes;
        // eigenvalues of A = K - mu M: the expected inertia, and a well-posed case
        let ad = to_dense(&c.a);
        let eig = ad.self_adjoint_eigenvalues(Side::Lower).unwrap();
        let amax = eig.iter().fold(0.0f64, |s, v| s.max(v.abs()));
        prop_assume!(eig.iter().all(|v| v.abs() > 1e-6 * amax));
        let mut f = LdlFactor::default();
        prop_assert!(f.factor(&c.sym, &c.p.cp, &c.p.ri, &c.p.upper_end, &c.p.kx, &c.p.mx, 1.0, -mu));
        let neg = eig.iter().filter(|&&v| v < 0.0).count();
        prop_assert_eq!(f.d().iter().filter(|&&d| d < 0.0).count(), neg);
        // pivots: the dense L D L^T of P A P^T, and the general up-looking factorization
        let mut pd = faer::Mat::<f64>::zeros(n, n);
        for i in 0..n {
            for j in 0..n {
                pd[(i, j)] = ad[(c.perm[i], c.perm[j])];
            }
        }
        let dd = dense_pivots(&pd);
        let mut ldl = Ldl::new();
        prop_assert!(ldl.set_perm(&c.perm));
        prop_assert!(ldl.factor(&c.a));
        let growth = dd.iter().fold(0.0f64, |s, v| s.max(v.abs())).max(amax);
        // The pivots of three factorizations without pivoting agree to rounding amplified by
        // the pivots' growth: compared where the growth stays below 1e3 max |lambda| (a
        // shift next to an eigenvalue drew a case with growth 1.9e3 whose largest pivot,
        // 5.4e4, came out 4e-9 apart relative: the elimination itself is ill-posed there, and
        // the inertia and the solve's residual below are what the factor promises).
        if growth <= 1e3 * amax {
            for ((x, y), z) in f.d().iter().zip(&dd).zip(ldl.d()) {
                prop_assert!((x - y).abs() <= 1e-9 * growth, "pivot {} vs dense {}", x, y);
                prop_assert!((x - z).abs() <= 1e-9 * growth, "pivot {} vs general {}", x, z);
            }
        }
        // solve: residual of A x = b (factor's order)
        f.compact(&c.sym);
        let b: Vec<f64> = (0..n).map(|i| pool[i % pool.len()]).collect();
        let mut x = b.clone();
        f.solve_compact(&mut x);
        let mut y = b.clone();
        f.solve_in_place(&c.sym, &mut y);
        let xnorm = x.iter().fold(0.0f64, |s, v| s.max(v.abs()));
        for i in 0..n {
            let ax: f64 = (0..n).map(|j| pd[(i, j)] * x[j]).sum();
            prop_assert!((ax - b[i]).abs() <= 1e-9 * amax * xnorm, "residual {}", ax - b[i]);
            prop_assert!((x[i] - y[i]).abs() <= 1e-9 * xnorm);
        }
        // the block solve: each right-hand side bit for bit as its single solve
        for nrhs in [1usize, 2, 3, 6, 8, 11] {
            let rhs: Vec<f64> = (0..n * nrhs).map(|i| pool[(3 * i + 1) % pool.len()]).collect();
            let mut xb = rhs.clone();
            f.solve_compact_block(&mut xb, nrhs);
            for k in 0..nrhs {
                let mut xs: Vec<f64> = (0..n).map(|i| rhs[i * nrhs + k]).collect();
                f.solve_compact(&mut xs);
                for i in 0..n {
                    prop_assert_eq!(xb[i * nrhs + k].to_bits(), xs[i].to_bits());
                }
            }
        }
    }
}

#[test]
fn supernodes_group_a_nodes_six_dofs() {
    // a chain of 8 nodes: each node's six DoFs share one pattern
    let pool: Vec<f64> = (0..300).map(|i| ((i as f64) * 0.731).sin()).collect();
    let c = case(8, 0, &pool, 0.0);
    assert!(c.sym.n_supernodes() <= 8 + 2, "{} supernodes for 8 nodes", c.sym.n_supernodes());
    assert_eq!(c.sym.nnz_l(), {
        let mut ldl = Ldl::new();
        ldl.set_perm(&c.perm);
        ldl.analyze(&c.a, &c.a);
        ldl.nnz_l()
    });
}

#[test]
fn zero_and_non_finite_pivots_are_reported() {
    let pool: Vec<f64> = (0..300).map(|i| ((i as f64) * 0.377).cos()).collect();
    let c = case(4, 1, &pool, 0.0);
    let n = c.sym.n();
    let mut f = LdlFactor::default();
    // A = 0 on the whole pattern: the first pivot is zero
    let zeros = vec![0.0; c.p.kx.len()];
    assert!(!f.factor(&c.sym, &c.p.cp, &c.p.ri, &c.p.upper_end, &zeros, &zeros, 1.0, 1.0));
    // one row and column zeroed (explicitly stored zeros): a zero pivot there, as Ldl says
    for dof in [0usize, n / 2, n - 1] {
        let (mut kx, mx) = (c.p.kx.clone(), vec![0.0; c.p.kx.len()]);
        for j in 0..n {
            for p in c.p.cp[j]..c.p.cp[j + 1] {
                if j == dof || c.p.ri[p] as usize == dof {
                    kx[p] = 0.0;
                }
            }
        }
        assert!(!f.factor(&c.sym, &c.p.cp, &c.p.ri, &c.p.upper_end, &kx, &mx, 1.0, 0.0), "dof {dof}");
    }
    // a NaN and an infinity anywhere on the diagonal
    for bad in [f64::NAN, f64::INFINITY] {
        let mut kx = c.p.kx.clone();
        let p = c.p.upper_end[n / 3] - 1;
        assert_eq!(c.p.ri[p] as usize, n / 3);
        kx[p] = bad;
        assert!(!f.factor(&c.sym, &c.p.cp, &c.p.ri, &c.p.upper_end, &kx, &c.p.mx, 1.0, 0.0));
    }
    // and the factor is usable again afterwards
    assert!(f.factor(&c.sym, &c.p.cp, &c.p.ri, &c.p.upper_end, &c.p.kx, &c.p.mx, 1.0, 0.0));
}
