//! The whole PaQuad PM (paper eqs. (31)-(35)): four translation and four bar substructures and
//! the ATP, joined by the R joints of eq. (31) (bar lugs iN8, iN9 on slider node iN7, all DoFs
//! shared but the rotation about s_{2,i}, one common pin rotation for both lugs) and the S
//! joints of eqs. (32)-(33) (3-axis springs between bar node iN2 and the in-part end at D_i).
//! The base is fixed. M and K are assembled and reduced by the FE core (eq. (34), with its typo
//! fixed: K sums the stiffness matrices), and eq. (35) is solved by [`crate::modal`].

use super::atp::{self, AtpNodes};
use super::bar::{self, BarNodes};
use super::builder::{diag6, Builder};
use super::file::{FileError, Mechanism};
use super::translation::{self, TranslationNodes};
use crate::fe::{Constraint, FrameModel, Material, Term};
use crate::kinematics::{IkError, IkSolution, Pose};
use crate::modal::{self, Method, ModalError, ModalOptions, ReducedSystem};

/// Why an evaluation failed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum MechanismError {
    /// Bad mechanism file or design override.
    #[error(transparent)]
    File(#[from] FileError),
    /// The pose cannot be reached.
    #[error("inverse kinematics: {0}")]
    Ik(#[from] IkError),
    /// The pose makes a part degenerate (e.g. in-part 1 moved past the central screw's end).
    #[error("geometry at this pose: {0}")]
    Geometry(String),
    /// The FE model or the eigen solve failed.
    #[error("modal analysis: {0}")]
    Modal(#[from] ModalError),
}

/// The built frame model of the mechanism at one pose, with the node ids of each part.
#[derive(Debug, Clone)]
pub struct BuiltMechanism {
    /// The frame model.
    pub model: FrameModel,
    /// The inverse kinematics it was built from.
    pub ik: IkSolution,
    /// Translation substructures, limbs 1..4.
    pub translation: [TranslationNodes; 4],
    /// Bar substructures, limbs 1..4.
    pub bars: [BarNodes; 4],
    /// The ATP.
    pub atp: AtpNodes,
}

/// Build the mechanism's frame model at a pose (design already applied to `mech`).
pub fn build(mech: &Mechanism, pose: Pose) -> Result<BuiltMechanism, MechanismError> {
    let ik = mech.kinematics().solve(pose)?;
    // Eq. (4): in-part 1 sits e below in-part 2; the central screw's lower element R7E1 runs
    // from its end (l_hj below the screw top) up to in-part 1 and must keep a length.
    let r7e1 = mech.design.l_hj - mech.geometry.out_part_height - ik.e;
    if r7e1 < 0.005 || ik.e < 0.0 {
        return Err(MechanismError::Geometry(format!(
            "in-part 1 is e = {:.4} m below in-part 2 (gamma = {}), which leaves the central screw's lower element {:.4} m long (need >= 0.005 m and e >= 0)",
            ik.e, pose.gamma, r7e1
        )));
    }
    Ok(build_from_ik(mech, ik))
}

/// Build from an already solved inverse kinematics.
pub fn build_from_ik(mech: &Mechanism, ik: IkSolution) -> BuiltMechanism {
    let mt = &mech.material;
    let mut b = Builder::new(Material { name: "45# steel".into(), e: mt.e, g: mt.g, rho: mt.rho }, mech.options.mesh);
    let translation: [TranslationNodes; 4] = std::array::from_fn(|k| translation::build(&mut b, mech, &ik, k));
    let bars: [BarNodes; 4] = std::array::from_fn(|k| bar::build(&mut b, mech, &ik, k));
    let atp = atp::build(&mut b, mech, &ik);
    for k in 0..4 {
        // Eq. (31): R joint about s_{2,i} (global x or y); both lugs share the pin rotation.
        let rot = if ik.s2[k].x.abs() > 0.5 { 3 } else { 4 };
        let slider = translation[k].n[6];
        let (l8, l9) = (bars[k].n[7], bars[k].n[8]);
        b.joint(slider, l8, &[rot]);
        b.joint(slider, l9, &[rot]);
        b.model.constraints.push(Constraint {
            slave_node: l9,
            slave_dof: rot,
            terms: std::iter::once(Term { node: l8, dof: rot, coef: 1.0 }).collect(),
        });
        // Eqs. (32)-(33): S joint as 3 translational springs.
        let ks = mech.stiffness.s_joint;
        b.spring(bars[k].n[1], atp.d[k], diag6([ks[0], ks[1], ks[2], 0.0, 0.0, 0.0]));
    }
    BuiltMechanism { model: b.model, ik, translation, bars, atp }
}

/// Frequencies below this (Hz) count as zero-stiffness (mechanism) modes in [`evaluate`].
pub const ZERO_MODE_HZ: f64 = 0.5;

/// Result of [`evaluate`].
#[derive(Debug, Clone, PartialEq)]
pub struct Evaluation {
    /// Actuator travels q_1..q_4, m.
    pub actuators_m: [f64; 4],
    /// Lowest natural frequencies, Hz, ascending.
    pub frequencies_hz: Vec<f64>,
    /// Mode shapes (all node DoFs, M-orthonormal), when asked for.
    pub shapes: Option<Vec<Vec<f64>>>,
    /// Free DoFs of the reduced model.
    pub n_free_dofs: usize,
}

/// Options of [`evaluate_with`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EvalOptions {
    /// Number of modes.
    pub n_modes: usize,
    /// Return mode shapes.
    pub want_shapes: bool,
    /// Eigen route.
    pub method: Method,
}

/// Frequencies of the PaQuad PM at a pose for a design: `design` overrides Table 3
/// parameters by name (e.g. `[("h_ip2", 0.38)]`). The entry point of the study engine.
///
/// Uses the sparse shift-invert Lanczos route: on this model the dense route (Cholesky of M,
/// standard problem) loses up to 0.5 % on mode 2, because its error scales with
/// lambda_max / lambda_min and the model's stiff short members make that ratio ~1e8.
pub fn evaluate(
    mech: &Mechanism,
    design: &[(&str, f64)],
    pose: Pose,
    n_modes: usize,
) -> Result<Evaluation, MechanismError> {
    evaluate_with(mech, design, pose, EvalOptions { n_modes, want_shapes: false, method: Method::ShiftInvert })
}

/// [`evaluate`] with shapes and the eigen route selectable.
pub fn evaluate_with(
    mech: &Mechanism,
    design: &[(&str, f64)],
    pose: Pose,
    opts: EvalOptions,
) -> Result<Evaluation, MechanismError> {
    evaluate_with_start(mech, design, pose, opts, None)
}

/// The per-study start of the shift-invert Lanczos ([`modal::WarmStart`]): from the modes of
/// `mech` (the nominal design of a study) at `pose`, for evaluations that want `n_modes`.
/// Compute it once per study and pose, never from a previous sample.
pub fn warm_start(mech: &Mechanism, pose: Pose, n_modes: usize) -> Result<modal::WarmStart, MechanismError> {
    let sys = reduced_system(mech, pose)?;
    Ok(modal::WarmStart::from_nominal(&sys.k, &sys.m, n_modes.min(sys.n()), n_modes)?)
}

/// [`evaluate_with`] with the eigen-solve started from a per-study [`modal::WarmStart`] (see
/// [`warm_start`]). The frequencies agree with [`evaluate_with`]'s to the solver's tolerance
/// (tested to 1e-10 relative); they depend on the design, the pose and the start only.
pub fn evaluate_with_start(
    mech: &Mechanism,
    design: &[(&str, f64)],
    pose: Pose,
    opts: EvalOptions,
    warm: Option<&modal::WarmStart>,
) -> Result<Evaluation, MechanismError> {
    let owned;
    let m = if design.is_empty() {
        mech
    } else {
        owned = mech.with_design(design)?;
        &owned
    };
    let built = build(m, pose)?;
    // The FE core flags eigenvalues below 1e-10 max(K_ii/M_ii) as zero modes; that scale grows
    // like h^-4 under mesh refinement (at mesh = 4 it reaches ~49 Hz here), so the solver is
    // asked to allow them and the mechanism-mode check is made here instead, on the
    // frequencies: a zero-stiffness mode of this model shows up below 1e-3 Hz, its lowest
    // elastic mode is above 10 Hz in every variant.
    let res = modal::solve_from(
        &built.model,
        &ModalOptions {
            n_modes: opts.n_modes,
            want_shapes: opts.want_shapes,
            method: opts.method,
            max_rigid_modes: opts.n_modes,
        },
        warm,
    )?;
    let zero = res.frequencies_hz.iter().filter(|f| **f < ZERO_MODE_HZ).count();
    if zero > 0 {
        return Err(MechanismError::Modal(ModalError::Mechanism { zero_modes: zero, allowed: 0 }));
    }
    Ok(Evaluation {
        actuators_m: built.ik.q,
        frequencies_hz: res.frequencies_hz,
        shapes: res.shapes,
        n_free_dofs: res.n_free_dofs,
    })
}

/// The reduced M and K of the mechanism at a pose (for export and checks).
pub fn reduced_system(mech: &Mechanism, pose: Pose) -> Result<ReducedSystem, MechanismError> {
    let built = build(mech, pose)?;
    Ok(ReducedSystem::new(&built.model)?)
}
