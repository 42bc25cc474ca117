//! Ranking of the parameters by a sensitivity index and selection of the design variables.

use serde::{Deserialize, Serialize};

use super::reliability::Reliability;
use super::space::DesignSpace;

/// Which index orders the parameters. The first three are the paper's (per unit of each
/// parameter); the `*_scaled_sd` and `*_scaled_mean` ones are the same indices computed from
/// kappa and sigma scaled by each parameter's standard deviation or mean ([`super::scaled`]),
/// which are unit-free.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum RankBy {
    /// Eq. (46) as printed: sqrt((kappa/max|kappa|)^2 + (sigma/max|sigma|)^2).
    Global,
    /// Mean-only |kappa| / max|kappa| (the paper's Table 5 epsilon column, PAPER-NOTES item 3).
    Mean,
    /// Variance-only |sigma| / max|sigma|.
    Variance,
    /// Eq. (46) of kappa_j sd_j and sigma_j sd_j^2.
    GlobalScaledSd,
    /// |kappa_j sd_j| / max (change of R_p per one-standard-deviation shift of the mean).
    MeanScaledSd,
    /// |sigma_j sd_j^2| / max (change of R_p per relative change of the variance).
    VarianceScaledSd,
    /// Eq. (46) of kappa_j |mu_j| and sigma_j mu_j^2.
    GlobalScaledMean,
    /// |kappa_j mu_j| / max (change of R_p per relative change of the mean).
    MeanScaledMean,
    /// |sigma_j mu_j^2| / max.
    VarianceScaledMean,
}

impl RankBy {
    /// Every ranking, in the order the tables list them.
    pub const ALL: [RankBy; 9] = [
        RankBy::Mean,
        RankBy::Variance,
        RankBy::Global,
        RankBy::MeanScaledSd,
        RankBy::VarianceScaledSd,
        RankBy::GlobalScaledSd,
        RankBy::MeanScaledMean,
        RankBy::VarianceScaledMean,
        RankBy::GlobalScaledMean,
    ];

    /// The name a study file and the result tables use.
    pub fn name(self) -> &'static str {
        match self {
            RankBy::Global => "global",
            RankBy::Mean => "mean",
            RankBy::Variance => "variance",
            RankBy::GlobalScaledSd => "global_scaled_sd",
            RankBy::MeanScaledSd => "mean_scaled_sd",
            RankBy::VarianceScaledSd => "variance_scaled_sd",
            RankBy::GlobalScaledMean => "global_scaled_mean",
            RankBy::MeanScaledMean => "mean_scaled_mean",
            RankBy::VarianceScaledMean => "variance_scaled_mean",
        }
    }

    /// The ranking of this name.
    pub fn from_name(name: &str) -> Option<RankBy> {
        RankBy::ALL.into_iter().find(|r| r.name() == name)
    }

    /// This index of every parameter, in parameter order.
    pub fn values(self, rel: &Reliability) -> &[f64] {
        let (sd, mean) = (&rel.scaled.by_sd, &rel.scaled.by_mean);
        match self {
            RankBy::Global => &rel.epsilon,
            RankBy::Mean => &rel.epsilon_mean,
            RankBy::Variance => &rel.epsilon_variance,
            RankBy::GlobalScaledSd => &sd.global,
            RankBy::MeanScaledSd => &sd.mean,
            RankBy::VarianceScaledSd => &sd.variance,
            RankBy::GlobalScaledMean => &mean.global,
            RankBy::MeanScaledMean => &mean.mean,
            RankBy::VarianceScaledMean => &mean.variance,
        }
    }
}

/// One parameter with its sensitivities and rank.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RankedVariable {
    /// Parameter name.
    pub name: String,
    /// Nominal value (physical unit).
    pub nominal: f64,
    /// Lower end of its range (uniform lower bound; normal: mean - 3 sd).
    pub lower: f64,
    /// Upper end of its range (uniform upper bound; normal: mean + 3 sd).
    pub upper: f64,
    /// kappa_j = dR_p/dmu_j.
    pub kappa: f64,
    /// sigma_j = dR_p/d(sigma_j^2).
    pub sigma: f64,
    /// Eq. (46) global index as printed.
    pub epsilon: f64,
    /// kappa_j sd_j (unit-free, [`super::scaled`]).
    #[serde(default)]
    pub kappa_scaled_sd: f64,
    /// sigma_j sd_j^2 (unit-free).
    #[serde(default)]
    pub sigma_scaled_sd: f64,
    /// kappa_j |mu_j| (unit-free).
    #[serde(default)]
    pub kappa_scaled_mean: f64,
    /// sigma_j mu_j^2 (unit-free).
    #[serde(default)]
    pub sigma_scaled_mean: f64,
    /// The index used for the ranking (per `RankBy`).
    pub index: f64,
    /// Rank, 1 = most sensitive.
    pub rank: usize,
}

/// Orders the parameters by decreasing index (`by`); ties keep the parameter order.
pub fn rank(space: &DesignSpace, rel: &Reliability, by: RankBy) -> Vec<RankedVariable> {
    let idx = by.values(rel);
    let at = |v: &[f64], j: usize| v.get(j).copied().unwrap_or(f64::NAN);
    let mut v: Vec<RankedVariable> = space
        .parameters
        .iter()
        .enumerate()
        .map(|(j, p)| {
            let (lower, upper) = p.distribution.coding_bounds();
            RankedVariable {
                name: p.name.clone(),
                nominal: p.nominal,
                lower,
                upper,
                kappa: rel.kappa.get(j).copied().unwrap_or(f64::NAN),
                sigma: rel.sigma.get(j).copied().unwrap_or(f64::NAN),
                epsilon: rel.epsilon.get(j).copied().unwrap_or(f64::NAN),
                kappa_scaled_sd: at(&rel.scaled.by_sd.kappa, j),
                sigma_scaled_sd: at(&rel.scaled.by_sd.sigma, j),
                kappa_scaled_mean: at(&rel.scaled.by_mean.kappa, j),
                sigma_scaled_mean: at(&rel.scaled.by_mean.sigma, j),
                index: idx.get(j).copied().unwrap_or(f64::NAN),
                rank: 0,
            }
        })
        .collect();
    // Stable sort, descending; NaN last.
    v.sort_by(|a, b| {
        let ka = if a.index.is_nan() { f64::NEG_INFINITY } else { a.index };
        let kb = if b.index.is_nan() { f64::NEG_INFINITY } else { b.index };
        kb.total_cmp(&ka)
    });
    for (i, r) in v.iter_mut().enumerate() {
        r.rank = i + 1;
    }
    v
}

/// How many ranked variables to keep.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Selection {
    /// The first N by rank.
    Top(usize),
    /// Those whose index is at least this value.
    MinIndex(f64),
}

/// Keeps the ranked variables selected by `s` (input order preserved).
pub fn select(ranked: &[RankedVariable], s: Selection) -> Vec<RankedVariable> {
    match s {
        Selection::Top(n) => ranked.iter().filter(|r| r.rank <= n).cloned().collect(),
        Selection::MinIndex(x) => ranked.iter().filter(|r| r.index >= x).cloned().collect(),
    }
}
