//! The models a study evaluates: "parameter vector in, response vector out".
//!
//! The study engine knows a model only through the [`Model`] trait. Two kinds ship:
//!
//! * [`expression::ExpressionModel`]: closed-form responses given as formulas in a study file
//!   (parsed once with `exmex`, evaluated many times), plus analytic test functions with known
//!   answers in [`expression::analytic`].
//! * [`paquad::PaquadModel`]: the natural frequencies of the PaQuad PM at one or more poses as a
//!   function of the 20 design parameters of the paper's Table 3.
//!
//! A model runs sequentially inside one call; the study evaluates many calls in parallel, so a
//! model must be `Send + Sync` and must not keep mutable state between calls.

pub mod expression;
pub mod paquad;

/// Why one evaluation of a model failed. The message is recorded with the failed sample in the
/// results directory; the study goes on with the other samples.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum EvalError {
    /// The parameter vector has the wrong length.
    #[error("expected {expected} parameters, got {got}")]
    Dimension {
        /// Number of parameters the model takes.
        expected: usize,
        /// Number of values given.
        got: usize,
    },
    /// A response came out NaN or infinite.
    #[error("response {response} is not finite ({value})")]
    NotFinite {
        /// Name of the response.
        response: String,
        /// The value computed.
        value: f64,
    },
    /// The model could not be evaluated at this point (its own message).
    #[error("{0}")]
    Model(String),
    /// The model is not available in this build.
    #[error("{0}")]
    NotLinked(String),
}

/// A model: a map from a parameter vector (physical units, in the order of the study's design
/// space) to a response vector (in the order of [`Model::response_names`]).
pub trait Model: Send + Sync {
    /// Names of the responses, in the order `evaluate` returns them.
    fn response_names(&self) -> Vec<String>;
    /// Evaluate the responses at the parameter vector `x`. NaN or infinite outputs are an
    /// error ([`EvalError::NotFinite`]), never a value; see [`check_finite`].
    fn evaluate(&self, x: &[f64]) -> Result<Vec<f64>, EvalError>;
}

/// Turn a response vector containing NaN or infinities into [`EvalError::NotFinite`] (naming the
/// first offending response).
pub fn check_finite(names: &[String], y: Vec<f64>) -> Result<Vec<f64>, EvalError> {
    match y.iter().position(|v| !v.is_finite()) {
        None => Ok(y),
        Some(i) => Err(EvalError::NotFinite {
            response: names.get(i).cloned().unwrap_or_else(|| format!("#{i}")),
            value: y[i],
        }),
    }
}
