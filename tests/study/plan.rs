//! `paquad run STUDY --dry-run` and `paquad plan STUDY`: everything validated, the plan printed,
//! nothing written; and the terminal summary after a run (`--quiet` keeps it silent).

use std::path::PathBuf;
use std::process::Output;

use crate::common::{paquad, root};

fn tmp(name: &str) -> PathBuf {
    crate::common::fresh(&format!("study-plan-{name}"))
}

fn text(o: &Output) -> (String, String) {
    (String::from_utf8_lossy(&o.stdout).to_string(), String::from_utf8_lossy(&o.stderr).to_string())
}

#[test]
fn dry_run_prints_the_plan_and_writes_nothing() {
    let out = tmp("dry").join("results");
    let o = paquad(&["run", "studies/analytic/quadratic.toml", "--out", out.to_str().unwrap(), "--dry-run"]);
    let (stdout, stderr) = text(&o);
    assert!(o.status.success(), "{stderr}");
    for want in [
        "study quadratic",
        "seed 7",
        "model: kind expression",
        "response y: 1.5 + 2*a",
        "parameters (3):",
        "a  nominal 0.5, uniform [-1, 2]",
        "c  nominal 3, uniform [2.4, 3.6]",
        "sampler Maximin (200 iterations)",
        "order 1: 4 terms, 8 training + 4 validation points",
        "order 2: 10 terms, 20 training + 10 validation points",
        "order 3: 13 terms",
        "sets in design order: train_1 (8), val_1 (4), train_2 (20)",
        "reliability: g = y - 0",
        "estimated evaluation time:",
        "from 5 timed evaluations",
        "does not exist yet",
        "nothing written",
    ] {
        assert!(stdout.contains(want), "missing {want:?} in:\n{stdout}");
    }
    assert!(!out.exists(), "{} was created", out.display());
    assert!(!out.parent().unwrap().exists());
}

#[test]
fn plan_command_names_the_mechanism_file_and_rejects_bad_studies() {
    let out = tmp("plan");
    let o = paquad(&[
        "plan",
        "studies/faithful.toml",
        "--out",
        out.to_str().unwrap(),
        "--evaluations",
        "1",
        "--threads",
        "2",
    ]);
    let (stdout, stderr) = text(&o);
    assert!(o.status.success(), "{stderr}");
    assert!(stdout.contains("model: kind paquad"), "{stdout}");
    assert!(stdout.contains("paquad-faithful.toml (sha256 "), "{stdout}");
    assert!(stdout.contains("h_ip2  nominal"), "{stdout}");
    assert!(stdout.contains("from 1 timed evaluations"), "{stdout}");
    assert!(stdout.contains("on 2 threads"), "{stdout}");
    assert!(!out.exists());
    // A bad study: exit 2, nothing printed on stdout.
    let bad = root().join("tests/data/bad/study/paquad_mechanism_missing.toml");
    let o = paquad(&["run", bad.to_str().unwrap(), "--dry-run", "--out", out.to_str().unwrap()]);
    let (stdout, stderr) = text(&o);
    assert_eq!(o.status.code(), Some(2), "{stderr}");
    assert!(stderr.contains("[model] mechanism"), "{stderr}");
    assert!(stdout.is_empty());
    assert!(!out.exists());
}

#[test]
fn run_prints_a_summary_unless_quiet() {
    let out = tmp("summary");
    let o = paquad(&["run", "studies/analytic/quadratic.toml", "--out", out.to_str().unwrap(), "--threads", "2"]);
    let (_, stderr) = text(&o);
    assert!(o.status.success(), "{stderr}");
    for want in [
        "summary of study quadratic:",
        "y: order 3 selected (13 terms, 26 training, 13 validation points): RS 1.00000",
        "z: order",
        "reliability of g = y - 0 (order 3, exact moments): beta ",
        "beta ",
        "R_p ",
        "top design variables (by global index): ",
        &format!("report: {}", out.join("report.html").display()),
    ] {
        assert!(stderr.contains(want), "missing {want:?} in:\n{stderr}");
    }
    let quiet = tmp("summary-quiet");
    let o = paquad(&["run", "studies/analytic/quadratic.toml", "--out", quiet.to_str().unwrap(), "--quiet"]);
    assert!(o.status.success());
    assert!(o.stderr.is_empty() && o.stdout.is_empty(), "{:?}", text(&o));
    let _ = std::fs::remove_dir_all(&out);
    let _ = std::fs::remove_dir_all(&quiet);
}
