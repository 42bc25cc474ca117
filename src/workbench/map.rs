//! Workspace maps of the natural frequencies (the paper's Fig. 6, Section 4.1): the lowest
//! frequencies of eq. (35) over an `alpha x beta` grid of orientations at a fixed height `z` and
//! spin `gamma`.
//!
//! One level of parallelism: rayon over grid points in a pool of `threads` threads, each
//! evaluation sequential inside ([`crate::mechanism::evaluate`] runs its solver with
//! `Par::Seq`). The points come back in grid order (alpha outer, beta inner) whatever the
//! thread count, and each point's numbers do not depend on which thread computed it, so the map
//! is identical for any `threads`. A point that cannot be reached (inverse kinematics fails,
//! e.g. an actuator travel outside its stroke) or whose eigen solve fails is recorded with its
//! status and error message, not turned into a crash or a NaN.

use rayon::prelude::*;

use crate::io::progress::Progress;
use crate::mechanism::paper::{family_frequencies_widening, Matching};
use crate::mechanism::{evaluate, Mechanism, MechanismError, Pose};

/// Why a map could not be computed at all (bad input, no thread pool).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum MapError {
    /// A grid axis is malformed.
    #[error("{axis}: {message}")]
    Axis {
        /// Which axis (`--alpha-range`, ...).
        axis: String,
        /// What is wrong.
        message: String,
    },
    /// A field of the [`MapSpec`] is out of range.
    #[error("{field} {message}")]
    Field {
        /// The field (`modes`, ...).
        field: &'static str,
        /// What is wrong.
        message: String,
    },
    /// The family pairing maps its paired columns, so the number of modes is fixed.
    #[error(
        "the family pairing maps the {columns} paired columns: the number of modes must be {columns}, got {modes}"
    )]
    FamilyColumns {
        /// The paired columns.
        columns: usize,
        /// The number of modes asked for.
        modes: usize,
    },
    /// Bad scalar input (z, gamma, an empty grid).
    #[error("{0}")]
    Input(String),
    /// The rayon pool could not be built.
    #[error("cannot build a pool of {threads} threads: {message}")]
    Threads {
        /// Threads asked for.
        threads: usize,
        /// Why.
        message: String,
    },
}

/// Grid values `lo, lo + step, ..., hi` in degrees. `hi - lo` must be a whole number `n` of
/// steps (to 1e-9 of a step); value `i` is computed as `(lo (n - i) + hi i) / n`, so a range
/// symmetric about 0 (`lo = -hi`) gives an exactly symmetric grid (`-v` is in it, bit for bit,
/// for every `v`), whatever the step.
pub fn axis_deg(name: &str, lo: f64, hi: f64, step: f64) -> Result<Vec<f64>, MapError> {
    let bad = |m: &str| MapError::Axis { axis: name.to_string(), message: m.to_string() };
    if !(lo.is_finite() && hi.is_finite() && step.is_finite()) {
        return Err(bad("range and step must be finite"));
    }
    if hi < lo {
        return Err(bad(&format!("range {lo},{hi}: the upper end is below the lower end")));
    }
    if step <= 0.0 {
        return Err(bad(&format!("step {step} must be positive")));
    }
    let n = ((hi - lo) / step).round();
    if ((hi - lo) / step - n).abs() > 1e-9 {
        return Err(bad(&format!("range {lo},{hi} is not a whole number of steps of {step}")));
    }
    if n > 10_000.0 {
        return Err(bad("more than 10001 grid values"));
    }
    let n = n as usize;
    if n == 0 {
        return Ok(vec![lo]);
    }
    let nf = n as f64;
    Ok((0..=n).map(|i| (lo * (n - i) as f64 + hi * i as f64) / nf).collect())
}

/// What to map.
#[derive(Debug, Clone, PartialEq)]
pub struct MapSpec {
    /// Height of O', m.
    pub z: f64,
    /// Spin angle gamma, rad.
    pub gamma: f64,
    /// alpha grid values, degrees (converted with `f64::to_radians`).
    pub alpha_deg: Vec<f64>,
    /// beta grid values, degrees.
    pub beta_deg: Vec<f64>,
    /// Number of modes per point (with [`Matching::Family`]: the six paired columns).
    pub n_modes: usize,
    /// Columns: the lowest `n_modes` frequencies in ascending order ([`Matching::Order`]), or
    /// the frequencies paired by mode family as with the paper's Table 2 (two lateral, two
    /// torsion, two vertical: [`crate::mechanism::paper::family_frequencies_widening`]), which
    /// follow a kind of mode across the grid instead of its rank.
    pub matching: Matching,
}

impl MapSpec {
    /// Names of the frequency columns: `f1..fN`, or `lateral_1, lateral_2, torsion_1,
    /// torsion_2, vertical_1, vertical_2` when paired by family.
    pub fn columns(&self) -> Vec<String> {
        match self.matching {
            Matching::Order => (1..=self.n_modes).map(|k| format!("f{k}")).collect(),
            Matching::Family => FAMILY_COLUMNS.iter().map(|s| s.to_string()).collect(),
        }
    }

    /// Number of grid points.
    pub fn len(&self) -> usize {
        self.alpha_deg.len() * self.beta_deg.len()
    }

    /// True when the grid is empty.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// (alpha, beta) in degrees of grid point `i` (alpha outer, beta inner).
    pub fn point_deg(&self, i: usize) -> (f64, f64) {
        let nb = self.beta_deg.len();
        (self.alpha_deg[i / nb], self.beta_deg[i % nb])
    }

    /// Check the spec (finite z and gamma, modes, a non-empty grid, six columns with the
    /// family pairing).
    pub fn validate(&self) -> Result<(), MapError> {
        if !(self.z.is_finite() && self.gamma.is_finite()) {
            return Err(MapError::Input("z and gamma must be finite".into()));
        }
        if self.n_modes == 0 {
            return Err(MapError::Field { field: "modes", message: "must be at least 1".into() });
        }
        if self.matching == Matching::Family && self.n_modes != FAMILY_COLUMNS.len() {
            return Err(MapError::FamilyColumns { columns: FAMILY_COLUMNS.len(), modes: self.n_modes });
        }
        if self.is_empty() {
            return Err(MapError::Input("the grid is empty".into()));
        }
        Ok(())
    }
}

/// Outcome class of one grid point.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PointStatus {
    /// Frequencies computed.
    Ok,
    /// The inverse kinematics failed (outside the workspace).
    Unreachable,
    /// The FE model or eigen solve failed, or the design is invalid.
    Failed,
}

impl PointStatus {
    /// Name written to the table's `status` column.
    pub fn as_str(self) -> &'static str {
        match self {
            PointStatus::Ok => "ok",
            PointStatus::Unreachable => "unreachable",
            PointStatus::Failed => "failed",
        }
    }
}

/// One evaluated grid point.
#[derive(Debug, Clone, PartialEq)]
pub struct MapPoint {
    /// alpha, degrees (the grid value).
    pub alpha_deg: f64,
    /// beta, degrees.
    pub beta_deg: f64,
    /// Status of the evaluation.
    pub status: PointStatus,
    /// Actuator travels q_1..q_4, m (when reachable).
    pub actuators_m: Option<[f64; 4]>,
    /// Lowest frequencies, Hz, ascending (empty unless `status == Ok`).
    pub frequencies_hz: Vec<f64>,
    /// Error message (unless `status == Ok`).
    pub error: Option<String>,
}

impl MapPoint {
    /// alpha, rad.
    pub fn alpha(&self) -> f64 {
        self.alpha_deg.to_radians()
    }
    /// beta, rad.
    pub fn beta(&self) -> f64 {
        self.beta_deg.to_radians()
    }
}

/// A computed map: the spec and one point per grid node in grid order.
#[derive(Debug, Clone, PartialEq)]
pub struct WorkspaceMap {
    /// What was mapped.
    pub spec: MapSpec,
    /// Points, alpha outer, beta inner.
    pub points: Vec<MapPoint>,
}

impl WorkspaceMap {
    /// The point at grid indices (alpha index, beta index).
    pub fn at(&self, ia: usize, ib: usize) -> &MapPoint {
        &self.points[ia * self.spec.beta_deg.len() + ib]
    }

    /// Number of points with status ok.
    pub fn n_ok(&self) -> usize {
        self.points.iter().filter(|p| p.status == PointStatus::Ok).count()
    }

    /// Mode `k` (0-based) as a grid of `Option<f64>` (None where not computed), rows = alpha.
    pub fn mode_grid(&self, k: usize) -> Vec<Vec<Option<f64>>> {
        let nb = self.spec.beta_deg.len();
        self.points.chunks(nb).map(|row| row.iter().map(|p| p.frequencies_hz.get(k).copied()).collect()).collect()
    }

    /// Grid indices and value of the largest and smallest computed value of mode `k`.
    pub fn extremes(&self, k: usize) -> Option<((f64, f64, f64), (f64, f64, f64))> {
        let vals: Vec<(f64, f64, f64)> =
            self.points.iter().filter_map(|p| p.frequencies_hz.get(k).map(|&f| (p.alpha_deg, p.beta_deg, f))).collect();
        let max = vals.iter().copied().fold(None, |m: Option<(f64, f64, f64)>, v| match m {
            Some(m) if m.2 >= v.2 => Some(m),
            _ => Some(v),
        })?;
        let min = vals.iter().copied().fold(None, |m: Option<(f64, f64, f64)>, v| match m {
            Some(m) if m.2 <= v.2 => Some(m),
            _ => Some(v),
        })?;
        Some((max, min))
    }
}

/// Column names of a map paired by family ([`Matching::Family`]).
pub const FAMILY_COLUMNS: [&str; 6] = ["lateral_1", "lateral_2", "torsion_1", "torsion_2", "vertical_1", "vertical_2"];

fn evaluate_point(mech: &Mechanism, spec: &MapSpec, i: usize) -> MapPoint {
    let (a, b) = spec.point_deg(i);
    let pose = Pose::new(spec.z, a.to_radians(), b.to_radians(), spec.gamma);
    if spec.matching == Matching::Family {
        let (q, res) = match mech.kinematics().solve(pose) {
            Ok(sol) => (Some(sol.q), family_frequencies_widening(mech, pose)),
            Err(e) => (None, Err(e.to_string())),
        };
        let status = match (&q, &res) {
            (None, _) => PointStatus::Unreachable,
            (Some(_), Err(_)) => PointStatus::Failed,
            (Some(_), Ok(_)) => PointStatus::Ok,
        };
        return match res {
            Ok(f) => {
                MapPoint { alpha_deg: a, beta_deg: b, status, actuators_m: q, frequencies_hz: f.to_vec(), error: None }
            }
            Err(e) => MapPoint {
                alpha_deg: a,
                beta_deg: b,
                status,
                actuators_m: q,
                frequencies_hz: Vec::new(),
                error: Some(e),
            },
        };
    }
    match evaluate(mech, &[], pose, spec.n_modes) {
        Ok(ev) => MapPoint {
            alpha_deg: a,
            beta_deg: b,
            status: PointStatus::Ok,
            actuators_m: Some(ev.actuators_m),
            frequencies_hz: ev.frequencies_hz,
            error: None,
        },
        Err(e) => {
            let status = match e {
                MechanismError::Ik(_) => PointStatus::Unreachable,
                _ => PointStatus::Failed,
            };
            // Record the travels when the kinematics did solve (the solve itself failed).
            let actuators_m =
                if status == PointStatus::Failed { mech.kinematics().solve(pose).ok().map(|s| s.q) } else { None };
            MapPoint {
                alpha_deg: a,
                beta_deg: b,
                status,
                actuators_m,
                frequencies_hz: Vec::new(),
                error: Some(e.to_string()),
            }
        }
    }
}

/// Evaluate the map of `mech` (design already applied) in a pool of `threads` threads,
/// reporting each finished point to `progress`. Results are identical for any `threads`.
pub fn compute_map(
    mech: &Mechanism,
    spec: &MapSpec,
    threads: usize,
    progress: &dyn Progress,
) -> Result<WorkspaceMap, MapError> {
    spec.validate()?;
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads.max(1))
        .build()
        .map_err(|e| MapError::Threads { threads, message: e.to_string() })?;
    progress.start("map", spec.len() as u64, 0);
    let points: Vec<MapPoint> = pool.install(|| {
        (0..spec.len())
            .into_par_iter()
            .with_max_len(1)
            .map(|i| {
                let p = evaluate_point(mech, spec, i);
                progress.advance(1);
                p
            })
            .collect()
    });
    progress.finish();
    Ok(WorkspaceMap { spec: spec.clone(), points })
}

/// The map as a result table: `alpha_rad, beta_rad, alpha_deg, beta_deg, q_1..q_4,
/// f1..fN` (or the family columns of [`MapSpec::columns`]; Hz, missing where not computed),
/// `status`, `error` (missing when ok).
pub fn map_table(map: &WorkspaceMap) -> crate::io::tables::Table {
    let pts = &map.points;
    let mut t = crate::io::tables::Table::new("map")
        .f64("alpha_rad", pts.iter().map(|p| p.alpha()).collect())
        .f64("beta_rad", pts.iter().map(|p| p.beta()).collect())
        .f64("alpha_deg", pts.iter().map(|p| p.alpha_deg).collect())
        .f64("beta_deg", pts.iter().map(|p| p.beta_deg).collect());
    for j in 0..4 {
        t = t.opt_f64(&format!("q_{}", j + 1), pts.iter().map(|p| p.actuators_m.map(|q| q[j])).collect());
    }
    for (k, name) in map.spec.columns().iter().enumerate() {
        t = t.opt_f64(name, pts.iter().map(|p| p.frequencies_hz.get(k).copied()).collect());
    }
    t.str("status", pts.iter().map(|p| p.status.as_str().to_string()).collect())
        .opt_str("error", pts.iter().map(|p| p.error.clone()).collect())
}
