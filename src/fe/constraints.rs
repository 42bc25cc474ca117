//! Elimination of fixed DoFs and linear multi-point constraints by a transformation
//! `u = T u_r`: `M_r = T^T M T`, `K_r = T^T K T`, `F_r = T^T F`.
//!
//! This generalizes the paper's boundary/compatibility matrices B (eq. (17)), D (eq. (30))
//! and A (eq. (34)): each row of T is a unit vector for a free DoF, zero for a fixed DoF, and
//! the resolved combination of free DoFs for a slave. Chains (a master that is itself a slave)
//! are resolved recursively; cycles, a slave constrained twice, a fixed slave and references
//! to missing nodes or DoFs are [`FeError`]s.

use faer::sparse::{SparseColMat, Triplet};

use super::assemble::DofMap;
use super::error::FeError;
use super::model::FrameModel;

#[derive(Debug, Clone, Copy, PartialEq)]
enum Status {
    Free(usize),
    Fixed,
    Slave(usize),
}

/// The transformation `u = T u_r` of a model: T stored by rows (each a short list).
#[derive(Debug, Clone)]
pub struct Reduction {
    /// Number of full DoFs (6 per node).
    pub n_full: usize,
    /// Number of reduced (free, independent) DoFs.
    pub n_reduced: usize,
    /// `rows[i]`: the nonzeros `(reduced index, coef)` of row i of T, sorted by reduced index.
    pub rows: TRows,
    /// Full DoF index of each reduced DoF.
    pub free: Vec<usize>,
}

/// The rows of T in one flat array (compressed rows): `rows[i]` is row i's slice of
/// `(reduced index, coef)`. One allocation for the whole of T instead of one per row (the
/// PaQuad model has 510 rows; building them one by one was a fifth of the fast route's reduce
/// stage).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct TRows {
    ptr: Vec<usize>,
    ent: Vec<(usize, f64)>,
}

impl TRows {
    /// Number of rows (full DoFs).
    pub fn len(&self) -> usize {
        self.ptr.len().saturating_sub(1)
    }
    /// Whether there are no rows.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
    /// The rows in order.
    pub fn iter(&self) -> RowIter<'_> {
        RowIter { rows: self, i: 0 }
    }
    /// Row pointers: row i is `entries()[ptr()[i]..ptr()[i + 1]]`.
    pub fn ptr(&self) -> &[usize] {
        &self.ptr
    }
    /// All nonzeros of T, row after row.
    pub fn entries(&self) -> &[(usize, f64)] {
        &self.ent
    }
}

impl std::ops::Index<usize> for TRows {
    type Output = [(usize, f64)];
    fn index(&self, i: usize) -> &[(usize, f64)] {
        &self.ent[self.ptr[i]..self.ptr[i + 1]]
    }
}

/// Iterator over the rows of a [`TRows`].
#[derive(Debug, Clone)]
pub struct RowIter<'a> {
    rows: &'a TRows,
    i: usize,
}

impl<'a> Iterator for RowIter<'a> {
    type Item = &'a [(usize, f64)];
    fn next(&mut self) -> Option<Self::Item> {
        (self.i < self.rows.len()).then(|| {
            self.i += 1;
            &self.rows[self.i - 1]
        })
    }
}

impl<'a> IntoIterator for &'a TRows {
    type Item = &'a [(usize, f64)];
    type IntoIter = RowIter<'a>;
    fn into_iter(self) -> RowIter<'a> {
        self.iter()
    }
}

/// Rows of the slaves while T is resolved: `store[start[i]..start[i] + len[i]]` once resolved
/// (`len[i] == u32::MAX` before), in resolution order; `acc` is the scratch of one row.
struct Resolved {
    start: Vec<u32>,
    len: Vec<u32>,
    store: Vec<(usize, f64)>,
    acc: Vec<(usize, f64)>,
    visiting: Vec<bool>,
}

impl Resolved {
    fn row(&self, i: usize) -> &[(usize, f64)] {
        let s = self.start[i] as usize;
        &self.store[s..s + self.len[i] as usize]
    }
}

impl Reduction {
    /// Build T from the model's fixed DoFs and constraints.
    pub fn new(model: &FrameModel, map: &DofMap) -> Result<Self, FeError> {
        let n = map.n_dofs();
        let mut status = vec![Status::Free(0); n];
        for &(id, d) in &model.fixed {
            let i = map.dof(id, d).ok_or_else(|| bad(map, "fixed", id, d))?;
            status[i] = Status::Fixed;
        }
        for (c, con) in model.constraints.iter().enumerate() {
            let i = map
                .dof(con.slave_node, con.slave_dof)
                .ok_or_else(|| bad(map, "constraint slave", con.slave_node, con.slave_dof))?;
            match status[i] {
                Status::Fixed => return Err(FeError::FixedSlave { node: con.slave_node, dof: con.slave_dof }),
                Status::Slave(_) => return Err(FeError::SlaveTwice { node: con.slave_node, dof: con.slave_dof }),
                Status::Free(_) => status[i] = Status::Slave(c),
            }
            for t in &con.terms {
                map.dof(t.node, t.dof).ok_or_else(|| bad(map, "constraint term", t.node, t.dof))?;
                if !t.coef.is_finite() {
                    return Err(FeError::BadValue { what: "constraint", index: c, field: "coef", value: t.coef });
                }
            }
        }
        let mut free = Vec::with_capacity(n);
        for (i, s) in status.iter_mut().enumerate() {
            if let Status::Free(_) = s {
                *s = Status::Free(free.len());
                free.push(i);
            }
        }
        if free.is_empty() {
            return Err(FeError::NoFreeDof);
        }
        let n_slaves = model.constraints.len();
        let mut res = Resolved {
            start: vec![0; n],
            len: vec![u32::MAX; n],
            store: Vec::with_capacity(4 * n_slaves),
            acc: Vec::new(),
            visiting: vec![false; n],
        };
        for i in 0..n {
            if matches!(status[i], Status::Slave(_)) && res.len[i] == u32::MAX {
                resolve(i, model, map, &status, &mut res, 0)?;
            }
        }
        // the rows in DoF order, one array
        let mut ptr = Vec::with_capacity(n + 1);
        let mut ent = Vec::with_capacity(free.len() + res.store.len());
        ptr.push(0);
        for (i, s) in status.iter().enumerate() {
            match *s {
                Status::Free(r) => ent.push((r, 1.0)),
                Status::Fixed => {}
                Status::Slave(_) => ent.extend_from_slice(res.row(i)),
            }
            ptr.push(ent.len());
        }
        Ok(Reduction { n_full: n, n_reduced: free.len(), rows: TRows { ptr, ent }, free })
    }

    /// Triplets of `T^T A T` from the triplets of A (duplicates allowed, summed later).
    pub(crate) fn reduce_triplets(&self, a: &[(usize, usize, f64)]) -> Vec<Triplet<usize, usize, f64>> {
        let mut out = Vec::with_capacity(a.len());
        for &(i, j, v) in a {
            for &(p, tp) in &self.rows[i] {
                for &(q, tq) in &self.rows[j] {
                    out.push(Triplet::new(p, q, tp * v * tq));
                }
            }
        }
        out
    }

    /// `T^T A T` as a sparse matrix (duplicates summed).
    pub fn reduce_matrix(&self, a: &[(usize, usize, f64)]) -> SparseColMat<usize, f64> {
        SparseColMat::try_new_from_triplets(self.n_reduced, self.n_reduced, &self.reduce_triplets(a))
            .expect("valid triplets")
    }

    /// `T^T f`.
    pub fn reduce_vector(&self, f: &[f64]) -> Vec<f64> {
        let mut r = vec![0.0; self.n_reduced];
        for (i, row) in self.rows.iter().enumerate() {
            for &(p, t) in row {
                r[p] += t * f[i];
            }
        }
        r
    }

    /// `u = T u_r`: all node DoFs from the reduced ones.
    pub fn expand(&self, ur: &[f64]) -> Vec<f64> {
        self.rows.iter().map(|row| row.iter().map(|&(p, t)| t * ur[p]).sum()).collect()
    }
}

fn bad(map: &DofMap, what: &'static str, node: usize, dof: usize) -> FeError {
    if map.node(node).is_none() {
        FeError::MissingNode { what, node }
    } else {
        FeError::BadDof { what, node, dof }
    }
}

/// Longest chain of constraints resolved (slave -> master that is a slave -> ...): deep enough
/// for any real model, shallow enough for the recursion to fit a 2 MB thread stack.
/// (Found with a 200000-link chain, which overflowed the main thread's stack.)
pub(crate) const MAX_CHAIN: usize = 1000;

/// Resolve row i of T (a slave: its terms' rows first, then the combination of them, merged
/// by reduced index, exact zeros dropped). Free and fixed rows need no work.
fn resolve(
    i: usize,
    model: &FrameModel,
    map: &DofMap,
    status: &[Status],
    res: &mut Resolved,
    depth: usize,
) -> Result<(), FeError> {
    let Status::Slave(c) = status[i] else {
        return Ok(());
    };
    if res.len[i] != u32::MAX {
        return Ok(());
    }
    let con = &model.constraints[c];
    if res.visiting[i] {
        return Err(FeError::Cycle { node: con.slave_node, dof: con.slave_dof });
    }
    if depth >= MAX_CHAIN {
        return Err(FeError::ChainTooLong { node: con.slave_node, dof: con.slave_dof, limit: MAX_CHAIN });
    }
    res.visiting[i] = true;
    for t in &con.terms {
        let j = map.dof(t.node, t.dof).expect("checked");
        if matches!(status[j], Status::Slave(_)) && res.len[j] == u32::MAX {
            resolve(j, model, map, status, res, depth + 1)?;
        }
    }
    let mut acc = std::mem::take(&mut res.acc);
    acc.clear();
    for t in &con.terms {
        let j = map.dof(t.node, t.dof).expect("checked");
        match status[j] {
            Status::Free(r) => acc.push((r, t.coef * 1.0)),
            Status::Fixed => {}
            Status::Slave(_) => acc.extend(res.row(j).iter().map(|&(p, v)| (p, t.coef * v))),
        }
    }
    if !acc.is_sorted_by_key(|e| e.0) {
        acc.sort_by_key(|e| e.0); // (a slave of free masters comes sorted already)
    }
    let s0 = res.store.len();
    for &(p, v) in &acc {
        let n = res.store.len();
        if n > s0 && res.store[n - 1].0 == p {
            res.store[n - 1].1 += v;
        } else {
            res.store.push((p, v));
        }
    }
    // exact zeros dropped (after the merge)
    let mut q = s0;
    for k in s0..res.store.len() {
        if res.store[k].1 != 0.0 {
            res.store[q] = res.store[k];
            q += 1;
        }
    }
    res.store.truncate(q);
    res.acc = acc;
    res.visiting[i] = false;
    res.start[i] = s0 as u32;
    res.len[i] = (q - s0) as u32;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fe::model::{Constraint, Node, Term};

    fn model(n: usize) -> FrameModel {
        FrameModel {
            nodes: (0..n).map(|i| Node { id: i + 1, xyz: [i as f64, 0.0, 0.0], frame: None }).collect(),
            ..Default::default()
        }
    }
    fn con(sn: usize, sd: usize, terms: &[(usize, usize, f64)]) -> Constraint {
        Constraint {
            slave_node: sn,
            slave_dof: sd,
            terms: terms.iter().map(|&(node, dof, coef)| Term { node, dof, coef }).collect(),
        }
    }

    #[test]
    fn chains_resolve_and_errors_are_typed() {
        let mut m = model(3);
        m.fixed.push((1, 1));
        // u3.x = 2 u2.x, u2.x = u1.x + 3 u1.y (fixed, drops out)
        m.constraints.push(con(3, 0, &[(2, 0, 2.0)]));
        m.constraints.push(con(2, 0, &[(1, 0, 1.0), (1, 1, 3.0)]));
        let map = DofMap::new(&m).unwrap();
        let r = Reduction::new(&m, &map).unwrap();
        assert_eq!(r.n_reduced, 18 - 3);
        assert_eq!(r.rows[12], vec![(0, 2.0)]);
        assert_eq!(r.rows[6], vec![(0, 1.0)]);
        assert!(r.rows[1].is_empty());

        let mut c = m.clone();
        c.constraints.push(con(1, 0, &[(3, 0, 1.0)]));
        assert!(matches!(Reduction::new(&c, &map), Err(FeError::Cycle { .. })));
        let mut c = m.clone();
        c.constraints.push(con(3, 0, &[(1, 2, 1.0)]));
        assert_eq!(Reduction::new(&c, &map).unwrap_err(), FeError::SlaveTwice { node: 3, dof: 0 });
        let mut c = m.clone();
        c.constraints.push(con(1, 1, &[(1, 2, 1.0)]));
        assert_eq!(Reduction::new(&c, &map).unwrap_err(), FeError::FixedSlave { node: 1, dof: 1 });
        let mut c = m.clone();
        c.constraints.push(con(1, 3, &[(7, 2, 1.0)]));
        assert_eq!(Reduction::new(&c, &map).unwrap_err(), FeError::MissingNode { what: "constraint term", node: 7 });
        let mut c = m.clone();
        c.constraints.push(con(1, 3, &[(2, 6, 1.0)]));
        assert!(matches!(Reduction::new(&c, &map), Err(FeError::BadDof { .. })));
    }

    #[test]
    fn long_chains_are_errors_not_stack_overflows() {
        // u_i.x = u_{i+1}.x for i = 1..n-1: a chain of n - 1 links.
        let chain = |n: usize| {
            let mut m = model(n);
            m.constraints = (1..n).map(|i| con(i, 0, &[(i + 1, 0, 1.0)])).collect();
            m
        };
        let m = chain(MAX_CHAIN + 1);
        let r = Reduction::new(&m, &DofMap::new(&m).unwrap()).unwrap();
        assert_eq!(r.rows[0], vec![(r.free.iter().position(|&f| f == 6 * MAX_CHAIN).unwrap(), 1.0)]);
        let m = chain(MAX_CHAIN + 2);
        let e = Reduction::new(&m, &DofMap::new(&m).unwrap()).unwrap_err();
        assert_eq!(e, FeError::ChainTooLong { node: MAX_CHAIN + 1, dof: 0, limit: MAX_CHAIN });
        // far longer than any stack allows
        let m = chain(300_000);
        assert!(matches!(Reduction::new(&m, &DofMap::new(&m).unwrap()), Err(FeError::ChainTooLong { .. })));
    }
}
