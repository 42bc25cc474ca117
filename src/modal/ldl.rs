//! A small sparse `L D L^T` factorization for the modal solver: `P A P^T = L D L^T` with L unit
//! lower triangular, by T. A. Davis' up-looking algorithm ("Algorithm 849: a concise sparse
//! Cholesky factorization package", ACM TOMS 31(4), 2005, the LDL package): the elimination
//! tree and the column counts are computed with the numeric factorization, in O(|L|), so no
//! symbolic object has to be cached and the factor follows the exact pattern of the matrix at
//! hand (its exact zeros vary between the designs of a study).
//!
//! The fill-reducing ordering P is faer's AMD of the matrix pattern, cached per pattern
//! ([`OrderingCache`]); the factorization skips stored zeros, so a structural pattern (the same
//! for every design) can be ordered once while each factor has the fill of its own nonzeros.
//!
//! Hand-written because faer's sparse Cholesky, on the 316-DoF PaQuad model whose factor has
//! only ~3000 nonzeros, spent ~75 us in the symbolic analysis and ~35 us in the numeric
//! factorization (fixed per-call costs), against a few microseconds of arithmetic; and because
//! D gives the inertia (the Sturm count) and the positive-definiteness check for free.

use faer::dyn_stack::{MemBuffer, MemStack};
use faer::sparse::{SparseColMat, SymbolicSparseColMatRef};

const NONE: usize = usize::MAX;

/// `P A P^T = L D L^T` of a symmetric matrix (both triangles stored, any row order).
#[derive(Debug, Clone, Default)]
pub struct Ldl {
    n: usize,
    /// `perm[new] = old`.
    perm: Vec<usize>,
    /// `pinv[old] = new`.
    pinv: Vec<usize>,
    lp: Vec<usize>,
    li: Vec<usize>,
    lx: Vec<f64>,
    /// L by rows as well (row pointers, column indices, values), for the forward solve.
    rp: Vec<usize>,
    rj: Vec<usize>,
    rx: Vec<f64>,
    d: Vec<f64>,
    // work
    parent: Vec<usize>,
    flag: Vec<usize>,
    lnz: Vec<usize>,
    y: Vec<f64>,
    pattern: Vec<usize>,
}

impl Ldl {
    /// An empty factorization (buffers are reused by [`Ldl::factor`]).
    pub fn new() -> Self {
        Self::default()
    }

    /// Set the symmetric permutation, `perm[new] = old` (checked to be a permutation).
    pub fn set_perm(&mut self, perm: &[usize]) -> bool {
        let n = perm.len();
        self.pinv.clear();
        self.pinv.resize(n, NONE);
        for (new, &old) in perm.iter().enumerate() {
            if old >= n || self.pinv[old] != NONE {
                return false;
            }
            self.pinv[old] = new;
        }
        self.perm.clear();
        self.perm.extend_from_slice(perm);
        self.n = n;
        true
    }

    /// Factor `a` (n x n, the size of the permutation set last). Explicitly stored zeros are
    /// skipped, so the factor has the fill of the actual nonzeros. Returns false if a pivot is
    /// zero or not finite (the factor is then unusable).
    pub fn factor(&mut self, a: &SparseColMat<usize, f64>) -> bool {
        self.analyze(a, a);
        self.factor_combination(a, a, 1.0, 0.0)
    }

    /// Symbolic analysis (elimination tree and column counts of L, `ldl_symbolic`) for the
    /// matrices `alpha K + beta M`, K and M on one pattern: the positions where K or M is
    /// nonzero. Call before [`Ldl::factor_combination`].
    pub fn analyze(&mut self, k: &SparseColMat<usize, f64>, m: &SparseColMat<usize, f64>) {
        let n = self.n;
        assert!(k.nrows() == n && k.ncols() == n, "permutation and matrix sizes differ");
        assert!(
            k.symbolic().col_ptr() == m.symbolic().col_ptr() && k.symbolic().row_idx() == m.symbolic().row_idx(),
            "K and M must share one pattern"
        );
        let (ap, ai, kx, mx) = (k.symbolic().col_ptr(), k.symbolic().row_idx(), k.val(), m.val());
        let (perm, pinv) = (&self.perm, &self.pinv);
        for v in [&mut self.parent, &mut self.flag, &mut self.lnz] {
            v.clear();
            v.resize(n, 0);
        }
        let (parent, flag, lnz) = (&mut self.parent[..], &mut self.flag[..], &mut self.lnz[..]);
        for k in 0..n {
            parent[k] = NONE;
            flag[k] = k;
            let kk = perm[k];
            for p in ap[kk]..ap[kk + 1] {
                let mut i = pinv[ai[p]];
                if i < k && (kx[p] != 0.0 || mx[p] != 0.0) {
                    while flag[i] != k {
                        if parent[i] == NONE {
                            parent[i] = k;
                        }
                        lnz[i] += 1;
                        flag[i] = k;
                        i = parent[i];
                    }
                }
            }
        }
        self.lp.clear();
        self.lp.push(0);
        for k in 0..n {
            let last = self.lp[k];
            self.lp.push(last + lnz[k]);
        }
        let nnz = self.lp[n];
        self.li.clear();
        self.li.resize(nnz, 0);
        self.lx.clear();
        self.lx.resize(nnz, 0.0);
        self.d.clear();
        self.d.resize(n, 0.0);
        self.y.clear();
        self.y.resize(n, 0.0);
        self.pattern.clear();
        self.pattern.resize(n, 0);
    }

    /// Numeric factorization (`ldl_numeric`) of `alpha K + beta M` after [`Ldl::analyze`] of
    /// the same pattern. Returns false if a pivot is zero or not finite.
    pub fn factor_combination(
        &mut self,
        k: &SparseColMat<usize, f64>,
        m: &SparseColMat<usize, f64>,
        alpha: f64,
        beta: f64,
    ) -> bool {
        let n = self.n;
        let (ap, ai, kx, mx) = (k.symbolic().col_ptr(), k.symbolic().row_idx(), k.val(), m.val());
        let (perm, pinv, lp) = (&self.perm[..], &self.pinv[..], &self.lp[..]);
        let (parent, flag, lnz) = (&self.parent[..], &mut self.flag[..], &mut self.lnz[..]);
        let (li, lx, d, y, pattern) =
            (&mut self.li[..], &mut self.lx[..], &mut self.d[..], &mut self.y[..], &mut self.pattern[..]);
        let (rp, rj, rx) = (&mut self.rp, &mut self.rj, &mut self.rx);
        rp.clear();
        rj.clear();
        rx.clear();
        rp.push(0);
        flag.iter_mut().for_each(|f| *f = NONE);
        for k in 0..n {
            let mut top = n;
            flag[k] = k;
            lnz[k] = 0;
            let kk = perm[k];
            for p in ap[kk]..ap[kk + 1] {
                let i = pinv[ai[p]];
                if i <= k && (kx[p] != 0.0 || mx[p] != 0.0) {
                    y[i] += alpha * kx[p] + beta * mx[p];
                    top = ereach_path(i, k, parent, flag, pattern, top);
                }
            }
            let mut dk = y[k];
            y[k] = 0.0;
            for t in top..n {
                let i = pattern[t];
                let yi = y[i];
                y[i] = 0.0;
                let (p0, p2) = (lp[i], lp[i] + lnz[i]);
                for (&r, &l) in li[p0..p2].iter().zip(&lx[p0..p2]) {
                    y[r] -= l * yi;
                }
                let l_ki = yi / d[i];
                dk -= l_ki * yi;
                li[p2] = k;
                lx[p2] = l_ki;
                lnz[i] += 1;
                rj.push(i);
                rx.push(l_ki);
            }
            rp.push(rj.len());
            if dk == 0.0 || !dk.is_finite() {
                y.iter_mut().for_each(|v| *v = 0.0);
                return false;
            }
            d[k] = dk;
        }
        true
    }

    /// The pivots D (in the permuted order).
    pub fn d(&self) -> &[f64] {
        &self.d
    }

    /// Number of nonzeros of L below the diagonal.
    pub fn nnz_l(&self) -> usize {
        self.lp.last().copied().unwrap_or(0)
    }

    /// Solve `A x = b` in place; `work` is scratch of any content.
    pub fn solve_in_place(&self, x: &mut [f64], work: &mut Vec<f64>) {
        let n = self.n;
        work.clear();
        work.extend(self.perm.iter().map(|&o| x[o]));
        let y = &mut work[..];
        let (lp, li, lx, d) = (&self.lp[..], &self.li[..], &self.lx[..], &self.d[..]);
        let (rp, rj, rx) = (&self.rp[..], &self.rj[..], &self.rx[..]);
        // forward by rows (gathers), backward by columns (gathers)
        for k in 0..n {
            let (p0, p1) = (rp[k], rp[k + 1]);
            let s: f64 = rj[p0..p1].iter().zip(&rx[p0..p1]).map(|(&i, &l)| l * y[i]).sum();
            y[k] -= s;
        }
        for (v, dj) in y.iter_mut().zip(d) {
            *v /= dj;
        }
        for j in (0..n).rev() {
            let (p0, p1) = (lp[j], lp[j + 1]);
            let mut t = y[j];
            for (&r, &l) in li[p0..p1].iter().zip(&lx[p0..p1]) {
                t -= l * y[r];
            }
            y[j] = t;
        }
        for (k, &o) in self.perm.iter().enumerate() {
            x[o] = y[k];
        }
    }
}

/// The structure of `L` in `A = L D L^T` for one symmetric pattern given in the factor's own
/// order (a permuted pattern, both triangles, sorted rows): the elimination tree, the column
/// pointers and row indices of L, and, per row k of L, the columns the up-looking algorithm
/// visits (in its topological order) with the position of each entry in L's column storage.
///
/// Computed once per model topology from the structural pattern, so the numeric
/// factorization ([`LdlFactor::factor`]) is the arithmetic of [`Ldl::factor_combination`]
/// without its elimination-tree walks and zero tests: entries that happen to be exact zeros are
/// carried (adding `+-0.0` products changes no sum), which is what lets one structure serve
/// every design and pose of a study.
#[derive(Debug, Clone, Default)]
pub struct LdlSymbolic {
    n: usize,
    /// Column pointers of L (strictly lower part).
    lp: Vec<usize>,
    /// Row indices of L by columns, increasing.
    li: Vec<u32>,
    /// Row pointers into `rcol`/`rpos`.
    rp: Vec<usize>,
    /// Per row k, the columns i < k with `L[k, i]` structurally nonzero, in the up-looking order.
    rcol: Vec<u32>,
    /// Position of `L[k, rcol[t]]` in the column storage (`li`).
    rpos: Vec<u32>,
}

impl LdlSymbolic {
    /// The structure of L for the pattern `cp`, `ri` (n x n, both triangles, rows sorted per
    /// column; only the entries above the diagonal are read). Indices must fit in `u32`.
    pub fn new(n: usize, cp: &[usize], ri: &[u32]) -> Self {
        let mut parent = vec![NONE; n];
        let mut flag = vec![NONE; n];
        let mut lnz = vec![0usize; n];
        for k in 0..n {
            flag[k] = k;
            for &r in &ri[cp[k]..cp[k + 1]] {
                let mut i = r as usize;
                if i >= k {
                    break;
                }
                while flag[i] != k {
                    if parent[i] == NONE {
                        parent[i] = k;
                    }
                    lnz[i] += 1;
                    flag[i] = k;
                    i = parent[i];
                }
            }
        }
        let mut lp = Vec::with_capacity(n + 1);
        lp.push(0);
        for k in 0..n {
            lp.push(lp[k] + lnz[k]);
        }
        let nnz = lp[n];
        let mut li = vec![0u32; nnz];
        let (mut rp, mut rcol, mut rpos) =
            (Vec::with_capacity(n + 1), Vec::with_capacity(nnz), Vec::with_capacity(nnz));
        rp.push(0);
        flag.iter_mut().for_each(|f| *f = NONE);
        let mut cnt = vec![0usize; n];
        let mut pattern = vec![0usize; n];
        for k in 0..n {
            let mut top = n;
            flag[k] = k;
            for &r in &ri[cp[k]..cp[k + 1]] {
                let i = r as usize;
                if i > k {
                    break;
                }
                top = ereach_path(i, k, &parent, &mut flag, &mut pattern, top);
            }
            for &i in &pattern[top..n] {
                let pos = lp[i] + cnt[i];
                cnt[i] += 1;
                li[pos] = k as u32;
                rcol.push(i as u32);
                rpos.push(pos as u32);
            }
            rp.push(rcol.len());
        }
        LdlSymbolic { n, lp, li, rp, rcol, rpos }
    }

    /// Order of the matrix.
    pub fn n(&self) -> usize {
        self.n
    }

    /// Nonzeros of L below the diagonal (structural).
    pub fn nnz_l(&self) -> usize {
        self.lp[self.n]
    }
}

/// The numeric `L D L^T` on an [`LdlSymbolic`] structure (reusable buffers). The pivots'
/// reciprocals are kept and multiplied by (in the factorization and the solves) instead of
/// dividing, which changes results by rounding only.
#[derive(Debug, Clone, Default)]
pub struct LdlFactor {
    /// L by columns (as the symbolic `li`).
    lx: Vec<f64>,
    /// L by rows (as the symbolic `rcol`).
    rx: Vec<f64>,
    d: Vec<f64>,
    /// `1 / d`.
    dinv: Vec<f64>,
    y: Vec<f64>,
    /// L without its exact zeros ([`LdlFactor::compact`]), by rows and by columns.
    compact: Compact,
}

/// A lower triangle without its exact zeros, by rows (`rp`, `rj`, `rx`) and by columns (`lp`,
/// `li`, `lx`), for the solves.
#[derive(Debug, Clone, Default)]
struct Compact {
    rp: Vec<usize>,
    rj: Vec<u32>,
    rx: Vec<f64>,
    lp: Vec<usize>,
    li: Vec<u32>,
    lx: Vec<f64>,
}

impl LdlFactor {
    /// Factor `alpha K + beta M`, K and M given by their values on the pattern of `s` (`cp`,
    /// `ri` as given to [`LdlSymbolic::new`]; `upper_end[k]` is the end of column k's entries
    /// with row <= k). The up-looking algorithm of [`Ldl::factor_combination`]. Returns false
    /// if a pivot is zero or not finite.
    #[allow(clippy::too_many_arguments)]
    pub fn factor(
        &mut self,
        s: &LdlSymbolic,
        cp: &[usize],
        ri: &[u32],
        upper_end: &[usize],
        kx: &[f64],
        mx: &[f64],
        alpha: f64,
        beta: f64,
    ) -> bool {
        let n = s.n;
        let nnz = s.nnz_l();
        self.lx.resize(nnz, 0.0);
        self.rx.resize(nnz, 0.0);
        self.d.resize(n, 0.0);
        self.dinv.resize(n, 0.0);
        self.y.clear();
        self.y.resize(n, 0.0);
        let (lp, li, rp, rcol, rpos) = (&s.lp[..], &s.li[..], &s.rp[..], &s.rcol[..], &s.rpos[..]);
        let (lx, rx, d, dinv, y) =
            (&mut self.lx[..], &mut self.rx[..], &mut self.d[..], &mut self.dinv[..], &mut self.y[..]);
        for k in 0..n {
            for p in cp[k]..upper_end[k] {
                y[ri[p] as usize] += alpha * kx[p] + beta * mx[p];
            }
            let mut dk = y[k];
            y[k] = 0.0;
            for t in rp[k]..rp[k + 1] {
                let i = rcol[t] as usize;
                let yi = y[i];
                y[i] = 0.0;
                let (p0, p2) = (lp[i], rpos[t] as usize);
                if yi == 0.0 {
                    // an exact zero of L (frequent at symmetric poses): its updates add zeros
                    lx[p2] = 0.0;
                    rx[t] = 0.0;
                    continue;
                }
                for (&r, &l) in li[p0..p2].iter().zip(&lx[p0..p2]) {
                    y[r as usize] -= l * yi;
                }
                let l_ki = yi * dinv[i];
                dk -= l_ki * yi;
                lx[p2] = l_ki;
                rx[t] = l_ki;
            }
            if dk == 0.0 || !dk.is_finite() {
                y.iter_mut().for_each(|v| *v = 0.0);
                return false;
            }
            d[k] = dk;
            dinv[k] = 1.0 / dk;
        }
        true
    }

    /// The pivots D.
    pub fn d(&self) -> &[f64] {
        &self.d
    }

    /// Keep a copy of L without its exact zeros for [`LdlFactor::solve_compact`] (the factor of
    /// a symmetric pose has many: an axis-aligned beam's rotated blocks are sparse).
    pub fn compact(&mut self, s: &LdlSymbolic) {
        let c = &mut self.compact;
        let (n, nnz) = (s.n, s.nnz_l());
        c.rp.resize(n + 1, 0);
        c.lp.resize(n + 1, 0);
        c.rj.resize(nnz, 0);
        c.rx.resize(nnz, 0.0);
        c.li.resize(nnz, 0);
        c.lx.resize(nnz, 0.0);
        // branch-free: every entry is written, the count advances past the nonzero ones
        let (mut qr, mut ql) = (0usize, 0usize);
        for k in 0..n {
            c.rp[k] = qr;
            qr = copy_nonzeros(&s.rcol[s.rp[k]..s.rp[k + 1]], &self.rx[s.rp[k]..s.rp[k + 1]], &mut c.rj, &mut c.rx, qr);
            c.lp[k] = ql;
            ql = copy_nonzeros(&s.li[s.lp[k]..s.lp[k + 1]], &self.lx[s.lp[k]..s.lp[k + 1]], &mut c.li, &mut c.lx, ql);
        }
        c.rp[n] = qr;
        c.lp[n] = ql;
    }

    /// [`LdlFactor::solve_in_place`] on the copy made by [`LdlFactor::compact`] after the last
    /// factorization (the same sums without their `0 * x` terms).
    pub fn solve_compact(&self, x: &mut [f64]) {
        let c = &self.compact;
        let n = c.rp.len() - 1;
        for k in 0..n {
            let (p0, p1) = (c.rp[k], c.rp[k + 1]);
            x[k] -= gather_dot(&c.rj[p0..p1], &c.rx[p0..p1], x);
        }
        for (v, di) in x.iter_mut().zip(&self.dinv) {
            *v *= di;
        }
        for j in (0..n).rev() {
            let (p0, p1) = (c.lp[j], c.lp[j + 1]);
            x[j] -= gather_dot(&c.li[p0..p1], &c.lx[p0..p1], x);
        }
    }

    /// [`LdlFactor::solve_compact`] of `nrhs` right-hand sides at once, stored row-interleaved
    /// (`x[i * nrhs + k]`: row i in the factor's order, right-hand side k); each right-hand side
    /// gets exactly the arithmetic of a single solve.
    pub fn solve_compact_block(&self, x: &mut [f64], nrhs: usize) {
        let n = self.compact.rp.len() - 1;
        assert_eq!(x.len(), n * nrhs, "x must hold n * nrhs values");
        let mut v = vec![0.0; n];
        for k in 0..nrhs {
            for i in 0..n {
                v[i] = x[i * nrhs + k];
            }
            self.solve_compact(&mut v);
            for i in 0..n {
                x[i * nrhs + k] = v[i];
            }
        }
    }

    /// Solve `A x = b` in place (x in the factor's order): forward by rows, backward by
    /// columns, each a gathered dot product ([`gather_dot`]). (Measured here against a
    /// supernodal variant treating a node's six columns as a dense block, and against runs of
    /// consecutive indices instead of one index per entry: both were slower at these sizes,
    /// whose blocks are 6 x 12.)
    pub fn solve_in_place(&self, s: &LdlSymbolic, x: &mut [f64]) {
        let n = s.n;
        let (lp, li, rp, rcol) = (&s.lp[..], &s.li[..], &s.rp[..], &s.rcol[..]);
        let (lx, rx, dinv) = (&self.lx[..], &self.rx[..], &self.dinv[..]);
        for k in 0..n {
            let (p0, p1) = (rp[k], rp[k + 1]);
            x[k] -= gather_dot(&rcol[p0..p1], &rx[p0..p1], x);
        }
        for (v, di) in x.iter_mut().zip(dinv) {
            *v *= di;
        }
        for j in (0..n).rev() {
            let (p0, p1) = (lp[j], lp[j + 1]);
            x[j] -= gather_dot(&li[p0..p1], &lx[p0..p1], x);
        }
    }
}

/// `sum_t val[t] * x[idx[t]]` with four independent partial sums (a fixed order: the result
/// depends on the data only), so that a row of a few dozen entries is not one chain of
/// dependent additions.
#[inline]
pub fn gather_dot(idx: &[u32], val: &[f64], x: &[f64]) -> f64 {
    debug_assert_eq!(idx.len(), val.len());
    let mut acc = [0.0f64; 4];
    let (ci, cv) = (idx.chunks_exact(4), val.chunks_exact(4));
    let (ri, rv) = (ci.remainder(), cv.remainder());
    for (i, v) in ci.zip(cv) {
        for l in 0..4 {
            acc[l] += v[l] * x[i[l] as usize];
        }
    }
    let mut s = (acc[0] + acc[2]) + (acc[1] + acc[3]);
    for (&i, &v) in ri.iter().zip(rv) {
        s += v * x[i as usize];
    }
    s
}

/// A pencil `K`, `M` (one pattern, both triangles) in a symmetric order, as the inputs of
/// [`LdlSymbolic::new`] and [`LdlFactor::factor`]: `P K P^T` and `P M P^T` by columns with
/// sorted rows (`cp`, `ri`), the end of each column's entries with row <= column
/// (`upper_end`), and the values (`kx`, `mx`). For tests and benchmarks; the evaluator builds
/// its own ([`super::evaluator`]).
#[derive(Debug, Clone, Default)]
pub struct PermutedPencil {
    /// Column pointers.
    pub cp: Vec<usize>,
    /// Row indices, sorted per column.
    pub ri: Vec<u32>,
    /// End of the entries with row <= column, per column.
    pub upper_end: Vec<usize>,
    /// Values of `P K P^T`.
    pub kx: Vec<f64>,
    /// Values of `P M P^T`.
    pub mx: Vec<f64>,
}

impl PermutedPencil {
    /// `P K P^T`, `P M P^T` for `perm[new] = old` (K and M must share one pattern).
    pub fn new(k: &SparseColMat<usize, f64>, m: &SparseColMat<usize, f64>, perm: &[usize]) -> Self {
        let n = perm.len();
        assert!(k.symbolic().row_idx() == m.symbolic().row_idx(), "K and M must share one pattern");
        let mut pinv = vec![0usize; n];
        for (new, &old) in perm.iter().enumerate() {
            pinv[old] = new;
        }
        let (cp0, ri0) = (k.symbolic().col_ptr(), k.symbolic().row_idx());
        let mut e: Vec<(usize, usize, usize)> = Vec::with_capacity(ri0.len());
        for j in 0..n {
            for p in cp0[j]..cp0[j + 1] {
                e.push((pinv[j], pinv[ri0[p]], p));
            }
        }
        e.sort_unstable();
        let mut cp = vec![0usize; n + 1];
        for &(c, _, _) in &e {
            cp[c + 1] += 1;
        }
        for c in 0..n {
            cp[c + 1] += cp[c];
        }
        let ri: Vec<u32> = e.iter().map(|x| x.1 as u32).collect();
        let upper_end = (0..n).map(|c| cp[c] + ri[cp[c]..cp[c + 1]].partition_point(|&r| r as usize <= c)).collect();
        let kx = e.iter().map(|x| k.val()[x.2]).collect();
        let mx = e.iter().map(|x| m.val()[x.2]).collect();
        PermutedPencil { cp, ri, upper_end, kx, mx }
    }
}

/// A fill-reducing ordering (`perm[new] = old`) of a symmetric pattern (both triangles,
/// sorted rows): faer's AMD; the identity if AMD fails.
pub fn amd(a: SymbolicSparseColMatRef<'_, usize>) -> Vec<usize> {
    let n = a.ncols();
    let mut perm = vec![0usize; n];
    let mut inv = vec![0usize; n];
    let nnz = a.row_idx().len();
    let mut buf = MemBuffer::new(faer::sparse::linalg::amd::order_scratch::<usize>(n, nnz));
    match faer::sparse::linalg::amd::order(&mut perm, &mut inv, a, Default::default(), MemStack::new(&mut buf)) {
        Ok(_) => perm,
        Err(_) => (0..n).collect(),
    }
}

/// The AMD ordering of the last pattern seen (compared entry by entry), so that the ordering
/// is computed once per model topology: [`crate::modal::ReducedSystem`] stores the structural
/// pattern (exact zeros included), which is the same for every design and pose of a topology.
/// A deterministic function of the pattern, so reuse cannot change a result.
#[derive(Debug, Default, Clone)]
pub struct OrderingCache {
    cached: Option<(Vec<usize>, Vec<usize>, Vec<usize>)>,
    /// Lookups answered from the cache.
    pub hits: usize,
}

impl OrderingCache {
    /// The AMD ordering of `a`'s pattern.
    pub fn get(&mut self, a: SymbolicSparseColMatRef<'_, usize>) -> &[usize] {
        let (cp, ri) = (a.col_ptr(), a.row_idx());
        let hit = matches!(&self.cached, Some((c, r, _)) if c.as_slice() == cp && r.as_slice() == ri);
        if hit {
            self.hits += 1;
        } else {
            self.cached = Some((cp.to_vec(), ri.to_vec(), amd(a)));
        }
        &self.cached.as_ref().expect("just set").2
    }
}

/// The path from node `i` up the elimination tree `parent` to the first node already flagged
/// `k`, flagged and pushed onto the top of `pattern` (whose front is the scratch stack): one
/// step of the row-pattern reach of L's row k (Davis, `cs_ereach`). Returns the new top.
#[inline]
fn ereach_path(
    mut i: usize,
    k: usize,
    parent: &[usize],
    flag: &mut [usize],
    pattern: &mut [usize],
    mut top: usize,
) -> usize {
    let mut len = 0;
    while flag[i] != k {
        pattern[len] = i;
        len += 1;
        flag[i] = k;
        i = parent[i];
    }
    while len > 0 {
        top -= 1;
        len -= 1;
        pattern[top] = pattern[len];
    }
    top
}

/// Append the entries of `(idx, val)` whose value is not zero to `(out_idx, out_val)` from
/// position `at`, branch-free (every entry is written, the count advances past the nonzero
/// ones; the outputs have room for all of them); returns the new count.
#[inline]
fn copy_nonzeros(idx: &[u32], val: &[f64], out_idx: &mut [u32], out_val: &mut [f64], mut at: usize) -> usize {
    for (&i, &v) in idx.iter().zip(val) {
        out_idx[at] = i;
        out_val[at] = v;
        at += (v != 0.0) as usize;
    }
    at
}

#[cfg(test)]
mod tests {
    use super::*;
    use faer::sparse::Triplet;

    fn matrix(n: usize, shift: f64) -> SparseColMat<usize, f64> {
        // a 2D-grid Laplacian-like SPD matrix minus a shift (indefinite for large shifts)
        let side = (n as f64).sqrt() as usize;
        let mut t = Vec::new();
        for i in 0..n {
            t.push(Triplet::new(i, i, 4.0 + 0.01 * i as f64 - shift));
            for j in [i + 1, i + side] {
                if j < n && (j != i + 1 || (i + 1) % side != 0) {
                    t.push(Triplet::new(i, j, -1.0));
                    t.push(Triplet::new(j, i, -1.0));
                }
            }
        }
        SparseColMat::try_new_from_triplets(n, n, &t).unwrap()
    }

    #[test]
    fn static_structure_factor_matches_the_general_one() {
        // the same matrix through Ldl (etree per call, exact zeros skipped) and through
        // LdlSymbolic + LdlFactor (structure once, zeros carried), in AMD order
        let n = 49;
        for shift in [0.0, 4.5] {
            let a = matrix(n, shift);
            let perm = amd(a.symbolic());
            let mut pinv = vec![0; n];
            for (new, &old) in perm.iter().enumerate() {
                pinv[old] = new;
            }
            // P A P^T on a pattern with a few explicit zeros added
            let (cp0, ri0, v0) = (a.symbolic().col_ptr(), a.symbolic().row_idx(), a.val());
            let mut e: Vec<(usize, usize, f64)> = Vec::new();
            for j in 0..n {
                for p in cp0[j]..cp0[j + 1] {
                    e.push((pinv[j], pinv[ri0[p]], v0[p]));
                }
            }
            for j in (0..n - 3).step_by(7) {
                e.push((pinv[j], pinv[j + 3], 0.0));
                e.push((pinv[j + 3], pinv[j], 0.0));
            }
            e.sort_by(|x, y| (x.0, x.1).cmp(&(y.0, y.1)));
            e.dedup_by(|x, y| {
                (x.0, x.1) == (y.0, y.1) && {
                    y.2 += x.2;
                    true
                }
            });
            let mut cp = vec![0usize; n + 1];
            for &(c, _, _) in &e {
                cp[c + 1] += 1;
            }
            for c in 0..n {
                cp[c + 1] += cp[c];
            }
            let ri: Vec<u32> = e.iter().map(|x| x.1 as u32).collect();
            let kx: Vec<f64> = e.iter().map(|x| x.2).collect();
            let mx = vec![0.0; kx.len()];
            let upper: Vec<usize> =
                (0..n).map(|c| cp[c] + ri[cp[c]..cp[c + 1]].partition_point(|&r| r as usize <= c)).collect();
            let sym = LdlSymbolic::new(n, &cp, &ri);
            let mut f = LdlFactor::default();
            assert!(f.factor(&sym, &cp, &ri, &upper, &kx, &mx, 1.0, 0.0));
            let mut ldl = Ldl::new();
            assert!(ldl.set_perm(&perm));
            assert!(ldl.factor(&a));
            for (x, y) in f.d().iter().zip(ldl.d()) {
                assert!((x - y).abs() <= 1e-13 * y.abs(), "pivot {x} vs {y}");
            }
            let b: Vec<f64> = (0..n).map(|i| (i as f64 * 0.37).cos()).collect();
            let mut x_general = b.clone();
            ldl.solve_in_place(&mut x_general, &mut Vec::new());
            let mut x: Vec<f64> = perm.iter().map(|&o| b[o]).collect();
            let mut xc = x.clone();
            f.solve_in_place(&sym, &mut x);
            f.compact(&sym);
            f.solve_compact(&mut xc);
            for (new, &old) in perm.iter().enumerate() {
                assert!((x[new] - x_general[old]).abs() <= 1e-12 * x_general[old].abs().max(1.0));
                assert!((xc[new] - x_general[old]).abs() <= 1e-12 * x_general[old].abs().max(1.0));
            }
        }
    }

    #[test]
    fn ldl_solves_and_counts_the_inertia() {
        let n = 36;
        for shift in [0.0, 3.0, 5.5] {
            let a = matrix(n, shift);
            let perm = amd(a.symbolic());
            let mut ldl = Ldl::new();
            assert!(ldl.set_perm(&perm));
            assert!(ldl.factor(&a));
            let b: Vec<f64> = (0..n).map(|i| (i as f64 * 0.37).cos()).collect();
            let mut x = b.clone();
            let mut work = Vec::new();
            ldl.solve_in_place(&mut x, &mut work);
            let mut ax = vec![0.0; n];
            super::super::lanczos::matvec(&a, &x, &mut ax);
            for i in 0..n {
                assert!((ax[i] - b[i]).abs() < 1e-11, "shift {shift}: residual {}", ax[i] - b[i]);
            }
            // inertia = number of negative eigenvalues (Sylvester)
            let dense = super::super::dense::to_dense(&a);
            let eig = dense.self_adjoint_eigenvalues(faer::Side::Lower).unwrap();
            let neg = eig.iter().filter(|&&l| l < 0.0).count();
            assert_eq!(ldl.d().iter().filter(|&&d| d < 0.0).count(), neg, "shift {shift}");
        }
        assert!(!Ldl::new().set_perm(&[0, 0]));
    }
}
