//! The modal solver: lowest natural frequencies and mode shapes of `K phi = w^2 M phi`
//! (paper eq. (35)) on the reduced system `K_r`, `M_r` of a [`FrameModel`], and the static
//! solve `K_r u_r = F_r`.
//!
//! Two routes, which agree (tested):
//! * [`Method::Dense`]: Cholesky `K + tau M = L L^T`, `C = L^-1 M L^-T`, the symmetric
//!   eigensolver of faer, `lambda = 1/mu - tau`, back-transform `phi = L^-T y / sqrt(mu)`
//!   ([`dense`]: accurate for the lowest eigenvalues of stiff models).
//! * [`Method::ShiftInvert`]: sparse `L D L^T` of `K - sigma M` ([`ldl`]) and Lanczos in the
//!   M inner product with full reorthogonalization, checked by a Sturm count ([`lanczos`]);
//!   the fastest route for FE matrices (RUST-NOTES.md). A study's [`WarmStart`] fixes its
//!   start vector and shift `sigma`; its opt-in block variant ([`block`]) starts from the
//!   nominal modes.
//!
//! The dense route loses the low modes' digits on stiff models (its error grows like
//! `eps * lambda_max / lambda_i`: on the PaQuad, up to 5 % at +-10 % designs); the accurate
//! dense oracle of the tests is [`dense::lowest_by_inversion`].
//!
//! [`ReducedSystem::new`] assembles `K_r` and `M_r` directly on one structural pattern per
//! model topology ([`reduce`]); the pattern, and the solver's AMD ordering of it, are cached
//! per thread and reused across the designs and poses of a study. Neither cache can change a
//! result (each is a deterministic function of what it is keyed by; tested in
//! `tests/mechanism/speed.rs`).
//!
//! [`solve_from`] (what every model evaluation calls) takes the fast form of the shift-invert
//! route, [`evaluator`]: per topology and thread it caches the union pattern already in the
//! factor's order, the slot of every element contribution and the structure of `L`
//! ([`ldl::LdlSymbolic`]), and runs the same Lanczos, Sturm check and deflation
//! ([`lanczos::eigen_pencil`]) in that order; [`solve_general`] is the route through
//! [`ReducedSystem`] (the two agree to rounding: `tests/mechanism/fastpath.rs`).
//!
//! [`Method::Auto`] takes the dense route up to [`AUTO_DENSE_MAX`] reduced DoFs.
//! Every kernel runs sequentially (`Par::Seq` for the dense factorizations); callers
//! parallelize over samples.
//!
//! Zero-stiffness (rigid-body / mechanism) modes are eigenvalues below
//! `ZERO_TOL * lambda_scale` with `lambda_scale = max_i K_ii / M_ii`; more of them than
//! [`ModalOptions::max_rigid_modes`] is a [`ModalError::Mechanism`]. Allowed zero modes are
//! reported among the frequencies (at or near 0 Hz).

pub mod block;
pub mod dense;
pub mod evaluator;
pub mod lanczos;
pub mod ldl;
pub mod mac;
pub mod reduce;
pub mod simd;

use faer::sparse::SparseColMat;

use crate::fe::{DofMap, FeError, FrameModel, Reduction};
pub use lanczos::WarmStart;

/// Reduced systems up to this many DoFs take the dense route under [`Method::Auto`].
pub const AUTO_DENSE_MAX: usize = 60;
/// Relative threshold (to `max K_ii/M_ii`) below which an eigenvalue counts as zero.
pub const ZERO_TOL: f64 = 1e-10;

/// Which eigen route to take.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Method {
    /// Dense up to [`AUTO_DENSE_MAX`] reduced DoFs, shift-invert Lanczos above.
    #[default]
    Auto,
    /// Dense Cholesky reduction to a standard problem and a full symmetric eigensolver.
    Dense,
    /// Sparse shift-invert Lanczos in the M inner product.
    ShiftInvert,
}

/// Options of [`solve`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ModalOptions {
    /// Number of lowest modes wanted (clamped to the number of free DoFs).
    pub n_modes: usize,
    /// Also return the mode shapes (expanded to all node DoFs, M-orthonormal).
    pub want_shapes: bool,
    /// Eigen route.
    pub method: Method,
    /// How many zero-frequency (rigid-body / mechanism) modes are allowed; default 0.
    pub max_rigid_modes: usize,
}

impl Default for ModalOptions {
    fn default() -> Self {
        ModalOptions { n_modes: 6, want_shapes: false, method: Method::Auto, max_rigid_modes: 0 }
    }
}

/// Result of [`solve`].
#[derive(Debug, Clone, PartialEq)]
pub struct ModalResult {
    /// Natural frequencies `sqrt(max(lambda, 0)) / 2 pi`, Hz, ascending.
    pub frequencies_hz: Vec<f64>,
    /// Eigenvalues `lambda = w^2`, rad^2/s^2, ascending.
    pub eigenvalues: Vec<f64>,
    /// Mode shapes over all node DoFs (`6 * n_nodes` each, node order, node DoF axes),
    /// M-orthonormal (`phi^T M phi = 1`), when asked for.
    pub shapes: Option<Vec<Vec<f64>>>,
    /// Number of free DoFs of the reduced system.
    pub n_free_dofs: usize,
}

/// Why a modal (or static) solve failed.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum ModalError {
    /// The model is malformed.
    #[error("malformed model: {0}")]
    Model(#[from] FeError),
    /// M is not positive definite on the free DoFs (a DoF without mass or inertia).
    #[error("the mass matrix is not positive definite on the free DoFs (a free DoF without mass or rotary inertia?)")]
    MassNotPositiveDefinite,
    /// More zero-stiffness modes than allowed.
    #[error("the model has at least {zero_modes} zero-stiffness (mechanism/rigid-body) modes, {allowed} allowed")]
    Mechanism { zero_modes: usize, allowed: usize },
    /// The iterative eigensolver did not converge.
    #[error("the eigensolver did not converge ({converged} of {wanted} modes after {steps} Lanczos steps)")]
    NoConvergence { converged: usize, wanted: usize, steps: usize },
    /// A NaN or infinity appeared in the matrices or the solution.
    #[error("non-finite value in the system matrices or the solution")]
    NonFinite,
    /// The stiffness matrix is singular (static solve of a mechanism).
    #[error("the stiffness matrix is singular on the free DoFs (mechanism): no static solution")]
    SingularStiffness,
}

/// The reduced system of a model: `K_r = T^T K T`, `M_r = T^T M T`, `F_r = T^T F`, and T.
#[derive(Debug, Clone)]
pub struct ReducedSystem {
    /// Reduced stiffness (both triangles stored). K and M share one structural pattern, which
    /// can hold explicitly stored zeros.
    pub k: SparseColMat<usize, f64>,
    /// Reduced mass (both triangles stored, the pattern of `k`).
    pub m: SparseColMat<usize, f64>,
    /// Reduced load (external loads and gravity).
    pub f: Vec<f64>,
    /// The transformation `u = T u_r`.
    pub reduction: Reduction,
}

impl ReducedSystem {
    /// Validate, assemble and reduce a model.
    pub fn new(model: &FrameModel) -> Result<Self, ModalError> {
        model.validate()?;
        let map = DofMap::new(model)?;
        let reduction = Reduction::new(model, &map)?;
        // K_r and M_r assembled directly, on one structural pattern per topology ([`reduce`])
        let (k, m, f) = ASSEMBLY.with(|c| reduce::reduce(model, &map, &reduction, &mut c.borrow_mut()))?;
        if k.val().iter().chain(m.val()).chain(f.iter()).any(|v| !v.is_finite()) {
            return Err(ModalError::NonFinite);
        }
        Ok(ReducedSystem { k, m, f, reduction })
    }
    /// Number of free DoFs.
    pub fn n(&self) -> usize {
        self.reduction.n_reduced
    }
}

thread_local! {
    /// The reduced-assembly plan of the last topology, per thread.
    static ASSEMBLY: std::cell::RefCell<reduce::PlanCache> = std::cell::RefCell::new(reduce::PlanCache::default());
    /// The sparse solver of [`eigen_reduced`], with its buffers and cached ordering, per thread.
    static SHIFT_INVERT: std::cell::RefCell<lanczos::ShiftInvert> = std::cell::RefCell::new(lanczos::ShiftInvert::new());
    /// The fast route of [`solve_from`] ([`evaluator`]), per thread.
    static EVALUATOR: std::cell::RefCell<evaluator::Evaluator> = std::cell::RefCell::new(evaluator::Evaluator::new());
}

/// Eigenpairs in reduced coordinates.
#[derive(Debug, Clone)]
pub struct Eigen {
    /// Eigenvalues, ascending.
    pub values: Vec<f64>,
    /// Eigenvectors (columns, M_r-orthonormal), when asked for.
    pub vectors: Option<faer::Mat<f64>>,
}

/// `max_i K_ii / M_ii` over the DoFs with positive mass: the scale of the zero threshold.
pub fn lambda_scale(k: &SparseColMat<usize, f64>, m: &SparseColMat<usize, f64>) -> f64 {
    let dk = diag(k);
    let dm = diag(m);
    let s = dk.iter().zip(&dm).filter(|(_, &b)| b > 0.0).map(|(a, b)| a.abs() / b).fold(0.0, f64::max);
    if s > 0.0 {
        s
    } else {
        1.0
    }
}

/// Diagonal of a sparse matrix.
pub fn diag(a: &SparseColMat<usize, f64>) -> Vec<f64> {
    let n = a.ncols();
    let (cp, ri, v) = (a.symbolic().col_ptr(), a.symbolic().row_idx(), a.val());
    let mut d = vec![0.0; n];
    for j in 0..n {
        for p in cp[j]..cp[j + 1] {
            if ri[p] == j {
                d[j] += v[p];
            }
        }
    }
    d
}

/// Check the count of zero modes among ascending eigenvalues.
pub(crate) fn check_zero_modes(values: &[f64], scale: f64, allowed: usize) -> Result<(), ModalError> {
    let z = values.iter().filter(|&&l| l < ZERO_TOL * scale).count();
    if z > allowed {
        return Err(ModalError::Mechanism { zero_modes: z, allowed });
    }
    Ok(())
}

/// Lowest `nev` eigenpairs of reduced matrices by the chosen route (for callers that reduce
/// once and solve many times, see also [`lanczos::ShiftInvert`] to reuse the symbolic
/// factorization).
pub fn eigen_reduced(
    k: &SparseColMat<usize, f64>,
    m: &SparseColMat<usize, f64>,
    nev: usize,
    want_vectors: bool,
    method: Method,
    max_rigid_modes: usize,
) -> Result<Eigen, ModalError> {
    eigen_reduced_from(k, m, nev, want_vectors, method, max_rigid_modes, None)
}

/// [`eigen_reduced`] with the shift-invert Lanczos started from a per-study [`WarmStart`]
/// (ignored by the dense route and when its size does not match).
pub fn eigen_reduced_from(
    k: &SparseColMat<usize, f64>,
    m: &SparseColMat<usize, f64>,
    nev: usize,
    want_vectors: bool,
    method: Method,
    max_rigid_modes: usize,
    warm: Option<&WarmStart>,
) -> Result<Eigen, ModalError> {
    let n = k.ncols();
    let dense = match method {
        Method::Dense => true,
        Method::ShiftInvert => false,
        Method::Auto => n <= AUTO_DENSE_MAX,
    };
    if dense {
        dense::eigen(k, m, nev, want_vectors, max_rigid_modes)
    } else {
        SHIFT_INVERT.with(|si| si.borrow_mut().eigen_from(k, m, nev, want_vectors, max_rigid_modes, warm))
    }
}

/// Lowest `opts.n_modes` natural frequencies (and shapes) of a frame model.
pub fn solve(model: &FrameModel, opts: &ModalOptions) -> Result<ModalResult, ModalError> {
    solve_from(model, opts, None)
}

/// [`solve`] with a per-study [`WarmStart`] for the shift-invert route.
///
/// The shift-invert route (and [`Method::Auto`] above [`AUTO_DENSE_MAX`] free DoFs) takes the
/// fast path of [`evaluator`]: the same result to rounding as [`solve_system_from`] on
/// [`ReducedSystem::new`], on a structure cached per topology and thread.
pub fn solve_from(
    model: &FrameModel,
    opts: &ModalOptions,
    warm: Option<&WarmStart>,
) -> Result<ModalResult, ModalError> {
    if opts.method != Method::Dense {
        let fast = EVALUATOR.with(|e| e.borrow_mut().solve_if_sparse(model, opts, warm));
        if let Some(r) = fast {
            return r;
        }
    }
    let sys = ReducedSystem::new(model)?;
    solve_system_from(&sys, opts, warm)
}

/// The lowest eigenpairs of a frame model's reduced pencil by shift-invert Lanczos on the fast
/// route's cached structure (this thread's [`evaluator::Evaluator`]): the eigenpairs of
/// [`eigen_reduced_from`] on [`ReducedSystem::new`]`(model)` (to the Lanczos tolerance, in the
/// same reduced coordinates, vectors M_r-orthonormal when `opts.want_shapes`), with the
/// reduction that expands them. Mode tracking calls this once per sample.
pub fn eigen_fast_from(
    model: &FrameModel,
    opts: &ModalOptions,
    warm: Option<&WarmStart>,
) -> Result<(Eigen, Reduction), ModalError> {
    EVALUATOR.with(|e| e.borrow_mut().eigen(model, opts, warm))
}

/// Lanczos steps of the last fast-route solve ([`solve_from`]) on this thread (diagnostics:
/// `paquad bench` reports their mean).
pub fn last_lanczos_steps() -> usize {
    EVALUATOR.with(|e| e.borrow().last_steps)
}

/// The old general route of [`solve_from`]: [`ReducedSystem::new`], then
/// [`solve_system_from`] (sparse matrices in the reduced DoF order, the general
/// [`lanczos::ShiftInvert`]). The reference the fast path is tested against.
pub fn solve_general(
    model: &FrameModel,
    opts: &ModalOptions,
    warm: Option<&WarmStart>,
) -> Result<ModalResult, ModalError> {
    let sys = ReducedSystem::new(model)?;
    solve_system_from(&sys, opts, warm)
}

/// [`solve`] on an already reduced system.
pub fn solve_system(sys: &ReducedSystem, opts: &ModalOptions) -> Result<ModalResult, ModalError> {
    solve_system_from(sys, opts, None)
}

/// [`solve_system`] with a per-study [`WarmStart`] for the shift-invert route.
pub fn solve_system_from(
    sys: &ReducedSystem,
    opts: &ModalOptions,
    warm: Option<&WarmStart>,
) -> Result<ModalResult, ModalError> {
    let n = sys.n();
    let nev = opts.n_modes.min(n);
    let eig = eigen_reduced_from(&sys.k, &sys.m, nev, opts.want_shapes, opts.method, opts.max_rigid_modes, warm)?;
    let frequencies_hz = eig.values.iter().map(|&l| l.max(0.0).sqrt() / (2.0 * std::f64::consts::PI)).collect();
    let shapes = eig.vectors.map(|v| {
        (0..v.ncols())
            .map(|c| {
                let ur: Vec<f64> = (0..n).map(|r| v[(r, c)]).collect();
                sys.reduction.expand(&ur)
            })
            .collect()
    });
    Ok(ModalResult { frequencies_hz, eigenvalues: eig.values, shapes, n_free_dofs: n })
}

/// Static displacements under the model's loads and gravity: `K_r u_r = F_r`, expanded to all
/// node DoFs (`6 * n_nodes`, node order, m and rad).
pub fn static_solve(model: &FrameModel) -> Result<Vec<f64>, ModalError> {
    let sys = ReducedSystem::new(model)?;
    let ur = lanczos::solve_spd(&sys.k, &sys.f).ok_or(ModalError::SingularStiffness)?;
    if ur.iter().any(|v| !v.is_finite()) {
        return Err(ModalError::NonFinite);
    }
    Ok(sys.reduction.expand(&ur))
}
