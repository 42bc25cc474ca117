//! Dense route, through the inverted pencil: `K + tau M = L L^T` (faer Cholesky),
//! `C = L^-1 M L^-T`, `C y = mu y` (faer self-adjoint eigensolver), `lambda = 1/mu - tau`,
//! `phi = L^-T y / sqrt(mu)` ([`eigen_dense`]). All with `Par::Seq`.

use faer::diag::Diag;
use faer::dyn_stack::{MemBuffer, MemStack};
use faer::linalg::cholesky::llt::factor::{cholesky_in_place, cholesky_in_place_scratch, LltRegularization};
use faer::linalg::evd::{self_adjoint_evd, self_adjoint_evd_scratch, ComputeEigenvectors};
use faer::linalg::triangular_solve::{solve_lower_triangular_in_place, solve_upper_triangular_in_place};
use faer::sparse::SparseColMat;
use faer::{Mat, Par};

use super::{check_zero_modes, lambda_scale, Eigen, ModalError};

/// Dense copy of a sparse matrix.
pub fn to_dense(a: &SparseColMat<usize, f64>) -> Mat<f64> {
    let (cp, ri, v) = (a.symbolic().col_ptr(), a.symbolic().row_idx(), a.val());
    let mut d = Mat::<f64>::zeros(a.nrows(), a.ncols());
    for j in 0..a.ncols() {
        for p in cp[j]..cp[j + 1] {
            d[(ri[p], j)] += v[p];
        }
    }
    d
}

/// Lower Cholesky factor of a dense SPD matrix, `None` if not positive definite.
pub fn cholesky_lower(a: &Mat<f64>) -> Option<Mat<f64>> {
    let n = a.nrows();
    let mut l = a.clone();
    let mut buf = MemBuffer::new(cholesky_in_place_scratch::<f64>(n, Par::Seq, Default::default()));
    cholesky_in_place(l.as_mut(), LltRegularization::default(), Par::Seq, MemStack::new(&mut buf), Default::default())
        .ok()?;
    for j in 0..n {
        for i in 0..j {
            l[(i, j)] = 0.0;
        }
    }
    if (0..n).any(|i| !(l[(i, i)] > 0.0) || !l[(i, i)].is_finite()) {
        return None;
    }
    Some(l)
}

/// Lowest `nev` eigenpairs of `K phi = lambda M phi` from dense copies of the reduced matrices.
pub fn eigen(
    k: &SparseColMat<usize, f64>,
    m: &SparseColMat<usize, f64>,
    nev: usize,
    want_vectors: bool,
    max_rigid_modes: usize,
) -> Result<Eigen, ModalError> {
    eigen_dense(&to_dense(k), &to_dense(m), nev, want_vectors, max_rigid_modes, lambda_scale(k, m))
}

/// Lowest `nev` eigenvalues of `K phi = lambda M phi` by a dense solve of the inverted pencil:
/// `K + tau M = L L^T` (`tau >= 0` such that it is positive definite), the eigenvalues `mu` of
/// `C = L^-1 M L^-T` (faer's self-adjoint solver), `lambda = 1 / mu - tau` for the largest `mu`.
/// The solver's error is about `eps * mu_max = eps / (lambda_1 + tau)` absolute in `mu`, i.e.
/// `eps * lambda_i / lambda_1` relative for the lowest eigenvalues, where [`eigen`] (which
/// reduces with the Cholesky factor of M) has `eps * lambda_max / lambda_i`: the accurate dense
/// oracle of stiff FE models (the PaQuad's lambda_max / lambda_1 is ~1e8). A test oracle:
/// O(n^3), no zero-mode checks.
pub fn lowest_by_inversion(
    k: &SparseColMat<usize, f64>,
    m: &SparseColMat<usize, f64>,
    nev: usize,
    tau: f64,
) -> Result<Vec<f64>, ModalError> {
    let (kd, md) = (to_dense(k), to_dense(m));
    let n = kd.nrows();
    let a = Mat::from_fn(n, n, |i, j| kd[(i, j)] + tau * md[(i, j)]);
    let l = cholesky_lower(&a).ok_or(ModalError::NonFinite)?;
    let c = congruence(&l, &md);
    let mu = c.self_adjoint_eigenvalues(faer::Side::Lower).map_err(|_| ModalError::NoConvergence {
        converged: 0,
        wanted: nev,
        steps: 0,
    })?;
    // ascending mu: the largest are the lowest lambda
    let mut lambda: Vec<f64> = mu.iter().rev().take(nev.min(n)).map(|&v| 1.0 / v - tau).collect();
    lambda.sort_by(f64::total_cmp);
    Ok(lambda)
}

/// `C = L^-1 A L^-T` for a symmetric `A` and a lower-triangular `L` (`X = L^-1 A`, then
/// `C = L^-1 X^T`), symmetrized `(C + C^T) / 2` against rounding.
fn congruence(l: &Mat<f64>, a: &Mat<f64>) -> Mat<f64> {
    let n = a.nrows();
    let mut x = a.clone();
    solve_lower_triangular_in_place(l.as_ref(), x.as_mut(), Par::Seq);
    let mut c = x.transpose().to_owned();
    solve_lower_triangular_in_place(l.as_ref(), c.as_mut(), Par::Seq);
    for j in 0..n {
        for i in 0..j {
            let s = 0.5 * (c[(i, j)] + c[(j, i)]);
            c[(i, j)] = s;
            c[(j, i)] = s;
        }
    }
    c
}

/// [`eigen`] on dense matrices; `scale` is the zero-mode scale (`max K_ii/M_ii`).
///
/// Eq. (35), `K phi = lambda M phi`, solved through the inverted pencil so that the lowest
/// eigenvalues come out accurate on stiff models: M must be positive definite (its Cholesky
/// factor, [`ModalError::MassNotPositiveDefinite`] otherwise); `K + tau M = L L^T` with
/// `tau = 0` when no zero mode is allowed and K is positive definite, else `tau = 1e-8 scale`;
/// the eigenpairs `(mu, y)` of `C = L^-1 M L^-T`; `lambda = 1 / mu - tau` for the largest `mu`,
/// `phi = L^-T y / sqrt(mu)` (then `phi^T M phi = y^T C y / mu = 1`). The error in `lambda_i`
/// is about `eps * (lambda_i + tau) / (lambda_1 + tau)` relative, where a reduction with the
/// Cholesky factor of M has `eps * lambda_max / lambda_i`: on the PaQuad model
/// (`lambda_max / lambda_1` ~ 1e8 and more) that route was up to 5 % off at some +-10 % designs.
pub fn eigen_dense(
    k: &Mat<f64>,
    m: &Mat<f64>,
    nev: usize,
    want_vectors: bool,
    max_rigid_modes: usize,
    scale: f64,
) -> Result<Eigen, ModalError> {
    let n = k.nrows();
    if n == 0 {
        return Ok(Eigen { values: vec![], vectors: want_vectors.then(|| Mat::zeros(0, 0)) });
    }
    if k.col_iter().chain(m.col_iter()).any(|col| col.iter().any(|v| !v.is_finite())) {
        return Err(ModalError::NonFinite);
    }
    cholesky_lower(m).ok_or(ModalError::MassNotPositiveDefinite)?;
    let shifted = |tau: f64| cholesky_lower(&Mat::from_fn(n, n, |i, j| k[(i, j)] + tau * m[(i, j)]));
    if max_rigid_modes == 0 {
        if let Some(l) = shifted(0.0) {
            match eigen_with_factor(&l, 0.0, m, nev, want_vectors, max_rigid_modes, scale) {
                // K singular to rounding although its Cholesky factor exists (a free frame's
                // rigid modes left pivots of rounding size): the shifted route below finds its
                // zero modes and says so (`Mechanism`), instead of a non-finite C or mu here.
                Err(ModalError::NonFinite) => {}
                r => return r,
            }
        }
    }
    let tau = 1e-8 * scale;
    let l = shifted(tau).ok_or(ModalError::NonFinite)?;
    eigen_with_factor(&l, tau, m, nev, want_vectors, max_rigid_modes, scale)
}

/// The rest of [`eigen_dense`] with `L L^T = K + tau M`.
fn eigen_with_factor(
    l: &Mat<f64>,
    tau: f64,
    m: &Mat<f64>,
    nev: usize,
    want_vectors: bool,
    max_rigid_modes: usize,
    scale: f64,
) -> Result<Eigen, ModalError> {
    let n = l.nrows();
    let c = congruence(l, m);
    if c.col_iter().any(|col| col.iter().any(|v| !v.is_finite())) {
        return Err(ModalError::NonFinite);
    }
    let mut s = Diag::<f64>::zeros(n);
    let mut u = Mat::<f64>::zeros(n, n);
    let mut buf =
        MemBuffer::new(self_adjoint_evd_scratch::<f64>(n, ComputeEigenvectors::Yes, Par::Seq, Default::default()));
    self_adjoint_evd(c.as_ref(), s.as_mut(), Some(u.as_mut()), Par::Seq, MemStack::new(&mut buf), Default::default())
        .map_err(|_| ModalError::NoConvergence { converged: 0, wanted: nev, steps: 0 })?;
    // ascending mu: the largest come first in lambda; mu > 0 since K + tau M and M are PD
    let order: Vec<usize> = (0..n).rev().collect();
    let mu = |i: usize| s.column_vector()[i];
    if order.iter().any(|&i| !(mu(i) > 0.0) || !mu(i).is_finite()) {
        return Err(ModalError::NonFinite);
    }
    let all: Vec<f64> = order.iter().map(|&i| 1.0 / mu(i) - tau).collect();
    // check zero modes over as many as could be zero
    let look = (max_rigid_modes + 1).max(nev).min(n);
    check_zero_modes(&all[..look], scale, max_rigid_modes)?;
    let values = all[..nev].to_vec();
    let vectors = if want_vectors {
        let mut y = Mat::from_fn(n, nev, |r, c| u[(r, order[c])] / mu(order[c]).sqrt());
        solve_upper_triangular_in_place(l.transpose(), y.as_mut(), Par::Seq);
        Some(y)
    } else {
        None
    };
    Ok(Eigen { values, vectors })
}
