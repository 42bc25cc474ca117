//! Ranking of the parameters by a sensitivity index and selection of the design variables.

use serde::{Deserialize, Serialize};

use super::reliability::Reliability;
use super::space::DesignSpace;

/// Which index orders the parameters.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum RankBy {
    /// Eq. (46) as printed: sqrt((kappa/max|kappa|)^2 + (sigma/max|sigma|)^2).
    Global,
    /// Mean-only |kappa| / max|kappa| (the paper's Table 5 epsilon column, PAPER-NOTES item 3).
    Mean,
    /// Variance-only |sigma| / max|sigma|.
    Variance,
}

impl RankBy {
    /// The name a study file and the result tables use.
    pub fn name(self) -> &'static str {
        match self {
            RankBy::Global => "global",
            RankBy::Mean => "mean",
            RankBy::Variance => "variance",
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
    /// The index used for the ranking (per `RankBy`).
    pub index: f64,
    /// Rank, 1 = most sensitive.
    pub rank: usize,
}

/// Orders the parameters by decreasing index (`by`); ties keep the parameter order.
pub fn rank(space: &DesignSpace, rel: &Reliability, by: RankBy) -> Vec<RankedVariable> {
    let idx = match by {
        RankBy::Global => &rel.epsilon,
        RankBy::Mean => &rel.epsilon_mean,
        RankBy::Variance => &rel.epsilon_variance,
    };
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
