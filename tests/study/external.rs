//! The command model kind (`[model] kind = "command"`): the shipped examples end to end
//! (the borehole function through Python against the same function in closed form, a shell
//! script), and the failures a command can have: a hang (timeout, the whole process group
//! killed), a crash, garbage output, a missing response, NaN; each sample recorded as failed
//! with its exit status and stderr, its working directory kept.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use crate::common::{ok, paquad, root};

fn tmp(name: &str) -> PathBuf {
    crate::common::fresh(&format!("study-external-{name}"))
}

/// samples.csv as rows of header -> value.
fn samples(dir: &Path) -> Vec<BTreeMap<String, String>> {
    let text = std::fs::read_to_string(dir.join("samples.csv")).unwrap();
    let mut lines = text.lines();
    let head: Vec<String> = lines.next().unwrap().split(',').map(String::from).collect();
    lines.map(|l| head.iter().cloned().zip(l.split(',').map(|s| s.trim_matches('"').to_string())).collect()).collect()
}

fn manifest(dir: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(dir.join("manifest.json")).unwrap()).unwrap()
}

/// The study text with its `[model]` table replaced by `model`.
fn with_model(text: &str, model: &str) -> String {
    let start = text.find("\n[model]").unwrap() + 1;
    let end = start + 1 + text[start + 1..].find("\n[").unwrap() + 1;
    format!("{}{model}\n{}", &text[..start], &text[end..])
}

fn borehole(v: &BTreeMap<String, String>) -> f64 {
    let g = |k: &str| v[k].parse::<f64>().unwrap();
    let (rw, r, tu, hu, tl, hl, l, kw) = (g("rw"), g("r"), g("tu"), g("hu"), g("tl"), g("hl"), g("l"), g("kw"));
    let lr = (r / rw).ln();
    2.0 * std::f64::consts::PI * tu * (hu - hl) / (lr * (1.0 + 2.0 * l * tu / (lr * rw * rw * kw) + tu / tl))
}

#[test]
fn borehole_through_python_matches_the_closed_form() {
    let base = tmp("borehole");
    let out = base.join("command");
    let study = root().join("studies/external/borehole.toml");
    ok(&paquad(&["run", study.to_str().unwrap(), "--out", out.to_str().unwrap(), "--quiet", "--threads", "2"]));
    // The same study with the function as a formula: the same design, the same values.
    let text = std::fs::read_to_string(&study).unwrap();
    let formula = "2*PI*tu*(hu - hl) / (ln(r/rw) * (1 + 2*l*tu / (ln(r/rw) * rw^2 * kw) + tu/tl))";
    let expr = with_model(&text, &format!("[model]\nkind = \"expression\"\nresponses = {{ flow = \"{formula}\" }}\n"));
    let expr_study = base.join("borehole-expression.toml");
    std::fs::write(&expr_study, expr).unwrap();
    let out_expr = base.join("expression");
    ok(&paquad(&["run", expr_study.to_str().unwrap(), "--out", out_expr.to_str().unwrap(), "--quiet"]));
    let (a, b) = (samples(&out), samples(&out_expr));
    assert_eq!(a.len(), b.len());
    assert!(a.len() > 100, "{} samples", a.len());
    for (ra, rb) in a.iter().zip(&b) {
        assert_eq!(ra["status"], "ok", "{ra:?}");
        for p in ["rw", "r", "tu", "hu", "tl", "hl", "l", "kw"] {
            assert_eq!(ra[p], rb[p], "the same design");
        }
        let (fa, fb) = (ra["flow"].parse::<f64>().unwrap(), rb["flow"].parse::<f64>().unwrap());
        let exact = borehole(ra);
        assert!((fa - fb).abs() <= 1e-9 * fb.abs(), "command {fa} vs expression {fb}");
        assert!((fa - exact).abs() <= 1e-9 * exact.abs(), "command {fa} vs closed form {exact}");
    }
    // Successful samples leave no working directory.
    assert!(!out.join("work").exists(), "work directories left");
    let _ = std::fs::remove_dir_all(&base);
}

#[test]
fn shell_script_with_text_files() {
    let out = tmp("shell");
    ok(&paquad(&["run", "studies/external/shell.toml", "--out", out.to_str().unwrap(), "--quiet"]));
    for r in samples(&out) {
        let g = |k: &str| r[k].parse::<f64>().unwrap();
        assert_eq!(r["status"], "ok");
        assert!((g("y") - (g("a") * g("a") + 3.0 * g("b"))).abs() < 1e-12, "{r:?}");
        assert!((g("z") - g("a") * g("b")).abs() < 1e-12, "{r:?}");
    }
    let _ = std::fs::remove_dir_all(&out);
}

/// A one-parameter study of the command `script` (in tests/data/command/), 2 + 1 samples.
fn fault_study(dir: &Path, script: &str, extra: &str) -> PathBuf {
    std::fs::create_dir_all(dir).unwrap();
    let script = root().join("tests/data/command").join(script);
    let text = format!(
        "[study]\nname = \"fault\"\nseed = 1\n\n[model]\nkind = \"command\"\ncommand = [{:?}]\nresponses = [\"y\"]\n{extra}\n\n[parameters.overrides.a]\nlower = 0.0\nupper = 1.0\n\n[design]\ntrain_size = [2]\nvalidation_size = [1]\n\n[surrogate]\norders = [1]\n",
        script.display().to_string()
    );
    let p = dir.join("study.toml");
    std::fs::write(&p, text).unwrap();
    p
}

/// Runs a study whose every sample fails: exit 1, every sample failed with a message containing
/// each of `want`; returns the results directory.
fn all_fail(name: &str, script: &str, extra: &str, want: &[&str]) -> PathBuf {
    let base = tmp(name);
    let study = fault_study(&base, script, extra);
    let out = base.join("out");
    let o = paquad(&["run", study.to_str().unwrap(), "--out", out.to_str().unwrap(), "--quiet", "--threads", "2"]);
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{stderr}");
    assert!(stderr.contains("all 3 samples failed"), "{stderr}");
    let m = manifest(&out);
    assert_eq!(m["n_failed"], 3);
    for f in m["failed_samples"].as_array().unwrap() {
        let e = f["error"].as_str().unwrap();
        for w in want {
            assert!(e.contains(w), "{w:?} not in {e:?}");
        }
        assert!(e.contains("working directory kept"), "{e}");
    }
    for i in 0..3 {
        assert!(out.join(format!("work/sample-{i}")).is_dir(), "work/sample-{i} kept");
    }
    out
}

#[test]
fn crash_records_the_exit_status_and_stderr() {
    let out =
        all_fail("crash", "crash.sh", "", &["exited with status 3", "stderr: starting | fatal: the solver diverged"]);
    let _ = std::fs::remove_dir_all(out.parent().unwrap());
}

#[test]
fn garbage_missing_response_and_nan_are_failures() {
    let a = all_fail("garbage", "garbage.sh", "", &["results file results.json: not JSON"]);
    let b = all_fail("missing", "missing.sh", "", &["results file results.json: no response y"]);
    let c = all_fail(
        "nan",
        "nan.sh",
        "results_file = \"results.out\"\nresults_format = \"text\"",
        &["results file results.out: response y is not finite (NaN)"],
    );
    for d in [a, b, c] {
        let _ = std::fs::remove_dir_all(d.parent().unwrap());
    }
}

/// The processes of group `pgid` that are not zombies (from /proc/PID/stat: state, ppid, pgrp).
fn live_in_group(pgid: i32) -> Vec<(i32, String)> {
    let mut out = Vec::new();
    for e in std::fs::read_dir("/proc").unwrap().flatten() {
        let Ok(pid) = e.file_name().to_string_lossy().parse::<i32>() else { continue };
        let Ok(stat) = std::fs::read_to_string(e.path().join("stat")) else { continue };
        // pid (comm) state ppid pgrp ...: comm may hold spaces, so split after the last ')'.
        let Some(rest) = stat.rsplit_once(')').map(|(_, r)| r.to_string()) else { continue };
        let f: Vec<&str> = rest.split_whitespace().collect();
        if f.len() > 2 && f[2].parse::<i32>().ok() == Some(pgid) && f[0] != "Z" {
            out.push((pid, stat.split(')').next().unwrap_or("").to_string()));
        }
    }
    out
}

#[test]
fn hanging_command_times_out_and_its_process_group_is_killed() {
    let t0 = std::time::Instant::now();
    let out =
        all_fail("hang", "hang.sh", "timeout = 1.0", &["timed out after 1 s", "process group", "stderr: hanging"]);
    assert!(t0.elapsed().as_secs() < 60, "the timeout did not stop the commands");
    for i in 0..3 {
        let pgid: i32 =
            std::fs::read_to_string(out.join(format!("work/sample-{i}/pgid.txt"))).unwrap().trim().parse().unwrap();
        // No live process is left in the group (the background sleep included). A killed
        // process may be a zombie for a moment, until its new parent reaps it.
        let t = std::time::Instant::now();
        loop {
            let live = live_in_group(pgid);
            if live.is_empty() {
                break;
            }
            assert!(t.elapsed().as_secs() < 5, "process group {pgid} still has live processes {live:?}");
            std::thread::sleep(std::time::Duration::from_millis(50));
        }
    }
    let _ = std::fs::remove_dir_all(out.parent().unwrap());
}

#[test]
fn keep_workdirs_keeps_the_files_of_successful_samples() {
    let base = tmp("keep");
    let study = fault_study(&base, "noop.sh", "keep_workdirs = true");
    let out = base.join("out");
    ok(&paquad(&["run", study.to_str().unwrap(), "--out", out.to_str().unwrap(), "--quiet"]));
    for i in 0..3 {
        let wd = out.join(format!("work/sample-{i}"));
        let p: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(wd.join("params.json")).unwrap()).unwrap();
        assert!(p["a"].as_f64().unwrap() >= 0.0);
        assert!(wd.join("results.json").is_file());
    }
    let _ = std::fs::remove_dir_all(&base);
}

/// The per-sample overhead of the command model: a no-op shell script, 2 threads. Prints the
/// rate (never asserts a time): `cargo test --release --test study_external -- --ignored
/// --nocapture overhead`.
#[test]
#[ignore]
fn overhead_of_a_noop_command() {
    let base = tmp("overhead");
    std::fs::create_dir_all(&base).unwrap();
    let script = root().join("tests/data/command/noop.sh");
    let text = format!(
        "[study]\nname = \"noop\"\nseed = 1\n\n[model]\nkind = \"command\"\ncommand = [{:?}]\nresponses = [\"y\"]\n\n[parameters.overrides.a]\nlower = 0.0\nupper = 1.0\n\n[design]\ntrain_size = [2000]\nvalidation_size = [10]\n\n[surrogate]\norders = [1]\n",
        script.display().to_string()
    );
    let study = base.join("study.toml");
    std::fs::write(&study, text).unwrap();
    let out = base.join("out");
    let o = paquad(&["run", study.to_str().unwrap(), "--out", out.to_str().unwrap(), "--quiet", "--threads", "2"]);
    ok(&o);
    let m = manifest(&out);
    let secs = m["timings"]["evaluation"].as_f64().unwrap();
    println!("no-op command: {} samples in {secs:.2} s on 2 threads: {:.0} samples/s", m["n_points"], 2010.0 / secs);
    let _ = std::fs::remove_dir_all(&base);
}
