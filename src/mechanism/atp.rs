//! ATP substructure (paper Fig. 5, eqs. (19)-(30)).
//!
//! Bodies, all placed with the rotation R of eq. (1) (u, v, w its columns):
//! * out-part R8: lumped mass on the top node R7N3 of the central screw (eq. (22)), placed
//!   `out_part_height` above in-part 2 on the axis w, inertia about u, v, w (O' itself, d0
//!   above in-part 2, is a kinematic reference point only);
//! * in-part 2: cylinder R5 (lumped mass) at O' - d0 w, beams R2E1, R4E1 from D_2, D_4 to
//!   hubs at `hub_radius_ip2` rigidly attached to R5 (eqs. (28)-(29)), section `b_ip2`
//!   (in-plane) x `h_ip2` (along w);
//! * in-part 1: cylinder R6 at O' - (d0 + e) w, beams R1E1, R3E1 from D_1, D_3 to hubs at
//!   `hub_radius_ip1` rigidly attached to R6 (eqs. (26)-(27)), section `b_ip1` x `h_ip1`;
//! * central screw R7: R7N3 (out-part), R7N2 at R6 (the H joint), R7N1 at R7N3 - l_hj w;
//!   circle d_hj.
//!
//! Joints: R8-R5 R joint about w (eq. (23)), R5-R6 cylindrical along w (eq. (24)), R6-R7N2
//! helical with lead p_hc (eq. (25)). Nodes R5, R6, R7N2, R8 carry the DoF frame (w, u, v), so
//! DoF 0 is the translation along w and DoF 3 the rotation about w, as in the paper's frames
//! O'-x_R5 y_R5 z_R5 (x along the screw). The out-part rotation about w is treated by
//! [`HJointMode`].

use super::builder::{diag6, frame_rows, Builder};
use super::file::{HJointMode, Mechanism, OutPartSupport};
use crate::fe::Section;
use crate::kinematics::IkSolution;

/// Node ids of the ATP.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct AtpNodes {
    /// Outer ends of the in-part beams, at D_1..D_4 (R1N1..R4N1).
    pub d: [usize; 4],
    /// Hub ends of the in-part beams (R1N2..R4N2).
    pub hub: [usize; 4],
    /// R5 (in-part 2 cylinder).
    pub r5: usize,
    /// R6 (in-part 1 cylinder).
    pub r6: usize,
    /// Central screw nodes R7N1, R7N2, R7N3 (= out-part R8).
    pub r7: [usize; 3],
}

/// Build the ATP.
pub fn build(b: &mut Builder, mech: &Mechanism, ik: &IkSolution) -> AtpNodes {
    let d = &mech.design;
    let g = &mech.geometry;
    let ms = &mech.masses;
    let r = ik.r;
    let (u, v, w) = (r.column(0).into_owned(), r.column(1).into_owned(), r.column(2).into_owned());
    let fr = Some(frame_rows(w, u, v));
    let o = ik.r_o;
    let p5 = o - w * g.d0;
    let r8 = b.node(p5 + w * g.out_part_height, fr);
    let r5 = b.node(p5, fr);
    let r6 = b.node(p5 - w * ik.e, fr);
    let r7n2 = b.node(p5 - w * ik.e, fr);
    let r7n1 = b.node(p5 + w * (g.out_part_height - d.l_hj), None);

    b.mass(r8, ms.out_part_mass, ms.out_part_inertia, &r);
    b.mass(r5, ms.in_part2_mass, ms.in_part2_inertia, &r);
    b.mass(r6, ms.in_part1_mass, ms.in_part1_inertia, &r);

    // Central screw R7, eq. (21): R7E1 = R7N1-R7N2, R7E2 = R7N2-R7N3.
    let screw = b.section(Section::solid_circle("central screw", d.d_hj));
    b.beam(r7n1, r7n2, screw, u);
    b.beam(r7n2, r8, screw, u);

    // In-part beams, eq. (19).
    let ip1 = b.section(Section::solid_rectangle("in-part 1", d.b_ip1, d.h_ip1));
    let ip2 = b.section(Section::solid_rectangle("in-part 2", d.b_ip2, d.h_ip2));
    let mut dn = [0; 4];
    let mut hub = [0; 4];
    for k in 0..4 {
        let (centre, rh, sec, body) =
            if k % 2 == 0 { (b.pos(r6), g.hub_radius_ip1, ip1, r6) } else { (b.pos(r5), g.hub_radius_ip2, ip2, r5) };
        let dir = (ik.d[k] - centre).normalize();
        dn[k] = b.node(ik.d[k], None);
        hub[k] = b.node(centre + dir * rh, None);
        b.beam(dn[k], hub[k], sec, w);
        // Eqs. (26)-(29): hubs rigidly attached to their cylinder.
        b.joint(body, hub[k], &[]);
    }

    // Eq. (22): the out-part is fixed to the screw end (same node R7N3).
    // Eq. (23): R8-R5 R joint about w; with `out_part_support = "screw"` it shares only the
    // axial translation (DoF 0) and, as `h_joint` says, the rotation about w (DoF 3): the
    // out-part's lateral translations and tilts are then carried by the central screw R7E2.
    let lateral: &[usize] = match mech.options.out_part_support {
        OutPartSupport::Joint => &[],
        OutPartSupport::Screw => &[1, 2, 4, 5],
    };
    let free_with = |extra: &[usize]| -> Vec<usize> { lateral.iter().chain(extra).copied().collect() };
    match mech.options.h_joint {
        HJointMode::Faithful => b.joint(r8, r5, &free_with(&[3])),
        HJointMode::Stiffened => {
            b.joint(r8, r5, &free_with(&[3]));
            let kh = mech.stiffness.h_joint_rotation;
            let mut k6 = [[0.0; 6]; 6];
            for i in 0..3 {
                for j in 0..3 {
                    k6[3 + i][3 + j] = kh * w[i] * w[j];
                }
            }
            b.spring(r8, r5, k6);
        }
        HJointMode::Locked => b.joint(r8, r5, &free_with(&[])),
        HJointMode::Grounded => {
            b.joint(r8, r5, &free_with(&[]));
            b.fix(r8, &[0, 3]);
        }
    }
    // Eq. (24): R5-R6 cylindrical along w.
    b.joint(r5, r6, &[0, 3]);
    if mech.options.h_joint == HJointMode::Grounded {
        b.fix(r6, &[0, 3]);
    }
    // Eq. (25): H joint R6-R7N2.
    b.helical(r6, r7n2, 0, 3, w, g.p_hc);
    let _ = diag6;
    AtpNodes { d: dn, hub, r5, r6, r7: [r7n1, r7n2, r8] }
}
