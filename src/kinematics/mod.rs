//! Inverse kinematics of the PaQuad PM (paper Section 2, eqs. (1)-(6)).
//!
//! Frames (paper Fig. 1b): the fixed frame O-xyz has its origin at the centre of the base circle
//! of radius `a`, z vertical; limb i (i = 1..4) starts at A_i = a (sin phi_i, -cos phi_i, 0),
//! phi_i = (i-1) pi/2, its P joint moves along s_1 = e_z, its R joint axis is
//! s_{2,i} = (cos phi_i, sin phi_i, 0) (eq. (3)), and its bar of length `l` runs along the unit
//! vector s_{3,i} from the R-joint centre C_i = A_i + q_i s_1 to the S-joint centre D_i.
//! The moving frame O'-uvw sits on the out-part, rotated by R = Rx(alpha) Ry(beta) Rz(gamma)
//! (eq. (1), with the printed typo R(1,1) = c(beta) s(gamma) fixed to c(beta) c(gamma)).
//!
//! All lengths in m, angles in rad.

use nalgebra::{Matrix3, Vector3};
use std::f64::consts::PI;

/// The geometric constants the inverse kinematics needs (all m). The paper gives none of
/// them; the values live in the mechanism file (`mechanisms/paquad.toml`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct KinematicParams {
    /// Base circle radius a, m.
    pub a: f64,
    /// Half length b_1 of in-part 1 (|D1D3| = 2 b_1), m. The paper has one b for both
    /// in-parts; two are kept so that the in-part lengths l_ip1 and l_ip2 of Table 3 can
    /// differ (with b_1 = b_2 this is exactly the paper's kinematics).
    pub b1: f64,
    /// Half length b_2 of in-part 2 (|D2D4| = 2 b_2), m.
    pub b2: f64,
    /// Bar length l (|C_i D_i|), m.
    pub l: f64,
    /// Distance d0 from O' to the line D2D4 along -w, m.
    pub d0: f64,
    /// Vertical distance e0 between the in-parts at the home position, m.
    pub e0: f64,
    /// Lead of the central screw (H joint of the ATP), m per turn: e = p_hc gamma / (2 pi) + e0
    /// (eq. (4); PAPER-NOTES item 9).
    pub p_hc: f64,
    /// Lowest admissible actuator travel q_i, m.
    pub q_min: f64,
    /// Highest admissible actuator travel q_i, m (the ball screw is 0.818 m long, Table 1).
    pub q_max: f64,
}

/// A pose of the moving frame: height z of O' (m) and the Euler angles alpha, beta, gamma (rad)
/// of eq. (1).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pose {
    /// z_O', m.
    pub z: f64,
    /// Rotation about x, rad.
    pub alpha: f64,
    /// Rotation about y, rad.
    pub beta: f64,
    /// Rotation about z (the out-part's rotation through the central H joint), rad.
    pub gamma: f64,
}

impl Pose {
    /// A pose from (z, alpha, beta, gamma).
    pub fn new(z: f64, alpha: f64, beta: f64, gamma: f64) -> Self {
        Pose { z, alpha, beta, gamma }
    }
}

/// Why a pose cannot be reached.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum IkError {
    /// A pose component or a geometric constant is NaN or infinite.
    #[error("pose component or constant `{0}` is not finite")]
    NonFinite(&'static str),
    /// A geometric constant is out of its physical range (e.g. a non-positive length).
    #[error("kinematic constant `{name}` = {value} is invalid: {why}")]
    BadConstant { name: &'static str, value: f64, why: &'static str },
    /// l^2 - M^2 - N^2 < 0 in eq. (6): the S-joint centre is farther than the bar length from
    /// the limb's vertical line.
    #[error("limb {limb} cannot reach the pose: l^2 - M^2 - N^2 = {discriminant:.6e} m^2 < 0 (the S joint is {reach:.4} m from the limb's line, the bar is {l:.4} m long)")]
    OutOfReach { limb: usize, discriminant: f64, reach: f64, l: f64 },
    /// q_i outside the screw's stroke.
    #[error("limb {limb}: actuator travel q = {q:.6} m is outside the stroke [{q_min}, {q_max}] m")]
    OutOfStroke { limb: usize, q: f64, q_min: f64, q_max: f64 },
}

/// Everything the inverse kinematics computes for one pose (global frame O-xyz unless stated).
#[derive(Debug, Clone, PartialEq)]
pub struct IkSolution {
    /// The pose solved for.
    pub pose: Pose,
    /// Rotation matrix R of eq. (1) (columns u, v, w).
    pub r: Matrix3<f64>,
    /// Position r_O' = (x_O', y_O', z_O') of eq. (4), m.
    pub r_o: Vector3<f64>,
    /// Additional in-part rotation gamma_1 = arctan(tan(alpha) sin(beta)) of eq. (4), rad.
    pub gamma1: f64,
    /// In-part vertical distance e = p_hc gamma / (2 pi) + e0 of eq. (4), m.
    pub e: f64,
    /// d_{iO'}: S-joint centres in the moving frame O'-uvw (the unnumbered equation before
    /// eq. (2)), m.
    pub d_local: [Vector3<f64>; 4],
    /// d_i = R d_{iO'} + r_O': S-joint centres D_i (eq. (2)), m.
    pub d: [Vector3<f64>; 4],
    /// A_i = a (sin phi_i, -cos phi_i, 0): limb base points (eq. (5)), m.
    pub a_pts: [Vector3<f64>; 4],
    /// C_i = A_i + q_i s_1: the P-joint/R-joint centres on the sliders (eq. (5)), m.
    pub c_pts: [Vector3<f64>; 4],
    /// s_{2,i}: R-joint axes (eq. (3)).
    pub s2: [Vector3<f64>; 4],
    /// s_{3,i}: unit bar directions from C_i to D_i (eq. (5)).
    pub s3: [Vector3<f64>; 4],
    /// Actuator travels q_i of eq. (6), m.
    pub q: [f64; 4],
}

/// R = Rx(alpha) Ry(beta) Rz(gamma), eq. (1) with its (1,1) typo fixed.
pub fn rotation(alpha: f64, beta: f64, gamma: f64) -> Matrix3<f64> {
    let (sa, ca) = alpha.sin_cos();
    let (sb, cb) = beta.sin_cos();
    let (sg, cg) = gamma.sin_cos();
    Matrix3::new(
        cb * cg,
        -cb * sg,
        sb,
        sa * sb * cg + ca * sg,
        -sa * sb * sg + ca * cg,
        -sa * cb,
        -ca * sb * cg + sa * sg,
        ca * sb * sg + sa * cg,
        ca * cb,
    )
}

/// phi_i = (i-1) pi/2 for limb index `k` = i-1 in 0..4.
pub(crate) fn limb_angle(k: usize) -> f64 {
    k as f64 * PI / 2.0
}

/// s_{2,i} of eq. (3) for limb index k in 0..4: (1,0,0), (0,1,0), (-1,0,0), (0,-1,0).
pub fn r_axis(k: usize) -> Vector3<f64> {
    let phi = limb_angle(k);
    Vector3::new(phi.cos(), phi.sin(), 0.0).map(round_unit)
}

/// Unit vector from O towards A_i, (sin phi_i, -cos phi_i, 0), limb index k in 0..4.
pub fn radial(k: usize) -> Vector3<f64> {
    let phi = limb_angle(k);
    Vector3::new(phi.sin(), -phi.cos(), 0.0).map(round_unit)
}

/// Snap cos/sin of multiples of pi/2 to exact -1, 0, 1.
fn round_unit(x: f64) -> f64 {
    if x.abs() < 1e-15 {
        0.0
    } else {
        x
    }
}

impl KinematicParams {
    /// Check that every constant is finite and in its physical range.
    pub fn validate(&self) -> Result<(), IkError> {
        let fields = [
            ("a", self.a),
            ("b1", self.b1),
            ("b2", self.b2),
            ("l", self.l),
            ("d0", self.d0),
            ("e0", self.e0),
            ("p_hc", self.p_hc),
            ("q_min", self.q_min),
            ("q_max", self.q_max),
        ];
        for (name, v) in fields {
            if !v.is_finite() {
                return Err(IkError::NonFinite(name));
            }
        }
        for (name, v) in [("a", self.a), ("b1", self.b1), ("b2", self.b2), ("l", self.l)] {
            if v <= 0.0 {
                return Err(IkError::BadConstant { name, value: v, why: "must be > 0" });
            }
        }
        if self.q_max <= self.q_min {
            return Err(IkError::BadConstant { name: "q_max", value: self.q_max, why: "must exceed q_min" });
        }
        Ok(())
    }

    /// S-joint centres in the moving frame O'-uvw for a given gamma, gamma_1 and e
    /// (the equation before eq. (2)).
    pub fn d_local(&self, gamma: f64, gamma1: f64, e: f64) -> [Vector3<f64>; 4] {
        let (b1, b2) = (self.b1, self.b2);
        let (sg, cg) = gamma.sin_cos();
        let (s1, c1) = (gamma1 + gamma).sin_cos();
        [
            Vector3::new(-b1 * sg, -b1 * cg, -self.d0 - e),
            Vector3::new(b2 * c1, -b2 * s1, -self.d0),
            Vector3::new(b1 * sg, b1 * cg, -self.d0 - e),
            Vector3::new(-b2 * c1, b2 * s1, -self.d0),
        ]
    }

    /// Inverse kinematics, eqs. (1)-(6): for a pose, the positions of all joint points and
    /// the actuator travels q_i. Errors name the limb and the reason when the pose cannot be
    /// reached.
    pub fn solve(&self, pose: Pose) -> Result<IkSolution, IkError> {
        self.validate()?;
        for (name, v) in [("z", pose.z), ("alpha", pose.alpha), ("beta", pose.beta), ("gamma", pose.gamma)] {
            if !v.is_finite() {
                return Err(IkError::NonFinite(name));
            }
        }
        let Pose { z, alpha, beta, gamma } = pose;
        let r = rotation(alpha, beta, gamma);
        // Eq. (4). gamma1 = arctan(tan(alpha) sin(beta)), written with atan2 so that it stays
        // continuous (identical for |alpha| < pi/2).
        let e = self.p_hc * gamma / (2.0 * PI) + self.e0;
        let x_o = (self.d0 + e) * beta.sin();
        let y_o = -self.d0 * alpha.sin() * beta.cos();
        let gamma1 = (alpha.sin() * beta.sin()).atan2(alpha.cos());
        let r_o = Vector3::new(x_o, y_o, z);
        let d_local = self.d_local(gamma, gamma1, e);
        let mut d = [Vector3::zeros(); 4];
        let mut a_pts = [Vector3::zeros(); 4];
        let mut c_pts = [Vector3::zeros(); 4];
        let mut s2 = [Vector3::zeros(); 4];
        let mut s3 = [Vector3::zeros(); 4];
        let mut q = [0.0; 4];
        for k in 0..4 {
            let dp = r * d_local[k]; // d'_i
            d[k] = dp + r_o; // eq. (2)
            a_pts[k] = self.a * radial(k);
            s2[k] = r_axis(k);
            // Eq. (6): M = x_O' + d'_ix - a sin(phi_i), N = y_O' + d'_iy + a cos(phi_i).
            let m = d[k].x - a_pts[k].x;
            let n = d[k].y - a_pts[k].y;
            let disc = self.l * self.l - m * m - n * n;
            if !(disc >= 0.0) {
                return Err(IkError::OutOfReach {
                    limb: k + 1,
                    discriminant: disc,
                    reach: (m * m + n * n).sqrt(),
                    l: self.l,
                });
            }
            let h = disc.sqrt();
            q[k] = z + dp.z - h;
            if !(q[k] >= self.q_min && q[k] <= self.q_max) {
                return Err(IkError::OutOfStroke { limb: k + 1, q: q[k], q_min: self.q_min, q_max: self.q_max });
            }
            c_pts[k] = a_pts[k] + Vector3::new(0.0, 0.0, q[k]);
            s3[k] = Vector3::new(m, n, h) / self.l;
        }
        Ok(IkSolution { pose, r, r_o, gamma1, e, d_local, d, a_pts, c_pts, s2, s3, q })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn params() -> KinematicParams {
        KinematicParams { a: 0.6, b1: 0.3, b2: 0.3, l: 0.4, d0: 0.1, e0: 0.1, p_hc: 0.01, q_min: 0.0, q_max: 0.818 }
    }

    #[test]
    fn rotation_is_orthonormal_and_matches_product() {
        let r = rotation(0.3, -0.2, 1.1);
        let rx = nalgebra::Rotation3::from_axis_angle(&Vector3::x_axis(), 0.3);
        let ry = nalgebra::Rotation3::from_axis_angle(&Vector3::y_axis(), -0.2);
        let rz = nalgebra::Rotation3::from_axis_angle(&Vector3::z_axis(), 1.1);
        let p = (rx * ry * rz).into_inner();
        assert!((r - p).norm() < 1e-14);
        assert!((r.transpose() * r - Matrix3::identity()).norm() < 1e-14);
    }

    #[test]
    fn home_pose_is_symmetric() {
        let s = params().solve(Pose::new(1.0, 0.0, 0.0, 0.0)).unwrap();
        assert!((s.q[0] - s.q[2]).abs() < 1e-15);
        assert!((s.q[1] - s.q[3]).abs() < 1e-15);
        // limbs 1, 3 carry in-part 1, which is e0 lower than in-part 2.
        let p = params();
        let h13 = (p.l * p.l - (p.a - p.b1).powi(2)).sqrt();
        assert!((s.q[0] - (1.0 - p.d0 - p.e0 - h13)).abs() < 1e-15);
        assert!((s.q[1] - (1.0 - p.d0 - h13)).abs() < 1e-15);
    }

    #[test]
    fn unreachable_pose_names_limb() {
        let mut p = params();
        p.l = 0.2; // shorter than a - b
        match p.solve(Pose::new(1.0, 0.0, 0.0, 0.0)) {
            Err(IkError::OutOfReach { limb: 1, .. }) => {}
            other => panic!("{other:?}"),
        }
        match params().solve(Pose::new(5.0, 0.0, 0.0, 0.0)) {
            Err(IkError::OutOfStroke { limb: 1, .. }) => {}
            other => panic!("{other:?}"),
        }
        assert_eq!(params().solve(Pose::new(f64::NAN, 0.0, 0.0, 0.0)), Err(IkError::NonFinite("z")));
    }
}
