//! Failed samples of a PaQuad study (`studies/faults/unreachable.toml`): bar lengths l_b in
//! [0.17, 0.24] m for which pose [1.516, 0, 0, 0] puts an actuator past the end of its stroke.
//! The run must go on, record each failure with its status and message, exclude it from the
//! fits (checked by refitting the linear surface by least squares on the successful points only),
//! count it in the manifest and the report, and the fits must say how many points they used.

use paquad::mechanism::file::Mechanism;

use crate::common::{analysis_outputs, cmd, csv, fresh, num};

/// Solve the least-squares problem min |A c - y| by the normal equations (4 unknowns).
fn least_squares(a: &[[f64; 4]], y: &[f64]) -> [f64; 4] {
    let mut m = [[0.0; 5]; 4];
    for (row, &yi) in a.iter().zip(y) {
        for i in 0..4 {
            for j in 0..4 {
                m[i][j] += row[i] * row[j];
            }
            m[i][4] += row[i] * yi;
        }
    }
    for c in 0..4 {
        let p = (c..4).max_by(|&i, &j| m[i][c].abs().total_cmp(&m[j][c].abs())).unwrap();
        m.swap(c, p);
        for r in 0..4 {
            if r != c {
                let f = m[r][c] / m[c][c];
                for k in c..5 {
                    m[r][k] -= f * m[c][k];
                }
            }
        }
    }
    [m[0][4] / m[0][0], m[1][4] / m[1][1], m[2][4] / m[2][2], m[3][4] / m[3][3]]
}

#[test]
fn unreachable_poses_fail_samples_that_are_recorded_excluded_and_counted() {
    let out = fresh("fault-failed");
    let o = cmd()
        .args(["run", "studies/faults/unreachable.toml", "--out", out.to_str().unwrap(), "--quiet"])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let (_, samples) = csv(&out.join("samples.csv"));
    assert_eq!(samples.len(), 12 + 8 + 40 + 20);

    // Each sample failed exactly when the inverse kinematics of its design rejects the pose
    // (an independent check at the kinematics level, without the FE model).
    let pose = paquad::kinematics::Pose::new(1.516, 0.0, 0.0, 0.0);
    let mut n_failed = 0;
    for r in &samples {
        let mech = Mechanism::default()
            .with_design(&[("l_b", num(r, "l_b")), ("h_ip2", num(r, "h_ip2")), ("b_b", num(r, "b_b"))])
            .unwrap();
        let reachable = mech.kinematics().solve(pose).is_ok();
        assert_eq!(r["status"] == "ok", reachable, "{r:?}");
        if r["status"] == "failed" {
            n_failed += 1;
            assert!(r["error"].contains("outside the stroke"), "{r:?}");
            assert!(r["f1"].is_empty() && r["f2"].is_empty(), "a failed sample has no responses: {r:?}");
        } else {
            assert!(num(r, "f1") > 0.0 && num(r, "f2") >= num(r, "f1"));
        }
    }
    // Not a trivial split: between a quarter and three quarters of the samples fail.
    assert!(n_failed * 4 > samples.len() && n_failed * 4 < 3 * samples.len(), "{n_failed} failed");

    // Manifest: total, per set, and each failure with its message.
    let m: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("manifest.json")).unwrap()).unwrap();
    assert_eq!(m["n_failed"].as_u64().unwrap() as usize, n_failed);
    assert_eq!(m["n_ok"].as_u64().unwrap() as usize, samples.len() - n_failed);
    let listed = m["failed_samples"].as_array().unwrap();
    assert_eq!(listed.len(), n_failed);
    for f in listed {
        let i = f["index"].as_u64().unwrap() as usize;
        assert_eq!(samples[i]["status"], "failed");
        assert_eq!(f["error"].as_str().unwrap(), samples[i]["error"]);
    }
    let sets = m["sets"].as_array().unwrap();
    let count =
        |set: &str, status: &str| samples.iter().filter(|r| r["set"] == set && r["status"] == status).count() as u64;
    for s in sets {
        let name = s["name"].as_str().unwrap();
        assert_eq!(s["ok"].as_u64().unwrap(), count(name, "ok"), "{name}");
        assert_eq!(s["failed"].as_u64().unwrap(), count(name, "failed"), "{name}");
    }

    // The fits say how many points they used: the successful ones of their sets.
    let (_, acc) = csv(&out.join("accuracy.csv"));
    assert_eq!(acc.len(), 4);
    for r in &acc {
        let o = &r["order"];
        assert_eq!(num(r, "n_train") as u64, count(&format!("train_{o}"), "ok"), "{r:?}");
        assert_eq!(num(r, "failed_train") as u64, count(&format!("train_{o}"), "failed"), "{r:?}");
        assert_eq!(num(r, "n_validation") as u64, count(&format!("val_{o}"), "ok"), "{r:?}");
        assert_eq!(num(r, "failed_validation") as u64, count(&format!("val_{o}"), "failed"), "{r:?}");
        assert_eq!(r["skipped"], "");
        assert!(num(r, "RMSE").is_finite());
    }

    // The order-1 surface of f1 is the least-squares fit on the successful training points only
    // (coded variables: l_b on [0.17, 0.24], h_ip2 and b_b on nominal +- 10 %).
    let nominal = Mechanism::default().design;
    let code = |x: f64, lo: f64, hi: f64| (2.0 * x - lo - hi) / (hi - lo);
    let (mut a, mut y) = (Vec::new(), Vec::new());
    for r in samples.iter().filter(|r| r["set"] == "train_1" && r["status"] == "ok") {
        a.push([
            1.0,
            code(num(r, "l_b"), 0.17, 0.24),
            code(num(r, "h_ip2"), 0.9 * nominal.h_ip2, 1.1 * nominal.h_ip2),
            code(num(r, "b_b"), 0.9 * nominal.b_b, 1.1 * nominal.b_b),
        ]);
        y.push(num(r, "f1"));
    }
    let want = least_squares(&a, &y);
    let (_, coef) = csv(&out.join("coefficients.csv"));
    let got: Vec<f64> = ["1", "l_b", "h_ip2", "b_b"]
        .iter()
        .map(|t| {
            num(
                coef.iter().find(|r| r["response"] == "f1" && r["order"] == "1" && r["term"] == *t).unwrap(),
                "coefficient",
            )
        })
        .collect();
    for (g, w) in got.iter().zip(want) {
        assert!((g - w).abs() <= 1e-7 * w.abs().max(1.0), "coefficients {got:?} vs least squares {want:?}");
    }

    // The report counts them, overall and per set.
    let report = std::fs::read_to_string(out.join("report.md")).unwrap();
    assert!(
        report.contains(&format!("{} design points ({n_failed} failed, excluded from the fits)", samples.len())),
        "{report}"
    );
    for s in sets {
        let row = format!("| {} | {} | {} | {} |", s["name"].as_str().unwrap(), s["size"], s["ok"], s["failed"]);
        assert!(report.contains(&row), "report lacks {row}");
    }

    // With every array in scratch files (`--spill-above 0`), the fits skip the same failed
    // points: the same outputs, bit for bit.
    let spilled = fresh("fault-failed-spilled");
    let o = cmd()
        .args(["run", "studies/faults/unreachable.toml", "--out", spilled.to_str().unwrap(), "--quiet"])
        .args(["--spill-above", "0"])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(analysis_outputs(&out), analysis_outputs(&spilled));
    let _ = std::fs::remove_dir_all(&out);
    let _ = std::fs::remove_dir_all(&spilled);
}
