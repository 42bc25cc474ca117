//! Accuracy metrics of a response surface on a validation set (paper eqs. (40)-(42)), the
//! Table 4 acceptance thresholds and the choice of the surrogate order.
//!
//! Notation: y_i the actual responses, yhat_i the surrogate's predictions, i = 1..m,
//! ybar = mean(y).

use serde::{Deserialize, Serialize};

fn mean(y: &[f64]) -> f64 {
    y.iter().sum::<f64>() / y.len() as f64
}

/// R square (eq. (40)): RS = 1 - sum (y_i - yhat_i)^2 / sum (y_i - ybar)^2.
pub fn rs(y: &[f64], yhat: &[f64]) -> f64 {
    let yb = mean(y);
    let sse: f64 = y.iter().zip(yhat).map(|(a, b)| (a - b) * (a - b)).sum();
    let sst: f64 = y.iter().map(|a| (a - yb) * (a - yb)).sum();
    1.0 - sse / sst
}

/// Relative average absolute error, eq. (40) as printed:
/// RAAE = sum |y_i - yhat_i| / sum |y_i - ybar|.
pub fn raae(y: &[f64], yhat: &[f64]) -> f64 {
    let yb = mean(y);
    let num: f64 = y.iter().zip(yhat).map(|(a, b)| (a - b).abs()).sum();
    let den: f64 = y.iter().map(|a| (a - yb).abs()).sum();
    num / den
}

/// Relative maximum absolute error, eq. (41) (the printed subscript typo `yhat_1` read as
/// `yhat_i`): RMAE = max_i |y_i - yhat_i| / (sum |y_i - ybar| / m).
pub fn rmae(y: &[f64], yhat: &[f64]) -> f64 {
    let yb = mean(y);
    let m = y.len() as f64;
    let num = y.iter().zip(yhat).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
    let den: f64 = y.iter().map(|a| (a - yb).abs()).sum::<f64>() / m;
    num / den
}

/// Root mean square error in its conventional form: RMSE = sqrt(sum (y_i - yhat_i)^2 / m),
/// in the unit of the response. (Eq. (42) as printed is not an error; see [`rmse_as_printed`].)
pub fn rmse(y: &[f64], yhat: &[f64]) -> f64 {
    let sse: f64 = y.iter().zip(yhat).map(|(a, b)| (a - b) * (a - b)).sum();
    (sse / y.len() as f64).sqrt()
}

/// Eq. (42) exactly as printed: sqrt(sum (y_i - ybar)^2 / m), i.e. the (population) standard
/// deviation of the responses. It does not involve the predictions, so it is NOT an error
/// measure; it is provided only to compare with the paper (PAPER-NOTES item 10).
pub fn rmse_as_printed(y: &[f64]) -> f64 {
    let yb = mean(y);
    (y.iter().map(|a| (a - yb) * (a - yb)).sum::<f64>() / y.len() as f64).sqrt()
}

/// Normalized RMSE: [`rmse`] / [`rmse_as_printed`], the conventional RMSE divided by the
/// (population) standard deviation of the actual responses, which is eq. (42) as printed. It is
/// unit-free and shift-invariant, and NRMSE^2 = 1 - RS exactly (the same validation set), so
/// Table 4's NRMSE < 0.2 is RS > 0.96. NaN for constant responses.
pub fn nrmse(y: &[f64], yhat: &[f64]) -> f64 {
    rmse(y, yhat) / rmse_as_printed(y)
}

/// The accuracy metrics of Table 4: RS, RAAE, RMAE, the conventional RMSE (response unit) and
/// the normalized RMSE the Table 4 threshold applies to.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Accuracy {
    /// R square, eq. (40).
    pub rs: f64,
    /// Relative average absolute error, eq. (40).
    pub raae: f64,
    /// Relative maximum absolute error, eq. (41).
    pub rmae: f64,
    /// Conventional root mean square error (response unit), see [`rmse`].
    pub rmse: f64,
    /// Normalized RMSE (unit-free), see [`nrmse`]; Table 4's RMSE threshold applies to it.
    pub nrmse: f64,
}

/// Computes [`Accuracy`] for actual `y` and predicted `yhat` (same length, m >= 2): the two
/// passes of [`AccuracySums`] over the slices, the same bits as [`rs`], [`raae`], [`rmae`],
/// [`rmse`] and [`nrmse`] one by one.
pub fn accuracy(y: &[f64], yhat: &[f64]) -> Accuracy {
    let mut mean = Mean::default();
    y.iter().for_each(|a| mean.push(*a));
    let mut sums = AccuracySums::new(mean.mean());
    y.iter().zip(yhat).for_each(|(a, b)| sums.push(*a, *b));
    sums.accuracy()
}

/// The zero a float sum starts from (`Iterator::sum` of f64), so that a running sum gives the
/// bits of `iter().sum()` over the same values in the same order.
fn sum_start() -> f64 {
    std::iter::empty::<f64>().sum()
}

/// A running mean, fed one value at a time: ybar = sum y_i / m, the bits of `mean` over a slice
/// in the same order (the first pass of a streamed [`accuracy`]).
#[derive(Debug, Clone, Copy)]
pub struct Mean {
    sum: f64,
    n: usize,
}

impl Default for Mean {
    fn default() -> Self {
        Mean { sum: sum_start(), n: 0 }
    }
}

impl Mean {
    /// Adds a value.
    pub fn push(&mut self, y: f64) {
        self.sum += y;
        self.n += 1;
    }

    /// The mean so far (NaN without values).
    pub fn mean(&self) -> f64 {
        self.sum / self.n as f64
    }
}

/// The sums of eqs. (40)-(42) over a validation set fed one (actual, predicted) pair at a time,
/// given the actual mean ybar from a first pass ([`Mean`]): sum (y_i - yhat_i)^2,
/// sum (y_i - ybar)^2, sum |y_i - yhat_i|, sum |y_i - ybar| and max |y_i - yhat_i|, so that a
/// validation set of any size is scored in memory that does not depend on its size. Fed in the
/// order of a slice, [`AccuracySums::accuracy`] gives the bits of [`accuracy`] on that slice.
#[derive(Debug, Clone, Copy)]
pub struct AccuracySums {
    ybar: f64,
    n: usize,
    sse: f64,
    sst: f64,
    abs_err: f64,
    abs_dev: f64,
    max_err: f64,
}

impl AccuracySums {
    /// Empty sums about the actual mean `ybar`.
    pub fn new(ybar: f64) -> Self {
        let z = sum_start();
        AccuracySums { ybar, n: 0, sse: z, sst: z, abs_err: z, abs_dev: z, max_err: 0.0 }
    }

    /// Adds one point: actual `y`, predicted `yhat`.
    pub fn push(&mut self, y: f64, yhat: f64) {
        let (e, d) = (y - yhat, y - self.ybar);
        self.sse += e * e;
        self.sst += d * d;
        self.abs_err += e.abs();
        self.abs_dev += d.abs();
        self.max_err = self.max_err.max(e.abs());
        self.n += 1;
    }

    /// Points added.
    pub fn len(&self) -> usize {
        self.n
    }

    /// True before the first point.
    pub fn is_empty(&self) -> bool {
        self.n == 0
    }

    /// RS, RAAE, RMAE, RMSE and NRMSE of the points added (each as its function computes it).
    pub fn accuracy(&self) -> Accuracy {
        let m = self.n as f64;
        let rmse = (self.sse / m).sqrt();
        Accuracy {
            rs: 1.0 - self.sse / self.sst,
            raae: self.abs_err / self.abs_dev,
            rmae: self.max_err / (self.abs_dev / m),
            rmse,
            nrmse: rmse / (self.sst / m).sqrt(),
        }
    }
}

/// Acceptance levels of Table 4: RS > 0.9, RAAE < 0.2, RMAE < 0.3, RMSE < 0.2 (applied to the
/// normalized RMSE, [`nrmse`]: the paper's threshold is unit-free, and an RMSE in Hz or in
/// m^3/yr is not).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Thresholds {
    /// RS must exceed this (0.9).
    pub rs_min: f64,
    /// RAAE must stay below this (0.2).
    pub raae_max: f64,
    /// RMAE must stay below this (0.3).
    pub rmae_max: f64,
    /// The normalized RMSE ([`nrmse`]) must stay below this (0.2).
    pub rmse_max: f64,
}

impl Default for Thresholds {
    /// The paper's Table 4 levels.
    fn default() -> Self {
        Thresholds { rs_min: 0.9, raae_max: 0.2, rmae_max: 0.3, rmse_max: 0.2 }
    }
}

/// Which metrics pass their threshold.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct AccuracyFlags {
    /// RS > rs_min.
    pub rs: bool,
    /// RAAE < raae_max.
    pub raae: bool,
    /// RMAE < rmae_max.
    pub rmae: bool,
    /// NRMSE < rmse_max.
    pub rmse: bool,
}

impl AccuracyFlags {
    /// All four metrics pass.
    pub fn all(&self) -> bool {
        self.rs && self.raae && self.rmae && self.rmse
    }
}

impl Accuracy {
    /// Flags each metric against the thresholds (NaN never passes).
    pub fn flags(&self, t: &Thresholds) -> AccuracyFlags {
        AccuracyFlags {
            rs: self.rs > t.rs_min,
            raae: self.raae < t.raae_max,
            rmae: self.rmae < t.rmae_max,
            rmse: self.nrmse < t.rmse_max,
        }
    }
}

/// How the surrogate order is chosen.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum SelectionRule {
    /// The paper's rule (Section 5.1): among the orders whose worst error is acceptable
    /// (RMAE below its threshold, and all the other Table 4 thresholds met), take the best overall
    /// accuracy. Overall accuracy is judged by the three global metrics RS (higher), RAAE and RMSE
    /// (lower): the order that is best on most of them wins; ties go to the lower order
    /// (fewer terms). On Table 4 this picks the quadratic (RS tied with the cubic, RAAE and RMSE
    /// lower), as the paper does. None if no order is acceptable.
    Paper {
        /// Acceptance levels (Table 4 by default).
        thresholds: Thresholds,
    },
    /// Always this order, if it is among the candidates (user override).
    Fixed {
        /// The order to use.
        order: u8,
    },
}

impl Default for SelectionRule {
    fn default() -> Self {
        SelectionRule::Paper { thresholds: Thresholds::default() }
    }
}

/// How a study file chooses the order (`[surrogate] selection`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum OrderSelection {
    /// [`SelectionRule::Paper`] with the Table 4 thresholds; when no order meets them all, the
    /// smallest validation RMSE ([`smallest_rmse`]).
    Paper,
    /// The smallest validation RMSE ([`smallest_rmse`]).
    Rmse,
}

/// The candidate with the smallest finite validation RMSE (ties: the lower order).
pub fn smallest_rmse(candidates: &[(u8, Accuracy)]) -> Option<u8> {
    candidates
        .iter()
        .filter(|c| c.1.rmse.is_finite())
        .min_by(|a, b| a.1.rmse.total_cmp(&b.1.rmse).then(a.0.cmp(&b.0)))
        .map(|c| c.0)
}

/// Picks an order from (order, validation accuracy) candidates by `rule`.
pub fn select_order(candidates: &[(u8, Accuracy)], rule: SelectionRule) -> Option<u8> {
    match rule {
        SelectionRule::Fixed { order } => candidates.iter().find(|c| c.0 == order).map(|c| c.0),
        SelectionRule::Paper { thresholds } => {
            let mut ok: Vec<(u8, Accuracy)> =
                candidates.iter().copied().filter(|(_, a)| a.flags(&thresholds).all()).collect();
            ok.sort_by_key(|c| c.0);
            if ok.is_empty() {
                return None;
            }
            let best_rs = ok.iter().map(|c| c.1.rs).fold(f64::NEG_INFINITY, f64::max);
            let best_raae = ok.iter().map(|c| c.1.raae).fold(f64::INFINITY, f64::min);
            let best_rmse = ok.iter().map(|c| c.1.rmse).fold(f64::INFINITY, f64::min);
            let votes =
                |a: &Accuracy| (a.rs == best_rs) as u8 + (a.raae == best_raae) as u8 + (a.rmse == best_rmse) as u8;
            let max_votes = ok.iter().map(|c| votes(&c.1)).max().unwrap_or(0);
            ok.iter().find(|c| votes(&c.1) == max_votes).map(|c| c.0)
        }
    }
}
