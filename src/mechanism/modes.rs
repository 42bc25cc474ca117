//! The lowest modes of the PaQuad PM in reduced coordinates, for mode tracking
//! ([`crate::models::tracking`]): frequencies, the M_r-orthonormal eigenvectors of eq. (35) on
//! the reduced system, and for a reference design also the reduced mass matrix M_r (the metric
//! of the mass-weighted MAC) and each mode's family ([`super::diagnostics::classify_modes`]).
//!
//! The reduced DoFs are the master DoFs of the constraint elimination; the mechanism's topology
//! (nodes, elements per part, joints) does not depend on the design parameters or the pose, so
//! the reduced coordinates of two designs name the same node DoFs and their shapes can be
//! compared entry by entry. The reduced M_r gives the same inner products as the full mass
//! matrix on the expanded shapes (`u = T u_r`: `u^T M u = u_r^T M_r u_r`).

use faer::sparse::SparseColMat;
use faer::Mat;

use super::assembly::{build, MechanismError, ZERO_MODE_HZ};
use super::diagnostics::{classify_modes, ModeFamily};
use super::file::Mechanism;
use crate::kinematics::Pose;
use crate::modal::{self, Method, ModalError, ModalOptions, ReducedSystem, WarmStart};

/// The lowest modes of one design at one pose.
#[derive(Debug, Clone)]
pub struct ReducedModes {
    /// Natural frequencies, Hz, ascending.
    pub frequencies_hz: Vec<f64>,
    /// Eigenvectors in reduced coordinates (n_r x modes), M_r-orthonormal.
    pub vectors: Mat<f64>,
    /// The reduced mass matrix M_r (kg, kg m, kg m^2 entries), when asked for.
    pub mass: Option<SparseColMat<usize, f64>>,
    /// Each mode's family, when asked for.
    pub families: Option<Vec<ModeFamily>>,
}

/// The lowest `n_modes` modes of `mech` (design applied) at `pose`, the Lanczos started from
/// `warm` (see [`super::warm_start`]); with `reference` also M_r and the families. A zero
/// (mechanism) mode is an error, as in [`super::evaluate_with_start`].
pub fn reduced_modes(
    mech: &Mechanism,
    pose: Pose,
    n_modes: usize,
    warm: Option<&WarmStart>,
    reference: bool,
) -> Result<ReducedModes, MechanismError> {
    let built = build(mech, pose)?;
    // A sample (the per-sample path of a tracked study) takes the fast route; the reference
    // design, once per study, the general one, which also gives M_r. Both return the
    // eigenvectors in the reduced coordinates of `ReducedSystem::new`.
    let (eig, sys) = if reference {
        let sys = ReducedSystem::new(&built.model)?;
        let nev = n_modes.min(sys.n());
        (modal::eigen_reduced_from(&sys.k, &sys.m, nev, true, Method::ShiftInvert, nev, warm)?, Some(sys))
    } else {
        let opts = ModalOptions { n_modes, want_shapes: true, method: Method::ShiftInvert, max_rigid_modes: n_modes };
        (modal::eigen_fast_from(&built.model, &opts, warm)?.0, None)
    };
    let frequencies_hz: Vec<f64> =
        eig.values.iter().map(|&l| l.max(0.0).sqrt() / (2.0 * std::f64::consts::PI)).collect();
    let zero = frequencies_hz.iter().filter(|f| **f < ZERO_MODE_HZ).count();
    if zero > 0 {
        return Err(MechanismError::Modal(ModalError::Mechanism { zero_modes: zero, allowed: 0 }));
    }
    let vectors = eig.vectors.ok_or(MechanismError::Modal(ModalError::NonFinite))?;
    let (mass, families) = if let Some(sys) = sys {
        let shapes: Vec<Vec<f64>> =
            (0..vectors.ncols()).map(|c| sys.reduction.expand(vectors.col_as_slice(c))).collect();
        let fam = classify_modes(&built, &frequencies_hz, &shapes, super::paper::CLUSTER_TOL)
            .map_err(|e| MechanismError::Modal(ModalError::Model(e)))?;
        (Some(sys.m.clone()), Some(fam.into_iter().map(|(f, _)| f).collect()))
    } else {
        (None, None)
    };
    Ok(ReducedModes { frequencies_hz, vectors, mass, families })
}
