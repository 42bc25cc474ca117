//! Unit-free (scaled) reliability sensitivities, beside the paper's eqs. (44)-(46).
//!
//! The paper's kappa_j = dR_p/dmu_j (eq. (44)) is per unit of parameter j and
//! sigma_j = dR_p/d(sigma_j^2) (eq. (45)) per unit squared, so they rank a 25 mm diameter and a
//! 630 mm length on different scales. Multiplying each by the matching power of a scale s_j of
//! its own parameter makes them unit-free:
//!
//! * scaled by the standard deviation, s_j = sigma_j (the input standard deviation of the
//!   reliability analysis, sqrt of `input_variance`):
//!   kappa_sd_j = sigma_j kappa_j = dR_p/d(mu_j / sigma_j), the change of R_p when the mean moves
//!   by one standard deviation; sigma_sd_j = sigma_j^2 sigma_j(eq. 45) = dR_p/d(ln sigma_j^2),
//!   the change of R_p per relative change of the variance;
//! * scaled by the mean, s_j = |mu_j| (the input mean): kappa_mean_j = |mu_j| kappa_j =
//!   dR_p/d(ln mu_j) (sign kept), per relative change of the mean; sigma_mean_j = mu_j^2 sigma_j,
//!   per unit change of the squared coefficient of variation (sigma_j / mu_j)^2.
//!
//! The normalized indices follow eq. (46) and the paper's mean-only column: with a_j, b_j the
//! scaled kappa and sigma, mean index |a_j| / max|a|, variance index |b_j| / max|b|, global
//! index sqrt((a_j / max|a|)^2 + (b_j / max|b|)^2). As for the paper's indices
//! ([`super::reliability::indices`]), they are computed from dbeta/dmu_j and dbeta/d(sigma_j^2),
//! since the common factor phi(beta) cancels in the ratios.

use serde::{Deserialize, Serialize};

use super::reliability::{indices, InputMoments, Reliability};

/// Scaled sensitivities by one scale (standard deviation or mean), per parameter.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Scaled {
    /// kappa_j times s_j (unit-free: change of R_p per s_j of mean shift).
    pub kappa: Vec<f64>,
    /// sigma_j (eq. (45), per unit^2) times s_j^2 (unit-free).
    pub sigma: Vec<f64>,
    /// Global index sqrt((a/max|a|)^2 + (b/max|b|)^2) of the scaled values.
    pub global: Vec<f64>,
    /// Mean-only index |a| / max|a|.
    pub mean: Vec<f64>,
    /// Variance-only index |b| / max|b|.
    pub variance: Vec<f64>,
}

/// Both scalings.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct ScaledSensitivities {
    /// Scaled by each parameter's standard deviation.
    pub by_sd: Scaled,
    /// Scaled by each parameter's mean.
    pub by_mean: Scaled,
}

fn scaled(rel: &Reliability, s: &[f64]) -> Scaled {
    let d = s.len();
    let pick = |v: &[f64], j: usize| v.get(j).copied().unwrap_or(f64::NAN);
    let kappa: Vec<f64> = (0..d).map(|j| pick(&rel.kappa, j) * s[j]).collect();
    let sigma: Vec<f64> = (0..d).map(|j| pick(&rel.sigma, j) * s[j] * s[j]).collect();
    let bm: Vec<f64> = (0..d).map(|j| pick(&rel.dbeta_dmu, j) * s[j]).collect();
    let bv: Vec<f64> = (0..d).map(|j| pick(&rel.dbeta_dvar, j) * s[j] * s[j]).collect();
    let (global, mean, variance) = indices(&bm, &bv);
    Scaled { kappa, sigma, global, mean, variance }
}

/// The scaled sensitivities of `rel`, computed with the input `moments` it was computed with.
pub fn scaled_sensitivities(rel: &Reliability, moments: &InputMoments) -> ScaledSensitivities {
    let sd: Vec<f64> = moments.variance.iter().map(|v| v.max(0.0).sqrt()).collect();
    let mean: Vec<f64> = moments.mean.iter().map(|m| m.abs()).collect();
    ScaledSensitivities { by_sd: scaled(rel, &sd), by_mean: scaled(rel, &mean) }
}
