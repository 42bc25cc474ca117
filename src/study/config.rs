//! Study files (TOML): the raw serde form, its validation into a [`StudyConfig`], and errors
//! that name the file, the line and the field (`studies/x.toml:12: [design] train_factor: must
//! be > 0, got -1`). The fields are documented with their units in `docs/study-file.md`.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use serde::Deserialize;

use crate::doe::{MomentMethod, OrderSelection, RankBy, SamplerKind};
use crate::models::{self, ModelConfigError, ModelSetup};

// ---------------------------------------------------------------------------------------------
// Errors
// ---------------------------------------------------------------------------------------------

/// A study-file error: where it is and what is wrong. Displayed on one line as
/// `FILE:LINE: [SECTION] FIELD: MESSAGE` (`FILE: MESSAGE` when no line applies, e.g. a file
/// that cannot be read).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{}", self.one_line())]
pub struct ConfigError {
    /// The study file as given.
    pub file: String,
    /// 1-based line number (0 when the file could not be read).
    pub line: usize,
    /// `[section] field: ` (or empty).
    pub location: String,
    /// What is wrong, with the offending value.
    pub message: String,
}

impl ConfigError {
    fn one_line(&self) -> String {
        if self.line == 0 {
            format!("{}: {}{}", self.file, self.location, self.message)
        } else {
            format!("{}:{}: {}{}", self.file, self.line, self.location, self.message)
        }
    }
}

/// Finds the line of a section/key in the study text (for validation errors, which happen after
/// serde has dropped the spans).
struct Locator<'a> {
    file: String,
    path: &'a Path,
    text: &'a str,
}

fn header_of(line: &str) -> Option<String> {
    let t = line.trim();
    if t.starts_with('[') {
        let inner = t.trim_start_matches('[');
        let end = inner.find(']')?;
        Some(inner[..end].trim().replace(['"', '\'', ' '], ""))
    } else {
        None
    }
}

fn key_of(line: &str) -> Option<String> {
    let t = line.trim();
    if t.starts_with('#') || t.starts_with('[') {
        return None;
    }
    let eq = t.find('=')?;
    Some(t[..eq].trim().replace(['"', '\'', ' '], ""))
}

impl<'a> Locator<'a> {
    fn line_of(&self, section: &str, key: Option<&str>) -> usize {
        let mut current = String::new();
        let mut header_line = None;
        for (i, l) in self.text.lines().enumerate() {
            if let Some(h) = header_of(l) {
                current = h;
                if current == section && header_line.is_none() {
                    header_line = Some(i + 1);
                }
                continue;
            }
            if let (Some(k), Some(want)) = (key_of(l), key) {
                // `key = ..` inside its section, or a dotted `sub.key = ..` in a parent section.
                let full = if current.is_empty() { k.clone() } else { format!("{current}.{k}") };
                if full == format!("{section}.{want}") || (current == section && k == want) {
                    return i + 1;
                }
            }
        }
        if let Some(h) = header_line {
            return h;
        }
        // An inline table or dotted key: the line of the parent's key.
        if let Some((parent, last)) = section.rsplit_once('.') {
            return self.line_of(parent, Some(last));
        }
        1
    }

    fn err(&self, section: &str, key: &str, message: impl Into<String>) -> ConfigError {
        let line = self.line_of(section, if key.is_empty() { None } else { Some(key) });
        let field = key.rsplit('.').next().unwrap_or(key);
        ConfigError {
            file: self.file.clone(),
            line,
            location: if field.is_empty() { format!("[{section}] ") } else { format!("[{section}] {field}: ") },
            message: message.into(),
        }
    }

    /// An error from the TOML parser or serde: its span gives the line; the section and key are
    /// read from the text.
    fn from_toml(&self, e: &toml::de::Error) -> ConfigError {
        let offset = e.span().map(|s| s.start).unwrap_or(0).min(self.text.len());
        let line = self.text[..offset].matches('\n').count() + 1;
        let mut section = String::new();
        for l in self.text.lines().take(line) {
            if let Some(h) = header_of(l) {
                section = h;
            }
        }
        let key = self.text.lines().nth(line - 1).and_then(key_of);
        let location = match (section.is_empty(), key) {
            (true, Some(k)) => format!("{k}: "),
            (true, None) => String::new(),
            (false, Some(k)) => format!("[{section}] {k}: "),
            (false, None) => format!("[{section}] "),
        };
        ConfigError {
            file: self.file.clone(),
            line,
            location,
            message: e.message().replace('\n', " ").trim().to_string(),
        }
    }
}

// ---------------------------------------------------------------------------------------------
// Raw (serde) form
// ---------------------------------------------------------------------------------------------

/// The study file as serde reads it (before validation). The `[model]` table is read by the
/// model kind it names ([`crate::models::registry`]), from the file's text.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawStudyFile {
    /// `[study]`.
    pub study: RawStudy,
    /// `[model]`: `kind` and the kind's own fields.
    pub model: toml::Table,
    /// `[parameters]`.
    #[serde(default)]
    pub parameters: RawParameters,
    /// `[design]`.
    #[serde(default)]
    pub design: RawDesign,
    /// `[surrogate]`.
    #[serde(default)]
    pub surrogate: RawSurrogate,
    /// `[reliability]` (optional: no sensitivity without it).
    pub reliability: Option<RawReliability>,
    /// `[export]`.
    #[serde(default)]
    pub export: RawExport,
}

/// `[study]`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawStudy {
    /// Study name (names the default results directory).
    pub name: String,
    /// Master seed of every random stream of the study.
    pub seed: u64,
    /// Free text.
    #[serde(default)]
    pub description: String,
}

/// `[parameters]`.
#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawParameters {
    /// Half-width of the default uniform range relative to the nominal value (0.1 = +-10 %).
    pub relative_range: Option<f64>,
    /// The parameters varied, in this order (default: all the parameters the model knows, e.g.
    /// the 20 of Table 3 for the PaQuad; for a model that knows none, the overrides' names).
    pub include: Option<Vec<String>>,
    /// Per-parameter settings, by name.
    #[serde(default)]
    pub overrides: BTreeMap<String, RawParameter>,
}

/// `[parameters.overrides.NAME]`.
#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawParameter {
    /// `"uniform"` (default) or `"normal"`.
    pub distribution: Option<String>,
    /// Nominal value (default: the model's, e.g. the embedded mechanism file's for the PaQuad).
    pub nominal: Option<f64>,
    /// Uniform lower bound.
    pub lower: Option<f64>,
    /// Uniform upper bound.
    pub upper: Option<f64>,
    /// Relative half-width of a uniform range around the nominal value.
    pub relative_range: Option<f64>,
    /// Normal mean (default: the nominal value).
    pub mean: Option<f64>,
    /// Normal standard deviation.
    pub std_dev: Option<f64>,
    /// Unit (default: the model's, e.g. m for the PaQuad).
    pub unit: Option<String>,
}

/// `[design]`.
#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawDesign {
    /// `"lhs"` (default), `"maximin"` or `"correlation"`.
    pub sampler: Option<SamplerKind>,
    /// Optimization iterations of the maximin / correlation samplers.
    pub iterations: Option<usize>,
    /// Training points per order = ceil(train_factor * terms) (default 2).
    pub train_factor: Option<f64>,
    /// Validation points per order = ceil(validation_factor * terms) (default 1).
    pub validation_factor: Option<f64>,
    /// Explicit training sizes, one per order of `[surrogate] orders`.
    pub train_size: Option<Vec<usize>>,
    /// Explicit validation sizes, one per order of `[surrogate] orders`.
    pub validation_size: Option<Vec<usize>>,
}

/// `[surrogate]`.
#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawSurrogate {
    /// Polynomial orders to fit (subset of 1..4; default [1, 2]).
    pub orders: Option<Vec<i64>>,
    /// Order selection rule: `"paper"` (default) or `"rmse"`.
    pub selection: Option<OrderSelection>,
    /// Use this order instead of the selected one.
    pub order: Option<i64>,
}

/// `[reliability]`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawReliability {
    /// The response f of g(x) = f(x) - f_allow.
    pub response: String,
    /// f_allow, in the unit of the response.
    pub allowable: f64,
    /// `"distribution"` (default) or the model's reference moments (`"table3"` for the PaQuad).
    pub moments: Option<String>,
    /// `"exact"` (default) or `"fosm"`: which moments rank and export.
    pub method: Option<MomentMethod>,
    /// Monte Carlo check size (0: none; default 100000).
    pub monte_carlo: Option<usize>,
}

/// `[export]`.
#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawExport {
    /// Export the N highest-ranked parameters.
    pub top: Option<usize>,
    /// Export the parameters whose index is at least this.
    pub min_index: Option<f64>,
    /// `"global"` (eq. (46) as printed), `"mean"` (default, the paper's Table 5), `"variance"`, or
    /// their unit-free forms `"mean_scaled_sd"`, `"variance_scaled_sd"`, `"global_scaled_sd"`,
    /// `"mean_scaled_mean"`, `"variance_scaled_mean"`, `"global_scaled_mean"` (`doe::scaled`).
    pub ranking: Option<RankBy>,
}

// ---------------------------------------------------------------------------------------------
// Validated form
// ---------------------------------------------------------------------------------------------

/// The distribution of one parameter (physical units): the design space's own type.
pub type DistributionSpec = crate::doe::Distribution;

/// One varied parameter.
#[derive(Debug, Clone, PartialEq)]
pub struct ParameterSpec {
    /// Name (a name the model knows, or a formula variable).
    pub name: String,
    /// Unit.
    pub unit: String,
    /// Nominal value.
    pub nominal: f64,
    /// Distribution.
    pub distribution: DistributionSpec,
    /// The model's reference variance of the parameter, if it has one (unit^2).
    pub reference_variance: Option<f64>,
}

/// The model of a study: the validated `[model]` table of its kind. Two are equal when they are
/// of one kind with the same settings.
#[derive(Debug, Clone)]
pub struct StudyModel(pub std::sync::Arc<dyn ModelSetup>);

impl PartialEq for StudyModel {
    fn eq(&self, other: &Self) -> bool {
        format!("{:?}", self.0) == format!("{:?}", other.0)
    }
}

impl std::ops::Deref for StudyModel {
    type Target = dyn ModelSetup;
    fn deref(&self) -> &Self::Target {
        self.0.as_ref()
    }
}

/// Source of the input moments of the reliability analysis.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MomentsSource {
    /// Mean and variance of each parameter's distribution.
    Distribution,
    /// Mean = nominal, variance = the model's reference variance of each parameter (the
    /// PaQuad's is the paper's Table 3 column, `moments = "table3"`).
    Reference,
}

/// One set of design points: the training or the validation set of an order.
#[derive(Debug, Clone, PartialEq)]
pub struct SetSpec {
    /// `train_2`, `val_2`, ...
    pub name: String,
    /// Order it belongs to.
    pub order: u8,
    /// True for a training set.
    pub training: bool,
    /// Number of points.
    pub size: usize,
}

/// `[design]`, validated.
#[derive(Debug, Clone, PartialEq)]
pub struct DesignSpec {
    /// Sampler.
    pub sampler: SamplerKind,
    /// Iterations of the optimizing samplers.
    pub iterations: usize,
    /// The sets, in design order (train then validation, by increasing order).
    pub sets: Vec<SetSpec>,
}

/// `[surrogate]`, validated.
#[derive(Debug, Clone, PartialEq)]
pub struct SurrogateSpec {
    /// Orders, increasing.
    pub orders: Vec<u8>,
    /// Selection rule.
    pub selection: OrderSelection,
    /// Override of the selected order.
    pub order: Option<u8>,
}

/// `[reliability]`, validated.
#[derive(Debug, Clone, PartialEq)]
pub struct ReliabilitySpec {
    /// Response name.
    pub response: String,
    /// Its position in the model's responses.
    pub response_index: usize,
    /// f_allow.
    pub allowable: f64,
    /// Moments source.
    pub moments: MomentsSource,
    /// The name the study file gave the moments (`distribution`, `table3`, ...).
    pub moments_name: String,
    /// Method used for ranking and export.
    pub method: MomentMethod,
    /// Monte Carlo size (0 = none).
    pub monte_carlo: usize,
}

/// `[export]`, validated.
#[derive(Debug, Clone, PartialEq)]
pub struct ExportSpec {
    /// Top N.
    pub top: Option<usize>,
    /// Minimum index.
    pub min_index: Option<f64>,
    /// Ranking.
    pub ranking: RankBy,
}

/// A validated study file.
#[derive(Debug, Clone, PartialEq)]
pub struct StudyConfig {
    /// The file it came from.
    pub path: PathBuf,
    /// Its text (copied into the results directory).
    pub text: String,
    /// Study name.
    pub name: String,
    /// Master seed.
    pub seed: u64,
    /// Description.
    pub description: String,
    /// Model.
    pub model: StudyModel,
    /// Response names of the model.
    pub responses: Vec<String>,
    /// Varied parameters, in design order.
    pub parameters: Vec<ParameterSpec>,
    /// Design.
    pub design: DesignSpec,
    /// Surrogates.
    pub surrogate: SurrogateSpec,
    /// Reliability and sensitivity (absent: none).
    pub reliability: Option<ReliabilitySpec>,
    /// Export.
    pub export: ExportSpec,
}

/// Number of terms of the response surface of `order` in `dim` variables (paper eqs.
/// (36)-(39): 21/231/251/271 for 20 variables).
pub fn n_terms(order: u8, dim: usize) -> usize {
    match order {
        1 => 1 + dim,
        2 => 1 + 2 * dim + dim * (dim.saturating_sub(1)) / 2,
        3 => 1 + 3 * dim + dim * (dim.saturating_sub(1)) / 2,
        _ => 1 + 4 * dim + dim * (dim.saturating_sub(1)) / 2,
    }
}

impl StudyConfig {
    /// Read and validate a study file.
    pub fn load(path: &Path) -> Result<Self, ConfigError> {
        let text = std::fs::read_to_string(path).map_err(|e| ConfigError {
            file: path.display().to_string(),
            line: 0,
            location: String::new(),
            message: format!("cannot read the study file: {e}"),
        })?;
        Self::parse(path, &text)
    }

    /// Validate a study file's text (`path` names it in errors).
    pub fn parse(path: &Path, text: &str) -> Result<Self, ConfigError> {
        let loc = Locator { file: path.display().to_string(), path, text };
        let raw: RawStudyFile = toml::from_str(text).map_err(|e| loc.from_toml(&e))?;
        validate(path, text, &loc, raw)
    }

    /// Number of varied parameters.
    pub fn dim(&self) -> usize {
        self.parameters.len()
    }

    /// Total number of design points.
    pub fn n_points(&self) -> usize {
        self.design.sets.iter().map(|s| s.size).sum()
    }

    /// The varied parameters' names and nominal values, in design order.
    pub fn nominal_parameters(&self) -> Vec<(String, f64)> {
        self.parameters.iter().map(|p| (p.name.clone(), p.nominal)).collect()
    }
}

fn positive(loc: &Locator, section: &str, key: &str, v: f64) -> Result<f64, ConfigError> {
    if !(v.is_finite() && v > 0.0) {
        return Err(loc.err(section, key, format!("must be > 0, got {v}")));
    }
    Ok(v)
}

impl Locator<'_> {
    /// A model's error, placed in the file.
    fn model_err(&self, e: ModelConfigError) -> ConfigError {
        match e {
            ModelConfigError::Toml(e) => self.from_toml(&e),
            ModelConfigError::Field { section, key, message } => self.err(&section, &key, message),
        }
    }
}

fn validate(path: &Path, text: &str, loc: &Locator, raw: RawStudyFile) -> Result<StudyConfig, ConfigError> {
    let name = validate_study(loc, &raw.study)?;
    let model = validate_model(loc, text, &raw.model)?;
    let parameters = validate_parameters(loc, model.as_ref(), &raw.parameters)?;
    // The nominal design must make sense to the model (e.g. every pose reachable): a pose that
    // is not is a mistake in the study file, not a failed sample.
    let nominal: Vec<(String, f64)> = parameters.iter().map(|p| (p.name.clone(), p.nominal)).collect();
    model.check(&nominal).map_err(|e| loc.model_err(e))?;
    let responses = model.response_names();
    let surrogate = validate_surrogate(loc, &raw.surrogate)?;
    let design = validate_design(loc, &raw.design, &raw.surrogate, &surrogate, parameters.len())?;
    let reliability = match &raw.reliability {
        None => None,
        Some(r) => Some(validate_reliability(loc, r, model.as_ref(), &responses, &parameters)?),
    };
    let export = validate_export(loc, &raw.export)?;
    Ok(StudyConfig {
        path: path.to_path_buf(),
        text: text.to_string(),
        name,
        seed: raw.study.seed,
        description: raw.study.description.clone(),
        model: StudyModel(model.into()),
        responses,
        parameters,
        design,
        surrogate,
        reliability,
        export,
    })
}

/// `[study]`: the name must name a directory.
fn validate_study(loc: &Locator, raw: &RawStudy) -> Result<String, ConfigError> {
    let name = raw.name.trim().to_string();
    if name.is_empty() || name.contains(['/', '\\']) || name == "." || name == ".." {
        return Err(loc.err("study", "name", format!("must be a non-empty name without slashes, got {:?}", raw.name)));
    }
    Ok(name)
}

/// `[model]`: the registered kind named by `kind` parses its own table.
fn validate_model(loc: &Locator, text: &str, raw: &toml::Table) -> Result<Box<dyn ModelSetup>, ConfigError> {
    let kinds: Vec<String> = models::registry().iter().map(|k| format!("{:?}", k.name())).collect();
    let name = match raw.get("kind") {
        Some(toml::Value::String(s)) => s.as_str(),
        Some(other) => return Err(loc.err("model", "kind", format!("must be a string, got {}", other.type_str()))),
        None => return Err(loc.err("model", "", format!("missing field `kind` (one of {})", kinds.join(", ")))),
    };
    let kind = models::kind(name)
        .ok_or_else(|| loc.err("model", "kind", format!("must be one of {}, got {name:?}", kinds.join(", "))))?;
    if raw.contains_key("tracking") && !kind.gives_modes() {
        return Err(loc.err(
            "model.tracking",
            "",
            format!("the {name} model gives no mode shapes, so it cannot track modes (kind = \"paquad\" can)"),
        ));
    }
    kind.parse(text, &models::ModelContext::for_study(loc.path)).map_err(|e| loc.model_err(e))
}

/// `[parameters]`: the varied parameters, their units, nominal values and distributions.
fn validate_parameters(
    loc: &Locator,
    model: &dyn ModelSetup,
    rp: &RawParameters,
) -> Result<Vec<ParameterSpec>, ConfigError> {
    let rel = match rp.relative_range {
        Some(r) => {
            if !(r.is_finite() && r > 0.0 && r < 1.0) {
                return Err(loc.err("parameters", "relative_range", format!("must be in (0, 1), got {r}")));
            }
            r
        }
        None => 0.1,
    };
    let known = model.known_parameters();
    let names: Vec<String> = match (&rp.include, &known) {
        (Some(list), _) => list.clone(),
        (None, Some(k)) => k.names.clone(),
        (None, None) => rp.overrides.keys().cloned().collect(),
    };
    if names.is_empty() {
        return Err(loc.err("parameters", "include", "needs at least one parameter"));
    }
    let is_known = |n: &str| known.as_ref().is_none_or(|k| k.names.iter().any(|m| m == n));
    for (i, n) in names.iter().enumerate() {
        if names[..i].contains(n) {
            return Err(loc.err("parameters", "include", format!("duplicate parameter {n:?}")));
        }
        if let (false, Some(k)) = (is_known(n), &known) {
            return Err(loc.err(
                "parameters",
                "include",
                format!("unknown parameter {n:?} ({} are {})", k.label, k.names.join(", ")),
            ));
        }
    }
    for k in rp.overrides.keys() {
        if !names.contains(k) {
            let why = if is_known(k) { "parameter not in `include`" } else { "unknown parameter" };
            return Err(loc.err(&format!("parameters.overrides.{k}"), "", format!("{why} {k:?}")));
        }
    }
    let mut parameters = Vec::new();
    for n in &names {
        let o = rp.overrides.get(n).cloned().unwrap_or_default();
        parameters.push(validate_parameter(loc, n, &o, model.parameter_info(n), rel)?);
    }
    Ok(parameters)
}

/// `[parameters.overrides.NAME]` of one parameter (`info`: what the model knows of it; `rel`:
/// the default relative range).
fn validate_parameter(
    loc: &Locator,
    n: &str,
    o: &RawParameter,
    info: models::ParameterInfo,
    rel: f64,
) -> Result<ParameterSpec, ConfigError> {
    let section = format!("parameters.overrides.{n}");
    for (k, v) in [
        ("nominal", o.nominal),
        ("lower", o.lower),
        ("upper", o.upper),
        ("mean", o.mean),
        ("std_dev", o.std_dev),
        ("relative_range", o.relative_range),
    ] {
        if let Some(v) = v {
            if !v.is_finite() {
                return Err(loc.err(&section, k, format!("must be finite, got {v}")));
            }
        }
    }
    let kind = o.distribution.clone().unwrap_or_else(|| "uniform".into());
    let (nominal, distribution) = match kind.as_str() {
        "uniform" => uniform_parameter(loc, &section, n, o, info.nominal, rel)?,
        "normal" => {
            if o.lower.is_some() || o.upper.is_some() || o.relative_range.is_some() {
                return Err(loc.err(
                    &section,
                    if o.lower.is_some() {
                        "lower"
                    } else if o.upper.is_some() {
                        "upper"
                    } else {
                        "relative_range"
                    },
                    "a normal parameter takes mean/std_dev, not bounds",
                ));
            }
            let mean = match o.mean.or(o.nominal).or(info.nominal) {
                Some(m) => m,
                None => return Err(loc.err(&section, "mean", "missing")),
            };
            let sd = match o.std_dev {
                Some(s) => positive(loc, &section, "std_dev", s)?,
                None => return Err(loc.err(&section, "std_dev", "missing (a normal parameter needs std_dev)")),
            };
            (o.nominal.unwrap_or(mean), DistributionSpec::Normal { mean, std_dev: sd })
        }
        other => {
            return Err(loc.err(&section, "distribution", format!("must be \"uniform\" or \"normal\", got {other:?}")))
        }
    };
    if let Some(what) = &info.positive {
        // Every value the design can take must be positive (a normal is sampled over its whole
        // range, so its mean must be at least 6 standard deviations above 0, the coded range's
        // edge being 3).
        let (key, low) = match distribution {
            DistributionSpec::Uniform { lower, .. } => (if o.lower.is_some() { "lower" } else { "nominal" }, lower),
            DistributionSpec::Normal { mean, std_dev } => {
                (if o.mean.is_some() { "mean" } else { "std_dev" }, mean - 6.0 * std_dev)
            }
        };
        if nominal <= 0.0 {
            return Err(loc.err(&section, "nominal", format!("{n} is {what} and must be > 0, got {nominal}")));
        }
        if low <= 0.0 {
            return Err(loc.err(
                &section,
                key,
                format!("{n} is {what}: its range must stay > 0, but it reaches {low}"),
            ));
        }
    }
    let unit = o.unit.clone().or(info.unit).unwrap_or_default();
    Ok(ParameterSpec { name: n.to_string(), unit, nominal, distribution, reference_variance: info.reference_variance })
}

/// A uniform parameter: bounds, or a relative range around the nominal value.
fn uniform_parameter(
    loc: &Locator,
    section: &str,
    n: &str,
    o: &RawParameter,
    model_nominal: Option<f64>,
    rel: f64,
) -> Result<(f64, DistributionSpec), ConfigError> {
    if o.mean.is_some() || o.std_dev.is_some() {
        return Err(loc.err(
            section,
            if o.mean.is_some() { "mean" } else { "std_dev" },
            "a uniform parameter takes lower/upper or relative_range, not mean/std_dev",
        ));
    }
    match (o.lower, o.upper) {
        (Some(lo), Some(hi)) => {
            if o.relative_range.is_some() {
                return Err(loc.err(section, "relative_range", "give either lower/upper or relative_range, not both"));
            }
            if lo >= hi {
                return Err(loc.err(section, "lower", format!("lower must be < upper, got lower {lo} >= upper {hi}")));
            }
            let nom = o.nominal.or(model_nominal).unwrap_or(0.5 * (lo + hi));
            Ok((nom, DistributionSpec::Uniform { lower: lo, upper: hi }))
        }
        (Some(_), None) => Err(loc.err(section, "upper", "missing (lower is given)")),
        (None, Some(_)) => Err(loc.err(section, "lower", "missing (upper is given)")),
        (None, None) => {
            let nom = match o.nominal.or(model_nominal) {
                Some(v) => v,
                None => {
                    return Err(loc.err(
                        section,
                        "nominal",
                        format!("parameter {n:?} needs lower/upper, or a nominal value with a relative range"),
                    ))
                }
            };
            let r = match o.relative_range {
                Some(r) if !(r > 0.0 && r < 1.0) => {
                    return Err(loc.err(section, "relative_range", format!("must be in (0, 1), got {r}")))
                }
                Some(r) => r,
                None => rel,
            };
            if nom == 0.0 {
                return Err(loc.err(
                    section,
                    "nominal",
                    "a relative range around a nominal value of 0 is empty: give lower/upper",
                ));
            }
            let (a, b) = (nom * (1.0 - r), nom * (1.0 + r));
            Ok((nom, DistributionSpec::Uniform { lower: a.min(b), upper: a.max(b) }))
        }
    }
}

/// `[surrogate]`: the orders, in increasing order, and the selection.
fn validate_surrogate(loc: &Locator, rs: &RawSurrogate) -> Result<SurrogateSpec, ConfigError> {
    let mut orders: Vec<u8> = Vec::new();
    for &o in rs.orders.as_deref().unwrap_or(&[1, 2]) {
        if !(1..=4).contains(&o) {
            return Err(loc.err("surrogate", "orders", format!("orders are 1 to 4 (paper eqs. (36)-(39)), got {o}")));
        }
        if orders.contains(&(o as u8)) {
            return Err(loc.err("surrogate", "orders", format!("duplicate order {o}")));
        }
        orders.push(o as u8);
    }
    if orders.is_empty() {
        return Err(loc.err("surrogate", "orders", "needs at least one order"));
    }
    orders.sort_unstable();
    let order = match rs.order {
        None => None,
        Some(o) if (1..=4).contains(&o) && orders.contains(&(o as u8)) => Some(o as u8),
        Some(o) => {
            return Err(loc.err("surrogate", "order", format!("must be one of the fitted orders {orders:?}, got {o}")))
        }
    };
    Ok(SurrogateSpec { orders, selection: rs.selection.unwrap_or(OrderSelection::Paper), order })
}

/// `[design]`: the sampler and the size of every set (`rs`: the orders as the file gives them,
/// which the explicit sizes follow).
fn validate_design(
    loc: &Locator,
    rd: &RawDesign,
    rs: &RawSurrogate,
    surrogate: &SurrogateSpec,
    dim: usize,
) -> Result<DesignSpec, ConfigError> {
    let sampler = rd.sampler.unwrap_or(SamplerKind::Lhs);
    let iterations = rd.iterations.unwrap_or(1000);
    if iterations == 0 && sampler != SamplerKind::Lhs {
        return Err(loc.err("design", "iterations", "must be > 0, got 0"));
    }
    let tf = positive(loc, "design", "train_factor", rd.train_factor.unwrap_or(2.0))?;
    let vf = positive(loc, "design", "validation_factor", rd.validation_factor.unwrap_or(1.0))?;
    let orders = &surrogate.orders;
    let given_orders: Vec<u8> = rs.orders.as_deref().unwrap_or(&[1, 2]).iter().map(|&o| o as u8).collect();
    let sizes = |key: &str, given: &Option<Vec<usize>>, factor: f64| -> Result<Vec<usize>, ConfigError> {
        match given {
            Some(v) => {
                if v.len() != given_orders.len() {
                    return Err(loc.err(
                        "design",
                        key,
                        format!(
                            "needs one size per order of [surrogate] orders ({}), got {}",
                            given_orders.len(),
                            v.len()
                        ),
                    ));
                }
                if let Some(z) = v.iter().find(|&&n| n == 0) {
                    return Err(loc.err("design", key, format!("sizes must be > 0, got {z}")));
                }
                // Re-order to the sorted orders.
                Ok(orders.iter().map(|o| v[given_orders.iter().position(|g| g == o).unwrap()]).collect())
            }
            None => Ok(orders.iter().map(|&o| ((factor * n_terms(o, dim) as f64).ceil() as usize).max(1)).collect()),
        }
    };
    let ntrain = sizes("train_size", &rd.train_size, tf)?;
    let nval = sizes("validation_size", &rd.validation_size, vf)?;
    // A training set smaller than its order's number of terms cannot be fitted: refuse it before
    // anything is evaluated (failed samples can still leave an order with too few points: that
    // order is then skipped, with a note).
    for (k, &o) in orders.iter().enumerate() {
        let p = n_terms(o, dim);
        if ntrain[k] < p {
            let key = if rd.train_size.is_some() { "train_size" } else { "train_factor" };
            return Err(loc.err(
                "design",
                key,
                format!(
                    "order {o} of [surrogate] orders has {p} terms in {dim} parameters, so its training set needs at \
                     least {p} points, got {}; raise [design] {key} or remove order {o} from [surrogate] orders",
                    ntrain[k]
                ),
            ));
        }
    }
    let mut sets = Vec::new();
    for (k, &o) in orders.iter().enumerate() {
        sets.push(SetSpec { name: format!("train_{o}"), order: o, training: true, size: ntrain[k] });
        sets.push(SetSpec { name: format!("val_{o}"), order: o, training: false, size: nval[k] });
    }
    // Checked sums: huge sizes (explicit, or from a huge factor, the cast saturating at
    // usize::MAX) must not wrap around below the limit.
    let sum = |v: &[usize]| v.iter().try_fold(0usize, |a, &n| a.checked_add(n));
    let (train_total, val_total) = (sum(&ntrain), sum(&nval));
    let total = train_total.zip(val_total).and_then(|(a, b)| a.checked_add(b));
    if total.is_none_or(|t| t > 100_000_000) {
        // Name the field that makes the design too big.
        let key = match (
            train_total.unwrap_or(usize::MAX) >= val_total.unwrap_or(usize::MAX),
            rd.train_size.is_some(),
            rd.validation_size.is_some(),
        ) {
            (true, true, _) => "train_size",
            (true, false, _) => "train_factor",
            (false, _, true) => "validation_size",
            (false, _, false) => "validation_factor",
        };
        let total = total.map_or_else(|| format!("more than {}", usize::MAX), |t| t.to_string());
        return Err(loc.err("design", key, format!("the design has {total} points; at most 100000000")));
    }
    Ok(DesignSpec { sampler, iterations, sets })
}

/// `[reliability]`: the response, f_allow, the input moments and the method.
fn validate_reliability(
    loc: &Locator,
    r: &RawReliability,
    model: &dyn ModelSetup,
    responses: &[String],
    parameters: &[ParameterSpec],
) -> Result<ReliabilitySpec, ConfigError> {
    let idx = responses.iter().position(|n| *n == r.response).ok_or_else(|| {
        loc.err(
            "reliability",
            "response",
            format!("unknown response {:?} (the model's responses are {})", r.response, responses.join(", ")),
        )
    })?;
    if !r.allowable.is_finite() {
        return Err(loc.err("reliability", "allowable", format!("must be finite, got {}", r.allowable)));
    }
    let moments_name = r.moments.clone().unwrap_or_else(|| "distribution".into());
    let reference = model.reference_moments();
    let moments = if moments_name == "distribution" {
        MomentsSource::Distribution
    } else if Some(moments_name.as_str()) == reference {
        if let Some(p) = parameters.iter().find(|p| p.reference_variance.is_none()) {
            return Err(loc.err(
                "reliability",
                "moments",
                format!("{moments_name:?} needs parameters with reference moments, but {:?} has none", p.name),
            ));
        }
        MomentsSource::Reference
    } else {
        let allowed = match reference {
            Some(name) => format!("\"distribution\" or {name:?}"),
            None => "\"distribution\" (this model has no reference moments)".to_string(),
        };
        return Err(loc.err("reliability", "moments", format!("must be {allowed}, got {moments_name:?}")));
    };
    let mc = r.monte_carlo.unwrap_or(100_000);
    if mc > 100_000_000 {
        return Err(loc.err("reliability", "monte_carlo", format!("at most 100000000, got {mc}")));
    }
    Ok(ReliabilitySpec {
        response: r.response.clone(),
        response_index: idx,
        allowable: r.allowable,
        moments,
        moments_name,
        method: r.method.unwrap_or(MomentMethod::Exact),
        monte_carlo: mc,
    })
}

/// `[export]`: which ranked parameters are exported.
fn validate_export(loc: &Locator, re: &RawExport) -> Result<ExportSpec, ConfigError> {
    if re.top.is_some() && re.min_index.is_some() {
        return Err(loc.err("export", "min_index", "give either top or min_index, not both"));
    }
    if re.top == Some(0) {
        return Err(loc.err("export", "top", "must be > 0, got 0"));
    }
    if let Some(m) = re.min_index {
        if !(m.is_finite() && m >= 0.0) {
            return Err(loc.err("export", "min_index", format!("must be >= 0, got {m}")));
        }
    }
    Ok(ExportSpec { top: re.top, min_index: re.min_index, ranking: re.ranking.unwrap_or(RankBy::Mean) })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(text: &str) -> Result<StudyConfig, ConfigError> {
        StudyConfig::parse(Path::new("s.toml"), text)
    }

    const BASE: &str = "[study]\nname = \"t\"\nseed = 1\n\n[model]\nkind = \"paquad\"\n";

    #[test]
    fn defaults_are_the_paper_setup() {
        let c = parse(BASE).unwrap();
        assert_eq!(c.dim(), 20);
        assert_eq!(c.surrogate.orders, vec![1, 2]);
        assert_eq!(c.design.sets[0].size, 42);
        assert_eq!(c.design.sets[1].size, 21);
        assert_eq!(c.design.sets[2].size, 462);
        assert_eq!(c.design.sets[3].size, 231);
        // +-10 % uniform around the Table 3 mean.
        let p = &c.parameters[0];
        assert_eq!(p.name, "d_sc");
        match p.distribution {
            DistributionSpec::Uniform { lower, upper } => {
                assert!((lower - 0.0225).abs() < 1e-15 && (upper - 0.0275).abs() < 1e-15)
            }
            _ => panic!(),
        }
        assert_eq!([n_terms(1, 20), n_terms(2, 20), n_terms(3, 20), n_terms(4, 20)], [21, 231, 251, 271]);
    }

    #[test]
    fn errors_name_file_line_field() {
        let e = parse(&format!("{BASE}\n[design]\ntrain_factor = -1\n")).unwrap_err();
        assert_eq!(e.to_string(), "s.toml:9: [design] train_factor: must be > 0, got -1");
        let e = parse(&format!("{BASE}\n[design]\nbogus = 3\n")).unwrap_err();
        assert_eq!(e.line, 9);
        assert!(e.to_string().contains("bogus"), "{e}");
        let e = parse(&format!("{BASE}\n[design]\ntrain_factor = \"x\"\n")).unwrap_err();
        assert_eq!(e.line, 9);
        assert!(e.to_string().contains("train_factor"), "{e}");
        let e = parse(&format!("{BASE}\n[parameters]\ninclude = [\"d_sc\", \"nope\"]\n")).unwrap_err();
        assert_eq!(e.line, 9);
        assert!(e.to_string().contains("nope"), "{e}");
        let e = parse(&format!("{BASE}\n[parameters.overrides.l_b]\nlower = 2.0\nupper = 1.0\n")).unwrap_err();
        assert_eq!(e.line, 9);
        assert!(e.to_string().contains("[parameters.overrides.l_b] lower"), "{e}");
    }

    #[test]
    fn design_sizes_that_overflow_are_errors() {
        // Found while fuzzing: the unchecked sum of the set sizes wrapped around below the limit.
        let big = i64::MAX;
        let e = parse(&format!(
            "{BASE}\n[surrogate]\norders = [1, 2]\n[design]\ntrain_size = [{big}, {big}]\nvalidation_size = [1, 1]\n"
        ))
        .unwrap_err();
        assert!(
            e.to_string().contains(&format!("[design] train_size: the design has more than {} points", usize::MAX)),
            "{e}"
        );
        let e = parse(&format!("{BASE}\n[surrogate]\norders = [1, 2]\n[design]\ntrain_factor = 1e300\n")).unwrap_err();
        assert_eq!(e.line, 11, "{e}");
        assert!(e.to_string().contains("[design] train_factor: the design has more than"), "{e}");
        let e = parse(&format!("{BASE}\n[design]\nvalidation_size = [100000000, 1]\n")).unwrap_err();
        assert!(
            e.to_string().contains("[design] validation_size: the design has 100000505 points; at most 100000000"),
            "{e}"
        );
    }

    #[test]
    fn expression_model() {
        let t = "[study]\nname = \"e\"\nseed = 3\n[model]\nkind = \"expression\"\nresponses = { y = \"a + 2*b\" }\n\
                 [parameters]\ninclude = [\"b\", \"a\"]\n[parameters.overrides.a]\nlower = 0\nupper = 1\n\
                 [parameters.overrides.b]\ndistribution = \"normal\"\nmean = 2\nstd_dev = 0.5\n";
        let c = parse(t).unwrap();
        assert_eq!(c.parameters[0].name, "b");
        assert_eq!(c.parameters[0].distribution, DistributionSpec::Normal { mean: 2.0, std_dev: 0.5 });
        assert_eq!(c.responses, vec!["y"]);
        let bad = t.replace("a + 2*b", "a + 2*c");
        let e = parse(&bad).unwrap_err();
        assert_eq!(e.line, 6, "{e}");
    }
}
