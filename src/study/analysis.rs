//! The analysis of evaluated samples: fits of every order for every response, accuracy on the
//! validation sets, the order selection, reliability and sensitivity, and the ranking. Pure
//! computation on the design and the records (no I/O), in design order, so its results are
//! identical for any thread count and between runs.

use serde::{Deserialize, Serialize};

use crate::doe::{fit_responses, sobol_indices, SobolIndices, TrainingRows};
use crate::doe::{
    rank, reliability, sampled_responses, select, select_order, smallest_rmse, stream_seed, Accuracy, AccuracySums,
    DesignSpace, InputMoments, MomentMethod, MonteCarlo, OrderSelection, PolynomialBasis, RankedVariable, Reliability,
    ResponseSurface, Selection, SelectionRule, Thresholds,
};
use rayon::prelude::*;

use super::config::{MomentsSource, StudyConfig};
use super::design::{DesignSet, StudyDesign};
use super::records::RecordTable;

/// Stream of the Monte Carlo check's seed.
pub(crate) const MONTE_CARLO_STREAM: u64 = 1_000_003;

/// One (response, order) fit.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct FitSummary {
    /// Response.
    pub response: String,
    /// Order.
    pub order: u8,
    /// Number of terms.
    pub n_terms: usize,
    /// Training points used (status ok).
    pub n_train: usize,
    /// Validation points used (status ok).
    pub n_validation: usize,
    /// Failed training points (excluded).
    pub failed_train: usize,
    /// Failed validation points (excluded).
    pub failed_validation: usize,
    /// Validation accuracy (absent when skipped or without validation points). An undefined
    /// metric (NaN, e.g. RS of a constant response) is written as null and read back as NaN.
    #[serde(with = "accuracy_nan")]
    pub accuracy: Option<Accuracy>,
    /// Condition number of the regression matrix.
    pub condition_number: Option<f64>,
    /// Leave-one-out PRESS.
    pub press: Option<f64>,
    /// Leave-one-out Q^2.
    pub q2: Option<f64>,
    /// Training RMSE.
    pub train_rmse: Option<f64>,
    /// True for the order selected for this response.
    pub selected: bool,
    /// Why the order was skipped (too few points, rank deficient).
    pub skipped: Option<String>,
}

/// Reliability of one moment method.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct ReliabilitySummary {
    /// `exact` or `fosm`.
    pub method: String,
    /// mu_g.
    pub mu_g: f64,
    /// sigma_g.
    pub sigma_g: f64,
    /// beta = mu_g / sigma_g.
    pub beta: f64,
    /// R_p = Phi(beta).
    pub rp: f64,
}

/// One row of the sensitivity table.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct SensitivityRow {
    /// Parameter.
    pub parameter: String,
    /// kappa_j of the chosen method.
    pub kappa: f64,
    /// sigma_j of the chosen method.
    pub sigma: f64,
    /// Eq. (46) as printed, chosen method.
    pub epsilon: f64,
    /// |kappa| / max |kappa|, chosen method.
    pub epsilon_mean: f64,
    /// |sigma| / max |sigma|, chosen method.
    pub epsilon_variance: f64,
    /// Rank by the exported ranking.
    pub rank: usize,
    /// kappa, sigma, epsilon by FOSM.
    pub kappa_fosm: f64,
    /// sigma by FOSM.
    pub sigma_fosm: f64,
    /// epsilon by FOSM.
    pub epsilon_fosm: f64,
    /// kappa by exact moments.
    pub kappa_exact: f64,
    /// sigma by exact moments.
    pub sigma_exact: f64,
    /// epsilon by exact moments.
    pub epsilon_exact: f64,
    /// Input mean used.
    pub input_mean: f64,
    /// Input variance used.
    pub input_variance: f64,
    /// kappa_j sd_j, chosen method (unit-free; `doe::scaled`).
    #[serde(default)]
    pub kappa_scaled_sd: f64,
    /// sigma_j sd_j^2, chosen method (unit-free).
    #[serde(default)]
    pub sigma_scaled_sd: f64,
    /// |kappa sd| / max, the `mean_scaled_sd` index.
    #[serde(default)]
    pub epsilon_mean_scaled_sd: f64,
    /// |sigma sd^2| / max, the `variance_scaled_sd` index.
    #[serde(default)]
    pub epsilon_variance_scaled_sd: f64,
    /// Eq. (46) of the sd-scaled values, the `global_scaled_sd` index.
    #[serde(default)]
    pub epsilon_global_scaled_sd: f64,
    /// kappa_j |mu_j|, chosen method (unit-free).
    #[serde(default)]
    pub kappa_scaled_mean: f64,
    /// sigma_j mu_j^2, chosen method (unit-free).
    #[serde(default)]
    pub sigma_scaled_mean: f64,
    /// The `mean_scaled_mean` index.
    #[serde(default)]
    pub epsilon_mean_scaled_mean: f64,
    /// The `variance_scaled_mean` index.
    #[serde(default)]
    pub epsilon_variance_scaled_mean: f64,
    /// The `global_scaled_mean` index.
    #[serde(default)]
    pub epsilon_global_scaled_mean: f64,
}

/// The reliability and sensitivity analysis.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct SensitivitySummary {
    /// Response.
    pub response: String,
    /// Order of the surrogate used.
    pub order: u8,
    /// f_allow.
    pub allowable: f64,
    /// Method that ranks (`exact` / `fosm`).
    pub method: String,
    /// Ranking exported (`global` / `mean` / `variance`).
    pub ranking: String,
    /// Moments source.
    pub moments: String,
    /// Exact moments.
    pub exact: ReliabilitySummary,
    /// FOSM.
    pub fosm: ReliabilitySummary,
    /// Monte Carlo check on the surrogate.
    pub monte_carlo: Option<MonteCarlo>,
    /// Per parameter, in design order.
    pub rows: Vec<SensitivityRow>,
    /// Ranked variables (rank order).
    pub ranked: Vec<RankedVariable>,
    /// Names selected for export.
    pub exported: Vec<String>,
}

/// The Sobol' indices of one (response, order) surface ([`crate::doe::sobol`]).
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct SobolSummary {
    /// Response.
    pub response: String,
    /// Order.
    pub order: u8,
    /// The indices, per parameter in design order.
    pub indices: SobolIndices,
}

/// The Sobol' indices of every fitted surface (`fits` and `surfaces` parallel).
pub(crate) fn sobol_of_fits(
    space: &DesignSpace,
    fits: &[FitSummary],
    surfaces: &[Option<ResponseSurface>],
) -> Vec<SobolSummary> {
    // Independent per surface: computed side by side, collected in fit order.
    fits.par_iter()
        .zip(surfaces)
        .filter_map(|(f, s)| {
            s.as_ref().map(|s| SobolSummary {
                response: f.response.clone(),
                order: f.order,
                indices: sobol_indices(s, space),
            })
        })
        .collect()
}

/// Everything the analysis found (also written as `analysis.json`).
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Analysis {
    /// Study name.
    pub study: String,
    /// Parameter names.
    pub parameters: Vec<String>,
    /// Response names.
    pub responses: Vec<String>,
    /// All fits, by response then order.
    pub fits: Vec<FitSummary>,
    /// Selected order per response (None: no order could be fitted).
    pub selected: Vec<(String, Option<u8>)>,
    /// Notes (fallbacks, skipped analyses).
    pub notes: Vec<String>,
    /// Reliability and sensitivity.
    pub sensitivity: Option<SensitivitySummary>,
    /// Sobol' indices of every fitted surface (by response then order), under the design's
    /// input distribution.
    #[serde(default)]
    pub sobol: Vec<SobolSummary>,
    /// What the analysis found questionable (also in report.md and on the terminal).
    #[serde(default)]
    pub warnings: Vec<super::warnings::Warning>,
    /// Where the `[surrogate]`, `[reliability]` and `[export]` settings came from when not from
    /// the study file as run (`paquad analyze --study FILE`): the file as given.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub settings_from: Option<String>,
    /// Mode tracking: swaps of the sorted responses, flagged samples, the series system
    /// ([`super::tracking`]); absent for a study whose model tracks no modes.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub tracking: Option<super::tracking::TrackingSummary>,
}

/// Things the tables and plots need beyond the summary.
#[derive(Debug, Clone)]
pub struct AnalysisDetail {
    /// Surfaces, parallel to `Analysis::fits` (None when skipped).
    pub surfaces: Vec<Option<ResponseSurface>>,
    /// The surrogate responses of the Monte Carlo check's draws, in draw order (empty without
    /// a check); the reliability figure shows them.
    pub reliability_samples: Vec<f64>,
    /// Wall time of the fits, accuracy and selection, s (for the manifest only).
    pub fit_seconds: f64,
    /// Wall time of reliability, sensitivity and Monte Carlo, s (for the manifest only).
    pub sensitivity_seconds: f64,
}

/// The input moments of the reliability analysis.
pub(crate) fn input_moments(cfg: &StudyConfig, space: &DesignSpace) -> InputMoments {
    match cfg.reliability.as_ref().map(|r| r.moments) {
        Some(MomentsSource::Reference) => InputMoments {
            mean: cfg.parameters.iter().map(|p| p.nominal).collect(),
            variance: cfg.parameters.iter().map(|p| p.reference_variance.unwrap_or(0.0)).collect(),
        },
        _ => space.moments(),
    }
}

fn summary(method: &str, r: &Reliability) -> ReliabilitySummary {
    ReliabilitySummary { method: method.into(), mu_g: r.mu_g, sigma_g: r.sigma_g, beta: r.beta, rp: r.rp }
}

/// The fits of one order, per response: its summary and its surface (None when skipped). The
/// validation (actual, predicted) pairs are not kept (the figure computes those it draws).
struct OrderFits {
    fits: Vec<(FitSummary, Option<ResponseSurface>)>,
}

/// The training rows of one order: the ok points of its training set, read from the design
/// and the records when a chunk asks for them (coded then; no copy of the design is kept), with
/// every response. Row r is the r-th ok point of the set: what maps r to its design point is
/// the list of the set's points that are not ok (failed or without a record), so the rows
/// cost memory in the number of failures, not of points.
struct StudyRows<'a> {
    set: &'a DesignSet,
    /// The set's global indices that are not ok, ascending.
    skipped: Vec<usize>,
    design: &'a StudyDesign,
    records: &'a RecordTable,
    responses: usize,
}

impl<'a> StudyRows<'a> {
    fn new(set: &'a DesignSet, design: &'a StudyDesign, records: &'a RecordTable, responses: usize) -> Self {
        let skipped = set.indices().filter(|&i| !records.is_ok(i)).collect();
        StudyRows { set, skipped, design, records, responses }
    }

    /// The global index of row `r`: the set's first index, plus r, plus the points skipped
    /// before it (skipped point s has s - first - j ok points before it, j its rank among the
    /// skipped, a non-decreasing count).
    fn global(&self, r: usize) -> usize {
        let first = self.set.first_index;
        let (mut lo, mut hi) = (0, self.skipped.len());
        while lo < hi {
            let mid = (lo + hi) / 2;
            if self.skipped[mid] - first - mid <= r {
                lo = mid + 1;
            } else {
                hi = mid;
            }
        }
        first + r + lo
    }
}

impl TrainingRows for StudyRows<'_> {
    fn len(&self) -> usize {
        self.set.spec.size - self.skipped.len()
    }
    fn responses(&self) -> usize {
        self.responses
    }
    fn row(&self, i: usize, x: &mut [f64], y: &mut [f64]) {
        let k = self.global(i);
        self.set.read_point(k - self.set.first_index, x);
        self.design.space.code_in_place(x);
        self.records.read_y(k, y);
    }
    fn rows(&self, start: usize, k: usize, x: &mut [f64], y: &mut [f64]) {
        if k == 0 {
            return;
        }
        let (g0, g1) = (self.global(start), self.global(start + k - 1));
        if g1 - g0 + 1 != k {
            // Skipped points inside: one row at a time.
            let d = self.design.space.dim();
            for r in 0..k {
                self.row(start + r, &mut x[r * d..(r + 1) * d], &mut y[r * self.responses..(r + 1) * self.responses]);
            }
            return;
        }
        self.set.read_points(g0 - self.set.first_index, x);
        let d = self.design.space.dim();
        for row in x.chunks_mut(d.max(1)) {
            self.design.space.code_in_place(row);
        }
        self.records.read_block(g0, y);
    }
}

/// Validation points scored at a time (predicted in parallel, summed in design order).
const SCORE_BLOCK: usize = 4096;

/// Fits every response on the training set of `order` (one QR, [`crate::doe::fit_responses`])
/// and predicts its validation set (each point's basis evaluated once for all responses, in
/// parallel; the same sums as [`ResponseSurface::predict`]).
fn fit_order(cfg: &StudyConfig, design: &StudyDesign, records: &RecordTable, order: u8) -> Result<OrderFits, String> {
    let dim = design.space.dim();
    let (train, val) = match (design.set(&format!("train_{order}")), design.set(&format!("val_{order}"))) {
        (Some(t), Some(v)) => (t, v),
        _ => return Err(format!("order {order} has no design sets in this results directory")),
    };
    let rows = StudyRows::new(train, design, records, cfg.responses.len());
    let n_train = rows.len();
    let n_val = val.indices().filter(|&i| records.is_ok(i)).count();
    let n_terms = PolynomialBasis::n_terms_for(order, dim);
    let basis = PolynomialBasis::new(order, dim).map_err(|e| e.to_string())?;
    let m = cfg.responses.len();
    let results = if n_train == 0 {
        (0..m).map(|_| Err(crate::doe::DoeError::TooFewPoints { points: 0, terms: n_terms })).collect()
    } else {
        fit_responses(&basis, &rows)
    };
    let scores = score_validation(design, records, val, &basis, &results, m);
    let mut fits = Vec::with_capacity(m);
    for (ri, (response, res)) in cfg.responses.iter().zip(results).enumerate() {
        let mut f = FitSummary {
            response: response.clone(),
            order,
            n_terms,
            n_train,
            n_validation: n_val,
            failed_train: train.spec.size - n_train,
            failed_validation: val.spec.size - n_val,
            accuracy: None,
            condition_number: None,
            press: None,
            q2: None,
            train_rmse: None,
            selected: false,
            skipped: None,
        };
        match res {
            Ok(s) => {
                if n_val > 0 {
                    f.accuracy = Some(scores[ri].accuracy());
                }
                f.condition_number = Some(s.condition_number);
                f.press = Some(s.press);
                f.q2 = Some(s.q2);
                f.train_rmse = Some(s.train_rmse);
                fits.push((f, Some(s)));
            }
            Err(e) => {
                let msg = format!(
                    "order {order} skipped for {response}: {e} ({} of {} training points usable, {} failed)",
                    n_train,
                    train.spec.size,
                    train.spec.size - n_train
                );
                f.skipped = Some(msg);
                fits.push((f, None));
            }
        }
    }
    Ok(OrderFits { fits })
}

/// The accuracy sums of every response on the ok points of validation set `val`, in two
/// streamed passes over it ([`crate::doe::Mean`], then [`AccuracySums`]): the actual means, then
/// each block of [`SCORE_BLOCK`] points predicted in parallel (each point's basis evaluated
/// once for all responses, the sums of [`ResponseSurface::predict`]) and summed in design
/// order, so that the result is the bits of [`crate::doe::accuracy`] on the whole set held in
/// memory, for any thread count, in memory that does not grow with the set. A response not
/// fitted scores NaN predictions (its sums are not used).
fn score_validation(
    design: &StudyDesign,
    records: &RecordTable,
    val: &DesignSet,
    basis: &PolynomialBasis,
    results: &[Result<ResponseSurface, crate::doe::DoeError>],
    m: usize,
) -> Vec<AccuracySums> {
    let dim = design.space.dim();
    let mut means = vec![crate::doe::Mean::default(); m];
    let block = SCORE_BLOCK.min(val.spec.size);
    let (mut x, mut y) = (vec![0.0; block * dim], vec![0.0; block * m]);
    let blocks = || (val.first_index..val.first_index + val.spec.size).step_by(SCORE_BLOCK);
    let block_len = |start: usize| SCORE_BLOCK.min(val.first_index + val.spec.size - start);
    for start in blocks() {
        let k = block_len(start);
        records.read_block(start, &mut y[..k * m]);
        for q in (0..k).filter(|q| records.is_ok(start + q)) {
            for (mean, v) in means.iter_mut().zip(&y[q * m..(q + 1) * m]) {
                mean.push(*v);
            }
        }
    }
    let mut sums: Vec<AccuracySums> = means.iter().map(|mean| AccuracySums::new(mean.mean())).collect();
    let mut predicted = vec![f64::NAN; block * m];
    for start in blocks() {
        let k = block_len(start);
        val.read_points(start - val.first_index, &mut x[..k * dim]);
        records.read_block(start, &mut y[..k * m]);
        predicted[..k * m]
            .par_chunks_mut(m.max(1))
            .zip(x[..k * dim].par_chunks_mut(dim.max(1)))
            .with_min_len(256)
            .for_each_init(
                || vec![0.0; basis.n_terms()],
                |phi, (out, xq)| {
                    design.space.code_in_place(xq);
                    basis.eval(xq, phi);
                    for (o, r) in out.iter_mut().zip(results) {
                        *o = match r {
                            Ok(s) => phi.iter().zip(&s.coefficients).map(|(a, b)| a * b).sum(),
                            Err(_) => f64::NAN,
                        };
                    }
                },
            );
        for q in (0..k).filter(|q| records.is_ok(start + q)) {
            for (j, s) in sums.iter_mut().enumerate() {
                s.push(y[q * m + j], predicted[q * m + j]);
            }
        }
    }
    sums
}

/// Run the analysis. Slot `i` of `records` is the record of design point `i`.
pub fn analyze(
    cfg: &StudyConfig,
    design: &StudyDesign,
    records: &RecordTable,
) -> Result<(Analysis, AnalysisDetail), String> {
    let t0 = std::time::Instant::now();
    let space = &design.space;
    let mut fits = Vec::new();
    let mut surfaces = Vec::new();
    let mut notes = Vec::new();
    let mut selected = Vec::new();
    // One streamed QR per order (all responses at once), the orders in parallel.
    let per_order: Vec<OrderFits> = cfg
        .surrogate
        .orders
        .par_iter()
        .map(|&order| fit_order(cfg, design, records, order))
        .collect::<Result<_, _>>()?;
    for (ri, response) in cfg.responses.iter().enumerate() {
        let first_fit = fits.len();
        for of in &per_order {
            let (f, s) = &of.fits[ri];
            if let Some(msg) = &f.skipped {
                notes.push(msg.clone());
            }
            fits.push(f.clone());
            surfaces.push(s.clone());
        }
        let choice = choose_order(cfg, response, &fits[first_fit..], &mut notes);
        if let Some(o) = choice {
            for f in fits[first_fit..].iter_mut() {
                f.selected = f.order == o;
            }
        }
        selected.push((response.clone(), choice));
    }

    // Reliability and sensitivity.
    let fit_seconds = t0.elapsed().as_secs_f64();
    let t1 = std::time::Instant::now();
    let mut sensitivity = None;
    let mut reliability_samples = Vec::new();
    let mut warnings = Vec::new();
    if let Some(rel) = &cfg.reliability {
        match selected_surface(&rel.response, &selected, &fits, &surfaces) {
            None => notes.push(format!("no surrogate of {} could be fitted: no sensitivity analysis", rel.response)),
            Some((order, surface)) => match sensitivity_of(cfg, space, surface, rel, order) {
                Ok((summary, samples)) => {
                    warnings.extend(super::warnings::of_sensitivity(&summary));
                    sensitivity = Some(summary);
                    reliability_samples = samples;
                }
                Err(e) => notes.push(format!("reliability of {}: {e}", rel.response)),
            },
        }
    }

    let sobol = sobol_of_fits(space, &fits, &surfaces);
    let tracking =
        super::tracking::summarize(cfg, space, records, &fits, &surfaces, &selected, &mut notes, &mut warnings)?;

    Ok((
        Analysis {
            study: cfg.name.clone(),
            parameters: cfg.parameters.iter().map(|p| p.name.clone()).collect(),
            responses: cfg.responses.clone(),
            fits,
            selected,
            notes,
            sensitivity,
            sobol,
            warnings,
            settings_from: None,
            tracking,
        },
        AnalysisDetail { surfaces, reliability_samples, fit_seconds, sensitivity_seconds: t1.elapsed().as_secs_f64() },
    ))
}

/// The selected order of `response` and its fitted surface (None when no order was selected or
/// its fit failed); `fits` and `surfaces` side by side, as [`analyze`] makes them.
pub(crate) fn selected_surface<'s>(
    response: &str,
    selected: &[(String, Option<u8>)],
    fits: &[FitSummary],
    surfaces: &'s [Option<ResponseSurface>],
) -> Option<(u8, &'s ResponseSurface)> {
    let order = selected.iter().find(|(r, _)| r == response)?.1?;
    let k = fits.iter().position(|f| f.response == response && f.order == order)?;
    surfaces[k].as_ref().map(|s| (order, s))
}

/// (De)serializes an optional [`Accuracy`] with NaN metrics as JSON null (serde_json writes NaN
/// as null, which would not read back into an `f64`).
mod accuracy_nan {
    use serde::{Deserialize, Deserializer, Serialize, Serializer};

    use crate::doe::Accuracy;

    #[derive(Serialize, Deserialize)]
    struct Raw {
        rs: Option<f64>,
        raae: Option<f64>,
        rmae: Option<f64>,
        rmse: Option<f64>,
        #[serde(default)]
        nrmse: Option<f64>,
    }

    fn some(v: f64) -> Option<f64> {
        v.is_finite().then_some(v)
    }

    pub fn serialize<S: Serializer>(a: &Option<Accuracy>, s: S) -> Result<S::Ok, S::Error> {
        a.map(|a| Raw {
            rs: some(a.rs),
            raae: some(a.raae),
            rmae: some(a.rmae),
            rmse: some(a.rmse),
            nrmse: some(a.nrmse),
        })
        .serialize(s)
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<Option<Accuracy>, D::Error> {
        let nan = |v: Option<f64>| v.unwrap_or(f64::NAN);
        Ok(Option::<Raw>::deserialize(d)?.map(|r| Accuracy {
            rs: nan(r.rs),
            raae: nan(r.raae),
            rmae: nan(r.rmae),
            rmse: nan(r.rmse),
            nrmse: nan(r.nrmse),
        }))
    }
}

/// The order of `response` chosen among its fits (the study's override, or its selection
/// rule); a note says when the rule had to fall back.
fn choose_order(cfg: &StudyConfig, response: &str, fits: &[FitSummary], notes: &mut Vec<String>) -> Option<u8> {
    let cands: Vec<(u8, Accuracy)> = fits.iter().filter_map(|f| f.accuracy.map(|a| (f.order, a))).collect();
    let fitted: Vec<u8> = fits.iter().filter(|f| f.skipped.is_none()).map(|f| f.order).collect();
    if let Some(o) = cfg.surrogate.order {
        let s = select_order(&cands, SelectionRule::Fixed { order: o }).or(fitted.contains(&o).then_some(o));
        if s.is_none() {
            notes.push(format!("{response}: the requested order {o} could not be fitted"));
        }
        s
    } else {
        match cfg.surrogate.selection {
            OrderSelection::Paper => {
                match select_order(&cands, SelectionRule::Paper { thresholds: Thresholds::default() }) {
                    Some(o) => Some(o),
                    None => {
                        let o = smallest_rmse(&cands).or(fitted.last().copied());
                        if let Some(o) = o {
                            notes.push(format!(
                            "{response}: no order meets all Table 4 thresholds; order {o} (smallest validation RMSE) is used"
                        ));
                        }
                        o
                    }
                }
            }
            OrderSelection::Rmse => smallest_rmse(&cands).or(fitted.last().copied()),
        }
    }
}

/// Reliability, sensitivities, ranking and the Monte Carlo check of `surface` (the selected
/// surface, of order `order`, of the reliability response).
fn sensitivity_of(
    cfg: &StudyConfig,
    space: &DesignSpace,
    surface: &ResponseSurface,
    rel: &super::config::ReliabilitySpec,
    order: u8,
) -> Result<(SensitivitySummary, Vec<f64>), crate::doe::DoeError> {
    let dim = space.dim();
    let moments = input_moments(cfg, space);
    let exact = reliability(surface, space, rel.allowable, &moments, MomentMethod::Exact)?;
    let fosm = reliability(surface, space, rel.allowable, &moments, MomentMethod::Fosm)?;
    let chosen = match rel.method {
        MomentMethod::Exact => &exact,
        MomentMethod::Fosm => &fosm,
    };
    let by = cfg.export.ranking;
    let ranked = rank(space, chosen, by);
    // A ranking of sensitivities that are zero to double precision (f_allow far from the
    // response) is not exported (the warning says why).
    let exported: Vec<String> = if super::warnings::allowable_far(chosen.beta, chosen.rp) {
        Vec::new()
    } else {
        match (cfg.export.top, cfg.export.min_index) {
            (Some(n), _) => select(&ranked, Selection::Top(n)),
            (None, Some(x)) => select(&ranked, Selection::MinIndex(x)),
            (None, None) => ranked.clone(),
        }
        .into_iter()
        .map(|r| r.name)
        .collect()
    };
    // The draws' responses are kept for the reliability figure (the same seeded sample).
    let samples = if rel.monte_carlo > 0 {
        sampled_responses(surface, space, &moments, rel.monte_carlo, stream_seed(cfg.seed, MONTE_CARLO_STREAM))
    } else {
        Vec::new()
    };
    let mc = (rel.monte_carlo > 0).then(|| match samples.is_empty() {
        true => MonteCarlo { rp: f64::NAN, ci_low: f64::NAN, ci_high: f64::NAN, n: rel.monte_carlo },
        false => MonteCarlo::of_responses(&samples, rel.allowable),
    });
    let rows = (0..dim)
        .map(|j| SensitivityRow {
            parameter: space.parameters[j].name.clone(),
            kappa: chosen.kappa[j],
            sigma: chosen.sigma[j],
            epsilon: chosen.epsilon[j],
            epsilon_mean: chosen.epsilon_mean[j],
            epsilon_variance: chosen.epsilon_variance[j],
            rank: ranked.iter().find(|r| r.name == space.parameters[j].name).map(|r| r.rank).unwrap_or(0),
            kappa_fosm: fosm.kappa[j],
            sigma_fosm: fosm.sigma[j],
            epsilon_fosm: fosm.epsilon[j],
            kappa_exact: exact.kappa[j],
            sigma_exact: exact.sigma[j],
            epsilon_exact: exact.epsilon[j],
            input_mean: moments.mean[j],
            input_variance: moments.variance[j],
            kappa_scaled_sd: chosen.scaled.by_sd.kappa[j],
            sigma_scaled_sd: chosen.scaled.by_sd.sigma[j],
            epsilon_mean_scaled_sd: chosen.scaled.by_sd.mean[j],
            epsilon_variance_scaled_sd: chosen.scaled.by_sd.variance[j],
            epsilon_global_scaled_sd: chosen.scaled.by_sd.global[j],
            kappa_scaled_mean: chosen.scaled.by_mean.kappa[j],
            sigma_scaled_mean: chosen.scaled.by_mean.sigma[j],
            epsilon_mean_scaled_mean: chosen.scaled.by_mean.mean[j],
            epsilon_variance_scaled_mean: chosen.scaled.by_mean.variance[j],
            epsilon_global_scaled_mean: chosen.scaled.by_mean.global[j],
        })
        .collect();
    let summary = SensitivitySummary {
        response: rel.response.clone(),
        order,
        allowable: rel.allowable,
        method: rel.method.name().into(),
        ranking: cfg.export.ranking.name().into(),
        moments: rel.moments_name.clone(),
        exact: summary("exact", &exact),
        fosm: summary("fosm", &fosm),
        monte_carlo: mc,
        rows,
        ranked,
        exported,
    };
    Ok((summary, samples))
}
