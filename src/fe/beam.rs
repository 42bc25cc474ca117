//! The 3D Euler-Bernoulli beam element (12 DoF): local axes, stiffness, consistent mass and
//! the consistent gravity load (paper eqs. (7)-(12)).
//!
//! Element DoF order (local and global alike): `[u1 v1 w1 rx1 ry1 rz1 u2 v2 w2 rx2 ry2 rz2]`,
//! translations along and rotations about the element axes (local) or the global axes.
//!
//! * Shape functions, eq. (7): linear for the axial displacement U and the twist theta_x,
//!   cubic Hermite for the transverse displacements V and W (assumption (3) of the paper).
//! * Strain energy, eq. (8): `1/2 int EA U'^2 + EIz V''^2 + EIy W''^2 + G J theta_x'^2`. The paper
//!   writes `G I_x` for the torsional stiffness; for a non-circular section the St-Venant
//!   torsion constant J is the right quantity (it equals the polar moment only for circles),
//!   so the element uses `G J`.
//! * Kinetic energy, eq. (10): translational inertia `rho A` with the Hermite functions
//!   (no rotary-inertia / Rayleigh terms, like OpenSees `-cMass` and the references) plus the
//!   torsional inertia `rho Ip` with the linear twist function, giving `rho Ip L/3, rho Ip L/6`
//!   (Ip = Iy + Iz the polar second moment; OpenSees uses `rho J` there instead).
//! * Gravity potential, eq. (9), gives the consistent load `int rho A N^T g dx` of eq. (12).
//! * Eq. (12): `M^e = T^T m T`, `K^e = T^T k T`, `F^e = T^T f`, `T = diag(R, R, R, R)` with the
//!   rows of R the unit local axes in global coordinates.

use nalgebra::{Matrix3, SMatrix, SVector, Vector3};

use super::model::Section;

/// A 12x12 element matrix.
pub type Mat12 = SMatrix<f64, 12, 12>;
/// A 12-vector of element DoFs or forces.
pub type Vec12 = SVector<f64, 12>;

/// Why the local axes of an element cannot be built.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum AxesError {
    /// The two end nodes coincide (length, m).
    #[error("zero-length element (length {0:e} m)")]
    ZeroLength(f64),
    /// The orientation vector is (nearly) parallel to the element axis or zero.
    #[error("vecxz is parallel to the element axis (or zero)")]
    VecxzParallel,
    /// A coordinate or the orientation vector is not finite.
    #[error("non-finite coordinate or orientation vector")]
    NonFinite,
}

/// Local axes of an element from its end points and orientation vector (CONVENTIONS.json):
/// `x = (xj - xi)/L`, `y = unit(vecxz x x)`, `z = x x y`. Returns the rotation matrix R whose
/// rows are x, y, z in global coordinates (so `u_local = R u_global`) and the length L (m).
pub fn local_axes(xi: [f64; 3], xj: [f64; 3], vecxz: [f64; 3]) -> Result<(Matrix3<f64>, f64), AxesError> {
    let (x, yv, len) = axes_checked(xi, xj, vecxz)?;
    let y = yv.normalize();
    let z = x.cross(&y);
    let r = Matrix3::from_rows(&[x.transpose(), y.transpose(), z.transpose()]);
    Ok((r, len))
}

/// Whether [`local_axes`] succeeds, and its error otherwise (the same checks on the same
/// numbers, without building the axes): for [`super::FrameModel::validate`], which every
/// evaluation calls before the assembly builds the axes again. `perf record` of `paquad bench`
/// (20000 evaluations): 400 samples in `local_axes` before, 212 + 90 in `local_axes` and
/// `check_axes` after, of 15.7 K (-0.6 %); `paquad bench --evaluations 2000 --threads 1`
/// median pair ratio 0.994 (9 pairs).
pub fn check_axes(xi: [f64; 3], xj: [f64; 3], vecxz: [f64; 3]) -> Result<(), AxesError> {
    axes_checked(xi, xj, vecxz).map(|_| ())
}

/// The checks of [`local_axes`] and the numbers they leave: the unit axis x, the
/// unnormalized `vecxz x x` and the length.
#[inline(always)]
fn axes_checked(xi: [f64; 3], xj: [f64; 3], vecxz: [f64; 3]) -> Result<(Vector3<f64>, Vector3<f64>, f64), AxesError> {
    let a = Vector3::from(xi);
    let b = Vector3::from(xj);
    let v = Vector3::from(vecxz);
    // the nine coordinates' test without an iterator chain: `Chain::try_fold` stayed a call of
    // its own, 0.56 % of an evaluation's instructions (callgrind of `paquad bench`: 4.022
    // against 4.047 million per evaluation after)
    let finite = |p: &[f64; 3]| p[0].is_finite() & p[1].is_finite() & p[2].is_finite();
    if !(finite(&xi) & finite(&xj) & finite(&vecxz)) {
        return Err(AxesError::NonFinite);
    }
    let d = b - a;
    let len = d.norm();
    let scale = a.norm().max(b.norm()).max(1e-300);
    if len <= 1e-12 * scale || len == 0.0 {
        return Err(AxesError::ZeroLength(len));
    }
    let x = d / len;
    let yv = v.cross(&x);
    let vn = v.norm();
    if vn == 0.0 || yv.norm() <= 1e-9 * vn {
        return Err(AxesError::VecxzParallel);
    }
    Ok((x, yv, len))
}

/// The 12x12 transformation `T = diag(R, R, R, R)` of eq. (12).
pub fn transformation(r: &Matrix3<f64>) -> Mat12 {
    let mut t = Mat12::zeros();
    for b in 0..4 {
        t.fixed_view_mut::<3, 3>(3 * b, 3 * b).copy_from(r);
    }
    t
}

/// Local stiffness matrix k of eq. (12) from the strain energy of eq. (8): axial EA/L,
/// torsion GJ/L, bending about local z with EIz (v, rz) and about local y with EIy (w, ry).
/// `e`, `g` in Pa, `len` in m, section in m^2 / m^4.
pub fn local_stiffness(len: f64, e: f64, g: f64, s: &Section) -> Mat12 {
    let mut k = Mat12::zeros();
    let l = len;
    let (l2, l3) = (l * l, l * l * l);
    let mut set = |i: usize, j: usize, v: f64| {
        k[(i, j)] += v;
        if i != j {
            k[(j, i)] += v;
        }
    };
    // axial
    let ea = e * s.a / l;
    set(0, 0, ea);
    set(6, 6, ea);
    set(0, 6, -ea);
    // torsion
    let gj = g * s.j / l;
    set(3, 3, gj);
    set(9, 9, gj);
    set(3, 9, -gj);
    // bending in the local x-y plane: v (1, 7), rz (5, 11), EIz
    let ei = e * s.iz;
    set(1, 1, 12.0 * ei / l3);
    set(7, 7, 12.0 * ei / l3);
    set(1, 7, -12.0 * ei / l3);
    set(1, 5, 6.0 * ei / l2);
    set(1, 11, 6.0 * ei / l2);
    set(5, 7, -6.0 * ei / l2);
    set(7, 11, -6.0 * ei / l2);
    set(5, 5, 4.0 * ei / l);
    set(11, 11, 4.0 * ei / l);
    set(5, 11, 2.0 * ei / l);
    // bending in the local x-z plane: w (2, 8), ry (4, 10), EIy; ry = -dw/dx flips the couplings
    let ei = e * s.iy;
    set(2, 2, 12.0 * ei / l3);
    set(8, 8, 12.0 * ei / l3);
    set(2, 8, -12.0 * ei / l3);
    set(2, 4, -6.0 * ei / l2);
    set(2, 10, -6.0 * ei / l2);
    set(4, 8, 6.0 * ei / l2);
    set(8, 10, 6.0 * ei / l2);
    set(4, 4, 4.0 * ei / l);
    set(10, 10, 4.0 * ei / l);
    set(4, 10, 2.0 * ei / l);
    k
}

/// Local consistent mass matrix m of eqs. (10) and (12): `rho A L/420` times the axial
/// (140, 70) and Hermite bending (156, 22L, 54, -13L, 4L^2, -3L^2) terms, and the torsional
/// inertia `rho Ip L/3`, `rho Ip L/6`. No rotary-inertia terms. `rho` in kg/m^3.
pub fn local_mass(len: f64, rho: f64, s: &Section) -> Mat12 {
    let mut m = Mat12::zeros();
    let l = len;
    let l2 = l * l;
    let c = rho * s.a * l / 420.0;
    let mut set = |i: usize, j: usize, v: f64| {
        m[(i, j)] += v;
        if i != j {
            m[(j, i)] += v;
        }
    };
    set(0, 0, 140.0 * c);
    set(6, 6, 140.0 * c);
    set(0, 6, 70.0 * c);
    let ct = rho * s.ip * l;
    set(3, 3, ct / 3.0);
    set(9, 9, ct / 3.0);
    set(3, 9, ct / 6.0);
    // v, rz
    set(1, 1, 156.0 * c);
    set(7, 7, 156.0 * c);
    set(1, 7, 54.0 * c);
    set(1, 5, 22.0 * l * c);
    set(1, 11, -13.0 * l * c);
    set(5, 7, 13.0 * l * c);
    set(7, 11, -22.0 * l * c);
    set(5, 5, 4.0 * l2 * c);
    set(11, 11, 4.0 * l2 * c);
    set(5, 11, -3.0 * l2 * c);
    // w, ry (signs of the L-odd couplings flipped)
    set(2, 2, 156.0 * c);
    set(8, 8, 156.0 * c);
    set(2, 8, 54.0 * c);
    set(2, 4, -22.0 * l * c);
    set(2, 10, 13.0 * l * c);
    set(4, 8, -13.0 * l * c);
    set(8, 10, 22.0 * l * c);
    set(4, 4, 4.0 * l2 * c);
    set(10, 10, 4.0 * l2 * c);
    set(4, 10, -3.0 * l2 * c);
    m
}

/// Local consistent load of a uniform line load `q` (N/m, local components): the
/// `int N^T q dx` of eq. (12). Axial and transverse forces `qL/2` at each end, end moments
/// `+-qL^2/12` (about z for q_y, about y with the opposite sign for q_z).
pub(crate) fn local_uniform_load(len: f64, q: Vector3<f64>) -> Vec12 {
    let l = len;
    let mut f = Vec12::zeros();
    f[0] = q.x * l / 2.0;
    f[6] = q.x * l / 2.0;
    f[1] = q.y * l / 2.0;
    f[7] = q.y * l / 2.0;
    f[5] = q.y * l * l / 12.0;
    f[11] = -q.y * l * l / 12.0;
    f[2] = q.z * l / 2.0;
    f[8] = q.z * l / 2.0;
    f[4] = -q.z * l * l / 12.0;
    f[10] = q.z * l * l / 12.0;
    f
}

/// The element matrices in global coordinates (eq. (12)).
#[derive(Debug, Clone)]
pub struct BeamMatrices {
    /// `K^e = T^T k T`, global axes.
    pub k: Mat12,
    /// `M^e = T^T m T`, global axes.
    pub m: Mat12,
    /// Rotation global -> local (rows are the local axes).
    pub r: Matrix3<f64>,
    /// Length, m.
    pub len: f64,
}

/// Global stiffness and mass of one element (eq. (12)).
pub fn beam_matrices(
    xi: [f64; 3],
    xj: [f64; 3],
    vecxz: [f64; 3],
    e: f64,
    g: f64,
    rho: f64,
    s: &Section,
) -> Result<BeamMatrices, AxesError> {
    let (r, len) = local_axes(xi, xj, vecxz)?;
    let t = transformation(&r);
    let k = t.transpose() * local_stiffness(len, e, g, s) * t;
    let m = t.transpose() * local_mass(len, rho, s) * t;
    Ok(BeamMatrices { k, m, r, len })
}

/// Number of entries of the upper triangle of a 12 x 12 element matrix.
pub const UPPER12: usize = 78;

/// `R^T diag(d) R` (eq. (12) for a diagonal 3x3 block of k or m), summed as the dense
/// product `(R^T blk) R` sums it, so that the numbers are those of [`beam_matrices`]'s
/// block rotation bit for bit.
fn rdr(r: &Matrix3<f64>, d: [f64; 3]) -> Matrix3<f64> {
    Matrix3::from_fn(|i, j| {
        (r[(0, i)] * d[0]) * r[(0, j)] + (r[(1, i)] * d[1]) * r[(1, j)] + (r[(2, i)] * d[2]) * r[(2, j)]
    })
}

/// `R^T S R` for the block `S` with only `S[1][2] = a` and `S[2][1] = b` (the bending
/// couplings of k and m between a translation and a rotation), summed as [`rdr`].
fn rsr(r: &Matrix3<f64>, a: f64, b: f64) -> Matrix3<f64> {
    Matrix3::from_fn(|i, j| (r[(2, i)] * b) * r[(1, j)] + (r[(1, i)] * a) * r[(2, j)])
}

/// The upper triangles (entries `(r, c)` with `r <= c`, row by row) of the global `K^e` and
/// `M^e` of eq. (12), `T^T k T` and `T^T m T`, from the 3 x 3 block structure of k (eq. (8),
/// [`local_stiffness`]) and m (eq. (10), [`local_mass`]): with the blocks ordered (u_i, r_i,
/// u_j, r_j), every block of k or m is either diagonal or holds only the two entries
/// `[1][2]`, `[2][1]` (the couplings of v with rz and of w with ry), and several blocks are
/// equal or opposite (k: `k_uu,ij = -k_uu,ii`, `k_ur,ij = k_ur,ii`, `k_ur,jj = -k_ur,ii`), so
/// the rotation costs seven diagonal and three two-entry congruences instead of 32 dense 3 x 3
/// products. The numbers equal [`beam_matrices`]'s to rounding (bit for bit when the dense
/// products sum in index order, which `tests/fe` checks to 1e-15).
#[allow(clippy::too_many_arguments)]
pub fn global_upper(
    r: &Matrix3<f64>,
    len: f64,
    e: f64,
    g: f64,
    rho: f64,
    s: &Section,
    k_out: &mut [f64; UPPER12],
    m_out: &mut [f64; UPPER12],
) {
    let l = len;
    let (l2, l3) = (l * l, l * l * l);
    // k, eq. (8) (the expressions of local_stiffness)
    let ea = e * s.a / l;
    let gj = g * s.j / l;
    let (eiz, eiy) = (e * s.iz, e * s.iy);
    let kuu = rdr(r, [ea, 12.0 * eiz / l3, 12.0 * eiy / l3]);
    let kur = rsr(r, 6.0 * eiz / l2, -6.0 * eiy / l2);
    let krr = rdr(r, [gj, 4.0 * eiy / l, 4.0 * eiz / l]);
    let krr_ij = rdr(r, [-gj, 2.0 * eiy / l, 2.0 * eiz / l]);
    let kru_ij = rsr(r, 6.0 * eiy / l2, -6.0 * eiz / l2);
    // the upper blocks straight into the upper triangle
    put::<0, 0>(k_out, &kuu);
    put::<0, 1>(k_out, &kur);
    put::<0, 2>(k_out, &-kuu);
    put::<0, 3>(k_out, &kur);
    put::<1, 1>(k_out, &krr);
    put::<1, 2>(k_out, &kru_ij);
    put::<1, 3>(k_out, &krr_ij);
    put::<2, 2>(k_out, &kuu);
    put::<2, 3>(k_out, &-kur);
    put::<3, 3>(k_out, &krr);
    // m, eq. (10) (the expressions of local_mass)
    let c = rho * s.a * l / 420.0;
    let ct = rho * s.ip * l;
    let muu = rdr(r, [140.0 * c, 156.0 * c, 156.0 * c]);
    let muu_ij = rdr(r, [70.0 * c, 54.0 * c, 54.0 * c]);
    let mrr = rdr(r, [ct / 3.0, 4.0 * l2 * c, 4.0 * l2 * c]);
    let mrr_ij = rdr(r, [ct / 6.0, -3.0 * l2 * c, -3.0 * l2 * c]);
    let mur = rsr(r, 22.0 * l * c, -22.0 * l * c);
    let mur_ij = rsr(r, -13.0 * l * c, 13.0 * l * c);
    let mjj = rsr(r, -22.0 * l * c, 22.0 * l * c);
    put::<0, 0>(m_out, &muu);
    put::<0, 1>(m_out, &mur);
    put::<0, 2>(m_out, &muu_ij);
    put::<0, 3>(m_out, &mur_ij);
    put::<1, 1>(m_out, &mrr);
    put::<1, 2>(m_out, &mur_ij);
    put::<1, 3>(m_out, &mrr_ij);
    put::<2, 2>(m_out, &muu);
    put::<2, 3>(m_out, &mjj);
    put::<3, 3>(m_out, &mrr);
}

/// Block `(BI, BJ)`, `BI <= BJ`, of a 12 x 12 matrix into its upper triangle stored row by
/// row (entries below the diagonal of a diagonal block left out).
#[inline(always)]
fn put<const BI: usize, const BJ: usize>(out: &mut [f64; UPPER12], b: &Matrix3<f64>) {
    for i in 0..3 {
        for j in 0..3 {
            let (row, col) = (3 * BI + i, 3 * BJ + j);
            if row <= col {
                // row `row` starts after 12 + 11 + ... + (13 - row) entries
                out[row * 12 - row * (row.max(1) - 1) / 2 + col - row] = b[(i, j)];
            }
        }
    }
}

/// Global consistent gravity load of one element: `F = T^T int N^T rho A (R g) dx` (the
/// gravity term of `Q^e` in eq. (12), with the sign of a load: it points along g).
/// `gravity` in m/s^2, global.
pub fn gravity_load(r: &Matrix3<f64>, len: f64, rho: f64, area: f64, gravity: [f64; 3]) -> Vec12 {
    let q_local = r * Vector3::from(gravity) * (rho * area);
    transformation(r).transpose() * local_uniform_load(len, q_local)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sec() -> Section {
        Section::solid_rectangle("r", 0.05, 0.03)
    }

    #[test]
    fn axes_follow_conventions() {
        // column along Z with vecxz = X: y = X x Z = -Y, z = Z x -Y = X (CONVENTIONS example)
        let (r, l) = local_axes([0.0; 3], [0.0, 0.0, 0.6], [1.0, 0.0, 0.0]).unwrap();
        assert!((l - 0.6).abs() < 1e-15);
        let expect = Matrix3::new(0.0, 0.0, 1.0, 0.0, -1.0, 0.0, 1.0, 0.0, 0.0);
        assert!((r - expect).norm() < 1e-15);
        assert!(matches!(local_axes([0.0; 3], [0.0; 3], [1.0, 0.0, 0.0]), Err(AxesError::ZeroLength(_))));
        assert_eq!(local_axes([0.0; 3], [1.0, 0.0, 0.0], [2.0, 0.0, 0.0]), Err(AxesError::VecxzParallel));
    }

    #[test]
    fn check_axes_decides_as_local_axes() {
        let (o, z, big) = ([0.0; 3], [0.0, 0.0, 0.6], [1e13, 0.0, 0.0]);
        let cases = [
            (o, z, [1.0, 0.0, 0.0]),
            ([0.1, -0.2, 0.3], [0.7, 0.4, -0.1], [0.3, 1.0, 0.2]),
            (o, o, [1.0, 0.0, 0.0]),
            (big, [1e13, 1e-2, 0.0], [0.0, 0.0, 1.0]),
            (big, [1e13, 1e2, 0.0], [0.0, 0.0, 1.0]),
            (o, [1.0, 0.0, 0.0], [2.0, 0.0, 0.0]),
            (o, [1.0, 0.0, 0.0], [1.0, 1e-10, 0.0]),
            (o, [1.0, 0.0, 0.0], [1.0, 1e-8, 0.0]),
            (o, [1.0, 0.0, 0.0], [0.0; 3]),
            (o, [f64::NAN, 0.0, 0.0], [0.0, 0.0, 1.0]),
            (o, z, [f64::INFINITY, 0.0, 0.0]),
        ];
        for (xi, xj, v) in cases {
            assert_eq!(check_axes(xi, xj, v), local_axes(xi, xj, v).map(|_| ()), "{xi:?} {xj:?} {v:?}");
        }
    }

    #[test]
    fn rigid_body_modes_have_zero_strain_energy() {
        let xi = [0.1, -0.2, 0.3];
        let xj = [0.7, 0.4, -0.1];
        let bm = beam_matrices(xi, xj, [0.3, 1.0, 0.2], 2e11, 8e10, 7800.0, &sec()).unwrap();
        let c = Vector3::new(0.2, 0.1, -0.3);
        for k in 0..6 {
            let mut u = Vec12::zeros();
            for (n, x) in [xi, xj].iter().enumerate() {
                let mut t = Vector3::zeros();
                let mut w = Vector3::zeros();
                if k < 3 {
                    t[k] = 1.0;
                } else {
                    w[k - 3] = 1.0;
                    t = w.cross(&(Vector3::from(*x) - c));
                }
                u.fixed_rows_mut::<3>(6 * n).copy_from(&t);
                u.fixed_rows_mut::<3>(6 * n + 3).copy_from(&w);
            }
            let f = bm.k * u;
            assert!(f.norm() < 1e-6 * bm.k.norm(), "mode {k}: {}", f.norm());
        }
    }

    #[test]
    fn mass_matrix_total_mass_and_symmetry() {
        let s = sec();
        let bm = beam_matrices([0.0; 3], [0.3, 0.4, 0.0], [0.0, 0.0, 1.0], 2e11, 8e10, 7800.0, &s).unwrap();
        assert!((bm.m - bm.m.transpose()).norm() < 1e-14 * bm.m.norm());
        assert!((bm.k - bm.k.transpose()).norm() < 1e-14 * bm.k.norm());
        // kinetic energy of a unit rigid translation = total mass
        for d in 0..3 {
            let mut u = Vec12::zeros();
            u[d] = 1.0;
            u[6 + d] = 1.0;
            let mt = (u.transpose() * bm.m * u)[(0, 0)];
            assert!((mt - 7800.0 * s.a * 0.5).abs() < 1e-12 * mt);
        }
        // gravity load sums to the weight
        let f = gravity_load(&bm.r, bm.len, 7800.0, s.a, [0.0, 0.0, -9.81]);
        let fz = f[2] + f[8];
        assert!((fz + 7800.0 * s.a * 0.5 * 9.81).abs() < 1e-12);
        // and equals M times the rigid acceleration field (consistent load)
        let mut a = Vec12::zeros();
        a[2] = -9.81;
        a[8] = -9.81;
        assert!((bm.m * a - f).norm() < 1e-12 * f.norm());
    }
}
