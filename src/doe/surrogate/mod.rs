//! Polynomial response surfaces (paper eqs. (36)-(39)) fitted by least squares on coded variables.

pub mod basis;
pub mod fit;

pub use basis::PolynomialBasis;
pub use fit::{fit, fit_with, ResponseSurface};
