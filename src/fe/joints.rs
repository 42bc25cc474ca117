//! Joint helpers: they read node positions and frames from the model and return the
//! [`Constraint`]s of a joint between a master and a slave node, in the nodes' DoF axes
//! (global axes for nodes without a frame). Push them with `model.constraints.extend(...)`.
//!
//! With `G_m` (master local -> global, `R_m^T`) and `R_s` (global -> slave local), a global
//! relation `u_s = u_m` reads `u_s,loc = R_s G_m u_m,loc`. A joint axis `a` (global unit
//! vector) frees the relative motion `u_s - u_m = s a` (or `theta_s - theta_m = phi a`): the
//! slave DoF `k*` of that kind with the largest `|a . e_k|` (`e_k` the slave's axes) stays
//! free and parametrizes it, the other two become
//! `x_s,i = (R_s G_m x_m)_i + (a.e_i / a.e_k*) (x_s,k* - (R_s G_m x_m)_k*)`.
//! Along a node axis (`a = e_k`) this is the one-term constraint of the paper.
//!
//! * [`equal_dofs`]: eq. (16) and the R joint's shared DoFs.
//! * [`revolute`]: the R joint (all DoFs equal but the rotation about the axis).
//! * [`cylindrical`]: eq. (24) (translation along and rotation about the axis free).
//! * [`helical`]: eqs. (15)-(16), (25): axial nut = axial screw + lead/(2 pi) (nut rotation -
//!   screw rotation), the other four DoFs equal.
//! * [`rigid_link`]: eqs. (26)-(29): `u_s = u_m + theta_m x (x_s - x_m)`, `theta_s = theta_m`,
//!   i.e. the `[R, -R S(a); 0, R]` blocks.

use nalgebra::{Matrix3, SMatrix, Vector3};

use super::assemble::{skew, DofMap};
use super::error::FeError;
use super::model::{Constraint, Dof, FrameModel, Term, Terms};

/// Coefficients below this (relative to 1) are dropped.
const DROP: f64 = 1e-14;

struct Pair {
    master: usize,
    slave: usize,
    /// `R_s G_m`
    c: Matrix3<f64>,
    /// slave axes (rows) in global coordinates
    rs: Matrix3<f64>,
    /// master local -> global
    gm: Matrix3<f64>,
    /// x_s - x_m, global
    r: Vector3<f64>,
}

fn rot(model: &FrameModel, p: usize) -> Matrix3<f64> {
    model.nodes[p].frame.map(|f| Matrix3::from_fn(|i, j| f[i][j])).unwrap_or_else(Matrix3::identity)
}

fn pair(model: &FrameModel, master: usize, slave: usize) -> Result<Pair, FeError> {
    let map = DofMap::new(model)?;
    let pm = map.node_or(master, "joint master")?;
    let ps = map.node_or(slave, "joint slave")?;
    let rs = rot(model, ps);
    let gm = rot(model, pm).transpose();
    let r = Vector3::from(model.nodes[ps].xyz) - Vector3::from(model.nodes[pm].xyz);
    Ok(Pair { master, slave, c: rs * gm, rs, gm, r })
}

fn unit_axis(axis: [f64; 3]) -> Result<Vector3<f64>, FeError> {
    let a = Vector3::from(axis);
    let n = a.norm();
    if !(n > 0.0 && n.is_finite()) {
        return Err(FeError::BadValue { what: "joint", index: 0, field: "axis", value: n });
    }
    Ok(a / n)
}

fn push_term(terms: &mut Terms, node: usize, dof: Dof, coef: f64) {
    if coef.abs() > DROP {
        terms.push(Term { node, dof, coef });
    }
}

/// Terms of `(C x_m)_i` for the DoF kind at offset `o` (0 translations, 3 rotations).
fn equal_terms(p: &Pair, i: usize, o: usize) -> Terms {
    let mut t = Terms::new();
    for j in 0..3 {
        push_term(&mut t, p.master, o + j, p.c[(i, j)]);
    }
    t
}

/// The two constraints of a kind whose relative motion along `a` is free; returns them and
/// the free slave DoF index k* (0..3) and `a . e_k*`.
fn free_along(p: &Pair, a: &Vector3<f64>, o: usize) -> (Vec<Constraint>, usize, f64) {
    let proj: Vec<f64> = (0..3).map(|k| p.rs.row(k).transpose().dot(a)).collect();
    let ks = (0..3).max_by(|&x, &y| proj[x].abs().partial_cmp(&proj[y].abs()).unwrap()).unwrap();
    let mut out = Vec::new();
    for i in (0..3).filter(|&i| i != ks) {
        let rho = proj[i] / proj[ks];
        let mut terms = Terms::new();
        for j in 0..3 {
            push_term(&mut terms, p.master, o + j, p.c[(i, j)] - rho * p.c[(ks, j)]);
        }
        push_term(&mut terms, p.slave, o + ks, rho);
        out.push(Constraint { slave_node: p.slave, slave_dof: o + i, terms });
    }
    (out, ks, proj[ks])
}

/// The slave's `dofs` (in its DoF axes) equal to the master's motion (`u_s = u_m`,
/// `theta_s = theta_m` as global vectors): one-term constraints when the frames agree.
pub fn equal_dofs(model: &FrameModel, master: usize, slave: usize, dofs: &[Dof]) -> Result<Vec<Constraint>, FeError> {
    let p = pair(model, master, slave)?;
    let mut out = Vec::new();
    for &d in dofs {
        if d >= 6 {
            return Err(FeError::BadDof { what: "joint", node: slave, dof: d });
        }
        let o = 3 * (d / 3);
        out.push(Constraint { slave_node: slave, slave_dof: d, terms: equal_terms(&p, d % 3, o) });
    }
    Ok(out)
}

/// Revolute (R) joint: all six DoFs of the slave equal to the master's except the rotation
/// about `axis` (global direction, any orientation).
pub fn revolute(model: &FrameModel, master: usize, slave: usize, axis: [f64; 3]) -> Result<Vec<Constraint>, FeError> {
    let a = unit_axis(axis)?;
    let mut out = equal_dofs(model, master, slave, &[0, 1, 2])?;
    let p = pair(model, master, slave)?;
    out.extend(free_along(&p, &a, 3).0);
    Ok(out)
}

/// Cylindrical joint (eq. (24)): translation along and rotation about `axis` free, the other
/// four relative DoFs zero.
pub fn cylindrical(
    model: &FrameModel,
    master: usize,
    slave: usize,
    axis: [f64; 3],
) -> Result<Vec<Constraint>, FeError> {
    let a = unit_axis(axis)?;
    let p = pair(model, master, slave)?;
    let mut out = free_along(&p, &a, 0).0;
    out.extend(free_along(&p, &a, 3).0);
    Ok(out)
}

/// Helical (H) joint, eqs. (15)-(16), (25): with `phi` the relative rotation of the nut about
/// the screw axis, the nut's axial displacement is the screw's plus `lead / (2 pi) * phi`
/// (lead in m per turn), the other two translations and rotations are equal.
pub fn helical(
    model: &FrameModel,
    screw: usize,
    nut: usize,
    axis: [f64; 3],
    lead: f64,
) -> Result<Vec<Constraint>, FeError> {
    if !lead.is_finite() {
        return Err(FeError::BadValue { what: "joint", index: 0, field: "lead", value: lead });
    }
    let a = unit_axis(axis)?;
    let p = pair(model, screw, nut)?;
    let (mut out, ks, aks) = free_along(&p, &a, 3);
    // phi = (theta_n,k* - (C theta_s)_k*) / (a . e_k*)
    let c = lead / (2.0 * std::f64::consts::PI);
    for i in 0..3 {
        let ai = p.rs.row(i).transpose().dot(&a);
        let g = c * ai / aks;
        let mut terms = Terms::new();
        for j in 0..3 {
            push_term(&mut terms, screw, j, p.c[(i, j)]);
        }
        for j in 0..3 {
            push_term(&mut terms, screw, 3 + j, -g * p.c[(ks, j)]);
        }
        push_term(&mut terms, nut, 3 + ks, g);
        out.push(Constraint { slave_node: nut, slave_dof: i, terms });
    }
    Ok(out)
}

/// Rigid link (eqs. (26)-(29)): `u_s = u_m + theta_m x (x_s - x_m)`, `theta_s = theta_m`,
/// for the slave DoFs in `dofs` (its DoF axes): the blocks `[R, -R S(r); 0, R]`.
pub fn rigid_link(model: &FrameModel, master: usize, slave: usize, dofs: &[Dof]) -> Result<Vec<Constraint>, FeError> {
    let p = pair(model, master, slave)?;
    let mut c6 = SMatrix::<f64, 6, 6>::zeros();
    c6.fixed_view_mut::<3, 3>(0, 0).copy_from(&p.c);
    c6.fixed_view_mut::<3, 3>(3, 3).copy_from(&p.c);
    c6.fixed_view_mut::<3, 3>(0, 3).copy_from(&(-(p.rs * skew(p.r) * p.gm)));
    let mut out = Vec::new();
    for &d in dofs {
        if d >= 6 {
            return Err(FeError::BadDof { what: "joint", node: slave, dof: d });
        }
        let mut terms = Terms::new();
        for j in 0..6 {
            push_term(&mut terms, master, j, c6[(d, j)]);
        }
        out.push(Constraint { slave_node: slave, slave_dof: d, terms });
    }
    Ok(out)
}

/// All six DoFs, for the `dofs` masks.
pub const ALL_DOFS: [Dof; 6] = [0, 1, 2, 3, 4, 5];
