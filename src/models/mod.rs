//! The models a study evaluates: "parameter vector in, response vector out".
//!
//! This module is the only door between the study engine and a particular model. The engine
//! knows a model through three small traits:
//!
//! * [`ModelKind`]: one entry of the [`registry`], named by a study file's `[model] kind`; it
//!   parses its own `[model]` table into a [`ModelSetup`];
//! * [`ModelSetup`]: what the study needs before any evaluation: the response names, the
//!   parameters the model knows with their nominal values, units and reference moments
//!   ([`ParameterInfo`]), checks of the nominal design, published reference results
//!   ([`Reference`]), and [`ModelSetup::build`];
//! * [`Model`]: "parameter vector in, response vector out", evaluated in parallel.
//!
//! Two kinds ship:
//!
//! * `expression` ([`expression::ExpressionModel`]): closed-form responses given as formulas in
//!   a study file (parsed once with `exmex`, evaluated many times), plus analytic test functions
//!   with known answers in [`expression::analytic`].
//! * `paquad` ([`paquad::PaquadModel`]): the natural frequencies of the PaQuad PM at one or more
//!   poses as a function of the 20 design parameters of the paper's Table 3.
//!
//! A model runs sequentially inside one call; the study evaluates many calls in parallel, so a
//! model must be `Send + Sync` and must not keep mutable state between calls. CONTRIBUTING.md
//! shows how to add a kind.

use serde::Deserialize;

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

/// A problem with a study's `[model]` table or with what the model says of the study's
/// parameters. The study layer turns it into a one-line error naming the file and line.
#[derive(Debug, Clone, PartialEq)]
pub enum ModelConfigError {
    /// The TOML parser or serde rejected the `[model]` table (its span locates it in the file).
    Toml(toml::de::Error),
    /// A field of a section is wrong: `section` is `model`, `model.responses`, `parameters`, or
    /// `parameters.overrides.NAME`; `key` the field (may be empty).
    Field {
        /// The section.
        section: String,
        /// The field.
        key: String,
        /// What is wrong, with the offending value.
        message: String,
    },
}

impl ModelConfigError {
    /// A wrong field of `[model]`.
    pub fn model(key: &str, message: impl Into<String>) -> Self {
        ModelConfigError::Field { section: "model".into(), key: key.into(), message: message.into() }
    }
}

/// What a model kind knows of one parameter (everything optional: an expression model knows
/// nothing of its variables).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct ParameterInfo {
    /// Nominal value when the study file gives none (physical unit).
    pub nominal: Option<f64>,
    /// Unit (SI) when the study file gives none.
    pub unit: Option<String>,
    /// Some(what it is, e.g. "a dimension (m)"): every value the design can take must be > 0.
    pub positive: Option<String>,
    /// The reference variance of the parameter ([`ModelSetup::reference_moments`]), unit^2.
    pub reference_variance: Option<f64>,
}

/// The parameter names a model accepts, and what to call them in an error message.
#[derive(Debug, Clone, PartialEq)]
pub struct KnownParameters {
    /// The names, in the model's order (the default order of a study's parameters).
    pub names: Vec<String>,
    /// How a message names the list (`the Table 3 names`).
    pub label: String,
}

/// Published results that a study of this model can be set beside: accuracy (RS, RAAE, RMAE,
/// RMSE of orders 1 to 4) and sensitivity (name, kappa, sigma x 1e-3, epsilon) of one response,
/// with the design they came from (the study engine compares only a study of that design).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Reference {
    /// The response the tables are of (`f1`).
    pub response: &'static str,
    /// A sentence naming the source (`Paper: first natural frequency at pose I.`).
    pub source: &'static str,
    /// Rows RS, RAAE, RMAE, RMSE; columns orders 1 to 4.
    pub accuracy: [[f64; 4]; 4],
    /// Per parameter: name, kappa, sigma (x 1e-3), epsilon.
    pub sensitivity: &'static [(&'static str, f64, f64, f64)],
    /// Training and validation points of orders 1 to 4.
    pub points: [(usize, usize); 4],
    /// Every parameter uniform over nominal x (1 -+ this).
    pub relative_range: f64,
}

/// A model kind's validated `[model]` table: what the study engine needs to know before any
/// evaluation, and the factory of the [`Model`].
pub trait ModelSetup: std::fmt::Debug + Send + Sync {
    /// The kind's name (`[model] kind`).
    fn kind(&self) -> &'static str;
    /// Names of the responses, in the order the built model returns them.
    fn response_names(&self) -> Vec<String>;
    /// The parameters this model knows (None: any name, e.g. a formula's variables). When a
    /// study file names no parameters, a model that knows its parameters varies all of them.
    fn known_parameters(&self) -> Option<KnownParameters>;
    /// What the model knows of parameter `name`.
    fn parameter_info(&self, name: &str) -> ParameterInfo;
    /// The name of the model's reference moments (`moments = "NAME"` in `[reliability]`), if it
    /// has any: each known parameter's nominal value and [`ParameterInfo::reference_variance`].
    fn reference_moments(&self) -> Option<&'static str> {
        None
    }
    /// Check the study's nominal design (the varied parameters' names and nominal values, in
    /// the study's order) before anything is evaluated: for example that every pose is reachable.
    fn check(&self, parameters: &[(String, f64)]) -> Result<(), ModelConfigError>;
    /// The model for a study varying these parameters (names and nominal values, in the order
    /// of the parameter vector).
    fn build(&self, parameters: &[(String, f64)]) -> Result<Box<dyn Model>, ModelConfigError>;
    /// Published reference results for a study of this model setup varying these parameters
    /// (in this order), if they apply; the study engine then also checks the design
    /// ([`Reference::points`], [`Reference::relative_range`]).
    fn reference(&self, _parameters: &[String]) -> Option<Reference> {
        None
    }
}

/// One entry of the model registry.
pub trait ModelKind: Sync {
    /// The `[model] kind` string.
    fn name(&self) -> &'static str;
    /// Parse the `[model]` table of a study file's text (use [`model_table`]).
    fn parse(&self, study_text: &str) -> Result<Box<dyn ModelSetup>, ModelConfigError>;
}

/// The model kinds a study file can name.
pub fn registry() -> &'static [&'static dyn ModelKind] {
    &[&paquad::PaquadKind, &expression::ExpressionKind]
}

/// The registered kind named `name`.
pub fn kind(name: &str) -> Option<&'static dyn ModelKind> {
    registry().iter().copied().find(|k| k.name() == name)
}

/// Deserialize the `[model]` table of a study file's text as `T` (a kind's own raw form, which
/// should `deny_unknown_fields` and accept the `kind` key). Errors keep their place in the file.
pub fn model_table<T: serde::de::DeserializeOwned>(study_text: &str) -> Result<T, ModelConfigError> {
    #[derive(Deserialize)]
    struct Wrapper<T> {
        model: T,
    }
    toml::from_str::<Wrapper<T>>(study_text).map(|w| w.model).map_err(ModelConfigError::Toml)
}
