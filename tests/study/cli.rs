//! End-to-end tests of `paquad run/analyze/compare/export` on the analytic study files of
//! `studies/analytic/` (closed-form models with known answers), run through the real binary.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::Output;

use crate::common::{cmd, csv, fresh, num, ok, paquad, root};

fn tmp(name: &str) -> PathBuf {
    fresh(&format!("cli-study-{name}"))
}

fn run_study(study: &str, out: &Path, extra: &[&str]) -> Output {
    let mut a = vec!["run", study, "--out", out.to_str().unwrap(), "--quiet"];
    a.extend_from_slice(extra);
    paquad(&a)
}

const TABLES: &[&str] = &[
    "samples.csv",
    "samples.parquet",
    "coefficients.csv",
    "accuracy.csv",
    "sensitivity.csv",
    "design_variables.csv",
    "sobol.csv",
    "analysis.json",
    "report.md",
    "plots/accuracy_y.svg",
    "plots/predicted_y.svg",
    "plots/sensitivity_y.svg",
];

fn same_tables(a: &Path, b: &Path, files: &[&str]) {
    for f in files {
        let x = std::fs::read(a.join(f)).unwrap_or_else(|e| panic!("{}: {e}", a.join(f).display()));
        let y = std::fs::read(b.join(f)).unwrap_or_else(|e| panic!("{}: {e}", b.join(f).display()));
        assert!(x == y, "{f} differs between {} and {}", a.display(), b.display());
    }
}

/// The quadratic test polynomial of studies/analytic/quadratic.toml.
fn y_true(a: f64, b: f64, c: f64) -> f64 {
    1.5 + 2.0 * a - 3.0 * b + 0.5 * c + 0.8 * a * a - 0.4 * b * b + 1.2 * a * b - 0.7 * b * c + 0.3 * a * c
}

/// Evaluate a surface from coefficients.csv rows (term names "1", "a", "a^2", "a*b") at the
/// coded point `c` (variables by name).
fn eval_terms(terms: &[(String, f64)], c: &BTreeMap<&str, f64>) -> f64 {
    terms
        .iter()
        .map(|(t, k)| {
            if t == "1" {
                return *k;
            }
            k * t
                .split('*')
                .map(|f| match f.split_once('^') {
                    Some((v, e)) => c[v].powi(e.parse().unwrap()),
                    None => c[f],
                })
                .product::<f64>()
        })
        .sum()
}

#[test]
fn quadratic_study_end_to_end_exact_recovery_and_files() {
    let out = tmp("quadratic");
    ok(&run_study("studies/analytic/quadratic.toml", &out, &["--threads", "2"]));
    for f in TABLES.iter().chain(&["manifest.json", "study.toml", "records/part-0-of-1.jsonl"]) {
        assert!(out.join(f).is_file(), "missing {f}");
    }
    let (head, acc) = csv(&out.join("accuracy.csv"));
    for c in [
        "response",
        "order",
        "n_terms",
        "n_train",
        "n_validation",
        "RS",
        "RAAE",
        "RMAE",
        "RMSE",
        "condition_number",
        "PRESS",
        "Q2",
        "selected",
    ] {
        assert!(head.iter().any(|h| h == c), "accuracy.csv lacks {c}");
    }
    // Order 2 and 3 surfaces reproduce the quadratic on the validation set; order 1 cannot.
    for r in acc.iter().filter(|r| r["response"] == "y") {
        let o = num(r, "order") as u8;
        let rmse = num(r, "RMSE");
        if o >= 2 {
            assert!(rmse < 1e-9, "order {o}: RMSE {rmse}");
            assert!((num(r, "RS") - 1.0).abs() < 1e-12);
        } else {
            assert!(rmse > 0.1, "order 1 cannot fit a quadratic: RMSE {rmse}");
        }
    }
    // 2p / p sizes: p = 4, 10, 13 for 3 variables.
    let sizes: Vec<(u8, usize, usize)> = acc
        .iter()
        .filter(|r| r["response"] == "y")
        .map(|r| (num(r, "order") as u8, num(r, "n_train") as usize, num(r, "n_validation") as usize))
        .collect();
    assert_eq!(sizes, vec![(1, 8, 4), (2, 20, 10), (3, 26, 13)]);
    // The order-2 coefficients (coded variables) give back the polynomial at decoded points.
    let (_, coef) = csv(&out.join("coefficients.csv"));
    let terms: Vec<(String, f64)> = coef
        .iter()
        .filter(|r| r["response"] == "y" && r["order"] == "2")
        .map(|r| (r["term"].clone(), num(r, "coefficient")))
        .collect();
    assert_eq!(terms.len(), 10);
    for &(ca, cb, cc) in &[(0.3, -0.7, 0.9), (-1.0, 1.0, -1.0), (0.0, 0.0, 0.0), (0.77, 0.12, -0.5)] {
        // a in [-1, 2], b in [0.5, 1.5], c in [2.4, 3.6] (3 +- 20 %).
        let (a, b, c) = (0.5 + 1.5 * ca, 1.0 + 0.5 * cb, 3.0 + 0.6 * cc);
        let m: BTreeMap<&str, f64> = [("a", ca), ("b", cb), ("c", cc)].into_iter().collect();
        let got = eval_terms(&terms, &m);
        assert!((got - y_true(a, b, c)).abs() < 1e-9, "{got} vs {}", y_true(a, b, c));
    }
    // samples.csv: one row per design point, in design order.
    let (shead, samples) = csv(&out.join("samples.csv"));
    assert_eq!(&shead[..3], &["index", "set", "a"]);
    assert_eq!(samples.len(), 8 + 4 + 20 + 10 + 26 + 13);
    for (i, r) in samples.iter().enumerate() {
        assert_eq!(num(r, "index") as usize, i);
        let y = num(r, "y");
        assert!((y - y_true(num(r, "a"), num(r, "b"), num(r, "c"))).abs() < 1e-12);
    }
    // The export settings (global ranking, min_index 0.1) are honored in design_variables.csv.
    let (_, dv) = csv(&out.join("design_variables.csv"));
    assert_eq!(dv.len(), 3);
    for r in &dv {
        assert_eq!(r["exported"] == "true", num(r, "index") >= 0.1, "{r:?}");
        assert_eq!(r["ranking"], "global");
    }
    let _ = std::fs::remove_dir_all(&out);
}

#[test]
fn oracle_reliability_numbers() {
    // g = x1 - x2, X1 ~ N(10, 1), X2 ~ N(5, 0.5) (OpenTURNS FORM oracle, FORM = FOSM = exact).
    let out = tmp("oracle");
    ok(&run_study("studies/analytic/oracle.toml", &out, &[]));
    let (_, s) = csv(&out.join("sensitivity.csv"));
    assert_eq!(s.len(), 2);
    let beta = 4.472136;
    let phi = (-0.5f64 * beta * beta).exp() / (2.0 * std::f64::consts::PI).sqrt();
    let want_kappa = [phi * 0.894427, -phi * 0.894427];
    // sigma_j = dRp/d(sigma_j^2) = phi(beta) (dbeta/dsigma_j) / (2 sigma_j).
    let want_sigma = [phi * -3.577709 / 2.0, phi * -1.788854 / (2.0 * 0.5)];
    for (j, r) in s.iter().enumerate() {
        for m in ["exact", "fosm"] {
            assert!((num(r, &format!("beta_{m}")) - beta).abs() < 1e-6);
            let k = num(r, &format!("kappa_{m}"));
            let sg = num(r, &format!("sigma_{m}"));
            assert!((k - want_kappa[j]).abs() < 1e-6 * want_kappa[j].abs(), "{m} kappa {k} vs {}", want_kappa[j]);
            assert!((sg - want_sigma[j]).abs() < 1e-6 * want_sigma[j].abs(), "{m} sigma {sg} vs {}", want_sigma[j]);
        }
        // The Monte Carlo check brackets the exact R_p.
        let rp = num(r, "Rp_exact");
        assert!(num(r, "Rp_mc_low") <= rp && rp <= num(r, "Rp_mc_high"), "{r:?}");
    }
    // Export: top 1 by the mean-only index.
    let o = paquad(&["export", out.to_str().unwrap(), "--format", "json"]);
    ok(&o);
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v.as_array().unwrap().len(), 1);
    let _ = std::fs::remove_dir_all(&out);
}

#[test]
fn tables_do_not_depend_on_threads_or_runs() {
    let a = tmp("det1");
    let b = tmp("det2");
    let c = tmp("det3");
    ok(&run_study("studies/analytic/quadratic.toml", &a, &["--threads", "1"]));
    ok(&run_study("studies/analytic/quadratic.toml", &b, &["--threads", "2"]));
    ok(&run_study("studies/analytic/quadratic.toml", &c, &["--threads", "2"]));
    same_tables(&a, &b, TABLES);
    same_tables(&b, &c, TABLES);
    // Re-analysis from the records reproduces the same files.
    ok(&paquad(&["analyze", a.to_str().unwrap(), "--quiet"]));
    same_tables(&a, &b, TABLES);
    for d in [a, b, c] {
        let _ = std::fs::remove_dir_all(d);
    }
}

#[test]
fn resume_after_torn_and_lost_records_gives_the_same_tables() {
    let full = tmp("resume-full");
    let part = tmp("resume-part");
    ok(&run_study("studies/analytic/quadratic.toml", &full, &["--threads", "2"]));
    ok(&run_study("studies/analytic/quadratic.toml", &part, &["--threads", "2"]));
    // Simulate a crash: keep the first 30 records, tear the 31st, drop the analysis files.
    let rec = part.join("records/part-0-of-1.jsonl");
    let text = std::fs::read_to_string(&rec).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    let torn = format!("{}\n{}", lines[..30].join("\n"), &lines[30][..lines[30].len() / 2]);
    std::fs::write(&rec, torn).unwrap();
    for f in ["samples.csv", "accuracy.csv", "analysis.json"] {
        std::fs::remove_file(part.join(f)).unwrap();
    }
    // A plain run refuses the non-empty directory; analyze refuses the incomplete records.
    let o = run_study("studies/analytic/quadratic.toml", &part, &[]);
    assert_eq!(o.status.code(), Some(2));
    let o = paquad(&["analyze", part.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(String::from_utf8_lossy(&o.stderr).contains("missing"));
    ok(&run_study("studies/analytic/quadratic.toml", &part, &["--resume", "--threads", "1"]));
    same_tables(&full, &part, TABLES);
    let m: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(part.join("manifest.json")).unwrap()).unwrap();
    assert_eq!(m["n_missing"], 0);
    // Resuming with another study file is refused (exit 2) and writes nothing.
    let before = std::fs::read(part.join("manifest.json")).unwrap();
    let o = run_study("studies/analytic/oracle.toml", &part, &["--resume"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("another study"));
    assert_eq!(std::fs::read(part.join("manifest.json")).unwrap(), before);
    // --force starts over.
    ok(&run_study("studies/analytic/quadratic.toml", &part, &["--force"]));
    same_tables(&full, &part, TABLES);
    for d in [full, part] {
        let _ = std::fs::remove_dir_all(d);
    }
}

#[test]
fn failed_samples_are_recorded_excluded_and_counted() {
    let out = tmp("failing");
    ok(&run_study("studies/analytic/failing.toml", &out, &[]));
    let m: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("manifest.json")).unwrap()).unwrap();
    let text = std::fs::read_to_string(out.join("samples.csv")).unwrap();
    let failed_rows = text.lines().filter(|l| l.contains(",failed,")).count();
    assert!(failed_rows > 0);
    assert_eq!(m["n_failed"].as_u64().unwrap() as usize, failed_rows);
    assert!(m["failed_samples"][0]["error"].as_str().unwrap().contains("not finite"));
    // Every failed sample has a < 0 (ln undefined) and every a < 0 failed.
    let (_, rows) = csv(&out.join("samples.csv"));
    for r in &rows {
        assert_eq!(r["status"] == "failed", num(r, "a") <= 0.0, "{r:?}");
    }
    // The fits say how many points they used.
    let (_, acc) = csv(&out.join("accuracy.csv"));
    let manifest_sets = m["sets"].as_array().unwrap();
    for r in &acc {
        let set = manifest_sets.iter().find(|s| s["name"] == format!("train_{}", r["order"])).unwrap();
        assert_eq!(num(r, "n_train") as u64, set["ok"].as_u64().unwrap());
        assert_eq!(num(r, "failed_train") as u64, set["failed"].as_u64().unwrap());
    }
    assert!(std::fs::read_to_string(out.join("report.md")).unwrap().contains("failed"));
    let _ = std::fs::remove_dir_all(&out);
}

#[test]
fn an_order_left_with_too_few_points_is_skipped() {
    // ln(a) fails for a < 0, on exactly half of the LHS strata of a in [-1, 1]: the 4 training
    // points of order 1 leave 2 usable for 3 terms, so order 1 is skipped; order 2 is fitted.
    let dir = tmp("skip");
    std::fs::create_dir_all(&dir).unwrap();
    let study = dir.join("skip.toml");
    std::fs::write(
        &study,
        "[study]\nname = \"skip\"\nseed = 3\n[model]\nkind = \"expression\"\nresponses = { y = \"ln(a) + b\" }\n\
         [parameters]\ninclude = [\"a\", \"b\"]\n[parameters.overrides.a]\nlower = -1.0\nupper = 1.0\n\
         [parameters.overrides.b]\nlower = 0.0\nupper = 1.0\n[surrogate]\norders = [1, 2]\n\
         [design]\ntrain_size = [4, 20]\nvalidation_size = [4, 10]\n",
    )
    .unwrap();
    let out = dir.join("out");
    ok(&run_study(study.to_str().unwrap(), &out, &[]));
    let (_, acc) = csv(&out.join("accuracy.csv"));
    let o1 = acc.iter().find(|r| r["order"] == "1").unwrap();
    assert!(o1["skipped"].contains("too few points"), "{o1:?}");
    assert_eq!(o1["n_train"], "2");
    let o2 = acc.iter().find(|r| r["order"] == "2").unwrap();
    assert_eq!(o2["skipped"], "");
    assert_eq!(o2["n_train"], "10");
    assert_eq!(o2["selected"], "true");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn analyze_with_override_compare_and_export() {
    let out = tmp("analyze");
    ok(&run_study("studies/analytic/ishigami.toml", &out, &[]));
    let dir = out.to_str().unwrap();
    // Override: orders 1 and 2 only, order 2 forced, top 2 by the global index.
    let ov = out.join("override.toml");
    std::fs::write(
        &ov,
        std::fs::read_to_string(root().join("studies/analytic/ishigami.toml"))
            .unwrap()
            .replace("orders = [1, 2, 3, 4]\nselection = \"rmse\"", "orders = [1, 2]\norder = 2")
            + "\n[export]\nranking = \"global\"\ntop = 2\n",
    )
    .unwrap();
    ok(&paquad(&["analyze", dir, "--study", ov.to_str().unwrap(), "--quiet"]));
    let (_, acc) = csv(&out.join("accuracy.csv"));
    assert_eq!(acc.iter().map(|r| r["order"].as_str()).collect::<Vec<_>>(), vec!["1", "2"]);
    assert_eq!(acc.iter().find(|r| r["selected"] == "true").unwrap()["order"], "2");
    // An override asking for an order that was not evaluated is bad input.
    let bad = out.join("bad.toml");
    std::fs::write(&bad, std::fs::read_to_string(&ov).unwrap().replace("orders = [1, 2]", "orders = [1, 2, 3, 4, 5]"))
        .unwrap();
    assert_eq!(paquad(&["analyze", dir, "--study", bad.to_str().unwrap()]).status.code(), Some(2));
    // compare: terminal table and CSV.
    let o = paquad(&["compare", dir]);
    ok(&o);
    assert!(String::from_utf8_lossy(&o.stdout).contains("RAAE"));
    let (chead, crow) = csv(&out.join("compare.csv"));
    assert!(chead.iter().any(|h| h == "RMSE"));
    assert_eq!(crow.len(), 2);
    // export: TOML fragment usable as a study's parameter block; CSV with --top.
    let o = paquad(&["export", dir, "--format", "toml"]);
    ok(&o);
    let frag = String::from_utf8(o.stdout).unwrap();
    let study = format!(
        "[study]\nname = \"next\"\nseed = 1\n[model]\nkind = \"expression\"\nresponses = {{ y = \"1\" }}\n{frag}"
    );
    let next = out.join("next.toml");
    std::fs::write(&next, study).unwrap();
    let parsed = paquad::study::config::StudyConfig::load(&next).unwrap_or_else(|e| panic!("{e}\n{frag}"));
    assert_eq!(parsed.parameters.len(), 2);
    let o = paquad(&["export", dir, "--top", "3", "--format", "csv"]);
    ok(&o);
    assert_eq!(String::from_utf8(o.stdout).unwrap().lines().count(), 4);
    assert_eq!(paquad(&["export", dir, "--top", "0"]).status.code(), Some(2));
    assert_eq!(paquad(&["export", "/nonexistent/dir"]).status.code(), Some(2));
    let _ = std::fs::remove_dir_all(&out);
}

#[test]
fn study_file_errors_exit_2_naming_file_line_field() {
    let dir = tmp("bad");
    std::fs::create_dir_all(&dir).unwrap();
    let base = std::fs::read_to_string(root().join("studies/analytic/quadratic.toml")).unwrap();
    let line_of = |text: &str, needle: &str| text.lines().position(|l| l.contains(needle)).unwrap() + 1;
    let cases: Vec<(&str, String, &str, &str)> = vec![
        (
            "unknown-key",
            base.replace("iterations = 200", "iterations = 200\nitterations = 3"),
            "itterations",
            "itterations",
        ),
        (
            "wrong-type",
            base.replace("iterations = 200", "iterations = \"many\""),
            "iterations = \"many\"",
            "iterations",
        ),
        ("bad-range", base.replace("upper = 2.0", "upper = -2.0"), "lower = -1.0", "lower"),
        (
            "unknown-param",
            base.replace("include = [\"a\", \"b\", \"c\"]", "include = [\"a\", \"b\"]"),
            "[parameters.overrides.c]",
            "parameters.overrides.c",
        ),
        ("bad-order", base.replace("orders = [1, 2, 3]", "orders = [1, 5]"), "orders = [1, 5]", "orders"),
        (
            "bad-factor",
            base.replace("iterations = 200", "iterations = 200\ntrain_factor = -1"),
            "train_factor = -1",
            "train_factor",
        ),
        ("bad-response", base.replace("response = \"y\"", "response = \"w\""), "response = \"w\"", "response"),
        ("bad-formula", base.replace("z = \"4 - a + 2*c\"", "z = \"4 - a + 2*q\""), "z = \"4 - a + 2*q\"", "z"),
    ];
    for (name, text, needle, field) in cases {
        let p = dir.join(format!("{name}.toml"));
        std::fs::write(&p, &text).unwrap();
        let o = run_study(p.to_str().unwrap(), &dir.join(format!("out-{name}")), &[]);
        assert_eq!(o.status.code(), Some(2), "{name}: {}", String::from_utf8_lossy(&o.stderr));
        let msg = String::from_utf8_lossy(&o.stderr).to_string();
        assert_eq!(msg.trim().lines().count(), 1, "{name}: one line: {msg}");
        let want = format!("{}:{}:", p.display(), line_of(&text, needle));
        assert!(msg.contains(&want), "{name}: {msg} lacks {want}");
        assert!(msg.contains(field), "{name}: {msg} lacks {field}");
        assert!(!dir.join(format!("out-{name}")).exists(), "{name}: nothing written");
    }
    // Unknown Table 3 parameter in a paquad study.
    let p = dir.join("paquad.toml");
    let text =
        "[study]\nname = \"p\"\nseed = 1\n[model]\nkind = \"paquad\"\n[parameters]\ninclude = [\"d_sc\", \"h_ipp2\"]\n";
    std::fs::write(&p, text).unwrap();
    let o = run_study(p.to_str().unwrap(), &dir.join("out-p"), &[]);
    assert_eq!(o.status.code(), Some(2));
    let msg = String::from_utf8_lossy(&o.stderr);
    assert!(msg.contains(&format!("{}:7:", p.display())) && msg.contains("h_ipp2"), "{msg}");
    // A missing study file.
    assert_eq!(run_study("studies/none.toml", &dir.join("x"), &[]).status.code(), Some(2));
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn smoke_study_runs_or_reports_the_unlinked_model() {
    // studies/smoke.toml uses the PaQuad model. Until the mechanism model is linked every
    // sample fails with a clear message, the run says so (exit 1) and the failures are recorded;
    // once linked, the run succeeds and writes every table.
    let out = tmp("smoke");
    let o = run_study("studies/smoke.toml", &out, &["--threads", "2"]);
    let m: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("manifest.json")).unwrap()).unwrap();
    assert_eq!(m["n_points"], 60);
    if o.status.success() {
        for f in ["samples.csv", "accuracy.csv", "sensitivity.csv", "design_variables.csv", "report.md"] {
            assert!(out.join(f).is_file(), "missing {f}");
        }
        assert_eq!(m["n_failed"], 0);
    } else {
        assert_eq!(o.status.code(), Some(1));
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(err.contains("not linked"), "{err}");
        assert_eq!(m["n_failed"], 60);
        assert!(out.join("samples.csv").is_file());
    }
    let _ = std::fs::remove_dir_all(&out);
}

#[test]
fn sharded_runs_combine_into_the_unsharded_tables() {
    let full = tmp("shard-full");
    ok(&run_study("studies/analytic/quadratic.toml", &full, &[]));
    for n in [2usize, 3] {
        let dir = tmp(&format!("shard-{n}"));
        // The shards run at the same time into one directory.
        let children: Vec<_> = (0..n)
            .map(|k| {
                cmd()
                    .args([
                        "run",
                        "studies/analytic/quadratic.toml",
                        "--out",
                        dir.to_str().unwrap(),
                        "--quiet",
                        "--threads",
                        "1",
                    ])
                    .args(["--shard", &format!("{k}/{n}")])
                    .spawn()
                    .unwrap()
            })
            .collect();
        for mut c in children {
            assert!(c.wait().unwrap().success());
        }
        for k in 0..n {
            assert!(dir.join(format!("records/part-{k}-of-{n}.jsonl")).is_file());
        }
        ok(&paquad(&["analyze", dir.to_str().unwrap(), "--quiet"]));
        same_tables(&full, &dir, TABLES);
        // A missing part is named; parts of another sharding are refused.
        std::fs::remove_file(dir.join(format!("records/manifest-1-of-{n}.json"))).unwrap();
        let o = paquad(&["analyze", dir.to_str().unwrap()]);
        assert_eq!(o.status.code(), Some(2));
        assert!(String::from_utf8_lossy(&o.stderr).contains(&format!("part-1-of-{n}")));
        let o = run_study("studies/analytic/quadratic.toml", &dir, &["--shard", "0/5"]);
        assert_eq!(o.status.code(), Some(2));
        // A shard of another study into the same directory is refused.
        let o = run_study("studies/analytic/oracle.toml", &dir, &["--shard", &format!("1/{n}")]);
        assert_eq!(o.status.code(), Some(2), "{}", String::from_utf8_lossy(&o.stderr));
        let _ = std::fs::remove_dir_all(&dir);
    }
    let _ = std::fs::remove_dir_all(&full);
}

/// A study slow enough (about 50 us per sample) that signals land mid-run.
fn slow_study(dir: &Path) -> PathBuf {
    let terms: Vec<String> = (1..=300).map(|k| format!("sin({k}*a + b)*cos(c - {k}*b)/{}", k + 1)).collect();
    let text = std::fs::read_to_string(root().join("studies/analytic/heavy.toml"))
        .unwrap()
        .replace("train_size = [20000, 20000]", "train_size = [3000, 3000]")
        .replace("validation_size = [5000, 5000]", "validation_size = [1000, 1000]");
    assert!(text.contains(&terms.join(" + ")));
    let p = dir.join("slow.toml");
    std::fs::write(&p, text).unwrap();
    p
}

#[test]
fn interrupted_and_killed_runs_resume_to_the_same_tables() {
    let dir = tmp("kill");
    std::fs::create_dir_all(&dir).unwrap();
    let study = slow_study(&dir);
    let study = study.to_str().unwrap();
    let full = dir.join("full");
    ok(&run_study(study, &full, &["--threads", "2"]));
    let out = dir.join("out");
    let files = ["samples.csv", "samples.parquet", "coefficients.csv", "accuracy.csv", "analysis.json", "report.md"];
    // Ctrl-C (SIGINT) then SIGKILL, at different moments; each time resume.
    for (signal, delay_ms) in [("-INT", 150u64), ("-KILL", 80), ("-KILL", 5)] {
        let mut args = vec!["run", study, "--out", out.to_str().unwrap(), "--quiet", "--threads", "2"];
        if out.exists() {
            args.push("--resume");
        }
        let mut child = cmd().args(&args).spawn().unwrap();
        std::thread::sleep(std::time::Duration::from_millis(delay_ms));
        let _ = std::process::Command::new("kill").args([signal, &child.id().to_string()]).status();
        let st = child.wait().unwrap();
        // Stopped by the signal (130 after Ctrl-C; killed by SIGKILL), or already done.
        assert!(st.success() || st.code() == Some(130) || st.code().is_none(), "{signal}: {st:?}");
    }
    ok(&run_study(study, &out, &["--resume", "--threads", "1"]));
    same_tables(&full, &out, &files);
    let _ = std::fs::remove_dir_all(&dir);
}

/// `PAQUAD_SIMD=baseline` makes a run take the hot kernels' baseline copies (as on a CPU
/// without AVX2): the same bits as the run-time choice, here a whole small study; another value
/// is bad input (exit 2, one line naming the variable).
#[test]
fn paquad_simd_baseline_gives_the_same_bits_and_a_bad_value_is_refused() {
    let (a, b) = (fresh("simd-auto"), fresh("simd-baseline"));
    ok(&paquad(&["run", "studies/smoke.toml", "--out", a.to_str().unwrap(), "--quiet", "--threads", "2"]));
    let o = cmd()
        .args(["run", "studies/smoke.toml", "--out", b.to_str().unwrap(), "--quiet", "--threads", "2"])
        .env("PAQUAD_SIMD", "baseline")
        .output()
        .unwrap();
    ok(&o);
    assert_eq!(crate::common::analysis_outputs(&a), crate::common::analysis_outputs(&b));
    let o = cmd().args(["freq", "--pose", "1,0,0,0"]).env("PAQUAD_SIMD", "avx9").output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert_eq!(err.trim_end().lines().count(), 1, "{err}");
    assert!(err.contains("PAQUAD_SIMD") && err.contains("avx9"), "{err}");
}
