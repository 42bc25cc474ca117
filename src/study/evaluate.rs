//! Parallel evaluation of design points, streamed to a record sink (the records file) as they
//! finish.
//!
//! One level of parallelism: rayon over design points in a pool of `threads` threads; the
//! model runs sequentially inside each call. Each finished sample is appended to the records
//! file at once (nothing accumulates in memory); the results do not depend on the thread count,
//! since every sample depends only on its design point and the tables are built in design order
//! from the records.

use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::time::Instant;

use rayon::prelude::*;

use crate::io::progress::Progress;
use crate::models::{EvalError, Model};

use super::design::StudyDesign;
use super::records::{Record, RecordSink, Status};

/// Failure of the evaluation stage as a whole (single samples failing are recorded, not errors).
#[derive(Debug, thiserror::Error)]
pub enum EvaluateError {
    /// The thread pool could not be built.
    #[error("cannot start {threads} threads: {message}")]
    Threads {
        /// Threads asked for.
        threads: usize,
        /// Why.
        message: String,
    },
    /// Writing the records file failed.
    #[error("cannot write {path}: {source}")]
    Write {
        /// The records file.
        path: String,
        /// The I/O error.
        source: std::io::Error,
    },
    /// A global index outside the design.
    #[error("design point {0} does not exist")]
    BadIndex(usize),
    /// Stopped by the caller's flag.
    #[error("interrupted after {done} samples")]
    Interrupted {
        /// Samples recorded before the stop.
        done: usize,
    },
}

/// What the evaluation stage did.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EvalSummary {
    /// Samples evaluated now.
    pub evaluated: usize,
    /// Of those, failed.
    pub failed: usize,
    /// Wall time, s.
    pub seconds: f64,
}

/// Evaluate design point `index` at `x`, turning a panic of the model into a failed sample.
pub fn evaluate_point(model: &dyn Model, index: usize, x: &[f64]) -> Result<Vec<f64>, EvalError> {
    evaluate_point_recorded(model, index, x).map(|e| e.y)
}

/// [`evaluate_point`] with what the model records beside the responses (a tracked model's
/// assignment, [`Model::evaluate_recorded`]).
pub fn evaluate_point_recorded(
    model: &dyn Model,
    index: usize,
    x: &[f64],
) -> Result<crate::models::Evaluated, EvalError> {
    match std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| model.evaluate_recorded(index, x))) {
        Ok(r) => r,
        Err(p) => {
            let msg = p
                .downcast_ref::<&str>()
                .map(|s| s.to_string())
                .or_else(|| p.downcast_ref::<String>().cloned())
                .unwrap_or_else(|| "unknown panic".into());
            Err(EvalError::Model(format!("model panicked: {msg}")))
        }
    }
}

/// Evaluate the design points i with `todo(i)` (global indices, in ascending order as the
/// threads take them) with `threads` threads, appending each record to `sink` as it finishes
/// (the records file, memory, ...). `stop` ends the loop early (samples in flight finish).
/// What is to be done is a predicate, not a list, so that it costs no memory per point.
pub fn evaluate(
    design: &StudyDesign,
    model: &dyn Model,
    todo: &(dyn Fn(usize) -> bool + Sync),
    sink: &dyn RecordSink,
    threads: usize,
    progress: &dyn Progress,
    stop: &AtomicBool,
) -> Result<EvalSummary, EvaluateError> {
    let t0 = Instant::now();
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads.max(1))
        .build()
        .map_err(|e| EvaluateError::Threads { threads, message: e.to_string() })?;
    let failed = AtomicUsize::new(0);
    let done = AtomicUsize::new(0);
    let evaluate_one =
        |i: usize, x: Vec<f64>| evaluate_one_point(design, model, sink, progress, stop, &failed, &done, i, x);
    let res: Result<(), EvaluateError> = pool.install(|| {
        // Points are taken by blocks of up to EVAL_BLOCK (one read of a spilled design per
        // block), small enough that every thread gets at least 64 blocks.
        let n = design.len();
        let block = (n / (threads.max(1) * 64)).clamp(1, EVAL_BLOCK);
        let dim = design.space.dim();
        (0..n.div_ceil(block)).into_par_iter().with_max_len(1).try_for_each(|b| {
            let range = b * block..((b + 1) * block).min(n);
            if !range.clone().any(todo) {
                return Ok(());
            }
            let mut xs = vec![0.0; range.len() * dim];
            design.read_points(range.start, &mut xs);
            for i in range.clone().filter(|&i| todo(i)) {
                let x = xs[(i - range.start) * dim..(i - range.start + 1) * dim].to_vec();
                evaluate_one(i, x)?;
            }
            Ok(())
        })
    });
    res?;
    Ok(EvalSummary {
        evaluated: done.load(Ordering::Relaxed),
        failed: failed.load(Ordering::Relaxed),
        seconds: t0.elapsed().as_secs_f64(),
    })
}

/// Points per block at most of [`evaluate`]'s parallel loop.
const EVAL_BLOCK: usize = 16;

/// [`evaluate`]'s loop body for point `i` at `x`.
#[allow(clippy::too_many_arguments)]
fn evaluate_one_point(
    design: &StudyDesign,
    model: &dyn Model,
    sink: &dyn RecordSink,
    progress: &dyn Progress,
    stop: &AtomicBool,
    failed: &AtomicUsize,
    done: &AtomicUsize,
    i: usize,
    x: Vec<f64>,
) -> Result<(), EvaluateError> {
    if stop.load(Ordering::Relaxed) {
        return Err(EvaluateError::Interrupted { done: done.load(Ordering::Relaxed) });
    }
    let set = design.set_of(i).ok_or(EvaluateError::BadIndex(i))?;
    let result = evaluate_point_recorded(model, i, &x);
    if result.is_err() && stop.load(Ordering::Relaxed) {
        // A sample that fails while the run is being stopped (an external command
        // killed by the interruption) is not recorded: a resume evaluates it again.
        return Err(EvaluateError::Interrupted { done: done.load(Ordering::Relaxed) });
    }
    let rec = match result {
        Ok(e) => Record {
            index: i,
            set: set.spec.name.clone(),
            x,
            status: Status::Ok,
            y: e.y,
            error: None,
            tracking: e.tracking,
        },
        Err(e) => {
            failed.fetch_add(1, Ordering::Relaxed);
            Record {
                index: i,
                set: set.spec.name.clone(),
                x,
                status: Status::Failed,
                y: vec![],
                error: Some(e.to_string()),
                tracking: None,
            }
        }
    };
    sink.put(&rec).map_err(|e| EvaluateError::Write { path: sink.name(), source: e })?;
    done.fetch_add(1, Ordering::Relaxed);
    progress.advance(1);
    Ok(())
}
