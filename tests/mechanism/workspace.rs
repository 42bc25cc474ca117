//! The default geometry keeps the PaQuad PM away from the reach singularity of eq. (6)
//! (l^2 - M^2 - N^2 = 0) and reaches the paper's +-40 deg workspace (Fig. 6) at z = 1 and
//! 0.85 m; the calibration bounds on a and d0 guarantee the same for every value they allow.

use paquad::mechanism::calibrate::{
    default_params, set, workspace_points, workspace_reached, WORKSPACE_GRIDS, WORKSPACE_LIMIT_DEG, WORKSPACE_STEP_DEG,
};
use paquad::mechanism::paper::TABLE2;
use paquad::mechanism::{HJointMode, Mechanism};

use crate::common::{cmd, temp};

fn full() -> usize {
    workspace_points(WORKSPACE_LIMIT_DEG, WORKSPACE_STEP_DEG)
}

#[test]
fn default_mechanism_reaches_the_whole_40_degree_grid_at_both_heights() {
    let k = Mechanism::default().kinematics();
    assert_eq!(full(), 17 * 17);
    for z in WORKSPACE_GRIDS {
        let (n, off) = workspace_reached(&k, z, WORKSPACE_LIMIT_DEG, WORKSPACE_STEP_DEG);
        assert_eq!(n, full(), "z = {z}: {n} of {} grid points reached", full());
        // Over the whole grid every S joint stays well inside the bar's reach.
        assert!(off < 0.75 * k.l, "z = {z}: S joint {off} m from its limb line, bar {} m", k.l);
    }
}

#[test]
fn the_old_geometry_fails_the_workspace_check() {
    // The constants calibrated with base radius 0.34-0.50 m (a = 0.480, d0 = 0.592): the
    // check must reject them (81 of 289 grid points at z = 1 m, as `paquad map` found).
    let mut m = Mechanism::default();
    m.geometry.base_radius = 0.4797349357999338;
    m.geometry.d0 = 0.5918112694696188;
    let (n, _) = workspace_reached(&m.kinematics(), 1.0, WORKSPACE_LIMIT_DEG, WORKSPACE_STEP_DEG);
    assert_eq!(n, 81);
}

/// The 8 corners of +-10 % on l_b, l_ip1, l_ip2 (the paper's Section 5 study on the
/// kinematic lengths) around the default design.
fn corners(m: &Mechanism) -> Vec<Mechanism> {
    let mut v = Vec::new();
    for s in 0..8 {
        let f = |bit: usize| if s >> bit & 1 == 1 { 1.1 } else { 0.9 };
        let mut c = m.clone();
        c.design.l_b *= f(0);
        c.design.l_ip1 *= f(1);
        c.design.l_ip2 *= f(2);
        v.push(c);
    }
    v
}

#[test]
fn bars_stay_within_30_degrees_of_vertical_at_pose_i_for_every_design_within_10_percent() {
    let m = Mechanism::default();
    for c in corners(&m) {
        let k = c.kinematics();
        let s = k.solve(TABLE2[0].pose).expect("pose I reachable");
        for j in 0..4 {
            // s3.z = cos(angle of the bar from vertical); the S joint's horizontal offset is
            // l sin(angle) <= l / 2.
            assert!(
                s.s3[j].z >= (30f64).to_radians().cos() - 1e-12,
                "l_b {} l_ip1 {} l_ip2 {}: limb {} bar {} deg from vertical",
                c.design.l_b,
                c.design.l_ip1,
                c.design.l_ip2,
                j + 1,
                s.s3[j].z.acos().to_degrees()
            );
        }
        for row in TABLE2 {
            assert!(
                k.solve(row.pose).is_ok(),
                "pose {} unreachable with l_b {} l_ip1 {} l_ip2 {}",
                row.name,
                c.design.l_b,
                c.design.l_ip1,
                c.design.l_ip2
            );
        }
    }
}

#[test]
fn every_corner_of_the_calibration_box_on_a_and_d0_reaches_the_workspace() {
    let params = default_params(HJointMode::Stiffened);
    let a = params.iter().find(|p| p.key == "geometry.base_radius").unwrap();
    let d0 = params.iter().find(|p| p.key == "geometry.d0").unwrap();
    let base = Mechanism::default();
    for va in [a.lo, 0.5 * (a.lo + a.hi), a.hi] {
        for vd in [d0.lo, 0.5 * (d0.lo + d0.hi), d0.hi] {
            let mut m = base.clone();
            assert!(set(&mut m, "geometry.base_radius", va) && set(&mut m, "geometry.d0", vd));
            let k = m.kinematics();
            for z in WORKSPACE_GRIDS {
                let (n, _) = workspace_reached(&k, z, WORKSPACE_LIMIT_DEG, WORKSPACE_STEP_DEG);
                assert_eq!(n, full(), "a = {va}, d0 = {vd}, z = {z}: {n} points");
            }
            // The bounds on a keep |a - b| <= l_b / 2 for every +-10 % design at pose I.
            for c in corners(&m) {
                assert!(
                    (va - c.design.l_ip1 / 2.0).abs() <= 0.5 * c.design.l_b
                        && (va - c.design.l_ip2 / 2.0).abs() <= 0.5 * c.design.l_b
                );
            }
        }
    }
}

#[test]
fn paquad_map_solves_every_grid_point_of_the_default_mechanism() {
    let dir = temp("ws-map");
    let out =
        cmd().args(["map", "--z", "1", "--step", "10", "--modes", "2", "-q", "--out"]).arg(&dir).output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let csv = std::fs::read_to_string(dir.join("map.csv")).unwrap();
    let rows: Vec<&str> = csv.lines().skip(1).collect();
    assert_eq!(rows.len(), 81);
    for r in rows {
        assert!(r.contains(",ok,"), "{r}");
    }
    let _ = std::fs::remove_dir_all(&dir);
}
