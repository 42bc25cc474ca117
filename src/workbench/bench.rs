//! Throughput of full model evaluations (`paquad bench`): N evaluations of the PaQuad PM
//! (design applied, inverse kinematics, assembly, constraint elimination, lowest modes: the
//! same [`crate::mechanism::evaluate_with`] call the study engine makes) at random parameter
//! sets, each of the 20 Table 3 parameters drawn uniformly in `[p (1 - spread), p (1 + spread)]`
//! around the mechanism's value with a seeded RNG (the sets depend on the seed only, not on the
//! thread count). Timing only: this module computes nothing that a test could check but the
//! report's shape and the evaluations' success.

use std::time::Instant;

use rand::{RngExt, SeedableRng};
use rayon::prelude::*;

use crate::io::progress::Progress;
use crate::mechanism::params::TABLE3;
use crate::mechanism::{evaluate_with_start, warm_start, EvalOptions, Mechanism, Pose};
use crate::modal::Method;

/// Why the benchmark could not run.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum BenchError {
    /// A field of the [`BenchSpec`] is out of range.
    #[error("{field} {message}")]
    Field {
        /// The field (`evaluations`, `modes`, `spread`).
        field: &'static str,
        /// What is wrong.
        message: String,
    },
    /// The rayon pool could not be built.
    #[error("cannot build a pool of {threads} threads: {message}")]
    Threads {
        /// Threads asked for.
        threads: usize,
        /// Why.
        message: String,
    },
}

/// What to time.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BenchSpec {
    /// Number of evaluations.
    pub evaluations: usize,
    /// Threads of the rayon pool (each evaluation sequential inside).
    pub threads: usize,
    /// RNG seed of the parameter sets.
    pub seed: u64,
    /// Relative half-width of the uniform parameter distribution (0.1 = +-10 %).
    pub spread: f64,
    /// Pose of every evaluation.
    pub pose: Pose,
    /// Modes per evaluation.
    pub n_modes: usize,
    /// Also compute the mode shapes (eigenvectors).
    pub want_shapes: bool,
}

/// The measured throughput.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct BenchReport {
    /// Evaluations run.
    pub evaluations: usize,
    /// Of which failed (an error value, e.g. an unreachable pose for that design).
    pub failed: usize,
    /// Threads of the pool.
    pub threads: usize,
    /// Wall time of all evaluations, s.
    pub wall_seconds: f64,
    /// Mean time of one evaluation as measured around each call on its thread, s (the cost on
    /// one core; with one thread equal to `wall_seconds / evaluations` up to overhead).
    pub seconds_per_evaluation: f64,
    /// Median of the per-call times, s.
    pub median_seconds_per_evaluation: f64,
    /// Throughput: `evaluations / wall_seconds`.
    pub evaluations_per_second: f64,
    /// Free DoFs of the reduced model (of the first evaluation).
    pub n_free_dofs: usize,
    /// Modes per evaluation.
    pub n_modes: usize,
    /// Seed of the parameter sets.
    pub seed: u64,
    /// Relative spread of the parameter sets.
    pub spread: f64,
    /// Mean f1 over the successful evaluations, Hz (a sanity figure).
    pub mean_f1_hz: f64,
    /// Mean number of Lanczos steps of the successful evaluations.
    pub mean_lanczos_steps: f64,
}

/// The `n` random design sets (Table 3 order) for `seed`: parameter `j` of set `i` is
/// `p_j (1 + spread u)`, `u ~ U(-1, 1)`, drawn in a fixed order from one seeded RNG.
pub fn random_designs(mech: &Mechanism, n: usize, seed: u64, spread: f64) -> Vec<[f64; 20]> {
    let nominal = mech.design.to_array();
    let mut rng = rand::rngs::Xoshiro256PlusPlus::seed_from_u64(seed);
    (0..n).map(|_| std::array::from_fn(|j| nominal[j] * (1.0 + spread * rng.random_range(-1.0..1.0)))).collect()
}

/// Time `spec.evaluations` evaluations of `mech`, reporting each to `progress`.
pub fn run_bench(mech: &Mechanism, spec: &BenchSpec, progress: &dyn Progress) -> Result<BenchReport, BenchError> {
    if spec.evaluations == 0 {
        return Err(BenchError::Field { field: "evaluations", message: "must be at least 1".into() });
    }
    if spec.n_modes == 0 {
        return Err(BenchError::Field { field: "modes", message: "must be at least 1".into() });
    }
    if !(spec.spread.is_finite() && (0.0..1.0).contains(&spec.spread)) {
        return Err(BenchError::Field { field: "spread", message: format!("{} must be in [0, 1)", spec.spread) });
    }
    let designs = random_designs(mech, spec.evaluations, spec.seed, spec.spread);
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(spec.threads.max(1))
        .build()
        .map_err(|e| BenchError::Threads { threads: spec.threads, message: e.to_string() })?;
    let opts = EvalOptions { n_modes: spec.n_modes, want_shapes: spec.want_shapes, method: Method::Auto };
    let warm = warm_start(mech, spec.pose, spec.n_modes).ok(); // per study, as the study engine

    progress.start("bench", spec.evaluations as u64, 0);
    let t0 = Instant::now();
    let results: Vec<(f64, Option<(f64, usize, usize)>)> = pool.install(|| {
        designs
            .par_iter()
            .with_max_len(1)
            .map(|d| {
                let overrides: Vec<(&str, f64)> = TABLE3.iter().zip(d).map(|(p, &v)| (p.name, v)).collect();
                let t = Instant::now();
                let r = evaluate_with_start(mech, &overrides, spec.pose, opts, warm.as_ref());
                let dt = t.elapsed().as_secs_f64();
                progress.advance(1);
                (dt, r.ok().map(|ev| (ev.frequencies_hz[0], ev.n_free_dofs, crate::modal::last_lanczos_steps())))
            })
            .collect()
    });
    let wall = t0.elapsed().as_secs_f64();
    progress.finish();
    let mut times: Vec<f64> = results.iter().map(|r| r.0).collect();
    times.sort_by(f64::total_cmp);
    let n = spec.evaluations;
    let median = if n % 2 == 1 { times[n / 2] } else { 0.5 * (times[n / 2 - 1] + times[n / 2]) };
    let ok: Vec<(f64, usize, usize)> = results.iter().filter_map(|r| r.1).collect();
    Ok(BenchReport {
        evaluations: n,
        failed: n - ok.len(),
        threads: spec.threads.max(1),
        wall_seconds: wall,
        seconds_per_evaluation: times.iter().sum::<f64>() / n as f64,
        median_seconds_per_evaluation: median,
        evaluations_per_second: n as f64 / wall,
        n_free_dofs: ok.first().map_or(0, |o| o.1),
        n_modes: spec.n_modes,
        seed: spec.seed,
        spread: spec.spread,
        mean_f1_hz: if ok.is_empty() { f64::NAN } else { ok.iter().map(|o| o.0).sum::<f64>() / ok.len() as f64 },
        mean_lanczos_steps: if ok.is_empty() {
            f64::NAN
        } else {
            ok.iter().map(|o| o.2 as f64).sum::<f64>() / ok.len() as f64
        },
    })
}
