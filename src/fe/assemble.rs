//! Assembly of the global stiffness K, mass M and load F of a [`FrameModel`] (the sums
//! `sum J^T M^e J` of eqs. (13)-(14) done by DoF numbering instead of by hand).
//!
//! DoF numbering: 6 per node in node order, `6 * position + dof`. A node with a `frame` has its
//! DoFs along its local axes: every block touching it is transformed by `G = diag(R^T, R^T)`
//! (R the frame, rows = local axes), i.e. `K_n = G^T K G` for `u_global = G u_node`.

use std::collections::HashMap;

use nalgebra::{Matrix3, SMatrix, SVector, Vector3};

use super::beam::{self, Mat12};
use super::error::FeError;
use super::model::{Dof, FrameModel, NodalMass};

/// Global DoF numbering: node id -> position; DoF `6 * position + dof`.
#[derive(Debug, Clone)]
pub struct DofMap {
    /// Id -> position, unless the ids are the positions (`identity`).
    pos: HashMap<usize, usize>,
    identity: bool,
    n_nodes: usize,
}

impl DofMap {
    /// Numbering of the model's nodes; fails on duplicate ids.
    pub fn new(model: &FrameModel) -> Result<Self, FeError> {
        let n_nodes = model.nodes.len();
        // the builders number nodes 0, 1, 2, ...: no table needed then
        if model.nodes.iter().enumerate().all(|(i, n)| n.id == i) {
            return Ok(DofMap { pos: HashMap::new(), identity: true, n_nodes });
        }
        let mut pos = HashMap::with_capacity(n_nodes);
        for (i, n) in model.nodes.iter().enumerate() {
            if pos.insert(n.id, i).is_some() {
                return Err(FeError::DuplicateNode(n.id));
            }
        }
        Ok(DofMap { pos, identity: false, n_nodes })
    }
    /// Position of a node id in `model.nodes`.
    pub fn node(&self, id: usize) -> Option<usize> {
        if self.identity {
            (id < self.n_nodes).then_some(id)
        } else {
            self.pos.get(&id).copied()
        }
    }
    /// Position of a node, or a [`FeError::MissingNode`] naming `what` asked.
    pub fn node_or(&self, id: usize, what: &'static str) -> Result<usize, FeError> {
        self.node(id).ok_or(FeError::MissingNode { what, node: id })
    }
    /// Global index of `(node id, dof)`.
    pub fn dof(&self, id: usize, dof: Dof) -> Option<usize> {
        if dof >= 6 {
            return None;
        }
        self.node(id).map(|p| 6 * p + dof)
    }
    /// Total number of DoFs (6 per node).
    pub fn n_dofs(&self) -> usize {
        6 * self.n_nodes
    }
    /// Number of nodes.
    pub fn n_nodes(&self) -> usize {
        self.n_nodes
    }
}

/// Assembled global matrices as (row, col, value) triplets with duplicates (summed when a
/// sparse matrix is built), and the load vector; all along the nodes' DoF axes.
#[derive(Debug, Clone)]
pub struct Assembled {
    /// Number of DoFs.
    pub n: usize,
    /// Stiffness triplets (both triangles), N/m, N/rad, N m/rad.
    pub k: Vec<(usize, usize, f64)>,
    /// Mass triplets (both triangles), kg, kg m, kg m^2.
    pub m: Vec<(usize, usize, f64)>,
    /// Load vector: external loads plus gravity (eq. (12)), N and N m.
    pub f: Vec<f64>,
}

impl Assembled {
    /// Dense copy of a triplet list (for tests and small problems).
    pub fn dense(n: usize, t: &[(usize, usize, f64)]) -> nalgebra::DMatrix<f64> {
        let mut a = nalgebra::DMatrix::zeros(n, n);
        for &(i, j, v) in t {
            a[(i, j)] += v;
        }
        a
    }
}

/// Skew matrix `S(c)` with `S(c) w = c x w`.
pub fn skew(c: Vector3<f64>) -> Matrix3<f64> {
    Matrix3::new(0.0, -c.z, c.y, c.z, 0.0, -c.x, -c.y, c.x, 0.0)
}

/// 6x6 rigid-body mass matrix of a lumped mass at a node (global axes): with the mass-centre
/// velocity `v + w x c = A [v; w]`, `A = [I, -S(c)]`, the kinetic energy gives
/// `M = A^T diag(mx, my, mz) A + diag(0, J)`, i.e. `[[m I, -m S(c)], [m S(c), J + m S(c)^T S(c)]]`
/// for equal masses, generalized to per-axis masses.
pub fn lumped_mass_matrix(nm: &NodalMass) -> SMatrix<f64, 6, 6> {
    let a = lumped_a(nm);
    let d = Matrix3::from_diagonal(&Vector3::from(nm.mass));
    let mut m = a.transpose() * d * a;
    let j = Matrix3::from_fn(|r, c| nm.inertia[r][c]);
    let mut jb = m.fixed_view_mut::<3, 3>(3, 3);
    jb += j;
    m
}

fn lumped_a(nm: &NodalMass) -> SMatrix<f64, 3, 6> {
    let mut a = SMatrix::<f64, 3, 6>::zeros();
    a.fixed_view_mut::<3, 3>(0, 0).copy_from(&Matrix3::identity());
    a.fixed_view_mut::<3, 3>(0, 3).copy_from(&(-skew(Vector3::from(nm.offset))));
    a
}

fn frame_g(model: &FrameModel, pos: usize) -> Option<Matrix3<f64>> {
    // u_global = R^T u_node per 3-block
    model.nodes[pos].frame.map(|f| Matrix3::from_fn(|r, c| f[r][c]).transpose())
}

/// Transform a block of `6 * nodes.len()` global DoFs to node DoFs in place: `A <- G^T A G`.
fn to_node_axes<const N: usize>(model: &FrameModel, nodes: &[usize], a: &mut SMatrix<f64, N, N>) {
    for (b, &p) in nodes.iter().enumerate() {
        if let Some(g) = frame_g(model, p) {
            for h in 0..2 {
                let o = 6 * b + 3 * h;
                // rows: G^T A ; cols: A G
                let rows = g.transpose() * a.fixed_view::<3, N>(o, 0);
                a.fixed_view_mut::<3, N>(o, 0).copy_from(&rows);
                let cols = a.fixed_view::<N, 3>(0, o) * g;
                a.fixed_view_mut::<N, 3>(0, o).copy_from(&cols);
            }
        }
    }
}

fn vec_to_node_axes<const N: usize>(model: &FrameModel, nodes: &[usize], f: &mut SVector<f64, N>) {
    for (b, &p) in nodes.iter().enumerate() {
        if let Some(g) = frame_g(model, p) {
            for h in 0..2 {
                let o = 6 * b + 3 * h;
                let v = g.transpose() * f.fixed_rows::<3>(o);
                f.fixed_rows_mut::<3>(o).copy_from(&v);
            }
        }
    }
}

/// `T^T a T` for `T = diag(R, R, R, R)`: each 3x3 block `a_ab` becomes `R^T a_ab R`.
fn rotate_blocks(a: &Mat12, r: &Matrix3<f64>) -> Mat12 {
    let mut out = Mat12::zeros();
    rotate_blocks_into(a, r, &mut out);
    out
}

/// [`rotate_blocks`] into `out` (every entry written). (A version summing `a_ab[i][j] r_i r_j^T`
/// over the nonzeros only, with a quarter of the flops, was measured 2 % faster per PaQuad
/// evaluation but rounded the rigid-body energy of free frames differently enough to push the
/// dense route's zero modes over `tests/fe/properties.rs`'s 1e-4 f7 bound on a proptest case
/// kept in `tests/proptest-regressions/properties.txt`; the dense products stay.)
fn rotate_blocks_into(a: &Mat12, r: &Matrix3<f64>, out: &mut Mat12) {
    let rt = r.transpose();
    for bi in 0..4 {
        for bj in 0..4 {
            let blk: Matrix3<f64> = a.fixed_view::<3, 3>(3 * bi, 3 * bj).into_owned();
            out.fixed_view_mut::<3, 3>(3 * bi, 3 * bj).copy_from(&(rt * blk * r));
        }
    }
}

/// Beam `e` of `model` with its two node positions in `map`, its material and its section (an
/// unknown reference is an error naming the element).
fn beam_refs<'m>(
    model: &'m FrameModel,
    map: &DofMap,
    e: usize,
) -> Result<(&'m super::Beam, usize, usize, &'m super::Material, &'m super::Section), FeError> {
    let b = &model.beams[e];
    let pi = map.node_or(b.nodes[0], "element")?;
    let pj = map.node_or(b.nodes[1], "element")?;
    let mat = model.materials.get(b.material).ok_or(FeError::UnknownRef {
        element: b.id,
        what: "material",
        index: b.material,
    })?;
    let sec = model.sections.get(b.section).ok_or(FeError::UnknownRef {
        element: b.id,
        what: "section",
        index: b.section,
    })?;
    Ok((b, pi, pj, mat, sec))
}

/// Element matrices of beam `e` in the nodes' DoF axes, with its node positions.
pub fn beam_blocks(
    model: &FrameModel,
    map: &DofMap,
    e: usize,
) -> Result<([usize; 2], Mat12, Mat12, beam::BeamMatrices), FeError> {
    let (b, pi, pj, mat, sec) = beam_refs(model, map, e)?;
    // eq. (12), `K^e = T^T k T` with `T = diag(R, R, R, R)`, done by 3x3 blocks
    // (`R^T k_ab R`): the same numbers as `beam::beam_matrices` to rounding, with 1/8 of the
    // flops of the dense 12x12 products (a sixth of the assembly time otherwise)
    let (r, len) = beam::local_axes(model.nodes[pi].xyz, model.nodes[pj].xyz, b.vecxz)
        .map_err(|err| FeError::Element { element: b.id, err })?;
    let bm = beam::BeamMatrices {
        k: rotate_blocks(&beam::local_stiffness(len, mat.e, mat.g, sec), &r),
        m: rotate_blocks(&beam::local_mass(len, mat.rho, sec), &r),
        r,
        len,
    };
    let mut k = bm.k;
    let mut m = bm.m;
    to_node_axes(model, &[pi, pj], &mut k);
    to_node_axes(model, &[pi, pj], &mut m);
    Ok(([pi, pj], k, m, bm))
}

/// [`beam_blocks`] into reused matrices (no copies of 12 x 12 blocks): the node positions, the
/// rotation R and the length.
fn beam_blocks_into(
    model: &FrameModel,
    map: &DofMap,
    e: usize,
    k: &mut Mat12,
    m: &mut Mat12,
) -> Result<([usize; 2], Matrix3<f64>, f64), FeError> {
    let (b, pi, pj, mat, sec) = beam_refs(model, map, e)?;
    let (r, len) = beam::local_axes(model.nodes[pi].xyz, model.nodes[pj].xyz, b.vecxz)
        .map_err(|err| FeError::Element { element: b.id, err })?;
    rotate_blocks_into(&beam::local_stiffness(len, mat.e, mat.g, sec), &r, k);
    rotate_blocks_into(&beam::local_mass(len, mat.rho, sec), &r, m);
    to_node_axes(model, &[pi, pj], k);
    to_node_axes(model, &[pi, pj], m);
    Ok(([pi, pj], r, len))
}

/// Assemble K, M and F of a validated model (call [`FrameModel::validate`] first for the
/// value checks; this function checks only references and geometry). Entries that are exactly
/// zero are left out of the triplets.
pub fn assemble(model: &FrameModel) -> Result<Assembled, FeError> {
    assemble_with(model, false)
}

/// [`assemble`], optionally keeping the exact zeros of the element blocks: the triplets'
/// positions then depend on the model's topology only (every entry of every block), not on
/// values that happen to vanish (an axis-aligned beam, a zero spring term), so that the
/// sparsity pattern, and what is cached for it, stays the same across the designs and poses
/// of a study. The sums are the same (adding `+0.0` is exact).
pub(crate) fn assemble_with(model: &FrameModel, keep_zeros: bool) -> Result<Assembled, FeError> {
    let map = DofMap::new(model)?;
    let n = map.n_dofs();
    let mut k = Vec::with_capacity(model.beams.len() * 144 + model.springs.len() * 144);
    let mut m = Vec::with_capacity(model.beams.len() * 144 + model.masses.len() * 36);
    let mut f = vec![0.0; n];
    assemble_stream(model, &map, &mut f, &mut |t, i, j, v| {
        if keep_zeros || v != 0.0 {
            match t {
                Target::K => k.push((i, j, v)),
                Target::M => m.push((i, j, v)),
            }
        }
    })?;
    Ok(Assembled { n, k, m, f })
}

/// The global matrix an assembled entry belongs to.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Target {
    /// Stiffness.
    K,
    /// Mass.
    M,
}

/// The assembly as a stream: every entry of every element block (exact zeros included, in a
/// fixed order: beams with their K then M blocks row by row, lumped masses, springs) is passed
/// to `sink(target, row, col, value)` with full DoF indices, and the loads are added to `f`
/// (length `map.n_dofs()`, not cleared). The sequence of `(target, row, col)` depends only on
/// the element list and its node positions.
pub fn assemble_stream(
    model: &FrameModel,
    map: &DofMap,
    f: &mut [f64],
    sink: &mut impl FnMut(Target, usize, usize, f64),
) -> Result<(), FeError> {
    assemble_blocks(model, map, f, &mut |t, nodes, a| {
        let nn = 6 * nodes.len();
        for r in 0..nn {
            for c in 0..nn {
                sink(t, 6 * nodes[r / 6] + r % 6, 6 * nodes[c / 6] + c % 6, a[c * nn + r]);
            }
        }
    })
}

/// [`assemble_stream`] by element blocks: `sink(target, nodes, block)` with the node positions
/// of the block (one or two) and the `6 n x 6 n` block in column-major order (entry `(r, c)` at
/// `block[c * 6 n + r]`, rows and columns in the order of the nodes' DoFs), in the order of
/// [`assemble_stream`], whose entries are the blocks' entries row by row.
pub fn assemble_blocks(
    model: &FrameModel,
    map: &DofMap,
    f: &mut [f64],
    sink: &mut impl FnMut(Target, &[usize], &[f64]),
) -> Result<(), FeError> {
    let (mut ke, mut me) = (Mat12::zeros(), Mat12::zeros());
    for e in 0..model.beams.len() {
        let (nodes, r, len) = beam_blocks_into(model, map, e, &mut ke, &mut me)?;
        sink(Target::K, &nodes, ke.as_slice());
        sink(Target::M, &nodes, me.as_slice());
        beam_gravity(model, e, &nodes, &r, len, f);
    }
    for nm in &model.masses {
        let (p, mm) = mass_block(model, map, nm, f)?;
        sink(Target::M, &[p], mm.as_slice());
    }
    for s in &model.springs {
        let (nodes, kk) = spring_block(model, map, s)?;
        sink(Target::K, &nodes, kk.as_slice());
    }
    nodal_loads(model, map, f)
}

/// The consistent gravity load of beam `e` (eq. (12)) added to `f`.
fn beam_gravity(model: &FrameModel, e: usize, nodes: &[usize; 2], r: &Matrix3<f64>, len: f64, f: &mut [f64]) {
    if let Some(g) = model.gravity {
        let b = &model.beams[e];
        let (rho, a) = (model.materials[b.material].rho, model.sections[b.section].a);
        let mut fe = beam::gravity_load(r, len, rho, a, g);
        vec_to_node_axes(model, nodes, &mut fe);
        for (r, v) in fe.iter().enumerate() {
            f[6 * nodes[r / 6] + r % 6] += v;
        }
    }
}

/// A lumped mass's node position and 6 x 6 block in the node's DoF axes; its weight added to
/// `f`.
fn mass_block(
    model: &FrameModel,
    map: &DofMap,
    nm: &NodalMass,
    f: &mut [f64],
) -> Result<(usize, SMatrix<f64, 6, 6>), FeError> {
    let p = map.node_or(nm.node, "nodal mass")?;
    let mut mm = lumped_mass_matrix(nm);
    to_node_axes(model, &[p], &mut mm);
    if let Some(g) = model.gravity {
        // the weight D g acts at the mass centre: node force D g, moment c x (D g) = A^T D g
        let dg = Vector3::from(nm.mass).component_mul(&Vector3::from(g));
        let mut fe: SVector<f64, 6> = lumped_a(nm).transpose() * dg;
        vec_to_node_axes(model, &[p], &mut fe);
        for r in 0..6 {
            f[6 * p + r] += fe[r];
        }
    }
    Ok((p, mm))
}

/// A spring's node positions and 12 x 12 block `[[k, -k], [-k, k]]` in the nodes' DoF axes.
fn spring_block(model: &FrameModel, map: &DofMap, s: &super::Spring) -> Result<([usize; 2], Mat12), FeError> {
    let pa = map.node_or(s.nodes[0], "spring")?;
    let pb = map.node_or(s.nodes[1], "spring")?;
    let ks = SMatrix::<f64, 6, 6>::from_fn(|r, c| s.k[r][c]);
    let mut kk = SMatrix::<f64, 12, 12>::zeros();
    kk.fixed_view_mut::<6, 6>(0, 0).copy_from(&ks);
    kk.fixed_view_mut::<6, 6>(6, 6).copy_from(&ks);
    kk.fixed_view_mut::<6, 6>(0, 6).copy_from(&(-ks));
    kk.fixed_view_mut::<6, 6>(6, 0).copy_from(&(-ks));
    to_node_axes(model, &[pa, pb], &mut kk);
    Ok(([pa, pb], kk))
}

/// The external nodal loads added to `f`.
fn nodal_loads(model: &FrameModel, map: &DofMap, f: &mut [f64]) -> Result<(), FeError> {
    for (id, load) in &model.loads {
        let p = map.node_or(*id, "load")?;
        for d in 0..6 {
            f[6 * p + d] += load[d];
        }
    }
    Ok(())
}

/// The upper triangle (`r <= c`, row by row) of a square column-major block appended to `out`.
fn push_upper(a: &[f64], nn: usize, out: &mut Vec<f64>) {
    for r in 0..nn {
        out.extend((r..nn).map(|c| a[c * nn + r]));
    }
}

/// The blocks of [`assemble_blocks`] by their upper triangles: every block's entries `(r, c)`
/// with `r <= c` (row by row) appended, in the blocks' stream order, to `k` (stiffness blocks)
/// or `m` (mass blocks); the loads added to `f` as there. A beam between nodes without a frame
/// (all of them but a few in the PaQuad model) gets its global blocks from
/// [`beam::global_upper`] (eq. (12) by the 3 x 3 block structure of k and m); the others, the
/// lumped masses and the springs are the blocks of [`assemble_blocks`]. The block matrices are
/// symmetric (to rounding), so the upper triangles carry them; [`upper_positions`] gives each
/// entry's DoFs.
pub fn assemble_upper(
    model: &FrameModel,
    map: &DofMap,
    f: &mut [f64],
    k: &mut Vec<f64>,
    m: &mut Vec<f64>,
) -> Result<(), FeError> {
    let (mut ke, mut me) = (Mat12::zeros(), Mat12::zeros());
    let (mut ku, mut mu) = ([0.0; beam::UPPER12], [0.0; beam::UPPER12]);
    for e in 0..model.beams.len() {
        let (b, pi, pj, mat, sec) = beam_refs(model, map, e)?;
        let (nodes, r, len) = if model.nodes[pi].frame.is_none() && model.nodes[pj].frame.is_none() {
            let (r, len) = beam::local_axes(model.nodes[pi].xyz, model.nodes[pj].xyz, b.vecxz)
                .map_err(|err| FeError::Element { element: b.id, err })?;
            beam::global_upper(&r, len, mat.e, mat.g, mat.rho, sec, &mut ku, &mut mu);
            k.extend_from_slice(&ku);
            m.extend_from_slice(&mu);
            ([pi, pj], r, len)
        } else {
            let out = beam_blocks_into(model, map, e, &mut ke, &mut me)?;
            push_upper(ke.as_slice(), 12, k);
            push_upper(me.as_slice(), 12, m);
            out
        };
        beam_gravity(model, e, &nodes, &r, len, f);
    }
    for nm in &model.masses {
        let (_, mm) = mass_block(model, map, nm, f)?;
        push_upper(mm.as_slice(), 6, m);
    }
    for s in &model.springs {
        let (pa, pb) = (map.node_or(s.nodes[0], "spring")?, map.node_or(s.nodes[1], "spring")?);
        if model.nodes[pa].frame.is_none() && model.nodes[pb].frame.is_none() {
            // `[[k, -k], [-k, k]]` read off k (the numbers of spring_block, which only copies
            // and negates without frames)
            for r in 0..12 {
                k.extend((r..12).map(|c| if (r < 6) == (c < 6) { s.k[r % 6][c % 6] } else { -s.k[r % 6][c % 6] }));
            }
        } else {
            push_upper(spring_block(model, map, s)?.1.as_slice(), 12, k);
        }
    }
    nodal_loads(model, map, f)
}

/// The DoFs of the entries [`assemble_upper`] writes, in its order: `(row, col, on the
/// block's diagonal)` for the stiffness and the mass entries. They depend on the topology
/// only ([`topology_key`]).
pub type UpperPositions = (Vec<(usize, usize, bool)>, Vec<(usize, usize, bool)>);

/// [`UpperPositions`] of a model.
pub fn upper_positions(model: &FrameModel, map: &DofMap) -> Result<UpperPositions, FeError> {
    let (mut k, mut m) = (Vec::new(), Vec::new());
    let push = |out: &mut Vec<(usize, usize, bool)>, nodes: &[usize]| {
        let nn = 6 * nodes.len();
        for r in 0..nn {
            for c in r..nn {
                out.push((6 * nodes[r / 6] + r % 6, 6 * nodes[c / 6] + c % 6, r == c));
            }
        }
    };
    for b in &model.beams {
        let nodes = [map.node_or(b.nodes[0], "element")?, map.node_or(b.nodes[1], "element")?];
        push(&mut k, &nodes);
        push(&mut m, &nodes);
    }
    for nm in &model.masses {
        push(&mut m, &[map.node_or(nm.node, "nodal mass")?]);
    }
    for s in &model.springs {
        push(&mut k, &[map.node_or(s.nodes[0], "spring")?, map.node_or(s.nodes[1], "spring")?]);
    }
    Ok((k, m))
}

/// The positions that [`assemble_stream`] visits, as a key: two models with equal keys produce
/// the same `(target, row, col)` sequence (node positions of every element, in order).
pub fn topology_key(model: &FrameModel, map: &DofMap, key: &mut Vec<usize>) -> Result<(), FeError> {
    key.push(map.n_dofs());
    key.push(model.beams.len());
    for b in &model.beams {
        key.push(map.node_or(b.nodes[0], "element")?);
        key.push(map.node_or(b.nodes[1], "element")?);
    }
    key.push(model.masses.len());
    for nm in &model.masses {
        key.push(map.node_or(nm.node, "nodal mass")?);
    }
    key.push(model.springs.len());
    for s in &model.springs {
        key.push(map.node_or(s.nodes[0], "spring")?);
        key.push(map.node_or(s.nodes[1], "spring")?);
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn blockwise_rotation_equals_the_dense_transformation() {
        let sec = crate::fe::Section::solid_rectangle("r", 0.05, 0.03);
        let (xi, xj, v) = ([0.1, -0.2, 0.3], [0.7, 0.4, -0.1], [0.3, 1.0, 0.2]);
        let bm = beam::beam_matrices(xi, xj, v, 2e11, 8e10, 7800.0, &sec).unwrap();
        let (r, len) = beam::local_axes(xi, xj, v).unwrap();
        for (dense, local) in
            [(bm.k, beam::local_stiffness(len, 2e11, 8e10, &sec)), (bm.m, beam::local_mass(len, 7800.0, &sec))]
        {
            let fast = rotate_blocks(&local, &r);
            assert!((fast - dense).abs().max() <= 1e-15 * dense.abs().max());
        }
    }

    #[test]
    fn lumped_mass_matches_rigid_body_formula() {
        let nm = NodalMass {
            node: 1,
            mass: [2.0; 3],
            inertia: [[0.3, 0.01, 0.0], [0.01, 0.4, 0.02], [0.0, 0.02, 0.5]],
            offset: [0.1, -0.2, 0.3],
        };
        let m = lumped_mass_matrix(&nm);
        let s = skew(Vector3::from(nm.offset));
        let j = Matrix3::from_fn(|r, c| nm.inertia[r][c]);
        let expect_12 = -2.0 * s;
        let expect_22 = j + 2.0 * s.transpose() * s;
        assert!((m.fixed_view::<3, 3>(0, 3) - expect_12).norm() < 1e-15);
        assert!((m.fixed_view::<3, 3>(3, 0) - 2.0 * s).norm() < 1e-15);
        assert!((m.fixed_view::<3, 3>(3, 3) - expect_22).norm() < 1e-15);
    }
}
