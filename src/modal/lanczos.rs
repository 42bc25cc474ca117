//! Sparse route: shift-invert Lanczos in the M inner product with full reorthogonalization.
//!
//! With `A = K - sigma M` (sparse Cholesky, AMD ordering, `Par::Seq`), the operator
//! `Op = A^-1 M` is self-adjoint in the M inner product and has eigenvalues
//! `theta = 1 / (lambda - sigma)`: the lowest `lambda` are its largest `theta`. The Lanczos
//! basis is kept M-orthonormal (classical Gram-Schmidt twice against all previous vectors),
//! the tridiagonal matrix is diagonalized every few steps, and a Ritz pair counts as
//! converged when its residual `|beta_m s_mi| <= TOL |theta_i|`.
//!
//! `sigma = 0` unless zero modes are allowed or K is not positive definite; then
//! `sigma = -1e-8 * max_i K_ii/M_ii`, so `K - sigma M` is positive definite for any
//! positive semidefinite K. Hand-written because faer's `partial_self_adjoint_eigen`
//! works in the Euclidean inner product (it needs a Cholesky of M and a dimension above 64)
//! and this variant measured 3x faster (RUST-NOTES.md).

use std::sync::Arc;

use faer::dyn_stack::{MemBuffer, MemStack};
use faer::linalg::cholesky::llt::factor::LltRegularization;
use faer::sparse::linalg::cholesky::{factorize_symbolic_cholesky, SymbolicCholesky};

use super::pattern::SymbolicCache;
use faer::sparse::{SparseColMat, SymbolicSparseColMat};
use faer::{Conj, Mat, MatMut, Par, Side};

use super::{check_zero_modes, lambda_scale, Eigen, ModalError};

/// Relative residual tolerance of a converged Ritz pair.
pub const TOL: f64 = 1e-12;

/// A numeric sparse Cholesky factor `A = L L^T` (with its symbolic part).
pub struct SparseLlt {
    symbolic: Arc<SymbolicCholesky<usize>>,
    values: Vec<f64>,
}

impl SparseLlt {
    /// Solve `A x = b` in place.
    pub fn solve_in_place(&self, x: &mut [f64]) {
        let n = x.len();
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

/// Shift-invert Lanczos solver that keeps the symbolic Cholesky of `K - sigma M` (and of M,
/// for the positive-definiteness check) for reuse across evaluations with the same sparsity
/// pattern (e.g. the samples of a design study). The cached symbolic factorizations are
/// deterministic functions of the patterns, so reuse does not change any result.
#[derive(Default)]
pub struct ShiftInvert {
    shifted: SymbolicCache,
    mass: SymbolicCache,
    /// Lanczos steps taken by the last call.
    pub last_steps: usize,
}

impl ShiftInvert {
    /// A solver with no cached factorization.
    pub fn new() -> Self {
        Self::default()
    }

    fn factor(&mut self, a: &SparseColMat<usize, f64>) -> Option<SparseLlt> {
        let s = self.shifted.get(a)?;
        sparse_llt(a, Some(&s))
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
        let n = k.ncols();
        if nev == 0 || n == 0 {
            return Ok(Eigen { values: vec![], vectors: want_vectors.then(|| Mat::zeros(n, 0)) });
        }
        // M must be positive definite (cheap sparse check; the Lanczos uses its inner product)
        let ms = self.mass.get(m).ok_or(ModalError::MassNotPositiveDefinite)?;
        if sparse_llt(m, Some(&ms)).is_none() {
            return Err(ModalError::MassNotPositiveDefinite);
        }
        let scale = lambda_scale(k, m);
        let tau0 = 1e-8 * scale;
        // always factor on the union pattern so the symbolic part can be reused
        let (llt, sigma) = if max_rigid_modes == 0 {
            match self.factor(&shifted(k, m, 0.0)) {
                Some(l) => (l, 0.0),
                None => (self.factor(&shifted(k, m, tau0)).ok_or(ModalError::NonFinite)?, -tau0),
            }
        } else {
            (self.factor(&shifted(k, m, tau0)).ok_or(ModalError::NonFinite)?, -tau0)
        };
        // enough modes to count the zero modes that are not allowed
        let want = nev.max(max_rigid_modes + 1).min(n);
        let (values, vectors, steps) = lanczos(&llt, m, n, want, want_vectors)?;
        self.last_steps = steps;
        let values: Vec<f64> = values.iter().map(|&l| l + sigma).collect();
        check_zero_modes(&values, scale, max_rigid_modes)?;
        let vectors = vectors.map(|v| v.subcols(0, nev).to_owned());
        Ok(Eigen { values: values[..nev].to_vec(), vectors })
    }
}

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

/// Deterministic pseudo-random start vector (xorshift; no global RNG).
fn start_vector(n: usize, seed: u64) -> Vec<f64> {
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

fn m_orthogonalize(w: &mut [f64], q: &[Vec<f64>], mq: &[Vec<f64>]) {
    for _ in 0..2 {
        for (qi, mqi) in q.iter().zip(mq) {
            let c = dot(mqi, w);
            w.iter_mut().zip(qi).for_each(|(a, b)| *a -= c * b);
        }
    }
}

/// Returns the `want` lowest values `1/theta` of the shift-inverted problem, ascending,
/// optional vectors (columns, M-orthonormal) and the number of Lanczos steps.
fn lanczos(
    llt: &SparseLlt,
    m: &SparseColMat<usize, f64>,
    n: usize,
    want: usize,
    want_vectors: bool,
) -> Result<(Vec<f64>, Option<Mat<f64>>, usize), ModalError> {
    let max_steps = n;
    let mut q: Vec<Vec<f64>> = Vec::new(); // M-orthonormal basis
    let mut mq: Vec<Vec<f64>> = Vec::new(); // M q_j
    let mut alpha: Vec<f64> = Vec::new();
    let mut beta: Vec<f64> = Vec::new(); // beta[j] couples q_j and q_{j+1}
    let mut mw = vec![0.0; n];
    let mut restarts = 0u64;
    let mut next_check = (2 * want + 10).min(max_steps);
    // first vector
    let mut w = start_vector(n, 1);
    matvec(m, &w, &mut mw);
    let nrm = dot(&w, &mw).sqrt();
    if !(nrm > 0.0 && nrm.is_finite()) {
        return Err(ModalError::NonFinite);
    }
    q.push(w.iter().map(|v| v / nrm).collect());
    mq.push(mw.iter().map(|v| v / nrm).collect());
    loop {
        let j = q.len() - 1;
        // w = A^-1 M q_j, alpha_j = q_j^T M w
        w = mq[j].clone();
        llt.solve_in_place(&mut w);
        alpha.push(dot(&mq[j], &w));
        // full reorthogonalization against every basis vector (removes alpha_j q_j and
        // beta_{j-1} q_{j-1} as well)
        m_orthogonalize(&mut w, &q, &mq);
        matvec(m, &w, &mut mw);
        let b = dot(&w, &mw).max(0.0).sqrt();
        if !b.is_finite() || !alpha[j].is_finite() {
            return Err(ModalError::NonFinite);
        }
        let steps = j + 1;
        let theta_max = alpha.iter().fold(0.0f64, |a, v| a.max(v.abs()));
        let breakdown = b <= 1e-13 * theta_max;
        if steps >= next_check || steps >= max_steps || (breakdown && steps >= want) {
            let t = nalgebra::DMatrix::from_fn(steps, steps, |i, k| {
                if i == k {
                    alpha[i]
                } else if k == i + 1 {
                    beta[i]
                } else if i == k + 1 {
                    beta[k]
                } else {
                    0.0
                }
            });
            let eig = nalgebra::SymmetricEigen::new(t);
            let mut idx: Vec<usize> = (0..steps).collect();
            idx.sort_by(|&a, &c| {
                eig.eigenvalues[c].partial_cmp(&eig.eigenvalues[a]).unwrap_or(std::cmp::Ordering::Equal)
            });
            let top: Vec<usize> = idx.into_iter().take(want).collect();
            let converged = top
                .iter()
                .filter(|&&i| b * eig.eigenvectors[(steps - 1, i)].abs() <= TOL * eig.eigenvalues[i].abs())
                .count();
            if converged >= want.min(steps) && top.len() == want {
                let mut vals: Vec<(f64, usize)> = top.iter().map(|&i| (1.0 / eig.eigenvalues[i], i)).collect();
                vals.sort_by(|a, c| a.0.partial_cmp(&c.0).unwrap_or(std::cmp::Ordering::Equal));
                if vals.iter().any(|v| !v.0.is_finite()) {
                    return Err(ModalError::NonFinite);
                }
                let vectors = want_vectors.then(|| {
                    let mut v = Mat::<f64>::zeros(n, vals.len());
                    for (c, &(_, i)) in vals.iter().enumerate() {
                        for (jj, qj) in q.iter().enumerate() {
                            let s = eig.eigenvectors[(jj, i)];
                            for r in 0..n {
                                v[(r, c)] += s * qj[r];
                            }
                        }
                    }
                    v
                });
                return Ok((vals.into_iter().map(|v| v.0).collect(), vectors, steps));
            }
            if steps >= max_steps {
                return Err(ModalError::NoConvergence { converged, wanted: want, steps });
            }
            next_check = (steps + 4 + steps / 4).min(max_steps);
        }
        if breakdown {
            // invariant subspace: continue with a fresh vector M-orthogonal to the basis
            restarts += 1;
            if restarts > 20 {
                return Err(ModalError::NoConvergence { converged: 0, wanted: want, steps });
            }
            w = start_vector(n, 1 + restarts);
            m_orthogonalize(&mut w, &q, &mq);
            matvec(m, &w, &mut mw);
            let nb = dot(&w, &mw).max(0.0).sqrt();
            beta.push(0.0);
            q.push(w.iter().map(|v| v / nb).collect());
            mq.push(mw.iter().map(|v| v / nb).collect());
        } else {
            beta.push(b);
            q.push(w.iter().map(|v| v / b).collect());
            mq.push(mw.iter().map(|v| v / b).collect());
        }
    }
}
