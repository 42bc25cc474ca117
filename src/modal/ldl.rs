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
//! The fast route of the evaluator ([`super::evaluator`]) factors on a structure cached per
//! model topology instead ([`LdlSymbolic`], [`LdlFactor`]): the same `L D L^T`, supernodal.
//!
//! - Symbolic, once per topology ([`LdlSymbolic::new`]): the elimination tree and the column
//!   patterns of L (Davis' `ldl_symbolic` and the row reach); the supernodes, maximal runs of
//!   consecutive columns whose patterns nest (column j's pattern is column j+1 plus the
//!   pattern of j+1; a frame node's six DoFs are one, the PaQuad PM's 315 columns make 47
//!   supernodes of widths 1 to 19); per supernode a dense block, by columns, holding its
//!   columns' entries on its rows (its own columns, then the rows below them); where each entry
//!   of A goes in the blocks; per supernode, the list of earlier supernodes that update it,
//!   with the block row of each of their rows; and the orders of the two triangular solves.
//! - Numeric ([`LdlFactor::factor`]), supernodal left-looking: the blocks are set to A's entries
//!   (`alpha K + beta M`, exact zeros carried: one structure serves every design and pose),
//!   then, supernode by supernode in column order, every update `B -= (L D)_d[rows, :]
//!   L_d[cols, :]^T` of an earlier supernode d is computed four rows at a time and scattered by
//!   the precomputed rows, and the block is factored densely, left-looking by columns, each
//!   pivot checked as soon as it is formed (zero or not finite: the factorization stops and
//!   says false, as the up-looking one). An exact zero of L stays zero (as the up-looking
//!   factorization, which skips it). No index search, no allocation after the first call.
//! - Solves ([`LdlFactor::compact`], [`LdlFactor::solve_compact`]): L's exact zeros left out,
//!   forward by rows and backward by columns, each line's entries but its last two as one
//!   dot product with two partial sums and the last two (the latest unknowns, those of its own
//!   supernode) one by one, the very last (the neighbour's, the unknown finished just before)
//!   with that unknown's value carried in registers from the previous line rather than read
//!   back from x; the block solve ([`LdlFactor::solve_compact_block`]) runs the same kernel for
//!   up to eight row-interleaved right-hand sides at once, the same sums in the same order for
//!   each.
//!
//! On the PaQuad PM's reduced pencil (n 315, nnz(A) 6829, nnz(L) 3989; best of batches,
//! `cargo bench --bench ldl_min`, on a loaded 2-core machine) one factorization takes 20-22 us
//! against 37-41 us for the up-looking factorization on the same structure that this
//! replaced, one solve 5.0-5.5 us (5.2-5.8 before), the block solve 1.3-1.5 us per right-hand
//! side for eight. A supernodal solve on the dense blocks (zeros included) measured twice as
//! slow as the compact one at this size. The structure costs about 0.45 ms, once per topology.
//!
//! On the faster host of session 7 (same bench, alternating with the version before, two full
//! runs each): one solve 2.23 us with the neighbour's unknown carried in registers against
//! 2.33 us before, the copy without zeros 4.74-4.75 us against 4.98-5.05 us (the neighbours'
//! entries left out of its pass), one factorization 9.9 us and the block solve of eight
//! 0.74-0.75 us per right-hand side (both unchanged); `paquad bench --evaluations 2000
//! --threads 1`, 9 alternating pairs: median 179.7 us per evaluation against 183.0 us, 21.8985
//! Lanczos steps both. Measured to lose there: precomputing at [`LdlFactor::compact`] each
//! supernode's `inv(L_SS)` so that a solve's dependent chain is one short dense product per
//! supernode rather than one product per unknown (dense blocks, the rows below scattered
//! forward and gathered backward, the widths 1, 6 and 12 unrolled): its best variant solved in
//! 2.20-2.31 us against 2.33-2.43 us, but the inverses cost as much as the copy they replaced
//! and `paquad bench` ran 1-1.5 % slower (186-187 against 184-185 us); the old solve runs near
//! the instruction throughput (callgrind: ~78 000 instructions in 2.33 us), so the shorter
//! chain bought little and the dense blocks' zeros (~24 % of L's 3721 entries in
//! `paquad bench`'s designs) and the per-supernode set-up cost more.
//!
//! Hand-written because faer's sparse Cholesky, on the 316-DoF PaQuad model whose factor has
//! only ~3000 nonzeros, spent ~75 us in the symbolic analysis and ~35 us in the numeric
//! factorization (fixed per-call costs), against a few microseconds of arithmetic; and because
//! D gives the inertia (the Sturm count) and the positive-definiteness check for free.

use faer::dyn_stack::{MemBuffer, MemStack};
use faer::sparse::{SparseColMat, SymbolicSparseColMatRef};

const NONE: usize = usize::MAX;

/// Entries of a line of the triangular solves subtracted one by one after the dot product of
/// the others (the latest unknowns read from x), before the neighbour's ([`SolveOrder::nb`]).
const TAIL: usize = 1;

/// No neighbour entry ([`SolveOrder::nb`]).
const NO_NB: u32 = u32::MAX;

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
                let i = pinv[ai[p]];
                if i < k && (kx[p] != 0.0 || mx[p] != 0.0) {
                    count_path(i, k, parent, flag, lnz);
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
/// order (a permuted pattern, both triangles, sorted rows), as supernodes: maximal runs of
/// consecutive columns `f..l` where each column's pattern is the next one's plus that next
/// column (a frame node's six DoFs are one), so that the run's part of L is one dense block
/// (its rows: the run's own columns, then the rows below it). Per supernode it holds the
/// block's rows and place in the value arrays, where each entry of A goes, and which earlier
/// supernodes update it with the relative position of each of their rows; and the orders of
/// the two triangular solves. Computed once per model topology from the structural pattern:
/// entries that happen to be exact zeros are carried, so one structure serves every design and
/// pose of a study.
#[derive(Debug, Clone, Default)]
pub struct LdlSymbolic {
    n: usize,
    /// Column pointers of L (strictly lower part): the column counts.
    lp: Vec<usize>,
    /// Supernode boundaries: supernode s holds the columns `sn[s]..sn[s + 1]`.
    sn: Vec<usize>,
    /// Supernode of each column.
    col_sn: Vec<u32>,
    /// Start of each supernode's rows in `srow`.
    srp: Vec<usize>,
    /// Rows of each supernode's block, increasing: its columns, then the rows below.
    srow: Vec<u32>,
    /// Start of each supernode's block (rows x columns, by columns) in the value arrays.
    bp: Vec<usize>,
    /// Position in `kx`/`mx` of each entry of A with row <= column, and of its entry in the
    /// blocks (the transposed position: row k of L, column i).
    asrc: Vec<u32>,
    adst: Vec<u32>,
    /// Updates of each supernode (`upd[up[s]..up[s + 1]]`), by increasing descendant.
    up: Vec<usize>,
    upd: Vec<Update>,
    /// Row of the updated block of each row of the updating block from the update's first.
    rel: Vec<u32>,
    /// The forward solve by rows and the backward solve by columns of L.
    fwd: SolveOrder,
    bwd: SolveOrder,
}

/// Supernode `d` updates a later supernode: its block rows `a..b` are columns of the later
/// one, its rows `a..` rows of it (`rel[rel..]` says which).
#[derive(Debug, Clone, Copy, Default)]
struct Update {
    d: u32,
    a: u32,
    b: u32,
    rel: u32,
}

/// The strictly lower entries of L per row (forward solve) or per column (backward solve):
/// first those of other supernodes ("old": increasing index), then those of the row's or
/// column's own supernode ("new": in the order the solve finishes them, the latest last), with
/// each entry's position in the blocks.
///
/// The latest new entry, the neighbour's (`L[k, k - 1]` of row k forward, `L[j + 1, j]` of
/// column j backward: the unknown the solve finished just before), is kept apart (`nb`: its
/// position in the blocks, [`NO_NB`] for the first line of a supernode) and subtracted last
/// with the neighbour's value held in registers, not read back from x: the chain of dependent
/// operations from one unknown to the next is then a product and a subtraction, without the
/// store-to-load forwarding of x between them. The same operations in the same order as when
/// the neighbour's entry was the last of the one-by-one tail, so the same bits, but for the
/// lines whose neighbour entry is an exact zero: the copy without zeros used to drop it, so
/// the entry before it was the tail's last and the split between the dot product and the
/// one-by-one tail moves by one there (the committed results moved by at most 1.6e-11
/// relative in the paper study's frequencies). Measured (`cargo bench --bench ldl_min --
/// solve`, alternating with the version before, 3 runs each): 2.22-2.23 us against
/// 2.32-2.33 us; two neighbours kept so (`L[k, k - 2]` too): 2.41-2.45 us.
#[derive(Debug, Clone, Default)]
struct SolveOrder {
    p: Vec<usize>,
    split: Vec<usize>,
    idx: Vec<u32>,
    src: Vec<u32>,
    nb: Vec<u32>,
}

impl LdlSymbolic {
    /// The structure of L for the pattern `cp`, `ri` (n x n, both triangles, rows sorted per
    /// column; only the entries above the diagonal are read, and the diagonal). Indices must
    /// fit in `u32`.
    pub fn new(n: usize, cp: &[usize], ri: &[u32]) -> Self {
        let (parent, lp, li) = elimination_tree_columns(n, cp, ri);
        let cnt = |j: usize| lp[j + 1] - lp[j];
        let mut sn = vec![0usize];
        for j in 1..n {
            if !(parent[j - 1] == j && cnt(j - 1) == cnt(j) + 1) {
                sn.push(j);
            }
        }
        if n > 0 {
            sn.push(n);
        }
        let ns = sn.len() - 1;
        let (mut srp, mut srow, mut bp) = (vec![0usize], Vec::new(), vec![0usize]);
        let mut col_sn = vec![0u32; n];
        for s in 0..ns {
            let (f, l) = (sn[s], sn[s + 1]);
            col_sn[f..l].iter_mut().for_each(|c| *c = s as u32);
            srow.extend((f..l).map(|j| j as u32));
            srow.extend_from_slice(&li[lp[l - 1]..lp[l]]);
            srp.push(srow.len());
            bp.push(bp[s] + (srp[s + 1] - srp[s]) * (l - f));
        }
        assert!(bp[ns] <= u32::MAX as usize, "factor too large for u32 positions");
        let mut sym = LdlSymbolic { n, lp, sn, col_sn, srp, srow, bp, ..Default::default() };
        for k in 0..n {
            for p in cp[k]..cp[k + 1] {
                let i = ri[p] as usize;
                if i > k {
                    break;
                }
                sym.asrc.push(p as u32);
                sym.adst.push(sym.block_pos(k, i) as u32);
            }
        }
        sym.updates();
        sym.solve_orders();
        sym
    }

    /// Position of `L[r, j]` (r in the rows of j's supernode) in the blocks.
    fn block_pos(&self, r: usize, j: usize) -> usize {
        let s = self.col_sn[j] as usize;
        let f = self.sn[s];
        let rows = &self.srow[self.srp[s]..self.srp[s + 1]];
        let o = rows.binary_search(&(r as u32)).expect("in the supernode's rows");
        let m = rows.len();
        self.bp[s] + (j - f) * m + o
    }

    /// The update lists: each supernode's rows below its columns, in runs by the supernode
    /// they fall in (the rows of a run and all after it are rows of that supernode).
    fn updates(&mut self) {
        let ns = self.sn.len() - 1;
        let mut lists: Vec<Vec<(u32, u32, u32, Vec<u32>)>> = vec![Vec::new(); ns];
        for d in 0..ns {
            let rows = &self.srow[self.srp[d]..self.srp[d + 1]];
            let (wd, md) = (self.sn[d + 1] - self.sn[d], rows.len());
            let mut t = wd;
            while t < md {
                let s = self.col_sn[rows[t] as usize] as usize;
                let a = t;
                while t < md && (rows[t] as usize) < self.sn[s + 1] {
                    t += 1;
                }
                let target = &self.srow[self.srp[s]..self.srp[s + 1]];
                let rel = rows[a..].iter().map(|r| target.binary_search(r).expect("rows nest") as u32).collect();
                lists[s].push((d as u32, a as u32, t as u32, rel));
            }
        }
        self.up = vec![0];
        for list in lists {
            for (d, a, b, rel) in list {
                self.upd.push(Update { d, a, b, rel: self.rel.len() as u32 });
                self.rel.extend(rel);
            }
            self.up.push(self.upd.len());
        }
    }

    /// The forward (by rows) and backward (by columns) solve orders.
    fn solve_orders(&mut self) {
        let ns = self.sn.len() - 1;
        let mut e: Vec<(u32, u32, u32)> = Vec::with_capacity(self.lp[self.n]);
        for s in 0..ns {
            let (f, w) = (self.sn[s], self.sn[s + 1] - self.sn[s]);
            let m = self.srp[s + 1] - self.srp[s];
            for (o, &r) in self.srow[self.srp[s]..self.srp[s + 1]].iter().enumerate() {
                for j in f..(f + w).min(r as usize) {
                    e.push((r, j as u32, (self.bp[s] + (j - f) * m + o) as u32));
                }
            }
        }
        debug_assert_eq!(e.len(), self.lp[self.n]);
        // forward: row r, old = columns before r's supernode, new = its columns before r
        e.sort_unstable();
        self.fwd = self.order(&e, |sym, r| sym.sn[sym.col_sn[r] as usize], false);
        // backward: column j, old = rows after j's supernode, new = its rows after j, latest
        // (the nearest) last
        let mut t: Vec<(u32, u32, u32)> = e.iter().map(|&(r, j, p)| (j, r, p)).collect();
        t.sort_unstable();
        self.bwd = self.order(&t, |sym, j| sym.sn[sym.col_sn[j] as usize + 1], true);
    }

    /// A solve order from (line, index, position) sorted by line then index; an index is old
    /// if below `bound(line)` (forward) or at or above it (backward, whose new part is
    /// reversed).
    fn order(&self, e: &[(u32, u32, u32)], bound: impl Fn(&Self, usize) -> usize, backward: bool) -> SolveOrder {
        let n = self.n;
        let mut o = SolveOrder { p: vec![0; n + 1], split: vec![0; n], nb: vec![NO_NB; n], ..Default::default() };
        let mut q = 0;
        for line in 0..n {
            let start = q;
            while q < e.len() && e[q].0 as usize == line {
                q += 1;
            }
            let seg = &e[start..q];
            let b = bound(self, line) as u32;
            let (old, new): (Vec<&(u32, u32, u32)>, Vec<_>) = seg.iter().partition(|x| (x.1 < b) != backward);
            o.p[line] = o.idx.len();
            o.idx.extend(old.iter().map(|x| x.1));
            o.src.extend(old.iter().map(|x| x.2));
            let mut new: Vec<_> = if backward { new.into_iter().rev().collect() } else { new };
            if let Some(last) = new.pop() {
                debug_assert_eq!(last.1 as usize, if backward { line + 1 } else { line - 1 });
                o.nb[line] = last.2;
            }
            o.idx.extend(new.iter().map(|x| x.1));
            o.src.extend(new.iter().map(|x| x.2));
            // the neighbour apart, the last TAIL one by one, the others as one dot product
            o.split[line] = o.idx.len().saturating_sub(TAIL).max(o.p[line]);
        }
        o.p[n] = o.idx.len();
        o
    }

    /// Order of the matrix.
    pub fn n(&self) -> usize {
        self.n
    }

    /// Nonzeros of L below the diagonal (structural).
    pub fn nnz_l(&self) -> usize {
        self.lp[self.n]
    }

    /// Number of supernodes.
    pub fn n_supernodes(&self) -> usize {
        self.sn.len() - 1
    }
}

/// The elimination tree (`parent`, `NONE` at a root) and the column patterns of L (pointers,
/// increasing row indices) of a pattern (both triangles, sorted rows; the entries above the
/// diagonal are read): Davis' `ldl_symbolic`, then the row patterns by the reach.
fn elimination_tree_columns(n: usize, cp: &[usize], ri: &[u32]) -> (Vec<usize>, Vec<usize>, Vec<u32>) {
    let mut parent = vec![NONE; n];
    let mut flag = vec![NONE; n];
    let mut lnz = vec![0usize; n];
    for k in 0..n {
        flag[k] = k;
        for &r in &ri[cp[k]..cp[k + 1]] {
            let i = r as usize;
            if i >= k {
                break;
            }
            count_path(i, k, &mut parent, &mut flag, &mut lnz);
        }
    }
    let mut lp = Vec::with_capacity(n + 1);
    lp.push(0);
    for k in 0..n {
        lp.push(lp[k] + lnz[k]);
    }
    let mut li = vec![0u32; lp[n]];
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
            li[lp[i] + cnt[i]] = k as u32;
            cnt[i] += 1;
        }
    }
    (parent, lp, li)
}

/// The numeric `L D L^T` on an [`LdlSymbolic`] structure (reusable buffers): supernodal
/// left-looking, each supernode's block gathered from A, updated by the blocks of the earlier
/// supernodes that reach it (dense products, scattered by the precomputed relative rows) and
/// factored densely. The pivots' reciprocals are kept and multiplied by (in the factorization
/// and the solves) instead of dividing, which changes results by rounding only.
#[derive(Debug, Clone, Default)]
pub struct LdlFactor {
    /// `L D` per block (row-major; the working block during the factorization).
    ld: Vec<f64>,
    /// `L` per block (strictly lower part of the diagonal block and the rows below).
    l: Vec<f64>,
    d: Vec<f64>,
    /// `1 / d`.
    dinv: Vec<f64>,
    /// L without its exact zeros ([`LdlFactor::compact`]) in the solve orders.
    compact: Compact,
}

/// The two solve orders of [`LdlSymbolic`] without L's exact zeros, with values.
#[derive(Debug, Clone, Default)]
struct Compact {
    fwd: Tri,
    bwd: Tri,
    /// Scratch of the copy.
    cum: Vec<u32>,
}

/// Lines (rows or columns) of a triangle: per line its start, the end of its dot-product part
/// and its end (`[start, split, end]`, positions in `idx`/`val`: one load per line in the
/// solves), indices, values.
#[derive(Debug, Clone, Default)]
struct Tri {
    line: Vec<[u32; 3]>,
    idx: Vec<u32>,
    val: Vec<f64>,
    /// Per line, the neighbour's entry ([`SolveOrder::nb`]; zero if none).
    nbv: Vec<f64>,
}

impl LdlFactor {
    /// Factor `alpha K + beta M`, K and M given by their values on the pattern of `s` (`cp`,
    /// `ri`, `upper_end` as given to [`LdlSymbolic::new`], which precomputed where each entry
    /// goes: they are not read again). Supernodal left-looking (the type's docs). Returns
    /// false at the first pivot (in column order) that is zero or not finite.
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
        super::simd::dispatch!(
            avx512: self.factor_avx512(s, cp, ri, upper_end, kx, mx, alpha, beta),
            avx2: self.factor_avx2(s, cp, ri, upper_end, kx, mx, alpha, beta),
            base: self.factor_body(s, cp, ri, upper_end, kx, mx, alpha, beta)
        )
    }

    /// [`LdlFactor::factor`] compiled for AVX-512 ([`super::simd::avx512`]; the same bits).
    #[cfg(any(target_arch = "x86", target_arch = "x86_64"))]
    #[target_feature(enable = "avx2,avx512f,avx512vl,avx512bw,avx512dq,avx512vbmi2")]
    #[allow(clippy::too_many_arguments)]
    fn factor_avx512(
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
        self.factor_body(s, cp, ri, upper_end, kx, mx, alpha, beta)
    }

    /// [`LdlFactor::factor`] compiled for AVX2 ([`super::simd`]; the same bits).
    #[cfg(any(target_arch = "x86", target_arch = "x86_64"))]
    #[target_feature(enable = "avx2")]
    #[allow(clippy::too_many_arguments)]
    fn factor_avx2(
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
        self.factor_body(s, cp, ri, upper_end, kx, mx, alpha, beta)
    }

    /// The body of [`LdlFactor::factor`] (inlined into its baseline and its AVX2 copy).
    #[inline(always)]
    #[allow(clippy::too_many_arguments)]
    fn factor_body(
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
        debug_assert!(cp.len() == s.n + 1 && ri.len() == kx.len() && upper_end.len() == s.n);
        assert!(kx.len() == mx.len() && kx.len() == cp[s.n], "values on the structure's pattern");
        let (n, nb) = (s.n, s.bp[s.sn.len() - 1]);
        self.ld.clear();
        self.ld.resize(nb, 0.0);
        self.l.resize(nb, 0.0);
        self.d.resize(n, 0.0);
        self.dinv.resize(n, 0.0);
        for (&src, &dst) in s.asrc.iter().zip(&s.adst) {
            let p = src as usize;
            self.ld[dst as usize] = alpha * kx[p] + beta * mx[p];
        }
        // a loop, not `Iterator::all` with a closure: that stayed a call of its own, outside
        // the AVX2 copy (`perf report`)
        for t in 0..s.sn.len() - 1 {
            self.update_supernode(s, t);
            if !self.factor_block(s, t) {
                return false;
            }
        }
        true
    }

    /// Subtract from supernode t's block the products `(L D)[rows, :] L[cols, :]^T` of every
    /// earlier supernode that reaches it.
    #[inline(always)]
    fn update_supernode(&mut self, s: &LdlSymbolic, t: usize) {
        let ms = s.srp[t + 1] - s.srp[t];
        let (done, cur) = self.ld.split_at_mut(s.bp[t]);
        for u in &s.upd[s.up[t]..s.up[t + 1]] {
            let d = u.d as usize;
            let (wd, bd, md) = (s.sn[d + 1] - s.sn[d], s.bp[d], s.srp[d + 1] - s.srp[d]);
            let (a, b) = (u.a as usize, u.b as usize);
            let rel = &s.rel[u.rel as usize..][..md - a];
            let (ldd, ld) = (&done[bd..bd + md * wd], &self.l[bd..bd + md * wd]);
            apply_update(ldd, ld, md, rel, a, b, cur, ms);
        }
    }

    /// Dense `L D L^T` of supernode t's updated block; false at a zero or non-finite pivot.
    #[inline(always)]
    fn factor_block(&mut self, s: &LdlSymbolic, t: usize) -> bool {
        let (f, w, base) = (s.sn[t], s.sn[t + 1] - s.sn[t], s.bp[t]);
        let m = s.srp[t + 1] - s.srp[t];
        let ld = &mut self.ld[base..base + m * w];
        let lb = &mut self.l[base..base + m * w];
        factor_block(ld, lb, m, &mut self.d[f..f + w], &mut self.dinv[f..f + w])
    }

    /// The pivots D.
    pub fn d(&self) -> &[f64] {
        &self.d
    }

    /// Keep a copy of L without its exact zeros for [`LdlFactor::solve_compact`] and
    /// [`LdlFactor::solve_compact_block`] (the factor of a symmetric pose has many: an
    /// axis-aligned beam's rotated blocks are sparse).
    pub fn compact(&mut self, s: &LdlSymbolic) {
        let c = &mut self.compact;
        compact_order(&s.fwd, &self.l, &mut c.fwd, &mut c.cum);
        compact_order(&s.bwd, &self.l, &mut c.bwd, &mut c.cum);
    }

    /// Solve `A x = b` in place (x in the factor's order) on the copy made by
    /// [`LdlFactor::compact`] after the last factorization: forward by rows, backward by
    /// columns, each line's entries of other supernodes as a gathered dot product (two partial
    /// sums) and then its own supernode's entries one by one, the latest last, so that the
    /// chain of dependent operations from one unknown to the next is one product and one
    /// subtraction.
    ///
    /// Not multiversioned ([`super::simd`]): an AVX2 copy ran no faster (`cargo bench --bench
    /// ldl_min solve`: best 2.36 us against 2.37 us; the chain of dependent scalar operations
    /// sets its pace), where the block solve gains.
    pub fn solve_compact(&self, x: &mut [f64]) {
        self.solve_lanes::<1>(x, 1, 0);
    }

    /// [`LdlFactor::solve_compact`] of `nrhs` right-hand sides at once, stored row-interleaved
    /// (`x[i * nrhs + k]`: row i in the factor's order, right-hand side k); each right-hand side
    /// gets exactly the arithmetic of a single solve (the same sums in the same order), in
    /// groups of up to eight.
    pub fn solve_compact_block(&self, x: &mut [f64], nrhs: usize) {
        super::simd::dispatch!(self.solve_compact_block_avx2(x, nrhs), self.solve_compact_block_body(x, nrhs))
    }

    /// [`LdlFactor::solve_compact_block`] compiled for AVX2 ([`super::simd`]; the same bits).
    #[cfg(any(target_arch = "x86", target_arch = "x86_64"))]
    #[target_feature(enable = "avx2")]
    fn solve_compact_block_avx2(&self, x: &mut [f64], nrhs: usize) {
        self.solve_compact_block_body(x, nrhs);
    }

    /// The body of [`LdlFactor::solve_compact_block`].
    #[inline(always)]
    fn solve_compact_block_body(&self, x: &mut [f64], nrhs: usize) {
        let n = self.compact.fwd.line.len();
        assert_eq!(x.len(), n * nrhs, "x must hold n * nrhs values");
        let mut off = 0;
        while off < nrhs {
            let w = (nrhs - off).min(8);
            match w {
                8 => self.solve_lanes::<8>(x, nrhs, off),
                7 => self.solve_lanes::<7>(x, nrhs, off),
                6 => self.solve_lanes::<6>(x, nrhs, off),
                5 => self.solve_lanes::<5>(x, nrhs, off),
                4 => self.solve_lanes::<4>(x, nrhs, off),
                3 => self.solve_lanes::<3>(x, nrhs, off),
                2 => self.solve_lanes::<2>(x, nrhs, off),
                _ => self.solve_lanes::<1>(x, nrhs, off),
            }
            off += w;
        }
    }

    /// The compact solve of the W right-hand sides `off..off + W` of x (row stride `stride`).
    #[inline(always)]
    fn solve_lanes<const W: usize>(&self, x: &mut [f64], stride: usize, off: usize) {
        let c = &self.compact;
        let n = c.fwd.line.len();
        // the unknown finished last, for the next line's neighbour entry
        let mut prev = [0.0f64; W];
        for k in 0..n {
            prev = solve_line::<W>(&c.fwd, k, x, stride, off, &prev);
        }
        for (k, di) in self.dinv[..n].iter().enumerate() {
            x[k * stride + off..][..W].iter_mut().for_each(|v| *v *= di);
        }
        let mut prev = [0.0f64; W];
        for k in (0..n).rev() {
            prev = solve_line::<W>(&c.bwd, k, x, stride, off, &prev);
        }
    }

    /// Solve `A x = b` in place (x in the factor's order) on the blocks of the last
    /// factorization (zeros included): forward by the blocks' columns, backward by their dot
    /// products.
    pub fn solve_in_place(&self, s: &LdlSymbolic, x: &mut [f64]) {
        let ns = s.sn.len() - 1;
        for t in 0..ns {
            let (f, w, base) = (s.sn[t], s.sn[t + 1] - s.sn[t], s.bp[t]);
            let rows = &s.srow[s.srp[t]..s.srp[t + 1]];
            let lb = &self.l[base..base + rows.len() * w];
            for (j, col) in lb.chunks_exact(rows.len()).enumerate() {
                let xj = x[f + j];
                for (l, &r) in col.iter().zip(rows).skip(j + 1) {
                    x[r as usize] -= l * xj;
                }
            }
        }
        for (v, di) in x.iter_mut().zip(&self.dinv) {
            *v *= di;
        }
        for t in (0..ns).rev() {
            let (f, w, base) = (s.sn[t], s.sn[t + 1] - s.sn[t], s.bp[t]);
            let rows = &s.srow[s.srp[t]..s.srp[t + 1]];
            let lb = &self.l[base..base + rows.len() * w];
            for (j, col) in lb.chunks_exact(rows.len()).enumerate().rev() {
                let sum: f64 = col.iter().zip(rows).skip(j + 1).map(|(l, &r)| l * x[r as usize]).sum();
                x[f + j] -= sum;
            }
        }
    }
}

/// Dense `L D L^T` of one supernode's block (`ld`: the updated block, m rows by columns,
/// becomes `L D`; `lb` becomes L), left-looking by columns: column j (rows j..) minus
/// `sum_t (L D)[:, t] L[j, t]` over the earlier columns, four rows at a time; its pivot checked
/// at once; then `L[:, j] = (L D)[:, j] / d_j`.
#[inline(always)]
fn factor_block(ld: &mut [f64], lb: &mut [f64], m: usize, d: &mut [f64], dinv: &mut [f64]) -> bool {
    for (j, (dj, dij)) in d.iter_mut().zip(dinv.iter_mut()).enumerate() {
        let (prev, rest) = ld.split_at_mut(j * m);
        let (lprev, lrest) = lb.split_at_mut(j * m);
        let col = &mut rest[..m];
        let mut r = j;
        while r + 4 <= m {
            let mut acc: [f64; 4] = col[r..r + 4].try_into().expect("4");
            for t in 0..j {
                let (x, l) = (&prev[t * m + r..t * m + r + 4], lprev[t * m + j]);
                for q in 0..4 {
                    acc[q] -= x[q] * l;
                }
            }
            col[r..r + 4].copy_from_slice(&acc);
            r += 4;
        }
        for r in r..m {
            let mut v = col[r];
            for t in 0..j {
                v -= prev[t * m + r] * lprev[t * m + j];
            }
            col[r] = v;
        }
        let pivot = col[j];
        if pivot == 0.0 || !pivot.is_finite() {
            return false;
        }
        let di = 1.0 / pivot;
        (*dj, *dij) = (pivot, di);
        for (l, &v) in lrest[j + 1..m].iter_mut().zip(&col[j + 1..]) {
            *l = l_entry(v, di);
        }
    }
    true
}

/// An entry of L from its `L D` value and the pivot's reciprocal: an exact zero stays zero
/// (not `0 * inf` after a subnormal pivot), as the up-looking factorization skips it.
#[inline(always)]
fn l_entry(v: f64, dinv: f64) -> f64 {
    if v == 0.0 {
        0.0
    } else {
        v * dinv
    }
}

/// `cur[rel[r] + ms rel[c]] -= sum_t (L D)_d[r, t] L_d[c, t]` for the block rows `c in a..b`,
/// `r in c..` of a descendant (`ldd`, `ld`: md rows by columns), four rows at a time.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn apply_update(ldd: &[f64], ld: &[f64], md: usize, rel: &[u32], a: usize, b: usize, cur: &mut [f64], ms: usize) {
    let wd = ldd.len() / md;
    let rows4 = |r: usize, c: usize| {
        let mut acc = [0.0f64; 4];
        for t in 0..wd {
            let (x, lct) = (&ldd[t * md + r..t * md + r + 4], ld[t * md + c]);
            for q in 0..4 {
                acc[q] += x[q] * lct;
            }
        }
        acc
    };
    for c in a..b {
        let tc = rel[c - a] as usize;
        let target = &mut cur[tc * ms..(tc + 1) * ms];
        let mut r = c;
        while r + 4 <= md {
            let acc = rows4(r, c);
            for (q, &tr) in rel[r - a..r - a + 4].iter().enumerate() {
                target[tr as usize] -= acc[q];
            }
            r += 4;
        }
        if r < md && md >= 4 {
            // the last rows: the four rows ending at md, those before r left out
            let r0 = md - 4;
            let acc = rows4(r0, c);
            for q in r - r0..4 {
                target[rel[r0 + q - a] as usize] -= acc[q];
            }
        } else {
            for r in r..md {
                let v: f64 = (0..wd).map(|t| ldd[t * md + r] * ld[t * md + c]).sum();
                target[rel[r - a] as usize] -= v;
            }
        }
    }
}

/// One line of a triangular solve for W right-hand sides: `x_k -= sum_old l x` (two partial
/// sums, then the odd entry), then `x_k -= l x` for each new entry in order, then the
/// neighbour's `x_k -= l prev` (`prev`: the unknown the previous line finished, in registers;
/// `l` zero if the line has none). Returns x_k.
#[inline(always)]
fn solve_line<const W: usize>(
    t: &Tri,
    k: usize,
    x: &mut [f64],
    stride: usize,
    off: usize,
    prev: &[f64; W],
) -> [f64; W] {
    let [p0, ps, p1] = t.line[k].map(|v| v as usize);
    let (old_i, new_i) = t.idx[p0..p1].split_at(ps - p0);
    let (old_v, new_v) = t.val[p0..p1].split_at(ps - p0);
    let mut acc = [[0.0f64; W]; 2];
    let (ci, cv) = (old_i.chunks_exact(2), old_v.chunks_exact(2));
    let (ri, rv) = (ci.remainder(), cv.remainder());
    for (i2, v2) in ci.zip(cv) {
        for l in 0..2 {
            let xi = lanes::<W>(x, i2[l] as usize * stride + off);
            for w in 0..W {
                acc[l][w] += v2[l] * xi[w];
            }
        }
    }
    let mut s = [0.0f64; W];
    for w in 0..W {
        s[w] = acc[0][w] + acc[1][w];
    }
    for (&i, &v) in ri.iter().zip(rv) {
        let xi = lanes::<W>(x, i as usize * stride + off);
        for w in 0..W {
            s[w] += v * xi[w];
        }
    }
    let xk = lanes::<W>(x, k * stride + off);
    for w in 0..W {
        s[w] = xk[w] - s[w];
    }
    for (&i, &v) in new_i.iter().zip(new_v) {
        let xi = lanes::<W>(x, i as usize * stride + off);
        for w in 0..W {
            s[w] -= v * xi[w];
        }
    }
    let v = t.nbv[k];
    for w in 0..W {
        s[w] -= v * prev[w];
    }
    x[k * stride + off..][..W].copy_from_slice(&s);
    s
}

/// The W values of a right-hand side block at `at` (row times stride plus lane). For one
/// right-hand side with one bounds check: `x[at..][..1]` made two per entry, and the single
/// solve ran 13 % more instructions (callgrind, `paquad bench`); for several, as
/// `x[at..][..W]` (`x[at..at + W]` measured 6 % slower for eight, `ldl_min block8`). The same
/// arithmetic either way, so the same bits.
#[inline(always)]
fn lanes<const W: usize>(x: &[f64], at: usize) -> &[f64; W] {
    if W == 1 {
        x[at..at + W].try_into().expect("W lanes")
    } else {
        x[at..][..W].try_into().expect("W lanes")
    }
}

/// The entries of a solve order whose value in the blocks `l` is not zero, in one branch-free
/// pass over all lines (every entry is written, the count advances past the nonzero ones; a
/// loop per line measured 35 % slower, its exits mispredicted), then the lines' bounds.
fn compact_order(o: &SolveOrder, l: &[f64], t: &mut Tri, cum: &mut Vec<u32>) {
    let (n, total) = (o.split.len(), o.idx.len());
    t.line.resize(n, [0; 3]);
    t.nbv.clear();
    t.nbv.extend(o.nb.iter().map(|&s| if s == NO_NB { 0.0 } else { l[s as usize] }));
    t.idx.resize(total, 0);
    t.val.resize(total, 0.0);
    cum.resize(total + 1, 0);
    // one pass over all lines; `cum[e]`: the entries kept before entry e
    let mut q = 0usize;
    for ((&i, &s), c) in o.idx.iter().zip(&o.src).zip(cum.iter_mut()) {
        let v = l[s as usize];
        *c = q as u32;
        t.idx[q] = i;
        t.val[q] = v;
        q += (v != 0.0) as usize;
    }
    cum[total] = q as u32;
    // each line starts where the previous one ends
    let mut start = 0;
    for ((line, &os), &oe) in t.line.iter_mut().zip(&o.split).zip(&o.p[1..]) {
        let end = cum[oe];
        *line = [start, cum[os], end];
        start = end;
    }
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
        let (cp, ri) = sorted_csc(n, &e);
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

/// Row `k`'s walk up the elimination tree from `i` (Davis' `ldl_symbolic`): every column met
/// and not yet flagged for `k` gains an entry (row `k` of L); a root met gets `k` as its parent.
fn count_path(mut i: usize, k: usize, parent: &mut [usize], flag: &mut [usize], lnz: &mut [usize]) {
    while flag[i] != k {
        if parent[i] == NONE {
            parent[i] = k;
        }
        lnz[i] += 1;
        flag[i] = k;
        i = parent[i];
    }
}

/// Column pointers and row indices of sorted `(column, row, _)` entries of an `n x n` matrix.
fn sorted_csc<T>(n: usize, e: &[(usize, usize, T)]) -> (Vec<usize>, Vec<u32>) {
    let mut cp = vec![0usize; n + 1];
    for &(c, _, _) in e {
        cp[c + 1] += 1;
    }
    for c in 0..n {
        cp[c + 1] += cp[c];
    }
    (cp, e.iter().map(|x| x.1 as u32).collect())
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

    /// A random frame-like pencil: `nodes` nodes of six DoFs, a chain plus links `i - (7 i + 3)
    /// mod nodes`, every link and node a dense 6 x 6 block with every fifth entry an exact zero
    /// (K and M on one pattern, diagonally dominant: both positive definite).
    fn random_pencil(nodes: usize, seed: u64) -> (SparseColMat<usize, f64>, SparseColMat<usize, f64>) {
        let n = 6 * nodes;
        let mut links: Vec<(usize, usize)> = (0..nodes).map(|i| (i, i)).collect();
        links.extend((1..nodes).map(|i| (i - 1, i)));
        links.extend((0..nodes).map(|i| (i, (7 * i + 3) % nodes)).filter(|&(a, b)| a != b));
        let mut e = std::collections::BTreeMap::new();
        let r = super::super::lanczos::start_vector(72 * links.len(), seed);
        for (l, &(a, b)) in links.iter().enumerate() {
            for p in 0..6 {
                for q in 0..6 {
                    let (i, j) = (6 * a + p, 6 * b + q);
                    let t = 72 * l + 12 * p + 2 * q;
                    let zero = (t / 2) % 5 == 0 && i != j;
                    let (k, m) = if zero { (0.0, 0.0) } else { (r[t] - 1.0, 0.1 * (r[t + 1] - 1.0)) };
                    let (k, m) = if i == j { (80.0 + k, 8.0 + m) } else { (k, m) };
                    e.insert((i.min(j), i.max(j)), (k, m));
                }
            }
        }
        let (mut tk, mut tm) = (Vec::new(), Vec::new());
        for (&(i, j), &(k, m)) in &e {
            tk.push(Triplet::new(i, j, k));
            tm.push(Triplet::new(i, j, m));
            if i != j {
                tk.push(Triplet::new(j, i, k));
                tm.push(Triplet::new(j, i, m));
            }
        }
        let k = SparseColMat::try_new_from_triplets(n, n, &tk).unwrap();
        let m = SparseColMat::try_new_from_triplets(n, n, &tm).unwrap();
        (k, m)
    }

    /// The AVX2 copies of the factorization and of the block solve, and the AVX-512 copy of
    /// the factorization where the CPU has it ([`super::super::simd`]), give the bits of the
    /// baseline ones, on random pencils, definite and indefinite, and 1
    /// to 10 right-hand sides (every lane width of the block solve).
    #[cfg(any(target_arch = "x86", target_arch = "x86_64"))]
    #[test]
    fn the_avx2_factor_and_block_solve_give_the_baseline_bits() {
        if !super::super::simd::cpu_has_avx2() {
            eprintln!("no AVX2 on this CPU: only the baseline copies exist to run");
            return;
        }
        let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        for (nodes, seed) in [(9, 1), (23, 2), (40, 3)] {
            let (k, m) = random_pencil(nodes, seed);
            let n = k.ncols();
            let perm = amd(k.symbolic());
            let p = PermutedPencil::new(&k, &m, &perm);
            let sym = LdlSymbolic::new(n, &p.cp, &p.ri);
            for tau in [0.5, -10.0] {
                let (mut base, mut fast) = (LdlFactor::default(), LdlFactor::default());
                let ok = base.factor_body(&sym, &p.cp, &p.ri, &p.upper_end, &p.kx, &p.mx, 1.0, tau);
                // SAFETY: the CPU has AVX2 (checked above)
                let ok_fast = unsafe { fast.factor_avx2(&sym, &p.cp, &p.ri, &p.upper_end, &p.kx, &p.mx, 1.0, tau) };
                assert!(ok && ok_fast, "nodes {nodes} tau {tau}");
                // tau = -10: K - 10 M has pivots of both signs
                assert!(base.d.iter().any(|&d| d > 0.0));
                assert_eq!(tau < 0.0, base.d.iter().any(|&d| d < 0.0), "nodes {nodes} tau {tau}");
                for (a, b) in [(&base.ld, &fast.ld), (&base.l, &fast.l), (&base.d, &fast.d), (&base.dinv, &fast.dinv)] {
                    assert_eq!(bits(a), bits(b), "nodes {nodes} tau {tau}");
                }
                if super::super::simd::cpu_has_avx512() {
                    let mut wide = LdlFactor::default();
                    // SAFETY: the CPU has the AVX-512 set (checked just now)
                    let ok_wide =
                        unsafe { wide.factor_avx512(&sym, &p.cp, &p.ri, &p.upper_end, &p.kx, &p.mx, 1.0, tau) };
                    assert!(ok_wide);
                    for (a, b) in
                        [(&base.ld, &wide.ld), (&base.l, &wide.l), (&base.d, &wide.d), (&base.dinv, &wide.dinv)]
                    {
                        assert_eq!(bits(a), bits(b), "AVX-512: nodes {nodes} tau {tau}");
                    }
                }
                base.compact(&sym);
                fast.compact(&sym);
                for nrhs in 1..=10 {
                    let x0 = super::super::lanczos::start_vector(n * nrhs, seed + nrhs as u64);
                    let (mut xb, mut xf) = (x0.clone(), x0);
                    base.solve_compact_block_body(&mut xb, nrhs);
                    // SAFETY: as above
                    unsafe { fast.solve_compact_block_avx2(&mut xf, nrhs) };
                    assert_eq!(bits(&xb), bits(&xf), "nodes {nodes} tau {tau} nrhs {nrhs}");
                }
            }
        }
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
            let (cp, ri) = sorted_csc(n, &e);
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
