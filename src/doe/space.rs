//! The design space: named parameters with their input distributions, the mapping from the unit
//! hypercube to physical values (inverse CDF) and the coding of physical values to [-1, 1] on
//! which the response surfaces are fitted.

use serde::{Deserialize, Serialize};
use statrs::distribution::{ContinuousCDF, Normal};

use super::error::DoeError;

/// Input distribution of one parameter (values in the parameter's physical unit).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "lowercase")]
pub enum Distribution {
    /// Uniform on [lower, upper] (the paper's +-10 % ranges, PAPER-NOTES item 2).
    Uniform {
        /// Lower bound (physical unit).
        lower: f64,
        /// Upper bound (physical unit).
        upper: f64,
    },
    /// Normal N(mean, std_dev^2).
    Normal {
        /// Mean (physical unit).
        mean: f64,
        /// Standard deviation (physical unit), > 0.
        std_dev: f64,
    },
}

impl Distribution {
    /// Mean: (lower + upper) / 2 for a uniform, `mean` for a normal.
    pub fn mean(&self) -> f64 {
        match *self {
            Distribution::Uniform { lower, upper } => 0.5 * (lower + upper),
            Distribution::Normal { mean, .. } => mean,
        }
    }

    /// Variance: (upper - lower)^2 / 12 for a uniform, std_dev^2 for a normal.
    pub fn variance(&self) -> f64 {
        match *self {
            Distribution::Uniform { lower, upper } => (upper - lower).powi(2) / 12.0,
            Distribution::Normal { std_dev, .. } => std_dev * std_dev,
        }
    }

    /// Inverse CDF at `u` in (0, 1). Uniform: lower + u (upper - lower); normal: statrs'
    /// inverse CDF (u = 0 or 1 give -inf / +inf for a normal).
    pub fn quantile(&self, u: f64) -> f64 {
        match *self {
            Distribution::Uniform { lower, upper } => lower + u * (upper - lower),
            Distribution::Normal { mean, std_dev } => {
                // std_dev > 0 is checked by DesignSpace::new; fall back to the mean otherwise.
                match Normal::new(mean, std_dev) {
                    Ok(n) => n.inverse_cdf(u),
                    Err(_) => mean,
                }
            }
        }
    }

    /// The physical interval that codes to [-1, 1]: [lower, upper] for a uniform; mean +- 3 std_dev
    /// for a normal (99.73 % of its mass; samples beyond code to |c| > 1, which the polynomials
    /// accept).
    pub fn coding_bounds(&self) -> (f64, f64) {
        match *self {
            Distribution::Uniform { lower, upper } => (lower, upper),
            Distribution::Normal { mean, std_dev } => (mean - 3.0 * std_dev, mean + 3.0 * std_dev),
        }
    }

    /// The same distribution family with another mean and variance (uniform: centered at `mean`
    /// with half-width sqrt(3 variance)). Used by the reliability routines, whose input moments
    /// may differ from the design space's.
    pub fn with_moments(&self, mean: f64, variance: f64) -> Distribution {
        let sd = variance.max(0.0).sqrt();
        match self {
            Distribution::Uniform { .. } => {
                let h = 3f64.sqrt() * sd;
                Distribution::Uniform { lower: mean - h, upper: mean + h }
            }
            Distribution::Normal { .. } => Distribution::Normal { mean, std_dev: sd },
        }
    }

    /// Even moments E[Z^(2i)], i = 0..=4, of the standardized variable Z = (X - mean) / sd
    /// (odd ones vanish: both families are symmetric). Normal: (2i-1)!!; uniform on
    /// [-sqrt 3, sqrt 3]: 3^i / (2i + 1).
    pub fn standardized_even_moments(&self) -> [f64; 5] {
        match self {
            Distribution::Normal { .. } => [1.0, 1.0, 3.0, 15.0, 105.0],
            Distribution::Uniform { .. } => [1.0, 1.0, 9.0 / 5.0, 27.0 / 7.0, 81.0 / 9.0],
        }
    }
}

/// One design parameter.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Parameter {
    /// Unique name (e.g. `d_sc`).
    pub name: String,
    /// Physical unit (SI, e.g. `m`).
    pub unit: String,
    /// Nominal (baseline) value, in `unit`.
    pub nominal: f64,
    /// Input distribution, in `unit`.
    pub distribution: Distribution,
}

/// An ordered set of parameters; points are vectors in this order.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DesignSpace {
    /// The parameters, in point order.
    pub parameters: Vec<Parameter>,
}

impl DesignSpace {
    /// Checks the parameters: at least one, unique names, finite values, lower < upper for a
    /// uniform and std_dev > 0 for a normal.
    pub fn new(parameters: Vec<Parameter>) -> Result<Self, DoeError> {
        if parameters.is_empty() {
            return Err(DoeError::EmptySpace);
        }
        let mut seen = std::collections::HashSet::new();
        for p in &parameters {
            if !seen.insert(p.name.as_str()) {
                return Err(DoeError::DuplicateName(p.name.clone()));
            }
            let bad = |reason: String| DoeError::InvalidParameter { name: p.name.clone(), reason };
            if !p.nominal.is_finite() {
                return Err(bad(format!("nominal value {} is not finite", p.nominal)));
            }
            match p.distribution {
                Distribution::Uniform { lower, upper } => {
                    if !lower.is_finite() || !upper.is_finite() {
                        return Err(bad(format!("uniform bounds [{lower}, {upper}] are not finite")));
                    }
                    if lower >= upper {
                        return Err(bad(format!("uniform lower bound {lower} is not below upper bound {upper}")));
                    }
                }
                Distribution::Normal { mean, std_dev } => {
                    if !mean.is_finite() || !std_dev.is_finite() {
                        return Err(bad(format!("normal mean {mean} / std_dev {std_dev} not finite")));
                    }
                    if std_dev <= 0.0 {
                        return Err(bad(format!("normal std_dev {std_dev} must be positive")));
                    }
                }
            }
        }
        Ok(DesignSpace { parameters })
    }

    /// Number of parameters.
    pub fn dim(&self) -> usize {
        self.parameters.len()
    }

    /// Parameter names, in point order.
    pub fn names(&self) -> Vec<&str> {
        self.parameters.iter().map(|p| p.name.as_str()).collect()
    }

    /// Maps a point of the unit hypercube to physical values through each parameter's
    /// inverse CDF.
    pub fn map_unit(&self, u: &[f64]) -> Vec<f64> {
        self.parameters.iter().zip(u).map(|(p, &u)| p.distribution.quantile(u)).collect()
    }

    /// Affine coding of one coordinate: physical x = scale * c + offset.
    /// Returns (scale, offset) = ((hi - lo) / 2, (hi + lo) / 2) with [lo, hi] the coding bounds.
    pub fn coding_affine(&self, j: usize) -> (f64, f64) {
        let (lo, hi) = self.parameters[j].distribution.coding_bounds();
        (0.5 * (hi - lo), 0.5 * (hi + lo))
    }

    /// Physical values to coded ones: c = (2 x - (lo + hi)) / (hi - lo), so [lo, hi] -> [-1, 1].
    pub fn code(&self, x: &[f64]) -> Vec<f64> {
        (0..self.dim().min(x.len()))
            .map(|j| {
                let (s, o) = self.coding_affine(j);
                (x[j] - o) / s
            })
            .collect()
    }

    /// [`DesignSpace::code`] in place (the same arithmetic, the same bits): `x` holds
    /// physical values and then their coded ones.
    pub fn code_in_place(&self, x: &mut [f64]) {
        for (j, v) in x.iter_mut().enumerate().take(self.dim()) {
            let (s, o) = self.coding_affine(j);
            *v = (*v - o) / s;
        }
    }

    /// Coded values back to physical ones (inverse of [`DesignSpace::code`]).
    pub fn decode(&self, c: &[f64]) -> Vec<f64> {
        (0..self.dim().min(c.len()))
            .map(|j| {
                let (s, o) = self.coding_affine(j);
                s * c[j] + o
            })
            .collect()
    }

    /// The input moments of the space's own distributions (physical units).
    pub fn moments(&self) -> super::reliability::InputMoments {
        super::reliability::InputMoments {
            mean: self.parameters.iter().map(|p| p.distribution.mean()).collect(),
            variance: self.parameters.iter().map(|p| p.distribution.variance()).collect(),
        }
    }
}
