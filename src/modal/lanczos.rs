//! Sparse route: shift-invert Lanczos in the M inner product with full reorthogonalization.
//!
//! With `A = K - sigma M` (sparse `L D L^T`, [`super::ldl`], AMD ordering), the operator
//! `Op = A^-1 M` is self-adjoint in the M inner product and has eigenvalues
//! `theta = 1 / (lambda - sigma)`: the lowest `lambda` are its largest `theta`. The Lanczos
//! basis is kept M-orthonormal (the three-term recurrence, then classical Gram-Schmidt against
//! all previous vectors, a second pass only when the first shrank the vector: twice is enough),
//! the tridiagonal matrix is diagonalized (implicit QL, last row of the eigenvectors only) at
//! steps predicted from the decay of the residuals, and a Ritz pair counts as
//! converged when its residual `|beta_m s_mi| <= TOL |theta_i|` ([`VALUE_TOL`] when no
//! vectors are wanted).
//!
//! With a [`WarmStart`], `sigma` is the study's shift ([`WarmStart::shift`], 0.8 of the
//! nominal design's lowest eigenvalue) whenever `K - sigma M` is positive definite (every
//! pivot positive: no eigenvalue below sigma). Otherwise `sigma = 0` unless zero modes are
//! allowed or K is not positive definite; then `sigma = -1e-8 * max_i K_ii/M_ii`, so
//! `K - sigma M` is positive definite for any positive semidefinite K. An opt-in block
//! variant ([`super::block`], a start block of b fixed sums of the nominal modes, on the gap
//! route and on the positive definite shift, with multi-RHS solves) measured slower on the
//! PaQuad for every b tried (2-4, 8): see there. Hand-written because faer's `partial_self_adjoint_eigen`
//! works in the Euclidean inner product (it needs a Cholesky of M and a dimension above 64)
//! and this variant measured 3x faster (RUST-NOTES.md).
//!
//! After convergence a Sturm count (the inertia of `K - mu M`, `mu` just above the highest
//! eigenvalue found) makes sure that no eigenvalue below it was missed, which a single-vector
//! Lanczos can do for multiple eigenvalues (the NAFEMS FV2 double cross has a 6-fold one);
//! if one was, the iteration is redone with more pairs wanted.
//!
//! With a [`WarmStart::gap_shift`] the solve first tries the gap route ([`gap_route`]): one
//! indefinite factor of `K - sigma M` with sigma in the nominal gap between `lambda_nev` and
//! `lambda_nev+1`. Its negative pivots count the eigenvalues below sigma (Sylvester's law of
//! inertia), the Lanczos converges exactly that many negative `theta` (the wanted pairs), and
//! the count is the Sturm check: one factorization instead of two. On the PaQuad this does not
//! cut the steps (22.5-22.7 against 22.8): the spectrum below the gap spans a factor of four,
//! so only `lambda_nev` lands at the far end; the lowest pair maps to `theta ~ -3e-6`, 3 % of
//! the operator's spread (`-2e-5` to `8e-5` at the nominal design) from the unwanted cluster
//! at `0+`, and its two values 5e-5 of the spread apart (2.7 % from `0.8 lambda_1`, at the
//! top of the spectrum).

use std::borrow::Cow;
use std::sync::Arc;

use faer::dyn_stack::{MemBuffer, MemStack};
use faer::linalg::cholesky::llt::factor::LltRegularization;
use faer::sparse::linalg::cholesky::{factorize_symbolic_cholesky, SymbolicCholesky, SymbolicCholeskyRaw};

use super::ldl::{Ldl, OrderingCache};
use faer::linalg::matmul::matmul;
use faer::sparse::{SparseColMat, SymbolicSparseColMat};
use faer::{Accum, Conj, Mat, MatMut, MatRef, Par, Side};

use super::{check_zero_modes, lambda_scale, Eigen, ModalError, ZERO_TOL};

/// Relative residual tolerance of a converged Ritz pair when mode shapes are wanted.
pub const TOL: f64 = 1e-12;
/// Relative residual tolerance when only eigenvalues are wanted: a Ritz value's error is
/// bounded by `residual^2 / gap` (Kato-Temple; for a cluster of closer eigenvalues, with the
/// gap to the rest of the spectrum), so a relative residual of 1e-8 leaves an error below
/// 1e-12 relative wherever the relative gap to the next eigenvalue exceeds 1e-4: a hundredth
/// of the 1e-10 to which the frequencies must agree with the dense route (tested). (It was
/// 1e-10; 1e-8 saves 2.6 of 27.5 Lanczos steps per PaQuad evaluation.)
pub const VALUE_TOL: f64 = 1e-8;

/// A numeric sparse Cholesky factor `A = L L^T` (with its symbolic part).
pub struct SparseLlt {
    symbolic: Arc<SymbolicCholesky<usize>>,
    values: Vec<f64>,
}

impl SparseLlt {
    /// Solve `A x = b` in place.
    pub fn solve_in_place(&self, x: &mut [f64]) {
        let mut work = Vec::new();
        self.solve_in_place_with(x, &mut work);
    }

    /// [`SparseLlt::solve_in_place`] with a reusable work vector. A simplicial factor (the
    /// case of frame models, whose factors are very sparse) is solved by a direct loop over
    /// its columns: `x <- P^T L^-T L^-1 P x`, the same operations as faer's generic routine
    /// without its per-call scratch allocation and dispatch (a 316-DoF solve took 5 us that
    /// way, 2-3x the flop count); a supernodal one by faer.
    pub fn solve_in_place_with(&self, x: &mut [f64], work: &mut Vec<f64>) {
        let n = x.len();
        if let SymbolicCholeskyRaw::Simplicial(s) = self.symbolic.raw() {
            let (cp, ri, v) = (s.col_ptr(), s.row_idx(), self.values.as_slice());
            work.clear();
            match self.symbolic.perm() {
                Some(perm) => work.extend(perm.arrays().0.iter().map(|&f| x[f])),
                None => work.extend_from_slice(x),
            }
            let y = work.as_mut_slice();
            // L y' = y (diagonal first in each column)
            for j in 0..n {
                let p0 = cp[j];
                let yj = y[j] / v[p0];
                y[j] = yj;
                for p in p0 + 1..cp[j + 1] {
                    y[ri[p]] -= v[p] * yj;
                }
            }
            // L^T z = y'
            for j in (0..n).rev() {
                let p0 = cp[j];
                let mut t = y[j];
                for p in p0 + 1..cp[j + 1] {
                    t -= v[p] * y[ri[p]];
                }
                y[j] = t / v[p0];
            }
            match self.symbolic.perm() {
                Some(perm) => perm.arrays().1.iter().zip(x.iter_mut()).for_each(|(&i, xi)| *xi = y[i]),
                None => x.copy_from_slice(y),
            }
            return;
        }
        let llt = faer::sparse::linalg::cholesky::LltRef::new(&self.symbolic, &self.values);
        let mut buf = MemBuffer::new(self.symbolic.solve_in_place_scratch::<f64>(1, Par::Seq));
        let rhs = MatMut::from_column_major_slice_mut(x, n, 1);
        llt.solve_in_place_with_conj(Conj::No, rhs, Par::Seq, MemStack::new(&mut buf));
    }
}

/// Sparse Cholesky of an SPD matrix (lower triangle used), reusing `symbolic` when given.
pub fn sparse_llt(a: &SparseColMat<usize, f64>, symbolic: Option<&Arc<SymbolicCholesky<usize>>>) -> Option<SparseLlt> {
    let symbolic = match symbolic {
        Some(s) => s.clone(),
        None => Arc::new(
            factorize_symbolic_cholesky(a.symbolic(), Side::Lower, Default::default(), Default::default()).ok()?,
        ),
    };
    let mut values = vec![0.0f64; symbolic.len_val()];
    let mut buf = MemBuffer::new(symbolic.factorize_numeric_llt_scratch::<f64>(Par::Seq, Default::default()));
    symbolic
        .factorize_numeric_llt(
            &mut values,
            a.as_ref(),
            Side::Lower,
            LltRegularization::default(),
            Par::Seq,
            MemStack::new(&mut buf),
            Default::default(),
        )
        .ok()?;
    if values.iter().any(|v| !v.is_finite()) {
        return None;
    }
    Some(SparseLlt { symbolic, values })
}

/// Solve `K u = f` for SPD K by sparse Cholesky; `None` if K is not positive definite.
pub fn solve_spd(k: &SparseColMat<usize, f64>, f: &[f64]) -> Option<Vec<f64>> {
    let llt = sparse_llt(k, None)?;
    let mut x = f.to_vec();
    llt.solve_in_place(&mut x);
    Some(x)
}

/// K and M on one pattern: borrowed if they already share it (what
/// [`super::ReducedSystem`] builds), else both on the union pattern.
fn union_pattern<'a>(
    k: &'a SparseColMat<usize, f64>,
    m: &'a SparseColMat<usize, f64>,
) -> (Cow<'a, SparseColMat<usize, f64>>, Cow<'a, SparseColMat<usize, f64>>) {
    if k.symbolic().col_ptr() == m.symbolic().col_ptr() && k.symbolic().row_idx() == m.symbolic().row_idx() {
        (Cow::Borrowed(k), Cow::Borrowed(m))
    } else {
        (Cow::Owned(shifted(k, m, 0.0)), Cow::Owned(shifted(m, k, 0.0)))
    }
}

/// The same matrix without its explicitly stored zeros (row order kept).
pub fn drop_zeros(a: &SparseColMat<usize, f64>) -> SparseColMat<usize, f64> {
    let (cp, ri, v) = (a.symbolic().col_ptr(), a.symbolic().row_idx(), a.val());
    let mut ncp = Vec::with_capacity(cp.len());
    let mut nri = Vec::with_capacity(ri.len());
    let mut nv = Vec::with_capacity(v.len());
    ncp.push(0);
    for j in 0..a.ncols() {
        for p in cp[j]..cp[j + 1] {
            if v[p] != 0.0 {
                nri.push(ri[p]);
                nv.push(v[p]);
            }
        }
        ncp.push(nri.len());
    }
    SparseColMat::new(SymbolicSparseColMat::new_checked(a.nrows(), a.ncols(), ncp, None, nri), nv)
}

/// `y = A x` for a symmetric sparse matrix storing both triangles, by rows (column j of A is
/// its row j): one independent dot product per entry of y, no scattered stores.
pub fn matvec_symmetric(a: &SparseColMat<usize, f64>, x: &[f64], y: &mut [f64]) {
    let (cp, ri, v) = (a.symbolic().col_ptr(), a.symbolic().row_idx(), a.val());
    for (j, yj) in y.iter_mut().enumerate() {
        let (p0, p1) = (cp[j], cp[j + 1]);
        *yj = ri[p0..p1].iter().zip(&v[p0..p1]).map(|(&i, &a)| a * x[i]).sum();
    }
}

/// `y = A x` for a sparse matrix storing both triangles.
pub fn matvec(a: &SparseColMat<usize, f64>, x: &[f64], y: &mut [f64]) {
    let (cp, ri, v) = (a.symbolic().col_ptr(), a.symbolic().row_idx(), a.val());
    y.iter_mut().for_each(|e| *e = 0.0);
    for j in 0..a.ncols() {
        let xj = x[j];
        if xj != 0.0 {
            for p in cp[j]..cp[j + 1] {
                y[ri[p]] += v[p] * xj;
            }
        }
    }
}

/// `K + tau M` on the union pattern (columns merged; row indices are sorted in faer CSC).
pub fn shifted(k: &SparseColMat<usize, f64>, m: &SparseColMat<usize, f64>, tau: f64) -> SparseColMat<usize, f64> {
    let n = k.ncols();
    if k.symbolic().col_ptr() == m.symbolic().col_ptr() && k.symbolic().row_idx() == m.symbolic().row_idx() {
        // one pattern (what ReducedSystem builds): entry by entry
        let val = k.val().iter().zip(m.val()).map(|(a, b)| a + tau * b).collect();
        return SparseColMat::new(k.symbolic().to_owned().expect("allocation"), val);
    }
    let (kc, kr, kv) = (k.symbolic().col_ptr(), k.symbolic().row_idx(), k.val());
    let (mc, mr, mv) = (m.symbolic().col_ptr(), m.symbolic().row_idx(), m.val());
    let mut cp = Vec::with_capacity(n + 1);
    let mut ri = Vec::with_capacity(kv.len() + mv.len());
    let mut val = Vec::with_capacity(kv.len() + mv.len());
    cp.push(0);
    for j in 0..n {
        let (mut p, mut q) = (kc[j], mc[j]);
        while p < kc[j + 1] || q < mc[j + 1] {
            let rk = if p < kc[j + 1] { kr[p] } else { usize::MAX };
            let rm = if q < mc[j + 1] { mr[q] } else { usize::MAX };
            if rk == rm {
                ri.push(rk);
                val.push(kv[p] + tau * mv[q]);
                p += 1;
                q += 1;
            } else if rk < rm {
                ri.push(rk);
                val.push(kv[p]);
                p += 1;
            } else {
                ri.push(rm);
                val.push(tau * mv[q]);
                q += 1;
            }
        }
        cp.push(ri.len());
    }
    let sym = SymbolicSparseColMat::new_checked(n, n, cp, None, ri);
    SparseColMat::new(sym, val)
}

/// Shift-invert Lanczos solver. Holds the work buffers of its `L D L^T` factorizations
/// ([`super::ldl`]) and the AMD ordering of the last pattern for reuse across calls; nothing it
/// keeps changes a result (the ordering is a function of the pattern, the factors are computed
/// from the matrices at hand).
#[derive(Default)]
pub struct ShiftInvert {
    main: Ldl,
    aux: Ldl,
    ordering: OrderingCache,
    m_nz: CompactSym,
    /// Lanczos steps taken by the last call.
    pub last_steps: usize,
    /// Nonzeros below the diagonal of the last factor of `K - sigma M`.
    pub last_nnz_l: usize,
    /// What the block route ([`super::block`]) did in the last call.
    pub last_block: BlockUse,
    /// What the gap shift ([`WarmStart::gap_shift`]) did in the last call.
    pub last_gap: GapUse,
}

/// What the block route did in one eigen-solve.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum BlockUse {
    /// No start block (or one of the wrong size): the single-vector route only.
    #[default]
    NotTried,
    /// Its result, confirmed by the Sturm count.
    Accepted,
    /// It did not converge (or met a nearly dependent block): the single-vector route ran.
    Unconverged,
    /// It converged but the Sturm count found an eigenvalue it missed: the single-vector
    /// route with deflation ran.
    Rejected,
}

impl ShiftInvert {
    /// A solver with empty buffers.
    pub fn new() -> Self {
        Self::default()
    }

    /// Lowest `nev` eigenpairs of `K phi = lambda M phi` (reduced matrices, both triangles).
    pub fn eigen(
        &mut self,
        k: &SparseColMat<usize, f64>,
        m: &SparseColMat<usize, f64>,
        nev: usize,
        want_vectors: bool,
        max_rigid_modes: usize,
    ) -> Result<Eigen, ModalError> {
        self.eigen_from(k, m, nev, want_vectors, max_rigid_modes, None)
    }

    /// [`ShiftInvert::eigen`] with the Lanczos started from a [`WarmStart`] (a vector fixed per
    /// study, built from the nominal design's modes) when its size matches; from the
    /// deterministic pseudo-random vector otherwise. The start vector only changes how fast
    /// the iteration converges: the convergence test, the Sturm check and the deflation are the
    /// same, so no eigenvalue can be missed either way, and the result depends only on the
    /// matrices and the start (never on what was solved before or on the thread).
    pub fn eigen_from(
        &mut self,
        k: &SparseColMat<usize, f64>,
        m: &SparseColMat<usize, f64>,
        nev: usize,
        want_vectors: bool,
        max_rigid_modes: usize,
        warm: Option<&WarmStart>,
    ) -> Result<Eigen, ModalError> {
        let n = k.ncols();
        let start = match warm.filter(|w| w.vector.len() == n) {
            Some(w) => Start {
                vector: Some(&w.vector),
                block: (!w.block.is_empty()).then_some(w.block.as_slice()),
                shift: w.shift,
                gap_shift: w.gap_shift,
                gap_nev: w.gap_nev,
            },
            None => Start::default(),
        };
        if nev.min(n) == 0 {
            return Ok(Eigen { values: vec![], vectors: want_vectors.then(|| Mat::zeros(n, 0)) });
        }
        // every factor uses one ordering and one symbolic analysis, of the union pattern
        let (ku, mu) = union_pattern(k, m);
        let perm = self.ordering.get(ku.symbolic()).to_vec();
        let ok = self.main.set_perm(&perm);
        debug_assert!(ok, "AMD returns a permutation");
        self.main.analyze(&ku, &mu);
        self.aux.clone_from(&self.main);
        // M without stored zeros for the products of the Lanczos steps (reused buffers)
        let mut m_buf = std::mem::take(&mut self.m_nz);
        m_buf.set(m);
        let mut pencil =
            SparsePencil { k: &ku, m: &mu, m_nz: &m_buf, main: &mut self.main, aux: &mut self.aux, perm: &perm };
        let out = eigen_pencil(&mut pencil, nev, want_vectors, max_rigid_modes, start);
        self.m_nz = m_buf;
        let (eig, stats) = out?;
        self.last_steps = stats.steps;
        self.last_nnz_l = stats.nnz_l;
        self.last_block = stats.block;
        self.last_gap = stats.gap;
        Ok(eig)
    }

    /// Number of eigenvalues of `K phi = lambda M phi` below `mu`: the number of negative
    /// pivots of `K - mu M = L D L^T` (Sylvester's law of inertia; the Sturm sequence check of
    /// FE eigensolvers, Bathe, Finite Element Procedures, 11.4.3), with the ordering of the
    /// last [`ShiftInvert::eigen`] call if the size matches (AMD of the union pattern
    /// otherwise). If a pivot is exactly zero or not finite (mu on an eigenvalue), mu is moved
    /// up by a relative 1e-9 and tried again.
    pub fn count_below(
        &mut self,
        k: &SparseColMat<usize, f64>,
        m: &SparseColMat<usize, f64>,
        mu: f64,
    ) -> Result<usize, ModalError> {
        let (ku, mu_u) = union_pattern(k, m);
        if !self.aux.set_perm(self.ordering.get(ku.symbolic())) {
            return Err(ModalError::NonFinite);
        }
        self.aux.analyze(&ku, &mu_u);
        self.count_below_analyzed(&ku, &mu_u, mu)
    }

    fn count_below_analyzed(
        &mut self,
        k: &SparseColMat<usize, f64>,
        m: &SparseColMat<usize, f64>,
        mu: f64,
    ) -> Result<usize, ModalError> {
        let m_nz = CompactSym::default();
        let mut pencil = SparsePencil { k, m, m_nz: &m_nz, main: &mut self.main, aux: &mut self.aux, perm: &[] };
        count_below(&mut pencil, mu)
    }
}

/// What the shift-invert Lanczos needs of a matrix pencil `(K, M)` of order n: the `L D L^T`
/// of `K + tau M` (the operator, solved at every step), of M (its positive-definiteness) and of
/// `K - mu M` (the Sturm count), and products with M. [`ShiftInvert`] implements it on any
/// pair of sparse matrices; [`super::evaluator`] on a structure cached per model topology, in
/// the factor's own ordering (vectors then live in that ordering).
pub(crate) trait Pencil {
    /// Order n.
    fn n(&self) -> usize;
    /// `max_i K_ii / M_ii` over the DoFs with positive mass (1 if none): [`lambda_scale`].
    fn lambda_scale(&self) -> f64;
    /// Whether M is positive definite (every pivot of its `L D L^T` positive).
    fn mass_positive_definite(&mut self) -> bool;
    /// Factor `K + tau M` as the operator; whether it is positive definite.
    fn factor_operator(&mut self, tau: f64) -> bool;
    /// Nonzeros below the diagonal of the operator's factor.
    fn nnz_l(&self) -> usize;
    /// `x <- (K + tau M)^-1 x` with the operator's factor; `work` is scratch.
    fn solve(&self, x: &mut [f64], work: &mut Vec<f64>);
    /// `y = M x`.
    fn m_matvec(&self, x: &[f64], y: &mut [f64]);
    /// `X <- (K + tau M)^-1 X` for `nrhs` right-hand sides stored row-interleaved
    /// (`x[i * nrhs + k]`: row i in the pencil's order, right-hand side k). The default solves
    /// them one by one with [`Pencil::solve`] (the same result, column by column).
    fn solve_block(&self, x: &mut [f64], nrhs: usize) {
        let n = self.n();
        let mut col = vec![0.0; n];
        let mut work = Vec::new();
        for k in 0..nrhs {
            col.iter_mut().enumerate().for_each(|(i, v)| *v = x[i * nrhs + k]);
            self.solve(&mut col, &mut work);
            col.iter().enumerate().for_each(|(i, v)| x[i * nrhs + k] = *v);
        }
    }
    /// `Y = M X` for `nrhs` vectors stored row-interleaved as in [`Pencil::solve_block`]; the
    /// default applies [`Pencil::m_matvec`] column by column.
    fn m_matvec_block(&self, x: &[f64], y: &mut [f64], nrhs: usize) {
        let n = self.n();
        let (mut col, mut out) = (vec![0.0; n], vec![0.0; n]);
        for k in 0..nrhs {
            col.iter_mut().enumerate().for_each(|(i, v)| *v = x[i * nrhs + k]);
            self.m_matvec(&col, &mut out);
            out.iter().enumerate().for_each(|(i, v)| y[i * nrhs + k] = *v);
        }
    }
    /// The number of negative pivots of `K - mu M`, or `None` if a pivot is zero or not
    /// finite (the operator's factor is kept).
    fn inertia(&mut self, mu: f64) -> Option<usize>;
    /// Factor `K + tau M` as the operator, indefinite allowed (`L D L^T` without pivoting);
    /// its number of negative pivots, or `None` if a pivot is zero, not finite or tiny
    /// ([`guarded_inertia`]: the solves would not be trustworthy).
    fn factor_indefinite(&mut self, tau: f64) -> Option<usize>;
}

/// Smallest pivot magnitude, relative to the same diagonal entry of `K + tau M`, accepted in
/// an indefinite operator factor ([`Pencil::factor_indefinite`]): a pivot far below its
/// diagonal entry comes out of cancellation, and the solves with it lose accuracy. (The
/// PaQuad's factors, definite or not, keep `|d_i| / |A_ii|` above 1e-4.)
pub const PIVOT_TOL: f64 = 1e-8;

/// The number of negative pivots `d` if every one is finite and at least `PIVOT_TOL` of its
/// diagonal entry `a_ii` of the factored matrix in magnitude (given in the factor's order).
pub(crate) fn guarded_inertia(d: &[f64], a_diag: impl Iterator<Item = f64>) -> Option<usize> {
    let ok = d.iter().zip(a_diag).all(|(v, a)| v.is_finite() && v.abs() >= PIVOT_TOL * a.abs() && *v != 0.0);
    ok.then(|| d.iter().filter(|&&v| v < 0.0).count())
}

/// [`Pencil`] on sparse K and M sharing one pattern, with [`Ldl`] factors ordered and analyzed
/// for it.
struct SparsePencil<'a> {
    k: &'a SparseColMat<usize, f64>,
    m: &'a SparseColMat<usize, f64>,
    m_nz: &'a CompactSym,
    main: &'a mut Ldl,
    aux: &'a mut Ldl,
    /// The factors' ordering (column `perm[k]` of K is pivot k); empty when only Sturm counts
    /// are made.
    perm: &'a [usize],
}

impl Pencil for SparsePencil<'_> {
    fn n(&self) -> usize {
        self.k.ncols()
    }
    fn lambda_scale(&self) -> f64 {
        lambda_scale(self.k, self.m)
    }
    fn mass_positive_definite(&mut self) -> bool {
        self.aux.factor_combination(self.k, self.m, 0.0, 1.0) && self.aux.d().iter().all(|&d| d > 0.0)
    }
    fn factor_operator(&mut self, tau: f64) -> bool {
        self.main.factor_combination(self.k, self.m, 1.0, tau) && self.main.d().iter().all(|&d| d > 0.0)
    }
    fn nnz_l(&self) -> usize {
        self.main.nnz_l()
    }
    fn solve(&self, x: &mut [f64], work: &mut Vec<f64>) {
        self.main.solve_in_place(x, work);
    }
    fn m_matvec(&self, x: &[f64], y: &mut [f64]) {
        self.m_nz.matvec(x, y);
    }
    fn inertia(&mut self, mu: f64) -> Option<usize> {
        self.aux.factor_combination(self.k, self.m, 1.0, -mu).then(|| self.aux.d().iter().filter(|&&d| d < 0.0).count())
    }
    fn factor_indefinite(&mut self, tau: f64) -> Option<usize> {
        if !self.main.factor_combination(self.k, self.m, 1.0, tau) {
            return None;
        }
        let (kd, md) = (diagonal(self.k), diagonal(self.m));
        if self.perm.len() != kd.len() {
            return None;
        }
        guarded_inertia(self.main.d(), self.perm.iter().map(|&o| kd[o] + tau * md[o]))
    }
}

/// The diagonal of a sparse matrix (zeros where not stored).
fn diagonal(a: &SparseColMat<usize, f64>) -> Vec<f64> {
    let (cp, ri, v) = (a.symbolic().col_ptr(), a.symbolic().row_idx(), a.val());
    (0..a.ncols()).map(|j| (cp[j]..cp[j + 1]).find(|&p| ri[p] == j).map_or(0.0, |p| v[p])).collect()
}

/// Number of eigenvalues below `mu` (Sturm count, [`ShiftInvert::count_below`]); if a pivot is
/// exactly zero or not finite (mu on an eigenvalue), mu moves up by a relative 1e-9 and the
/// count is tried again.
pub(crate) fn count_below<P: Pencil>(p: &mut P, mu: f64) -> Result<usize, ModalError> {
    let mut mu = mu;
    for _ in 0..3 {
        if let Some(c) = p.inertia(mu) {
            return Ok(c);
        }
        mu += 1e-9 * mu.abs().max(f64::MIN_POSITIVE);
    }
    Err(ModalError::NonFinite)
}

/// The shift-invert eigen-solve of [`ShiftInvert::eigen_from`] on any [`Pencil`]: the M check,
/// the shift, the Lanczos iteration, the Sturm check with deflation, and the zero-mode counts.
/// Returns the eigenpairs (vectors in the pencil's ordering), the Lanczos steps and the
/// operator factor's nonzeros.
pub(crate) fn eigen_pencil<P: Pencil>(
    p: &mut P,
    nev: usize,
    want_vectors: bool,
    max_rigid_modes: usize,
    start: Start<'_>,
) -> Result<(Eigen, Stats), ModalError> {
    let n = p.n();
    let nev = nev.min(n);
    if nev == 0 {
        return Ok((Eigen { values: vec![], vectors: want_vectors.then(|| Mat::zeros(n, 0)) }, Stats::default()));
    }
    let scale = p.lambda_scale();
    let tau0 = 1e-8 * scale;
    // M must be positive definite (the Lanczos uses its inner product): all pivots > 0
    if !p.mass_positive_definite() {
        return Err(ModalError::MassNotPositiveDefinite);
    }
    // the gap shift: one indefinite factor, its inertia is the Sturm check
    let (mut gap_steps, mut gap, mut gap_block) = (0, GapUse::NotTried, BlockUse::NotTried);
    if start.gap_shift > 0.0 && nev == start.gap_nev && nev < n {
        match gap_route(p, nev, want_vectors, start) {
            GapRun::Done(values, vectors, stats) => {
                return finish(p, values, vectors, nev, scale, max_rigid_modes, stats);
            }
            GapRun::Fallback(steps, block) => (gap_steps, gap, gap_block) = (steps, GapUse::Fallback, block),
        }
    }
    // the study's shift when `K - shift M` is positive definite (every eigenvalue above it)
    let sigma = if start.shift > 0.0 && p.factor_operator(-start.shift) {
        start.shift
    } else if max_rigid_modes == 0 && p.factor_operator(0.0) {
        0.0
    } else if p.factor_operator(tau0) {
        -tau0
    } else {
        return Err(ModalError::NonFinite);
    };
    let nnz_l = p.nnz_l();
    // the Sturm check below makes the lowest `nev` complete, so the zero modes among them
    // are all the zero modes unless every one found is zero (counted separately below)
    let want = nev;
    let sturm_mu = |top: f64| top + STURM_MARGIN * top.abs().max(tau0);
    // the block route from the per-study start block, accepted only when the Sturm count
    // confirms it (the single-vector route below otherwise)
    let mut stats = Stats { steps: gap_steps, nnz_l, block: gap_block, gap };
    if let Some(x0) = start.block_of(n) {
        stats.block = BlockUse::Unconverged;
        let run = super::block::block_lanczos(&*p, want, want_vectors, x0, Select::Largest);
        stats.steps += match &run {
            Ok(run) => run.solves,
            Err(solves) => *solves,
        };
        if let Ok(run) = run {
            let values: Vec<f64> = run.values.iter().map(|&l| l + sigma).collect();
            let count = if want == n { want } else { count_below(p, sturm_mu(values[want - 1]))? };
            if count <= want {
                stats.block = BlockUse::Accepted;
                return finish(p, values, run.vectors, nev, scale, max_rigid_modes, stats);
            }
            stats.block = BlockUse::Rejected;
        }
    }
    let mut none = Basis::new(n);
    let (values, vectors, steps) =
        lanczos(&*p, n, want, want_vectors, &mut none, 1, start.vector, Select::Largest, None)?;
    let mut total_steps = steps + stats.steps;
    let values: Vec<f64> = values.iter().map(|&l| l + sigma).collect();
    // Sturm check: no eigenvalue below the highest one found may be missing (a
    // single-vector Lanczos finds the copies of a multiple eigenvalue only through
    // rounding, late, and a residual test cannot tell that one is missing)
    let mut count = if want == n { want } else { count_below(p, sturm_mu(values[want - 1]))? };
    let (values, vectors) = if count <= want {
        (values, vectors)
    } else {
        // deflation: lock the pairs found (the same run again, with vectors) and look for
        // the missing ones M-orthogonal to them, with another start vector
        let (v0, x0, s0) = lanczos(&*p, n, want, true, &mut none, 1, start.vector, Select::Largest, None)?;
        total_steps += s0;
        let mut locked = Basis::new(n);
        let mut pairs: Vec<(f64, Vec<f64>)> = Vec::new();
        let lock = |p: &P, vals: &[f64], x: &Mat<f64>, locked: &mut Basis, pairs: &mut Vec<(f64, Vec<f64>)>| {
            let mut mx = vec![0.0; n];
            for (c, &l) in vals.iter().enumerate() {
                let col: Vec<f64> = (0..n).map(|r| x[(r, c)]).collect();
                p.m_matvec(&col, &mut mx);
                locked.push(&col, &mx, 1.0);
                pairs.push((l + sigma, col));
            }
        };
        lock(p, &v0, x0.as_ref().expect("asked for"), &mut locked, &mut pairs);
        let mut rounds = 0u64;
        loop {
            rounds += 1;
            let missing = (count - pairs.len()).min(n - pairs.len());
            if rounds > 8 || missing == 0 {
                return Err(ModalError::NoConvergence { converged: pairs.len(), wanted: count, steps: total_steps });
            }
            let (v, x, st) = lanczos(&*p, n, missing, true, &mut locked, 1 + rounds, None, Select::Largest, None)?;
            total_steps += st;
            lock(p, &v, x.as_ref().expect("asked for"), &mut locked, &mut pairs);
            pairs.sort_by(|a, b| a.0.partial_cmp(&b.0).unwrap_or(std::cmp::Ordering::Equal));
            let top = pairs.last().expect("nonempty").0;
            count = if pairs.len() >= n { pairs.len() } else { count_below(p, sturm_mu(top))? };
            if count <= pairs.len() {
                break;
            }
        }
        let values: Vec<f64> = pairs.iter().map(|p| p.0).collect();
        let vectors = want_vectors.then(|| Mat::from_fn(n, pairs.len(), |r, c| pairs[c].1[r]));
        (values, vectors)
    };
    stats.steps = total_steps;
    finish(p, values, vectors, nev, scale, max_rigid_modes, stats)
}

/// Counts of one eigen-solve.
#[derive(Debug, Clone, Copy, Default)]
pub(crate) struct Stats {
    /// Solves with the operator (Lanczos steps; a block step counts its columns).
    pub steps: usize,
    /// Nonzeros below the diagonal of the operator's factor.
    pub nnz_l: usize,
    /// What the block route did.
    pub block: BlockUse,
    /// What the gap shift ([`WarmStart::gap_shift`]) did.
    pub gap: GapUse,
}

/// What the gap shift ([`WarmStart::gap_shift`]) did in one eigen-solve.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum GapUse {
    /// No gap shift (none in the start, or for another number of pairs).
    #[default]
    NotTried,
    /// Its result: the pairs below the gap, counted by the inertia of its factor.
    Accepted,
    /// Its factor counted fewer than `nev` (or over `nev + 2`) eigenvalues below it, had a
    /// tiny pivot, or the Lanczos did not converge: the positive definite shift ran.
    Fallback,
}

/// The outcome of [`gap_route`].
enum GapRun {
    /// The lowest pairs (at least `nev`), complete by the inertia of the gap factor.
    Done(Vec<f64>, Option<Mat<f64>>, Stats),
    /// Not usable (count below `nev`, a bad pivot, no convergence): the solves spent, and
    /// what the block route did there.
    Fallback(usize, BlockUse),
}

/// Which Ritz pairs [`lanczos`] (and the block route, [`super::block`]) wants.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Select {
    /// The `want` largest `theta` (the lowest eigenvalues above a shift below them all).
    Largest,
    /// Exactly `want` negative `theta` (the eigenvalues below a shift in a gap).
    Negative,
}

/// The gap route with vectors tests convergence first `GAP_FIRST_CHECK` steps before the
/// other routes do, i.e. after `max(2 want + 6, 3 want + 3) - GAP_FIRST_CHECK` steps (18 for
/// want = 6; the PaQuad's 6 to 9 pairs below the gap shift take 22-23 steps; a first test
/// after `want + 2` steps took 22.5 on average, the tests being wasted before, after
/// `2 want + 3` 22.6). Values only, it tests first after [`GapStop::first_check`] steps.
const GAP_FIRST_CHECK: usize = 3;

/// The gap route's rules in [`lanczos`] (its `gap`): the gap shift, for the rounding test of
/// [`GAP_ROUNDING`] and, values only, the error bound of [`gap_allowed_residuals`]; the
/// number of pairs the caller wants (`nev`, at most the `c` negative ones converged), for the
/// first convergence test of a values-only solve; and whether the solve is values only.
#[derive(Debug, Clone, Copy)]
struct GapStop {
    sigma: f64,
    nev: usize,
    values_only: bool,
}

/// Relative error of an eigenvalue that the rounding of the gap route's operator may cause
/// before the route gives up for the positive definite shift. The operator
/// `(K - sigma M)^-1 M` is applied with an error of about `eps max|theta|` (its norm: the
/// eigenvalue nearest the gap shift), and `lambda = sigma + 1/theta` turns an error `d theta`
/// into `d theta / (theta^2 lambda)` relative, so a wanted pair far from the shift (the
/// lowest) loses `eps max|theta| / (theta_i^2 lambda_i)`. A sample whose eigenvalue falls
/// right next to the gap shift makes that large: in `studies/paper-tracked.toml` (10 modes),
/// a design whose `lambda_10` lay 9.5e-7 (relative) below the shift, the factor's pivots all
/// passing [`PIVOT_TOL`], had f1 off the dense oracle by 2.5e-11 and, after a change of the
/// products' summation order only, 3.2e-10; the estimate there is 1.4e-9 relative for
/// `lambda_1` (`tests/mechanism/speed.rs`, `gap_shift_next_to_an_eigenvalue_...`: 5.3e-10
/// measured for an estimate of 1e-9). At 1e-11, a shift in the middle of the nominal PaQuad's
/// gap between `lambda_10` and `lambda_11` (0.2 % wide) is kept (estimated 1.2e-12, measured
/// 9.6e-12 from the oracle, the oracle's own error included).
pub const GAP_ROUNDING: f64 = 1e-11;

impl GapStop {
    /// Steps before the first convergence test: `3 nev + 3`, whatever the count `c` of
    /// pairs below the gap. The pairs beyond the `nev` lowest are those next to the gap
    /// shift, at the far end of the spectrum of `theta`, converged first; with a first test
    /// after `max(2 c + 6, 3 c + 3) - GAP_FIRST_CHECK` steps, every PaQuad sample with
    /// c = 8 (a quarter, pose I) took exactly those 24 steps, converged at the first test.
    /// `paquad bench --evaluations 2000 --json` (pose I, seed 1), steps and convergence tests
    /// per evaluation: 21.90 and 2.12 with the c-dependent rule; 21.30 and 3.05 with a first
    /// test after 18 steps for every c, 21.68 and 1.86 after 20, 21.80 and 1.43 after 21
    /// (this rule), 22.23 and 1.17 after 22 (a test, the QL of a 21 x 21 tridiagonal, costs
    /// about 1.5 Lanczos steps: 8 % of the profile for 2.1 tests, about 7.5 us, against
    /// about 5 us a step). At poses (0.9, 0.1, 0.05, 0) and (1, 0.1, -0.1, 0.3): 22.10 and
    /// 2.22 -> 22.07 and 1.61; 21.90 and 2.15 -> 21.81 and 1.42.
    fn first_check(&self) -> usize {
        3 * self.nev + 3
    }
}

/// Counts beyond `nev` negative pivots of `K - sigma_gap M` for which the gap route still
/// converges all of them (more means the sample's spectrum moved far from the nominal one).
const GAP_EXTRA: usize = 3;

/// The gap route of [`eigen_pencil`]: factor `K - sigma M` once with `sigma` in the nominal
/// design's gap between `lambda_nev` and `lambda_nev+1` ([`WarmStart::gap_shift`]). Its
/// negative pivots count the eigenvalues below sigma (Sylvester's law of inertia); if that is
/// `c` in `nev..=nev + GAP_EXTRA`, the wanted pairs are exactly the `c` negative eigenvalues
/// `theta = 1 / (lambda - sigma)` of the operator, at the far side from the cluster of the
/// unwanted ones at `0+`, and `c` converged negative Ritz pairs with M-orthonormal vectors are
/// all of them: the count is the Sturm check, no second factorization.
fn gap_route<P: Pencil>(p: &mut P, nev: usize, want_vectors: bool, start: Start<'_>) -> GapRun {
    let n = p.n();
    let sigma = start.gap_shift;
    let c = match p.factor_indefinite(-sigma) {
        Some(c) if c >= nev && c <= nev + GAP_EXTRA && c < n => c,
        _ => return GapRun::Fallback(0, BlockUse::NotTried),
    };
    let shifted = |v: Vec<f64>| -> Vec<f64> { v.iter().map(|&l| l + sigma).collect() };
    // the block route first (exactly the c negative theta), the single-vector one if it fails
    let (mut spent, mut block) = (0, BlockUse::NotTried);
    if let Some(x0) = start.block_of(n) {
        match super::block::block_lanczos(&*p, c, want_vectors, x0, Select::Negative) {
            Ok(run) => {
                let stats =
                    Stats { steps: run.solves, nnz_l: p.nnz_l(), block: BlockUse::Accepted, gap: GapUse::Accepted };
                return GapRun::Done(shifted(run.values), run.vectors, stats);
            }
            Err(solves) => (spent, block) = (solves, BlockUse::Unconverged),
        }
    }
    let mut none = Basis::new(n);
    // values only: the stopping test of the error bound (the positive eigenvalues are all at
    // least |theta| away from each wanted one), [`gap_allowed_residuals`]
    let stop = Some(GapStop { sigma, nev, values_only: !want_vectors });
    match lanczos(&*p, n, c, want_vectors, &mut none, 1, start.vector, Select::Negative, stop) {
        Ok((values, vectors, steps)) => {
            let stats = Stats { steps: steps + spent, nnz_l: p.nnz_l(), block, gap: GapUse::Accepted };
            GapRun::Done(shifted(values), vectors, stats)
        }
        Err(ModalError::NoConvergence { steps, .. }) => GapRun::Fallback(steps + spent, block),
        Err(_) => GapRun::Fallback(spent, block),
    }
}

/// The end of [`eigen_pencil`]: the zero-mode counts on the complete lowest eigenvalues, and
/// the `nev` lowest pairs.
fn finish<P: Pencil>(
    p: &mut P,
    values: Vec<f64>,
    vectors: Option<Mat<f64>>,
    nev: usize,
    scale: f64,
    max_rigid_modes: usize,
    stats: Stats,
) -> Result<(Eigen, Stats), ModalError> {
    check_zero_modes(&values, scale, max_rigid_modes)?;
    let threshold = ZERO_TOL * scale;
    if values.len() < p.n() && values.iter().all(|&l| l < threshold) {
        // all found are zero modes: more may lie beyond them
        let zero = count_below(p, threshold)?;
        if zero > max_rigid_modes {
            return Err(ModalError::Mechanism { zero_modes: zero, allowed: max_rigid_modes });
        }
    }
    let vectors = vectors.map(|v| v.subcols(0, nev).to_owned());
    Ok((Eigen { values: values[..nev].to_vec(), vectors }, stats))
}

/// Where a solve starts, in the pencil's order: the parts of a [`WarmStart`] (all absent for
/// a cold start).
#[derive(Debug, Clone, Copy, Default)]
pub(crate) struct Start<'a> {
    /// The single-vector Lanczos start ([`WarmStart::vector`]).
    pub vector: Option<&'a [f64]>,
    /// The block route's start block, column-major ([`WarmStart::block`]).
    pub block: Option<&'a [f64]>,
    /// The spectral shift ([`WarmStart::shift`]; 0 for none).
    pub shift: f64,
    /// The gap shift ([`WarmStart::gap_shift`]; 0 for none).
    pub gap_shift: f64,
    /// The number of wanted pairs the gap shift is for ([`WarmStart::gap_nev`]).
    pub gap_nev: usize,
}

impl<'a> Start<'a> {
    /// The start block, if it has whole columns of n rows.
    fn block_of(&self, n: usize) -> Option<&'a [f64]> {
        self.block.filter(|x| !x.is_empty() && x.len() % n == 0)
    }
}

/// Relative margin above the highest eigenvalue found at which the Sturm check counts
/// (copies of a multiple eigenvalue agree to rounding, ~1e-13).
pub const STURM_MARGIN: f64 = 1e-7;

/// A start vector for the shift-invert Lanczos, fixed per study: the sum of the lowest
/// M-orthonormal modes of the nominal design (the study's samples are perturbations of it, so
/// their lowest modes are close to the span of the nominal ones and the Krylov space reaches
/// them in fewer steps than from a random vector). Built once, at model construction, never
/// from a previous sample, so results do not depend on evaluation order or thread count.
#[derive(Debug, Clone, PartialEq)]
pub struct WarmStart {
    /// The start vector (reduced DoFs of the nominal design).
    pub vector: Vec<f64>,
    /// The start block of the block route ([`super::block`]): b fixed sums of the nominal
    /// design's lowest M-orthonormal modes, column-major (`vector.len()` rows); empty (the
    /// default, [`WarmStart::from_nominal`]) for the single-vector route only
    /// ([`WarmStart::from_nominal_with_block`]).
    pub block: Vec<f64>,
    /// The spectral shift `sigma` of the samples' operator `(K - sigma M)^-1 M`:
    /// [`WarmStart::SHIFT_FRACTION`] of the nominal design's lowest eigenvalue (rad^2/s^2), 0
    /// if the nominal design has zero modes. A sample whose `K - sigma M` is not positive
    /// definite (an eigenvalue below sigma) is solved unshifted, as without a warm start.
    pub shift: f64,
    /// The gap shift (rad^2/s^2): a point between the nominal design's `lambda_nev` and
    /// `lambda_nev+1` ([`WarmStart::GAP_POINT`]), for samples that want `gap_nev` pairs; 0 for
    /// none (zero modes, or a relative gap below [`WarmStart::GAP_MIN`]). A sample factors
    /// `K - gap_shift M` once; its inertia counts the eigenvalues below, and when that is
    /// `gap_nev` (or up to 3 more) the Lanczos converges exactly the negative eigenvalues of
    /// the shift-inverted operator, with no separate Sturm count. Otherwise the sample is
    /// solved with [`WarmStart::shift`] as without it.
    pub gap_shift: f64,
    /// The number of wanted pairs the gap shift is for.
    pub gap_nev: usize,
}

impl WarmStart {
    /// Modes summed beyond the wanted ones (guards for the pairs just above them).
    pub const GUARD: usize = 2;
    /// The shift as a fraction of the nominal lowest eigenvalue. The shift-inverted spectrum
    /// `theta = 1 / (lambda - sigma)` spreads the wanted eigenvalues apart (the PaQuad's close
    /// pairs most), so the Lanczos converges in fewer steps: 24.6 instead of 27.5 on average
    /// over +-10 % designs at pose I (0.5: 25.3, 0.9: 24.7, 0.96: 25.6), while the samples'
    /// lowest eigenvalue stays above the shift (a +-10 % design moves it by less than 20 %).
    pub const SHIFT_FRACTION: f64 = 0.8;
    /// Where the gap shift lies between the nominal `lambda_nev` (0) and `lambda_nev+1` (1), on
    /// a logarithmic scale (0.5 would be the geometric mid-point). The Lanczos steps hardly
    /// depend on it (PaQuad, 100 +-10 % designs at each of 3 poses: 21.8-21.9 steps at 0.5,
    /// 22.3-22.5 at 0.8, 22.6-23.0 at 1.0), but a +-10 % design moves `lambda_6` across the
    /// mid-point in a quarter of the samples (then the positive definite shift runs: an
    /// extra factorization); at 0.8 that falls to 7-11 %.
    pub const GAP_POINT: f64 = 0.8;
    /// Smallest relative gap `lambda_nev+1 / lambda_nev - 1` of the nominal design for which a
    /// gap shift is set.
    pub const GAP_MIN: f64 = 1e-3;

    /// The start vector of a study whose samples want `nev` modes, from the nominal design's
    /// reduced matrices: the sum of its `nev + GUARD` lowest modes (M-orthonormal).
    pub fn from_nominal(
        k: &SparseColMat<usize, f64>,
        m: &SparseColMat<usize, f64>,
        nev: usize,
        max_rigid_modes: usize,
    ) -> Result<Self, ModalError> {
        Self::from_nominal_with_block(k, m, nev, max_rigid_modes, 0)
    }

    /// [`WarmStart::from_nominal`] with, for the block route ([`super::block`]), a start block
    /// of `b = block_cols` columns (none for 0): column c is the sum of the nominal design's
    /// M-orthonormal modes `c, c + b, c + 2b, ...` among its `max(nev + GUARD, b)` lowest (so
    /// the b lowest modes themselves when `b >= nev + GUARD`), a block fixed per study. The
    /// block route is opt-in: on the PaQuad model it needs more solves than the single-vector
    /// Lanczos and is slower per evaluation for every b measured (see [`super::block`]).
    pub fn from_nominal_with_block(
        k: &SparseColMat<usize, f64>,
        m: &SparseColMat<usize, f64>,
        nev: usize,
        max_rigid_modes: usize,
        block_cols: usize,
    ) -> Result<Self, ModalError> {
        let n = k.ncols();
        let p = (nev + Self::GUARD).min(n);
        let nb = block_cols.min(n);
        let all = p.max(nb);
        let e = ShiftInvert::new().eigen(k, m, all, true, max_rigid_modes.max(all))?;
        let x = e.vectors.expect("asked for");
        let vector = (0..n).map(|r| (0..p).map(|c| x[(r, c)]).sum()).collect();
        // column c: the sum of the modes i = c, c + b, c + 2b, ... (the b lowest for b >= p)
        let mut block = vec![0.0; nb * n];
        if nb > 0 {
            for i in 0..all {
                let c = i % nb;
                block[c * n..(c + 1) * n].iter_mut().enumerate().for_each(|(r, v)| *v += x[(r, i)]);
            }
        }
        // no shift next to zero modes (their eigenvalues are rounding noise)
        let l1 = e.values.first().copied().unwrap_or(0.0);
        let elastic = l1 >= ZERO_TOL * lambda_scale(k, m);
        let shift = if elastic { Self::SHIFT_FRACTION * l1 } else { 0.0 };
        let gap_shift = match (e.values.get(nev.wrapping_sub(1)), e.values.get(nev)) {
            (Some(&lo), Some(&hi)) if elastic && nev > 0 && hi > lo * (1.0 + Self::GAP_MIN) => {
                lo * (hi / lo).powf(Self::GAP_POINT)
            }
            _ => 0.0,
        };
        Ok(WarmStart { vector, block, shift, gap_shift, gap_nev: nev })
    }
}

/// A symmetric sparse matrix (both triangles) without its stored zeros, in reusable buffers
/// (CSC = CSR by symmetry), for the products with M in the Lanczos steps.
#[derive(Debug, Default, Clone)]
struct CompactSym {
    cp: Vec<usize>,
    ri: Vec<usize>,
    v: Vec<f64>,
}

impl CompactSym {
    fn set(&mut self, a: &SparseColMat<usize, f64>) {
        let (cp, ri, v) = (a.symbolic().col_ptr(), a.symbolic().row_idx(), a.val());
        self.cp.clear();
        self.ri.clear();
        self.v.clear();
        self.cp.push(0);
        for j in 0..a.ncols() {
            for p in cp[j]..cp[j + 1] {
                if v[p] != 0.0 {
                    self.ri.push(ri[p]);
                    self.v.push(v[p]);
                }
            }
            self.cp.push(self.ri.len());
        }
    }

    /// `y = A x` by rows, as [`matvec_symmetric`] (the same sums in the same order).
    fn matvec(&self, x: &[f64], y: &mut [f64]) {
        let (cp, ri, v) = (&self.cp, &self.ri, &self.v);
        for (j, yj) in y.iter_mut().enumerate() {
            let (p0, p1) = (cp[j], cp[j + 1]);
            *yj = ri[p0..p1].iter().zip(&v[p0..p1]).map(|(&i, &a)| a * x[i]).sum();
        }
    }
}

/// Dot product with eight independent partial sums (vectorizable; a fixed summation order,
/// so the result does not depend on the thread or the call site).
#[inline]
pub fn dot(a: &[f64], b: &[f64]) -> f64 {
    debug_assert_eq!(a.len(), b.len());
    let mut acc = [0.0f64; 8];
    let (ca, cb) = (a.chunks_exact(8), b.chunks_exact(8));
    let (ra, rb) = (ca.remainder(), cb.remainder());
    for (x, y) in ca.zip(cb) {
        for l in 0..8 {
            acc[l] += x[l] * y[l];
        }
    }
    let mut s = ((acc[0] + acc[4]) + (acc[1] + acc[5])) + ((acc[2] + acc[6]) + (acc[3] + acc[7]));
    for (x, y) in ra.iter().zip(rb) {
        s += x * y;
    }
    s
}

/// `y += a x`.
#[inline(always)]
fn axpy(a: f64, x: &[f64], y: &mut [f64]) {
    y.iter_mut().zip(x).for_each(|(u, v)| *u += a * v);
}

/// Deterministic pseudo-random start vector (xorshift; no global RNG), values in [0.5, 1.5).
pub(super) fn start_vector(n: usize, seed: u64) -> Vec<f64> {
    let mut s = seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) | 1;
    (0..n)
        .map(|_| {
            s ^= s << 13;
            s ^= s >> 7;
            s ^= s << 17;
            (s >> 11) as f64 / (1u64 << 53) as f64 + 0.5
        })
        .collect()
}

/// The Lanczos basis: `q` and `M q` as columns of two contiguous column-major arrays.
struct Basis {
    n: usize,
    q: Vec<f64>,
    mq: Vec<f64>,
    /// Scratch for the projection coefficients.
    c: Vec<f64>,
}

impl Basis {
    fn new(n: usize) -> Self {
        Basis { n, q: Vec::new(), mq: Vec::new(), c: Vec::new() }
    }
    fn len(&self) -> usize {
        self.q.len() / self.n
    }
    fn q(&self, j: usize) -> &[f64] {
        &self.q[j * self.n..(j + 1) * self.n]
    }
    fn mq(&self, j: usize) -> &[f64] {
        &self.mq[j * self.n..(j + 1) * self.n]
    }
    #[inline(always)]
    fn push(&mut self, w: &[f64], mw: &[f64], scale: f64) {
        self.q.extend(w.iter().map(|v| v / scale));
        self.mq.extend(mw.iter().map(|v| v / scale));
    }
    /// Classical Gram-Schmidt twice ("CGS2", M inner product): `w <- (I - Q Q^T M)^2 w`,
    /// as stable as modified Gram-Schmidt, as two matrix-vector products per pass (faer's
    /// SIMD kernels, `Par::Seq`).
    fn m_orthogonalize(&mut self, w: &mut [f64]) {
        let (n, k) = (self.n, self.len());
        if k == 0 {
            return;
        }
        let q = MatRef::from_column_major_slice(&self.q, n, k);
        let mq = MatRef::from_column_major_slice(&self.mq, n, k);
        self.c.clear();
        self.c.resize(k, 0.0);
        for _ in 0..2 {
            let c = MatMut::from_column_major_slice_mut(&mut self.c, k, 1);
            matmul(c, Accum::Replace, mq.transpose(), MatRef::from_column_major_slice(w, n, 1), 1.0, Par::Seq);
            let c = MatRef::from_column_major_slice(&self.c, k, 1);
            matmul(MatMut::from_column_major_slice_mut(w, n, 1), Accum::Add, q, c, -1.0, Par::Seq);
        }
    }
    /// One classical Gram-Schmidt pass (M inner product): `c = (M Q)^T w`, `w <- w - Q c`, as
    /// two matrix-vector products over the whole basis at once; returns `||c||^2`, which is
    /// `||w_before||_M^2 - ||w_after||_M^2` (Q M-orthonormal), for the "twice is enough" test.
    fn m_project_once(&mut self, w: &mut [f64]) -> f64 {
        let (n, k) = (self.n, self.len());
        if k == 0 {
            return 0.0;
        }
        let q = MatRef::from_column_major_slice(&self.q, n, k);
        let mq = MatRef::from_column_major_slice(&self.mq, n, k);
        self.c.clear();
        self.c.resize(k, 0.0);
        let c = MatMut::from_column_major_slice_mut(&mut self.c, k, 1);
        matmul(c, Accum::Replace, mq.transpose(), MatRef::from_column_major_slice(w, n, 1), 1.0, Par::Seq);
        let c = MatRef::from_column_major_slice(&self.c, k, 1);
        matmul(MatMut::from_column_major_slice_mut(w, n, 1), Accum::Add, q, c, -1.0, Par::Seq);
        dot(&self.c, &self.c)
    }
}

/// Eigenvalues of the symmetric tridiagonal matrix with diagonal `d` and off-diagonal `e`
/// (`e[i]` couples i and i+1; `e.len() == d.len()`, the last entry is scratch) by the implicit
/// QL method with Wilkinson shifts (EISPACK `tql2`, as in Numerical Recipes' `tqli`), applying
/// the rotations to the `rows` rows of `z` (row-major, `rows x d.len()`): start with the
/// identity for all eigenvectors, or with its last row for only the last components (what the
/// Lanczos convergence test needs, O(m^2) instead of O(m^3)). Eigenvalues come unsorted in `d`,
/// eigenvector `i` in column `i` of `z`. Hand-written because nalgebra and faer expose no
/// tridiagonal eigensolver: their dense routes first re-tridiagonalize an m x m matrix and
/// always form all eigenvectors. Returns false if an eigenvalue needs more than 60 sweeps.
pub fn tridiagonal_eigen(d: &mut [f64], e: &mut [f64], z: &mut [f64], rows: usize) -> bool {
    let n = d.len();
    debug_assert!(e.len() == n && z.len() == rows * n);
    if n == 0 {
        return true;
    }
    e[n - 1] = 0.0;
    for l in 0..n {
        let mut iter = 0;
        loop {
            let mut m = l;
            while m + 1 < n {
                let dd = d[m].abs() + d[m + 1].abs();
                if e[m].abs() <= f64::EPSILON * dd {
                    break;
                }
                m += 1;
            }
            if m == l {
                break;
            }
            iter += 1;
            if iter > 60 {
                return false;
            }
            let mut g = (d[l + 1] - d[l]) / (2.0 * e[l]);
            let mut r = (g * g + 1.0).sqrt();
            g = d[m] - d[l] + e[l] / (g + r.copysign(g));
            let (mut s, mut c, mut p) = (1.0f64, 1.0f64, 0.0f64);
            let mut i = m;
            let mut deflated = false;
            while i > l {
                i -= 1;
                let f = s * e[i];
                let b = c * e[i];
                r = (f * f + g * g).sqrt();
                e[i + 1] = r;
                if r == 0.0 {
                    d[i + 1] -= p;
                    e[m] = 0.0;
                    deflated = true;
                    break;
                }
                s = f / r;
                c = g / r;
                g = d[i + 1] - p;
                r = (d[i] - g) * s + 2.0 * c * b;
                p = s * r;
                d[i + 1] = g + p;
                g = c * r - b;
                for k in 0..rows {
                    let row = &mut z[k * n..(k + 1) * n];
                    let fz = row[i + 1];
                    row[i + 1] = s * row[i] + c * fz;
                    row[i] = c * row[i] - s * fz;
                }
            }
            if deflated {
                continue;
            }
            d[l] -= p;
            e[l] = g;
            e[m] = 0.0;
        }
    }
    true
}

/// Ritz values of the Lanczos tridiagonal `T_m` (diagonal `alpha`, off-diagonal `beta`) and the
/// last components of their eigenvectors; all eigenvectors (column-major `m x m`) with `full`.
fn ritz(alpha: &[f64], beta: &[f64], full: bool) -> Result<(Vec<f64>, Vec<f64>), ModalError> {
    let m = alpha.len();
    // scale to O(1) entries (the QL rotations then neither overflow nor underflow)
    let s = alpha.iter().chain(&beta[..m - 1]).fold(0.0f64, |a, v| a.max(v.abs()));
    let s = if s > 0.0 { s } else { 1.0 };
    let mut d: Vec<f64> = alpha.iter().map(|v| v / s).collect();
    let mut e: Vec<f64> = beta[..m - 1].iter().map(|v| v / s).collect();
    e.push(0.0);
    let rows = if full { m } else { 1 };
    let mut z = vec![0.0; rows * m];
    if full {
        (0..m).for_each(|i| z[i * m + i] = 1.0);
    } else {
        z[m - 1] = 1.0;
    }
    if !tridiagonal_eigen(&mut d, &mut e, &mut z, rows) {
        return Err(ModalError::NoConvergence { converged: 0, wanted: m, steps: m });
    }
    d.iter_mut().for_each(|v| *v *= s);
    Ok((d, z))
}

/// Largest relative residual a values-only pair of the gap route may keep, however wide its gap.
pub const GAP_RESIDUAL_CAP: f64 = 1e-6;
/// Relative error of an eigenvalue that the gap route's values-only stopping test allows.
pub const GAP_VALUE_ERROR: f64 = 1e-12;
/// Relative spacing below which neighbouring Ritz values of the gap route count as one cluster.
pub const GAP_CLUSTER: f64 = 1e-2;

/// The residual each wanted Ritz pair `theta_i = vals[idx[k]]` (all negative) of the gap route
/// may keep when only eigenvalues are wanted (one entry per `idx`), from the error bound of
/// Kato and Temple for a cluster (Parlett, *The Symmetric Eigenvalue Problem*, 11.5-11.7):
/// the Ritz values of a cluster C whose residuals `r_i` are M-norms are each within
/// `sum_C r_i^2 / gap_C` of an eigenvalue, `gap_C` the distance from C to the eigenvalues
/// outside it. On the gap route that distance is rigorous on one side: every unwanted
/// eigenvalue of the operator is positive, so at least `min_C |theta|` away; on the other it
/// is the distance to the neighbouring wanted Ritz values (converged themselves when the test
/// passes). Clusters join neighbours closer than [`GAP_CLUSTER`] relative. The eigenvalue
/// `lambda = sigma + 1 / theta` then moves by `|d theta| / (theta^2 lambda)` relative, so
/// every member of C passes when `r_i <= sqrt(GAP_VALUE_ERROR min_C(theta^2 lambda) gap_C /
/// |C|)`, and never above [`GAP_RESIDUAL_CAP`] `|theta_i|`. A pair with `lambda <= 0` keeps
/// the fixed test `tol |theta_i|`. (On the PaQuad, `paquad bench --json`: 21.9 steps per
/// evaluation on average instead of 22.8, the cap never binding (21.9 with it at 1e-4 too); the
/// frequencies of `studies/paper.toml` move by at most 2.2e-12 relative.)
fn gap_allowed_residuals(vals: &[f64], idx: &[usize], sigma: f64, tol: f64) -> Vec<f64> {
    let mut order: Vec<usize> = (0..idx.len()).collect();
    order.sort_by(|&a, &b| vals[idx[a]].partial_cmp(&vals[idx[b]]).unwrap_or(std::cmp::Ordering::Equal));
    let theta = |k: usize| vals[idx[order[k]]];
    let mut allowed: Vec<f64> = idx.iter().map(|&i| tol * vals[i].abs()).collect();
    let mut a = 0;
    while a < order.len() {
        let mut b = a + 1;
        while b < order.len() && (theta(b) - theta(b - 1)).abs() <= GAP_CLUSTER * theta(b).abs().max(theta(b - 1).abs())
        {
            b += 1;
        }
        // cluster order[a..b]: its gap, rigorous towards the positive side
        let mut gap = (a..b).map(|k| theta(k).abs()).fold(f64::INFINITY, f64::min);
        if a > 0 {
            gap = gap.min(theta(a) - theta(a - 1));
        }
        if b < order.len() {
            gap = gap.min(theta(b) - theta(b - 1));
        }
        let weight = (a..b).map(|k| theta(k) * theta(k) * (sigma + 1.0 / theta(k))).fold(f64::INFINITY, f64::min);
        if weight > 0.0 && weight.is_finite() && gap > 0.0 {
            let r = (GAP_VALUE_ERROR * weight * gap / (b - a) as f64).sqrt();
            for k in a..b {
                allowed[order[k]] = r.min(GAP_RESIDUAL_CAP * theta(k).abs()).max(tol * theta(k).abs());
            }
        }
        a = b;
    }
    allowed
}

/// Returns the `want` lowest values `1/theta` of the shift-inverted problem, ascending,
/// optional vectors (columns, M-orthonormal) and the number of Lanczos steps.
///
/// Convergence is first tested after `max(2 want + 6, 3 want + 3)` steps (fewer never
/// converged the PaQuad model's 7 lowest pairs from a random start; from the per-study warm
/// start its 6 lowest take 18 steps at the nominal design, 27.5 on average over +-10 %
/// designs), then at steps predicted from the decay of the residuals (each test costs O(m^2)
/// with the last-row QL of [`tridiagonal_eigen`], about 1.5 Lanczos steps here). The gap
/// route's values-only solve (`gap`) tests first after [`GapStop::first_check`] steps.
///
/// Multiversioned ([`super::simd`]): the loop's own vector work (the divisions of
/// [`Basis::push`], the dot products and updates) runs in an AVX2 copy on CPUs that have it,
/// with the same bits; the pencil's solves and products dispatch on their own.
#[allow(clippy::too_many_arguments)]
fn lanczos<P: Pencil>(
    p: &P,
    n: usize,
    want: usize,
    want_vectors: bool,
    locked: &mut Basis,
    seed: u64,
    start: Option<&[f64]>,
    select: Select,
    gap: Option<GapStop>,
) -> Result<(Vec<f64>, Option<Mat<f64>>, usize), ModalError> {
    super::simd::dispatch!(
        avx512: lanczos_avx512(p, n, want, want_vectors, locked, seed, start, select, gap),
        avx2: lanczos_avx2(p, n, want, want_vectors, locked, seed, start, select, gap),
        base: lanczos_body(p, n, want, want_vectors, locked, seed, start, select, gap)
    )
}

/// [`lanczos`] compiled for AVX-512 ([`super::simd::avx512`]; the same bits).
#[cfg(any(target_arch = "x86", target_arch = "x86_64"))]
#[target_feature(enable = "avx2,avx512f,avx512vl,avx512bw,avx512dq,avx512vbmi2")]
#[allow(clippy::too_many_arguments)]
fn lanczos_avx512<P: Pencil>(
    p: &P,
    n: usize,
    want: usize,
    want_vectors: bool,
    locked: &mut Basis,
    seed: u64,
    start: Option<&[f64]>,
    select: Select,
    gap: Option<GapStop>,
) -> Result<(Vec<f64>, Option<Mat<f64>>, usize), ModalError> {
    lanczos_body(p, n, want, want_vectors, locked, seed, start, select, gap)
}

/// [`lanczos`] compiled for AVX2 ([`super::simd`]; the same bits).
#[cfg(any(target_arch = "x86", target_arch = "x86_64"))]
#[target_feature(enable = "avx2")]
#[allow(clippy::too_many_arguments)]
fn lanczos_avx2<P: Pencil>(
    p: &P,
    n: usize,
    want: usize,
    want_vectors: bool,
    locked: &mut Basis,
    seed: u64,
    start: Option<&[f64]>,
    select: Select,
    gap: Option<GapStop>,
) -> Result<(Vec<f64>, Option<Mat<f64>>, usize), ModalError> {
    lanczos_body(p, n, want, want_vectors, locked, seed, start, select, gap)
}

/// The body of [`lanczos`] (inlined into its baseline and its AVX2 copy).
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn lanczos_body<P: Pencil>(
    p: &P,
    n: usize,
    want: usize,
    want_vectors: bool,
    locked: &mut Basis,
    seed: u64,
    start: Option<&[f64]>,
    select: Select,
    gap: Option<GapStop>,
) -> Result<(Vec<f64>, Option<Mat<f64>>, usize), ModalError> {
    let negative = select == Select::Negative;
    // the gap route gives up early (its fallback is complete), the others run to n
    let max_steps = if negative { (4 * want + 20).min(n - locked.len()) } else { n - locked.len() };
    let tol = if want_vectors { TOL } else { VALUE_TOL };
    let cap = (3 * want + 20).min(n);
    let mut basis = Basis { n, q: Vec::with_capacity(n * cap), mq: Vec::with_capacity(n * cap), c: Vec::new() };
    let mut alpha: Vec<f64> = Vec::with_capacity(cap);
    let mut beta: Vec<f64> = Vec::with_capacity(cap); // beta[j] couples q_j and q_{j+1}
    let mut mw = vec![0.0; n];
    let mut w = vec![0.0; n];
    let mut work = Vec::with_capacity(n);
    let mut restarts = 0u64;
    let first = match gap {
        Some(g) if g.values_only => g.first_check(),
        _ if negative => (2 * want + 6).max(3 * want + 3) - GAP_FIRST_CHECK,
        _ => (2 * want + 6).max(3 * want + 3),
    };
    let mut next_check = first.min(max_steps);
    let mut last_check: Option<(usize, f64)> = None;
    // first vector
    let mut w0 = match start {
        Some(v) => v.to_vec(),
        None => start_vector(n, seed),
    };
    locked.m_orthogonalize(&mut w0);
    p.m_matvec(&w0, &mut mw);
    let nrm = dot(&w0, &mw).sqrt();
    if !(nrm > 0.0 && nrm.is_finite()) {
        return Err(ModalError::NonFinite);
    }
    basis.push(&w0, &mw, nrm);
    loop {
        let j = basis.len() - 1;
        // w = A^-1 M q_j, alpha_j = q_j^T M w
        w.copy_from_slice(basis.mq(j));
        p.solve(&mut w, &mut work);
        alpha.push(dot(basis.mq(j), &w));
        // the three-term recurrence, w -= alpha_j q_j + beta_{j-1} q_{j-1}, then full
        // reorthogonalization against every basis vector: one classical Gram-Schmidt pass, a
        // second only if it shrank w below 0.7 of its M-norm ("twice is enough", Kahan and
        // Parlett; the norm before is ||w_after||^2 + ||c||^2, no extra M product)
        axpy(-alpha[j], basis.q(j), &mut w);
        if j > 0 {
            axpy(-beta[j - 1], basis.q(j - 1), &mut w);
        }
        locked.m_orthogonalize(&mut w);
        let c2 = basis.m_project_once(&mut w);
        p.m_matvec(&w, &mut mw);
        let mut b2 = dot(&w, &mw).max(0.0);
        if b2 < 0.49 * (b2 + c2) {
            basis.m_project_once(&mut w);
            p.m_matvec(&w, &mut mw);
            b2 = dot(&w, &mw).max(0.0);
        }
        let b = b2.sqrt();
        if !b.is_finite() || !alpha[j].is_finite() {
            return Err(ModalError::NonFinite);
        }
        let steps = j + 1;
        let theta_max = alpha.iter().fold(0.0f64, |a, v| a.max(v.abs()));
        let breakdown = b <= 1e-13 * theta_max;
        if steps >= next_check || steps >= max_steps || (breakdown && steps >= want) {
            beta.push(b);
            let (vals, last) = ritz(&alpha, &beta, false)?;
            beta.pop();
            let idx: Vec<usize> = if negative {
                // the negative Ritz values: never more than the operator's negative
                // eigenvalues (Cauchy interlacing), all wanted
                (0..steps).filter(|&i| vals[i] < 0.0).collect()
            } else {
                let mut idx: Vec<usize> = (0..steps).collect();
                idx.sort_by(|&a, &c| vals[c].partial_cmp(&vals[a]).unwrap_or(std::cmp::Ordering::Equal));
                idx.truncate(want);
                idx
            };
            // the largest residual each wanted pair may keep
            let allowed: Vec<f64> = match gap {
                Some(g) if negative && g.values_only => gap_allowed_residuals(&vals, &idx, g.sigma, tol),
                _ => idx.iter().map(|&i| tol * vals[i].abs()).collect(),
            };
            let converged = idx.iter().zip(&allowed).filter(|&(&i, &a)| b * last[i].abs() <= a).count();
            let enough = if negative { converged == want } else { converged >= want.min(steps) };
            if enough && idx.len() == want {
                if let Some(g) = gap.filter(|_| negative) {
                    // the rounding of the gap operator ([`GAP_ROUNDING`]): the largest |theta|
                    // (converged first, the eigenvalue nearest the shift, on either side)
                    let top = vals.iter().fold(0.0f64, |a, v| a.max(v.abs()));
                    let lost = idx.iter().map(|&i| top / (vals[i] * vals[i] * (g.sigma + 1.0 / vals[i]).abs()));
                    if lost.fold(0.0f64, f64::max) * f64::EPSILON > GAP_ROUNDING {
                        return Err(ModalError::NoConvergence { converged, wanted: want, steps });
                    }
                }
                let mut out: Vec<(f64, usize)> = idx.iter().map(|&i| (1.0 / vals[i], i)).collect();
                out.sort_by(|a, c| a.0.partial_cmp(&c.0).unwrap_or(std::cmp::Ordering::Equal));
                if out.iter().any(|v| !v.0.is_finite()) {
                    return Err(ModalError::NonFinite);
                }
                let vectors = if want_vectors {
                    beta.push(b);
                    // the full run applies the same rotations: the same values in the same order
                    let (_, z) = ritz(&alpha, &beta, true)?;
                    let mut v = Mat::<f64>::zeros(n, out.len());
                    for (c, &(_, fi)) in out.iter().enumerate() {
                        for jj in 0..steps {
                            let s = z[jj * steps + fi];
                            let qj = basis.q(jj);
                            let col = v.col_mut(c).try_as_col_major_mut().expect("contiguous column").as_slice_mut();
                            axpy(s, qj, col);
                        }
                    }
                    Some(v)
                } else {
                    None
                };
                return Ok((out.into_iter().map(|v| v.0).collect(), vectors, steps));
            }
            if steps >= max_steps {
                return Err(ModalError::NoConvergence { converged, wanted: want, steps });
            }
            // the slowest wanted pair's residual over its tolerance, and a prediction of the
            // steps it still needs from its decay since the last check (residuals fall about
            // geometrically, faster as they converge); check again when it predicts convergence
            // (a test costs about as much as a step: 0.7 of the prediction took 5.1 tests and
            // 27.6 steps per PaQuad evaluation, the full prediction 3.8 and 28.1)
            let worst = idx.iter().zip(&allowed).map(|(&i, &a)| b * last[i].abs() / a).fold(0.0f64, f64::max);
            let skip = match last_check {
                _ if idx.len() < want => 1,
                Some((s0, w0)) if w0 > worst && worst > 1.0 => {
                    let rate = (w0 / worst).ln() / (steps - s0) as f64;
                    (worst.ln() / rate).floor().clamp(1.0, 16.0) as usize
                }
                _ => 2,
            };
            last_check = (idx.len() == want).then_some((steps, worst));
            next_check = steps + skip;
        }
        if breakdown {
            // invariant subspace: continue with a fresh vector M-orthogonal to the basis
            restarts += 1;
            if restarts > 20 {
                return Err(ModalError::NoConvergence { converged: 0, wanted: want, steps });
            }
            let mut w1 = start_vector(n, seed + 1000 * restarts);
            locked.m_orthogonalize(&mut w1);
            basis.m_orthogonalize(&mut w1);
            p.m_matvec(&w1, &mut mw);
            let nb = dot(&w1, &mw).max(0.0).sqrt();
            beta.push(0.0);
            basis.push(&w1, &mw, nb);
        } else {
            beta.push(b);
            basis.push(&w, &mw, b);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gap_allowed_residuals_follow_the_cluster_bound() {
        // sigma = 10; lambda = 2, 2.0001 (a cluster), 5, 9 -> theta = 1 / (lambda - sigma) < 0
        let sigma = 10.0;
        let lambdas = [9.0, 2.0, 5.0, 2.0001];
        let vals: Vec<f64> = lambdas.iter().map(|l| 1.0 / (l - sigma)).chain([0.3, 1e-3]).collect();
        let idx = [0usize, 1, 2, 3];
        let tol = 1e-8;
        let a = gap_allowed_residuals(&vals, &idx, sigma, tol);
        let theta = |k: usize| vals[idx[k]];
        for k in 0..4 {
            // never stricter than the fixed test, never above the cap
            assert!(a[k] >= tol * theta(k).abs() && a[k] <= GAP_RESIDUAL_CAP * theta(k).abs() * (1.0 + 1e-15));
        }
        // the pair 2, 2.0001 is one cluster: both get the same bound, from the gap to 5 (0.075)
        // or to the positive side (|theta| of its members, 0.125), shared by two
        assert_eq!(a[1], a[3]);
        let gap = theta(1).abs().min(theta(3).abs()).min(theta(1).min(theta(3)) - theta(2));
        let w = [1, 3].iter().map(|&k| theta(k) * theta(k) * lambdas[k]).fold(f64::INFINITY, f64::min);
        let r = (GAP_VALUE_ERROR * w * gap / 2.0).sqrt();
        assert!((a[1] - r.min(GAP_RESIDUAL_CAP * theta(1).abs()).max(tol * theta(1).abs())).abs() <= 1e-15 * a[1]);
        // the bound it stands for: sum r^2 / gap over theta^2 lambda is at most the target
        assert!(2.0 * a[1] * a[1] / gap / w <= GAP_VALUE_ERROR * (1.0 + 1e-12));
        // an isolated pair next to the positive side: its own |theta| is the gap
        let r9 = (GAP_VALUE_ERROR * theta(0) * theta(0) * 9.0 * theta(0).abs().min(theta(2) - theta(0))).sqrt();
        assert!((a[0] - r9.min(GAP_RESIDUAL_CAP * theta(0).abs()).max(tol * theta(0).abs())).abs() <= 1e-15 * a[0]);
        // lambda <= 0 keeps the fixed test
        let v2 = [1.0 / (-1.0 - sigma)];
        assert_eq!(gap_allowed_residuals(&v2, &[0], sigma, tol)[0], tol * v2[0].abs());
    }

    #[test]
    fn tridiagonal_eigen_matches_a_dense_solver() {
        // a 1-2-1-like tridiagonal with a perturbed diagonal, and a split (zero coupling)
        let m = 12;
        let d0: Vec<f64> = (0..m).map(|i| 2.0 + 0.1 * (i as f64).sin()).collect();
        let mut e0: Vec<f64> = (0..m).map(|i| -1.0 + 0.05 * i as f64).collect();
        e0[5] = 0.0;
        let t = nalgebra::DMatrix::from_fn(m, m, |i, k| {
            if i == k {
                d0[i]
            } else if k == i + 1 {
                e0[i]
            } else if i == k + 1 {
                e0[k]
            } else {
                0.0
            }
        });
        let (mut d, mut e) = (d0.clone(), e0.clone());
        let mut z = vec![0.0; m * m];
        (0..m).for_each(|i| z[i * m + i] = 1.0);
        assert!(tridiagonal_eigen(&mut d, &mut e, &mut z, m));
        let mut last = vec![0.0; m];
        last[m - 1] = 1.0;
        let (mut d2, mut e2) = (d0.clone(), e0.clone());
        assert!(tridiagonal_eigen(&mut d2, &mut e2, &mut last, 1));
        let mut reference: Vec<f64> = t.symmetric_eigenvalues().iter().copied().collect();
        reference.sort_by(|a, b| a.partial_cmp(b).unwrap());
        let mut got = d.clone();
        got.sort_by(|a, b| a.partial_cmp(b).unwrap());
        for (a, b) in got.iter().zip(&reference) {
            assert!((a - b).abs() < 1e-13, "{a} vs {b}");
        }
        for i in 0..m {
            // T z_i = d_i z_i, unit norm, and the last-row run gives the same last components
            let zi = nalgebra::DVector::from_fn(m, |k, _| z[k * m + i]);
            assert!((&t * &zi - d[i] * &zi).norm() < 1e-13);
            assert!((zi.norm() - 1.0).abs() < 1e-13);
            assert_eq!(d2[i], d[i]);
            assert!((last[i] - zi[m - 1]).abs() < 1e-15);
        }
    }

    #[test]
    fn own_simplicial_solve_matches_faer() {
        // a sparse SPD matrix with an arrow-and-band pattern (AMD permutes it)
        let n = 40;
        let mut t = Vec::new();
        for i in 0..n {
            t.push(faer::sparse::Triplet::new(i, i, 4.0 + (i % 3) as f64));
            if i + 1 < n {
                t.push(faer::sparse::Triplet::new(i, i + 1, -1.0));
                t.push(faer::sparse::Triplet::new(i + 1, i, -1.0));
            }
            if i > 0 && i % 7 == 0 {
                t.push(faer::sparse::Triplet::new(0, i, 0.5));
                t.push(faer::sparse::Triplet::new(i, 0, 0.5));
            }
        }
        let a = SparseColMat::<usize, f64>::try_new_from_triplets(n, n, &t).unwrap();
        let llt = sparse_llt(&a, None).unwrap();
        assert!(matches!(llt.symbolic.raw(), SymbolicCholeskyRaw::Simplicial(_)));
        let b: Vec<f64> = (0..n).map(|i| (i as f64 * 0.7).sin()).collect();
        let mut x = b.clone();
        llt.solve_in_place(&mut x);
        let mut y = b.clone();
        let faer_llt = faer::sparse::linalg::cholesky::LltRef::new(&llt.symbolic, &llt.values);
        let mut buf = MemBuffer::new(llt.symbolic.solve_in_place_scratch::<f64>(1, Par::Seq));
        faer_llt.solve_in_place_with_conj(
            Conj::No,
            MatMut::from_column_major_slice_mut(&mut y, n, 1),
            Par::Seq,
            MemStack::new(&mut buf),
        );
        let mut ax = vec![0.0; n];
        matvec(&a, &x, &mut ax);
        for i in 0..n {
            assert!((x[i] - y[i]).abs() < 1e-14, "{} vs {}", x[i], y[i]);
            assert!((ax[i] - b[i]).abs() < 1e-13);
        }
    }

    #[test]
    fn sturm_count_matches_dense_eigenvalues() {
        // K = tridiag(-1, 2, -1) (fixed-fixed string), M = diag(1..2): count below several mu
        let n = 30;
        let (mut tk, mut tm) = (Vec::new(), Vec::new());
        for i in 0..n {
            tk.push(faer::sparse::Triplet::new(i, i, 2.0));
            tm.push(faer::sparse::Triplet::new(i, i, 1.0 + i as f64 / n as f64));
            if i + 1 < n {
                tk.push(faer::sparse::Triplet::new(i, i + 1, -1.0));
                tk.push(faer::sparse::Triplet::new(i + 1, i, -1.0));
            }
        }
        let k = SparseColMat::<usize, f64>::try_new_from_triplets(n, n, &tk).unwrap();
        let m = SparseColMat::<usize, f64>::try_new_from_triplets(n, n, &tm).unwrap();
        let all = super::super::dense::eigen(&k, &m, n, false, 0).unwrap().values;
        let mut si = ShiftInvert::new();
        for mu in [1e-4, 0.05, 0.5, 1.0, 2.0, 3.9] {
            let expect = all.iter().filter(|&&l| l < mu).count();
            assert_eq!(si.count_below(&k, &m, mu).unwrap(), expect, "mu = {mu}");
        }
        // and the Lanczos result itself (6 lowest) agrees with the dense route
        let e = si.eigen(&k, &m, 6, false, 0).unwrap();
        for (a, b) in e.values.iter().zip(&all) {
            assert!((a - b).abs() < 1e-12 * b.abs());
        }
    }

    #[test]
    fn single_pass_reorthogonalization_keeps_the_vectors_m_orthonormal() {
        // a long run (a fixed-fixed string with a graded mass, 20 of 240 modes, clustered at
        // the top of the shift-inverted spectrum): the Ritz vectors are combinations of the
        // whole basis, so X^T M X = I to rounding only if the basis stayed M-orthonormal
        let n = 240;
        let (mut tk, mut tm) = (Vec::new(), Vec::new());
        for i in 0..n {
            tk.push(faer::sparse::Triplet::new(i, i, 2.0));
            tm.push(faer::sparse::Triplet::new(i, i, 1.0 + (i % 7) as f64 / 7.0));
            if i + 1 < n {
                tk.push(faer::sparse::Triplet::new(i, i + 1, -1.0));
                tk.push(faer::sparse::Triplet::new(i + 1, i, -1.0));
            }
        }
        let k = SparseColMat::<usize, f64>::try_new_from_triplets(n, n, &tk).unwrap();
        let m = SparseColMat::<usize, f64>::try_new_from_triplets(n, n, &tm).unwrap();
        let nev = 20;
        let e = ShiftInvert::new().eigen(&k, &m, nev, true, 0).unwrap();
        let x = e.vectors.expect("asked for");
        let mut mx = vec![0.0; n];
        let mut worst = 0.0f64;
        for a in 0..nev {
            let xa = x.col(a).try_as_col_major().unwrap().as_slice();
            matvec(&m, xa, &mut mx);
            for b in 0..nev {
                let xb = x.col(b).try_as_col_major().unwrap().as_slice();
                let g = dot(xb, &mx) - if a == b { 1.0 } else { 0.0 };
                worst = worst.max(g.abs());
            }
        }
        assert!(worst < 1e-13, "max |X^T M X - I| = {worst:e}");
        let all = super::super::dense::eigen(&k, &m, n, false, 0).unwrap().values;
        for (a, b) in e.values.iter().zip(&all) {
            assert!((a - b).abs() < 1e-11 * b.abs(), "{a} vs {b}");
        }
    }

    /// A pencil whose operator `(K + tau M)^-1` is a given dense symmetric matrix (any
    /// symmetric one makes `A^-1 M` self-adjoint in the M inner product, all Lanczos needs)
    /// and M a graded tridiagonal, for [`lanczos`] alone.
    struct DensePencil {
        n: usize,
        s: Vec<f64>,
        m: SparseColMat<usize, f64>,
    }

    impl Pencil for DensePencil {
        fn n(&self) -> usize {
            self.n
        }
        fn lambda_scale(&self) -> f64 {
            1.0
        }
        fn mass_positive_definite(&mut self) -> bool {
            true
        }
        fn factor_operator(&mut self, _tau: f64) -> bool {
            true
        }
        fn nnz_l(&self) -> usize {
            0
        }
        fn solve(&self, x: &mut [f64], _work: &mut Vec<f64>) {
            let y: Vec<f64> = self.s.chunks_exact(self.n).map(|row| dot(row, x)).collect();
            x.copy_from_slice(&y);
        }
        fn m_matvec(&self, x: &[f64], y: &mut [f64]) {
            matvec(&self.m, x, y);
        }
        fn inertia(&mut self, _mu: f64) -> Option<usize> {
            None
        }
        fn factor_indefinite(&mut self, _tau: f64) -> Option<usize> {
            None
        }
    }

    /// The AVX2 and AVX-512 copies of the Lanczos loop ([`super::super::simd`]) give the bits of
    /// the baseline one (values, vectors, steps) on random dense operators with a tridiagonal M
    /// (the AVX-512 one where the CPU has it).
    #[cfg(any(target_arch = "x86", target_arch = "x86_64"))]
    #[test]
    fn the_avx2_lanczos_gives_the_baseline_bits() {
        if !super::super::simd::cpu_has_avx2() {
            eprintln!("no AVX2 on this CPU: only the baseline copy exists to run");
            return;
        }
        let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        for (n, seed) in [(37, 1), (120, 2), (315, 3)] {
            // S = B B^T / n + diag: symmetric positive definite, random
            let b = start_vector(n * n, seed);
            let mut s = vec![0.0; n * n];
            for i in 0..n {
                for j in 0..n {
                    s[i * n + j] = dot(&b[i * n..(i + 1) * n], &b[j * n..(j + 1) * n]) / n as f64;
                }
                s[i * n + i] += 1.0 + i as f64 / n as f64;
            }
            let mut tm = Vec::new();
            for i in 0..n {
                tm.push(faer::sparse::Triplet::new(i, i, 2.0 + (i % 7) as f64 / 7.0));
                if i + 1 < n {
                    tm.push(faer::sparse::Triplet::new(i, i + 1, 0.3));
                    tm.push(faer::sparse::Triplet::new(i + 1, i, 0.3));
                }
            }
            let m = SparseColMat::<usize, f64>::try_new_from_triplets(n, n, &tm).unwrap();
            let p = DensePencil { n, s, m };
            for want in [1, 6] {
                let base = lanczos_body(&p, n, want, true, &mut Basis::new(n), 1, None, Select::Largest, None).unwrap();
                // SAFETY: the CPU has AVX2 (checked above)
                let fast =
                    unsafe { lanczos_avx2(&p, n, want, true, &mut Basis::new(n), 1, None, Select::Largest, None) }
                        .unwrap();
                assert_eq!(bits(&base.0), bits(&fast.0), "n {n} want {want}");
                assert_eq!(base.2, fast.2, "n {n} want {want}");
                let (vb, vf) = (base.1.unwrap(), fast.1.unwrap());
                for c in 0..want {
                    let col = |v: &Mat<f64>| v.col(c).iter().map(|x| x.to_bits()).collect::<Vec<_>>();
                    assert_eq!(col(&vb), col(&vf), "n {n} want {want} vector {c}");
                }
                if super::super::simd::cpu_has_avx512() {
                    // SAFETY: the CPU has the AVX-512 set (checked just now)
                    let wide = unsafe {
                        lanczos_avx512(&p, n, want, true, &mut Basis::new(n), 1, None, Select::Largest, None)
                    }
                    .unwrap();
                    assert_eq!(bits(&base.0), bits(&wide.0), "AVX-512: n {n} want {want}");
                    assert_eq!(base.2, wide.2, "AVX-512: n {n} want {want}");
                    let vw = wide.1.unwrap();
                    for c in 0..want {
                        let col = |v: &Mat<f64>| v.col(c).iter().map(|x| x.to_bits()).collect::<Vec<_>>();
                        assert_eq!(col(&vb), col(&vw), "AVX-512: n {n} want {want} vector {c}");
                    }
                }
            }
        }
    }

    #[test]
    fn dot_is_the_dot_product() {
        let a: Vec<f64> = (0..37).map(|i| i as f64 * 0.5 - 3.0).collect();
        let b: Vec<f64> = (0..37).map(|i| (i % 5) as f64).collect();
        let naive: f64 = a.iter().zip(&b).map(|(x, y)| x * y).sum();
        assert_eq!(dot(&a, &b), naive); // small integers and halves: exact in any order
    }
}
