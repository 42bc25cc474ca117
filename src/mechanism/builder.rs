//! Shared building blocks of the substructure modules: a [`FrameModel`] under construction with
//! node/beam helpers, and joint constraints written as plain [`Constraint`] data.
//!
//! Joints are expressed by one rule: a slave node follows a master node as a rigid body,
//! `u_s = u_m + theta_m x (x_s - x_m)`, `theta_s = theta_m` (the skew-matrix terms of eqs.
//! (26)-(29)), written in each node's DoF frame, except for the slave DoFs a joint leaves free
//! (the rotation about the axis for an R joint, eqs. (23), (31); translation and rotation along
//! the axis for a cylindrical joint, eq. (24)); the H joint adds the lead term of eqs. (15), (25).

use crate::fe::{Beam, Constraint, Dof, FrameModel, Material, NodalMass, Node, Section, Spring, Term};
use nalgebra::{Matrix3, Vector3};
use std::f64::consts::PI;

/// A frame model under construction.
#[derive(Debug, Clone, Default)]
pub struct Builder {
    /// The model.
    pub model: FrameModel,
    /// Elements per part beam (mesh refinement).
    pub mesh: usize,
}

/// Rows of a DoF frame (local axes in global coordinates) from three axes.
pub fn frame_rows(x: Vector3<f64>, y: Vector3<f64>, z: Vector3<f64>) -> [[f64; 3]; 3] {
    [[x.x, x.y, x.z], [y.x, y.y, y.z], [z.x, z.y, z.z]]
}

fn frame_matrix(f: Option<[[f64; 3]; 3]>) -> Matrix3<f64> {
    match f {
        Some(f) => Matrix3::from_fn(|r, c| f[r][c]),
        None => Matrix3::identity(),
    }
}

fn skew(r: Vector3<f64>) -> Matrix3<f64> {
    Matrix3::new(0.0, -r.z, r.y, r.z, 0.0, -r.x, -r.y, r.x, 0.0)
}

impl Builder {
    /// An empty model with one material (index 0).
    pub fn new(material: Material, mesh: usize) -> Self {
        // capacities of the PaQuad model (85 nodes, 66 beams, ~110 constraints, 16 springs):
        // the vectors are not grown and copied while it is built
        let model = FrameModel {
            materials: vec![material],
            nodes: Vec::with_capacity(96 * mesh.max(1)),
            beams: Vec::with_capacity(72 * mesh.max(1)),
            sections: Vec::with_capacity(24),
            constraints: Vec::with_capacity(128),
            springs: Vec::with_capacity(20),
            masses: Vec::with_capacity(4),
            fixed: Vec::with_capacity(128),
            ..Default::default()
        };
        Builder { model, mesh: mesh.max(1) }
    }

    /// Add a node; returns its id.
    pub fn node(&mut self, xyz: Vector3<f64>, frame: Option<[[f64; 3]; 3]>) -> usize {
        let id = self.model.nodes.len();
        self.model.nodes.push(Node { id, xyz: [xyz.x, xyz.y, xyz.z], frame });
        id
    }

    /// Position of a node.
    pub fn pos(&self, id: usize) -> Vector3<f64> {
        let p = self.model.nodes[id].xyz;
        Vector3::new(p[0], p[1], p[2])
    }

    /// Add a section; returns its index.
    pub fn section(&mut self, s: Section) -> usize {
        self.model.sections.push(s);
        self.model.sections.len() - 1
    }

    /// A part beam from node `a` to node `b`, split into `self.mesh` elements (new interior
    /// nodes on the straight line). Returns the element ids (consecutive; a range, not a
    /// vector: no allocation per part beam).
    pub fn beam(&mut self, a: usize, b: usize, section: usize, vecxz: Vector3<f64>) -> std::ops::Range<usize> {
        let (pa, pb) = (self.pos(a), self.pos(b));
        let mut prev = a;
        let first = self.model.beams.len();
        for s in 1..=self.mesh {
            let next = if s == self.mesh {
                b
            } else {
                let t = s as f64 / self.mesh as f64;
                self.node(pa + (pb - pa) * t, None)
            };
            let id = self.model.beams.len();
            self.model.beams.push(Beam {
                id,
                nodes: [prev, next],
                section,
                material: 0,
                vecxz: [vecxz.x, vecxz.y, vecxz.z],
            });
            prev = next;
        }
        first..self.model.beams.len()
    }

    /// A rigid-body lumped mass at a node, principal inertias `inertia` about the axes `axes`
    /// (columns, global), kg and kg m^2.
    pub fn mass(&mut self, node: usize, m: f64, inertia: [f64; 3], axes: &Matrix3<f64>) {
        let j = axes * Matrix3::from_diagonal(&Vector3::from(inertia)) * axes.transpose();
        let j = (j + j.transpose()) * 0.5;
        self.model.masses.push(NodalMass {
            node,
            mass: [m; 3],
            inertia: [
                [j[(0, 0)], j[(0, 1)], j[(0, 2)]],
                [j[(1, 0)], j[(1, 1)], j[(1, 2)]],
                [j[(2, 0)], j[(2, 1)], j[(2, 2)]],
            ],
            offset: [0.0; 3],
        });
    }

    /// Fix DoFs of a node (in its DoF frame).
    pub fn fix(&mut self, node: usize, dofs: &[Dof]) {
        for &d in dofs {
            self.model.fixed.push((node, d));
        }
    }

    /// A spring between two nodes with a 6x6 stiffness (global axes).
    pub fn spring(&mut self, a: usize, b: usize, k: [[f64; 6]; 6]) {
        let id = self.model.springs.len();
        self.model.springs.push(Spring { id, nodes: [a, b], k });
    }

    /// A fixed (ground) node at a position.
    pub fn ground(&mut self, xyz: Vector3<f64>) -> usize {
        let g = self.node(xyz, None);
        self.fix(g, &[0, 1, 2, 3, 4, 5]);
        g
    }

    /// Rigid-body rows: `coef[s][m]` such that slave DoF s (slave frame) equals
    /// `sum_m coef[s][m] * master DoF m` (master frame) for a rigid connection.
    pub fn rigid_rows(&self, master: usize, slave: usize) -> [[f64; 6]; 6] {
        let fm = frame_matrix(self.model.nodes[master].frame);
        let fs = frame_matrix(self.model.nodes[slave].frame);
        let r = self.pos(slave) - self.pos(master);
        // u_s = Fs (Fm^T u_m - S(r) Fm^T theta_m), theta_s = Fs Fm^T theta_m.
        let a = fs * fm.transpose();
        let b = -fs * skew(r) * fm.transpose();
        let mut c = [[0.0; 6]; 6];
        for i in 0..3 {
            for j in 0..3 {
                c[i][j] = a[(i, j)];
                c[i][j + 3] = b[(i, j)];
                c[i + 3][j + 3] = a[(i, j)];
            }
        }
        c
    }

    /// The slave follows the master rigidly on every slave DoF not in `free`.
    pub fn joint(&mut self, master: usize, slave: usize, free: &[Dof]) {
        let c = self.rigid_rows(master, slave);
        for s in 0..6 {
            if free.contains(&s) {
                continue;
            }
            // inline (fe::Terms), with room for the helical lead terms of an H joint
            let mut terms = crate::fe::Terms::new();
            terms.extend((0..6).filter(|&m| c[s][m].abs() > 1e-15).map(|m| Term {
                node: master,
                dof: m,
                coef: c[s][m],
            }));
            self.model.constraints.push(Constraint { slave_node: slave, slave_dof: s, terms });
        }
    }

    /// H joint (eqs. (15)-(16), (25)): the nut follows the screw rigidly except for its rotation
    /// `rot` about the axis (its own DoF), and its axial translation `ax` gets the lead term
    /// `lead / (2 pi) (theta_nut - theta_screw)` about the axis. `ax` and `rot` are nut DoFs
    /// along/about the axis `axis` (unit, global); the screw rotation about the axis is read
    /// from the screw node's DoFs in its frame.
    pub fn helical(&mut self, screw: usize, nut: usize, ax: Dof, rot: Dof, axis: Vector3<f64>, lead: f64) {
        self.joint(screw, nut, &[rot]);
        let h = lead / (2.0 * PI);
        let fm = frame_matrix(self.model.nodes[screw].frame);
        let am = fm * axis; // theta_screw . axis = sum_j am[j] theta_m_local[j]
        let con = self
            .model
            .constraints
            .iter_mut()
            .rev()
            .find(|c| c.slave_node == nut && c.slave_dof == ax)
            .expect("the axial constraint was just added");
        con.terms.push(Term { node: nut, dof: rot, coef: h });
        for j in 0..3 {
            if am[j].abs() > 1e-15 {
                con.terms.push(Term { node: screw, dof: 3 + j, coef: -h * am[j] });
            }
        }
    }
}

/// A 6x6 stiffness with diagonal `k` (global axes).
pub fn diag6(k: [f64; 6]) -> [[f64; 6]; 6] {
    let mut m = [[0.0; 6]; 6];
    for d in 0..6 {
        m[d][d] = k[d];
    }
    m
}
