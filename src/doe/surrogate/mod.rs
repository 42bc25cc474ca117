//! Polynomial response surfaces (paper eqs. (36)-(39)) fitted by least squares on coded variables:
//! one response at a time ([`fit()`]) or all responses of one training set with one streamed QR
//! ([`multi::fit_responses`]).

pub mod basis;
pub mod fit;
pub mod multi;

pub use basis::PolynomialBasis;
pub use fit::{fit, fit_with, ResponseSurface};
pub use multi::{fit_responses, SliceRows, TrainingRows};
