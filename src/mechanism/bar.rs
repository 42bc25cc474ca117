//! Bar substructure of limb i (paper Fig. 4, eq. (18)): 10 beam elements on 9 nodes.
//!
//! Table 1 lists the bar elements in symmetric pairs and singles (iE1/iE2, iE3/iE4, iE5,
//! iE6/iE7, iE8, iE9/iE10), which reads as a ladder in the plane spanned by the bar direction
//! s_3 and the R-joint axis s_2 (the figure is missing; this layout is an assumption):
//!
//! ```text
//!   iN1 ---iE1--- iN2 (= D_i, S joint) ---iE2--- iN3      top cross: S-joint housing,
//!    |                                             |        circle d_sj, each arm l_sj
//!   iE3                                           iE4
//!    |                                             |
//!   iN4 -------------------iE5------------------- iN5     cross at bar_row1 * l_b below D_i
//!    |                                             |
//!   iE6                                           iE7
//!    |                                             |
//!   iN6 -------------------iE8------------------- iN7     cross at bar_row2 * l_b below D_i
//!    |                                             |
//!   iE9                                           iE10
//!    |                                             |
//!   iN8 ............... C_i (slider iN7) ........ iN9     R-joint lugs on the axis s_2
//! ```
//!
//! Members iE3..iE10 have the section `b_b` (in the bar plane) x `h_b` (normal to it). The bar
//! length l_b is the kinematic bar length l = |C_i D_i|. Nodes iN8 and iN9 join the slider node
//! through the R joint of eq. (31) in [`super::assembly`].

use super::builder::Builder;
use super::file::Mechanism;
use crate::fe::Section;
use crate::kinematics::IkSolution;

/// Node ids of one bar substructure: iN1..iN9 (index 0 = iN1).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct BarNodes {
    /// iN1..iN9.
    pub n: [usize; 9],
}

/// Build the bar of limb `k` (0..4).
pub fn build(b: &mut Builder, mech: &Mechanism, ik: &IkSolution, k: usize) -> BarNodes {
    let d = &mech.design;
    let g = &mech.geometry;
    let dp = ik.d[k];
    let cp = ik.c_pts[k];
    let s3 = ik.s3[k];
    let t = ik.s2[k];
    let nrm = t.cross(&s3).normalize();
    let l = d.l_b;
    let row1 = dp - s3 * (g.bar_row1 * l);
    let row2 = dp - s3 * (g.bar_row2 * l);
    let (wm, wl) = (g.bar_mid_half_width, g.bar_low_half_width);
    let p = [
        dp + t * d.l_sj,
        dp,
        dp - t * d.l_sj,
        row1 + t * wm,
        row1 - t * wm,
        row2 + t * wl,
        row2 - t * wl,
        cp + t * wl,
        cp - t * wl,
    ];
    let mut n = [0usize; 9];
    for i in 0..9 {
        n[i] = b.node(p[i], None);
    }
    let housing = b.section(Section::solid_circle("S-joint housing", d.d_sj));
    let member = b.section(Section::solid_rectangle("bar member", d.b_b, d.h_b));
    b.beam(n[0], n[1], housing, s3); // iE1
    b.beam(n[1], n[2], housing, s3); // iE2
    b.beam(n[0], n[3], member, nrm); // iE3
    b.beam(n[2], n[4], member, nrm); // iE4
    b.beam(n[3], n[4], member, nrm); // iE5
    b.beam(n[3], n[5], member, nrm); // iE6
    b.beam(n[4], n[6], member, nrm); // iE7
    b.beam(n[5], n[6], member, nrm); // iE8
    b.beam(n[5], n[7], member, nrm); // iE9
    b.beam(n[6], n[8], member, nrm); // iE10
    BarNodes { n }
}
