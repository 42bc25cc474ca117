//! Reliability of a series system on response surfaces: the system survives when every
//! component does, `g_i(x) = f_i(x) - f_allow > 0` for all i (every tracked mode above
//! f_allow; issue #12). The paper's eq. (43) gives each component's R_i = Phi(beta_i); the
//! system's failure probability `P_f = P{min_i g_i(X) <= 0}` is estimated by Monte Carlo on
//! the surfaces and bracketed by the first-order (uni-modal) bounds
//! `max_i P_fi <= P_f <= min(1, sum_i P_fi)` (Ditlevsen's narrow bounds need the pairwise
//! probabilities, not computed here).
//!
//! The Monte Carlo draws its inputs exactly as [`super::reliability::monte_carlo`] does (same
//! seed, same order of draws), so with the same seed the system and a single surface's check
//! see the same input samples (common random numbers).

use serde::{Deserialize, Serialize};

use super::error::DoeError;
use super::reliability::InputMoments;
use super::space::DesignSpace;
use super::surrogate::ResponseSurface;

/// Monte Carlo estimate of a series system's failure probability on its component surfaces.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SeriesMonteCarlo {
    /// Samples.
    pub n: usize,
    /// Fraction of samples where some component fails (g_i <= 0).
    pub pf: f64,
    /// 95 % Wilson score interval of `pf`.
    pub pf_low: f64,
    /// Upper end of the interval.
    pub pf_high: f64,
    /// Each component's failure fraction on the same samples.
    pub component_pf: Vec<f64>,
}

/// The first-order bounds `(max_i p_i, min(1, sum_i p_i))` of a series system's failure
/// probability from its components' failure probabilities.
pub fn first_order_bounds(pf: &[f64]) -> (f64, f64) {
    let lo = pf.iter().copied().fold(0.0, f64::max);
    let hi = pf.iter().sum::<f64>().min(1.0);
    (lo, hi)
}

/// The 95 % Wilson score interval of a proportion p of n.
pub fn wilson(p: f64, n: usize) -> (f64, f64) {
    let z = 1.959_963_984_540_054_f64;
    let nf = n as f64;
    let den = 1.0 + z * z / nf;
    let centre = (p + z * z / (2.0 * nf)) / den;
    let half = z * (p * (1.0 - p) / nf + z * z / (4.0 * nf * nf)).sqrt() / den;
    ((centre - half).max(0.0), (centre + half).min(1.0))
}

/// Monte Carlo of the series system `min_i (f_i(X) - allowable) <= 0` over `surfaces` (all in
/// the coded variables of `space`), with `n` independent inputs of the space's distribution
/// families with the given physical moments, seeded by `seed` (sequential, deterministic).
pub fn series_monte_carlo(
    surfaces: &[&ResponseSurface],
    space: &DesignSpace,
    allowable: f64,
    moments: &InputMoments,
    n: usize,
    seed: u64,
) -> Result<SeriesMonteCarlo, DoeError> {
    use rand::SeedableRng;
    let d = space.dim();
    for s in surfaces {
        if s.basis.dim() != d {
            return Err(DoeError::LengthMismatch { what: "surface variables", expected: d, found: s.basis.dim() });
        }
    }
    if moments.mean.len() != d || moments.variance.len() != d {
        return Err(DoeError::LengthMismatch { what: "input moments", expected: d, found: moments.mean.len() });
    }
    let draw = super::reliability::CodedDraw::new(space, moments);
    let mut rng = super::sampling::DoeRng::seed_from_u64(seed);
    let mut x = vec![0.0; d];
    let mut rows: Vec<Vec<f64>> = surfaces.iter().map(|s| vec![0.0; s.basis.n_terms()]).collect();
    let mut fails = vec![0usize; surfaces.len()];
    let mut system = 0usize;
    for _ in 0..n {
        draw.draw(&mut rng, &mut x);
        let mut any = false;
        for (k, s) in surfaces.iter().enumerate() {
            s.basis.eval(&x, &mut rows[k]);
            let f: f64 = rows[k].iter().zip(&s.coefficients).map(|(a, b)| a * b).sum();
            if f - allowable <= 0.0 {
                fails[k] += 1;
                any = true;
            }
        }
        system += any as usize;
    }
    let nf = n.max(1) as f64;
    let pf = system as f64 / nf;
    let (pf_low, pf_high) = wilson(pf, n.max(1));
    Ok(SeriesMonteCarlo { n, pf, pf_low, pf_high, component_pf: fails.iter().map(|&k| k as f64 / nf).collect() })
}
