//! Errors of the design-of-experiments layer.

/// Everything that can go wrong in the DoE kernels: bad input (a message naming the value) or a
/// numerical failure (rank-deficient design, degenerate response).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum DoeError {
    /// A design space with no parameters.
    #[error("the design space has no parameters")]
    EmptySpace,
    /// Two parameters share a name.
    #[error("duplicate parameter name `{0}`")]
    DuplicateName(String),
    /// A parameter whose distribution or nominal value is invalid.
    #[error("parameter `{name}`: {reason}")]
    InvalidParameter {
        /// Parameter name.
        name: String,
        /// What is wrong, with the offending value.
        reason: String,
    },
    /// A polynomial order outside 1..=4.
    #[error("polynomial order {0} is not supported (orders 1 to 4, paper eqs. (36)-(39))")]
    InvalidOrder(u8),
    /// A sample size or dimension of zero.
    #[error("invalid design size: {points} points in {dim} dimensions (both must be at least 1)")]
    InvalidDesignSize {
        /// Number of points asked for.
        points: usize,
        /// Number of dimensions asked for.
        dim: usize,
    },
    /// Fewer design points than response-surface terms.
    #[error("too few points for the response surface: {points} points for {terms} terms")]
    TooFewPoints {
        /// Number of design points.
        points: usize,
        /// Number of polynomial terms.
        terms: usize,
    },
    /// Vectors whose lengths do not match.
    #[error("length mismatch in {what}: expected {expected}, found {found}")]
    LengthMismatch {
        /// Which argument.
        what: &'static str,
        /// Expected length.
        expected: usize,
        /// Length found.
        found: usize,
    },
    /// A NaN or infinite value in the input data.
    #[error("non-finite value in {what} at index {index}")]
    NonFinite {
        /// Which argument.
        what: &'static str,
        /// Row (or element) index.
        index: usize,
    },
    /// The regression matrix is numerically rank deficient.
    #[error("the design matrix is rank deficient ({terms} terms, condition number {condition:.3e})")]
    RankDeficient {
        /// Number of terms.
        terms: usize,
        /// Estimated 2-norm condition number.
        condition: f64,
    },
    /// The limit-state function has zero standard deviation, so beta = mu_g / sigma_g is undefined.
    #[error("the limit-state function has zero variance (sigma_g = 0); the reliability index is undefined")]
    ZeroVariance,
    /// Input moments that are not valid (negative variance, non-finite).
    #[error("invalid input moments for parameter {index}: mean {mean}, variance {variance}")]
    InvalidMoments {
        /// Parameter index.
        index: usize,
        /// Mean given.
        mean: f64,
        /// Variance given.
        variance: f64,
    },
}
