//! Responses that follow the modes (issue #12, section 1).
//!
//! Sorted frequencies (`f1` = the lowest at each design) are kinked wherever two modes cross:
//! no polynomial fits them there. A tracked response follows one mode of a *reference design*
//! (the study's nominal point, or the design `[model.tracking] reference` names) instead: at every sample, the sample's modes are paired with the
//! reference's modes by the mass-weighted MAC ([`crate::modal::mac`]) with an optimal
//! one-to-one assignment (Kuhn-Munkres on the MAC, i.e. on `-MAC`).
//!
//! * **Which M.** The MAC uses the *reference* design's mass matrix `M0` for every sample:
//!   `MAC_ij = (phi_i^T M0 psi_j)^2 / ((phi_i^T M0 phi_i)(psi_j^T M0 psi_j))`. One fixed inner
//!   product makes the MAC a true squared cosine (in [0, 1]) and the cluster's subspace MAC a
//!   principal angle of one geometry; `M0 phi_i` is computed once per study. The sample's own
//!   mass matrix differs from M0 by the design change (a few per cent for a +-10 % box): it
//!   changes the weights of the DoFs, not which shapes are alike. The sample's shapes are
//!   `M_s`-orthonormal, so their M0-norms are computed (`psi_j^T M0 psi_j`, one sparse product
//!   per mode).
//! * **Spare modes.** Every sample computes `modes` modes (more than the tracked ones) and the
//!   assignment pairs all of them with the reference's `modes` modes, so that a mode moving in
//!   from above takes a spare reference mode instead of a tracked one.
//! * **Clusters.** Consecutive reference modes whose relative gap `(f_{i+1} - f_i) / f_i` is at
//!   most `cluster_gap` form a cluster (single linkage): inside it the eigenvectors are an
//!   arbitrary basis of a nearly degenerate subspace. In the assignment each of its rows scores
//!   a sample mode by its share in the cluster's subspace (the sum of its MACs with the
//!   M0-orthonormal reference members); the members are then paired among the cluster's sample
//!   modes by their individual MAC, and the cluster's MAC is its subspace MAC (largest
//!   principal angle). Its mean frequency and spread (RMS deviation from the mean) are
//!   responses: both are symmetric functions of the cluster's eigenvalues and so smooth while
//!   the cluster stays apart from the other modes, except that the spread, like `|x|`, has a
//!   corner where the cluster becomes exactly degenerate (its square does not).
//! * **Families.** A model that classifies its modes (the PaQuad: lateral, torsion, vertical,
//!   spin, other, as `paquad map --match family`) gives the reference's families; `lateral1` is
//!   the lowest lateral reference mode, tracked.
//! * **Flags.** Each sample records, for every reference mode, the MAC of its assignment (the
//!   cluster's subspace MAC for a member of a cluster); the study flags samples whose lowest
//!   MAC over the tracked modes is below `min_mac`.

use faer::sparse::SparseColMat;
use faer::Mat;
use serde::{Deserialize, Serialize};

use super::{check_finite, EvalError, Model, ModelConfigError};
use crate::modal::mac;

/// The lowest modes of a model at one configuration (see [`Model::modes`]).
#[derive(Debug, Clone)]
pub struct Modes {
    /// Natural frequencies, Hz, ascending.
    pub frequencies_hz: Vec<f64>,
    /// Mode shapes (n x modes), in coordinates that are the same for every design.
    pub vectors: Mat<f64>,
    /// The mass matrix of those coordinates (symmetric, both triangles), for a reference.
    pub mass: Option<SparseColMat<usize, f64>>,
    /// Each mode's family name (`lateral`, ...), for a reference of a model that classifies.
    pub families: Option<Vec<String>>,
}

/// One evaluation with what the study records beside the responses.
#[derive(Debug, Clone, PartialEq)]
pub struct Evaluated {
    /// The responses.
    pub y: Vec<f64>,
    /// The tracked assignment (tracked models only).
    pub tracking: Option<TrackRecord>,
}

/// What one sample's tracking found, per configuration (pose): recorded with the sample.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TrackRecord {
    /// One entry per pose.
    pub poses: Vec<PoseRecord>,
}

/// The tracking of one sample at one pose.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PoseRecord {
    /// The sample's frequencies, Hz, ascending (all computed modes).
    pub f: Vec<f64>,
    /// For each sample mode (ascending), the reference mode it is paired with (0-based).
    pub order: Vec<usize>,
    /// For each reference mode, the MAC of its assignment (a cluster member: the cluster's
    /// subspace MAC).
    pub mac: Vec<f64>,
}

impl PoseRecord {
    /// For each reference mode, the sample mode paired with it.
    pub fn paired(&self) -> Vec<usize> {
        let mut p = vec![0; self.order.len()];
        for (j, &r) in self.order.iter().enumerate() {
            if r < p.len() {
                p[r] = j;
            }
        }
        p
    }
}

/// `[model.tracking]` as serde reads it.
#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawTracking {
    /// `"nominal"`, or a table of parameter values (the other parameters at their nominal
    /// values).
    pub reference: Option<toml::Value>,
    /// Modes computed at every sample and at the reference.
    pub modes: Option<i64>,
    /// Relative frequency gap under which consecutive reference modes form a cluster.
    pub cluster_gap: Option<f64>,
    /// MAC under which a sample is flagged.
    pub min_mac: Option<f64>,
}

/// `[model.tracking]`, validated.
#[derive(Debug, Clone, PartialEq)]
pub struct TrackingSpec {
    /// Modes computed at every sample and at the reference.
    pub modes: usize,
    /// Relative gap of a cluster.
    pub cluster_gap: f64,
    /// Flag threshold of the assignment MAC.
    pub min_mac: f64,
    /// The reference design's values that differ from the nominal design (parameter name,
    /// value in its unit); empty: the nominal design.
    pub reference: Vec<(String, f64)>,
}

impl TrackingSpec {
    /// The reference parameter vector: the study's parameters (names and nominal values, in
    /// design order) with [`TrackingSpec::reference`] set. Error: a name that is not varied.
    pub fn reference_point(&self, parameters: &[(String, f64)]) -> Result<Vec<f64>, String> {
        let mut x: Vec<f64> = parameters.iter().map(|p| p.1).collect();
        for (n, v) in &self.reference {
            match parameters.iter().position(|p| &p.0 == n) {
                Some(j) => x[j] = *v,
                None => {
                    return Err(format!(
                        "{n:?} is not a varied parameter of the study ({})",
                        parameters.iter().map(|p| p.0.as_str()).collect::<Vec<_>>().join(", ")
                    ))
                }
            }
        }
        Ok(x)
    }
}

/// The family names a response can name (`lateral1`, ...).
pub const FAMILIES: &[&str] = &["lateral", "torsion", "vertical", "spin", "other"];

/// What a modal response name asks for (indices 1-based, as in the names).
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum ModalResponse {
    /// `fK`: the K-th lowest frequency of the sample (sorted).
    Sorted(usize),
    /// `modeK`: the sample mode paired with reference mode K.
    Mode(usize),
    /// `clusterC_mean`: the mean frequency of the C-th cluster of the reference.
    ClusterMean(usize),
    /// `clusterC_spread`: the RMS deviation of the C-th cluster's frequencies from their mean.
    ClusterSpread(usize),
    /// `FAMILYK` (`lateral1`): the K-th lowest reference mode of that family, tracked.
    Family(String, usize),
}

fn index(s: &str) -> Option<usize> {
    if s.is_empty() || s.starts_with('0') || !s.bytes().all(|b| b.is_ascii_digit()) {
        return None;
    }
    s.parse::<usize>().ok().filter(|k| (1..=256).contains(k))
}

impl ModalResponse {
    /// Parse a response name (`f1`, `mode2`, `cluster1_mean`, `cluster1_spread`, `lateral1`).
    pub fn parse(s: &str) -> Option<Self> {
        if let Some(rest) = s.strip_prefix("cluster") {
            if let Some(c) = rest.strip_suffix("_mean").and_then(index) {
                return Some(ModalResponse::ClusterMean(c));
            }
            if let Some(c) = rest.strip_suffix("_spread").and_then(index) {
                return Some(ModalResponse::ClusterSpread(c));
            }
            return None;
        }
        if let Some(k) = s.strip_prefix("mode").and_then(index) {
            return Some(ModalResponse::Mode(k));
        }
        for f in FAMILIES {
            if let Some(k) = s.strip_prefix(f).and_then(index) {
                return Some(ModalResponse::Family(f.to_string(), k));
            }
        }
        s.strip_prefix('f').and_then(index).map(ModalResponse::Sorted)
    }

    /// True for a response that follows a mode (all but `fK`).
    pub fn is_tracked(&self) -> bool {
        !matches!(self, ModalResponse::Sorted(_))
    }

    /// The highest mode index the name implies (a lower bound on the modes needed).
    fn needs(&self) -> usize {
        match self {
            ModalResponse::Sorted(k) | ModalResponse::Mode(k) | ModalResponse::Family(_, k) => *k,
            ModalResponse::ClusterMean(c) | ModalResponse::ClusterSpread(c) => 2 * c,
        }
    }
}

impl TrackingSpec {
    /// Validate `[model.tracking]` (None: absent) for these responses; None when nothing is
    /// tracked and there is no table. Errors name the field (`tracking.modes`, ...).
    pub fn from_raw(raw: Option<RawTracking>, responses: &[ModalResponse]) -> Result<Option<Self>, ModelConfigError> {
        let tracked = responses.iter().any(|r| r.is_tracked());
        let raw = match raw {
            None if !tracked => return Ok(None),
            None => RawTracking::default(),
            Some(r) => r,
        };
        let err = |k: &str, m: String| ModelConfigError::Field {
            section: "model.tracking".into(),
            key: k.into(),
            message: m,
        };
        let mut reference = Vec::new();
        match &raw.reference {
            None => {}
            Some(toml::Value::String(r)) if r == "nominal" => {}
            Some(toml::Value::Table(t)) => {
                for (n, v) in t {
                    match v.as_float().or_else(|| v.as_integer().map(|i| i as f64)) {
                        Some(x) if x.is_finite() => reference.push((n.clone(), x)),
                        _ => {
                            return Err(err(
                                "reference",
                                format!("{n}: expected a number (the parameter's unit), got {v}"),
                            ))
                        }
                    }
                }
            }
            Some(r) => {
                return Err(err(
                    "reference",
                    format!("must be \"nominal\" or a table of parameter values {{ name = value }}, got {r}"),
                ))
            }
        }
        let needed = responses.iter().map(|r| r.needs()).max().unwrap_or(1);
        let modes = match raw.modes {
            None => (needed + 4).max(10),
            Some(m) if m >= 2 && m <= 256 && m as usize > needed => m as usize,
            Some(m) => {
                return Err(err(
                    "modes",
                    format!("must be in 2..=256 and above the highest mode the responses name ({needed}), got {m}"),
                ))
            }
        };
        let cluster_gap = raw.cluster_gap.unwrap_or(0.02);
        if !(cluster_gap.is_finite() && (0.0..1.0).contains(&cluster_gap)) {
            return Err(err("cluster_gap", format!("must be in [0, 1), got {cluster_gap}")));
        }
        let min_mac = raw.min_mac.unwrap_or(0.8);
        if !(min_mac.is_finite() && (0.0..=1.0).contains(&min_mac)) {
            return Err(err("min_mac", format!("must be in [0, 1], got {min_mac}")));
        }
        Ok(Some(TrackingSpec { modes, cluster_gap, min_mac, reference }))
    }
}

/// The reference design's modes at one pose.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PoseReference {
    /// Reference frequencies, Hz, ascending.
    pub frequencies_hz: Vec<f64>,
    /// Family of each reference mode (empty strings when the model does not classify).
    pub families: Vec<String>,
    /// Clusters: runs of at least two consecutive reference modes within `cluster_gap`
    /// (0-based mode indices, ascending).
    pub clusters: Vec<Vec<usize>>,
    /// The reference modes the responses follow, closed over their clusters (0-based).
    pub tracked: Vec<usize>,
}

/// What one response is.
#[derive(Debug, Clone, PartialEq)]
pub struct ResponsePlan {
    /// Its name.
    pub name: String,
    /// Its pose (0-based).
    pub pose: usize,
    /// What it asks for.
    pub kind: ModalResponse,
    /// The reference modes it follows (0-based; empty for a sorted response).
    pub modes: Vec<usize>,
}

/// The tracking plan of a study: the settings, the reference per pose, each response.
#[derive(Debug, Clone, PartialEq)]
pub struct TrackingPlan {
    /// `[model.tracking]`.
    pub spec: TrackingSpec,
    /// The reference per pose.
    pub poses: Vec<PoseReference>,
    /// The responses, in the model's order.
    pub responses: Vec<ResponsePlan>,
}

/// Consecutive modes within `gap` (relative) of the previous one: the clusters (size >= 2).
pub fn clusters(frequencies: &[f64], gap: f64) -> Vec<Vec<usize>> {
    let mut out: Vec<Vec<usize>> = Vec::new();
    let mut run = vec![0usize];
    for i in 1..frequencies.len() {
        if frequencies[i] - frequencies[i - 1] <= gap * frequencies[i - 1].abs() {
            run.push(i);
        } else {
            if run.len() > 1 {
                out.push(run.clone());
            }
            run = vec![i];
        }
    }
    if run.len() > 1 && !frequencies.is_empty() {
        out.push(run);
    }
    out
}

/// The reference modes a response follows at one pose, or why it cannot.
fn resolve(kind: &ModalResponse, r: &PoseReference, modes: usize) -> Result<Vec<usize>, String> {
    let top = modes - 1;
    let check = |v: Vec<usize>, what: &str| {
        if v.iter().any(|&i| i >= top) {
            Err(format!(
                "{what} reaches mode {} of the {modes} modes computed (tracking needs a spare mode above every tracked one): raise [model.tracking] modes",
                top + 1
            ))
        } else {
            Ok(v)
        }
    };
    match kind {
        ModalResponse::Sorted(k) if *k <= modes => Ok(Vec::new()),
        ModalResponse::Sorted(k) => Err(format!("f{k} is above the {modes} modes computed: raise [model.tracking] modes")),
        ModalResponse::Mode(k) => check(vec![k - 1], &format!("mode{k}")),
        ModalResponse::ClusterMean(c) | ModalResponse::ClusterSpread(c) => match r.clusters.get(c - 1) {
            Some(members) => check(members.clone(), &format!("cluster{c}")),
            None => Err(format!(
                "the reference design has {} cluster(s) of modes within the relative gap [model.tracking] cluster_gap, not {c} (reference frequencies {} Hz)",
                r.clusters.len(),
                r.frequencies_hz.iter().map(|f| format!("{f:.3}")).collect::<Vec<_>>().join(", ")
            )),
        },
        ModalResponse::Family(f, k) => {
            let of: Vec<usize> = (0..r.families.len()).filter(|&i| r.families[i] == *f).collect();
            match of.get(k - 1) {
                Some(&i) => check(vec![i], &format!("{f}{k}")),
                None => Err(format!(
                    "the reference design has {} {f} mode(s) among its {modes} lowest (families: {}), not {k}",
                    of.len(),
                    r.families.join(", ")
                )),
            }
        }
    }
}

/// The reference of one pose for pairing: its M0-orthonormal shapes and `M0 Phi`.
#[derive(Debug, Clone)]
struct PoseTracker {
    mass: SparseColMat<usize, f64>,
    phi: Mat<f64>,
    mphi: Mat<f64>,
    /// Each reference mode's unit: the cluster holding it, or itself alone.
    units: Vec<Vec<usize>>,
    unit_of: Vec<usize>,
}

impl PoseTracker {
    fn new(m: &Modes, clusters: &[Vec<usize>]) -> Result<Self, String> {
        let mass = m.mass.clone().ok_or("the model gave no mass matrix for the reference design")?;
        if mass.ncols() != m.vectors.nrows() {
            return Err("the reference mass matrix does not match the mode shapes".into());
        }
        let mut phi = m.vectors.clone();
        let mphi = mac::m_orthonormalize(&mass, &mut phi);
        // Every sample multiplies by it: without its exact zeros (the same products).
        let mass = mac::without_zeros(&mass)?;
        let n = phi.ncols();
        let mut units: Vec<Vec<usize>> = Vec::new();
        let mut unit_of = vec![0; n];
        let mut i = 0;
        while i < n {
            let u = clusters.iter().find(|c| c[0] == i).cloned().unwrap_or_else(|| vec![i]);
            for &r in &u {
                unit_of[r] = units.len();
            }
            i += u.len();
            units.push(u);
        }
        Ok(PoseTracker { mass, phi, mphi, units, unit_of })
    }

    /// Pair a sample's modes with the reference's (module docs).
    fn track(&self, s: &Modes) -> Result<PoseRecord, EvalError> {
        let n = self.phi.ncols();
        if s.vectors.ncols() != n || s.vectors.nrows() != self.phi.nrows() || s.frequencies_hz.len() != n {
            return Err(EvalError::Model(format!(
                "tracking: the sample has {} modes of {} DoFs, the reference {n} of {}",
                s.vectors.ncols(),
                s.vectors.nrows(),
                self.phi.nrows()
            )));
        }
        let w = mac::mass_times(&self.mass, &s.vectors);
        let c = mac::cross(&self.mphi, &s.vectors);
        let na: Vec<f64> = (0..n).map(|i| c_norm(&self.phi, &self.mphi, i)).collect();
        let nb: Vec<f64> = (0..n).map(|j| c_norm(&s.vectors, &w, j)).collect();
        let macm = mac::mac_matrix(&c, &na, &nb);
        // Rows: reference modes; a cluster's rows score the share in its subspace.
        let score: Vec<Vec<f64>> = (0..n)
            .map(|i| {
                let u = &self.units[self.unit_of[i]];
                (0..n).map(|j| u.iter().map(|&r| macm[(r, j)]).sum::<f64>().min(1.0)).collect()
            })
            .collect();
        let mut paired = mac::assign_max(&score);
        let mut mac_of = vec![0.0; n];
        for u in &self.units {
            if u.len() == 1 {
                mac_of[u[0]] = macm[(u[0], paired[u[0]])];
                continue;
            }
            let mut cols: Vec<usize> = u.iter().map(|&r| paired[r]).collect();
            cols.sort_unstable();
            // The members among the cluster's sample modes by individual MAC.
            let sub: Vec<Vec<f64>> = u.iter().map(|&r| cols.iter().map(|&j| macm[(r, j)]).collect()).collect();
            for (k, a) in mac::assign_max(&sub).into_iter().enumerate() {
                paired[u[k]] = cols[a];
            }
            let cu = nalgebra::DMatrix::from_fn(u.len(), cols.len(), |a, b| c[(u[a], cols[b])]);
            let gb = nalgebra::DMatrix::from_fn(cols.len(), cols.len(), |a, b| {
                mac_dot(s.vectors.col_as_slice(cols[a]), w.col_as_slice(cols[b]))
            });
            let sm = mac::subspace_mac(&cu, &gb);
            for &r in u {
                mac_of[r] = sm;
            }
        }
        let mut order = vec![0; n];
        for (r, &j) in paired.iter().enumerate() {
            order[j] = r;
        }
        Ok(PoseRecord { f: s.frequencies_hz.clone(), order, mac: mac_of })
    }
}

fn mac_dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

fn c_norm(v: &Mat<f64>, mv: &Mat<f64>, j: usize) -> f64 {
    mac_dot(v.col_as_slice(j), mv.col_as_slice(j))
}

/// The value of response `p` from a sample's tracking at its pose.
pub fn response_value(p: &ResponsePlan, rec: &PoseRecord) -> f64 {
    let paired = rec.paired();
    let f = |r: usize| rec.f[paired[r]];
    match &p.kind {
        ModalResponse::Sorted(k) => rec.f[k - 1],
        ModalResponse::Mode(_) | ModalResponse::Family(..) => f(p.modes[0]),
        ModalResponse::ClusterMean(_) => p.modes.iter().map(|&r| f(r)).sum::<f64>() / p.modes.len() as f64,
        ModalResponse::ClusterSpread(_) => {
            let mean = p.modes.iter().map(|&r| f(r)).sum::<f64>() / p.modes.len() as f64;
            (p.modes.iter().map(|&r| (f(r) - mean).powi(2)).sum::<f64>() / p.modes.len() as f64).sqrt()
        }
    }
}

/// A model whose responses follow the modes of a reference design: wraps a model that gives
/// mode shapes ([`Model::modes`]) and pairs every sample's modes with the reference's.
pub struct TrackedModel {
    inner: Box<dyn Model>,
    plan: TrackingPlan,
    trackers: Vec<PoseTracker>,
}

impl std::fmt::Debug for TrackedModel {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("TrackedModel").field("plan", &self.plan).finish()
    }
}

impl TrackedModel {
    /// Track the responses `responses` (name, pose 0-based, what it is) of `inner`, whose
    /// reference design is the parameter vector `reference` (the study's nominal point). The
    /// error says why the reference cannot be computed or a response cannot be tracked.
    pub fn new(
        inner: Box<dyn Model>,
        spec: TrackingSpec,
        responses: Vec<(String, usize, ModalResponse)>,
        reference: &[f64],
    ) -> Result<Self, String> {
        let modes = inner.modes(reference, true).map_err(|e| format!("the reference design: {e}"))?;
        let mut poses = Vec::new();
        let mut trackers = Vec::new();
        for m in &modes {
            if m.frequencies_hz.len() < spec.modes {
                return Err(format!(
                    "the model gives {} modes, [model.tracking] modes asks for {}",
                    m.frequencies_hz.len(),
                    spec.modes
                ));
            }
            let cl = clusters(&m.frequencies_hz, spec.cluster_gap);
            trackers.push(PoseTracker::new(m, &cl)?);
            let families = m.families.clone().unwrap_or_else(|| vec![String::new(); m.frequencies_hz.len()]);
            poses.push(PoseReference {
                frequencies_hz: m.frequencies_hz.clone(),
                families,
                clusters: cl,
                tracked: Vec::new(),
            });
        }
        let mut plans = Vec::new();
        for (name, pose, kind) in responses {
            let r = poses.get(pose).ok_or_else(|| format!("{name}: the model has no pose {}", pose + 1))?;
            let followed = resolve(&kind, r, spec.modes).map_err(|e| format!("{name}: {e}"))?;
            plans.push(ResponsePlan { name, pose, kind, modes: followed });
        }
        for (p, r) in poses.iter_mut().enumerate() {
            let mut t: Vec<usize> = Vec::new();
            for pl in plans.iter().filter(|pl| pl.pose == p) {
                for &i in &pl.modes {
                    let unit = r.clusters.iter().find(|c| c.contains(&i)).cloned().unwrap_or_else(|| vec![i]);
                    t.extend(unit);
                }
            }
            t.sort_unstable();
            t.dedup();
            r.tracked = t;
        }
        Ok(TrackedModel { inner, plan: TrackingPlan { spec, poses, responses: plans }, trackers })
    }

    /// The plan (reference, clusters, what each response follows).
    pub fn plan(&self) -> &TrackingPlan {
        &self.plan
    }

    /// Pair the modes of a sample at `x` with the reference's, per pose.
    pub fn track(&self, x: &[f64]) -> Result<TrackRecord, EvalError> {
        self.pair(&self.inner.modes(x, false)?)
    }

    /// Pair a sample's modes (one [`Modes`] per pose) with the reference's: the tracking's own
    /// cost, without the eigen-solve.
    pub fn pair(&self, modes: &[Modes]) -> Result<TrackRecord, EvalError> {
        if modes.len() != self.trackers.len() {
            return Err(EvalError::Model(format!(
                "tracking: {} poses, the reference has {}",
                modes.len(),
                self.trackers.len()
            )));
        }
        let poses = self.trackers.iter().zip(modes).map(|(t, m)| t.track(m)).collect::<Result<Vec<_>, _>>()?;
        Ok(TrackRecord { poses })
    }

    /// The responses of a sample's tracking.
    pub fn responses(&self, rec: &TrackRecord) -> Vec<f64> {
        self.plan.responses.iter().map(|p| response_value(p, &rec.poses[p.pose])).collect()
    }
}

impl Model for TrackedModel {
    fn response_names(&self) -> Vec<String> {
        self.plan.responses.iter().map(|p| p.name.clone()).collect()
    }

    fn evaluate(&self, x: &[f64]) -> Result<Vec<f64>, EvalError> {
        self.evaluate_recorded(0, x).map(|e| e.y)
    }

    fn evaluate_recorded(&self, _index: usize, x: &[f64]) -> Result<Evaluated, EvalError> {
        let rec = self.track(x)?;
        let y = check_finite(&self.response_names(), self.responses(&rec))?;
        Ok(Evaluated { y, tracking: Some(rec) })
    }

    fn modes(&self, x: &[f64], reference: bool) -> Result<Vec<Modes>, EvalError> {
        self.inner.modes(x, reference)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_parse() {
        use ModalResponse::*;
        assert_eq!(ModalResponse::parse("f12"), Some(Sorted(12)));
        assert_eq!(ModalResponse::parse("mode3"), Some(Mode(3)));
        assert_eq!(ModalResponse::parse("cluster2_mean"), Some(ClusterMean(2)));
        assert_eq!(ModalResponse::parse("cluster1_spread"), Some(ClusterSpread(1)));
        assert_eq!(ModalResponse::parse("lateral2"), Some(Family("lateral".into(), 2)));
        for bad in ["f0", "f01", "mode", "cluster1", "cluster_mean", "lateral", "x1", "f1a", "mode257"] {
            assert_eq!(ModalResponse::parse(bad), None, "{bad}");
        }
        assert!(!Sorted(1).is_tracked() && Mode(1).is_tracked());
    }

    #[test]
    fn clusters_are_runs_within_the_gap() {
        let f = [10.0, 10.1, 10.25, 12.0, 20.0, 20.3];
        assert_eq!(clusters(&f, 0.02), vec![vec![0, 1, 2], vec![4, 5]]);
        assert_eq!(clusters(&f, 0.0), Vec::<Vec<usize>>::new());
        assert_eq!(clusters(&[1.0, 1.0], 0.0), vec![vec![0, 1]]);
    }

    #[test]
    fn the_spec_validates_and_defaults() {
        let r = [ModalResponse::Mode(6)];
        let s = TrackingSpec::from_raw(None, &r).unwrap().unwrap();
        assert_eq!((s.modes, s.cluster_gap, s.min_mac), (10, 0.02, 0.8));
        assert_eq!(TrackingSpec::from_raw(None, &[ModalResponse::Sorted(1)]).unwrap(), None);
        let raw = RawTracking { modes: Some(6), ..Default::default() };
        assert!(TrackingSpec::from_raw(Some(raw), &r).is_err());
        let raw = RawTracking { reference: Some(toml::Value::String("worst".into())), ..Default::default() };
        assert!(TrackingSpec::from_raw(Some(raw), &r).is_err());
        let raw = RawTracking { min_mac: Some(1.5), ..Default::default() };
        assert!(TrackingSpec::from_raw(Some(raw), &r).is_err());
    }
}
