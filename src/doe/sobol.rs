//! Sobol' indices of a fitted response surface, in closed form (no model evaluation).
//!
//! The surfaces are polynomials in the coded variables c_j ([`super::space::DesignSpace::code`]),
//! with monomials of total degree <= 4 ([`super::surrogate::PolynomialBasis`]). Under
//! independent inputs each coded variable has a fixed distribution:
//!
//! * a uniform parameter codes to c ~ U(-1, 1); its orthonormal polynomials are the normalized
//!   Legendre polynomials psi_n(c) = sqrt(2n + 1) P_n(c) (E[psi_m psi_n] = delta_mn);
//! * a normal parameter codes to c = Z / 3 (the coding box is mean +- 3 sd), Z ~ N(0, 1); its
//!   orthonormal polynomials are the normalized probabilists' Hermite polynomials
//!   psi_n(c) = He_n(3c) / sqrt(n!).
//!
//! Each monomial c^k is re-expanded exactly in psi_0..psi_k through the three-term recurrence
//! c psi_n = a_(n+1) psi_(n+1) + b_n psi_n + a_n psi_(n-1) (Legendre: a_n = n / sqrt(4n^2 - 1),
//! b_n = 0; Hermite in c = Z / 3: a_n = sqrt(n) / 3, b_n = 0), so c^(k+1) = J c^k with J the
//! Jacobi operator. A term prod_j c_j^(e_j) becomes the tensor product of its factors'
//! expansions, and the surface becomes a polynomial chaos expansion
//! f = sum_alpha y_alpha Psi_alpha, Psi_alpha = prod_j psi_(alpha_j)(c_j) (Sudret 2008). Then
//! (Sobol' 1993; Sudret 2008, eqs. (38)-(40)):
//!
//! * D = Var f = sum_(alpha != 0) y_alpha^2;
//! * first order S_i = sum_(alpha in A_i) y_alpha^2 / D, A_i = the multi-indices whose only
//!   non-zero degree is that of variable i;
//! * total ST_i = sum_(alpha_i > 0) y_alpha^2 / D.
//!
//! The input distribution is the design's (each parameter's `[parameters]` distribution, the one
//! the surface was fitted over), not the `[reliability] moments`, which may differ.

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};

use super::space::{DesignSpace, Distribution};
use super::surrogate::ResponseSurface;

/// Which orthonormal family a coded variable uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Family {
    /// c ~ U(-1, 1): normalized Legendre polynomials.
    Legendre,
    /// c = Z / 3, Z ~ N(0, 1): normalized probabilists' Hermite polynomials of 3c.
    Hermite,
}

impl Family {
    /// The family of a parameter's coded variable.
    pub fn of(d: &Distribution) -> Family {
        match d {
            Distribution::Uniform { .. } => Family::Legendre,
            Distribution::Normal { .. } => Family::Hermite,
        }
    }

    /// Off-diagonal a_n (n >= 1) of the Jacobi operator: c psi_n = a_(n+1) psi_(n+1) + a_n psi_(n-1).
    fn a(self, n: usize) -> f64 {
        let n = n as f64;
        match self {
            Family::Legendre => n / (4.0 * n * n - 1.0).sqrt(),
            Family::Hermite => n.sqrt() / 3.0,
        }
    }

    /// psi_0..=psi_n at `c` (orthonormal), by the same recurrence.
    pub fn eval(self, n: usize, c: f64) -> Vec<f64> {
        let mut p = vec![0.0; n + 1];
        p[0] = 1.0;
        if n >= 1 {
            p[1] = c / self.a(1);
        }
        for k in 1..n {
            p[k + 1] = (c * p[k] - self.a(k) * p[k - 1]) / self.a(k + 1);
        }
        p
    }

    /// Coefficients of c^k in psi_0..=psi_k: c^k = sum_n m[n] psi_n(c), exact up to rounding.
    pub fn monomial(self, k: usize) -> Vec<f64> {
        let mut v = vec![1.0];
        for _ in 0..k {
            let mut w = vec![0.0; v.len() + 1];
            for (n, &x) in v.iter().enumerate() {
                w[n + 1] += self.a(n + 1) * x;
                if n >= 1 {
                    w[n - 1] += self.a(n) * x;
                }
            }
            v = w;
        }
        v
    }
}

/// A polynomial chaos expansion: multi-index (sorted (variable, degree > 0) pairs; empty for the
/// constant) -> coefficient of the product of orthonormal polynomials.
#[derive(Debug, Clone, PartialEq)]
pub struct Expansion {
    /// The family of each variable.
    pub families: Vec<Family>,
    /// Coefficients by multi-index.
    pub terms: BTreeMap<Vec<(usize, u8)>, f64>,
}

impl Expansion {
    /// The exact change of basis of a surface (coded monomials -> orthonormal products) for the
    /// given families (one per variable).
    pub fn of_surface(surface: &ResponseSurface, families: &[Family]) -> Expansion {
        let mut terms: BTreeMap<Vec<(usize, u8)>, f64> = BTreeMap::new();
        for (t, &coef) in surface.basis.exponents().iter().zip(&surface.coefficients) {
            // Tensor product of the factors' expansions.
            let mut acc: Vec<(Vec<(usize, u8)>, f64)> = vec![(Vec::new(), coef)];
            for &(j, e) in t {
                let m = families[j].monomial(e as usize);
                let mut next = Vec::with_capacity(acc.len() * m.len());
                for (idx, c) in &acc {
                    for (n, &mn) in m.iter().enumerate() {
                        if mn == 0.0 {
                            continue;
                        }
                        let mut k = idx.clone();
                        if n > 0 {
                            k.push((j, n as u8));
                        }
                        next.push((k, c * mn));
                    }
                }
                acc = next;
            }
            for (mut k, c) in acc {
                k.sort_unstable();
                *terms.entry(k).or_insert(0.0) += c;
            }
        }
        Expansion { families: families.to_vec(), terms }
    }

    /// The expansion's value at a coded point.
    pub fn eval(&self, x_coded: &[f64]) -> f64 {
        let tables: Vec<Vec<f64>> =
            self.families.iter().zip(x_coded).map(|(f, &c)| f.eval(4.max(self.max_degree()), c)).collect();
        self.terms.iter().map(|(k, c)| c * k.iter().map(|&(j, n)| tables[j][n as usize]).product::<f64>()).sum()
    }

    fn max_degree(&self) -> usize {
        self.terms.keys().flat_map(|k| k.iter().map(|&(_, n)| n as usize)).max().unwrap_or(0)
    }

    /// The mean (the constant term's coefficient).
    pub fn mean(&self) -> f64 {
        self.terms.get(&Vec::new()).copied().unwrap_or(0.0)
    }

    /// The variance D = sum of the squared non-constant coefficients.
    pub fn variance(&self) -> f64 {
        self.terms.iter().filter(|(k, _)| !k.is_empty()).map(|(_, c)| c * c).sum()
    }
}

/// First-order and total Sobol' indices of one surface.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SobolIndices {
    /// Variance of the surface under the design's input distribution (response unit squared).
    pub variance: f64,
    /// Mean of the surface (response unit).
    pub mean: f64,
    /// First-order index S_i of each variable (None when the variance is 0).
    pub first_order: Vec<Option<f64>>,
    /// Total index ST_i of each variable (None when the variance is 0).
    pub total: Vec<Option<f64>>,
}

/// The Sobol' indices of `surface` under the independent input distributions of `space` (the
/// design's), in closed form (module docs).
pub fn sobol_indices(surface: &ResponseSurface, space: &DesignSpace) -> SobolIndices {
    let families: Vec<Family> = space.parameters.iter().map(|p| Family::of(&p.distribution)).collect();
    sobol_of_expansion(&Expansion::of_surface(surface, &families), space.dim())
}

/// The indices of an expansion in `dim` variables.
pub fn sobol_of_expansion(e: &Expansion, dim: usize) -> SobolIndices {
    let d = e.variance();
    let mut first = vec![0.0; dim];
    let mut total = vec![0.0; dim];
    for (k, c) in &e.terms {
        if k.is_empty() {
            continue;
        }
        let c2 = c * c;
        if k.iter().all(|&(j, _)| j == k[0].0) {
            first[k[0].0] += c2;
        }
        let mut seen = Vec::with_capacity(2);
        for &(j, _) in k {
            if !seen.contains(&j) {
                seen.push(j);
                total[j] += c2;
            }
        }
    }
    let ratio = |v: Vec<f64>| -> Vec<Option<f64>> {
        v.into_iter().map(|x| if d > 0.0 && d.is_finite() { Some(x / d) } else { None }).collect()
    };
    SobolIndices { variance: d, mean: e.mean(), first_order: ratio(first), total: ratio(total) }
}
