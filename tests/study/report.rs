//! What report.md and `compare` set beside the paper: the paper's columns appear only for the
//! paper's study (its pose, parameters and design), with the paper's own point counts; `run
//! --force` rewrites compare.csv as `paquad compare` makes it; `compare DIR DIR` sets the
//! directories side by side.

use std::path::{Path, PathBuf};
use std::process::Output;

use paquad::study::config::StudyConfig;
use paquad::study::report::reference_for;

use crate::common::{ok, root};

fn fresh(tag: &str) -> PathBuf {
    crate::common::fresh(&format!("report-{tag}"))
}

/// Run paquad, which must succeed.
fn paquad(args: &[&str]) -> Output {
    let o = crate::common::paquad(args);
    ok(&o);
    o
}

fn run(study: &str, out: &Path) {
    paquad(&["run", study, "--out", out.to_str().unwrap(), "--force", "--quiet"]);
}

#[test]
fn the_paper_is_the_reference_of_the_paper_study_only() {
    let load = |rel: &str| StudyConfig::load(&root().join(rel)).unwrap();
    let paper = load("studies/paper.toml");
    let r = reference_for(&paper).expect("the paper's study has the paper's tables");
    assert_eq!(r.response, "f1");
    // The paper's own point counts (2p training, p validation for p terms).
    assert_eq!(r.points, [(42, 21), (462, 231), (502, 251), (542, 271)]);
    // Another pose, fewer parameters, another design, another model: no reference.
    for (what, text) in [
        (
            "pose",
            std::fs::read_to_string(root().join("studies/paper.toml"))
                .unwrap()
                .replace("poses = [[1.0, 0.0, 0.0, 0.0]]", "poses = [[0.85, 0.0, 0.0, 0.0]]"),
        ),
        (
            "design",
            std::fs::read_to_string(root().join("studies/paper.toml"))
                .unwrap()
                .replace("train_factor = 2.0", "train_factor = 3.0"),
        ),
        (
            "range",
            std::fs::read_to_string(root().join("studies/paper.toml"))
                .unwrap()
                .replace("relative_range = 0.1", "relative_range = 0.05"),
        ),
    ] {
        assert_ne!(text, std::fs::read_to_string(root().join("studies/paper.toml")).unwrap(), "{what}: no change");
        let c = StudyConfig::parse(Path::new("variant.toml"), &text).unwrap();
        assert!(reference_for(&c).is_none(), "{what}: the paper's tables are not this study's");
    }
    assert!(reference_for(&load("studies/smoke.toml")).is_none(), "four parameters are not the paper's study");
    assert!(reference_for(&load("studies/analytic/quadratic.toml")).is_none(), "an expression study");
}

#[test]
fn reports_of_other_studies_have_no_paper_columns() {
    let dir = fresh("quadratic");
    run("studies/analytic/quadratic.toml", &dir);
    let report = std::fs::read_to_string(dir.join("report.md")).unwrap();
    assert!(!report.contains("Paper:") && !report.contains(" paper |"), "{report}");
    // The committed paper study's report has them, with the paper's counts.
    let paper = std::fs::read_to_string(root().join("results/paper/report.md")).unwrap();
    assert!(paper.contains("Paper: first natural frequency at pose I."));
    assert!(paper.contains("| 42 / 21 | 42 / 21 |"), "{paper}");
}

#[test]
fn run_force_rewrites_compare_csv_and_compare_sets_directories_side_by_side() {
    let a = fresh("cmp-a");
    let b = fresh("cmp-b");
    run("studies/analytic/quadratic.toml", &a);
    // The same study with another seed: the same responses, other samples.
    let other = fresh("cmp-seed.toml");
    let text = std::fs::read_to_string(root().join("studies/analytic/quadratic.toml")).unwrap();
    let seed_line = text.lines().find(|l| l.starts_with("seed =")).unwrap().to_string();
    std::fs::write(&other, text.replace(&seed_line, "seed = 987654321")).unwrap();
    run(other.to_str().unwrap(), &b);
    let by_run = std::fs::read_to_string(a.join("compare.csv")).unwrap();
    paquad(&["compare", a.to_str().unwrap(), "--quiet"]);
    assert_eq!(std::fs::read_to_string(a.join("compare.csv")).unwrap(), by_run, "run and compare disagree");
    run("studies/analytic/quadratic.toml", &a);
    assert_eq!(std::fs::read_to_string(a.join("compare.csv")).unwrap(), by_run, "--force lost compare.csv");
    let csv = fresh("cmp.csv");
    let o = paquad(&["compare", a.to_str().unwrap(), b.to_str().unwrap(), "--csv", csv.to_str().unwrap()]);
    let text = String::from_utf8_lossy(&o.stdout);
    // One header line holds the orders of both directories.
    assert!(text.lines().any(|l| l.contains("[1] o1") && l.contains("[2] o1")), "not side by side:\n{text}");
    assert!(text.contains(&format!("[1] {}", a.display())) && text.contains(&format!("[2] {}", b.display())));
}

#[test]
fn analyze_with_another_study_file_says_so_in_the_directory() {
    let dir = fresh("settings");
    run("studies/analytic/quadratic.toml", &dir);
    let text = std::fs::read_to_string(root().join("studies/analytic/quadratic.toml")).unwrap();
    let over = fresh("settings-over.toml");
    let changed = text.replace("orders = [1, 2, 3]", "orders = [1, 2]");
    assert_ne!(changed, text);
    std::fs::write(&over, &changed).unwrap();
    paquad(&["analyze", dir.to_str().unwrap(), "--study", over.to_str().unwrap(), "--quiet"]);
    // study.toml stays the file the samples were run with; the settings used are beside it.
    assert_eq!(std::fs::read_to_string(dir.join("study.toml")).unwrap(), text);
    assert_eq!(std::fs::read_to_string(dir.join("analysis-settings.toml")).unwrap(), changed);
    let report = std::fs::read_to_string(dir.join("report.md")).unwrap();
    assert!(report.contains("Analysis settings") && report.contains(&over.display().to_string()), "{report}");
    let acc = std::fs::read_to_string(dir.join("accuracy.csv")).unwrap();
    assert!(!acc.lines().any(|l| l.starts_with("y,3,")), "order 3 still analyzed:\n{acc}");
    // A plain analyze goes back to study.toml's settings and removes the copy.
    paquad(&["analyze", dir.to_str().unwrap(), "--quiet"]);
    assert!(!dir.join("analysis-settings.toml").exists());
    assert!(!std::fs::read_to_string(dir.join("report.md")).unwrap().contains("Analysis settings"));
}

#[test]
fn analyze_out_writes_the_analysis_elsewhere_and_leaves_the_directory_as_it_was() {
    let dir = fresh("out-src");
    run("studies/analytic/quadratic.toml", &dir);
    let before = crate::common::snapshot(&dir);
    let text = std::fs::read_to_string(root().join("studies/analytic/quadratic.toml")).unwrap();
    let over = fresh("out-over.toml");
    std::fs::write(&over, text.replace("orders = [1, 2, 3]", "orders = [1, 2]")).unwrap();
    let out = fresh("out-dst");
    paquad(&[
        "analyze",
        dir.to_str().unwrap(),
        "--study",
        over.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--quiet",
    ]);
    // DIR: every file as it was (the lock file, empty, is not an output).
    let lock = |m: std::collections::BTreeMap<String, String>| {
        m.into_iter().filter(|(k, _)| k != ".paquad.lock").collect::<std::collections::BTreeMap<_, _>>()
    };
    assert_eq!(lock(crate::common::snapshot(&dir)), lock(before), "analyze --out changed DIR");
    // OUT: the analysis with the other settings, the study file the samples were run with.
    for f in ["report.md", "report.html", "analysis.json", "accuracy.csv", "manifest.json", "analysis-settings.toml"] {
        assert!(out.join(f).is_file(), "no {f} in OUT");
    }
    assert!(!out.join("records").exists(), "records belong to DIR");
    assert_eq!(std::fs::read_to_string(out.join("study.toml")).unwrap(), text);
    let acc = std::fs::read_to_string(out.join("accuracy.csv")).unwrap();
    assert!(acc.lines().any(|l| l.starts_with("y,2,")) && !acc.lines().any(|l| l.starts_with("y,3,")), "{acc}");
    assert!(std::fs::read_to_string(dir.join("accuracy.csv")).unwrap().lines().any(|l| l.starts_with("y,3,")));
    // Without --study the same analysis as DIR's own, table for table.
    let again = fresh("out-again");
    paquad(&["analyze", dir.to_str().unwrap(), "--out", again.to_str().unwrap(), "--quiet"]);
    for f in ["accuracy.csv", "coefficients.csv", "sensitivity.csv", "report.md", "plots/accuracy_y.svg"] {
        assert_eq!(std::fs::read(again.join(f)).unwrap(), std::fs::read(dir.join(f)).unwrap(), "{f}");
    }
    // A results directory with records of its own is refused as OUT (exit 2), untouched.
    let other = fresh("out-other");
    run("studies/analytic/quadratic.toml", &other);
    let snap = crate::common::snapshot(&other);
    let o = crate::common::paquad(&["analyze", dir.to_str().unwrap(), "--out", other.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(lock(crate::common::snapshot(&other)), lock(snap));
}

#[test]
fn analyze_out_combines_shards_without_writing_into_their_directory() {
    let dir = fresh("out-shards");
    for k in ["0/2", "1/2"] {
        paquad(&["run", "studies/analytic/quadratic.toml", "--out", dir.to_str().unwrap(), "--shard", k, "--quiet"]);
    }
    let before = crate::common::snapshot(&dir);
    let out = fresh("out-shards-dst");
    paquad(&["analyze", dir.to_str().unwrap(), "--out", out.to_str().unwrap(), "--quiet"]);
    let lock = |m: std::collections::BTreeMap<String, String>| {
        m.into_iter().filter(|(k, _)| k != ".paquad.lock").collect::<std::collections::BTreeMap<_, _>>()
    };
    assert_eq!(lock(crate::common::snapshot(&dir)), lock(before), "analyze --out wrote into the shards' directory");
    assert!(!dir.join("study.toml").exists() && !dir.join("report.md").exists());
    // The same tables as a single run of the study.
    let single = fresh("out-shards-single");
    run("studies/analytic/quadratic.toml", &single);
    for f in ["accuracy.csv", "coefficients.csv", "sensitivity.csv", "report.md", "study.toml"] {
        assert_eq!(std::fs::read(out.join(f)).unwrap(), std::fs::read(single.join(f)).unwrap(), "{f}");
    }
    assert!(out.join("report.html").is_file());
}
