//! The fast route of [`super::solve_from`] for the shift-invert solver: one structure per model
//! topology, cached per thread, holding everything about an evaluation that does not depend on
//! the numbers (the union pattern of `K_r` and `M_r` already in the AMD order of the factor,
//! where each upper-triangle element entry adds into it, and the structure of `L`), so that an
//! evaluation only adds the upper triangles of its element blocks ([`assemble_upper`]) into two
//! value arrays (eqs. (13)-(14), (17), (30), (34); M's lower triangle is the mirror, K's is
//! never read), factors on the cached structure ([`LdlSymbolic`]) and runs the shift-invert
//! Lanczos of [`super::lanczos`] (eq. (35)) in the factor's ordering, its products with M
//! by groups of rows with one pattern (`MassGroups`; 75 groups of 1 to 6 rows for the
//! PaQuad PM's 315, one x load per column of a group: `paquad bench` 7.5 % faster than one
//! gathered dot product per row, callgrind 6.7 % fewer instructions).
//!
//! The arithmetic is the one of [`super::ReducedSystem::new`] followed by
//! [`super::lanczos::ShiftInvert::eigen_from`] to rounding: the same contributions `t_p v t_q`
//! (those of the upper triangles, each standing for its transpose too, summed in another
//! order), the same shifts, Lanczos, Sturm check and deflation ([`super::lanczos::eigen_pencil`]).
//! What differs is the factorization (supernodal on the cached structure, [`LdlFactor::factor`],
//! where the general route factors up-looking), the order of the unknowns (the Lanczos vectors
//! are permuted) and that exact zeros are carried through the factorization, so the results
//! agree to rounding (tested against the dense route and the general sparse one in
//! `tests/mechanism/speed.rs`). The cache is a deterministic function of the topology, so it
//! cannot make a result depend on what was evaluated before or on which thread.

use faer::sparse::SymbolicSparseColMat;
use faer::Mat;

use super::lanczos::{eigen_pencil, guarded_inertia, BlockUse, GapUse, Pencil, Start, WarmStart};
use super::ldl::{amd, LdlFactor, LdlSymbolic};
use super::{Eigen, Method, ModalError, ModalOptions, ModalResult, AUTO_DENSE_MAX};
use crate::fe::assemble::{assemble_upper, topology_key, upper_positions};
use crate::fe::{DofMap, FeError, FrameModel, Reduction};

/// The evaluation structure of one topology.
#[derive(Debug, Clone)]
struct Plan {
    key: Vec<usize>,
    n: usize,
    /// `perm[new] = old` (reduced DoFs).
    perm: Vec<usize>,
    /// Union pattern of `P K_r P^T` and `P M_r P^T`, both triangles, sorted rows.
    cp: Vec<usize>,
    ri: Vec<u32>,
    /// End of the entries with row <= column, per column.
    upper_end: Vec<usize>,
    /// Position of each column's diagonal entry (`usize::MAX` if structurally absent).
    diag: Vec<usize>,
    /// `(lower, upper)`: each strictly lower position and its transposed one.
    mirror: Vec<(u32, u32)>,
    /// How the upper entries of the element blocks ([`assemble_upper`]) make `K_r`, `M_r`.
    ops_k: Ops,
    ops_m: Ops,
    sym: LdlSymbolic,
    /// M's rows in groups for the products ([`MassGroups`]).
    mass: MassGroups,
}

/// The sums `K_r = T^T K T` on the upper triangle of the plan's pattern, from the upper
/// triangles of the element blocks (`e`, [`assemble_upper`]): by symmetry, an entry
/// `(r, c)`, `r < c`, of a block gives `t_rp v t_cq` to both `(p, q)` and `(q, p)`, i.e. once
/// to the upper one of them (twice when `p = q`), and a diagonal entry gives `t_rp v t_rq` to
/// the upper `(p, q)` only. Entries whose two rows of T are free DoFs (`t = 1`, most of
/// them) are added as they are (`direct`: element entry, position); the others carry their
/// two coefficients of T (`general`: element entry, index of `t_rp` and of `t_cq` in
/// [`crate::fe::constraints::TRows::entries`], position). Both lists are in stream order and
/// branch-free to apply (a gather per position, with its varying count, was twice as slow).
#[derive(Debug, Clone, Default)]
struct Ops {
    direct: Vec<(u32, u32)>,
    general: Vec<[u32; 4]>,
    /// Number of element entries.
    n_entries: usize,
}

impl Ops {
    /// The values on the plan's pattern: the upper triangle, and the strictly lower one
    /// mirrored from it by `mirror` (an empty list leaves it zero).
    fn apply(&self, mirror: &[(u32, u32)], e: &[f64], t: &[(usize, f64)], vals: &mut [f64]) {
        vals.fill(0.0);
        for &(k, pos) in &self.direct {
            vals[pos as usize] += e[k as usize];
        }
        for &[k, ta, tb, pos] in &self.general {
            vals[pos as usize] += (t[ta as usize].1 * e[k as usize]) * t[tb as usize].1;
        }
        for &(lo, hi) in mirror {
            vals[lo as usize] = vals[hi as usize];
        }
    }

    /// The ops of one matrix's element entries (`(row, col, diagonal)`, full DoFs); `pos(a,
    /// b)` is the position of reduced `(a, b)` in the upper triangle (`pinv[a] <= pinv[b]`
    /// ordered inside).
    fn new(
        entries: &[(usize, usize, bool)],
        reduction: &Reduction,
        pinv: &[usize],
        pos: &impl Fn(usize, usize) -> usize,
    ) -> Ops {
        let (tp, te) = (reduction.rows.ptr(), reduction.rows.entries());
        // a free DoF's row of T is `[(p, 1.0)]` whatever the values: the direct entries
        let free_row = |i: usize| tp[i + 1] == tp[i] + 1 && reduction.free[te[tp[i]].0] == i;
        let (mut direct, mut general) = (Vec::new(), Vec::new());
        for (k, &(i, j, diag)) in entries.iter().enumerate() {
            if free_row(i) && free_row(j) {
                let (p, q) = (te[tp[i]].0, te[tp[j]].0);
                let op = (k as u32, pos(p, q) as u32);
                direct.push(op);
                if p == q && !diag {
                    direct.push(op);
                }
                continue;
            }
            for a in tp[i]..tp[i + 1] {
                for b in tp[j]..tp[j + 1] {
                    let (p, q) = (te[a].0, te[b].0);
                    if diag && pinv[p] > pinv[q] {
                        continue; // its transpose (b, a) is this position's
                    }
                    let op = [k as u32, a as u32, b as u32, pos(p, q) as u32];
                    general.push(op);
                    if p == q && !diag {
                        general.push(op);
                    }
                }
            }
        }
        Ops { direct, general, n_entries: entries.len() }
    }
}

/// Per-thread state of the fast route: the plan of the last topology and reusable buffers.
#[derive(Debug, Default)]
pub struct Evaluator {
    plan: Option<Plan>,
    key: Vec<usize>,
    kx: Vec<f64>,
    mx: Vec<f64>,
    f: Vec<f64>,
    ek: Vec<f64>,
    em: Vec<f64>,
    m_nz: GroupedM,
    main: LdlFactor,
    aux: LdlFactor,
    /// Evaluations that reused the cached plan.
    pub hits: usize,
    /// Lanczos steps of the last evaluation.
    pub last_steps: usize,
    /// What the gap shift did in the last evaluation.
    pub last_gap: GapUse,
    /// What the block route ([`super::block`]) did in the last evaluation.
    pub last_block: BlockUse,
}

impl Evaluator {
    /// An empty evaluator.
    pub fn new() -> Self {
        Self::default()
    }

    /// `K_r`, `M_r` of a validated model into the value arrays, on the cached plan (built on
    /// a new topology).
    fn reduce(&mut self, model: &FrameModel, map: &DofMap, reduction: &Reduction) -> Result<(), FeError> {
        self.key.clear();
        topology_key(model, map, &mut self.key)?;
        // the free DoFs too: which rows of T are unit rows decides the plan's direct adds (two
        // models can share T's pattern with another DoF free, `tests/fe/joints.rs`)
        self.key.push(reduction.n_reduced);
        self.key.extend_from_slice(&reduction.free);
        // T's pattern as its flat arrays (row pointers, then the columns; the same information
        // as each row's length and columns in turn): two bulk copies instead of a push per row
        // (callgrind of `paquad bench`: 4.000 against 4.022 million instructions per evaluation)
        let (tp, te) = (reduction.rows.ptr(), reduction.rows.entries());
        self.key.push(tp.len());
        self.key.extend_from_slice(tp);
        self.key.extend(te.iter().map(|e| e.0));
        if matches!(&self.plan, Some(p) if p.key == self.key) {
            self.hits += 1;
        } else {
            self.plan = Some(plan(model, map, reduction, std::mem::take(&mut self.key))?);
        }
        let plan = self.plan.as_ref().expect("just set");
        let nnz = plan.ri.len();
        self.kx.resize(nnz, 0.0);
        self.mx.resize(nnz, 0.0);
        self.f.clear();
        self.f.resize(map.n_dofs(), 0.0);
        self.ek.clear();
        self.em.clear();
        assemble_upper(model, map, &mut self.f, &mut self.ek, &mut self.em)?;
        debug_assert!(self.ek.len() == plan.ops_k.n_entries && self.em.len() == plan.ops_m.n_entries);
        let t = reduction.rows.entries();
        // K's lower triangle is never read (the factorization takes the upper one, the products
        // are with M): not mirrored
        plan.ops_k.apply(&[], &self.ek, t, &mut self.kx);
        plan.ops_m.apply(&plan.mirror, &self.em, t, &mut self.mx);
        self.m_nz.set(&plan.mass, &self.mx);
        Ok(())
    }

    /// Lowest `opts.n_modes` modes of a model by the shift-invert route (see the module docs):
    /// what [`super::solve_system_from`] returns for [`super::ReducedSystem::new`] of it.
    pub fn solve(
        &mut self,
        model: &FrameModel,
        opts: &ModalOptions,
        warm: Option<&WarmStart>,
    ) -> Result<ModalResult, ModalError> {
        self.eigen(model, opts, warm).map(|(eig, reduction)| result(eig, &reduction))
    }

    /// [`Evaluator::solve`] unless `opts.method` is [`super::Method::Auto`] and the model has
    /// at most [`super::AUTO_DENSE_MAX`] free DoFs (`None`: the dense route applies) or is
    /// [`super::Method::Dense`].
    pub fn solve_if_sparse(
        &mut self,
        model: &FrameModel,
        opts: &ModalOptions,
        warm: Option<&WarmStart>,
    ) -> Option<Result<ModalResult, ModalError>> {
        let prepared = match prepare(model) {
            Ok(p) => p,
            Err(e) => return Some(Err(e)),
        };
        let dense = match opts.method {
            Method::Dense => true,
            Method::ShiftInvert => false,
            Method::Auto => prepared.1.n_reduced <= AUTO_DENSE_MAX,
        };
        if dense {
            return None;
        }
        Some(self.eigen_prepared(model, prepared, opts, warm).map(|(eig, reduction)| result(eig, &reduction)))
    }

    /// Eigenpairs in reduced coordinates (the order of [`Reduction::free`], M_r-orthonormal
    /// vectors when asked for), as [`super::eigen_reduced_from`] returns them for
    /// [`super::ReducedSystem::new`] of the model, with the reduction (`T`, to expand them).
    pub fn eigen(
        &mut self,
        model: &FrameModel,
        opts: &ModalOptions,
        warm: Option<&WarmStart>,
    ) -> Result<(Eigen, Reduction), ModalError> {
        let prepared = prepare(model)?;
        self.eigen_prepared(model, prepared, opts, warm)
    }

    fn eigen_prepared(
        &mut self,
        model: &FrameModel,
        (map, reduction): (DofMap, Reduction),
        opts: &ModalOptions,
        warm: Option<&WarmStart>,
    ) -> Result<(Eigen, Reduction), ModalError> {
        self.reduce(model, &map, &reduction)?;
        if !(all_finite(&self.kx) && all_finite(&self.mx) && all_finite(&self.f)) {
            return Err(ModalError::NonFinite);
        }
        let plan = self.plan.as_ref().expect("reduced");
        let n = plan.n;
        // the warm start in the factor's order
        let warm = warm.filter(|w| w.vector.len() == n);
        let vector: Option<Vec<f64>> = warm.map(|w| plan.perm.iter().map(|&o| w.vector[o]).collect());
        let block: Option<Vec<f64>> = warm
            .filter(|w| !w.block.is_empty())
            .map(|w| w.block.chunks_exact(n).flat_map(|col| plan.perm.iter().map(move |&o| col[o])).collect());
        let start = Start {
            vector: vector.as_deref(),
            block: block.as_deref(),
            shift: warm.map_or(0.0, |w| w.shift),
            gap_shift: warm.map_or(0.0, |w| w.gap_shift),
            gap_nev: warm.map_or(0, |w| w.gap_nev),
        };
        let mass_pd = mass_positive_definite_by_elements(model, &map, &reduction);
        let mut pencil = PlanPencil {
            plan,
            kx: &self.kx,
            mx: &self.mx,
            main: &mut self.main,
            aux: &mut self.aux,
            mass_pd,
            m_nz: &self.m_nz,
        };
        let (eig, stats) =
            eigen_pencil(&mut pencil, opts.n_modes.min(n), opts.want_shapes, opts.max_rigid_modes, start)?;
        self.last_steps = stats.steps;
        self.last_gap = stats.gap;
        self.last_block = stats.block;
        let vectors = eig.vectors.map(|v| {
            let mut u = Mat::<f64>::zeros(n, v.ncols());
            for c in 0..v.ncols() {
                for (new, &old) in plan.perm.iter().enumerate() {
                    u[(old, c)] = v[(new, c)];
                }
            }
            u
        });
        Ok((Eigen { values: eig.values, vectors }, reduction))
    }
}

impl Evaluator {
    /// The reduce stage alone (validation, T, the topology plan, `K_r` and `M_r` into the
    /// value arrays); returns the number of free DoFs. For stage benchmarks.
    pub fn reduce_stage(&mut self, model: &FrameModel) -> Result<usize, ModalError> {
        let (map, reduction) = prepare(model)?;
        self.reduce(model, &map, &reduction)?;
        Ok(reduction.n_reduced)
    }

    /// `K_r` and `M_r` of the last [`Evaluator::reduce_stage`] as dense matrices in the order
    /// of [`Reduction::free`] (the plan's permutation undone), to test the fast reduce against
    /// [`super::ReducedSystem::new`].
    pub fn reduced_dense(&self) -> (Mat<f64>, Mat<f64>) {
        let p = self.plan.as_ref().expect("reduce_stage first");
        let (mut k, mut m) = (Mat::<f64>::zeros(p.n, p.n), Mat::<f64>::zeros(p.n, p.n));
        for c in 0..p.n {
            for q in p.cp[c]..p.cp[c + 1] {
                let (i, j) = (p.perm[p.ri[q] as usize], p.perm[c]);
                m[(i, j)] = self.mx[q];
                // K holds its upper triangle only ([`Evaluator::reduce`])
                if q < p.upper_end[c] {
                    k[(i, j)] = self.kx[q];
                    k[(j, i)] = self.kx[q];
                }
            }
        }
        (k, m)
    }

    /// One factorization of `K + tau M` on the cached structure (after
    /// [`Evaluator::reduce_stage`]) with the copy of L without its zeros that the solves use;
    /// whether it is positive definite. For stage benchmarks.
    pub fn factor_stage(&mut self, tau: f64) -> bool {
        self.stage_pencil().factor_operator(tau)
    }

    /// One solve with the factor of [`Evaluator::factor_stage`] (vectors in the factor's
    /// order). For stage benchmarks.
    pub fn solve_stage(&mut self, x: &mut [f64]) {
        self.main.solve_compact(x);
    }

    /// One product with `M_r` (the factor's order). For stage benchmarks.
    pub fn matvec_stage(&mut self, x: &[f64], y: &mut [f64]) {
        self.stage_pencil().m_matvec(x, y);
    }

    /// `Y = M_r X` for `nrhs` row-interleaved vectors (the factor's order), as the block
    /// Lanczos makes it. For stage benchmarks.
    pub fn matvec_block_stage(&mut self, x: &[f64], y: &mut [f64], nrhs: usize) {
        self.stage_pencil().m_matvec_block(x, y, nrhs);
    }

    /// `nrhs` row-interleaved solves with the factor of [`Evaluator::factor_stage`]. For stage
    /// benchmarks.
    pub fn solve_block_stage(&mut self, x: &mut [f64], nrhs: usize) {
        self.main.solve_compact_block(x, nrhs);
    }

    /// The pencil of the last [`Evaluator::reduce_stage`], for the stage benchmarks.
    fn stage_pencil(&mut self) -> PlanPencil<'_> {
        PlanPencil {
            plan: self.plan.as_ref().expect("reduce_stage first"),
            kx: &self.kx,
            mx: &self.mx,
            main: &mut self.main,
            aux: &mut self.aux,
            mass_pd: false,
            m_nz: &self.m_nz,
        }
    }

    /// Sizes of the cached structure: nonzeros of `K_r` (both triangles), of `L`, and the
    /// number of contributions `t_p v t_q` an evaluation adds up.
    pub fn nnz(&self) -> (usize, usize, usize) {
        self.plan.as_ref().map_or((0, 0, 0), |p| {
            let ops = |o: &Ops| o.direct.len() + o.general.len();
            (p.ri.len(), p.sym.nnz_l(), ops(&p.ops_k) + ops(&p.ops_m))
        })
    }
}

/// Whether every value is finite, without an early exit: per value, its exponent field plus
/// one unit of it, which carries into the sign bit only for the all-ones exponent of an
/// infinity or a NaN; the OR of them all (integer operations, so it vectorizes). The
/// `Iterator::any` test it replaced, one compare and branch per value, was 2 % of an
/// evaluation (`perf record` of `paquad bench`); `paquad bench --evaluations 2000 --threads 1`
/// 0.1591 against 0.1616 ms (median pair ratio 0.985, 9 pairs). Multiversioned
/// ([`super::simd`]): 79 perf samples in it and its caller against 197 for the baseline copy
/// (of 14-15 K, 20000 evaluations); `paquad bench` median pair ratio 0.9965 (9 pairs).
fn all_finite(v: &[f64]) -> bool {
    super::simd::dispatch!(all_finite_avx2(v), all_finite_body(v))
}

/// [`all_finite`] compiled for AVX2 ([`super::simd`]).
#[cfg(any(target_arch = "x86", target_arch = "x86_64"))]
#[target_feature(enable = "avx2")]
fn all_finite_avx2(v: &[f64]) -> bool {
    all_finite_body(v)
}

/// The body of [`all_finite`].
#[inline(always)]
fn all_finite_body(v: &[f64]) -> bool {
    const EXP: u64 = 0x7ff0_0000_0000_0000;
    const ONE: u64 = 1 << 52;
    let or = v.iter().fold(0u64, |a, x| a | ((x.to_bits() & EXP) + ONE));
    or >> 63 == 0
}

/// A sufficient condition for `M_r = T^T M T` to be positive definite, read from the elements
/// instead of a factorization: every free DoF's node carries an element whose own mass matrix
/// is positive definite on the node's six DoFs (a beam with `rho A > 0` and `rho Ip > 0`: its
/// consistent mass of eq. (10) is the Gram matrix of independent shape functions; a lumped mass
/// with every mass > 0 and a positive definite inertia). Then `u_r != 0` makes some free DoF,
/// hence some such element's DoFs, nonzero in `u = T u_r` (T's row of a free DoF is a unit
/// vector), and `u_r^T M_r u_r >= u_e^T M_e u_e > 0`. When it does not hold, M_r is factored.
fn mass_positive_definite_by_elements(model: &FrameModel, map: &DofMap, reduction: &Reduction) -> bool {
    let mut covered = vec![false; map.n_nodes()];
    for b in &model.beams {
        let (Some(mat), Some(sec)) = (model.materials.get(b.material), model.sections.get(b.section)) else {
            return false;
        };
        if mat.rho > 0.0 && sec.a > 0.0 && sec.ip > 0.0 {
            for id in b.nodes {
                match map.node(id) {
                    Some(p) => covered[p] = true,
                    None => return false,
                }
            }
        }
    }
    for nm in &model.masses {
        let j = nm.inertia;
        let sym = |a: usize, b: usize| 0.5 * (j[a][b] + j[b][a]);
        let m2 = sym(0, 0) * sym(1, 1) - sym(0, 1) * sym(0, 1);
        let det = nalgebra::Matrix3::from_fn(|a, b| sym(a, b)).determinant();
        if nm.mass.iter().all(|&m| m > 0.0) && sym(0, 0) > 0.0 && m2 > 0.0 && det > 0.0 {
            match map.node(nm.node) {
                Some(p) => covered[p] = true,
                None => return false,
            }
        }
    }
    reduction.free.iter().all(|&dof| covered[dof / 6])
}

/// Validate a model, number its DoFs and build `T`.
fn prepare(model: &FrameModel) -> Result<(DofMap, Reduction), ModalError> {
    model.validate()?;
    let map = DofMap::new(model)?;
    let reduction = Reduction::new(model, &map)?;
    Ok((map, reduction))
}

/// Frequencies and expanded shapes from reduced eigenpairs (as [`super::solve_system_from`]).
fn result(eig: Eigen, reduction: &Reduction) -> ModalResult {
    let n = reduction.n_reduced;
    let frequencies_hz = eig.values.iter().map(|&l| l.max(0.0).sqrt() / (2.0 * std::f64::consts::PI)).collect();
    let shapes = eig.vectors.map(|v| {
        (0..v.ncols())
            .map(|c| {
                let ur: Vec<f64> = (0..n).map(|r| v[(r, c)]).collect();
                reduction.expand(&ur)
            })
            .collect()
    });
    ModalResult { frequencies_hz, eigenvalues: eig.values, shapes, n_free_dofs: n }
}

/// Build the plan of a topology: the streamed `(p, q)` positions, their union pattern, its AMD
/// ordering, the permuted pattern, the additions of the element entries ([`Ops`]) and the structure of L.
fn plan(model: &FrameModel, map: &DofMap, reduction: &Reduction, key: Vec<usize>) -> Result<Plan, FeError> {
    let n = reduction.n_reduced;
    let (_, _, all) = super::reduce::streamed_positions(model, map, reduction)?;
    // AMD of the union pattern (unpermuted), then the pattern in the new order
    let csc = |entries: &[(usize, usize)]| {
        let mut cp = vec![0usize; n + 1];
        for &(c, _) in entries {
            cp[c + 1] += 1;
        }
        for c in 0..n {
            cp[c + 1] += cp[c];
        }
        (cp, entries.iter().map(|e| e.1).collect::<Vec<usize>>())
    };
    let (cp0, ri0) = csc(&all);
    let perm = amd(SymbolicSparseColMat::new_checked(n, n, cp0, None, ri0).as_ref());
    let mut pinv = vec![0usize; n];
    for (new, &old) in perm.iter().enumerate() {
        pinv[old] = new;
    }
    let mut permuted: Vec<(usize, usize)> = all.iter().map(|&(c, r)| (pinv[c], pinv[r])).collect();
    permuted.sort_unstable();
    let (cp, ri) = csc(&permuted);
    let ri: Vec<u32> = ri.into_iter().map(|r| r as u32).collect();
    let mut upper_end = vec![0usize; n];
    let mut diag = vec![usize::MAX; n];
    for c in 0..n {
        let col = &ri[cp[c]..cp[c + 1]];
        upper_end[c] = cp[c] + col.partition_point(|&r| r as usize <= c);
        if let Ok(p) = col.binary_search(&(c as u32)) {
            diag[c] = cp[c] + p;
        }
    }
    // the position of permuted (row r, column c)
    let at = |r: usize, c: usize| cp[c] + ri[cp[c]..cp[c + 1]].binary_search(&(r as u32)).expect("in the union");
    let mut mirror = Vec::new();
    for c in 0..n {
        for p in upper_end[c]..cp[c + 1] {
            mirror.push((p as u32, at(c, ri[p] as usize) as u32));
        }
    }
    // reduced (a, b) -> its upper position (the pattern is symmetric: every block is square)
    let pos = |a: usize, b: usize| {
        let (x, y) = (pinv[a], pinv[b]);
        at(x.min(y), x.max(y))
    };
    let (ek, em) = upper_positions(model, map)?;
    let ops_k = Ops::new(&ek, reduction, &pinv, &pos);
    let ops_m = Ops::new(&em, reduction, &pinv, &pos);
    let sym = LdlSymbolic::new(n, &cp, &ri);
    let mass = MassGroups::new(&cp, &ri, &mirror, &ops_m);
    Ok(Plan { key, n, perm, cp, ri, upper_end, diag, mirror, ops_k, ops_m, sym, mass })
}

/// The rows of `M_r` (the plan's order) in groups of consecutive rows with the same pattern
/// of M (the positions its element entries add into, and their mirrors: fixed per topology),
/// at most [`MassGroups::MAX_ROWS`] rows each, for the products `y = M x` of the Lanczos
/// steps ([`GroupedM`]): a group's block is dense, by columns, so that each `x` entry of its
/// pattern is loaded once for all its rows and the rows' sums advance side by side (SIMD)
/// instead of one gathered dot product per row.
#[derive(Debug, Clone, Default)]
struct MassGroups {
    /// Per group: its first row and its number of rows.
    rows: Vec<(u32, u32)>,
    /// Per group, the end of its columns in `cols` (sorted within the group).
    col_end: Vec<usize>,
    cols: Vec<u32>,
    /// Per group column, the value-array positions of its rows' entries (the group's block
    /// by columns, `rows` positions per column).
    pos: Vec<u32>,
}

impl MassGroups {
    /// Rows per group at most (the accumulators of a group stay in registers).
    const MAX_ROWS: usize = 12;

    fn new(cp: &[usize], ri: &[u32], mirror: &[(u32, u32)], ops_m: &Ops) -> Self {
        let n = cp.len() - 1;
        // M's structural positions: those its element entries add into, and their mirrors
        let mut in_m = vec![false; ri.len()];
        for &(_, q) in &ops_m.direct {
            in_m[q as usize] = true;
        }
        for &[_, _, _, q] in &ops_m.general {
            in_m[q as usize] = true;
        }
        for &(lo, hi) in mirror {
            in_m[lo as usize] = in_m[hi as usize];
        }
        // row j's pattern: column j's M positions (the pattern is symmetric)
        let pattern = |j: usize| (cp[j]..cp[j + 1]).filter(|&p| in_m[p]).map(|p| ri[p]);
        let mut g = MassGroups::default();
        let mut j = 0;
        while j < n {
            let mut h = 1;
            while j + h < n && h < Self::MAX_ROWS && pattern(j + h).eq(pattern(j)) {
                h += 1;
            }
            g.rows.push((j as u32, h as u32));
            let cols: Vec<u32> = pattern(j).collect();
            for &c in &cols {
                for r in j..j + h {
                    // (row r, column c) is column r's entry in row c (the pattern is symmetric)
                    let p = cp[r] + ri[cp[r]..cp[r + 1]].binary_search(&c).expect("in the pattern");
                    g.pos.push(p as u32);
                }
            }
            g.cols.extend_from_slice(&cols);
            g.col_end.push(g.cols.len());
            j += h;
        }
        g
    }
}

/// `M_r` for the products: the blocks of [`MassGroups`] without their columns that are exactly
/// zero on every row of the group (an axis-aligned beam's mass couples few DoFs), copied
/// after each assembly.
#[derive(Debug, Clone, Default)]
struct GroupedM {
    /// Per group, the end of its kept columns in `cols`.
    col_end: Vec<usize>,
    cols: Vec<u32>,
    /// The kept columns' values, the group's rows of each column together.
    vals: Vec<f64>,
}

impl GroupedM {
    fn set(&mut self, g: &MassGroups, mx: &[f64]) {
        self.col_end.clear();
        self.cols.clear();
        self.vals.clear();
        let (mut c0, mut p) = (0, 0);
        for (&(_, h), &c1) in g.rows.iter().zip(&g.col_end) {
            let h = h as usize;
            for &c in &g.cols[c0..c1] {
                let at = &g.pos[p..p + h];
                p += h;
                if at.iter().any(|&q| mx[q as usize] != 0.0) {
                    self.cols.push(c);
                    self.vals.extend(at.iter().map(|&q| mx[q as usize]));
                }
            }
            self.col_end.push(self.cols.len());
            c0 = c1;
        }
    }

    /// `y = M x`, group by group ([`group_product`]); multiversioned ([`super::simd`]).
    fn matvec(&self, g: &MassGroups, x: &[f64], y: &mut [f64]) {
        super::simd::dispatch!(
            avx512: self.matvec_avx512(g, x, y),
            avx2: self.matvec_avx2(g, x, y),
            base: self.matvec_body(g, x, y)
        )
    }

    /// [`GroupedM::matvec`] compiled for AVX-512 ([`super::simd::avx512`]; the same bits).
    #[cfg(any(target_arch = "x86", target_arch = "x86_64"))]
    #[target_feature(enable = "avx2,avx512f,avx512vl,avx512bw,avx512dq,avx512vbmi2")]
    fn matvec_avx512(&self, g: &MassGroups, x: &[f64], y: &mut [f64]) {
        self.matvec_body(g, x, y);
    }

    /// [`GroupedM::matvec`] compiled for AVX2 ([`super::simd`]; the same bits).
    #[cfg(any(target_arch = "x86", target_arch = "x86_64"))]
    #[target_feature(enable = "avx2")]
    fn matvec_avx2(&self, g: &MassGroups, x: &[f64], y: &mut [f64]) {
        self.matvec_body(g, x, y);
    }

    /// The body of [`GroupedM::matvec`].
    #[inline(always)]
    fn matvec_body(&self, g: &MassGroups, x: &[f64], y: &mut [f64]) {
        let (mut c0, mut v0) = (0, 0);
        for (&(r0, h), &c1) in g.rows.iter().zip(&self.col_end) {
            let (r0, h) = (r0 as usize, h as usize);
            let v1 = v0 + h * (c1 - c0);
            let (cols, vals, yg) = (&self.cols[c0..c1], &self.vals[v0..v1], &mut y[r0..r0 + h]);
            match h {
                1 => group_product::<1>(cols, vals, x, yg),
                2 => group_product::<2>(cols, vals, x, yg),
                3 => group_product::<3>(cols, vals, x, yg),
                4 => group_product::<4>(cols, vals, x, yg),
                5 => group_product::<5>(cols, vals, x, yg),
                6 => group_product::<6>(cols, vals, x, yg),
                _ => group_product_rows(h, cols, vals, x, yg),
            }
            (c0, v0) = (c1, v1);
        }
    }
}

/// One group's rows of `y = M x`: H rows, the columns `cols` of its block `vals` (H values per
/// column), each row's sum in four partial sums over the columns taken in turn (a fixed order:
/// the result depends on the data only), `(s0 + s2) + (s1 + s3)`.
#[inline(always)]
fn group_product<const H: usize>(cols: &[u32], vals: &[f64], x: &[f64], y: &mut [f64]) {
    let mut acc = [[0.0f64; H]; 4];
    let (cc, cv) = (cols.chunks_exact(4), vals.chunks_exact(4 * H));
    let (rc, rv) = (cc.remainder(), cv.remainder());
    for (c4, v4) in cc.zip(cv) {
        for k in 0..4 {
            let xk = x[c4[k] as usize];
            for r in 0..H {
                acc[k][r] += v4[k * H + r] * xk;
            }
        }
    }
    for (k, &c) in rc.iter().enumerate() {
        let xk = x[c as usize];
        for r in 0..H {
            acc[k][r] += rv[k * H + r] * xk;
        }
    }
    for r in 0..H {
        y[r] = (acc[0][r] + acc[2][r]) + (acc[1][r] + acc[3][r]);
    }
}

/// [`group_product`] for a group of `h` rows without a specialization (the same sums in the
/// same order, row by row).
#[inline(always)]
fn group_product_rows(h: usize, cols: &[u32], vals: &[f64], x: &[f64], y: &mut [f64]) {
    for (r, yr) in y.iter_mut().enumerate() {
        let mut acc = [0.0f64; 4];
        for (t, &c) in cols.iter().enumerate() {
            acc[t % 4] += vals[t * h + r] * x[c as usize];
        }
        *yr = (acc[0] + acc[2]) + (acc[1] + acc[3]);
    }
}

/// [`Pencil`] on the value arrays of a [`Plan`] (the factor's ordering).
struct PlanPencil<'a> {
    plan: &'a Plan,
    kx: &'a [f64],
    mx: &'a [f64],
    main: &'a mut LdlFactor,
    aux: &'a mut LdlFactor,
    /// M is known to be positive definite ([`mass_positive_definite_by_elements`]).
    mass_pd: bool,
    /// M for the products.
    m_nz: &'a GroupedM,
}

impl PlanPencil<'_> {
    fn factor(&self, l: &mut LdlFactor, alpha: f64, beta: f64) -> bool {
        let p = self.plan;
        l.factor(&p.sym, &p.cp, &p.ri, &p.upper_end, self.kx, self.mx, alpha, beta)
    }
}

impl Pencil for PlanPencil<'_> {
    fn n(&self) -> usize {
        self.plan.n
    }
    fn lambda_scale(&self) -> f64 {
        let s = self
            .plan
            .diag
            .iter()
            .filter(|&&p| p != usize::MAX)
            .map(|&p| (self.kx[p], self.mx[p]))
            .filter(|(_, b)| *b > 0.0)
            .map(|(a, b)| a.abs() / b)
            .fold(0.0, f64::max);
        if s > 0.0 {
            s
        } else {
            1.0
        }
    }
    fn mass_positive_definite(&mut self) -> bool {
        if self.mass_pd {
            return true;
        }
        let mut aux = std::mem::take(self.aux);
        let ok = self.factor(&mut aux, 0.0, 1.0) && aux.d().iter().all(|&d| d > 0.0);
        *self.aux = aux;
        ok
    }
    fn factor_operator(&mut self, tau: f64) -> bool {
        let mut main = std::mem::take(self.main);
        let ok = self.factor(&mut main, 1.0, tau) && main.d().iter().all(|&d| d > 0.0);
        if ok {
            main.compact(&self.plan.sym);
        }
        *self.main = main;
        ok
    }
    fn nnz_l(&self) -> usize {
        self.plan.sym.nnz_l()
    }
    fn solve(&self, x: &mut [f64], _work: &mut Vec<f64>) {
        self.main.solve_compact(x);
    }
    fn solve_block(&self, x: &mut [f64], nrhs: usize) {
        // each right-hand side gets the arithmetic of `solve` (the same sums in the same order)
        self.main.solve_compact_block(x, nrhs);
    }
    fn m_matvec(&self, x: &[f64], y: &mut [f64]) {
        self.m_nz.matvec(&self.plan.mass, x, y);
    }
    fn m_matvec_block(&self, x: &[f64], y: &mut [f64], nrhs: usize) {
        // column by column, each with the arithmetic of `m_matvec` (the same bits)
        let n = self.plan.n;
        let (mut xc, mut yc) = (vec![0.0; n], vec![0.0; n]);
        for k in 0..nrhs {
            xc.iter_mut().enumerate().for_each(|(i, v)| *v = x[i * nrhs + k]);
            self.m_matvec(&xc, &mut yc);
            yc.iter().enumerate().for_each(|(i, &v)| y[i * nrhs + k] = v);
        }
    }
    fn factor_indefinite(&mut self, tau: f64) -> Option<usize> {
        let mut main = std::mem::take(self.main);
        let count = self.factor(&mut main, 1.0, tau).then(|| {
            // the diagonal of K + tau M in the factor's order (0 where not stored)
            let a = |p: usize| if p == usize::MAX { 0.0 } else { self.kx[p] + tau * self.mx[p] };
            guarded_inertia(main.d(), self.plan.diag.iter().map(|&p| a(p)))
        });
        let count = count.flatten();
        if count.is_some() {
            main.compact(&self.plan.sym);
        }
        *self.main = main;
        count
    }
    fn inertia(&mut self, mu: f64) -> Option<usize> {
        let mut aux = std::mem::take(self.aux);
        let ok = self.factor(&mut aux, 1.0, -mu);
        let count = ok.then(|| aux.d().iter().filter(|&&d| d < 0.0).count());
        *self.aux = aux;
        count
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fe::{Beam, Material, NodalMass, Node, Section};

    /// A cantilever of `n` elements along x, fixed at node 0.
    fn cantilever(n: usize, rho: f64) -> FrameModel {
        let mut m = FrameModel {
            materials: vec![Material { name: "s".into(), e: 2.1e11, g: 8.1e10, rho }],
            sections: vec![Section::solid_rectangle("r", 0.05, 0.03)],
            ..Default::default()
        };
        for i in 0..=n {
            m.nodes.push(Node { id: i, xyz: [0.2 * i as f64, 0.0, 0.0], frame: None });
        }
        for i in 0..n {
            m.beams.push(Beam { id: i, nodes: [i, i + 1], section: 0, material: 0, vecxz: [0.0, 0.0, 1.0] });
        }
        m.fixed.extend((0..6).map(|d| (0, d)));
        m
    }

    fn holds(m: &FrameModel) -> bool {
        let map = DofMap::new(m).unwrap();
        let red = Reduction::new(m, &map).unwrap();
        mass_positive_definite_by_elements(m, &map, &red)
    }

    #[test]
    fn the_element_criterion_for_a_positive_definite_mass_matrix() {
        // every free node on a beam with mass: holds, and the factorization agrees
        let m = cantilever(3, 7800.0);
        assert!(holds(&m));
        // no beam mass: fails; a lumped mass with inertia on every free node: holds again
        let mut m = cantilever(3, 0.0);
        assert!(!holds(&m));
        for node in 1..=3 {
            m.masses.push(NodalMass {
                node,
                mass: [1.0; 3],
                inertia: [[0.1, 0.0, 0.0], [0.0, 0.2, 0.0], [0.0, 0.0, 0.3]],
                offset: [0.0; 3],
            });
        }
        assert!(holds(&m));
        // a lumped mass without rotary inertia does not make its node's rotations massive
        m.masses[1].inertia = [[0.0; 3]; 3];
        assert!(!holds(&m));
        let opts = ModalOptions { n_modes: 2, method: Method::ShiftInvert, ..Default::default() };
        assert_eq!(Evaluator::new().solve(&m, &opts, None).unwrap_err(), ModalError::MassNotPositiveDefinite);
        // a section without torsional inertia (Ip = 0) leaves the twist massless
        let mut m = cantilever(2, 7800.0);
        m.sections[0].ip = 0.0;
        assert!(!holds(&m));
    }

    /// The AVX2 and AVX-512 copies of the grouped M product ([`super::super::simd`]) give the
    /// bits of the baseline one, on the plan of a curved cantilever with lumped masses and a few fixed
    /// DoFs (dense rotated blocks, groups of several sizes) and random vectors.
    #[cfg(any(target_arch = "x86", target_arch = "x86_64"))]
    #[test]
    fn the_avx2_m_product_gives_the_baseline_bits() {
        if !super::super::simd::cpu_has_avx2() {
            eprintln!("no AVX2 on this CPU: only the baseline copy exists to run");
            return;
        }
        let mut m = cantilever(12, 7800.0);
        for (i, node) in m.nodes.iter_mut().enumerate() {
            let t = i as f64;
            node.xyz = [0.2 * t, 0.05 * t * t, 0.1 * t.sin()];
        }
        // a few fixed DoFs inside: nodes of 5 and 3 free DoFs, groups of other sizes
        m.fixed.extend([(5, 2), (9, 0), (9, 4), (9, 5)]);
        for node in [3, 7, 12] {
            m.masses.push(NodalMass {
                node,
                mass: [2.0, 2.5, 3.0],
                inertia: [[0.1, 0.01, 0.0], [0.01, 0.2, 0.02], [0.0, 0.02, 0.3]],
                offset: [0.01, 0.0, 0.02],
            });
        }
        let mut ev = Evaluator::new();
        let n = ev.reduce_stage(&m).unwrap();
        let plan = ev.plan.as_ref().unwrap();
        let sizes: std::collections::BTreeSet<u32> = plan.mass.rows.iter().map(|r| r.1).collect();
        assert!(sizes.len() > 1, "group sizes {sizes:?}");
        let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        for seed in 1..=5 {
            let x = super::super::lanczos::start_vector(n, seed);
            let (mut yb, mut yf) = (vec![f64::NAN; n], vec![f64::NAN; n]);
            ev.m_nz.matvec_body(&plan.mass, &x, &mut yb);
            // SAFETY: the CPU has AVX2 (checked above)
            unsafe { ev.m_nz.matvec_avx2(&plan.mass, &x, &mut yf) };
            assert!(yb.iter().all(|v| v.is_finite()));
            assert_eq!(bits(&yb), bits(&yf), "seed {seed}");
            if super::super::simd::cpu_has_avx512() {
                let mut yw = vec![f64::NAN; n];
                // SAFETY: the CPU has the AVX-512 set (checked just now)
                unsafe { ev.m_nz.matvec_avx512(&plan.mass, &x, &mut yw) };
                assert_eq!(bits(&yb), bits(&yw), "AVX-512: seed {seed}");
            }
        }
    }

    /// [`all_finite`], its baseline and (on a CPU with AVX2) its AVX2 copy, on short and long
    /// vectors (the vectorized loop and its remainder).
    #[test]
    fn all_finite_finds_every_infinity_and_nan() {
        let check = |v: &[f64], expect: bool| {
            assert_eq!(all_finite(v), expect, "{v:?}");
            assert_eq!(all_finite_body(v), expect, "{v:?}");
            #[cfg(any(target_arch = "x86", target_arch = "x86_64"))]
            if super::super::simd::cpu_has_avx2() {
                // SAFETY: the CPU has AVX2
                assert_eq!(unsafe { all_finite_avx2(v) }, expect, "{v:?}");
            }
        };
        let finite = [0.0, -0.0, 1.0, -2.5, f64::MAX, f64::MIN, f64::MIN_POSITIVE, 5e-324, -5e-324];
        check(&[], true);
        for len in [finite.len(), 40, 101] {
            let v: Vec<f64> = finite.iter().cycle().take(len).copied().collect();
            check(&v, true);
            for bad in [f64::INFINITY, f64::NEG_INFINITY, f64::NAN, -f64::NAN, f64::from_bits(0x7ff0_0000_0000_0001)] {
                for at in 0..=len {
                    let mut w = v.clone();
                    w.insert(at, bad);
                    check(&w, false);
                }
            }
        }
    }

    /// A group's product: the specialized kernels (1 to 6 rows) give the bits of the row-by-row
    /// one, which any other group size takes; both match the dense product to rounding.
    #[test]
    fn group_products_agree_for_every_group_size() {
        let x = super::super::lanczos::start_vector(40, 1);
        let pool = super::super::lanczos::start_vector(12 * 13, 2);
        for h in 1..=12usize {
            for ncols in [0usize, 1, 3, 4, 7, 13] {
                let cols: Vec<u32> = (0..ncols).map(|c| (3 * c % 40) as u32).collect();
                let vals = &pool[..h * ncols];
                let dense: Vec<f64> =
                    (0..h).map(|r| (0..ncols).map(|c| vals[c * h + r] * x[cols[c] as usize]).sum()).collect();
                let mut rows = vec![f64::NAN; h];
                group_product_rows(h, &cols, vals, &x, &mut rows);
                for (a, b) in rows.iter().zip(&dense) {
                    assert!((a - b).abs() <= 1e-15 * (1.0 + b.abs()), "h {h} ncols {ncols}: {a} vs {b}");
                }
                let mut fast = vec![f64::NAN; h];
                match h {
                    1 => group_product::<1>(&cols, vals, &x, &mut fast),
                    2 => group_product::<2>(&cols, vals, &x, &mut fast),
                    3 => group_product::<3>(&cols, vals, &x, &mut fast),
                    4 => group_product::<4>(&cols, vals, &x, &mut fast),
                    5 => group_product::<5>(&cols, vals, &x, &mut fast),
                    6 => group_product::<6>(&cols, vals, &x, &mut fast),
                    _ => continue,
                }
                let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
                assert_eq!(bits(&fast), bits(&rows), "h {h} ncols {ncols}");
            }
        }
    }
}
