//! The PaQuad PM as a study model: the natural frequencies f1..fN (Hz) at one or more poses as
//! a function of design parameters of the paper's Table 3.
//!
//! The study's parameter vector holds a subset of the 20 Table 3 parameters (in the study's
//! order); the adapter fills the other ones with their nominal values
//! ([`crate::mechanism::params::TABLE3`] means, or values given in the study file) and hands
//! the full set of 20 named values to the mechanism builder.
//!
//! Each evaluation builds the mechanism's frame model at every pose
//! ([`crate::mechanism::evaluate`]: inverse kinematics, assembly, constraint elimination, the
//! lowest modes) and returns the requested frequencies. An unreachable pose or a failed eigen
//! solve is an [`EvalError::Model`] with the mechanism's message, recorded with the sample.

use serde::Deserialize;

use crate::mechanism::file::{Design, Mechanism};
use crate::mechanism::params::TABLE3;

use super::tracking::{ModalResponse, Modes, RawTracking, TrackedModel, TrackingPlan, TrackingSpec};
use super::{
    BuildContext, EvalError, KnownParameters, Model, ModelConfigError, ModelContext, ModelInput, ModelKind, ModelSetup,
    ParameterInfo, Reference, WorkspacePicture,
};

/// A pose of the moving platform (z in m; alpha, beta, gamma in rad): the kinematics' own type.
pub use crate::kinematics::Pose;

/// Configuration of the PaQuad model of a study.
#[derive(Debug, Clone, PartialEq)]
pub struct PaquadConfig {
    /// The poses at which the frequencies are computed.
    pub poses: Vec<Pose>,
    /// Frequency indices (1-based: 1 is the lowest natural frequency) reported at every pose.
    pub frequencies: Vec<usize>,
    /// For each position of the study's parameter vector, the index into [`TABLE3`].
    pub varied: Vec<usize>,
    /// Values of all 20 Table 3 parameters (m) used for those not varied.
    pub base: [f64; 20],
    /// The mechanism file (geometry, stiffnesses, options) the design parameters apply to.
    pub mechanism: Mechanism,
}

impl PaquadConfig {
    /// Nominal values of all 20 parameters: the Table 3 means.
    #[cfg(test)]
    fn table3_means() -> [f64; 20] {
        let mut v = [0.0; 20];
        for (i, p) in TABLE3.iter().enumerate() {
            v[i] = p.mean;
        }
        v
    }

    /// The full vector of 20 named design parameters for a study parameter vector `x`.
    pub fn full_parameters(&self, x: &[f64]) -> Result<[f64; 20], EvalError> {
        if x.len() != self.varied.len() {
            return Err(EvalError::Dimension { expected: self.varied.len(), got: x.len() });
        }
        let mut full = self.base;
        for (&j, &v) in self.varied.iter().zip(x) {
            full[j] = v;
        }
        Ok(full)
    }
}

/// The PaQuad PM model: responses `f{k}` for one pose, `f{k}@{p}` (p = 1-based pose number)
/// for several poses.
#[derive(Debug, Clone)]
pub struct PaquadModel {
    config: PaquadConfig,
    /// Per pose, the eigen-solver's start built from the nominal design (`base`) at model
    /// construction ([`crate::mechanism::warm_start`]); `None` if the nominal design cannot be
    /// evaluated there (the samples then start from the solver's default vector).
    warm: Vec<Option<crate::modal::WarmStart>>,
    /// Modes computed per pose (at least the highest frequency reported).
    n_modes: usize,
}

impl PaquadModel {
    /// A model for this configuration; computes the per-study start of the eigen-solver at
    /// every pose from the nominal design (one eigen-solve per pose).
    pub fn new(config: PaquadConfig) -> Self {
        let n_modes = config.frequencies.iter().copied().max().unwrap_or(1);
        Self::with_modes(config, n_modes)
    }

    /// [`PaquadModel::new`] computing `n_modes` modes per pose (at least the highest frequency
    /// reported): what mode tracking asks for ([`Model::modes`]).
    pub fn with_modes(config: PaquadConfig, n_modes: usize) -> Self {
        let n_modes = n_modes.max(config.frequencies.iter().copied().max().unwrap_or(1));
        let mut nominal = config.mechanism.clone();
        nominal.design = Design::from_array(config.base);
        let warm = config.poses.iter().map(|&p| crate::mechanism::warm_start(&nominal, p, n_modes).ok()).collect();
        PaquadModel { config, warm, n_modes }
    }

    /// The configuration.
    pub fn config(&self) -> &PaquadConfig {
        &self.config
    }
}

/// Response names of a PaQuad model with `n_poses` poses and these frequency indices.
pub fn response_names(n_poses: usize, frequencies: &[usize]) -> Vec<String> {
    let mut out = Vec::new();
    for p in 0..n_poses {
        for f in frequencies {
            if n_poses == 1 {
                out.push(format!("f{f}"));
            } else {
                out.push(format!("f{f}@{}", p + 1));
            }
        }
    }
    out
}

impl Model for PaquadModel {
    fn response_names(&self) -> Vec<String> {
        response_names(self.config.poses.len(), &self.config.frequencies)
    }

    fn evaluate(&self, x: &[f64]) -> Result<Vec<f64>, EvalError> {
        let full = self.config.full_parameters(x)?;
        let mut mech = self.config.mechanism.clone();
        mech.design = Design::from_array(full);
        let n_modes = self.n_modes;
        let mut out = Vec::with_capacity(self.config.poses.len() * self.config.frequencies.len());
        let opts =
            crate::mechanism::EvalOptions { n_modes, want_shapes: false, method: crate::modal::Method::ShiftInvert };
        for (pose, warm) in self.config.poses.iter().zip(&self.warm) {
            let ev = crate::mechanism::evaluate_with_start(&mech, &[], *pose, opts, warm.as_ref())
                .map_err(|e| EvalError::Model(e.to_string()))?;
            for &f in &self.config.frequencies {
                out.push(ev.frequencies_hz[f - 1]);
            }
        }
        Ok(out)
    }

    /// The lowest modes at every pose in reduced coordinates ([`crate::mechanism::modes`]):
    /// M_r-orthonormal eigenvectors; for a reference also M_r and each mode's family.
    fn modes(&self, x: &[f64], reference: bool) -> Result<Vec<Modes>, EvalError> {
        let full = self.config.full_parameters(x)?;
        let mut mech = self.config.mechanism.clone();
        mech.design = Design::from_array(full);
        let mut out = Vec::with_capacity(self.config.poses.len());
        for (pose, warm) in self.config.poses.iter().zip(&self.warm) {
            let m = crate::mechanism::modes::reduced_modes(&mech, *pose, self.n_modes, warm.as_ref(), reference)
                .map_err(|e| EvalError::Model(e.to_string()))?;
            out.push(Modes {
                frequencies_hz: m.frequencies_hz,
                vectors: m.vectors,
                mass: m.mass,
                families: m.families.map(|v| v.iter().map(|f| f.name().to_string()).collect()),
            });
        }
        Ok(out)
    }
}

/// The paper's Table 4 and Table 5, for the first natural frequency at pose I.
pub const PAPER_REFERENCE: Reference = Reference {
    response: "f1",
    source: "Paper: first natural frequency at pose I.",
    accuracy: [
        [0.98898, 0.99985, 0.99985, 0.99984],
        [0.01807, 0.00157, 0.00175, 0.0022],
        [0.05898, 0.00789, 0.00676, 0.0107],
        [0.02401, 0.00201, 0.00232, 0.00284],
    ],
    sensitivity: &[
        ("d_sc", 0.0024, 0.1057, 0.0017),
        ("l_sd1", -0.0005, -0.003, 0.0004),
        ("h_sd1", 0.0006, 0.1566, 0.0004),
        ("b_sd1", -0.0006, 0.0005, 0.0005),
        ("l_sd2", 0.0082, -0.0909, 0.0058),
        ("h_sd2", 0.0041, -0.0892, 0.0029),
        ("b_sd2", 0.0148, -0.0737, 0.0105),
        ("l_b", 0.0019, 0.1608, 0.0013),
        ("h_b", 0.0073, -0.0519, 0.0052),
        ("b_b", 0.0449, -0.3417, 0.0318),
        ("d_sj", 0.0684, -1.0789, 0.0483),
        ("l_sj", 0.0011, -1.1146, 0.0008),
        ("l_ip1", 0.0018, -0.0772, 0.0013),
        ("h_ip1", 0.0107, 4.8707, 0.0076),
        ("b_ip1", 0.0123, -0.2166, 0.0087),
        ("l_ip2", 0.0884, -0.006, 0.0625),
        ("h_ip2", 1.4142, -1.0022, 1.0),
        ("b_ip2", 0.1063, -0.0094, 0.0752),
        ("d_hj", 0.3499, -0.5964, 0.2474),
        ("l_hj", 0.0007, 0.2139, 0.0005),
    ],
    points: [(42, 21), (462, 231), (502, 251), (542, 271)],
    relative_range: 0.1,
};

/// `[model] kind = "paquad"`.
pub struct PaquadKind;

/// The PaQuad's `[model]` table as serde reads it.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawPaquadModel {
    #[allow(dead_code)]
    kind: String,
    /// Poses `[z, alpha, beta, gamma]` in m and rad (default: pose I, `[1, 0, 0, 0]`).
    poses: Option<Vec<Vec<f64>>>,
    /// Frequencies `["f1", "f2", ..]` (default `["f1"]`).
    responses: Option<toml::Value>,
    /// The mechanism file, relative to the study file (default: the embedded one).
    mechanism: Option<String>,
    /// `[model.tracking]`: settings of the responses that follow modes.
    tracking: Option<RawTracking>,
}

/// A validated PaQuad `[model]` table: the poses and frequencies, on a mechanism file (the
/// embedded one by default).
#[derive(Debug, Clone, PartialEq)]
pub struct PaquadSetup {
    /// The poses.
    pub poses: Vec<Pose>,
    /// Frequency indices (1-based).
    pub frequencies: Vec<usize>,
    /// The mechanism file the design parameters apply to.
    pub mechanism: Mechanism,
    /// The mechanism file read, if the study names one (None: the embedded file).
    pub mechanism_file: Option<ModelInput>,
    /// The responses as named (`f1`, `mode2`, `cluster1_mean`, `lateral1`, ...), per pose.
    pub modal: Vec<(String, ModalResponse)>,
    /// The tracking settings, when a response follows a mode or `[model.tracking]` is given.
    pub tracking: Option<TrackingSpec>,
}

fn parse_poses(raw: Option<Vec<Vec<f64>>>) -> Result<Vec<Pose>, ModelConfigError> {
    let raw = raw.unwrap_or_else(|| vec![vec![1.0, 0.0, 0.0, 0.0]]);
    if raw.is_empty() {
        return Err(ModelConfigError::model("poses", "needs at least one pose [z, alpha, beta, gamma]"));
    }
    let mut poses = Vec::new();
    for p in &raw {
        if p.len() != 4 || p.iter().any(|v| !v.is_finite()) {
            return Err(ModelConfigError::model(
                "poses",
                format!("each pose is [z, alpha, beta, gamma] (m, rad), 4 finite numbers, got {p:?}"),
            ));
        }
        if p[0] <= 0.0 {
            return Err(ModelConfigError::model("poses", format!("z must be > 0 m, got {}", p[0])));
        }
        poses.push(Pose { z: p[0], alpha: p[1], beta: p[2], gamma: p[3] });
    }
    Ok(poses)
}

fn parse_frequencies(raw: Option<&toml::Value>) -> Result<Vec<(String, ModalResponse)>, ModelConfigError> {
    let list = match raw {
        None => vec!["f1".to_string()],
        Some(toml::Value::Array(a)) => {
            let mut v = Vec::new();
            for item in a {
                match item.as_str() {
                    Some(s) => v.push(s.to_string()),
                    None => {
                        return Err(ModelConfigError::model(
                            "responses",
                            format!("expected names like \"f1\", got {item}"),
                        ))
                    }
                }
            }
            v
        }
        Some(other) => {
            return Err(ModelConfigError::model(
                "responses",
                format!("a paquad model takes a list of frequencies like [\"f1\", \"f2\"], got {}", other.type_str()),
            ))
        }
    };
    let mut out: Vec<(String, ModalResponse)> = Vec::new();
    for s in &list {
        match ModalResponse::parse(s) {
            Some(_) if out.iter().any(|(n, _)| n == s) => {
                return Err(ModelConfigError::model("responses", format!("duplicate response {s:?}")))
            }
            Some(r) => out.push((s.clone(), r)),
            None => {
                return Err(ModelConfigError::model(
                    "responses",
                    format!(
                        "unknown response {s:?} (expected f1, f2, ... (sorted) or the tracked mode1, cluster1_mean, \
                         cluster1_spread, lateral1, torsion1, vertical1, spin1, other1, ...)"
                    ),
                ))
            }
        }
    }
    if out.is_empty() {
        return Err(ModelConfigError::model("responses", "needs at least one response"));
    }
    Ok(out)
}

impl ModelKind for PaquadKind {
    fn name(&self) -> &'static str {
        "paquad"
    }

    fn gives_modes(&self) -> bool {
        true
    }

    fn parse(&self, study_text: &str, ctx: &ModelContext) -> Result<Box<dyn ModelSetup>, ModelConfigError> {
        let raw: RawPaquadModel = super::model_table(study_text)?;
        let poses = parse_poses(raw.poses)?;
        let modal = parse_frequencies(raw.responses.as_ref())?;
        let kinds: Vec<ModalResponse> = modal.iter().map(|(_, r)| r.clone()).collect();
        let tracking = TrackingSpec::from_raw(raw.tracking, &kinds)?;
        let frequencies: Vec<usize> = kinds
            .iter()
            .filter_map(|r| match r {
                ModalResponse::Sorted(k) => Some(*k),
                _ => None,
            })
            .collect();
        let (mechanism, mechanism_file) = match &raw.mechanism {
            None => (Mechanism::default(), None),
            Some(given) => {
                if given.trim().is_empty() {
                    return Err(ModelConfigError::model("mechanism", "must name a mechanism file, got \"\""));
                }
                let (text, input) = ModelInput::read(ctx, "mechanism", given)?;
                let mech = Mechanism::from_toml_str(&text, given)
                    .map_err(|e| ModelConfigError::model("mechanism", format!("invalid mechanism file: {e}")))?;
                (mech, Some(input))
            }
        };
        Ok(Box::new(PaquadSetup { poses, frequencies, mechanism, mechanism_file, modal, tracking }))
    }
}

impl PaquadSetup {
    /// The design of the mechanism file with these parameters (Table 3 names) set.
    fn design_with(&self, parameters: &[(String, f64)]) -> [f64; 20] {
        let mut v = self.mechanism.design.to_array();
        for (name, value) in parameters {
            if let Some(i) = TABLE3.iter().position(|p| p.name == name) {
                v[i] = *value;
            }
        }
        v
    }

    /// The model's configuration for a study varying these parameters (names and nominal values).
    fn config(&self, parameters: &[(String, f64)]) -> Result<PaquadConfig, ModelConfigError> {
        Ok(PaquadConfig {
            poses: self.poses.clone(),
            frequencies: self.frequencies.clone(),
            varied: Self::indices(parameters)?,
            base: self.mechanism.design.to_array(),
            mechanism: self.mechanism.clone(),
        })
    }

    /// Indices into [`TABLE3`] of these parameter names.
    fn indices(parameters: &[(String, f64)]) -> Result<Vec<usize>, ModelConfigError> {
        parameters
            .iter()
            .map(|(n, _)| {
                TABLE3.iter().position(|p| p.name == n).ok_or_else(|| ModelConfigError::Field {
                    section: "parameters".into(),
                    key: "include".into(),
                    message: format!("unknown parameter {n:?}"),
                })
            })
            .collect()
    }
}

impl PaquadSetup {
    /// The response names with their pose (0-based) and what each asks for: `name` with one
    /// pose, `name@p` (p from 1) with several.
    fn named(&self) -> Vec<(String, usize, ModalResponse)> {
        let mut out = Vec::new();
        for p in 0..self.poses.len() {
            for (n, r) in &self.modal {
                let name = if self.poses.len() == 1 { n.clone() } else { format!("{n}@{}", p + 1) };
                out.push((name, p, r.clone()));
            }
        }
        out
    }

    /// The tracked model of this setup (its reference: the study's nominal design).
    fn tracked(&self, config: PaquadConfig, parameters: &[(String, f64)]) -> Result<TrackedModel, ModelConfigError> {
        let spec = self.tracking.clone().expect("a tracked setup");
        let reference =
            spec.reference_point(parameters).map_err(|e| ModelConfigError::model("tracking.reference", e))?;
        let inner = PaquadModel::with_modes(config, spec.modes);
        TrackedModel::new(Box::new(inner), spec, self.named(), &reference)
            .map_err(|e| ModelConfigError::model("responses", e))
    }
}

impl ModelSetup for PaquadSetup {
    fn kind(&self) -> &'static str {
        "paquad"
    }

    fn response_names(&self) -> Vec<String> {
        self.named().into_iter().map(|(n, _, _)| n).collect()
    }

    fn known_parameters(&self) -> Option<KnownParameters> {
        Some(KnownParameters {
            names: TABLE3.iter().map(|p| p.name.to_string()).collect(),
            label: "the Table 3 names".into(),
        })
    }

    /// Nominal values from the mechanism file, units and variances from Table 3; every
    /// parameter is a dimension, so it must stay positive.
    fn parameter_info(&self, name: &str) -> ParameterInfo {
        match TABLE3.iter().position(|p| p.name == name) {
            None => ParameterInfo::default(),
            Some(i) => ParameterInfo {
                nominal: Some(self.mechanism.design.to_array()[i]),
                unit: Some(TABLE3[i].unit.to_string()),
                positive: Some("a dimension (m)".into()),
                reference_variance: Some(TABLE3[i].table3_variance),
            },
        }
    }

    fn reference_moments(&self) -> Option<&'static str> {
        Some("table3")
    }

    /// Every pose must be reachable by the nominal design.
    fn check(&self, parameters: &[(String, f64)]) -> Result<(), ModelConfigError> {
        let mut mech = self.mechanism.clone();
        mech.design = Design::from_array(self.design_with(parameters));
        let kin = mech.kinematics();
        for (i, p) in self.poses.iter().enumerate() {
            if let Err(e) = kin.solve(*p) {
                return Err(ModelConfigError::model(
                    "poses",
                    format!(
                        "pose {} [{}, {}, {}, {}] is unreachable by the nominal design: {e}",
                        i + 1,
                        p.z,
                        p.alpha,
                        p.beta,
                        p.gamma
                    ),
                ));
            }
        }
        Ok(())
    }

    fn build(&self, parameters: &[(String, f64)], _ctx: &BuildContext) -> Result<Box<dyn Model>, ModelConfigError> {
        let config = self.config(parameters)?;
        match &self.tracking {
            None => Ok(Box::new(PaquadModel::new(config))),
            Some(_) => Ok(Box::new(self.tracked(config, parameters)?)),
        }
    }

    fn tracking(&self, parameters: &[(String, f64)]) -> Result<Option<TrackingPlan>, ModelConfigError> {
        if self.tracking.is_none() {
            return Ok(None);
        }
        let config = self.config(parameters)?;
        Ok(Some(self.tracked(config, parameters)?.plan().clone()))
    }

    /// The paper's Tables 4 and 5 apply to a study at pose I alone, varying the 20 Table 3
    /// parameters in their order, on the embedded mechanism file.
    fn reference(&self, parameters: &[String]) -> Option<Reference> {
        let pose_i = self.poses.len() == 1 && {
            let p = self.poses[0];
            (p.z - 1.0).abs() < 1e-12 && p.alpha == 0.0 && p.beta == 0.0 && p.gamma == 0.0
        };
        let all_20 = parameters.len() == TABLE3.len() && parameters.iter().zip(&TABLE3).all(|(n, p)| n == p.name);
        (pose_i && all_20 && self.mechanism == Mechanism::default()).then_some(PAPER_REFERENCE)
    }

    fn inputs(&self) -> Vec<ModelInput> {
        self.mechanism_file.iter().cloned().collect()
    }

    fn response_unit(&self, _name: &str) -> Option<String> {
        Some("Hz".into())
    }

    /// f1 over an alpha x beta grid (-40 to 40 deg, as `paquad map` draws it) at the first
    /// pose's z and gamma, for the nominal design, with the poses at that z and gamma marked.
    fn workspace_map(&self, parameters: &[(String, f64)], n: usize) -> Option<WorkspacePicture> {
        use rayon::prelude::*;
        let first = *self.poses.first()?;
        let n = n.max(2);
        let mut mech = self.mechanism.clone();
        mech.design = Design::from_array(self.design_with(parameters));
        let grid: Vec<f64> = (0..n).map(|i| -40.0 + 80.0 * i as f64 / (n - 1) as f64).collect();
        let values: Vec<Vec<Option<f64>>> = grid
            .par_iter()
            .map(|&a| {
                grid.iter()
                    .map(|&b| {
                        let pose = Pose { z: first.z, alpha: a.to_radians(), beta: b.to_radians(), gamma: first.gamma };
                        crate::mechanism::evaluate(&mech, &[], pose, 1)
                            .ok()
                            .and_then(|ev| ev.frequencies_hz.first().copied())
                    })
                    .collect()
            })
            .collect();
        let marks = self
            .poses
            .iter()
            .enumerate()
            .filter(|(_, p)| p.z == first.z && p.gamma == first.gamma)
            .map(|(i, p)| {
                let label = if self.poses.len() == 1 { "study pose".to_string() } else { format!("pose {}", i + 1) };
                (p.alpha.to_degrees(), p.beta.to_degrees(), label)
            })
            .collect();
        Some(WorkspacePicture {
            title: format!(
                "f1 (Hz) over the workspace, z = {} m, gamma = {} deg, nominal design",
                first.z,
                first.gamma.to_degrees()
            ),
            x_label: "alpha (deg)".into(),
            y_label: "beta (deg)".into(),
            unit: "Hz".into(),
            x: grid.clone(),
            y: grid,
            values,
            marks,
        })
    }

    fn describe(&self) -> Vec<(String, String)> {
        let poses: Vec<String> =
            self.poses.iter().map(|p| format!("[{}, {}, {}, {}]", p.z, p.alpha, p.beta, p.gamma)).collect();
        vec![
            (
                "mechanism".into(),
                match &self.mechanism_file {
                    Some(f) => f.resolved.clone(),
                    None => "mechanisms/paquad.toml (embedded)".into(),
                },
            ),
            ("poses (z m, alpha beta gamma rad)".into(), poses.join(", ")),
            ("responses (Hz)".into(), self.response_names().join(", ")),
        ]
        .into_iter()
        .chain(self.tracking.iter().map(|t| {
            (
                "mode tracking".into(),
                format!(
                    "{} modes per pose paired with the nominal design's by the mass-weighted MAC; clusters within a relative gap of {}; samples flagged below MAC {}",
                    t.modes, t.cluster_gap, t.min_mac
                ),
            )
        }))
        .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_and_parameter_mapping() {
        assert_eq!(response_names(1, &[1, 2]), vec!["f1", "f2"]);
        assert_eq!(response_names(2, &[1]), vec!["f1@1", "f1@2"]);
        let cfg = PaquadConfig {
            poses: vec![Pose { z: 1.0, alpha: 0.0, beta: 0.0, gamma: 0.0 }],
            frequencies: vec![1],
            varied: vec![16, 0],
            base: PaquadConfig::table3_means(),
            mechanism: Mechanism::default(),
        };
        let full = cfg.full_parameters(&[0.5, 0.03]).unwrap();
        assert_eq!(full[16], 0.5);
        assert_eq!(full[0], 0.03);
        assert_eq!(full[1], TABLE3[1].mean);
        let m = PaquadModel::new(cfg);
        // The nominal design evaluates to positive, ascending-mode frequencies.
        let nominal = [TABLE3[16].mean, TABLE3[0].mean];
        let f = m.evaluate(&nominal).unwrap();
        assert_eq!(f.len(), 1);
        assert!(f[0] > 1.0 && f[0].is_finite());
        // A thicker in-part 2 changes the answer.
        let f2 = m.evaluate(&[TABLE3[16].mean * 1.1, TABLE3[0].mean]).unwrap();
        assert_ne!(f[0], f2[0]);
    }
}
