//! The plan of a study before it runs: everything validated (study file, design, model), the
//! design's sets and sizes, the orders and their numbers of terms, the parameters with their
//! distributions, the model and its settings, and the time the evaluation should take, from a
//! few timed evaluations of design points. Nothing is written: the caller prints the plan.

use std::path::PathBuf;
use std::time::Instant;

use crate::doe::Distribution;
use crate::models::{BuildContext, ModelInput};

use super::config::{n_terms, SetSpec, StudyConfig};
use super::design::StudyDesign;
use super::error::StudyError;
use super::evaluate::evaluate_point;
use super::results::build_model;

/// One varied parameter of the plan.
#[derive(Debug, Clone, PartialEq)]
pub struct PlanParameter {
    /// Name.
    pub name: String,
    /// Unit.
    pub unit: String,
    /// Nominal value.
    pub nominal: f64,
    /// Distribution (physical units).
    pub distribution: Distribution,
}

/// One response-surface order of the plan.
#[derive(Debug, Clone, PartialEq)]
pub struct PlanOrder {
    /// Order (1 to 4).
    pub order: u8,
    /// Terms of its response surface.
    pub terms: usize,
    /// Training points.
    pub train: usize,
    /// Validation points.
    pub validation: usize,
}

/// The timed evaluations of a plan.
#[derive(Debug, Clone, PartialEq)]
pub struct PlanTiming {
    /// Evaluations timed (design points spread over the design).
    pub evaluations: usize,
    /// Of those, failed (with the first message).
    pub failed: usize,
    /// The first failure's message.
    pub first_error: Option<String>,
    /// Mean wall time of one evaluation, s.
    pub seconds_per_evaluation: f64,
    /// Threads the estimate assumes.
    pub threads: usize,
    /// Estimated wall time of the whole evaluation, s: points x mean time / min(threads, points).
    pub estimated_seconds: f64,
}

/// What a study will do.
#[derive(Debug, Clone, PartialEq)]
pub struct Plan {
    /// Study name.
    pub study: String,
    /// The study file.
    pub study_file: PathBuf,
    /// Master seed.
    pub seed: u64,
    /// The model kind.
    pub model_kind: String,
    /// The model's settings, (name, value), as the kind describes them.
    pub model_settings: Vec<(String, String)>,
    /// Files the model reads, with their SHA-256.
    pub model_inputs: Vec<ModelInput>,
    /// Response names.
    pub responses: Vec<String>,
    /// Varied parameters, in design order.
    pub parameters: Vec<PlanParameter>,
    /// Sampler (with its iterations).
    pub sampler: String,
    /// The orders.
    pub orders: Vec<PlanOrder>,
    /// The design sets, in design order.
    pub sets: Vec<SetSpec>,
    /// Total design points.
    pub n_points: usize,
    /// Order selection rule, and the forced order if any.
    pub selection: String,
    /// The reliability analysis: (response, allowable, moments), if any.
    pub reliability: Option<(String, f64, String)>,
    /// The timed evaluations (None when none were asked for).
    pub timing: Option<PlanTiming>,
}

/// The plan of `cfg`: the design is drawn and the model built (so that anything wrong stops here),
/// and `timed` design points, spread over the design, are evaluated one after the other to
/// estimate the evaluation's wall time on `threads` threads. The model is built without a
/// results directory; nothing is written.
pub fn plan(cfg: &StudyConfig, threads: usize, timed: usize) -> Result<Plan, StudyError> {
    let design =
        StudyDesign::build(cfg).map_err(|e| StudyError::Design { study: cfg.path.clone(), message: e.to_string() })?;
    let model = build_model(cfg, &BuildContext { results_dir: None })?;
    let n = design.len();
    let timing = if timed == 0 || n == 0 {
        None
    } else {
        let k = timed.min(n);
        let (mut failed, mut first_error) = (0, None);
        let t = Instant::now();
        for j in 0..k {
            let i = j * n / k;
            let (_, x) = design.point(i).expect("index in the design");
            if let Err(e) = evaluate_point(model.as_ref(), i, &x) {
                failed += 1;
                first_error.get_or_insert(e.to_string());
            }
        }
        let per = t.elapsed().as_secs_f64() / k as f64;
        let threads = threads.max(1);
        Some(PlanTiming {
            evaluations: k,
            failed,
            first_error,
            seconds_per_evaluation: per,
            threads,
            estimated_seconds: per * n as f64 / threads.min(n) as f64,
        })
    };
    let orders = cfg
        .surrogate
        .orders
        .iter()
        .map(|&o| {
            let size = |training: bool| {
                cfg.design.sets.iter().filter(|s| s.order == o && s.training == training).map(|s| s.size).sum()
            };
            PlanOrder { order: o, terms: n_terms(o, cfg.dim()), train: size(true), validation: size(false) }
        })
        .collect();
    Ok(Plan {
        study: cfg.name.clone(),
        study_file: cfg.path.clone(),
        seed: cfg.seed,
        model_kind: cfg.model.kind().to_string(),
        model_settings: cfg.model.describe(),
        model_inputs: cfg.model.inputs(),
        responses: cfg.responses.clone(),
        parameters: cfg
            .parameters
            .iter()
            .map(|p| PlanParameter {
                name: p.name.clone(),
                unit: p.unit.clone(),
                nominal: p.nominal,
                distribution: p.distribution,
            })
            .collect(),
        sampler: format!("{:?} ({} iterations)", cfg.design.sampler, cfg.design.iterations),
        orders,
        sets: cfg.design.sets.clone(),
        n_points: n,
        selection: match cfg.surrogate.order {
            Some(o) => format!("{:?}, order {o} forced", cfg.surrogate.selection),
            None => format!("{:?}", cfg.surrogate.selection),
        },
        reliability: cfg.reliability.as_ref().map(|r| (r.response.clone(), r.allowable, r.moments_name.clone())),
        timing,
    })
}
