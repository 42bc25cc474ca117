//! Design of experiments (paper Section 5): design space, Latin hypercube samplers, polynomial
//! response surfaces (eqs. (36)-(39)), accuracy metrics (eqs. (40)-(42)), reliability-based
//! sensitivity (eqs. (43)-(46)) and the ranking of design variables.
//!
//! Numeric kernels only: no I/O, no global state, seeded RNGs passed in by seed. One file per
//! method, SALib-style:
//!
//! * [`space`]: parameters, their distributions, coding to [-1, 1];
//! * [`sampling`]: plain, maximin-optimized and correlation-reduced LHS in the unit hypercube;
//! * [`surrogate`]: the polynomial bases of eqs. (36)-(39) and their least-squares fit;
//! * [`metrics`]: RS, RAAE, RMAE, RMSE, Table 4 thresholds, order selection;
//! * [`reliability`]: R_p, beta and their derivatives (FOSM and exact polynomial moments), Monte Carlo check;
//! * [`scaled`]: unit-free sensitivities (kappa and sigma scaled by each parameter's standard
//!   deviation or mean);
//! * [`sobol`]: first-order and total Sobol' indices of a surface in closed form;
//! * [`rank`]: sensitivity ranking and selection of design variables.

pub mod error;
pub mod metrics;
pub mod rank;
pub mod reliability;
pub mod sampling;
pub mod scaled;
pub mod series;
pub mod sobol;
pub mod space;
pub mod surrogate;

pub use error::DoeError;
pub use metrics::{
    accuracy, select_order, smallest_rmse, Accuracy, AccuracyFlags, AccuracySums, Mean, OrderSelection, SelectionRule,
    Thresholds,
};
pub use rank::{rank, select, RankBy, RankedVariable, Selection};
pub use reliability::{
    monte_carlo, reliability, sampled_responses, InputMoments, MomentMethod, MonteCarlo, Reliability,
};
pub use sampling::{sample, sample_columns, sample_flat, stream_seed, Criterion, Design, Sampler, SamplerKind};
pub use scaled::{scaled_sensitivities, Scaled, ScaledSensitivities};
pub use sobol::{sobol_indices, SobolIndices};
pub use space::{DesignSpace, Distribution, Parameter};
pub use surrogate::{fit, fit_responses, PolynomialBasis, ResponseSurface, SliceRows, TrainingRows};
