//! Least-squares fits of several responses on one set of training points: one QR of the
//! augmented regression matrix [A | Y] (A the n x p regression matrix of the basis, paper eqs.
//! (36)-(39); Y the n x m responses) instead of one QR of A per response, streamed in chunks of
//! rows so that memory is O((p + m)^2) per thread, not O(n p).
//!
//! The R factor of [A | Y] is `[[R, Z], [0, S]]`: R is the R factor of A, Z = (Q^T Y)[..p], so
//! the coefficients of response j solve R c_j = Z[:, j], exactly as the single-response fit
//! ([`super::fit::fit_with`]) solves R c = (Q^T y)[..p].
//!
//! Tall-skinny QR: the rows are cut into chunks of [`CHUNK_ROWS`] to 2 [`CHUNK_ROWS`] rows (the
//! cut depends on n only); each chunk's [A_c | Y_c] is factored by faer's Householder QR, and the
//! R factors are merged pairwise (QR of [R_a; R_b]) along a fixed binary tree over the chunks.
//! Chunks and merges run in parallel (`rayon::join` in the caller's pool), and the tree does not
//! depend on the thread count, so the result is bit-identical for any number of threads.
//!
//! A second pass over the chunks gives, per training point, the hat-matrix diagonal
//! h_ii = ||R^-T a_i||^2 (shared by all responses) and the residuals e_i = y_i - a_i^T c, hence
//! the training RMSE, PRESS = sum (e_i / (1 - h_ii))^2 and Q^2 = 1 - PRESS / sum (y_i - ybar)^2
//! (the sum of squares by Chan's pairwise update of chunk means, in chunk order).

use faer::dyn_stack::{MemBuffer, MemStack};
use faer::{Mat, MatRef, Par};
use rayon::prelude::*;

use super::super::error::DoeError;
use super::basis::PolynomialBasis;
use super::fit::{condition_estimate, ResponseSurface, MAX_CONDITION};

/// Rows per chunk of the tall-skinny QR (at least; the last chunks take up the rest). Fixed, so
/// the results do not depend on the thread count.
pub const CHUNK_ROWS: usize = 4096;

/// The training data of a multi-response fit, read one row at a time (so that no n x p matrix
/// need exist).
pub trait TrainingRows: Sync {
    /// Number of training points n.
    fn len(&self) -> usize;
    /// True when there are no training points.
    fn is_empty(&self) -> bool {
        self.len() == 0
    }
    /// Number of responses m.
    fn responses(&self) -> usize;
    /// Writes the coded point of row `i` into `x` (`dim` values) and its `m` responses into `y`.
    fn row(&self, i: usize, x: &mut [f64], y: &mut [f64]);
    /// Rows `start..start + k` at once: the coded points into `x` (`k * dim` values, row-major)
    /// and the responses into `y` (`k * m`), as [`TrainingRows::row`] gives them one at a time
    /// (the default), so that rows held in a file can be read a block at a time.
    fn rows(&self, start: usize, k: usize, x: &mut [f64], y: &mut [f64]) {
        let (d, m) = (x.len() / k.max(1), self.responses());
        for r in 0..k {
            self.row(start + r, &mut x[r * d..(r + 1) * d], &mut y[r * m..(r + 1) * m]);
        }
    }
}

/// Rows read at a time by the fits ([`TrainingRows::rows`]).
const READ_ROWS: usize = 256;

/// Training rows held in memory: coded points and one response vector per response.
#[derive(Debug, Clone, Copy)]
pub struct SliceRows<'a> {
    /// Coded points, n rows.
    pub x: &'a [Vec<f64>],
    /// Responses, `ys[j][i]` of response j at point i.
    pub ys: &'a [Vec<f64>],
}

impl TrainingRows for SliceRows<'_> {
    fn len(&self) -> usize {
        self.x.len()
    }
    fn responses(&self) -> usize {
        self.ys.len()
    }
    fn row(&self, i: usize, x: &mut [f64], y: &mut [f64]) {
        x.copy_from_slice(&self.x[i]);
        for (j, v) in y.iter_mut().enumerate() {
            *v = self.ys[j][i];
        }
    }
}

/// The row ranges of the chunks of n rows: max(1, n / [`CHUNK_ROWS`]) chunks of near-equal size.
pub fn chunks(n: usize) -> Vec<std::ops::Range<usize>> {
    let k = (n / CHUNK_ROWS).max(1);
    (0..k).map(|c| c * n / k..(c + 1) * n / k).collect()
}

/// Per-response sums of the second pass.
#[derive(Debug, Clone)]
struct Sums {
    n: f64,
    mean: Vec<f64>,
    m2: Vec<f64>,
    sse: Vec<f64>,
    press: Vec<f64>,
}

impl Sums {
    /// Chan et al.'s pairwise merge of the means and centred sums of squares; plain sums of the rest.
    fn merge(mut self, o: Sums) -> Sums {
        let n = self.n + o.n;
        for j in 0..self.mean.len() {
            let d = o.mean[j] - self.mean[j];
            self.m2[j] += o.m2[j] + d * d * self.n * o.n / n;
            self.mean[j] += d * o.n / n;
            self.sse[j] += o.sse[j];
            self.press[j] += o.press[j];
        }
        self.n = n;
        self
    }
}

/// Fits `basis` to every response of `rows` with one QR of [A | Y]: one result per response, in
/// the order of `rows`' responses, each as [`super::fit::fit_with`] would give it (same errors,
/// coefficients equal to rounding).
///
/// Errors: a wrong point length or a non-finite coordinate fails every response; a non-finite
/// value of one response fails that response only ([`DoeError::NonFinite`]); n < p, an exactly
/// singular R or a condition number above 1e12 fail every response.
pub fn fit_responses(basis: &PolynomialBasis, rows: &dyn TrainingRows) -> Vec<Result<ResponseSurface, DoeError>> {
    let (n, m, p, d) = (rows.len(), rows.responses(), basis.n_terms(), basis.dim());
    let all = |e: DoeError| (0..m).map(|_| Err(e.clone())).collect::<Vec<_>>();
    if n < p {
        return all(DoeError::TooFewPoints { points: n, terms: p });
    }
    // Check the data once; responses with a non-finite value are left out of [A | Y].
    let mut bad: Vec<Option<usize>> = vec![None; m];
    let (mut x, mut y) = (vec![0.0; READ_ROWS * d], vec![0.0; READ_ROWS * m]);
    for start in (0..n).step_by(READ_ROWS) {
        let k = READ_ROWS.min(n - start);
        rows.rows(start, k, &mut x[..k * d], &mut y[..k * m]);
        for q in 0..k {
            let i = start + q;
            if x[q * d..(q + 1) * d].iter().any(|v| !v.is_finite()) {
                return all(DoeError::NonFinite { what: "design points", index: i });
            }
            for (j, v) in y[q * m..(q + 1) * m].iter().enumerate() {
                if !v.is_finite() && bad[j].is_none() {
                    bad[j] = Some(i);
                }
            }
        }
    }
    let keep: Vec<usize> = (0..m).filter(|j| bad[*j].is_none()).collect();
    let fitted = fit_columns(basis, rows, &keep);
    let mut out: Vec<Result<ResponseSurface, DoeError>> =
        bad.iter().map(|b| Err(DoeError::NonFinite { what: "responses", index: b.unwrap_or(0) })).collect();
    match fitted {
        Ok(surfaces) => {
            for (j, s) in keep.iter().zip(surfaces) {
                out[*j] = Ok(s);
            }
        }
        Err(e) => {
            for j in &keep {
                out[*j] = Err(e.clone());
            }
        }
    }
    out
}

/// The chunk [A_c | Y_c] of rows `range`, responses `keep`.
fn chunk_matrix(
    basis: &PolynomialBasis,
    rows: &dyn TrainingRows,
    keep: &[usize],
    range: std::ops::Range<usize>,
) -> Mat<f64> {
    let (p, m) = (basis.n_terms(), rows.responses());
    let d = basis.dim();
    let mut a = Mat::<f64>::zeros(range.len(), p + keep.len());
    let (mut x, mut y, mut phi) = (vec![0.0; READ_ROWS * d], vec![0.0; READ_ROWS * m], vec![0.0; p]);
    let first = range.start;
    for start in range.clone().step_by(READ_ROWS) {
        let k = READ_ROWS.min(range.end - start);
        rows.rows(start, k, &mut x[..k * d], &mut y[..k * m]);
        for q in 0..k {
            let r = start + q - first;
            basis.eval(&x[q * d..(q + 1) * d], &mut phi);
            for (c, v) in phi.iter().enumerate() {
                a[(r, c)] = *v;
            }
            for (c, j) in keep.iter().enumerate() {
                a[(r, p + c)] = y[q * m + *j];
            }
        }
    }
    a
}

/// The R factor (min(rows, cols) x cols, upper trapezoidal) of `a` by faer's Householder QR.
fn r_factor(mut a: Mat<f64>) -> Mat<f64> {
    use faer::linalg::qr::no_pivoting::factor as qrf;
    let (r, c) = (a.nrows(), a.ncols());
    let k = r.min(c);
    let bs = qrf::recommended_block_size::<f64>(r, c);
    let mut q_coeff = Mat::<f64>::zeros(bs, k);
    let mut buf = MemBuffer::new(qrf::qr_in_place_scratch::<f64>(r, c, bs, Par::Seq, Default::default()));
    qrf::qr_in_place(a.as_mut(), q_coeff.as_mut(), Par::Seq, MemStack::new(&mut buf), Default::default());
    Mat::<f64>::from_fn(k, c, |i, j| if i <= j { a[(i, j)] } else { 0.0 })
}

/// The R factor of the chunks `lo..hi`: a chunk's own QR, or the merge of the two halves' R
/// factors (a fixed binary tree; the halves in parallel).
fn tree_r(
    basis: &PolynomialBasis,
    rows: &dyn TrainingRows,
    keep: &[usize],
    parts: &[std::ops::Range<usize>],
) -> Mat<f64> {
    if parts.len() == 1 {
        return r_factor(chunk_matrix(basis, rows, keep, parts[0].clone()));
    }
    let mid = parts.len() / 2;
    let (a, b) = rayon::join(|| tree_r(basis, rows, keep, &parts[..mid]), || tree_r(basis, rows, keep, &parts[mid..]));
    let c = a.ncols();
    let stacked =
        Mat::<f64>::from_fn(
            a.nrows() + b.nrows(),
            c,
            |i, j| {
                if i < a.nrows() {
                    a[(i, j)]
                } else {
                    b[(i - a.nrows(), j)]
                }
            },
        );
    r_factor(stacked)
}

/// The fits of the responses `keep` (all finite) of `rows`.
fn fit_columns(
    basis: &PolynomialBasis,
    rows: &dyn TrainingRows,
    keep: &[usize],
) -> Result<Vec<ResponseSurface>, DoeError> {
    use faer::linalg::triangular_solve as tri;
    let (n, p, mk) = (rows.len(), basis.n_terms(), keep.len());
    let parts = chunks(n);
    let raug = tree_r(basis, rows, keep, &parts);
    let r = Mat::<f64>::from_fn(p, p, |i, j| raug[(i, j)]);
    // Exactly singular R (a zero pivot): rank deficient without further work.
    let dmax = (0..p).map(|i| r[(i, i)].abs()).fold(0.0, f64::max);
    let dmin = (0..p).map(|i| r[(i, i)].abs()).fold(f64::INFINITY, f64::min);
    if !(dmin > dmax * 1e-15) {
        return Err(DoeError::RankDeficient { terms: p, condition: f64::INFINITY });
    }
    let condition = condition_estimate(r.as_ref(), Par::Seq);
    if !(condition <= MAX_CONDITION) {
        return Err(DoeError::RankDeficient { terms: p, condition });
    }
    // R C = Z.
    let mut coef = Mat::<f64>::from_fn(p, mk, |i, j| raug[(i, p + j)]);
    tri::solve_upper_triangular_in_place(r.as_ref(), coef.as_mut(), Par::Seq);

    let sums: Vec<Sums> = parts
        .par_iter()
        .map(|range| second_pass(basis, rows, keep, r.as_ref(), coef.as_ref(), range.clone()))
        .collect();
    let total = sums.into_iter().reduce(Sums::merge).expect("at least one chunk");
    Ok((0..mk)
        .map(|j| {
            let press = total.press[j];
            let sst = total.m2[j];
            ResponseSurface {
                basis: basis.clone(),
                coefficients: (0..p).map(|i| coef[(i, j)]).collect(),
                condition_number: condition,
                n_train: n,
                press,
                q2: if press.is_finite() && sst > 0.0 { 1.0 - press / sst } else { f64::NAN },
                train_rmse: (total.sse[j] / n as f64).sqrt(),
            }
        })
        .collect())
}

/// Hat diagonal, residuals and response moments of one chunk.
fn second_pass(
    basis: &PolynomialBasis,
    rows: &dyn TrainingRows,
    keep: &[usize],
    r: MatRef<'_, f64>,
    coef: MatRef<'_, f64>,
    range: std::ops::Range<usize>,
) -> Sums {
    use faer::linalg::triangular_solve as tri;
    let p = basis.n_terms();
    let mk = keep.len();
    let c = range.len();
    let ay = chunk_matrix(basis, rows, keep, range);
    let a = ay.as_ref().subcols(0, p);
    // h_ii = ||R^-T a_i||^2.
    let mut w = a.transpose().to_owned();
    tri::solve_lower_triangular_in_place(r.transpose(), w.as_mut(), Par::Seq);
    let yhat = a * coef;
    let mut s = Sums { n: c as f64, mean: vec![0.0; mk], m2: vec![0.0; mk], sse: vec![0.0; mk], press: vec![0.0; mk] };
    let h: Vec<f64> = (0..c).map(|i| w.col(i).iter().map(|v| v * v).sum()).collect();
    for j in 0..mk {
        let yj = |i: usize| ay[(i, p + j)];
        let mean = (0..c).map(yj).sum::<f64>() / c as f64;
        s.mean[j] = mean;
        s.m2[j] = (0..c).map(|i| (yj(i) - mean) * (yj(i) - mean)).sum();
        for (i, hi) in h.iter().enumerate() {
            let e = yj(i) - yhat[(i, j)];
            s.sse[j] += e * e;
            let one_minus_h = 1.0 - hi;
            if one_minus_h > 1e-10 {
                s.press[j] += (e / one_minus_h).powi(2);
            } else {
                s.press[j] = f64::NAN;
            }
        }
    }
    s
}
