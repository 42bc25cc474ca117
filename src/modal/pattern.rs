//! Reuse of sparsity patterns across evaluations of one model topology.
//!
//! A design study evaluates the same mechanism thousands of times: the positions of the
//! nonzeros of `K_r`, `M_r` and of the Cholesky factor of `K_r - sigma M_r` are the same for
//! every sample (they depend only on the topology and on which element entries are exactly
//! zero), only the values change. Building a CSC matrix from triplets sorts them (about 40 % of
//! the assembly time); the symbolic Cholesky (AMD ordering, elimination tree) costs more than
//! the numeric factorization. Both are cached here, per thread, keyed by the exact pattern, so
//! a cache hit gives bit-for-bit the same matrices and factors as a cold start (the cached
//! objects are deterministic functions of the pattern) and results cannot depend on which
//! thread evaluated what, or in which order.

use std::sync::Arc;

use faer::sparse::linalg::cholesky::{factorize_symbolic_cholesky, SymbolicCholesky};
use faer::sparse::{Argsort, Pair, SparseColMat, SymbolicSparseColMat};
use faer::Side;

/// CSC construction from triplets with the symbolic structure and the value order (argsort)
/// of the last index sequence kept: the same result as
/// `SparseColMat::try_new_from_triplets` (same duplicate summation order), without the sort
/// when the `(row, col)` sequence repeats.
#[derive(Debug, Default, Clone)]
pub struct CscBuilder {
    cached: Option<(usize, Vec<Pair<usize, usize>>, SymbolicSparseColMat<usize>, Argsort<usize>)>,
    /// Number of builds that reused the cached structure (for tests and benches).
    pub hits: usize,
}

impl CscBuilder {
    /// An empty builder.
    pub fn new() -> Self {
        Self::default()
    }

    /// The `n x n` matrix with entries `val[t]` at `idx[t]`, duplicates summed (in the order
    /// faer's triplet constructor sums them). `None` if an index is out of bounds.
    pub fn build(&mut self, n: usize, idx: &[Pair<usize, usize>], val: &[f64]) -> Option<SparseColMat<usize, f64>> {
        debug_assert_eq!(idx.len(), val.len());
        let hit = matches!(&self.cached, Some((cn, ci, _, _)) if *cn == n && ci.as_slice() == idx);
        if hit {
            self.hits += 1;
        } else {
            let (sym, argsort) = SymbolicSparseColMat::try_new_from_indices(n, n, idx).ok()?;
            self.cached = Some((n, idx.to_vec(), sym, argsort));
        }
        let (_, _, sym, argsort) = self.cached.as_ref().expect("just set");
        SparseColMat::new_from_argsort(sym.clone(), argsort, val).ok()
    }
}

/// The symbolic Cholesky factorization (AMD ordering, lower triangle) of the last pattern seen.
#[derive(Default, Clone)]
pub struct SymbolicCache {
    cached: Option<(Vec<usize>, Vec<usize>, Arc<SymbolicCholesky<usize>>)>,
    /// Number of lookups answered from the cache.
    pub hits: usize,
}

impl SymbolicCache {
    /// An empty cache.
    pub fn new() -> Self {
        Self::default()
    }

    /// The symbolic factorization of `a`'s pattern; `None` if faer cannot build it.
    pub fn get(&mut self, a: &SparseColMat<usize, f64>) -> Option<Arc<SymbolicCholesky<usize>>> {
        let (cp, ri) = (a.symbolic().col_ptr(), a.symbolic().row_idx());
        let hit = matches!(&self.cached, Some((c, r, _)) if c.as_slice() == cp && r.as_slice() == ri);
        if hit {
            self.hits += 1;
        } else {
            let s = factorize_symbolic_cholesky(a.symbolic(), Side::Lower, Default::default(), Default::default()).ok()?;
            self.cached = Some((cp.to_vec(), ri.to_vec(), Arc::new(s)));
        }
        self.cached.as_ref().map(|c| c.2.clone())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use faer::sparse::Triplet;

    #[test]
    fn builder_matches_the_triplet_constructor_and_reuses_the_pattern() {
        // duplicates in scrambled order, values that do not sum associatively
        let idx: Vec<Pair<usize, usize>> = [(2, 1), (0, 0), (2, 1), (1, 2), (0, 0), (2, 1), (1, 1), (0, 2)]
            .iter()
            .map(|&(row, col)| Pair { row, col })
            .collect();
        let mut b = CscBuilder::new();
        for round in 0..3 {
            let val: Vec<f64> = (0..idx.len()).map(|t| 0.1 * (t + round) as f64 + 1e16 * (t % 2) as f64).collect();
            let trip: Vec<_> = idx.iter().zip(&val).map(|(p, &v)| Triplet::new(p.row, p.col, v)).collect();
            let expect = SparseColMat::<usize, f64>::try_new_from_triplets(3, 3, &trip).unwrap();
            let got = b.build(3, &idx, &val).unwrap();
            assert_eq!(got.symbolic().col_ptr(), expect.symbolic().col_ptr());
            assert_eq!(got.symbolic().row_idx(), expect.symbolic().row_idx());
            let bits = |m: &SparseColMat<usize, f64>| m.val().iter().map(|v| v.to_bits()).collect::<Vec<_>>();
            assert_eq!(bits(&got), bits(&expect));
        }
        assert_eq!(b.hits, 2);
        // a different pattern is rebuilt, not reused
        let other = [Pair { row: 1, col: 0 }];
        let got = b.build(3, &other, &[5.0]).unwrap();
        assert_eq!(b.hits, 2);
        assert_eq!(got.val(), &[5.0]);
        assert_eq!(got.symbolic().row_idx(), &[1]);
        assert!(b.build(3, &[Pair { row: 3, col: 0 }], &[1.0]).is_none());
    }
}
