//! The supernodal `L D L^T` on the cached structure (`paquad::modal::ldl::LdlFactor`) on the
//! PaQuad PM's own reduced pencil at three poses: the structure has the nodes' supernodes, the
//! pivots agree with the general up-looking factorization (`Ldl`, a different algorithm: etree
//! per call, exact zeros skipped) for the positive definite operator and the indefinite Sturm
//! matrix, the inertia is the number of eigenvalues below the shift, and the block solve gives
//! each right-hand side bit for bit its single solve.

use faer::sparse::{SparseColMat, Triplet};
use paquad::mechanism::{build, Mechanism, Pose};
use paquad::modal::ldl::{amd, Ldl, LdlFactor, LdlSymbolic, PermutedPencil};
use paquad::modal::{eigen_reduced, Method, ReducedSystem};

/// `K + c M` on K's pattern.
fn combination(k: &SparseColMat<usize, f64>, m: &SparseColMat<usize, f64>, c: f64) -> SparseColMat<usize, f64> {
    let (cp, ri) = (k.symbolic().col_ptr(), k.symbolic().row_idx());
    let mut t = Vec::new();
    for j in 0..k.ncols() {
        for p in cp[j]..cp[j + 1] {
            t.push(Triplet::new(ri[p], j, k.val()[p] + c * m.val()[p]));
        }
    }
    SparseColMat::try_new_from_triplets(k.nrows(), k.ncols(), &t).unwrap()
}

#[test]
fn supernodal_factor_on_the_paquad_pencil() {
    let mech = Mechanism::default();
    for pose in [Pose::new(1.0, 0.0, 0.0, 0.0), Pose::new(0.85, 0.3, -0.2, 1.0)] {
        let sys = ReducedSystem::new(&build(&mech, pose).unwrap().model).unwrap();
        let n = sys.n();
        let perm = amd(sys.k.symbolic());
        let p = PermutedPencil::new(&sys.k, &sys.m, &perm);
        let sym = LdlSymbolic::new(n, &p.cp, &p.ri);
        assert!(sym.n_supernodes() * 4 < n, "{} supernodes for {n} columns", sym.n_supernodes());
        let ev = eigen_reduced(&sys.k, &sys.m, 7, false, Method::ShiftInvert, 6).unwrap().values;
        // the operator K + tau M and the Sturm matrix K - mu M between the 6th and 7th values
        let tau = 1e-3;
        let mu = 0.5 * (ev[5] + ev[6]);
        // (indefinite without pivoting: element growth, so a looser rounding bound; only the
        // signs are used)
        for (c, negatives, tol) in [(tau, 0, 1e-11), (-mu, 6, 1e-9)] {
            let mut f = LdlFactor::default();
            assert!(f.factor(&sym, &p.cp, &p.ri, &p.upper_end, &p.kx, &p.mx, 1.0, c));
            let mut ldl = Ldl::new();
            assert!(ldl.set_perm(&perm));
            assert!(ldl.factor(&combination(&sys.k, &sys.m, c)));
            // rounding relative to the diagonal entry the pivot is left of after cancellation
            let mut worst = 0.0f64;
            for (j, (x, y)) in f.d().iter().zip(ldl.d()).enumerate() {
                let q = p.upper_end[j] - 1;
                assert_eq!(p.ri[q] as usize, j);
                let ajj = (p.kx[q] + c * p.mx[q]).abs();
                worst = worst.max((x - y).abs() / ajj);
            }
            eprintln!("pose {pose:?} c {c:e}: worst pivot difference / |A_jj| {worst:e}");
            assert!(worst <= tol, "worst pivot difference / |A_jj| {worst:e}");
            assert_eq!(f.d().iter().filter(|&&d| d < 0.0).count(), negatives);
        }
        let mut f = LdlFactor::default();
        assert!(f.factor(&sym, &p.cp, &p.ri, &p.upper_end, &p.kx, &p.mx, 1.0, tau));
        f.compact(&sym);
        for nrhs in [6usize, 8] {
            let b: Vec<f64> = (0..n * nrhs).map(|i| (0.37 * i as f64).sin()).collect();
            let mut xb = b.clone();
            f.solve_compact_block(&mut xb, nrhs);
            for k in 0..nrhs {
                let mut x: Vec<f64> = (0..n).map(|i| b[i * nrhs + k]).collect();
                f.solve_compact(&mut x);
                assert!((0..n).all(|i| x[i].to_bits() == xb[i * nrhs + k].to_bits()), "rhs {k} of {nrhs}");
            }
        }
    }
}
