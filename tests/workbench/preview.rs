//! Sensitivity preview (elasticities d ln f / d ln p at pose I) and its energy reading: checks
//! against independent estimates, never against stored numbers.

use paquad::mechanism::params::TABLE3;
use paquad::mechanism::{Mechanism, Pose};
use paquad::workbench::preview::{elasticities, energy_shares, rank_by, DEFAULT_REL_STEP, TABLE5_EPSILON_F1};

use crate::common::{cmd, fresh};

fn pose_i() -> Pose {
    Pose::new(1.0, 0.0, 0.0, 0.0)
}

fn idx(name: &str) -> usize {
    TABLE3.iter().position(|p| p.name == name).unwrap()
}

#[test]
fn central_differences_agree_with_one_sided_and_converge() {
    let mech = Mechanism::default();
    let e = elasticities(&mech, pose_i(), 6, DEFAULT_REL_STEP).unwrap();
    let e2 = elasticities(&mech, pose_i(), 6, 2.0 * DEFAULT_REL_STEP).unwrap();
    assert_eq!(e.central.len(), 20);
    for j in 0..20 {
        for k in 0..6 {
            let (c, f, c2) = (e.central[j][k], e.forward[j][k], e2.central[j][k]);
            // forward: O(h) error; central at h and 2h: O(h^2), so much closer to each other.
            assert!((c - f).abs() <= 5e-3 + 1e-2 * c.abs(), "{} f{}: central {c} forward {f}", TABLE3[j].name, k + 1);
            assert!((c - c2).abs() <= 2e-4 + 1e-3 * c.abs(), "{} f{}: h {c} vs 2h {c2}", TABLE3[j].name, k + 1);
        }
    }
}

#[test]
fn every_parameter_moves_some_frequency() {
    let e = elasticities(&Mechanism::default(), pose_i(), 6, DEFAULT_REL_STEP).unwrap();
    for j in 0..20 {
        let m = e.central[j].iter().fold(0.0f64, |a, v| a.max(v.abs()));
        // Rounding noise of the differences is about 1e-12 / 2e-3 = 5e-10.
        assert!(m > 1e-4, "{} has no effect on f1..f6 (max |e| = {m:e})", TABLE3[j].name);
    }
}

#[test]
fn energy_shares_close_and_explain_the_signs() {
    let mech = Mechanism::default();
    let en = energy_shares(&mech, pose_i(), 6).unwrap();
    let e = elasticities(&mech, pose_i(), 6, DEFAULT_REL_STEP).unwrap();
    for (k, c) in en.closure.iter().enumerate() {
        assert!(c.0.abs() < 1e-8 && c.1.abs() < 1e-8, "mode {}: shares do not add to 1: {c:?}", k + 1);
    }
    for g in 0..en.groups.len() {
        for k in 0..6 {
            assert!(
                (-1e-9..=1.0 + 1e-9).contains(&en.strain[g][k]) && (-1e-9..=1.0 + 1e-9).contains(&en.kinetic[g][k])
            );
        }
    }
    let g = |name: &str| {
        en.groups.iter().position(|s| s == name).unwrap_or_else(|| panic!("no group {name}: {:?}", en.groups))
    };
    let (bar, screw) = (g("bar member (beams)"), g("screw (beams)"));
    for k in 0..4 {
        // Rayleigh: d ln f = (sum SE_g d ln K_g - sum KE_g d ln M_g) / 2. The bar members store
        // almost no strain energy, and their mass scales with h_b (and b_b): e ~ -KE_bar / 2.
        assert!(en.strain[bar][k] < 0.01);
        for p in ["h_b", "b_b"] {
            let want = -0.5 * en.kinetic[bar][k];
            let got = e.central[idx(p)][k];
            assert!((got - want).abs() < 0.15 * want.abs(), "{p} f{}: elasticity {got}, energy estimate {want}", k + 1);
        }
        // The screws store strain energy and little kinetic energy; their stiffness goes as d^2
        // (axial) to d^4 (bending, torsion): SE (1 .. 2) - KE <= e(d_sc) <= 2 SE.
        let (se, ke) = (en.strain[screw][k], en.kinetic[screw][k]);
        let got = e.central[idx("d_sc")][k];
        assert!(
            got >= se - ke - 1e-3 && got <= 2.0 * se + 1e-3,
            "d_sc f{}: {got} outside [{}, {}]",
            k + 1,
            se - ke,
            2.0 * se
        );
    }
}

#[test]
fn preview_cli_writes_csv_and_markdown() {
    let d = fresh("preview-cli");
    let out = cmd().args(["sensitivity-preview", "--quiet", "--out", d.to_str().unwrap()]).output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let csv = std::fs::read_to_string(d.join("elasticities.csv")).unwrap();
    let header = csv.lines().next().unwrap();
    for c in [
        "parameter",
        "e_f1",
        "e_f6",
        "rank_f1",
        "e_forward_f1",
        "df1_dp_hz_per_m",
        "table5_epsilon_f1",
        "table5_rank_f1",
    ] {
        assert!(header.split(',').any(|h| h == c), "column {c} missing: {header}");
    }
    assert_eq!(csv.lines().count(), 21);
    let md = std::fs::read_to_string(d.join("elasticities.md")).unwrap();
    assert!(md.contains("Table 5") && md.contains("h_ip2") && md.contains("strain energy"));
    // The paper's ranking of f1 starts h_ip2, d_hj, b_ip2, l_ip2, d_sj.
    let top: Vec<&str> = rank_by(&TABLE5_EPSILON_F1).iter().take(5).map(|&j| TABLE3[j].name).collect();
    assert_eq!(top, ["h_ip2", "d_hj", "b_ip2", "l_ip2", "d_sj"]);
    let bad = cmd().args(["sensitivity-preview", "--step", "0", "--out", d.to_str().unwrap()]).output().unwrap();
    assert_eq!(bad.status.code(), Some(2));
    let _ = std::fs::remove_dir_all(&d);
}
