//! The modal assurance criterion (MAC) in a mass inner product, its subspace form for clusters of
//! near-degenerate modes, and the optimal one-to-one assignment of two sets of modes
//! (Kuhn-Munkres): the kernels of mode tracking ([`crate::models::tracking`]).
//!
//! For mode shapes `phi_i` (reference) and `psi_j` (sample) and a symmetric positive definite
//! mass matrix `M`, the mass-weighted MAC is
//!
//! `MAC_ij = (phi_i^T M psi_j)^2 / ((phi_i^T M phi_i) (psi_j^T M psi_j))`,
//!
//! the squared cosine of the angle between the two shapes in the M inner product, so
//! `0 <= MAC_ij <= 1` (Cauchy-Schwarz) and `MAC_ij = 1` exactly when the shapes are parallel.
//! The MAC of one shape with a subspace `span(Phi)` is the share of its M-norm in the subspace;
//! with `Phi` M-orthonormal it is the sum of its MACs with the columns of `Phi`. The subspace MAC
//! of two subspaces of equal dimension is the squared cosine of their largest principal angle
//! (the smallest eigenvalue of `Qa^T M Qb Qb^T M Qa` for M-orthonormal bases `Qa`, `Qb`): 1 when
//! they coincide, whatever basis each is given in (a degenerate cluster's eigenvectors are an
//! arbitrary basis of its subspace).
//!
//! The paper computes no MAC (its Section 5 fits the sorted frequencies); this module is what
//! makes a response follow a mode (issue #12).

use faer::sparse::SparseColMat;
use faer::Mat;

/// `M V` for a sparse symmetric `m` (both triangles stored, as [`crate::modal::ReducedSystem`]
/// keeps them) and the columns of `v` (n x k). One pass over the matrix for all k columns
/// (they are interleaved row by row, so each stored entry updates k contiguous values).
pub fn mass_times(m: &SparseColMat<usize, f64>, v: &Mat<f64>) -> Mat<f64> {
    let n = m.ncols();
    let k = v.ncols();
    let (cp, ri, val) = (m.symbolic().col_ptr(), m.symbolic().row_idx(), m.val());
    // x[j k + c] = v[(j, c)]
    let mut x = vec![0.0; n * k];
    for c in 0..k {
        for (j, &e) in v.col_as_slice(c).iter().enumerate() {
            x[j * k + c] = e;
        }
    }
    let mut y = vec![0.0; n * k];
    for j in 0..n {
        let xj = &x[j * k..(j + 1) * k];
        for (&i, &a) in ri[cp[j]..cp[j + 1]].iter().zip(&val[cp[j]..cp[j + 1]]) {
            let yi = &mut y[i * k..(i + 1) * k];
            for (o, &e) in yi.iter_mut().zip(xj) {
                *o += a * e;
            }
        }
    }
    Mat::from_fn(n, k, |r, c| y[r * k + c])
}

/// `m` without its stored exact zeros, for [`mass_times`] with a matrix used many times (the
/// reference M_r of a tracked study: a PaQuad at a symmetric pose stores many zeros, from
/// axis-aligned beams). The products are the same to the bit: a zero entry adds nothing, and
/// each row still receives the columns' contributions in column order.
pub fn without_zeros(m: &SparseColMat<usize, f64>) -> Result<SparseColMat<usize, f64>, String> {
    let (cp, ri, val) = (m.symbolic().col_ptr(), m.symbolic().row_idx(), m.val());
    let mut t = Vec::with_capacity(val.len());
    for j in 0..m.ncols() {
        for p in cp[j]..cp[j + 1] {
            if val[p] != 0.0 {
                t.push(faer::sparse::Triplet::new(ri[p], j, val[p]));
            }
        }
    }
    SparseColMat::try_new_from_triplets(m.nrows(), m.ncols(), &t).map_err(|e| format!("mass matrix: {e:?}"))
}

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

/// `A^T B` (k_a x k_b) of two matrices with the same number of rows: with `B = M V` the M inner
/// products of the columns of `A` and `V`.
pub fn cross(a: &Mat<f64>, b: &Mat<f64>) -> Mat<f64> {
    let mut c = Mat::<f64>::zeros(a.ncols(), b.ncols());
    faer::linalg::matmul::matmul(c.as_mut(), faer::Accum::Replace, a.transpose(), b.as_ref(), 1.0, faer::Par::Seq);
    c
}

/// The MAC matrix from the M products `c = Phi^T M Psi` and the squared M-norms of the columns
/// (`na_i = phi_i^T M phi_i`, `nb_j = psi_j^T M psi_j`). A zero norm gives a MAC of 0.
pub fn mac_matrix(c: &Mat<f64>, na: &[f64], nb: &[f64]) -> Mat<f64> {
    Mat::from_fn(c.nrows(), c.ncols(), |i, j| {
        let d = na[i] * nb[j];
        if d > 0.0 {
            (c[(i, j)] * c[(i, j)] / d).clamp(0.0, 1.0)
        } else {
            0.0
        }
    })
}

/// `M x` for one vector.
fn mass_times_vec(m: &SparseColMat<usize, f64>, x: &[f64]) -> Vec<f64> {
    let (cp, ri, val) = (m.symbolic().col_ptr(), m.symbolic().row_idx(), m.val());
    let mut y = vec![0.0; m.nrows()];
    for (j, &xj) in x.iter().enumerate() {
        for p in cp[j]..cp[j + 1] {
            y[ri[p]] += val[p] * xj;
        }
    }
    y
}

/// M-orthonormalize the columns of `v` in place (modified Gram-Schmidt, two passes), returning
/// `M V` of the result. A column (numerically) dependent on the previous ones is left zero.
pub fn m_orthonormalize(m: &SparseColMat<usize, f64>, v: &mut Mat<f64>) -> Mat<f64> {
    let k = v.ncols();
    let mut mv = Mat::<f64>::zeros(v.nrows(), k);
    for j in 0..k {
        let scale = dot(&mass_times_vec(m, v.col_as_slice(j)), v.col_as_slice(j)).max(0.0).sqrt();
        for _pass in 0..2 {
            for i in 0..j {
                let s = dot(mv.col_as_slice(i), v.col_as_slice(j));
                let vi = v.col_as_slice(i).to_vec();
                for (x, y) in v.col_as_slice_mut(j).iter_mut().zip(&vi) {
                    *x -= s * y;
                }
            }
        }
        let w = mass_times_vec(m, v.col_as_slice(j));
        let nrm = dot(&w, v.col_as_slice(j)).max(0.0).sqrt();
        let keep = nrm > 1e-10 * scale && nrm > 0.0;
        for (r, x) in v.col_as_slice_mut(j).iter_mut().enumerate() {
            *x = if keep { *x / nrm } else { 0.0 };
            mv[(r, j)] = if keep { w[r] / nrm } else { 0.0 };
        }
    }
    mv
}

/// Subspace MAC of two subspaces of equal dimension c: the squared cosine of their largest
/// principal angle in the M inner product, from `c_ab = A^T M B` (c x c) with `A`
/// M-orthonormal and the Gram matrix `g_b = B^T M B` of the (not necessarily orthonormal) basis
/// `B`. It is the smallest eigenvalue of `L^-1 c_ab^T c_ab L^-T` with `g_b = L L^T`. Returns 0
/// when `g_b` is not positive definite (a dependent basis).
pub fn subspace_mac(c_ab: &nalgebra::DMatrix<f64>, g_b: &nalgebra::DMatrix<f64>) -> f64 {
    let Some(chol) = g_b.clone().cholesky() else {
        return 0.0;
    };
    let l = chol.l();
    // X = L^-1 (c_ab^T c_ab) L^-T
    let ctc = c_ab.transpose() * c_ab;
    let Some(y) = l.solve_lower_triangular(&ctc) else {
        return 0.0;
    };
    let Some(x) = l.solve_lower_triangular(&y.transpose()) else {
        return 0.0;
    };
    let x = (&x + x.transpose()) * 0.5;
    x.symmetric_eigenvalues().iter().copied().fold(f64::INFINITY, f64::min).clamp(0.0, 1.0)
}

/// The one-to-one assignment of rows to columns that maximizes the sum of `w[i][assignment[i]]`
/// (rows <= columns; every row gets a distinct column): the Hungarian (Kuhn-Munkres) method
/// with potentials on the cost `-w`, O(rows^2 cols). Ties are broken deterministically (by the
/// order of the columns). Non-finite weights count as `-1e300`.
///
/// Written here rather than taken from a crate: `pathfinding::kuhn_munkres` needs `Ord`
/// weights (integers, so a MAC would have to be scaled and rounded) and is not among the
/// project's dependencies; this is the textbook algorithm in 40 lines, tested against brute
/// force (`tests/fe/mac.rs`).
pub fn assign_max(w: &[Vec<f64>]) -> Vec<usize> {
    let n = w.len();
    if n == 0 {
        return Vec::new();
    }
    let m = w[0].len();
    assert!(n <= m && w.iter().all(|r| r.len() == m), "assign_max needs rows <= columns, rectangular");
    let cost = |i: usize, j: usize| {
        let v = w[i][j];
        if v.is_finite() {
            -v
        } else {
            1e300
        }
    };
    // 1-based potentials u (rows), v (columns); p[j] = row matched to column j (0 = none).
    let inf = f64::INFINITY;
    let mut u = vec![0.0; n + 1];
    let mut v = vec![0.0; m + 1];
    let mut p = vec![0usize; m + 1];
    let mut way = vec![0usize; m + 1];
    for i in 1..=n {
        p[0] = i;
        let mut j0 = 0;
        let mut minv = vec![inf; m + 1];
        let mut used = vec![false; m + 1];
        loop {
            used[j0] = true;
            let i0 = p[j0];
            let mut delta = inf;
            let mut j1 = 0;
            for j in 1..=m {
                if !used[j] {
                    let cur = cost(i0 - 1, j - 1) - u[i0] - v[j];
                    if cur < minv[j] {
                        minv[j] = cur;
                        way[j] = j0;
                    }
                    if minv[j] < delta {
                        delta = minv[j];
                        j1 = j;
                    }
                }
            }
            for j in 0..=m {
                if used[j] {
                    u[p[j]] += delta;
                    v[j] -= delta;
                } else {
                    minv[j] -= delta;
                }
            }
            j0 = j1;
            if p[j0] == 0 {
                break;
            }
        }
        loop {
            let j1 = way[j0];
            p[j0] = p[j1];
            j0 = j1;
            if j0 == 0 {
                break;
            }
        }
    }
    let mut out = vec![0usize; n];
    for j in 1..=m {
        if p[j] != 0 {
            out[p[j] - 1] = j - 1;
        }
    }
    out
}
