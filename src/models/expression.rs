//! Closed-form models: responses given as formulas of the parameters (study files'
//! `[model] kind = "expression"`), parsed once with `exmex` and evaluated many times.

use exmex::prelude::*;
use serde::Deserialize;

use super::{
    check_finite, BuildContext, EvalError, KnownParameters, Model, ModelConfigError, ModelContext, ModelKind,
    ModelSetup, ParameterInfo,
};

/// Why a formula could not be turned into a model.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ExpressionError {
    /// exmex could not parse the formula.
    #[error("response {response}: cannot parse formula {formula:?}: {message}")]
    Parse {
        /// Response name.
        response: String,
        /// The formula text.
        formula: String,
        /// The parser's message.
        message: String,
    },
    /// The formula uses a variable that is not a parameter of the study.
    #[error("response {response}: unknown variable {variable:?} (parameters: {known})")]
    UnknownVariable {
        /// Response name.
        response: String,
        /// The variable.
        variable: String,
        /// The parameter names, comma-separated.
        known: String,
    },
    /// No responses were given.
    #[error("an expression model needs at least one response")]
    Empty,
}

struct Formula {
    name: String,
    expr: FlatEx<f64>,
    /// For each of the formula's variables (exmex orders them alphabetically), the position of
    /// that parameter in the parameter vector.
    positions: Vec<usize>,
}

/// A model whose responses are closed-form formulas of the parameters. Variables are the
/// parameter names; the usual operators (`+ - * / ^`), functions (`sin`, `cos`, `exp`, `ln`,
/// `sqrt`, `abs`, ...) and constants (`PI`, `E`) of exmex are available.
pub struct ExpressionModel {
    parameters: Vec<String>,
    formulas: Vec<Formula>,
}

impl std::fmt::Debug for ExpressionModel {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ExpressionModel")
            .field("parameters", &self.parameters)
            .field("responses", &self.formulas.iter().map(|r| &r.name).collect::<Vec<_>>())
            .finish()
    }
}

impl ExpressionModel {
    /// Parse the formulas `responses` (name, formula) over the parameters `parameters` (the
    /// order of the parameter vector). Every variable must be a parameter name.
    pub fn new(parameters: &[String], responses: &[(String, String)]) -> Result<Self, ExpressionError> {
        if responses.is_empty() {
            return Err(ExpressionError::Empty);
        }
        let mut formulas = Vec::with_capacity(responses.len());
        for (name, text) in responses {
            let expr = exmex::parse::<f64>(text).map_err(|e| ExpressionError::Parse {
                response: name.clone(),
                formula: text.clone(),
                message: e.to_string(),
            })?;
            let mut positions = Vec::new();
            for v in expr.var_names() {
                match parameters.iter().position(|p| p == v) {
                    Some(i) => positions.push(i),
                    None => {
                        return Err(ExpressionError::UnknownVariable {
                            response: name.clone(),
                            variable: v.clone(),
                            known: parameters.join(", "),
                        })
                    }
                }
            }
            formulas.push(Formula { name: name.clone(), expr, positions });
        }
        Ok(ExpressionModel { parameters: parameters.to_vec(), formulas })
    }

    /// The parameter names, in the order of the parameter vector.
    pub fn parameters(&self) -> &[String] {
        &self.parameters
    }
}

impl Model for ExpressionModel {
    fn response_names(&self) -> Vec<String> {
        self.formulas.iter().map(|f| f.name.clone()).collect()
    }

    fn evaluate(&self, x: &[f64]) -> Result<Vec<f64>, EvalError> {
        if x.len() != self.parameters.len() {
            return Err(EvalError::Dimension { expected: self.parameters.len(), got: x.len() });
        }
        let mut vars = Vec::new();
        let mut y = Vec::with_capacity(self.formulas.len());
        for f in &self.formulas {
            vars.clear();
            vars.extend(f.positions.iter().map(|&i| x[i]));
            let v = f.expr.eval(&vars).map_err(|e| EvalError::Model(format!("response {}: {}", f.name, e)))?;
            y.push(v);
        }
        check_finite(&self.response_names(), y)
    }
}

/// `[model] kind = "expression"`.
pub struct ExpressionKind;

/// The expression model's `[model]` table as serde reads it.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawExpressionModel {
    #[allow(dead_code)]
    kind: String,
    /// Not allowed (a PaQuad field), named in the error.
    poses: Option<toml::Value>,
    /// `name = "formula"`.
    responses: Option<toml::Value>,
}

/// A validated expression `[model]` table: (name, formula) in alphabetical order of name.
#[derive(Debug, Clone, PartialEq)]
pub struct ExpressionSetup {
    /// (name, formula).
    pub responses: Vec<(String, String)>,
}

impl ModelKind for ExpressionKind {
    fn name(&self) -> &'static str {
        "expression"
    }

    fn parse(&self, study_text: &str, _ctx: &ModelContext) -> Result<Box<dyn ModelSetup>, ModelConfigError> {
        let raw: RawExpressionModel = super::model_table(study_text)?;
        if raw.poses.is_some() {
            return Err(ModelConfigError::model("poses", "an expression model has no poses"));
        }
        let table = match raw.responses {
            Some(toml::Value::Table(t)) => t,
            Some(other) => {
                return Err(ModelConfigError::model(
                    "responses",
                    format!("an expression model takes a table name = \"formula\", got {}", other.type_str()),
                ))
            }
            None => {
                return Err(ModelConfigError::model(
                    "responses",
                    "an expression model needs responses = { name = \"formula\" }",
                ))
            }
        };
        let mut responses = Vec::new();
        for (k, v) in &table {
            match v.as_str() {
                Some(f) => responses.push((k.clone(), f.to_string())),
                None => {
                    return Err(ModelConfigError::Field {
                        section: "model.responses".into(),
                        key: k.clone(),
                        message: format!("formula must be a string, got {}", v.type_str()),
                    })
                }
            }
        }
        if responses.is_empty() {
            return Err(ModelConfigError::model("responses", "needs at least one response"));
        }
        Ok(Box::new(ExpressionSetup { responses }))
    }
}

impl ExpressionSetup {
    fn model(&self, parameters: &[(String, f64)]) -> Result<ExpressionModel, ModelConfigError> {
        let names: Vec<String> = parameters.iter().map(|(n, _)| n.clone()).collect();
        ExpressionModel::new(&names, &self.responses).map_err(|e| {
            let key = match &e {
                ExpressionError::Parse { response, .. } | ExpressionError::UnknownVariable { response, .. } => {
                    response.clone()
                }
                ExpressionError::Empty => String::new(),
            };
            ModelConfigError::Field { section: "model.responses".into(), key, message: e.to_string() }
        })
    }
}

impl ModelSetup for ExpressionSetup {
    fn kind(&self) -> &'static str {
        "expression"
    }

    fn response_names(&self) -> Vec<String> {
        self.responses.iter().map(|(n, _)| n.clone()).collect()
    }

    /// Any name: the study's parameters are the formulas' variables.
    fn known_parameters(&self) -> Option<KnownParameters> {
        None
    }

    fn parameter_info(&self, _name: &str) -> ParameterInfo {
        ParameterInfo::default()
    }

    /// Every formula parses and uses only the study's parameters.
    fn check(&self, parameters: &[(String, f64)]) -> Result<(), ModelConfigError> {
        self.model(parameters).map(|_| ())
    }

    fn build(&self, parameters: &[(String, f64)], _ctx: &BuildContext) -> Result<Box<dyn Model>, ModelConfigError> {
        Ok(Box::new(self.model(parameters)?))
    }

    fn describe(&self) -> Vec<(String, String)> {
        self.responses.iter().map(|(n, f)| (format!("response {n}"), f.clone())).collect()
    }
}

/// Analytic test functions with known answers, as formulas for [`ExpressionModel`] (the study
/// files in `studies/analytic/` use the same formulas).
pub mod analytic {
    /// The Ishigami function `sin(x1) + a sin(x2)^2 + b x3^4 sin(x1)` over `x_i ~ U(-pi, pi)`:
    /// mean `a/2`, variance `a^2/8 + b pi^4/5 + b^2 pi^8/18 + 1/2` (Ishigami & Homma 1990).
    pub fn ishigami(a: f64, b: f64) -> String {
        format!("sin(x1) + {a} * sin(x2)^2 + {b} * x3^4 * sin(x1)")
    }

    /// A polynomial `sum_k c_k prod_i x_i^{e_ki}` as a formula (terms given as coefficient and
    /// exponent list over the named variables): a linear or quadratic polynomial is exactly
    /// representable by the response surface of that order, so its fit must recover it.
    pub fn polynomial(names: &[&str], terms: &[(f64, Vec<u32>)]) -> String {
        let mut parts = Vec::new();
        for (c, exps) in terms {
            let mut s = format!("({c})");
            for (n, e) in names.iter().zip(exps) {
                match e {
                    0 => {}
                    1 => s.push_str(&format!(" * {n}")),
                    _ => s.push_str(&format!(" * {n}^{e}")),
                }
            }
            parts.push(s);
        }
        if parts.is_empty() {
            "0".to_string()
        } else {
            parts.join(" + ")
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn names(v: &[&str]) -> Vec<String> {
        v.iter().map(|s| s.to_string()).collect()
    }

    #[test]
    fn evaluates_by_parameter_name_not_alphabet() {
        // Parameters in non-alphabetical order: b first.
        let m =
            ExpressionModel::new(&names(&["b", "a"]), &[("y".into(), "a - 2*b".into()), ("z".into(), "b^2".into())])
                .unwrap();
        assert_eq!(m.evaluate(&[3.0, 10.0]).unwrap(), vec![4.0, 9.0]);
        assert_eq!(m.response_names(), names(&["y", "z"]));
    }

    #[test]
    fn unknown_variable_and_parse_errors() {
        let e = ExpressionModel::new(&names(&["a"]), &[("y".into(), "a + c".into())]).unwrap_err();
        assert!(matches!(e, ExpressionError::UnknownVariable { ref variable, .. } if variable == "c"));
        let e = ExpressionModel::new(&names(&["a"]), &[("y".into(), "a + (".into())]).unwrap_err();
        assert!(matches!(e, ExpressionError::Parse { .. }));
    }

    #[test]
    fn nan_is_an_error() {
        let m = ExpressionModel::new(&names(&["a"]), &[("y".into(), "ln(a)".into())]).unwrap();
        assert!(m.evaluate(&[2.0]).is_ok());
        assert!(matches!(m.evaluate(&[-1.0]), Err(EvalError::NotFinite { .. })));
        assert!(matches!(m.evaluate(&[1.0, 2.0]), Err(EvalError::Dimension { .. })));
    }

    #[test]
    fn ishigami_formula_matches_definition() {
        let m =
            ExpressionModel::new(&names(&["x1", "x2", "x3"]), &[("f".into(), analytic::ishigami(7.0, 0.1))]).unwrap();
        let x: [f64; 3] = [0.3, -1.2, 2.0];
        let want = x[0].sin() + 7.0 * x[1].sin().powi(2) + 0.1 * x[2].powi(4) * x[0].sin();
        assert!((m.evaluate(&x).unwrap()[0] - want).abs() < 1e-12);
    }

    #[test]
    fn polynomial_formula() {
        let f = analytic::polynomial(&["a", "b"], &[(1.5, vec![0, 0]), (-2.0, vec![1, 2])]);
        let m = ExpressionModel::new(&names(&["a", "b"]), &[("y".into(), f)]).unwrap();
        assert!((m.evaluate(&[2.0, 3.0]).unwrap()[0] - (1.5 - 36.0)).abs() < 1e-12);
    }
}
