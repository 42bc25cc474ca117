//! Direct assembly of the reduced matrices `K_r = T^T K T`, `M_r = T^T M T` (the sums
//! `sum J^T M^e J` of eqs. (13)-(14) and the eliminations of eqs. (17), (30), (34)), without
//! forming the global K and M or sorting triplets.
//!
//! Every entry of every element block ([`crate::fe::assemble::assemble_stream`], exact zeros
//! included) is pushed through the rows of T. The positions this visits depend only on the
//! topology (element node positions and T's row patterns), so a plan records, once per
//! topology, the union CSC pattern of K_r and M_r and for each contribution its slot in the
//! value arrays; every later evaluation only adds `t_p * v * t_q` into `val[slot]`. The
//! contributions to an entry are summed in stream order, with or without a cached plan, so
//! results never depend on what was evaluated before on a thread.

use faer::sparse::{SparseColMat, SymbolicSparseColMat};

use crate::fe::assemble::{assemble_stream, topology_key, Target};
use crate::fe::{DofMap, FeError, FrameModel, Reduction};

/// The reduced pattern of one topology and the slot of each streamed contribution.
#[derive(Debug, Clone)]
struct Plan {
    key: Vec<usize>,
    symbolic: SymbolicSparseColMat<usize>,
    slots_k: Vec<usize>,
    slots_m: Vec<usize>,
}

/// The plan of the last topology seen (per thread in [`crate::modal::ReducedSystem::new`]).
#[derive(Debug, Default, Clone)]
pub struct PlanCache {
    plan: Option<Plan>,
    key: Vec<usize>,
    /// Number of assemblies that reused the plan.
    pub hits: usize,
}

/// `(K_r, M_r, F_r)` of a model with its DoF map and reduction; K_r and M_r share one
/// structural pattern (which can hold exact zeros).
pub fn reduce(
    model: &FrameModel,
    map: &DofMap,
    reduction: &Reduction,
    cache: &mut PlanCache,
) -> Result<(SparseColMat<usize, f64>, SparseColMat<usize, f64>, Vec<f64>), FeError> {
    cache.key.clear();
    topology_key(model, map, &mut cache.key)?;
    cache.key.push(reduction.n_reduced);
    for row in &reduction.rows {
        cache.key.push(row.len());
        cache.key.extend(row.iter().map(|e| e.0));
    }
    let hit = matches!(&cache.plan, Some(p) if p.key == cache.key);
    if hit {
        cache.hits += 1;
    } else {
        cache.plan = Some(plan(model, map, reduction, std::mem::take(&mut cache.key))?);
    }
    let plan = cache.plan.as_ref().expect("just set");
    let nnz = plan.symbolic.row_idx().len();
    let (mut vk, mut vm) = (vec![0.0; nnz], vec![0.0; nnz]);
    let (mut ck, mut cm) = (0usize, 0usize);
    let mut f = vec![0.0; map.n_dofs()];
    let rows = &reduction.rows;
    assemble_stream(model, map, &mut f, &mut |t, i, j, v| {
        let (slots, vals, c) = match t {
            Target::K => (&plan.slots_k, &mut vk, &mut ck),
            Target::M => (&plan.slots_m, &mut vm, &mut cm),
        };
        for &(_, tp) in &rows[i] {
            for &(_, tq) in &rows[j] {
                vals[slots[*c]] += tp * v * tq;
                *c += 1;
            }
        }
    })?;
    debug_assert!(ck == plan.slots_k.len() && cm == plan.slots_m.len());
    let k = SparseColMat::new(plan.symbolic.clone(), vk);
    let m = SparseColMat::new(plan.symbolic.clone(), vm);
    Ok((k, m, reduction.reduce_vector(&f)))
}

/// The reduced `(col, row)` position of every contribution the assembly streams, in stream
/// order, for K and for M, and their union (sorted, without repeats): a topology's pattern.
pub(crate) type Positions = (Vec<(usize, usize)>, Vec<(usize, usize)>, Vec<(usize, usize)>);

/// [`Positions`] of a model's topology (each element entry (i, j) lands on every (q, p) of the
/// reduction's rows of i and j).
pub(crate) fn streamed_positions(
    model: &FrameModel,
    map: &DofMap,
    reduction: &Reduction,
) -> Result<Positions, FeError> {
    let rows = &reduction.rows;
    let (mut pk, mut pm): (Vec<(usize, usize)>, Vec<(usize, usize)>) = (Vec::new(), Vec::new());
    let mut f = vec![0.0; map.n_dofs()];
    assemble_stream(model, map, &mut f, &mut |t, i, j, _| {
        let out = match t {
            Target::K => &mut pk,
            Target::M => &mut pm,
        };
        for &(p, _) in &rows[i] {
            for &(q, _) in &rows[j] {
                out.push((q, p)); // (col, row)
            }
        }
    })?;
    let mut all: Vec<(usize, usize)> = pk.iter().chain(&pm).copied().collect();
    all.sort_unstable();
    all.dedup();
    Ok((pk, pm, all))
}

/// Build the plan: the streamed `(p, q)` positions, their union pattern (sorted rows per
/// column) and the slot of each.
fn plan(model: &FrameModel, map: &DofMap, reduction: &Reduction, key: Vec<usize>) -> Result<Plan, FeError> {
    let n = reduction.n_reduced;
    let (pk, pm, all) = streamed_positions(model, map, reduction)?;
    let mut col_ptr = vec![0usize; n + 1];
    for &(c, _) in &all {
        col_ptr[c + 1] += 1;
    }
    for c in 0..n {
        col_ptr[c + 1] += col_ptr[c];
    }
    let row_idx: Vec<usize> = all.iter().map(|e| e.1).collect();
    let slot = |&(c, r): &(usize, usize)| {
        col_ptr[c] + row_idx[col_ptr[c]..col_ptr[c + 1]].binary_search(&r).expect("in the union")
    };
    let slots_k = pk.iter().map(slot).collect();
    let slots_m = pm.iter().map(slot).collect();
    let symbolic = SymbolicSparseColMat::new_checked(n, n, col_ptr, None, row_idx);
    Ok(Plan { key, symbolic, slots_k, slots_m })
}
