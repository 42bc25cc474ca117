//! Block shift-invert Lanczos in the M inner product (paper eq. (35), `K phi = lambda M phi`),
//! started from a block fixed per study: the nominal design's lowest M-orthonormal modes
//! ([`super::WarmStart::block`]).
//!
//! With `A = K - sigma M` factored once, `Op = A^-1 M` is self-adjoint in the M inner product
//! with eigenvalues `theta = 1 / (lambda - sigma)`. From an M-orthonormal block `Q_0` (the
//! start block, orthonormalized), each step applies `Op` to the last block with one multi-RHS
//! solve ([`super::lanczos::Pencil::solve_block`]), removes its components along every
//! previous block (classical Gram-Schmidt twice, as dense matrix products), and
//! M-orthonormalizes the rest by Cholesky QR twice:
//!
//! `Op Q_k = Q_{k-1} B_k^T + Q_k A_k + Q_{k+1} B_{k+1}`,
//!
//! so the projected matrix `T = Q^T M Op Q` is block tridiagonal (diagonal blocks `A_k`,
//! off-diagonal `B_k`). Its eigenpairs `(theta_i, s_i)` (a small dense symmetric eigen-solve)
//! are the Ritz pairs `(theta_i, Q s_i)`, whose residual has the M-norm
//! `|| Op Q s_i - theta_i Q s_i ||_M = sqrt(s_l^T G s_l)` with `s_l` the last block of rows of
//! `s_i` and `G = W^T M W` the Gram matrix of the last block after orthogonalization (`W =
//! Q_{k+1} B_{k+1}`, so `G = B_{k+1}^T B_{k+1}`: the block analogue of `beta_m |s_mi|`). A pair
//! counts as converged when this residual is at most [`super::lanczos::TOL`] `|theta_i|`
//! ([`super::lanczos::VALUE_TOL`] without vectors), the test of the single-vector Lanczos.
//!
//! A study's samples are perturbations of its nominal design, so the start block nearly spans
//! their lowest modes. On the PaQuad model that is not enough to make the block route pay, so
//! it is opt-in ([`super::WarmStart::from_nominal_with_block`]): over +-10 % designs at pose I
//! (values only, `paquad bench`), a start block of the nominal 6, 8, 10 or 12 modes took 41.9,
//! 55.8, 60.0 and 72.0 solves per evaluation (about 7 block steps) against 22.8 steps of the
//! single-vector Lanczos, and 1.25-2.0 ms against 0.52 ms per evaluation. The start block's
//! relative residual is about 1e-3, the gap beyond the block is small (`lambda_9 / lambda_6 =
//! 1.27` at pose I), so each block step gains only 1.3-2.4 orders, and the full
//! reorthogonalization grows with the square of the basis (8 columns a step). It finds the
//! copies of a multiple eigenvalue directly (tested), where the single-vector route needs its
//! Sturm-driven deflation.
//!
//! The block route never decides alone:
//! [`super::lanczos::eigen_pencil`] checks its result by the Sturm count and falls back to the
//! single-vector Lanczos with deflation whenever the block route does not converge within
//! [`MAX_BLOCK_STEPS`], meets a (near) rank-deficient block, or the count disagrees.

use faer::linalg::matmul::matmul;
use faer::{Accum, Mat, MatMut, MatRef, Par};
use nalgebra::{DMatrix, SymmetricEigen};

use super::lanczos::{Pencil, TOL, VALUE_TOL};

/// Block steps after which the block route gives up (and the single-vector route runs).
pub const MAX_BLOCK_STEPS: usize = 10;

/// A converged block run.
pub(crate) struct BlockRun {
    /// The lowest wanted eigenvalues of the shifted problem, `lambda - sigma`, ascending.
    pub values: Vec<f64>,
    /// Their Ritz vectors (columns, M-orthonormal) when asked for.
    pub vectors: Option<Mat<f64>>,
    /// Solves (columns the operator was applied to).
    pub solves: usize,
}

/// The block shift-invert Lanczos from `start` (column-major `n x b`, its columns need not be
/// M-orthonormal), for the `want` lowest eigenpairs of the pencil whose operator is factored.
/// `None` when it does not converge within [`MAX_BLOCK_STEPS`] (or the basis would exceed n),
/// or when a block is (nearly) rank deficient: the caller then takes the single-vector route.
pub(crate) fn block_lanczos<P: Pencil>(p: &P, want: usize, want_vectors: bool, start: &[f64]) -> Option<BlockRun> {
    let n = p.n();
    let b = start.len() / n.max(1);
    if n == 0 || b == 0 || b < want || start.len() != n * b || 2 * b > n {
        return None;
    }
    let tol = if want_vectors { TOL } else { VALUE_TOL };
    let max_dim = (MAX_BLOCK_STEPS * b).min(n);
    let mut basis = BlockBasis { n, b, q: Vec::with_capacity(n * max_dim), mq: Vec::with_capacity(n * max_dim) };
    // the start block, row-interleaved, and its M-orthonormalization
    let mut w = vec![0.0; n * b];
    for c in 0..b {
        for i in 0..n {
            w[i * b + c] = start[c * n + i];
        }
    }
    let mut mw = vec![0.0; n * b];
    p.m_matvec_block(&w, &mut mw, b);
    if w.iter().any(|v| !v.is_finite()) {
        return None;
    }
    let g = gram(&w, &mw, n, b);
    let scale0 = (0..b).map(|c| g[c * b + c]).fold(0.0f64, f64::max).sqrt();
    basis.push_orthonormalized(&mut w, &mut mw, g, 1e-8 * scale0)?;
    let mut diag: Vec<Vec<f64>> = Vec::new(); // A_k, column-major b x b
    let mut off: Vec<Vec<f64>> = Vec::new(); // B_{k+1}, column-major b x b
    let mut x = vec![0.0; n * b];
    let mut c = Vec::new();
    let mut cacc = Vec::new();
    let mut theta_max = 0.0f64;
    let mut next_test = 1;
    let mut last_test: Option<(usize, f64)> = None;
    for k in 0..MAX_BLOCK_STEPS {
        let (m0, m1) = (k * b, (k + 1) * b);
        // X = Op Q_k = A^-1 (M Q_k)
        for cc in 0..b {
            let col = &basis.mq[(m0 + cc) * n..(m0 + cc + 1) * n];
            for i in 0..n {
                x[i * b + cc] = col[i];
            }
        }
        p.solve_block(&mut x, b);
        if x.iter().any(|v| !v.is_finite()) {
            return None;
        }
        // full reorthogonalization (CGS2) against Q_0..Q_k; the coefficients along Q_k are A_k
        basis.orthogonalize(&mut x, m1, &mut c, &mut cacc);
        let mut a = vec![0.0; b * b];
        for j in 0..b {
            for i in 0..b {
                a[j * b + i] = 0.5 * (cacc[j * m1 + m0 + i] + cacc[i * m1 + m0 + j]);
            }
            theta_max = theta_max.max(a[j * b + j].abs());
        }
        diag.push(a);
        p.m_matvec_block(&x, &mut mw, b);
        let g = gram(&x, &mw, n, b);
        if m1 >= want && k + 1 >= next_test {
            match ritz_test(&basis, &diag, &off, &g, want, want_vectors, tol, k + 1) {
                Ok(run) => return Some(run),
                Err(worst) => {
                    // residuals fall about geometrically: test again when the decay since the
                    // last test predicts convergence (the next step without a history)
                    let skip = match last_test {
                        Some((s0, w0)) if w0 > worst && worst > 1.0 => {
                            let rate = (w0 / worst).ln() / (k + 1 - s0) as f64;
                            (worst.ln() / rate).floor().clamp(1.0, 4.0) as usize
                        }
                        _ => 1,
                    };
                    last_test = Some((k + 1, worst));
                    next_test = k + 1 + skip;
                }
            }
        }
        if m1 + b > max_dim {
            return None;
        }
        off.push(basis.push_orthonormalized(&mut x, &mut mw, g, 1e-10 * theta_max)?);
    }
    None
}

/// The M-orthonormal basis: `Q` and `M Q` as contiguous column-major `n x m` arrays.
struct BlockBasis {
    n: usize,
    b: usize,
    q: Vec<f64>,
    mq: Vec<f64>,
}

impl BlockBasis {
    /// `x <- (I - Q Q^T M)^2 x` for the first `m` basis columns (x row-interleaved `n x b`);
    /// `cacc` (column-major `m x b`) gets the sum of both passes' coefficients.
    fn orthogonalize(&self, x: &mut [f64], m: usize, c: &mut Vec<f64>, cacc: &mut Vec<f64>) {
        let (n, b) = (self.n, self.b);
        let q = MatRef::from_column_major_slice(&self.q[..n * m], n, m);
        let mq = MatRef::from_column_major_slice(&self.mq[..n * m], n, m);
        c.clear();
        c.resize(m * b, 0.0);
        cacc.clear();
        cacc.resize(m * b, 0.0);
        for _ in 0..2 {
            let cm = MatMut::from_column_major_slice_mut(c, m, b);
            matmul(cm, Accum::Replace, mq.transpose(), MatRef::from_row_major_slice(x, n, b), 1.0, Par::Seq);
            let cr = MatRef::from_column_major_slice(c, m, b);
            matmul(MatMut::from_row_major_slice_mut(x, n, b), Accum::Add, q, cr, -1.0, Par::Seq);
            cacc.iter_mut().zip(c.iter()).for_each(|(a, v)| *a += v);
        }
    }

    /// M-orthonormalize the row-interleaved block `w` (with `mw = M w` and its Gram matrix
    /// `g`) by Cholesky QR twice and append it: `w = Q_new B`; returns B (column-major, upper
    /// triangular). `None` if a pivot of B falls below `floor` (a nearly dependent block).
    fn push_orthonormalized(&mut self, w: &mut [f64], mw: &mut [f64], g: Vec<f64>, floor: f64) -> Option<Vec<f64>> {
        let (n, b) = (self.n, self.b);
        let r1 = cholesky_upper(&g, b)?;
        if (0..b).any(|i| !(r1[i * b + i] > floor)) {
            return None;
        }
        right_solve_upper(w, &r1, n, b);
        right_solve_upper(mw, &r1, n, b);
        let r2 = cholesky_upper(&gram(w, mw, n, b), b)?;
        right_solve_upper(w, &r2, n, b);
        right_solve_upper(mw, &r2, n, b);
        // B = R2 R1
        let mut bm = vec![0.0; b * b];
        for j in 0..b {
            for i in 0..=j {
                bm[j * b + i] = (i..=j).map(|l| r2[l * b + i] * r1[j * b + l]).sum();
            }
        }
        for cc in 0..b {
            self.q.extend((0..n).map(|i| w[i * b + cc]));
            self.mq.extend((0..n).map(|i| mw[i * b + cc]));
        }
        Some(bm)
    }
}

/// `G = X^T Y` (column-major `b x b`, symmetrized) for row-interleaved `n x b` X and Y.
fn gram(x: &[f64], y: &[f64], n: usize, b: usize) -> Vec<f64> {
    let mut g = vec![0.0; b * b];
    matmul(
        MatMut::from_column_major_slice_mut(&mut g, b, b),
        Accum::Replace,
        MatRef::from_row_major_slice(x, n, b).transpose(),
        MatRef::from_row_major_slice(y, n, b),
        1.0,
        Par::Seq,
    );
    for j in 0..b {
        for i in 0..j {
            let s = 0.5 * (g[j * b + i] + g[i * b + j]);
            g[j * b + i] = s;
            g[i * b + j] = s;
        }
    }
    g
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

/// `X <- X R^-1` for a row-interleaved `n x b` X and an upper triangular R (column-major):
/// `R^-1` formed once (b x b), then one dense product.
fn right_solve_upper(x: &mut [f64], r: &[f64], n: usize, b: usize) {
    let mut rinv = vec![0.0; b * b];
    for j in 0..b {
        // column j of R^-1: R y = e_j, back substitution
        rinv[j * b + j] = 1.0 / r[j * b + j];
        for i in (0..j).rev() {
            let s: f64 = (i + 1..=j).map(|l| r[l * b + i] * rinv[j * b + l]).sum();
            rinv[j * b + i] = -s / r[i * b + i];
        }
    }
    let mut y = vec![0.0; n * b];
    matmul(
        MatMut::from_row_major_slice_mut(&mut y, n, b),
        Accum::Replace,
        MatRef::from_row_major_slice(x, n, b),
        MatRef::from_column_major_slice(&rinv, b, b),
        1.0,
        Par::Seq,
    );
    x.copy_from_slice(&y);
}

/// The Rayleigh-Ritz step on the block tridiagonal `T` of the first `steps` blocks: the
/// converged run if the `want` largest Ritz values all pass the residual test, else the worst
/// ratio of a wanted pair's residual to its tolerance (infinite if the eigen-solve failed).
#[allow(clippy::too_many_arguments)]
fn ritz_test(
    basis: &BlockBasis,
    diag: &[Vec<f64>],
    off: &[Vec<f64>],
    g: &[f64],
    want: usize,
    want_vectors: bool,
    tol: f64,
    steps: usize,
) -> Result<BlockRun, f64> {
    let (n, b) = (basis.n, basis.b);
    let m = steps * b;
    let mut t = DMatrix::<f64>::zeros(m, m);
    for (k, a) in diag.iter().enumerate() {
        for j in 0..b {
            for i in 0..b {
                t[(k * b + i, k * b + j)] = a[j * b + i];
            }
        }
    }
    for (k, bm) in off.iter().enumerate() {
        // T[(k+1) block, k block] = B_{k+1}, and its transpose above the diagonal
        for j in 0..b {
            for i in 0..b {
                t[((k + 1) * b + i, k * b + j)] = bm[j * b + i];
                t[(k * b + j, (k + 1) * b + i)] = bm[j * b + i];
            }
        }
    }
    let eig = SymmetricEigen::try_new(t, f64::EPSILON, 200).ok_or(f64::INFINITY)?;
    let mut idx: Vec<usize> = (0..m).collect();
    idx.sort_by(|&x, &y| eig.eigenvalues[y].partial_cmp(&eig.eigenvalues[x]).unwrap_or(std::cmp::Ordering::Equal));
    idx.truncate(want);
    let last = (steps - 1) * b;
    let mut worst = 0.0f64;
    for &i in &idx {
        let theta = eig.eigenvalues[i];
        let s = eig.eigenvectors.column(i);
        let mut r2 = 0.0;
        for jj in 0..b {
            for ii in 0..b {
                r2 += s[last + ii] * g[jj * b + ii] * s[last + jj];
            }
        }
        let ratio = r2.max(0.0).sqrt() / (tol * theta);
        worst = worst.max(if theta > 0.0 { ratio } else { f64::INFINITY });
    }
    if !(worst <= 1.0) {
        return Err(worst);
    }
    let values: Vec<f64> = idx.iter().map(|&i| 1.0 / eig.eigenvalues[i]).collect();
    if values.iter().any(|v| !v.is_finite()) {
        return Err(f64::INFINITY);
    }
    let vectors = want_vectors.then(|| {
        let s = Mat::<f64>::from_fn(m, want, |r, c| eig.eigenvectors[(r, idx[c])]);
        let mut y = Mat::<f64>::zeros(n, want);
        let q = MatRef::from_column_major_slice(&basis.q[..n * m], n, m);
        matmul(y.as_mut(), Accum::Replace, q, s.as_ref(), 1.0, Par::Seq);
        y
    });
    Ok(BlockRun { values, vectors, solves: steps * b })
}
