//! The calibration (`mechanism::calibrate`, `paquad calibrate`) and the shipped calibrated
//! default against issue 3's Table 2 targets.

use paquad::mechanism::calibrate::{calibrate_with, default_params, design_box_reaches_table2, get, objective_with};
use paquad::mechanism::paper::{compare_with, Matching, CALIBRATION_POSES};
use paquad::mechanism::{HJointMode, Mechanism};

use crate::common::{cmd, root, temp};

/// The embedded default, calibrated on poses I, III, V, VII with the family pairing, meets the
/// issue's targets on the held-out poses II, IV, VI, VIII: mean absolute error at most 15 %
/// and every mode within 30 %. (A guard on the shipped file: a change of the model that breaks
/// these must come with a recalibration.)
#[test]
fn the_default_meets_the_held_out_targets_with_modes_paired_by_family() {
    let m = Mechanism::default();
    assert_eq!(m.options.h_joint, HJointMode::Locked);
    let c = compare_with(&m, Matching::Family);
    assert!(c.ours.iter().all(|r| r.is_ok()), "{:?}", c.ours);
    assert!(c.mean_err_held_out <= 0.15, "held-out mean {}", c.mean_err_held_out);
    assert!(c.max_err_held_out <= 0.30, "held-out worst {}", c.max_err_held_out);
    // the calibration poses were fitted: their error is of the same size, not far below
    // (no sign of an over-fit that the held-out poses do not share)
    assert!((c.mean_err_calibration - c.mean_err_held_out).abs() < 0.05);
    // and the shipped geometry keeps the +-10 % design box reachable at every Table 2 pose
    assert!(design_box_reaches_table2(&m));
}

/// A short calibration is deterministic, never worsens the objective, stays within the
/// bounds and keeps the design box feasible.
#[test]
fn a_short_calibration_is_deterministic_bounded_and_improves() {
    let start = Mechanism::from_file(&root().join("mechanisms/paquad-start.toml")).unwrap();
    let mut base = start.clone();
    base.options.h_joint = HJointMode::Locked;
    let params = default_params(HJointMode::Locked);
    let a = calibrate_with(&base, &params, 40, 1, Matching::Family);
    let b = calibrate_with(&base, &params, 40, 1, Matching::Family);
    assert_eq!(a.values, b.values);
    assert_eq!(a.objective_end, b.objective_end);
    assert!(a.objective_end <= a.objective_start, "{} > {}", a.objective_end, a.objective_start);
    let direct = objective_with(&a.mechanism, &CALIBRATION_POSES, Matching::Family);
    assert!((direct - a.objective_end).abs() <= 1e-12 * direct.max(1.0));
    for (p, v) in params.iter().zip(&a.values) {
        let x = get(&a.mechanism, p.key).unwrap();
        assert_eq!(x, v.2);
        assert!(x >= p.lo * (1.0 - 1e-12) && x <= p.hi * (1.0 + 1e-12), "{} = {x}", p.key);
    }
    assert!(design_box_reaches_table2(&a.mechanism));
}

/// `paquad calibrate --write` writes a mechanism file that loads, with the fitted values
/// marked and its first line naming the command's options.
#[test]
fn calibrate_cli_writes_a_loadable_file_naming_its_command() {
    let dir = temp("cal");
    std::fs::create_dir_all(&dir).unwrap();
    let out = dir.join("m.toml");
    let start = root().join("mechanisms/paquad-start.toml");
    let o = cmd()
        .args(["calibrate", "--mechanism", start.to_str().unwrap(), "--h-joint", "locked", "--column-top", "fixed"])
        .args(["--match", "order", "--evaluations", "20", "--restarts", "0", "--write"])
        .arg(&out)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let json: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(json["matching"], "order");
    assert_eq!(json["h_joint"], "locked");
    let text = std::fs::read_to_string(&out).unwrap();
    let first = text.lines().next().unwrap();
    assert!(first.contains("--h-joint locked --column-top fixed --match order"), "{first}");
    assert!(text.lines().any(|l| l.starts_with("h_joint = \"locked\"")));
    assert!(text.lines().any(|l| l.starts_with("column_top = \"fixed\"")));
    assert!(text.lines().any(|l| l.starts_with("s_joint = ") && l.contains("# calibrated")));
    let m = Mechanism::from_file(&out).unwrap();
    assert_eq!(m.options.h_joint, HJointMode::Locked);
    let _ = std::fs::remove_dir_all(&dir);
}
