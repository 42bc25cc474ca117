//! Determinism of every output file: for a PaQuad study with failed samples
//! (`studies/faults/unreachable.toml`) and an expression study with failures
//! (`studies/analytic/failing.toml`), every file of the results directory except the manifest
//! (timings, thread count) and the records (completion order) is bit-identical for
//! `--threads 1`, `--threads 2` and a second `--threads 2` run. The check walks the whole
//! directory, so a new table or plot is covered without being listed here.

use crate::common::{analysis_outputs as outputs, cmd, fresh};

fn check(study: &str, must_have: &[&str]) {
    let tmp = fresh(&format!("fault-det-{}", study.replace('/', "_")));
    let mut runs = Vec::new();
    for (i, threads) in ["1", "2", "2"].iter().enumerate() {
        let out = tmp.join(format!("run{i}"));
        let o = cmd()
            .args(["run", study, "--out", out.to_str().unwrap(), "--quiet", "--threads", threads])
            .output()
            .unwrap();
        assert!(o.status.success(), "{study}: {}", String::from_utf8_lossy(&o.stderr));
        runs.push(outputs(&out));
    }
    for f in must_have {
        assert!(runs[0].contains_key(*f), "{study}: no {f} (files: {:?})", runs[0].keys().collect::<Vec<_>>());
    }
    for r in &runs[1..] {
        assert_eq!(r.keys().collect::<Vec<_>>(), runs[0].keys().collect::<Vec<_>>(), "{study}: file lists differ");
        for (k, v) in r {
            assert!(*v == runs[0][k], "{study}: {k} differs between runs / thread counts");
        }
    }
    // The records hold the same set of lines whatever the thread count (only their order differs).
    let lines = |i: usize| {
        let mut v: Vec<String> = std::fs::read_to_string(tmp.join(format!("run{i}/records/part-0-of-1.jsonl")))
            .unwrap()
            .lines()
            .map(String::from)
            .collect();
        v.sort();
        v
    };
    assert_eq!(lines(0), lines(1), "{study}: records differ");
    let _ = std::fs::remove_dir_all(&tmp);
}

#[test]
fn every_output_file_is_identical_for_any_thread_count_and_between_runs() {
    let all = [
        "samples.csv",
        "samples.parquet",
        "coefficients.csv",
        "accuracy.csv",
        "sensitivity.csv",
        "design_variables.csv",
        "analysis.json",
        "report.md",
        "report.html",
        "study.toml",
    ];
    let mut paquad: Vec<&str> = all.to_vec();
    paquad.extend([
        "plots/accuracy_f1.svg",
        "plots/accuracy_f2.svg",
        "plots/predicted_f1.svg",
        "plots/predicted_f2.svg",
        "plots/sensitivity_f1.svg",
        "plots/reliability_f1.svg",
        "plots/workspace.svg",
    ]);
    check("studies/faults/unreachable.toml", &paquad);
    // failing.toml has no [reliability] section: no sensitivity tables.
    check(
        "studies/analytic/failing.toml",
        &[
            "samples.csv",
            "samples.parquet",
            "coefficients.csv",
            "accuracy.csv",
            "report.md",
            "report.html",
            "plots/accuracy_y.svg",
        ],
    );
}
