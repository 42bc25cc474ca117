//! Data types of a frame model. Plain data with public fields; [`FrameModel::validate`]
//! checks a model built by hand or read from a file.

/// Index of a DoF within a node: 0..3 translations ux, uy, uz (m), 3..6 rotations rx, ry, rz
/// (rad), about the node's DoF axes (global axes unless the node has a frame).
pub type Dof = usize;

/// A node: a point with 6 DoFs.
#[derive(Debug, Clone, PartialEq)]
pub struct Node {
    /// User-facing identifier (unique in the model).
    pub id: usize,
    /// Position in global coordinates, m.
    pub xyz: [f64; 3],
    /// Optional DoF frame: `frame[k]` is the k-th local axis as a unit vector in global
    /// coordinates (rows of the rotation matrix global -> local). When set, the node's six
    /// DoFs (and its fixed DoFs and constraint terms) are along these axes, which makes joints
    /// with inclined axes (R, H, cylindrical) one-term constraints.
    pub frame: Option<[[f64; 3]; 3]>,
}

/// Isotropic linear-elastic material.
#[derive(Debug, Clone, PartialEq)]
pub struct Material {
    pub name: String,
    /// Young's modulus, Pa.
    pub e: f64,
    /// Shear modulus, Pa.
    pub g: f64,
    /// Density, kg/m^3.
    pub rho: f64,
}

/// Cross-section properties.
#[derive(Debug, Clone, PartialEq)]
pub struct Section {
    pub name: String,
    /// Area, m^2.
    pub a: f64,
    /// Second moment about local y, m^4 (bending in the local x-z plane).
    pub iy: f64,
    /// Second moment about local z, m^4 (bending in the local x-y plane).
    pub iz: f64,
    /// St-Venant torsion constant, m^4 (torsional stiffness G J).
    pub j: f64,
    /// Polar second moment Iy + Iz, m^4 (torsional inertia rho Ip).
    pub ip: f64,
}

impl Section {
    /// Solid rectangle with side `dy` along local y and `dz` along local z (m).
    /// A = dy dz, Iz = dz dy^3/12, Iy = dy dz^3/12, Ip = Iy + Iz, and the torsion constant
    /// J = a b^3 (1/3 - 0.21 (b/a) (1 - b^4/(12 a^4))) with a the longer, b the shorter side
    /// (the convention of `tests/data/CONVENTIONS.json`).
    pub fn solid_rectangle(name: impl Into<String>, dy: f64, dz: f64) -> Self {
        let a = dy.max(dz);
        let b = dy.min(dz);
        let iz = dz * dy.powi(3) / 12.0;
        let iy = dy * dz.powi(3) / 12.0;
        let j = a * b.powi(3) * (1.0 / 3.0 - 0.21 * (b / a) * (1.0 - b.powi(4) / (12.0 * a.powi(4))));
        Section { name: name.into(), a: dy * dz, iy, iz, j, ip: iy + iz }
    }

    /// Solid circle of diameter `d` (m): A = pi d^2/4, Iy = Iz = pi d^4/64, J = Ip = pi d^4/32.
    pub fn solid_circle(name: impl Into<String>, d: f64) -> Self {
        let pi = std::f64::consts::PI;
        let i = pi * d.powi(4) / 64.0;
        Section { name: name.into(), a: pi * d * d / 4.0, iy: i, iz: i, j: 2.0 * i, ip: 2.0 * i }
    }
}

/// A 3D Euler-Bernoulli beam element between two nodes (12 DoF, no shear deformation,
/// consistent mass).
#[derive(Debug, Clone, PartialEq)]
pub struct Beam {
    pub id: usize,
    /// Node ids `[i, j]`; the local x axis runs from i to j.
    pub nodes: [usize; 2],
    /// Index into [`FrameModel::sections`].
    pub section: usize,
    /// Index into [`FrameModel::materials`].
    pub material: usize,
    /// Orientation vector in the local x-z plane (global coordinates): local
    /// y = unit(vecxz x x), z = x x y. Must not be parallel to the element.
    pub vecxz: [f64; 3],
}

/// A lumped (rigid-body) mass attached to a node.
#[derive(Debug, Clone, PartialEq)]
pub struct NodalMass {
    pub node: usize,
    /// Translational mass along global x, y, z, kg (equal for a rigid body).
    pub mass: [f64; 3],
    /// Rotary inertia about the mass centre, global axes, kg m^2 (symmetric).
    pub inertia: [[f64; 3]; 3],
    /// Offset of the mass centre from the node, global coordinates, m.
    pub offset: [f64; 3],
}

/// A linear spring between nodes a and b: force on b = -k (u_b - u_a), with `k` a 6x6
/// stiffness on the relative displacement, in global coordinates (N/m, N m/rad; symmetric).
/// The element stiffness is [[k, -k], [-k, k]]. The paper's S joints are 3-axis springs
/// (eqs. (32)-(33)).
#[derive(Debug, Clone, PartialEq)]
pub struct Spring {
    pub id: usize,
    pub nodes: [usize; 2],
    pub k: [[f64; 6]; 6],
}

impl Spring {
    /// A spring with a diagonal stiffness: `k[d]` on DoF d (0..6), global axes.
    pub fn diagonal(id: usize, nodes: [usize; 2], k: [f64; 6]) -> Self {
        let mut m = [[0.0; 6]; 6];
        for d in 0..6 {
            m[d][d] = k[d];
        }
        Spring { id, nodes, k: m }
    }
}

/// One term of a constraint: `coef * u[node][dof]`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Term {
    pub node: usize,
    pub dof: Dof,
    pub coef: f64,
}

/// A linear multi-point constraint `u[slave_node][slave_dof] = sum of terms`.
/// Masters may themselves be slaves of other constraints (chains are resolved); a DoF may be
/// the slave of at most one constraint and must not be fixed.
#[derive(Debug, Clone, PartialEq)]
pub struct Constraint {
    pub slave_node: usize,
    pub slave_dof: Dof,
    pub terms: Terms,
}

/// The terms of a [`Constraint`]: up to 8 inline (a rigid link has at most 6, a helical joint's
/// axial row 10, which then spills to the heap), so that building the ~100 constraints of a
/// PaQuad model allocates nothing per constraint (99 allocations per evaluation were these,
/// `heaptrack paquad bench`).
pub type Terms = smallvec::SmallVec<[Term; 8]>;

/// The model: everything needed to assemble M and K.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct FrameModel {
    pub nodes: Vec<Node>,
    pub materials: Vec<Material>,
    pub sections: Vec<Section>,
    pub beams: Vec<Beam>,
    pub masses: Vec<NodalMass>,
    pub springs: Vec<Spring>,
    /// Fixed DoFs `(node id, dof)`.
    pub fixed: Vec<(usize, Dof)>,
    pub constraints: Vec<Constraint>,
    /// Gravity acceleration vector, m/s^2 (for the load vector of eq. (12)); none by default.
    pub gravity: Option<[f64; 3]>,
    /// External nodal loads `(node id, [Fx, Fy, Fz, Mx, My, Mz])` along the node's DoF axes,
    /// N and N m.
    pub loads: Vec<(usize, [f64; 6])>,
}

impl FrameModel {
    /// Check the model's values and references: at least one node, unique finite nodes with
    /// orthonormal frames, E > 0, G > 0, rho >= 0, positive section properties (Ip >= 0),
    /// elements naming existing nodes/materials/sections with non-zero length and a vecxz not
    /// parallel to the axis, non-negative finite masses, finite springs, loads and gravity,
    /// DoF indices in 0..6. Constraint structure is checked by
    /// [`Reduction::new`](super::constraints::Reduction::new).
    pub fn validate(&self) -> Result<(), super::error::FeError> {
        use super::error::FeError;
        let bad = |what, index, field, value: f64| FeError::BadValue { what, index, field, value };
        if self.nodes.is_empty() {
            return Err(FeError::Empty);
        }
        let map = super::assemble::DofMap::new(self)?;
        for n in &self.nodes {
            if !n.xyz.iter().all(|c| c.is_finite()) {
                return Err(FeError::BadNode(n.id));
            }
            if let Some(f) = n.frame {
                let r = nalgebra::Matrix3::from_fn(|i, j| f[i][j]);
                let e = (r * r.transpose() - nalgebra::Matrix3::identity()).norm();
                if !(e < 1e-9) {
                    return Err(FeError::BadNode(n.id));
                }
            }
        }
        for (i, m) in self.materials.iter().enumerate() {
            for (field, v, zero_ok) in [("E", m.e, false), ("G", m.g, false), ("rho", m.rho, true)] {
                if !v.is_finite() || v < 0.0 || (v == 0.0 && !zero_ok) {
                    return Err(bad("material", i, field, v));
                }
            }
        }
        for (i, s) in self.sections.iter().enumerate() {
            for (field, v, zero_ok) in
                [("A", s.a, false), ("Iy", s.iy, false), ("Iz", s.iz, false), ("J", s.j, false), ("Ip", s.ip, true)]
            {
                if !v.is_finite() || v < 0.0 || (v == 0.0 && !zero_ok) {
                    return Err(bad("section", i, field, v));
                }
            }
        }
        for b in &self.beams {
            let pi = map.node_or(b.nodes[0], "element")?;
            let pj = map.node_or(b.nodes[1], "element")?;
            if b.material >= self.materials.len() {
                return Err(FeError::UnknownRef { element: b.id, what: "material", index: b.material });
            }
            if b.section >= self.sections.len() {
                return Err(FeError::UnknownRef { element: b.id, what: "section", index: b.section });
            }
            super::beam::check_axes(self.nodes[pi].xyz, self.nodes[pj].xyz, b.vecxz)
                .map_err(|err| FeError::Element { element: b.id, err })?;
        }
        for (i, m) in self.masses.iter().enumerate() {
            map.node_or(m.node, "nodal mass")?;
            if let Some(&v) = m.mass.iter().find(|v| !v.is_finite() || **v < 0.0) {
                return Err(bad("nodal mass", i, "mass", v));
            }
            if let Some(&v) = m.inertia.iter().flatten().chain(m.offset.iter()).find(|v| !v.is_finite()) {
                return Err(bad("nodal mass", i, "inertia/offset", v));
            }
        }
        for (i, s) in self.springs.iter().enumerate() {
            map.node_or(s.nodes[0], "spring")?;
            map.node_or(s.nodes[1], "spring")?;
            if let Some(&v) = s.k.iter().flatten().find(|v| !v.is_finite()) {
                return Err(bad("spring", i, "k", v));
            }
        }
        for (i, (id, l)) in self.loads.iter().enumerate() {
            map.node_or(*id, "load")?;
            if let Some(&v) = l.iter().find(|v| !v.is_finite()) {
                return Err(bad("load", i, "value", v));
            }
        }
        if let Some(g) = self.gravity {
            if let Some(&v) = g.iter().find(|v| !v.is_finite()) {
                return Err(bad("gravity", 0, "value", v));
            }
        }
        for &(id, d) in &self.fixed {
            map.node_or(id, "fixed")?;
            if d >= 6 {
                return Err(FeError::BadDof { what: "fixed", node: id, dof: d });
            }
        }
        Ok(())
    }
}

impl FrameModel {
    /// The same structure rotated rigidly by the rotation matrix `r` (global coordinates,
    /// `x' = r x`): node positions, orientation vectors, lumped inertias (`r J r^T`) and
    /// offsets, spring blocks, loads on frameless nodes and gravity.
    ///
    /// With `with_frames`, every node gets the frame `F r^T` (`F` its frame or the identity),
    /// so fixed DoFs, constraints and loads keep their physical meaning and the rotated model
    /// is exactly equivalent (same frequencies). Without it, frameless nodes keep global DoF
    /// axes: equivalent only when their fixed/constrained DoF sets are rotation invariant
    /// (e.g. fully fixed nodes, no constraints on them).
    pub fn rotated(&self, r: [[f64; 3]; 3], with_frames: bool) -> FrameModel {
        use nalgebra::{Matrix3, Vector3};
        let rm = Matrix3::from_fn(|i, j| r[i][j]);
        let v = |x: [f64; 3]| -> [f64; 3] { (rm * Vector3::from(x)).into() };
        let m3 = |a: [[f64; 3]; 3]| -> [[f64; 3]; 3] {
            let b = rm * Matrix3::from_fn(|i, j| a[i][j]) * rm.transpose();
            [[b[(0, 0)], b[(0, 1)], b[(0, 2)]], [b[(1, 0)], b[(1, 1)], b[(1, 2)]], [b[(2, 0)], b[(2, 1)], b[(2, 2)]]]
        };
        let mut out = self.clone();
        let framed: std::collections::HashSet<usize> =
            self.nodes.iter().filter(|n| n.frame.is_some()).map(|n| n.id).collect();
        for n in &mut out.nodes {
            n.xyz = v(n.xyz);
            if with_frames || n.frame.is_some() {
                let f = n.frame.map(|f| Matrix3::from_fn(|i, j| f[i][j])).unwrap_or_else(Matrix3::identity)
                    * rm.transpose();
                n.frame = Some([
                    [f[(0, 0)], f[(0, 1)], f[(0, 2)]],
                    [f[(1, 0)], f[(1, 1)], f[(1, 2)]],
                    [f[(2, 0)], f[(2, 1)], f[(2, 2)]],
                ]);
            }
        }
        for b in &mut out.beams {
            b.vecxz = v(b.vecxz);
        }
        for m in &mut out.masses {
            m.inertia = m3(m.inertia);
            m.offset = v(m.offset);
            // per-axis masses rotate as a diagonal tensor only when equal; keep them (exact for
            // the usual equal-mass rigid body)
        }
        for s in &mut out.springs {
            let mut k = s.k;
            for bi in 0..2 {
                for bj in 0..2 {
                    let blk = m3(std::array::from_fn(|i| std::array::from_fn(|j| s.k[3 * bi + i][3 * bj + j])));
                    for i in 0..3 {
                        for j in 0..3 {
                            k[3 * bi + i][3 * bj + j] = blk[i][j];
                        }
                    }
                }
            }
            s.k = k;
        }
        if !with_frames {
            for (id, l) in &mut out.loads {
                if !framed.contains(id) {
                    let f = v([l[0], l[1], l[2]]);
                    let mo = v([l[3], l[4], l[5]]);
                    *l = [f[0], f[1], f[2], mo[0], mo[1], mo[2]];
                }
            }
        }
        out.gravity = self.gravity.map(v);
        out
    }
}
