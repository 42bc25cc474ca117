//! The polynomial bases of paper eqs. (36)-(39).
//!
//! Term order (d variables x_1..x_d, coded to [-1, 1]):
//! 1. order 1 (eq. (36)): `1`, then `x_i` for i = 1..d;
//! 2. order 2 (eq. (37)): + `x_i^2` for all i, then `x_i x_j` for i < j (row-major: (1,2), (1,3), ..);
//! 3. order 3 (eq. (38)): + pure cubes `x_i^3` (no mixed cubic terms, as in the paper);
//! 4. order 4 (eq. (39)): + pure fourth powers `x_i^4`.
//!
//! Number of terms: 1 + d, 1 + 2d + d(d-1)/2, + d, + d: 21 / 231 / 251 / 271 for d = 20.

use super::super::error::DoeError;

/// A polynomial basis of order 1..=4 in `dim` variables, exactly as paper eqs. (36)-(39).
#[derive(Debug, Clone, PartialEq)]
pub struct PolynomialBasis {
    order: u8,
    dim: usize,
    exponents: Vec<Vec<(usize, u8)>>,
}

impl PolynomialBasis {
    /// The basis of the given order (1..=4) in `dim` (>= 1) variables.
    pub fn new(order: u8, dim: usize) -> Result<Self, DoeError> {
        if !(1..=4).contains(&order) {
            return Err(DoeError::InvalidOrder(order));
        }
        if dim == 0 {
            return Err(DoeError::InvalidDesignSize { points: 0, dim });
        }
        let mut e: Vec<Vec<(usize, u8)>> = vec![vec![]];
        e.extend((0..dim).map(|i| vec![(i, 1)]));
        if order >= 2 {
            e.extend((0..dim).map(|i| vec![(i, 2)]));
            for i in 0..dim {
                for j in i + 1..dim {
                    e.push(vec![(i, 1), (j, 1)]);
                }
            }
        }
        if order >= 3 {
            e.extend((0..dim).map(|i| vec![(i, 3)]));
        }
        if order >= 4 {
            e.extend((0..dim).map(|i| vec![(i, 4)]));
        }
        debug_assert_eq!(e.len(), Self::n_terms_for(order, dim));
        Ok(PolynomialBasis { order, dim, exponents: e })
    }

    /// Polynomial order (1..=4).
    pub fn order(&self) -> u8 {
        self.order
    }

    /// Number of variables.
    pub fn dim(&self) -> usize {
        self.dim
    }

    /// Number of terms p (columns of the regression matrix).
    pub fn n_terms(&self) -> usize {
        self.exponents.len()
    }

    /// Number of terms of the basis of `order` in `dim` variables (0 for an invalid order):
    /// 1 + d (order 1), + d + d(d-1)/2 (order 2), + d (order 3), + d (order 4).
    pub fn n_terms_for(order: u8, dim: usize) -> usize {
        match order {
            1 => 1 + dim,
            2 => 1 + 2 * dim + dim * dim.saturating_sub(1) / 2,
            3 => 1 + 3 * dim + dim * dim.saturating_sub(1) / 2,
            4 => 1 + 4 * dim + dim * dim.saturating_sub(1) / 2,
            _ => 0,
        }
    }

    /// Term names built from the variable names: `1`, `a`, `a^2`, `a*b`, `a^3`, `a^4`.
    pub fn term_names(&self, names: &[&str]) -> Vec<String> {
        self.exponents
            .iter()
            .map(|t| {
                if t.is_empty() {
                    return "1".to_string();
                }
                t.iter()
                    .map(|&(i, p)| {
                        let n = names.get(i).copied().map(str::to_string).unwrap_or_else(|| format!("x{}", i + 1));
                        if p == 1 {
                            n
                        } else {
                            format!("{n}^{p}")
                        }
                    })
                    .collect::<Vec<_>>()
                    .join("*")
            })
            .collect()
    }

    /// Evaluates all terms at a coded point: out[k] = prod x_i^e for term k.
    /// `out.len()` must be `n_terms()`, `x_coded.len()` must be `dim()`.
    pub fn eval(&self, x_coded: &[f64], out: &mut [f64]) {
        let d = self.dim;
        let x = x_coded;
        out[0] = 1.0;
        let mut k = 1;
        for i in 0..d {
            out[k] = x[i];
            k += 1;
        }
        if self.order >= 2 {
            for i in 0..d {
                out[k] = x[i] * x[i];
                k += 1;
            }
            for i in 0..d {
                for j in i + 1..d {
                    out[k] = x[i] * x[j];
                    k += 1;
                }
            }
        }
        if self.order >= 3 {
            for i in 0..d {
                out[k] = x[i] * x[i] * x[i];
                k += 1;
            }
        }
        if self.order >= 4 {
            for i in 0..d {
                let s = x[i] * x[i];
                out[k] = s * s;
                k += 1;
            }
        }
    }

    /// The exponents of each term: a list of (variable index, power), empty for the constant.
    pub fn exponents(&self) -> &[Vec<(usize, u8)>] {
        &self.exponents
    }
}
