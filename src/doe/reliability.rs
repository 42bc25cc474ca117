//! Performance reliability and its sensitivities (paper eqs. (43)-(46)).
//!
//! Limit state g(x) = f(x) - f_allow with f the response surface; reliability
//! R_p = P{g > 0} = Phi(beta) with beta = mu_g / sigma_g (eq. (43), normal approximation of g).
//! Sensitivities: kappa_j = dR_p/dmu_j = phi(beta) dbeta/dmu_j (eq. (44)) and
//! sigma_j = dR_p/d(sigma_j^2) = phi(beta) dbeta/d(sigma_j^2) (eq. (45)), with
//! dbeta/dtheta = (dmu_g/dtheta) / sigma_g - mu_g / (2 sigma_g^3) d(sigma_g^2)/dtheta.
//!
//! Two ways to get mu_g, sigma_g and their derivatives:
//! * [`MomentMethod::Fosm`], the paper's eqs. (44)-(45): mu_g = g(mu),
//!   sigma_g^2 = sum_j (dg/dx_j)^2 sigma_j^2 (gradient at the mean), dbeta/dmu_j = (dg/dx_j) / sigma_g
//!   (eq. (44), the dependence of the gradient on mu ignored, as printed) and
//!   dbeta/d(sigma_j^2) = -mu_g / (2 sigma_g^3) (dg/dx_j)^2 (eq. (45)).
//! * [`MomentMethod::Exact`]: the exact mean and variance of the polynomial surrogate under
//!   independent inputs of the space's distribution families with the given means and variances
//!   (uniform: mean +- sqrt(3 variance)), from the raw moments of each input up to order 8, and
//!   their exact analytic derivatives (PAPER-NOTES item 4: the mean of a quadratic shifts with
//!   the variances, which gives the variance sensitivities either sign).
//!
//! Raw moments: with X = m + sqrt(v) Z, Z standardized and symmetric,
//! E[X^k] = sum_i C(k, 2i) m^(k-2i) v^i E[Z^(2i)], so dE[X^k]/dm = k E[X^(k-1)] and
//! dE[X^k]/dv = sum_{i>=1} i C(k, 2i) m^(k-2i) v^(i-1) E[Z^(2i)] (exact, valid at v = 0).
//! E[p] and E[p^2] are sums of products with exactly one factor per variable, so their
//! derivatives with respect to the moments of variable j replace that factor by its derivative.

use rand::RngExt;
use serde::{Deserialize, Serialize};
use statrs::distribution::{Continuous, ContinuousCDF, Normal};

use super::error::DoeError;
use super::space::{DesignSpace, Distribution};
use super::surrogate::ResponseSurface;

/// Means and variances of the inputs, in physical units (unit and unit^2).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct InputMoments {
    /// Mean of each parameter (physical unit).
    pub mean: Vec<f64>,
    /// Variance of each parameter (physical unit squared), >= 0.
    pub variance: Vec<f64>,
}

/// How mu_g and sigma_g are computed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum MomentMethod {
    /// First-order second-moment, eqs. (44)-(45) as printed.
    Fosm,
    /// Exact polynomial moments under the input distributions.
    Exact,
}

impl MomentMethod {
    /// The name a study file and the result tables use.
    pub fn name(self) -> &'static str {
        match self {
            MomentMethod::Fosm => "fosm",
            MomentMethod::Exact => "exact",
        }
    }
}

/// Reliability index, reliability and sensitivities (eqs. (43)-(46)); derivatives with respect to
/// the physical means and variances.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Reliability {
    /// Mean of g = f - f_allow (response unit).
    pub mu_g: f64,
    /// Standard deviation of g (response unit).
    pub sigma_g: f64,
    /// Reliability index beta = mu_g / sigma_g.
    pub beta: f64,
    /// Reliability R_p = Phi(beta), eq. (43).
    pub rp: f64,
    /// kappa_j = dR_p/dmu_j (per physical unit), eq. (44).
    pub kappa: Vec<f64>,
    /// sigma_j = dR_p/d(sigma_j^2) (per physical unit squared), eq. (45).
    pub sigma: Vec<f64>,
    /// dbeta/dmu_j.
    pub dbeta_dmu: Vec<f64>,
    /// dbeta/dsigma_j, with respect to the standard deviation sigma_j (= 2 sigma_j dbeta/d(sigma_j^2)).
    pub dbeta_dsigma: Vec<f64>,
    /// dbeta/d(sigma_j^2), with respect to the variance.
    pub dbeta_dvar: Vec<f64>,
    /// Global index of eq. (46) as printed: sqrt((kappa_j / max|kappa|)^2 + (sigma_j / max|sigma|)^2).
    pub epsilon: Vec<f64>,
    /// Mean-only index |kappa_j| / max|kappa| (equals the paper's Table 5 epsilon column).
    pub epsilon_mean: Vec<f64>,
    /// Variance-only index |sigma_j| / max|sigma|.
    pub epsilon_variance: Vec<f64>,
    /// Which moment method produced these numbers.
    pub method: MomentMethod,
    /// The unit-free sensitivities: kappa and sigma scaled by each parameter's standard
    /// deviation and by its mean ([`super::scaled`]).
    #[serde(default)]
    pub scaled: super::scaled::ScaledSensitivities,
}

fn check(surface: &ResponseSurface, space: &DesignSpace, moments: &InputMoments) -> Result<(), DoeError> {
    let d = space.dim();
    if surface.basis.dim() != d {
        return Err(DoeError::LengthMismatch { what: "surface variables", expected: d, found: surface.basis.dim() });
    }
    if moments.mean.len() != d {
        return Err(DoeError::LengthMismatch { what: "input means", expected: d, found: moments.mean.len() });
    }
    if moments.variance.len() != d {
        return Err(DoeError::LengthMismatch { what: "input variances", expected: d, found: moments.variance.len() });
    }
    for j in 0..d {
        let (m, v) = (moments.mean[j], moments.variance[j]);
        if !m.is_finite() || !v.is_finite() || v < 0.0 {
            return Err(DoeError::InvalidMoments { index: j, mean: m, variance: v });
        }
    }
    Ok(())
}

fn binom(n: usize, k: usize) -> f64 {
    let mut r = 1.0;
    for i in 0..k {
        r = r * (n - i) as f64 / (i + 1) as f64;
    }
    r
}

/// Raw moments E[X^k], k = 0..=8, and their derivatives in m and v, for X = m + sqrt(v) Z.
fn raw_moments(m: f64, v: f64, z: &[f64; 5]) -> ([f64; 9], [f64; 9], [f64; 9]) {
    let mut mk = [0.0; 9];
    let mut dm = [0.0; 9];
    let mut dv = [0.0; 9];
    for k in 0..=8usize {
        let mut s = 0.0;
        let mut sv = 0.0;
        for i in 0..=k / 2 {
            let c = binom(k, 2 * i) * m.powi((k - 2 * i) as i32) * z[i];
            s += c * v.powi(i as i32);
            if i >= 1 {
                sv += i as f64 * c * v.powi(i as i32 - 1);
            }
        }
        mk[k] = s;
        dv[k] = sv;
    }
    for k in 1..=8 {
        dm[k] = k as f64 * mk[k - 1];
    }
    (mk, dm, dv)
}

/// Exact mean and variance of the surrogate and their derivatives (all in coded variables).
struct ExactMoments {
    mean: f64,
    var: f64,
    dmean_dm: Vec<f64>,
    dmean_dv: Vec<f64>,
    dvar_dm: Vec<f64>,
    dvar_dv: Vec<f64>,
}

fn exact_coded(surface: &ResponseSurface, fam: &[Distribution], mc: &[f64], vc: &[f64]) -> ExactMoments {
    let d = mc.len();
    let tables: Vec<_> = (0..d).map(|j| raw_moments(mc[j], vc[j], &fam[j].standardized_even_moments())).collect();
    let terms = surface.basis.exponents();
    let mut coef = surface.coefficients.clone();
    // Shift by f(mean) to limit cancellation in E[p^2] - E[p]^2 (the variance is shift-invariant).
    let shift = surface.predict(mc);
    coef[0] -= shift;

    // First moment.
    let mut e1 = 0.0;
    let mut de1_dm = vec![0.0; d];
    let mut de1_dv = vec![0.0; d];
    for (t, &c) in terms.iter().zip(&coef) {
        let prod: f64 = t.iter().map(|&(j, e)| tables[j].0[e as usize]).product();
        e1 += c * prod;
        for (pos, &(j, e)) in t.iter().enumerate() {
            let others: f64 =
                t.iter().enumerate().filter(|(q, _)| *q != pos).map(|(_, &(i, ei))| tables[i].0[ei as usize]).product();
            de1_dm[j] += c * others * tables[j].1[e as usize];
            de1_dv[j] += c * others * tables[j].2[e as usize];
        }
    }
    // Second moment: sum over ordered pairs (k, l), using symmetry (k < l counted twice).
    let mut e2 = 0.0;
    let mut de2_dm = vec![0.0; d];
    let mut de2_dv = vec![0.0; d];
    let mut merged: Vec<(usize, usize)> = Vec::with_capacity(8);
    for k in 0..terms.len() {
        for l in k..terms.len() {
            let w = if k == l { 1.0 } else { 2.0 } * coef[k] * coef[l];
            if w == 0.0 {
                continue;
            }
            merged.clear();
            for &(j, e) in terms[k].iter().chain(terms[l].iter()) {
                if let Some(m) = merged.iter_mut().find(|m| m.0 == j) {
                    m.1 += e as usize;
                } else {
                    merged.push((j, e as usize));
                }
            }
            let prod: f64 = merged.iter().map(|&(j, e)| tables[j].0[e]).product();
            e2 += w * prod;
            for (pos, &(j, e)) in merged.iter().enumerate() {
                let others: f64 =
                    merged.iter().enumerate().filter(|(q, _)| *q != pos).map(|(_, &(i, ei))| tables[i].0[ei]).product();
                de2_dm[j] += w * others * tables[j].1[e];
                de2_dv[j] += w * others * tables[j].2[e];
            }
        }
    }
    let var = (e2 - e1 * e1).max(0.0);
    ExactMoments {
        mean: e1 + shift,
        var,
        // d(shift) is not included: the shift is a fixed constant of the computation, so
        // dE[p]/dtheta = dE[p - shift]/dtheta.
        dmean_dm: de1_dm.clone(),
        dmean_dv: de1_dv.clone(),
        dvar_dm: (0..d).map(|j| de2_dm[j] - 2.0 * e1 * de1_dm[j]).collect(),
        dvar_dv: (0..d).map(|j| de2_dv[j] - 2.0 * e1 * de1_dv[j]).collect(),
    }
}

fn coded_moments(space: &DesignSpace, moments: &InputMoments) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
    let d = space.dim();
    let mut mc = vec![0.0; d];
    let mut vc = vec![0.0; d];
    let mut scale = vec![0.0; d];
    for j in 0..d {
        let (s, o) = space.coding_affine(j);
        scale[j] = s;
        mc[j] = (moments.mean[j] - o) / s;
        vc[j] = moments.variance[j] / (s * s);
    }
    (mc, vc, scale)
}

/// Draws of the inputs in coded variables for the Monte Carlo checks ([`monte_carlo`],
/// [`sample_responses`], `series::series_monte_carlo`): independent, each of its parameter's
/// distribution family (uniform or normal) with the given moments, m_c = (m - o)/s and
/// sd_c = sqrt(v)/s (a uniform of sd sd_c is m_c + sd_c sqrt 3 (2u - 1)).
pub(crate) struct CodedDraw {
    mean: Vec<f64>,
    sd: Vec<f64>,
    uniform: Vec<bool>,
}

impl CodedDraw {
    /// The draws of `space`'s parameters with `moments` (physical units).
    pub(crate) fn new(space: &DesignSpace, moments: &InputMoments) -> Self {
        let (mean, vc, _) = coded_moments(space, moments);
        let sd = vc.iter().map(|v| v.sqrt()).collect();
        let uniform = space.parameters.iter().map(|p| matches!(p.distribution, Distribution::Uniform { .. })).collect();
        CodedDraw { mean, sd, uniform }
    }

    /// One draw into `x` (coded), one random number per parameter in order.
    pub(crate) fn draw(&self, rng: &mut super::sampling::DoeRng, x: &mut [f64]) {
        for j in 0..x.len() {
            let z: f64 = if self.uniform[j] {
                let u: f64 = rng.random();
                (2.0 * u - 1.0) * 3f64.sqrt()
            } else {
                rng.sample(rand_distr::StandardNormal)
            };
            x[j] = self.mean[j] + self.sd[j] * z;
        }
    }
}

/// Exact mean and variance of the surrogate's response f(X) (response unit and its square) for
/// independent inputs of the space's distribution families with the given moments.
pub fn exact_moments(
    surface: &ResponseSurface,
    space: &DesignSpace,
    moments: &InputMoments,
) -> Result<(f64, f64), DoeError> {
    check(surface, space, moments)?;
    let fam: Vec<Distribution> = space.parameters.iter().map(|p| p.distribution).collect();
    let (mc, vc, _) = coded_moments(space, moments);
    let e = exact_coded(surface, &fam, &mc, &vc);
    Ok((e.mean, e.var))
}

/// Reliability and sensitivities of g = f - `allowable` (module docs; eqs. (43)-(46)).
/// `moments` are the physical input means and variances; the surface is in the space's coded
/// variables. Errors: mismatched lengths, invalid moments, [`DoeError::ZeroVariance`].
pub fn reliability(
    surface: &ResponseSurface,
    space: &DesignSpace,
    allowable: f64,
    moments: &InputMoments,
    method: MomentMethod,
) -> Result<Reliability, DoeError> {
    check(surface, space, moments)?;
    let d = space.dim();
    let (mc, vc, scale) = coded_moments(space, moments);
    let (mu_g, var_g, dmu_dm, dvar_dm, dmu_dv, dvar_dv);
    match method {
        MomentMethod::Fosm => {
            let gc = surface.gradient(&mc);
            let gx: Vec<f64> = (0..d).map(|j| gc[j] / scale[j]).collect();
            mu_g = surface.predict(&mc) - allowable;
            var_g = (0..d).map(|j| gx[j] * gx[j] * moments.variance[j]).sum::<f64>();
            // Eq. (44): dmu_g/dmu_j = dg/dx_j, sigma_g held fixed.
            dmu_dm = gx.clone();
            dvar_dm = vec![0.0; d];
            // Eq. (45): d(sigma_g^2)/d(sigma_j^2) = (dg/dx_j)^2; mu_g does not move.
            dmu_dv = vec![0.0; d];
            dvar_dv = gx.iter().map(|g| g * g).collect::<Vec<_>>();
        }
        MomentMethod::Exact => {
            let fam: Vec<Distribution> = space.parameters.iter().map(|p| p.distribution).collect();
            let e = exact_coded(surface, &fam, &mc, &vc);
            mu_g = e.mean - allowable;
            var_g = e.var;
            // Chain rule to physical units: m_c = (m - o)/s, v_c = v / s^2.
            dmu_dm = (0..d).map(|j| e.dmean_dm[j] / scale[j]).collect();
            dvar_dm = (0..d).map(|j| e.dvar_dm[j] / scale[j]).collect();
            dmu_dv = (0..d).map(|j| e.dmean_dv[j] / (scale[j] * scale[j])).collect();
            dvar_dv = (0..d).map(|j| e.dvar_dv[j] / (scale[j] * scale[j])).collect();
        }
    }
    let sigma_g = var_g.sqrt();
    if !(sigma_g > 0.0) || !sigma_g.is_finite() {
        return Err(DoeError::ZeroVariance);
    }
    let beta = mu_g / sigma_g;
    let std = Normal::standard();
    let rp = std.cdf(beta);
    let pdf = std.pdf(beta);
    let s3 = sigma_g * sigma_g * sigma_g;
    let dbeta_dmu: Vec<f64> = (0..d).map(|j| dmu_dm[j] / sigma_g - mu_g / (2.0 * s3) * dvar_dm[j]).collect();
    let dbeta_dvar: Vec<f64> = (0..d).map(|j| dmu_dv[j] / sigma_g - mu_g / (2.0 * s3) * dvar_dv[j]).collect();
    let dbeta_dsigma: Vec<f64> = (0..d).map(|j| 2.0 * moments.variance[j].sqrt() * dbeta_dvar[j]).collect();
    let kappa: Vec<f64> = dbeta_dmu.iter().map(|b| pdf * b).collect();
    let sigma: Vec<f64> = dbeta_dvar.iter().map(|b| pdf * b).collect();
    // kappa_j = phi(beta) dbeta/dmu_j and sigma_j = phi(beta) dbeta/d(sigma_j^2) share the factor
    // phi(beta), which cancels in every normalized index; computing the indices from the beta
    // derivatives keeps the ranking meaningful when phi(beta) underflows (large beta, R_p = 1).
    let (epsilon, epsilon_mean, epsilon_variance) = indices(&dbeta_dmu, &dbeta_dvar);
    let mut r = Reliability {
        mu_g,
        sigma_g,
        beta,
        rp,
        kappa,
        sigma,
        dbeta_dmu,
        dbeta_dsigma,
        dbeta_dvar,
        epsilon,
        epsilon_mean,
        epsilon_variance,
        method,
        scaled: Default::default(),
    };
    r.scaled = super::scaled::scaled_sensitivities(&r, moments);
    Ok(r)
}

/// Eq. (46) as printed and the mean-only / variance-only indices. A zero maximum gives zero terms.
/// The indices are ratios, so any common positive factor of `kappa` and `sigma` (such as
/// phi(beta)) cancels: [`reliability`] passes dbeta/dmu_j and dbeta/d(sigma_j^2).
pub fn indices(kappa: &[f64], sigma: &[f64]) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
    let km = kappa.iter().fold(0.0_f64, |a, b| a.max(b.abs()));
    let sm = sigma.iter().fold(0.0_f64, |a, b| a.max(b.abs()));
    let rel = |v: f64, m: f64| if m > 0.0 { v / m } else { 0.0 };
    let em: Vec<f64> = kappa.iter().map(|k| rel(k.abs(), km)).collect();
    let ev: Vec<f64> = sigma.iter().map(|s| rel(s.abs(), sm)).collect();
    let eps = em.iter().zip(&ev).map(|(a, b)| (a * a + b * b).sqrt()).collect();
    (eps, em, ev)
}

/// Monte Carlo estimate of R_p = P{f(X) - allowable > 0} on the surrogate.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct MonteCarlo {
    /// Fraction of samples with g > 0.
    pub rp: f64,
    /// Lower end of the 95 % Wilson score interval.
    pub ci_low: f64,
    /// Upper end of the 95 % Wilson score interval.
    pub ci_high: f64,
    /// Number of samples.
    pub n: usize,
}

/// Samples `n` input vectors (independent, the space's distribution families with the given
/// moments; seeded, sequential) and counts g = f - allowable > 0 on the surrogate. The interval
/// is the 95 % Wilson score interval. Inputs with mismatched lengths give rp = NaN.
pub fn monte_carlo(
    surface: &ResponseSurface,
    space: &DesignSpace,
    allowable: f64,
    moments: &InputMoments,
    n: usize,
    seed: u64,
) -> MonteCarlo {
    if check(surface, space, moments).is_err() || n == 0 {
        return MonteCarlo { rp: f64::NAN, ci_low: f64::NAN, ci_high: f64::NAN, n };
    }
    let mut hits = 0usize;
    sample_responses(surface, space, moments, n, seed, |f| {
        if f - allowable > 0.0 {
            hits += 1;
        }
    });
    MonteCarlo::of_hits(hits, n)
}

impl MonteCarlo {
    /// The estimate from `hits` of `n` samples with g > 0, with the 95 % Wilson score interval.
    pub fn of_hits(hits: usize, n: usize) -> MonteCarlo {
        let p = hits as f64 / n as f64;
        let z = 1.959_963_984_540_054_f64;
        let nf = n as f64;
        let den = 1.0 + z * z / nf;
        let centre = (p + z * z / (2.0 * nf)) / den;
        let half = z * (p * (1.0 - p) / nf + z * z / (4.0 * nf * nf)).sqrt() / den;
        MonteCarlo { rp: p, ci_low: (centre - half).max(0.0), ci_high: (centre + half).min(1.0), n }
    }

    /// [`monte_carlo`] from the responses of its draws ([`sampled_responses`]): the same value.
    pub fn of_responses(responses: &[f64], allowable: f64) -> MonteCarlo {
        if responses.is_empty() {
            return MonteCarlo { rp: f64::NAN, ci_low: f64::NAN, ci_high: f64::NAN, n: 0 };
        }
        MonteCarlo::of_hits(responses.iter().filter(|f| *f - allowable > 0.0).count(), responses.len())
    }
}

/// The surrogate responses of the `n` draws of [`sample_responses`], in draw order, equal to
/// them bit for bit: the draws are made sequentially from the one seeded stream, in blocks, and
/// each block's responses are evaluated in parallel in the caller's rayon pool (so the result
/// does not depend on the thread count). Empty when the moments do not fit the surface.
pub fn sampled_responses(
    surface: &ResponseSurface,
    space: &DesignSpace,
    moments: &InputMoments,
    n: usize,
    seed: u64,
) -> Vec<f64> {
    use rand::SeedableRng;
    use rayon::prelude::*;
    const BLOCK: usize = 16_384;
    if check(surface, space, moments).is_err() {
        return Vec::new();
    }
    let d = space.dim();
    let p = surface.basis.n_terms();
    let mut rng = super::sampling::DoeRng::seed_from_u64(seed);
    let draw = CodedDraw::new(space, moments);
    let mut fill = |xs: &mut [f64]| xs.chunks_mut(d).for_each(|x| draw.draw(&mut rng, x));
    let evaluate = |xs: &[f64]| -> Vec<f64> {
        xs.par_chunks(d)
            .with_min_len(1024)
            .map_init(
                || vec![0.0; p],
                |row, x| {
                    surface.basis.eval(x, row);
                    row.iter().zip(&surface.coefficients).map(|(a, b)| a * b).sum()
                },
            )
            .collect()
    };
    // The draws are one sequential stream; block k + 1 is drawn while block k is evaluated
    // (the same draws in the same order: the paper study's 100 000 draws on 2 threads took
    // 0.0295 s, 1.5 times less than on one, with the drawing serial before each block).
    let mut out = Vec::with_capacity(n);
    let (mut cur, mut next) = (vec![0.0; BLOCK * d], vec![0.0; BLOCK * d]);
    let mut b = BLOCK.min(n);
    fill(&mut cur[..b * d]);
    while b > 0 {
        let nb = BLOCK.min(n - out.len() - b);
        let (part, ()) = rayon::join(|| evaluate(&cur[..b * d]), || fill(&mut next[..nb * d]));
        out.extend(part);
        std::mem::swap(&mut cur, &mut next);
        b = nb;
    }
    out
}

/// Draws `n` inputs as in [`monte_carlo`] and passes each surrogate response f(x) to `each`.
pub fn sample_responses(
    surface: &ResponseSurface,
    space: &DesignSpace,
    moments: &InputMoments,
    n: usize,
    seed: u64,
    mut each: impl FnMut(f64),
) {
    use rand::SeedableRng;
    let d = space.dim();
    let mut rng = super::sampling::DoeRng::seed_from_u64(seed);
    let draw = CodedDraw::new(space, moments);
    let mut x = vec![0.0; d];
    let mut row = vec![0.0; surface.basis.n_terms()];
    for _ in 0..n {
        draw.draw(&mut rng, &mut x);
        surface.basis.eval(&x, &mut row);
        each(row.iter().zip(&surface.coefficients).map(|(a, b)| a * b).sum());
    }
}
