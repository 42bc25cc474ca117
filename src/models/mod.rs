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
//! Three kinds ship:
//!
//! * `expression` ([`expression::ExpressionModel`]): closed-form responses given as formulas in
//!   a study file (parsed once with `exmex`, evaluated many times), plus analytic test functions
//!   with known answers in [`expression::analytic`].
//! * `paquad` ([`paquad::PaquadModel`]): the natural frequencies of the PaQuad PM at one or more
//!   poses as a function of the 20 design parameters of the paper's Table 3.
//! * `command` ([`command::CommandModel`]): a user's command run once per sample, parameters
//!   file in, results file out (the fork interface of Dakota's `analysis_driver`).
//!
//! A model runs sequentially inside one call; the study evaluates many calls in parallel, so a
//! model must be `Send + Sync` and must not keep mutable state between calls. CONTRIBUTING.md
//! shows how to add a kind.

use serde::Deserialize;

pub mod command;
pub mod expression;
pub mod paquad;
pub mod tracking;

pub use tracking::{Evaluated, Modes, TrackingPlan};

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
    /// Evaluate design point `index` of the study at `x` (a model that works in files names
    /// them by the index); by default [`Model::evaluate`].
    fn evaluate_sample(&self, _index: usize, x: &[f64]) -> Result<Vec<f64>, EvalError> {
        self.evaluate(x)
    }
    /// The lowest modes at `x`, one [`Modes`] per configuration of the model (the PaQuad's
    /// poses): frequencies and mode shapes in coordinates that are the same for every design,
    /// and with `reference` also the mass matrix of those coordinates and each mode's family,
    /// if the model knows them. What mode tracking ([`tracking`]) pairs. By default a model
    /// gives no mode shapes (an error).
    fn modes(&self, _x: &[f64], _reference: bool) -> Result<Vec<Modes>, EvalError> {
        Err(EvalError::Model("this model gives no mode shapes".into()))
    }
    /// Evaluate design point `index` with what the study records beside the responses (the
    /// tracked assignment and its MAC of a [`tracking::TrackedModel`]); by default
    /// [`Model::evaluate_sample`] alone.
    fn evaluate_recorded(&self, index: usize, x: &[f64]) -> Result<Evaluated, EvalError> {
        Ok(Evaluated { y: self.evaluate_sample(index, x)?, tracking: None })
    }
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
    fn build(&self, parameters: &[(String, f64)], ctx: &BuildContext) -> Result<Box<dyn Model>, ModelConfigError>;
    /// Published reference results for a study of this model setup varying these parameters
    /// (in this order), if they apply; the study engine then also checks the design
    /// ([`Reference::points`], [`Reference::relative_range`]).
    fn reference(&self, _parameters: &[String]) -> Option<Reference> {
        None
    }
    /// The files the model reads besides the study file (e.g. a mechanism file), with their
    /// SHA-256: the study records them with its results and refuses to resume when one changed.
    fn inputs(&self) -> Vec<ModelInput> {
        Vec::new()
    }
    /// The model's settings as (name, value) lines, for a plan shown before a run.
    fn describe(&self) -> Vec<(String, String)> {
        Vec::new()
    }
    /// The unit of response `name` (`Hz`), if the model knows it: written on the axes of the
    /// report's figures.
    fn response_unit(&self, _name: &str) -> Option<String> {
        None
    }
    /// A map of the model's lowest response over its workspace for the study's nominal design
    /// (these parameters, names and nominal values), with the study's operating point marked,
    /// if the model has a workspace ([`WorkspacePicture`]); `n` grid values per axis. Computed
    /// for the report, so kept small.
    fn workspace_map(&self, _parameters: &[(String, f64)], _n: usize) -> Option<WorkspacePicture> {
        None
    }
    /// The mode-tracking plan of a study varying these parameters (names and nominal values)
    /// when its responses follow modes ([`tracking`]): the reference design's modes, clusters
    /// and families and what each response follows. None for a model without tracked
    /// responses (the default).
    fn tracking(&self, _parameters: &[(String, f64)]) -> Result<Option<TrackingPlan>, ModelConfigError> {
        Ok(None)
    }
}

/// A map of one response over a two-dimensional workspace grid, as plain data for a heat map:
/// `values[i][j]` at `(x[i], y[j])` (None: not computed there, e.g. unreachable), with the
/// study's operating points marked.
#[derive(Debug, Clone, PartialEq)]
pub struct WorkspacePicture {
    /// Title (what is mapped, at which fixed coordinates).
    pub title: String,
    /// x axis label with its unit (`alpha (deg)`).
    pub x_label: String,
    /// y axis label with its unit.
    pub y_label: String,
    /// The unit of the values (`Hz`).
    pub unit: String,
    /// x grid values (increasing).
    pub x: Vec<f64>,
    /// y grid values (increasing).
    pub y: Vec<f64>,
    /// `x.len()` rows of `y.len()` values.
    pub values: Vec<Vec<Option<f64>>>,
    /// The study's operating points in the map's coordinates, with a label.
    pub marks: Vec<(f64, f64, String)>,
}

/// A file a model reads besides the study file.
#[derive(Debug, Clone, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct ModelInput {
    /// The `[model]` field that names it (`mechanism`).
    pub field: String,
    /// The path as the study file gives it.
    pub path: String,
    /// The path it was read from.
    pub resolved: String,
    /// SHA-256 (hex) of its bytes.
    pub sha256: String,
}

impl ModelInput {
    /// Read the file `given` (as the study file names it in `field`) through `ctx`: its text and
    /// its record. The error names the field and the path.
    pub fn read(ctx: &ModelContext, field: &str, given: &str) -> Result<(String, ModelInput), ModelConfigError> {
        let resolved = ctx.resolve(given);
        let bytes = std::fs::read(&resolved).map_err(|e| {
            ModelConfigError::model(field, format!("cannot read {given:?} ({}): {e}", resolved.display()))
        })?;
        let text = String::from_utf8(bytes.clone())
            .map_err(|_| ModelConfigError::model(field, format!("{given:?} is not UTF-8 text")))?;
        let sha256 = sha256_hex(&bytes);
        let input = ModelInput {
            field: field.to_string(),
            path: given.to_string(),
            resolved: resolved.display().to_string(),
            sha256,
        };
        Ok((text, input))
    }
}

/// SHA-256 (hex) of bytes.
pub fn sha256_hex(bytes: &[u8]) -> String {
    use sha2::Digest;
    sha2::Sha256::digest(bytes).iter().map(|b| format!("{b:02x}")).collect()
}

/// Where a study file is, for a model kind that reads other files named in its `[model]` table
/// (relative paths are relative to the study file's directory).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct ModelContext {
    /// The directory of the study file (empty: the current directory).
    pub study_dir: std::path::PathBuf,
}

/// The subdirectory of a study file's directory where a copy of each model input is looked up
/// when the input is not found at its own path (a results directory holds its study file's copy
/// and, in `inputs/`, its inputs' copies).
pub const INPUTS_DIR: &str = "inputs";

impl ModelContext {
    /// The context of the study file at `path`.
    pub fn for_study(path: &std::path::Path) -> Self {
        ModelContext { study_dir: path.parent().map(|p| p.to_path_buf()).unwrap_or_default() }
    }

    /// The file a study names `given`: absolute as is, relative to the study file's directory;
    /// when that does not exist, the copy `inputs/<file name>` beside the study file, if any.
    pub fn resolve(&self, given: &str) -> std::path::PathBuf {
        let p = std::path::Path::new(given);
        let direct = if p.is_absolute() { p.to_path_buf() } else { self.study_dir.join(p) };
        if !direct.exists() {
            if let Some(name) = p.file_name() {
                let copy = self.study_dir.join(INPUTS_DIR).join(name);
                if copy.is_file() {
                    return copy;
                }
            }
        }
        direct
    }
}

/// Where a model runs: handed to [`ModelSetup::build`].
#[derive(Debug, Clone, Default, PartialEq)]
pub struct BuildContext {
    /// The study's results directory, if the model is built for a run (a model that needs
    /// scratch space works under it).
    pub results_dir: Option<std::path::PathBuf>,
}

/// One entry of the model registry.
pub trait ModelKind: Sync {
    /// The `[model] kind` string.
    fn name(&self) -> &'static str;
    /// Parse the `[model]` table of a study file's text (use [`model_table`]).
    fn parse(&self, study_text: &str, ctx: &ModelContext) -> Result<Box<dyn ModelSetup>, ModelConfigError>;
    /// True when the kind's models give mode shapes ([`Model::modes`]), so that a study can
    /// track modes (`[model.tracking]`); false by default.
    fn gives_modes(&self) -> bool {
        false
    }
}

/// The model kinds a study file can name.
pub fn registry() -> &'static [&'static dyn ModelKind] {
    &[&paquad::PaquadKind, &expression::ExpressionKind, &command::CommandKind]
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
