//! Translation substructure of limb i (paper Fig. 3, eqs. (13)-(17)).
//!
//! Ball screw iN1-iN2-iN3 on two elements of lengths `screw_length - q_i` (iE1, motor end iN1 at
//! the top, fixed) and `q_i` (iE2, bearing end iN3 at the base, free only in rotation about the
//! screw axis); slider: carriage iN4-iN5-iN6 (iE3, iE4, each `l_sd1` long, section
//! `b_sd1 x h_sd1`) along the screw and arm iN5-iN7 (iE5, `l_sd2` long, section
//! `b_sd2 x h_sd2`) inward to the R-joint centre C_i = iN7; nut iN5 on the screw node iN2
//! through the H joint of eqs. (15)-(16) with lead `p_h`. The screw axis is vertical at radius
//! `a + l_sd2`; the nut and C_i are at height q_i.
//!
//! Guides (not in the paper's equations; issue 3: without them the first modes fall to
//! 13-19 Hz): the carriage ends iN4, iN6 are the guide blocks. Each block has a lateral
//! stiffness `guide_lateral` in series with a rail column (fixed at the base, free or fixed at
//! `column_height`, section `column_width x column_depth`, statically condensed onto the two
//! block heights, so massless), a yaw stiffness `guide_lateral * b_sd1^2 / 4` (two rails
//! `b_sd1` apart) and a tilt stiffness `guide_rotation`, both to rigid ground.

use super::builder::{diag6, Builder};
use super::file::{ColumnTop, Mechanism, SliderSupport};
use crate::fe::Section;
use crate::kinematics::{r_axis, radial, IkSolution};
use nalgebra::{Matrix2, Vector3};

/// Node ids of one translation substructure.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct TranslationNodes {
    /// iN1..iN7 (index 0 = iN1).
    pub n: [usize; 7],
}

/// Lateral flexibility (m/N) of the rail column at height x under a unit load at height h:
/// cantilever `x^2 (3h - x) / (6 EI)` (x <= h), or fixed-fixed of length L with b = L - h:
/// `b^2 x^2 (3 h L - 3 h x - b x) / (6 EI L^3)` (Roark).
pub fn column_flexibility(top: ColumnTop, ei: f64, len: f64, x: f64, h: f64) -> f64 {
    let (x, h) = if x <= h { (x, h) } else { (h, x) };
    match top {
        ColumnTop::Free => x * x * (3.0 * h - x) / (6.0 * ei),
        ColumnTop::Fixed => {
            let b = len - h;
            b * b * x * x * (3.0 * h * len - 3.0 * h * x - b * x) / (6.0 * ei * len.powi(3))
        }
        ColumnTop::Rigid => 0.0,
    }
}

/// 2x2 stiffness of the two guide blocks at heights h1, h2 along one lateral direction:
/// `(F_column + I / k_guide)^-1` (guide in series with the condensed column).
pub fn guide_stiffness(top: ColumnTop, ei: f64, len: f64, k_guide: f64, h: [f64; 2]) -> Matrix2<f64> {
    if k_guide <= 0.0 {
        return Matrix2::zeros();
    }
    let eps = 1e-3 * len;
    let hi = if top == ColumnTop::Fixed { len - eps } else { len };
    let hh = [h[0].clamp(eps, hi), h[1].clamp(eps, hi)];
    let mut f = Matrix2::zeros();
    for i in 0..2 {
        for j in 0..2 {
            f[(i, j)] = column_flexibility(top, ei, len, hh[i], hh[j]);
        }
    }
    f += Matrix2::identity() / k_guide;
    f.try_inverse().unwrap_or_else(Matrix2::zeros)
}

/// Build limb `k` (0..4) into the builder.
pub fn build(b: &mut Builder, mech: &Mechanism, ik: &IkSolution, k: usize) -> TranslationNodes {
    let d = &mech.design;
    let g = &mech.geometry;
    let r = radial(k);
    let t = r_axis(k);
    let ez = Vector3::z();
    let q = ik.q[k];
    let axis_xy = (g.base_radius + d.l_sd2) * r;
    let at = |h: f64| axis_xy + ez * h;

    let n1 = b.node(at(g.screw_length), None);
    let n2 = b.node(at(q), None);
    let n3 = b.node(at(0.0), None);
    let n4 = b.node(at(q - d.l_sd1), None);
    let n5 = b.node(at(q), None);
    let n6 = b.node(at(q + d.l_sd1), None);
    let n7 = b.node(ik.c_pts[k], None);

    // Ball screw, eq. (13): iE1 = iN1-iN2 (0.818 - q), iE2 = iN2-iN3 (q).
    let screw = b.section(Section::solid_circle("screw", d.d_sc));
    b.beam(n1, n2, screw, r);
    b.beam(n2, n3, screw, r);
    // Motor end fixed; bearing end free only about the screw axis (global z).
    b.fix(n1, &[0, 1, 2, 3, 4, 5]);
    b.fix(n3, &[0, 1, 2, 3, 4]);

    // Slider, eq. (14): carriage iE3, iE4 (local y along the tangent: width b_sd1; local z
    // radial: thickness h_sd1), arm iE5 (local z vertical: height h_sd2, width b_sd2).
    let carriage = b.section(Section::solid_rectangle("carriage", d.b_sd1, d.h_sd1));
    b.beam(n4, n5, carriage, r);
    b.beam(n5, n6, carriage, r);
    let arm = b.section(Section::solid_rectangle("slider arm", d.b_sd2, d.h_sd2));
    b.beam(n5, n7, arm, ez);

    // H joint, eqs. (15)-(16): the nut iN5 takes the screw's lateral translations and tilts;
    // its axial translation u_z = u_z(iN2) + p_h/(2 pi) (theta_z(iN5) - theta_z(iN2)).
    b.helical(n2, n5, 2, 5, ez, g.p_h);

    // Guides.
    let s = &mech.stiffness;
    let e = mech.material.e;
    // Bending for a deflection along t: second moment with the tangential side cubed.
    let ei_t = e * s.column_depth * s.column_width.powi(3) / 12.0;
    let ei_r = e * s.column_width * s.column_depth.powi(3) / 12.0;
    let hb = [q - d.l_sd1, q + d.l_sd1];
    let kt = guide_stiffness(mech.options.column_top, ei_t, g.column_height, s.guide_lateral, hb);
    let kr = guide_stiffness(mech.options.column_top, ei_r, g.column_height, s.guide_lateral, hb);
    // Per-direction global stiffness (t and r are along global x or y).
    let along = |v: Vector3<f64>, kt: f64, kr: f64| -> [f64; 2] {
        let (tx, ty) = (t.x.abs(), t.y.abs());
        let _ = v;
        [kt * tx + kr * (1.0 - tx), kt * ty + kr * (1.0 - ty)]
    };
    let yaw = s.guide_lateral * d.b_sd1 * d.b_sd1 / 4.0;
    // `slider_support = "screw"`: the guides keep the yaw and tilt, the ball screw alone
    // carries the slider laterally.
    let (kt, kr) = match mech.options.slider_support {
        SliderSupport::Guides => (kt, kr),
        SliderSupport::Screw => (Matrix2::zeros(), Matrix2::zeros()),
    };
    for (i, &blk) in [n4, n6].iter().enumerate() {
        let gnode = b.ground(b.pos(blk));
        let j = 1 - i;
        // Ground part: row sums (K_ii + K_ij); coupling part: -K_ij between the blocks.
        let [kx, ky] = along(r, kt[(i, i)] + kt[(i, j)], kr[(i, i)] + kr[(i, j)]);
        b.spring(gnode, blk, diag6([kx, ky, 0.0, s.guide_rotation, s.guide_rotation, yaw]));
    }
    let [cx, cy] = along(r, -kt[(0, 1)], -kr[(0, 1)]);
    if cx != 0.0 || cy != 0.0 {
        b.spring(n4, n6, diag6([cx, cy, 0.0, 0.0, 0.0, 0.0]));
    }
    TranslationNodes { n: [n1, n2, n3, n4, n5, n6, n7] }
}
