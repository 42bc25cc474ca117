//! Block shift-invert Lanczos in the M inner product (paper eq. (35), `K phi = lambda M phi`)
//! with a small block, started from a block fixed per study ([`super::WarmStart::block`]).
//!
//! With `A = K - sigma M` factored once, `Op = A^-1 M` is self-adjoint in the M inner product
//! with eigenvalues `theta = 1 / (lambda - sigma)`. From an M-orthonormal block `Q_0` (the
//! start block, orthonormalized), each step applies `Op` to the last block with one multi-RHS
//! solve ([`super::lanczos::Pencil::solve_block`]: the `b` right-hand sides go through the
//! factor together, so the chain of latency-bound single solves of the single-vector Lanczos
//! becomes `b` times shorter), removes its components along every previous block (one
//! classical Gram-Schmidt pass as two dense products, a second only when the first cancelled
//! more than half of a column's M-norm: "twice is enough"), and M-orthonormalizes the rest by
//! a Cholesky QR of its `b x b` Gram matrix (a second one only when the first factor is
//! ill-conditioned):
//!
//! `Op Q_k = Q_{k-1} B_k^T + Q_k A_k + Q_{k+1} B_{k+1}`,
//!
//! so the projected matrix `T = Q^T M Op Q` is block tridiagonal (diagonal blocks `A_k`,
//! upper triangular `B_k` below them): a band matrix of half-bandwidth `b`. The Ritz test
//! reduces it to a tridiagonal matrix by Givens rotations (Schwarz's band reduction, `O(m^2
//! b)`), accumulating only the last `b` rows of the rotations, and reuses the implicit QL of
//! [`super::lanczos::tridiagonal_eigen`] on those rows: the eigenvalues `theta_i` and the last
//! block `s_i` of their eigenvectors, so the residual of the Ritz pair `(theta_i, Q s_i)` has
//! the M-norm `||B_{k+1} s_i||` (the block analogue of `beta_m |s_mi|`). A pair counts as
//! converged when that is at most [`super::lanczos::TOL`] `|theta_i|`
//! ([`super::lanczos::VALUE_TOL`] without vectors), the test of the single-vector Lanczos, made
//! at steps predicted from the decay of the residuals as there.
//!
//! Which pairs are wanted is the single-vector route's choice: the `want` largest `theta`
//! with a shift below the spectrum (then the Sturm count checks the result), or exactly the
//! `c` negative `theta` with the gap shift, `c` being the number of negative pivots of the
//! indefinite factor (Cauchy interlacing: never more negative Ritz values than that, so `c`
//! converged ones are all of them).
//!
//! Measured on the PaQuad (315 DoFs, 6 modes, values only, +-10 % designs; the start block's
//! column c is the sum of the nominal modes `c, c + b, ...` of the lowest 8,
//! [`super::WarmStart::from_nominal_with_block`]), the block route LOSES for every b, so it
//! is opt-in ([`super::WarmStart::from_nominal`] sets no block):
//! * solves per evaluation over 100 designs at each of the three poses of the tests
//!   (`block_route_statistics` in `tests/mechanism/speed.rs`): single-vector 22.7-22.8,
//!   b = 2: 28.2-28.5, b = 3: 34.1-35.1, b = 4: 39.2-41.8. The block Krylov space of a given
//!   dimension has a lower polynomial degree, and the start (nominal modes, residual ~1e-3)
//!   leaves nothing for the block to gain on clusters.
//! * per call, best of batches on a loaded 2-core machine (`cargo bench --bench ldl_min`):
//!   the factor's solve of 1, 2, 3, 4, 8 right-hand sides 8.6, 12.0, 14.6, 14.1, 19.2 us; the
//!   product with M of 1, 2, 3, 4 vectors 5.3, 6.3, 8.3, 7.2 us. Inside an evaluation (perf)
//!   a 2-wide solve cost 1.7 single solves, not 1.4, and the 2-wide M product no less per
//!   vector than the single one; the reorthogonalization grows with the square of the larger
//!   basis.
//! * `paquad bench --evaluations 2000 --threads 1`, five alternating rounds (loaded machine),
//!   median of the five medians: the single-vector route 0.75-0.80 ms (this build and the one
//!   before it), b = 2: 1.11 ms, b = 3: 1.39 ms, b = 4: 1.49 ms. Instructions per evaluation
//!   (callgrind, 200 evaluations): 5.27 M single-vector, 6.90 M for b = 2, 8.82 M for b = 4.
//!
//! The block route never decides alone: [`super::lanczos::eigen_pencil`] falls back to the
//! single-vector Lanczos (with its deflation) whenever it does not converge within
//! [`max_columns`], meets a (near) rank-deficient block, or (shift below the spectrum) the
//! Sturm count finds an eigenvalue it missed.

use faer::linalg::matmul::matmul;
use faer::{Accum, Mat, MatMut, MatRef, Par};

use super::lanczos::{tridiagonal_eigen, Pencil, Select, TOL, VALUE_TOL};

/// A second Cholesky QR runs when a column's pivot squared falls below this fraction of its
/// squared M-norm (it is nearly dependent on the columns before it). On the PaQuad with b = 4,
/// a test on the ratio of the smallest to the largest pivot instead (below 0.1) left `Q^T M Q
/// - I` at 3.9e-10 on one of 100 +-10 % designs at pose I, and its frequencies 5.5e-10 off;
/// with this test the worst of the 100 is 1.1e-13 (b = 2: 1.9e-14, b = 3: 2.6e-14), the
/// second factorization running at 15 % of the steps (b = 2: 1.1 %, b = 3: 7 %).
const DEPENDENT: f64 = 0.1;

/// A converged block run.
pub(crate) struct BlockRun {
    /// The wanted eigenvalues of the shifted problem, `lambda - sigma`, ascending.
    pub values: Vec<f64>,
    /// Their Ritz vectors (columns, M-orthonormal) when asked for.
    pub vectors: Option<Mat<f64>>,
    /// Solves (columns the operator was applied to).
    pub solves: usize,
}

/// The largest basis (columns) of a block run for `want` pairs on a pencil of order n: as many
/// as the single-vector gap route allows itself (`4 want + 20`), at least ten blocks, rounded
/// up to whole blocks.
pub fn max_columns(want: usize, b: usize, n: usize) -> usize {
    ((4 * want + 20).max(10 * b).div_ceil(b) * b).min(n / b * b)
}

/// The block shift-invert Lanczos from `start` (column-major `n x b`; its columns need not be
/// M-orthonormal) for the pairs `select` names (`want` of them) of the pencil whose operator
/// is factored. `Err(solves)` when it does not converge within [`max_columns`] or a block is
/// (nearly) rank deficient: the caller then takes the single-vector route.
pub(crate) fn block_lanczos<P: Pencil>(
    p: &P,
    want: usize,
    want_vectors: bool,
    start: &[f64],
    select: Select,
) -> Result<BlockRun, usize> {
    let n = p.n();
    let b = start.len() / n.max(1);
    if n == 0 || b == 0 || want == 0 || start.len() != n * b || 2 * b > n {
        return Err(0);
    }
    let tol = if want_vectors { TOL } else { VALUE_TOL };
    let max_m = max_columns(want, b, n);
    let mut basis = BlockBasis { n, b, q: Vec::with_capacity(n * max_m), mq: Vec::with_capacity(n * max_m) };
    // the start block, row-interleaved, and its M-orthonormalization
    let mut x = vec![0.0; n * b];
    for c in 0..b {
        for i in 0..n {
            x[i * b + c] = start[c * n + i];
        }
    }
    if x.iter().any(|v| !v.is_finite()) {
        return Err(0);
    }
    let mut mx = vec![0.0; n * b];
    p.m_matvec_block(&x, &mut mx, b);
    let g = gram(&x, &mx, n, b);
    let scale0 = (0..b).map(|c| g[c * b + c]).fold(0.0f64, f64::max).sqrt();
    let (mut y, mut my) = (vec![0.0; n * b], vec![0.0; n * b]);
    basis.push_orthonormalized(&mut x, &mut mx, &mut y, &mut my, g, 1e-8 * scale0).ok_or(0usize)?;
    let mut diag: Vec<Vec<f64>> = Vec::new(); // A_k, column-major b x b
    let mut off: Vec<Vec<f64>> = Vec::new(); // B_{k+1}, column-major b x b, upper triangular
    let (mut c, mut cacc) = (Vec::new(), Vec::<f64>::new());
    let mut theta_max = 0.0f64;
    // the first test when the basis reaches the single-vector route's first test
    let first = if select == Select::Negative { 2 * want + 6 } else { (2 * want + 6).max(3 * want + 3) };
    let mut next_test = first.div_ceil(b).max(1);
    let mut last_test: Option<(usize, f64)> = None;
    let mut band = BandWork::default();
    let mut k = 0;
    loop {
        let (m0, m1) = (k * b, (k + 1) * b);
        // X = Op Q_k = A^-1 (M Q_k)
        for cc in 0..b {
            let col = &basis.mq[(m0 + cc) * n..(m0 + cc + 1) * n];
            for (i, v) in col.iter().enumerate() {
                x[i * b + cc] = *v;
            }
        }
        p.solve_block(&mut x, b);
        if x.iter().any(|v| !v.is_finite()) {
            return Err(m1);
        }
        // the block three-term recurrence (X minus its components along Q_{k-1} and Q_k), then
        // full reorthogonalization against Q_0..Q_k: one pass, a second if it cancelled more
        // than half of a column's M-norm (the norm before is `||x_after||^2 + ||c||^2`)
        cacc.clear();
        cacc.resize(m1 * b, 0.0);
        basis.project(&mut x, m0.saturating_sub(b), m1, m1, &mut c, &mut cacc);
        basis.project(&mut x, 0, m1, m1, &mut c, &mut cacc);
        p.m_matvec_block(&x, &mut mx, b);
        let mut g = gram(&x, &mx, n, b);
        let cancelled = (0..b).any(|l| {
            let c2: f64 = c[l * m1..(l + 1) * m1].iter().map(|v| v * v).sum();
            g[l * b + l] < 0.49 * (g[l * b + l] + c2)
        });
        if cancelled {
            basis.project(&mut x, 0, m1, m1, &mut c, &mut cacc);
            p.m_matvec_block(&x, &mut mx, b);
            g = gram(&x, &mx, n, b);
        }
        // A_k: the coefficients along Q_k (symmetrized)
        let mut a = vec![0.0; b * b];
        for j in 0..b {
            for i in 0..b {
                a[j * b + i] = 0.5 * (cacc[j * m1 + m0 + i] + cacc[i * m1 + m0 + j]);
            }
            theta_max = theta_max.max(a[j * b + j].abs());
        }
        if !theta_max.is_finite() {
            return Err(m1);
        }
        diag.push(a);
        // the next block's R (G = R^T R) and its coupling B_{k+1} = R; a (nearly) dependent
        // block (an invariant subspace reached, or rounding) ends the run after a last test
        let floor = 1e-12 * theta_max;
        let r = cholesky_upper(&g, b).filter(|r| (0..b).all(|i| r[i * b + i] > floor));
        let steps = k + 1;
        let last = m1 + b > max_m || r.is_none();
        if last || (steps >= next_test && m1 >= want) {
            match ritz_test(&basis, &diag, &off, &g, want, want_vectors, tol, select, &mut band) {
                Ok(mut run) => {
                    run.solves = m1;
                    return Ok(run);
                }
                Err(worst) => {
                    if last {
                        return Err(m1);
                    }
                    // residuals fall about geometrically: test again when the decay since the
                    // last test predicts convergence (the next step without a history)
                    let skip = match last_test {
                        Some((s0, w0)) if w0 > worst && worst > 1.0 => {
                            let rate = (w0 / worst).ln() / (steps - s0) as f64;
                            (worst.ln() / rate).floor().clamp(1.0, 8.0) as usize
                        }
                        _ => 1,
                    };
                    last_test = worst.is_finite().then_some((steps, worst));
                    next_test = steps + skip;
                }
            }
        }
        let r = r.expect("tested above");
        off.push(basis.push_factored(&mut x, &mut mx, &mut y, &mut my, r, &g, floor).ok_or(m1)?);
        k += 1;
    }
}

/// The M-orthonormal basis: `Q` and `M Q` as contiguous column-major `n x m` arrays.
struct BlockBasis {
    n: usize,
    b: usize,
    q: Vec<f64>,
    mq: Vec<f64>,
}

impl BlockBasis {
    /// One classical Gram-Schmidt pass against the basis columns `lo..hi`: `C = (M Q)^T X`,
    /// `X <- X - Q C` (x row-interleaved `n x b`, `c` column-major `(hi - lo) x b`, two dense
    /// products); `C` is added to the rows `lo..hi` of `cacc` (column-major `ld x b`).
    fn project(&self, x: &mut [f64], lo: usize, hi: usize, ld: usize, c: &mut Vec<f64>, cacc: &mut [f64]) {
        let (n, b, m) = (self.n, self.b, hi - lo);
        let (q, mq) = (&self.q[n * lo..n * hi], &self.mq[n * lo..n * hi]);
        c.clear();
        c.resize(m * b, 0.0);
        match b {
            1 => project_lanes::<1>(q, mq, n, x, c),
            2 => project_lanes::<2>(q, mq, n, x, c),
            3 => project_lanes::<3>(q, mq, n, x, c),
            4 => project_lanes::<4>(q, mq, n, x, c),
            _ => {
                let (q, mq) = (MatRef::from_column_major_slice(q, n, m), MatRef::from_column_major_slice(mq, n, m));
                let cm = MatMut::from_column_major_slice_mut(c, m, b);
                matmul(cm, Accum::Replace, mq.transpose(), MatRef::from_row_major_slice(x, n, b), 1.0, Par::Seq);
                let cr = MatRef::from_column_major_slice(c, m, b);
                matmul(MatMut::from_row_major_slice_mut(x, n, b), Accum::Add, q, cr, -1.0, Par::Seq);
            }
        }
        for l in 0..b {
            cacc[l * ld + lo..l * ld + hi].iter_mut().zip(&c[l * m..(l + 1) * m]).for_each(|(a, v)| *a += v);
        }
    }

    /// M-orthonormalize the row-interleaved block `w` (with `mw = M w` and its Gram matrix
    /// `g`) and append it ([`BlockBasis::push_factored`]).
    fn push_orthonormalized(
        &mut self,
        w: &mut [f64],
        mw: &mut [f64],
        y: &mut [f64],
        my: &mut [f64],
        g: Vec<f64>,
        floor: f64,
    ) -> Option<Vec<f64>> {
        let r = cholesky_upper(&g, self.b)?;
        self.push_factored(w, mw, y, my, r, &g, floor)
    }

    /// Append `w R^-1` (and `M w R^-1`) for the Cholesky factor R of the block's Gram matrix
    /// (Cholesky QR), once more when a column is nearly dependent on the ones before it (its
    /// pivot squared below [`DEPENDENT`] times its squared M-norm: the loss of orthogonality
    /// grows with the square of the condition number);
    /// returns `B` with `w = Q_new B` (column-major, upper triangular). `None` if a pivot of
    /// R falls below `floor` (a nearly dependent block). `y`, `my` are scratch.
    fn push_factored(
        &mut self,
        w: &mut [f64],
        mw: &mut [f64],
        y: &mut [f64],
        my: &mut [f64],
        r1: Vec<f64>,
        g: &[f64],
        floor: f64,
    ) -> Option<Vec<f64>> {
        let (n, b) = (self.n, self.b);
        let pivots: Vec<f64> = (0..b).map(|i| r1[i * b + i]).collect();
        if pivots.iter().any(|&d| !(d > floor)) {
            return None;
        }
        right_solve_upper(w, y, &r1, n, b);
        right_solve_upper(mw, my, &r1, n, b);
        // a column nearly dependent on the ones before it (its pivot far below its norm)
        let dependent = pivots.iter().enumerate().any(|(i, &d)| d * d < DEPENDENT * g[i * b + i]);
        let bm = if dependent {
            let r2 = cholesky_upper(&gram(y, my, n, b), b)?;
            w.copy_from_slice(y);
            mw.copy_from_slice(my);
            right_solve_upper(w, y, &r2, n, b);
            right_solve_upper(mw, my, &r2, n, b);
            // B = R2 R1
            let mut bm = vec![0.0; b * b];
            for j in 0..b {
                for i in 0..=j {
                    bm[j * b + i] = (i..=j).map(|l| r2[l * b + i] * r1[j * b + l]).sum();
                }
            }
            bm
        } else {
            r1
        };
        for cc in 0..b {
            self.q.extend((0..n).map(|i| y[i * b + cc]));
            self.mq.extend((0..n).map(|i| my[i * b + cc]));
        }
        Some(bm)
    }
}

/// One Gram-Schmidt pass of [`BlockBasis::project`] for `B` lanes (row-interleaved x) against
/// the column-major `n x m` `q` (and `mq = M q`): `c = mq^T x` (column-major `m x B`), then `x
/// -= q c`; two basis columns at a time, each row's B lanes together (a fixed order of the sums).
#[inline(always)]
fn project_lanes<const B: usize>(q: &[f64], mq: &[f64], n: usize, x: &mut [f64], c: &mut [f64]) {
    let m = q.len() / n;
    let mut j = 0;
    while j < m {
        let two = j + 1 < m;
        let (u, v) = (&mq[j * n..(j + 1) * n], &mq[(j + two as usize) * n..(j + 1 + two as usize) * n]);
        let (mut a0, mut a1) = ([0.0f64; B], [0.0f64; B]);
        for (i, xr) in x.chunks_exact(B).enumerate() {
            for l in 0..B {
                a0[l] += u[i] * xr[l];
                a1[l] += v[i] * xr[l];
            }
        }
        for l in 0..B {
            c[l * m + j] = a0[l];
            if two {
                c[l * m + j + 1] = a1[l];
            }
        }
        j += 2;
    }
    let mut j = 0;
    while j < m {
        let two = j + 1 < m;
        let (u, v) = (&q[j * n..(j + 1) * n], &q[(j + two as usize) * n..(j + 1 + two as usize) * n]);
        let mut c0 = [0.0f64; B];
        let mut c1 = [0.0f64; B];
        for l in 0..B {
            c0[l] = c[l * m + j];
            c1[l] = if two { c[l * m + j + 1] } else { 0.0 };
        }
        for (i, xr) in x.chunks_exact_mut(B).enumerate() {
            for l in 0..B {
                xr[l] -= u[i] * c0[l] + v[i] * c1[l];
            }
        }
        j += 2;
    }
}

/// `G = X^T Y` (column-major `b x b`, symmetrized) for row-interleaved `n x b` X and Y.
fn gram(x: &[f64], y: &[f64], n: usize, b: usize) -> Vec<f64> {
    let mut g = vec![0.0; b * b];
    match b {
        2 => gram_lanes::<2>(x, y, &mut g),
        3 => gram_lanes::<3>(x, y, &mut g),
        4 => gram_lanes::<4>(x, y, &mut g),
        _ => {
            for (xr, yr) in x.chunks_exact(b).zip(y.chunks_exact(b)).take(n) {
                for j in 0..b {
                    for i in 0..=j {
                        g[j * b + i] += xr[i] * yr[j];
                    }
                }
            }
        }
    }
    // the lower triangle from the upper: X^T M X is symmetric, and M x_i . x_j is summed as
    // x_i . M x_j would be to rounding only
    for j in 0..b {
        for i in 0..j {
            g[i * b + j] = g[j * b + i];
        }
    }
    g
}

/// The upper triangle of `X^T Y` (column-major `B x B`) into `g`, for B-lane row-interleaved
/// X and Y.
#[inline(always)]
fn gram_lanes<const B: usize>(x: &[f64], y: &[f64], g: &mut [f64]) {
    let mut acc = [[0.0f64; B]; B];
    for (xr, yr) in x.chunks_exact(B).zip(y.chunks_exact(B)) {
        for j in 0..B {
            for i in 0..B {
                acc[j][i] += xr[i] * yr[j];
            }
        }
    }
    for j in 0..B {
        for i in 0..=j {
            g[j * B + i] = acc[j][i];
        }
    }
}

/// Upper Cholesky factor R (column-major) of a symmetric `b x b` G = R^T R; `None` if G is not
/// numerically positive definite.
fn cholesky_upper(g: &[f64], b: usize) -> Option<Vec<f64>> {
    let mut r = vec![0.0; b * b];
    for j in 0..b {
        for i in 0..=j {
            let s = g[j * b + i] - (0..i).map(|l| r[i * b + l] * r[j * b + l]).sum::<f64>();
            if i == j {
                if !(s > 0.0) || !s.is_finite() {
                    return None;
                }
                r[j * b + j] = s.sqrt();
            } else {
                r[j * b + i] = s / r[i * b + i];
            }
        }
    }
    Some(r)
}

/// `Y = X R^-1` for a row-interleaved `n x b` X and an upper triangular R (column-major):
/// `R^-1` formed once (back substitution), then each row times it.
fn right_solve_upper(x: &[f64], y: &mut [f64], r: &[f64], n: usize, b: usize) {
    let mut rinv = vec![0.0; b * b];
    for j in 0..b {
        rinv[j * b + j] = 1.0 / r[j * b + j];
        for i in (0..j).rev() {
            let s: f64 = (i + 1..=j).map(|l| r[l * b + i] * rinv[j * b + l]).sum();
            rinv[j * b + i] = -s / r[i * b + i];
        }
    }
    match b {
        1 => right_mul_lanes::<1>(x, y, &rinv, n),
        2 => right_mul_lanes::<2>(x, y, &rinv, n),
        3 => right_mul_lanes::<3>(x, y, &rinv, n),
        4 => right_mul_lanes::<4>(x, y, &rinv, n),
        _ => {
            for (xr, yr) in x.chunks_exact(b).zip(y.chunks_exact_mut(b)).take(n) {
                for j in 0..b {
                    yr[j] = (0..=j).map(|l| xr[l] * rinv[j * b + l]).sum();
                }
            }
        }
    }
}

/// `y = x U` row by row for B-lane row-interleaved x, y and an upper triangular column-major U.
#[inline(always)]
fn right_mul_lanes<const B: usize>(x: &[f64], y: &mut [f64], u: &[f64], n: usize) {
    let mut uu = [[0.0f64; B]; B];
    for j in 0..B {
        for l in 0..=j {
            uu[l][j] = u[j * B + l];
        }
    }
    for (xr, yr) in x.chunks_exact(B).zip(y.chunks_exact_mut(B)).take(n) {
        let mut acc = [0.0f64; B];
        for l in 0..B {
            for j in 0..B {
                acc[j] += xr[l] * uu[l][j];
            }
        }
        yr.copy_from_slice(&acc);
    }
}

/// Buffers of the Ritz test.
#[derive(Default)]
struct BandWork {
    t: Vec<f64>,
    d: Vec<f64>,
    e: Vec<f64>,
    z: Vec<f64>,
}

/// `T` of the first `steps` blocks (dense row-major `m x m`, `m = steps b`).
fn block_tridiagonal(diag: &[Vec<f64>], off: &[Vec<f64>], b: usize, t: &mut Vec<f64>) -> usize {
    let m = diag.len() * b;
    t.clear();
    t.resize(m * m, 0.0);
    for (k, a) in diag.iter().enumerate() {
        for j in 0..b {
            for i in 0..b {
                t[(k * b + i) * m + k * b + j] = a[j * b + i];
            }
        }
    }
    for (k, bm) in off.iter().enumerate().take(diag.len().saturating_sub(1)) {
        // T[(k+1) block, k block] = B_{k+1}, and its transpose above the diagonal
        for j in 0..b {
            for i in 0..b {
                t[((k + 1) * b + i) * m + k * b + j] = bm[j * b + i];
                t[(k * b + j) * m + (k + 1) * b + i] = bm[j * b + i];
            }
        }
    }
    m
}

/// Reduce the symmetric band matrix `t` (dense row-major `m x m`, half-bandwidth `bw`) to
/// tridiagonal form by Givens rotations (H. R. Schwarz, Tridiagonalization of a symmetric band
/// matrix, Numer. Math. 12 (1968)): column by column, the entries below the subdiagonal from
/// the bottom up, each rotation's fill (`bw` rows further down) chased off the end. `t = Z
/// T_tri Z^T`; each rotation is applied to the columns of `z` (`rows x m`, row-major), which
/// should start as rows of the identity. Returns the diagonal and subdiagonal in `d`, `e`
/// (`e[m-1] = 0`).
pub(crate) fn band_to_tridiagonal(
    t: &mut [f64],
    m: usize,
    bw: usize,
    z: &mut [f64],
    rows: usize,
    d: &mut Vec<f64>,
    e: &mut Vec<f64>,
) {
    debug_assert!(t.len() == m * m && z.len() == rows * m);
    // the rotation in the plane (q-1, q) that zeroes t[q][col] against t[q-1][col]
    let rotate = |t: &mut [f64], z: &mut [f64], q: usize, col: usize| {
        let p = q - 1;
        let (a, bb) = (t[p * m + col], t[q * m + col]);
        if bb == 0.0 {
            return;
        }
        let r = (a * a + bb * bb).sqrt(); // O(1) entries: no overflow
        let (c, s) = (a / r, bb / r);
        // nonzeros of rows p, q: columns col .. q + bw + 1 (the band plus one bulge)
        let hi = (q + bw + 2).min(m);
        for j in col..hi {
            let (u, v) = (t[p * m + j], t[q * m + j]);
            t[p * m + j] = c * u + s * v;
            t[q * m + j] = c * v - s * u;
        }
        for i in col..hi {
            let (u, v) = (t[i * m + p], t[i * m + q]);
            t[i * m + p] = c * u + s * v;
            t[i * m + q] = c * v - s * u;
        }
        t[q * m + col] = 0.0;
        t[col * m + q] = 0.0;
        for k in 0..rows {
            let (u, v) = (z[k * m + p], z[k * m + q]);
            z[k * m + p] = c * u + s * v;
            z[k * m + q] = c * v - s * u;
        }
    };
    if bw > 1 {
        for j in 0..m.saturating_sub(2) {
            for i in (j + 2..=(j + bw).min(m - 1)).rev() {
                rotate(t, z, i, j);
                // chase the fill at (i + bw, i - 1) down the band
                let (mut row, mut col) = (i + bw, i - 1);
                while row < m {
                    rotate(t, z, row, col);
                    col = row - 1;
                    row += bw;
                }
            }
        }
    }
    d.clear();
    d.extend((0..m).map(|i| t[i * m + i]));
    e.clear();
    e.extend((0..m).map(|i| if i + 1 < m { t[(i + 1) * m + i] } else { 0.0 }));
}

/// The Rayleigh-Ritz step on the block tridiagonal `T` of the blocks so far, with `g` the Gram
/// matrix of the next (unnormalized) block, `g = B_{k+1}^T B_{k+1}`: the converged run if every pair `select` names (`want` of
/// them) passes the residual test, else the worst ratio of a wanted pair's residual to its
/// tolerance (infinite if the eigen-solve failed or the count is not yet `want`).
#[allow(clippy::too_many_arguments)]
fn ritz_test(
    basis: &BlockBasis,
    diag: &[Vec<f64>],
    off: &[Vec<f64>],
    g: &[f64],
    want: usize,
    want_vectors: bool,
    tol: f64,
    select: Select,
    w: &mut BandWork,
) -> Result<BlockRun, f64> {
    let (n, b) = (basis.n, basis.b);
    let m = block_tridiagonal(diag, off, b, &mut w.t);
    // scale to O(1) entries (the rotations then neither overflow nor underflow)
    let s = w.t.iter().fold(0.0f64, |a, v| a.max(v.abs()));
    let s = if s > 0.0 { s } else { 1.0 };
    w.t.iter_mut().for_each(|v| *v /= s);
    let t_scaled = want_vectors.then(|| w.t.clone());
    // the last b rows of the identity
    w.z.clear();
    w.z.resize(b * m, 0.0);
    (0..b).for_each(|k| w.z[k * m + m - b + k] = 1.0);
    band_to_tridiagonal(&mut w.t, m, b, &mut w.z, b, &mut w.d, &mut w.e);
    if !tridiagonal_eigen(&mut w.d, &mut w.e, &mut w.z, b) {
        return Err(f64::INFINITY);
    }
    let theta: Vec<f64> = w.d.iter().map(|v| v * s).collect();
    let idx: Vec<usize> = match select {
        // never more negative Ritz values than negative eigenvalues (Cauchy interlacing)
        Select::Negative => (0..m).filter(|&i| theta[i] < 0.0).collect(),
        Select::Largest => {
            let mut idx: Vec<usize> = (0..m).collect();
            idx.sort_by(|&x, &y| theta[y].partial_cmp(&theta[x]).unwrap_or(std::cmp::Ordering::Equal));
            idx.truncate(want);
            idx
        }
    };
    let mut worst = 0.0f64;
    for &i in &idx {
        // || B_{k+1} s_last ||^2 = s_last^T G s_last
        let sl = |row: usize| w.z[row * m + i];
        let res2: f64 = (0..b).map(|c| sl(c) * (0..b).map(|rr| g[c * b + rr] * sl(rr)).sum::<f64>()).sum();
        worst = worst.max(res2.max(0.0).sqrt() / (tol * theta[i].abs()));
    }
    if idx.len() != want {
        return Err(f64::INFINITY);
    }
    if !(worst <= 1.0) {
        return Err(worst);
    }
    let mut out: Vec<(f64, usize)> = idx.iter().map(|&i| (1.0 / theta[i], i)).collect();
    out.sort_by(|a, c| a.0.partial_cmp(&c.0).unwrap_or(std::cmp::Ordering::Equal));
    if out.iter().any(|v| !v.0.is_finite()) {
        return Err(f64::INFINITY);
    }
    let vectors = match t_scaled {
        Some(mut t) => {
            // the full run: the same rotations, so the same values in the same order
            let mut z = vec![0.0; m * m];
            (0..m).for_each(|k| z[k * m + k] = 1.0);
            band_to_tridiagonal(&mut t, m, b, &mut z, m, &mut w.d, &mut w.e);
            if !tridiagonal_eigen(&mut w.d, &mut w.e, &mut z, m) {
                return Err(f64::INFINITY);
            }
            let sv = Mat::<f64>::from_fn(m, out.len(), |row, c| z[row * m + out[c].1]);
            let mut y = Mat::<f64>::zeros(n, out.len());
            let q = MatRef::from_column_major_slice(&basis.q[..n * m], n, m);
            matmul(y.as_mut(), Accum::Replace, q, sv.as_ref(), 1.0, Par::Seq);
            Some(y)
        }
        None => None,
    };
    Ok(BlockRun { values: out.into_iter().map(|v| v.0).collect(), vectors, solves: 0 })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn band_reduction_keeps_the_eigenvalues_and_tracks_the_last_rows() {
        // a symmetric band matrix of half-bandwidth 3 with an upper triangular coupling block
        // pattern (some band entries exactly zero), m = 14
        let (m, bw) = (14, 3);
        let mut t = vec![0.0; m * m];
        for i in 0..m {
            for j in i..(i + bw + 1).min(m) {
                let v = if (i + j) % 5 == 0 {
                    0.0
                } else {
                    ((i * 7 + j * 3) as f64).sin() + if i == j { 3.0 } else { 0.0 }
                };
                t[i * m + j] = v;
                t[j * m + i] = v;
            }
        }
        let dense = nalgebra::DMatrix::from_row_slice(m, m, &t);
        let mut reference: Vec<f64> = dense.symmetric_eigenvalues().iter().copied().collect();
        reference.sort_by(|a, b| a.partial_cmp(b).unwrap());
        // full Z: T = Z T_tri Z^T
        let (mut tt, mut z) = (t.clone(), vec![0.0; m * m]);
        (0..m).for_each(|k| z[k * m + k] = 1.0);
        let (mut d, mut e) = (Vec::new(), Vec::new());
        band_to_tridiagonal(&mut tt, m, bw, &mut z, m, &mut d, &mut e);
        for i in 0..m {
            for j in 0..m {
                if i.abs_diff(j) > 1 {
                    assert!(tt[i * m + j].abs() < 1e-14, "({i}, {j}) = {}", tt[i * m + j]);
                }
            }
        }
        let zm = nalgebra::DMatrix::from_row_slice(m, m, &z);
        let tri = nalgebra::DMatrix::from_fn(m, m, |i, j| {
            if i == j {
                d[i]
            } else if i == j + 1 {
                e[j]
            } else if j == i + 1 {
                e[i]
            } else {
                0.0
            }
        });
        assert!((&zm * tri * zm.transpose() - &dense).norm() < 1e-13);
        // the eigenpairs from the last rows only agree with a dense solver
        let mut last = vec![0.0; bw * m];
        (0..bw).for_each(|k| last[k * m + m - bw + k] = 1.0);
        let mut tt = t.clone();
        band_to_tridiagonal(&mut tt, m, bw, &mut last, bw, &mut d, &mut e);
        let (mut dl, mut el) = (d.clone(), e.clone());
        assert!(tridiagonal_eigen(&mut dl, &mut el, &mut last, bw));
        let mut got = dl.clone();
        got.sort_by(|a, b| a.partial_cmp(b).unwrap());
        for (a, b) in got.iter().zip(&reference) {
            assert!((a - b).abs() < 1e-13, "{a} vs {b}");
        }
        let eig = dense.clone().symmetric_eigen();
        for i in 0..m {
            // the dense eigenvector of the same (simple) eigenvalue, up to sign
            let k = (0..m)
                .min_by(|&a, &c| (eig.eigenvalues[a] - dl[i]).abs().total_cmp(&(eig.eigenvalues[c] - dl[i]).abs()))
                .unwrap();
            let v = eig.eigenvectors.column(k);
            let sign = if v[m - 1] * last[(bw - 1) * m + i] < 0.0 { -1.0 } else { 1.0 };
            for r in 0..bw {
                assert!((sign * v[m - bw + r] - last[r * m + i]).abs() < 1e-12, "pair {i} row {r}");
            }
        }
    }
}
