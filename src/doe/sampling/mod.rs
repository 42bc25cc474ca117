//! Latin hypercube designs in the unit hypercube (0, 1)^d.
//!
//! * [`lhs`]: plain LHS: in each dimension, the n strata [k/n, (k+1)/n) are each hit exactly once
//!   (a random permutation of the strata, a uniform position inside each stratum);
//! * [`maximin`]: LHS optimized for the minimum pairwise distance (Morris-Mitchell phi_p by
//!   simulated annealing over within-column swaps);
//! * [`correlation`]: LHS with reduced pairwise column correlation (swaps that lower the sum of
//!   squared Pearson correlations).
//!
//! Swaps exchange values within one column, so the optimized designs keep the LHS property.
//! The RNG is `rand::rngs::Xoshiro256PlusPlus` seeded by `SeedableRng::seed_from_u64`
//! (a fixed, documented algorithm: results depend only on the seed). Designs are generated
//! sequentially, so they do not depend on the thread count.

pub mod correlation;
pub mod lhs;
pub mod maximin;

use serde::{Deserialize, Serialize};

use super::error::DoeError;

/// The RNG used by the samplers.
pub type DoeRng = rand::rngs::Xoshiro256PlusPlus;

/// A swap proposal of the LHS optimizers (maximin, correlation): a column k and two distinct
/// rows a != b, uniformly. Exchanging two entries of one column keeps the Latin hypercube.
pub(crate) fn random_swap<R: rand::Rng>(rng: &mut R, n: usize, d: usize) -> (usize, usize, usize) {
    use rand::RngExt;
    let k = rng.random_range(0..d);
    let a = rng.random_range(0..n);
    let mut b = rng.random_range(0..n - 1);
    if b >= a {
        b += 1;
    }
    (k, a, b)
}

/// A design: n points in the unit hypercube, plus the optimization criterion if any.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Design {
    /// n rows of d coordinates, each in (0, 1).
    pub points: Vec<Vec<f64>>,
    /// The criterion the optimized samplers report (None for plain LHS).
    pub criterion: Option<Criterion>,
}

/// A design criterion before and after optimization.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Criterion {
    /// What is measured (e.g. `min_distance`, `max_abs_correlation`).
    pub name: String,
    /// Value for the returned design.
    pub value: f64,
    /// Value for the initial (plain LHS) design.
    pub initial: f64,
}

/// Which sampler to use.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Sampler {
    /// Plain Latin hypercube.
    Lhs,
    /// Maximin-optimized LHS; `iterations` swap proposals.
    MaximinLhs {
        /// Number of swap proposals of the annealing.
        iterations: usize,
    },
    /// Correlation-reduced LHS; `iterations` swap proposals.
    CorrelationReducedLhs {
        /// Number of swap proposals.
        iterations: usize,
    },
}

/// A sampler as a study file names it (`"lhs"`, `"maximin"`, `"correlation"`); with a number of
/// optimization iterations it becomes a [`Sampler`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum SamplerKind {
    /// Plain Latin hypercube.
    Lhs,
    /// Maximin-optimized LHS.
    Maximin,
    /// Correlation-reduced LHS.
    Correlation,
}

impl SamplerKind {
    /// The sampler with `iterations` optimization steps (ignored by plain LHS).
    pub fn with_iterations(self, iterations: usize) -> Sampler {
        match self {
            SamplerKind::Lhs => Sampler::Lhs,
            SamplerKind::Maximin => Sampler::MaximinLhs { iterations },
            SamplerKind::Correlation => Sampler::CorrelationReducedLhs { iterations },
        }
    }
}

/// Draws a design of `n` points in `dim` dimensions with the given sampler and seed.
/// The same (sampler, n, dim, seed) always gives the same design.
pub fn sample(sampler: &Sampler, n: usize, dim: usize, seed: u64) -> Result<Design, DoeError> {
    if n == 0 || dim == 0 {
        return Err(DoeError::InvalidDesignSize { points: n, dim });
    }
    use rand::SeedableRng;
    let mut rng = DoeRng::seed_from_u64(seed);
    let points = lhs::lhs(n, dim, &mut rng);
    Ok(match *sampler {
        Sampler::Lhs => Design { points, criterion: None },
        Sampler::MaximinLhs { iterations } => maximin::optimize(points, iterations, &mut rng),
        Sampler::CorrelationReducedLhs { iterations } => correlation::optimize(points, iterations, &mut rng),
    })
}

/// [`sample`] with the points laid end to end (`n * dim` values, row `i` at
/// `i * dim..(i + 1) * dim`): the same design, bit for bit. Plain LHS is drawn flat
/// ([`lhs::lhs_flat`]) so that a large design never exists as one allocation per point; the
/// optimizers work on rows and are flattened after.
pub fn sample_flat(
    sampler: &Sampler,
    n: usize,
    dim: usize,
    seed: u64,
) -> Result<(Vec<f64>, Option<Criterion>), DoeError> {
    if n == 0 || dim == 0 {
        return Err(DoeError::InvalidDesignSize { points: n, dim });
    }
    use rand::SeedableRng;
    match sampler {
        Sampler::Lhs => {
            let mut rng = DoeRng::seed_from_u64(seed);
            Ok((lhs::lhs_flat(n, dim, &mut rng), None))
        }
        _ => {
            let d = sample(sampler, n, dim, seed)?;
            Ok((d.points.concat(), d.criterion))
        }
    }
}

/// SplitMix64 finalizer (Steele, Lea, Flood 2014): a bijective 64-bit mixer.
/// [`sample`] one dimension at a time: `column(j, values)` receives the n values of dimension
/// j in turn, j = 0..dim (the same design, bit for bit). Plain LHS is drawn column by column
/// ([`lhs::lhs_columns`]: one permutation and one column held, 12 bytes per point, whatever
/// the dimension), so that a study can put a design of any size straight into its store; the
/// optimizers need the whole design and hand its columns over after.
pub fn sample_columns(
    sampler: &Sampler,
    n: usize,
    dim: usize,
    seed: u64,
    mut column: impl FnMut(usize, &[f64]),
) -> Result<Option<Criterion>, DoeError> {
    if n == 0 || dim == 0 {
        return Err(DoeError::InvalidDesignSize { points: n, dim });
    }
    use rand::SeedableRng;
    match sampler {
        Sampler::Lhs => {
            let mut rng = DoeRng::seed_from_u64(seed);
            lhs::lhs_columns(n, dim, &mut rng, column);
            Ok(None)
        }
        _ => {
            let d = sample(sampler, n, dim, seed)?;
            let mut values = vec![0.0; n];
            for j in 0..dim {
                for (v, p) in values.iter_mut().zip(&d.points) {
                    *v = p[j];
                }
                column(j, &values);
            }
            Ok(d.criterion)
        }
    }
}

fn splitmix64(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// Seed of stream `stream` derived from a study seed: SplitMix64(seed XOR SplitMix64(stream)).
/// Different streams (e.g. the training set of each order, the validation set) give unrelated
/// seeds, hence independent designs.
pub fn stream_seed(seed: u64, stream: u64) -> u64 {
    splitmix64(seed ^ splitmix64(stream.wrapping_add(0x5851_F42D_4C95_7F2D)))
}

/// True if every column of `points` hits each of the n strata [k/n, (k+1)/n) exactly once.
pub fn is_latin_hypercube(points: &[Vec<f64>]) -> bool {
    let n = points.len();
    if n == 0 {
        return true;
    }
    let d = points[0].len();
    (0..d).all(|j| {
        let mut hit = vec![false; n];
        points.iter().all(|p| {
            let v = p[j];
            if !(v > 0.0 && v < 1.0) {
                return false;
            }
            let k = ((v * n as f64).floor() as usize).min(n - 1);
            !std::mem::replace(&mut hit[k], true)
        })
    })
}
