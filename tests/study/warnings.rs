//! Warnings instead of silent nonsense (issue #12, 4), each through the real binary: f_allow far
//! from the response (warned, which way, and no ranking exported), the moment method against
//! Monte Carlo, a training set smaller than its order's terms (refused before any evaluation by
//! `plan` and `run`), the Table 4 RMSE threshold applied to the normalized RMSE, and `--resume`
//! accepting a comment-only edit but not a change of design or model. Also the unit-free
//! rankings and the Sobol' table of a run (issue #12, 2 and 3).

use std::path::{Path, PathBuf};
use std::process::Output;

use crate::common::{csv, file_hashes, num, ok, paquad, root};

fn fresh(tag: &str) -> PathBuf {
    crate::common::fresh(&format!("warnings-{tag}"))
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).to_string()
}

/// A variant of a shipped study, written into a fresh directory.
fn variant(tag: &str, study: &str, edits: &[(&str, &str)]) -> (PathBuf, PathBuf) {
    let dir = fresh(tag);
    std::fs::create_dir_all(&dir).unwrap();
    let mut text = std::fs::read_to_string(root().join(study)).unwrap();
    for (a, b) in edits {
        assert!(text.contains(a), "{study} has no {a:?}");
        text = text.replace(a, b);
    }
    let file = dir.join(format!("{tag}.toml"));
    std::fs::write(&file, text).unwrap();
    (file, dir.join("out"))
}

fn run(study: &Path, out: &Path, extra: &[&str]) -> Output {
    let mut args = vec!["run", study.to_str().unwrap(), "--out", out.to_str().unwrap()];
    args.extend_from_slice(extra);
    paquad(&args)
}

fn analysis(out: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(out.join("analysis.json")).unwrap()).unwrap()
}

#[test]
fn allowable_far_from_the_response_is_warned_and_exports_nothing() {
    // y of studies/analytic/quadratic.toml spans a few units around 6: f_allow = 1e4 is far
    // above it (R_p = 0), -1e4 far below (R_p = 1).
    for (tag, allowable, way) in [("above", "10000.0", "above"), ("below", "-10000.0", "below")] {
        let (study, out) = variant(
            &format!("far-{tag}"),
            "studies/analytic/quadratic.toml",
            &[("allowable = 0.0", &format!("allowable = {allowable}"))],
        );
        let o = run(&study, &out, &["--force"]);
        ok(&o);
        let err = stderr(&o);
        assert!(err.contains("warning: f_allow =") && err.contains(&format!("is far {way} y")), "{err}");
        let a = analysis(&out);
        assert_eq!(a["warnings"][0]["kind"], "allowable_far", "{}", a["warnings"]);
        assert_eq!(a["sensitivity"]["exported"].as_array().unwrap().len(), 0);
        let report = std::fs::read_to_string(out.join("report.md")).unwrap();
        assert!(report.contains("## Warnings") && report.contains(&format!("far {way} y")), "{report}");
        let (_, dv) = csv(&out.join("design_variables.csv"));
        assert!(dv.iter().all(|r| r["exported"] == "false"), "{dv:?}");
        // export refuses, naming the cause, whatever the selection asked.
        for extra in [&[][..], &["--top", "2"][..]] {
            let mut args = vec!["export", out.to_str().unwrap()];
            args.extend_from_slice(extra);
            let e = paquad(&args);
            assert_eq!(e.status.code(), Some(2), "{}", stderr(&e));
            assert!(stderr(&e).contains("no design variables to export") && stderr(&e).contains(way), "{}", stderr(&e));
            assert!(e.stdout.is_empty());
        }
        // analyze prints the warning too.
        let o = paquad(&["analyze", out.to_str().unwrap()]);
        ok(&o);
        assert!(stderr(&o).contains(&format!("is far {way} y")), "{}", stderr(&o));
    }
    // The shipped study (f_allow = 0 near the response) warns of nothing and exports.
    let out = fresh("far-none");
    let o = run(&root().join("studies/analytic/quadratic.toml"), &out, &["--force"]);
    ok(&o);
    assert!(!stderr(&o).contains("is far"), "{}", stderr(&o));
    assert!(analysis(&out)["warnings"].as_array().unwrap().iter().all(|w| w["kind"] != "allowable_far"));
    ok(&paquad(&["export", out.to_str().unwrap()]));
}

#[test]
fn moment_method_against_monte_carlo() {
    // y = x^2, x ~ U(-1, 1), fitted exactly at order 2; g = y - 0.1: P(g > 0) = 1 - sqrt(0.1) =
    // 0.6838, while the exact moments (mean 1/3, variance 4/45) give Phi(0.7826) = 0.7831.
    let dir = fresh("mc");
    std::fs::create_dir_all(&dir).unwrap();
    let study = dir.join("mc.toml");
    std::fs::write(
        &study,
        "[study]\nname = \"mc\"\nseed = 4\n[model]\nkind = \"expression\"\nresponses = { y = \"x^2\" }\n\
         [parameters.overrides.x]\nlower = -1.0\nupper = 1.0\n[surrogate]\norders = [2]\n\
         [reliability]\nresponse = \"y\"\nallowable = 0.1\nmonte_carlo = 20000\n",
    )
    .unwrap();
    let out = dir.join("out");
    let o = run(&study, &out, &[]);
    ok(&o);
    assert!(stderr(&o).contains("warning: R_p of y by the exact moments, 0.78"), "{}", stderr(&o));
    let w = &analysis(&out)["warnings"][0];
    assert_eq!(w["kind"], "monte_carlo_disagrees");
    assert!((w["rp_mc"].as_f64().unwrap() - (1.0 - 0.1f64.sqrt())).abs() < 0.01, "{w}");
    let report = std::fs::read_to_string(out.join("report.md")).unwrap();
    assert!(report.contains("## Warnings") && report.contains("trust the Monte Carlo value"), "{report}");
    // A linear limit state of normal inputs is normal: moments and Monte Carlo agree, no warning.
    let out = fresh("mc-oracle");
    let o = run(&root().join("studies/analytic/oracle.toml"), &out, &[]);
    ok(&o);
    assert!(!stderr(&o).contains("paquad: warning"), "{}", stderr(&o));
}

#[test]
fn a_training_set_smaller_than_its_terms_is_refused_before_any_evaluation() {
    // quadratic.toml: 3 parameters; order 2 has 10 terms, order 3 has 13.
    for (tag, edit, key, order) in [
        ("size", ("[design]\n", "[design]\ntrain_size = [8, 9, 30]\n"), "[design] train_size", "order 2 of"),
        ("factor", ("[design]\n", "[design]\ntrain_factor = 0.5\n"), "[design] train_factor", "order 1 of"),
    ] {
        let (study, out) = variant(&format!("terms-{tag}"), "studies/analytic/quadratic.toml", &[edit]);
        for cmd in ["plan", "run"] {
            let mut args = vec![cmd, study.to_str().unwrap()];
            if cmd == "run" {
                args.extend(["--out", out.to_str().unwrap()]);
            }
            let o = paquad(&args);
            assert_eq!(o.status.code(), Some(2), "{cmd} {tag}: {}", stderr(&o));
            let err = stderr(&o);
            assert!(err.contains(key) && err.contains("[surrogate] orders") && err.contains(order), "{err}");
            assert!(err.contains(if tag == "size" { "10 terms" } else { "4 terms" }), "{err}");
            assert!(!out.exists(), "{cmd} wrote {}", out.display());
        }
    }
}

#[test]
fn the_rmse_threshold_is_applied_to_the_normalized_rmse() {
    // The borehole flow (m^3/yr, spread about 45) is fitted to RS > 0.99 at order 3, with an RMSE of
    // several m^3/yr: the conventional RMSE alone would fail Table 4's 0.2, the normalized passes.
    let out = fresh("nrmse");
    let o = run(&root().join("studies/analytic/borehole.toml"), &out, &[]);
    ok(&o);
    let (head, rows) = csv(&out.join("accuracy.csv"));
    assert!(head.iter().any(|h| h == "NRMSE") && head.iter().any(|h| h == "RMSE"), "{head:?}");
    let o3 = rows.iter().find(|r| r["order"] == "3").unwrap();
    let (rs, rmse, nrmse) = (num(o3, "RS"), num(o3, "RMSE"), num(o3, "NRMSE"));
    assert!(rs > 0.99 && rmse > 0.2, "{o3:?}");
    assert!((nrmse * nrmse - (1.0 - rs)).abs() < 1e-9, "NRMSE^2 = 1 - RS: {o3:?}");
    assert_eq!(o3["NRMSE_flag"], "ok");
    let (chead, _) = csv(&out.join("compare.csv"));
    assert!(chead.iter().any(|h| h == "NRMSE"), "{chead:?}");
    // Unit-free rankings and the Sobol' indices of the same run (issue #12, 2 and 3).
    let (shead, sens) = csv(&out.join("sensitivity.csv"));
    for c in ["mean_scaled_sd", "variance_scaled_sd", "global_scaled_sd", "kappa_scaled_sd", "mean_scaled_mean"] {
        assert!(shead.iter().any(|h| h == c), "{c}: {shead:?}");
    }
    let shown = |col: &str| sens.iter().filter(|r| format!("{:.4}", num(r, col)) != "0.0000").count();
    assert!(shown("mean_scaled_sd") >= 5, "{sens:?}");
    assert!(shown("mean_scaled_sd") > shown("epsilon_mean"), "{sens:?}");
    let (_, dv) = csv(&out.join("design_variables.csv"));
    assert_eq!(dv[0]["ranking"], "mean_scaled_sd");
    assert_eq!(dv[0]["parameter"], "rw");
    let (sobh, sob) = csv(&out.join("sobol.csv"));
    assert_eq!(sobh, ["response", "order", "parameter", "first_order", "total", "variance"]);
    assert_eq!(sob.len(), 3 * 8);
    let rw3 = sob.iter().find(|r| r["order"] == "3" && r["parameter"] == "rw").unwrap();
    assert!(num(rw3, "first_order") > 0.5 && num(rw3, "total") >= num(rw3, "first_order"), "{rw3:?}");
    let report = std::fs::read_to_string(out.join("report.md")).unwrap();
    assert!(report.contains("### Rankings side by side") && report.contains("## Sobol' indices"), "{report}");
}

#[test]
fn resume_accepts_a_comment_but_not_a_change_of_design_or_model() {
    let base = std::fs::read_to_string(root().join("studies/analytic/quadratic.toml")).unwrap();
    let dir = fresh("resume");
    std::fs::create_dir_all(&dir).unwrap();
    let study = dir.join("q.toml");
    std::fs::write(&study, &base).unwrap();
    let out = dir.join("out");
    ok(&run(&study, &out, &["--quiet"]));
    let tables = |d: &Path| {
        let mut h = file_hashes(d);
        h.retain(|k, _| k.ends_with(".csv"));
        h
    };
    let before = tables(&out);
    // Comments, blank lines and a reordered table: the same study.
    let commented =
        format!("# a comment added after the run\n\n{}", base.replace("[design]\n", "[design]   # the sampler\n"));
    std::fs::write(&study, &commented).unwrap();
    let o = run(&study, &out, &["--resume", "--quiet"]);
    ok(&o);
    assert_eq!(tables(&out), before, "a comment changed the results");
    assert_eq!(std::fs::read_to_string(out.join("study.toml")).unwrap(), commented);
    // analyze finds the manifest consistent with the new study.toml.
    ok(&paquad(&["analyze", out.to_str().unwrap(), "--quiet"]));
    // A change of the design (its size) or of the model (a formula) is refused, the directory untouched.
    let snap = file_hashes(&out);
    for (what, from, to) in [
        ("design", "iterations = 200", "iterations = 201"),
        ("model", "4 - a + 2*c", "4 - a + 3*c"),
        ("seed", "seed = 7", "seed = 8"),
    ] {
        assert!(commented.contains(from), "{what}");
        std::fs::write(&study, commented.replace(from, to)).unwrap();
        let o = run(&study, &out, &["--resume"]);
        assert_eq!(o.status.code(), Some(2), "{what}: {}", stderr(&o));
        assert_eq!(file_hashes(&out), snap, "{what} changed the directory");
    }
}

#[test]
fn shards_of_comment_edited_copies_of_one_study_combine() {
    let base = std::fs::read_to_string(root().join("studies/analytic/quadratic.toml")).unwrap();
    let dir = fresh("shards");
    std::fs::create_dir_all(&dir).unwrap();
    let (a, b, c) = (dir.join("a.toml"), dir.join("b.toml"), dir.join("c.toml"));
    std::fs::write(&a, &base).unwrap();
    std::fs::write(&b, format!("# the same study, commented\n{base}")).unwrap();
    std::fs::write(&c, base.replace("iterations = 200", "iterations = 201")).unwrap();
    let out = dir.join("out");
    ok(&run(&a, &out, &["--shard", "0/2", "--quiet"]));
    // Another design is refused as the second part; the commented copy is accepted.
    let o = run(&c, &out, &["--shard", "1/2", "--quiet"]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    ok(&run(&b, &out, &["--shard", "1/2", "--quiet"]));
    ok(&paquad(&["analyze", out.to_str().unwrap(), "--quiet"]));
    // The same tables as an unsharded run of the study.
    let whole = dir.join("whole");
    ok(&run(&a, &whole, &["--quiet"]));
    let tables = |d: &Path| {
        let mut h = file_hashes(d);
        h.retain(|k, _| k.ends_with(".csv"));
        h
    };
    assert_eq!(tables(&out), tables(&whole));
}
