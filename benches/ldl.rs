//! Criterion benchmarks of the cached-structure `L D L^T` ([`paquad::modal::ldl`]) on the
//! PaQuad PM's reduced pencil at pose I (the structure the fast route factors: AMD order, the
//! union pattern of `K_r` and `M_r` with its exact zeros): one numeric factorization of the
//! positive definite operator `K + tau M` and of the indefinite Sturm matrix `K - mu M`, the
//! copy without zeros, one solve, and the block solve for 1, 6 and 8 right-hand sides.
//!
//! Run: `cargo bench --bench ldl`.

use criterion::{criterion_group, criterion_main, Criterion};
use paquad::mechanism::{build, Mechanism, Pose};
use paquad::modal::ldl::{amd, LdlFactor, LdlSymbolic, PermutedPencil};
use paquad::modal::ReducedSystem;
use std::hint::black_box;

fn ldl(c: &mut Criterion) {
    let built = build(&Mechanism::default(), Pose::new(1.0, 0.0, 0.0, 0.0)).unwrap();
    let sys = ReducedSystem::new(&built.model).unwrap();
    let perm = amd(sys.k.symbolic());
    let p = PermutedPencil::new(&sys.k, &sys.m, &perm);
    let n = sys.n();
    let sym = LdlSymbolic::new(n, &p.cp, &p.ri);
    let (nnz_a, nnz_l) = (p.ri.len(), sym.nnz_l());
    let mut f = LdlFactor::default();
    // the operator's shift as the evaluator chooses it for 6 allowed zero modes, and a Sturm
    // shift between the 6th and 7th eigenvalue (about 2e5 rad^2/s^2 at pose I)
    let tau = 1e-8 * (0..n).map(|c| sys.k.val()[diag(&sys.k, c)] / sys.m.val()[diag(&sys.m, c)]).fold(0.0, f64::max);
    let mu = 4.0e5;
    let mut g = c.benchmark_group(format!("ldl (n {n}, nnz(A) {nnz_a}, nnz(L) {nnz_l})"));
    g.bench_function("factor K + tau M", |b| {
        b.iter(|| assert!(f.factor(&sym, &p.cp, &p.ri, &p.upper_end, black_box(&p.kx), &p.mx, 1.0, tau)))
    });
    g.bench_function("factor K - mu M (Sturm)", |b| {
        b.iter(|| assert!(f.factor(&sym, &p.cp, &p.ri, &p.upper_end, black_box(&p.kx), &p.mx, 1.0, -mu)))
    });
    assert!(f.factor(&sym, &p.cp, &p.ri, &p.upper_end, &p.kx, &p.mx, 1.0, tau));
    g.bench_function("compact", |b| b.iter(|| f.compact(black_box(&sym))));
    f.compact(&sym);
    let mut x: Vec<f64> = (0..n).map(|i| (i as f64).sin()).collect();
    g.bench_function("solve_compact", |b| b.iter(|| f.solve_compact(black_box(&mut x))));
    for nrhs in [1usize, 6, 8] {
        let mut xb: Vec<f64> = (0..n * nrhs).map(|i| (i as f64 * 0.7).sin()).collect();
        g.bench_function(format!("solve_compact_block nrhs {nrhs}"), |b| {
            b.iter(|| f.solve_compact_block(black_box(&mut xb), nrhs))
        });
    }
    g.finish();
}

fn diag(a: &faer::sparse::SparseColMat<usize, f64>, c: usize) -> usize {
    let (cp, ri) = (a.symbolic().col_ptr(), a.symbolic().row_idx());
    cp[c] + ri[cp[c]..cp[c + 1]].iter().position(|&r| r == c).unwrap()
}

criterion_group!(benches, ldl);
criterion_main!(benches);
