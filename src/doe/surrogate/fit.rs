//! Least-squares fit of a polynomial response surface on coded variables.
//!
//! The regression matrix A (n x p, A_ik = term k at point i) is factored A = QR by faer's
//! blocked Householder QR, sequentially (`Par::Seq` by default: the study parallelizes over
//! samples, and at these sizes 2 threads are slower, RUST-NOTES). Coefficients solve
//! R c = Q^T y. The 2-norm condition number of A (= that of R) is estimated from the extreme
//! singular values of R by power iteration on R^T R and inverse iteration through triangular
//! solves ([`condition_estimate`]), O(p^2) per step instead of the O(p^3) of an SVD. Leave-one-out residuals come from the hat-matrix diagonal without
//! refits: h_ii = ||R^-T a_i||^2 (a_i row i of A; one triangular solve), e_(i) = e_i / (1 - h_ii), PRESS = sum e_(i)^2,
//! Q^2 = 1 - PRESS / sum (y_i - ybar)^2.

use faer::dyn_stack::{MemBuffer, MemStack, StackReq};
use faer::{Conj, Mat, Par};

use super::super::error::DoeError;
use super::basis::PolynomialBasis;

/// Condition number above which the design matrix is declared rank deficient.
pub(crate) const MAX_CONDITION: f64 = 1e12;

/// A fitted polynomial response surface y ~ sum_k c_k phi_k(x_coded).
#[derive(Debug, Clone, PartialEq)]
pub struct ResponseSurface {
    /// The polynomial basis (order and variable count).
    pub basis: PolynomialBasis,
    /// One coefficient per basis term, in the basis' term order (coded variables).
    pub coefficients: Vec<f64>,
    /// 2-norm condition number of the regression matrix (estimate, see [`condition_estimate`]).
    pub condition_number: f64,
    /// Number of training points.
    pub n_train: usize,
    /// Leave-one-out prediction error sum of squares (NaN when some h_ii = 1, e.g. n = p).
    pub press: f64,
    /// Q^2 = 1 - PRESS / SST (NaN when PRESS is NaN or the responses are constant).
    pub q2: f64,
    /// Root mean square training residual sqrt(sum e_i^2 / n).
    pub train_rmse: f64,
}

/// Fits `basis` to (x_coded, y) by least squares with faer's QR, sequentially. See [`fit_with`].
pub fn fit(basis: PolynomialBasis, x_coded: &[Vec<f64>], y: &[f64]) -> Result<ResponseSurface, DoeError> {
    fit_with(basis, x_coded, y, Par::Seq)
}

/// Fits `basis` to the coded points `x_coded` (n rows of `basis.dim()` values) and responses `y`,
/// with the given faer parallelism for the factorization.
///
/// Errors: [`DoeError::TooFewPoints`] when n < p, [`DoeError::LengthMismatch`] for wrong
/// lengths, [`DoeError::NonFinite`] for NaN/inf data, [`DoeError::RankDeficient`] when the
/// condition number exceeds [`MAX_CONDITION`].
pub fn fit_with(
    basis: PolynomialBasis,
    x_coded: &[Vec<f64>],
    y: &[f64],
    par: Par,
) -> Result<ResponseSurface, DoeError> {
    let n = x_coded.len();
    let p = basis.n_terms();
    let d = basis.dim();
    if y.len() != n {
        return Err(DoeError::LengthMismatch { what: "responses", expected: n, found: y.len() });
    }
    if n < p {
        return Err(DoeError::TooFewPoints { points: n, terms: p });
    }
    for (i, row) in x_coded.iter().enumerate() {
        if row.len() != d {
            return Err(DoeError::LengthMismatch { what: "design point", expected: d, found: row.len() });
        }
        if row.iter().any(|v| !v.is_finite()) {
            return Err(DoeError::NonFinite { what: "design points", index: i });
        }
    }
    if let Some(i) = y.iter().position(|v| !v.is_finite()) {
        return Err(DoeError::NonFinite { what: "responses", index: i });
    }

    // Regression matrix.
    let mut a = Mat::<f64>::zeros(n, p);
    let mut row = vec![0.0; p];
    for (i, x) in x_coded.iter().enumerate() {
        basis.eval(x, &mut row);
        for (k, v) in row.iter().enumerate() {
            a[(i, k)] = *v;
        }
    }
    let a0 = a.clone();

    // QR in place.
    use faer::linalg::householder as hh;
    use faer::linalg::qr::no_pivoting::factor as qrf;
    use faer::linalg::triangular_solve as tri;
    let bs = qrf::recommended_block_size::<f64>(n, p);
    let mut q_coeff = Mat::<f64>::zeros(bs, p);
    let req = StackReq::any_of(&[
        qrf::qr_in_place_scratch::<f64>(n, p, bs, par, Default::default()),
        hh::apply_block_householder_sequence_transpose_on_the_left_in_place_scratch::<f64>(n, bs, 1),
    ]);
    let mut buf = MemBuffer::new(req);
    let stack = MemStack::new(&mut buf);
    qrf::qr_in_place(a.as_mut(), q_coeff.as_mut(), par, stack, Default::default());
    let r = Mat::<f64>::from_fn(p, p, |i, j| if i <= j { a[(i, j)] } else { 0.0 });

    // Exactly singular R (a zero pivot): rank deficient without further work.
    let dmax = (0..p).map(|i| r[(i, i)].abs()).fold(0.0, f64::max);
    let dmin = (0..p).map(|i| r[(i, i)].abs()).fold(f64::INFINITY, f64::min);
    if !(dmin > dmax * 1e-15) {
        return Err(DoeError::RankDeficient { terms: p, condition: f64::INFINITY });
    }
    let condition = condition_estimate(r.as_ref(), par);
    if !(condition <= MAX_CONDITION) {
        return Err(DoeError::RankDeficient { terms: p, condition });
    }

    // Q^T y with the Householder basis (strictly lower part of the factored matrix).
    let mut qty = Mat::<f64>::from_fn(n, 1, |i, _| y[i]);
    hh::apply_block_householder_sequence_transpose_on_the_left_in_place_with_conj(
        a.as_ref(),
        q_coeff.as_ref(),
        Conj::No,
        qty.as_mut(),
        par,
        stack,
    );
    // R c = (Q^T y)[..p].
    let mut cm = Mat::<f64>::from_fn(p, 1, |i, _| qty[(i, 0)]);
    tri::solve_upper_triangular_in_place(r.as_ref(), cm.as_mut(), par);
    let c: Vec<f64> = (0..p).map(|i| cm[(i, 0)]).collect();

    // Hat diagonal: A = QR gives H = A R^-1 R^-T A^T, so h_ii = ||R^-T a_i||^2 (a_i row i of A).
    let mut w = a0.transpose().to_owned();
    tri::solve_lower_triangular_in_place(r.transpose(), w.as_mut(), par);
    let yhat_all = &a0 * &cm;

    let ybar = y.iter().sum::<f64>() / n as f64;
    let sst: f64 = y.iter().map(|v| (v - ybar) * (v - ybar)).sum();
    let mut sse = 0.0;
    let mut press = 0.0;
    for i in 0..n {
        let h: f64 = w.col(i).iter().map(|v| v * v).sum();
        let e = y[i] - yhat_all[(i, 0)];
        sse += e * e;
        let one_minus_h = 1.0 - h;
        if one_minus_h > 1e-10 {
            press += (e / one_minus_h).powi(2);
        } else {
            press = f64::NAN;
        }
    }
    let q2 = if press.is_finite() && sst > 0.0 { 1.0 - press / sst } else { f64::NAN };
    Ok(ResponseSurface {
        basis,
        coefficients: c,
        condition_number: condition,
        n_train: n,
        press,
        q2,
        train_rmse: (sse / n as f64).sqrt(),
    })
}

impl ResponseSurface {
    /// Predicted response at a coded point.
    pub fn predict(&self, x_coded: &[f64]) -> f64 {
        let mut row = vec![0.0; self.basis.n_terms()];
        self.basis.eval(x_coded, &mut row);
        row.iter().zip(&self.coefficients).map(|(a, b)| a * b).sum()
    }

    /// Gradient with respect to the coded variables at a coded point (analytic).
    pub fn gradient(&self, x_coded: &[f64]) -> Vec<f64> {
        let d = self.basis.dim();
        let mut g = vec![0.0; d];
        for (term, &c) in self.basis.exponents().iter().zip(&self.coefficients) {
            for (pos, &(i, e)) in term.iter().enumerate() {
                let mut v = c * e as f64 * x_coded[i].powi(e as i32 - 1);
                for (pos2, &(j, e2)) in term.iter().enumerate() {
                    if pos2 != pos {
                        v *= x_coded[j].powi(e2 as i32);
                    }
                }
                g[i] += v;
            }
        }
        g
    }
}

/// Estimated 2-norm condition number sigma_max / sigma_min of an upper triangular, nonsingular R.
///
/// sigma_max^2 is the largest eigenvalue of R^T R (power iteration x <- R^T R x) and
/// sigma_min^-2 the largest of (R^T R)^-1 (inverse iteration x <- R^-1 R^-T x, two triangular
/// solves), each from a fixed start vector with up to 60 steps, stopping when the Rayleigh
/// quotient changes by less than 1e-6 relatively. Both Rayleigh quotients approach from below, so
/// the estimate is a lower bound of the true condition number, typically within a few per cent
/// (tested against the SVD). Deterministic.
pub(crate) fn condition_estimate(r: faer::MatRef<'_, f64>, par: Par) -> f64 {
    use faer::linalg::triangular_solve as tri;
    let p = r.nrows();
    let norm = |x: &Mat<f64>| x.col(0).iter().map(|v| v * v).sum::<f64>().sqrt();
    // Fixed, non-special start vector.
    let start = || Mat::<f64>::from_fn(p, 1, |i, _| 1.0 + 0.5 * ((i as f64 + 1.0) * 0.618_033_988_75).fract());
    let iterate = |apply: &dyn Fn(&mut Mat<f64>)| {
        let mut x = start();
        let nx = norm(&x);
        x.col_mut(0).iter_mut().for_each(|v| *v /= nx);
        let mut lambda = 0.0_f64;
        for _ in 0..60 {
            apply(&mut x);
            let l = norm(&x); // ||M x|| with ||x|| = 1, M symmetric positive definite
            x.col_mut(0).iter_mut().for_each(|v| *v /= l);
            let done = (l - lambda).abs() <= 1e-6 * l;
            lambda = l;
            if done {
                break;
            }
        }
        lambda
    };
    let smax2 = iterate(&|x: &mut Mat<f64>| {
        let rx = r * &*x;
        *x = r.transpose() * &rx;
    });
    let inv_smin2 = iterate(&|x: &mut Mat<f64>| {
        tri::solve_lower_triangular_in_place(r.transpose(), x.as_mut(), par);
        tri::solve_upper_triangular_in_place(r, x.as_mut(), par);
    });
    (smax2 * inv_smin2).sqrt()
}
