//! The bad-input corpus of `tests/data/bad/` (listed in `tests/data/bad/cases.toml`): every case
//! runs the real binary (frame files: the library's reader, `paquad frame` not being built yet)
//! and must be rejected cleanly: exit code 2, a one-line message on stderr naming the file (or the
//! option) and what is wrong, never a panic (exit 101), and nothing written: an existing results
//! directory keeps its exact file list and contents, a fresh output path is not created.

use crate::common::{cmd, copy_dir, data, fresh, snapshot};

#[derive(Debug, serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct Cases {
    case: Vec<Case>,
}

#[derive(Debug, serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct Case {
    name: String,
    file: Option<String>,
    #[serde(default)]
    kind: Option<String>,
    #[serde(default)]
    setup: Option<String>,
    #[serde(default)]
    args: Vec<String>,
    names: Vec<String>,
    #[serde(default)]
    #[allow(dead_code)]
    note: Option<String>,
}

#[test]
fn every_bad_input_is_rejected_with_exit_2_a_one_line_message_and_no_writes() {
    let data = data("bad");
    let cases: Cases = toml::from_str(&std::fs::read_to_string(data.join("cases.toml")).unwrap()).unwrap();
    assert!(cases.case.len() >= 30, "the corpus has {} cases", cases.case.len());

    let tmp = fresh("bad-inputs");
    std::fs::create_dir_all(&tmp).unwrap();
    // An existing, complete results directory.
    let results = tmp.join("results");
    let o = cmd()
        .args(["run", "studies/analytic/quadratic.toml", "--out", results.to_str().unwrap(), "--quiet"])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let before = snapshot(&results);
    assert!(before.contains_key("samples.csv") && before.contains_key("records/part-0-of-1.jsonl"));
    let regular = tmp.join("regular-file");
    std::fs::write(&regular, "not a directory\n").unwrap();

    let mut failures = Vec::new();
    let mut seen = std::collections::HashSet::new();
    for (i, c) in cases.case.iter().enumerate() {
        assert!(seen.insert(c.name.clone()), "duplicate case name {}", c.name);
        let file = c.file.as_ref().map(|f| data.join(f));
        if let Some(f) = &file {
            assert!(f.is_file(), "{}: missing {}", c.name, f.display());
        }
        let fresh = tmp.join(format!("fresh-{i}"));
        let copy = tmp.join(format!("copy-{i}"));
        if c.setup.as_deref() == Some("manifest") {
            copy_dir(&results, &copy);
            std::fs::copy(file.as_ref().unwrap(), copy.join("manifest.json")).unwrap();
        }
        let copy_before = copy.exists().then(|| snapshot(&copy));
        let fill = |s: &str| {
            let mut s = s.replace("{results}", results.to_str().unwrap());
            s = s.replace("{fresh}", fresh.to_str().unwrap());
            s = s.replace("{regular}", regular.to_str().unwrap());
            s = s.replace("{copy}", copy.to_str().unwrap());
            if let Some(f) = &file {
                s = s.replace("{file}", f.to_str().unwrap());
            }
            s
        };
        let (code, stderr) = if c.kind.as_deref() == Some("frame") {
            let f = file.as_ref().unwrap();
            match std::panic::catch_unwind(|| paquad::io::frame_json::read_frame(f)) {
                Ok(Ok(_)) => (Some(0), String::new()),
                Ok(Err(e)) => (Some(2), format!("{e}\n")),
                Err(_) => (Some(101), "panicked".to_string()),
            }
        } else {
            let args: Vec<String> = c.args.iter().map(|a| fill(a)).collect();
            let o = cmd().args(&args).output().unwrap();
            (o.status.code(), String::from_utf8_lossy(&o.stderr).to_string())
        };
        let mut why = Vec::new();
        if code != Some(2) {
            why.push(format!("exit code {code:?}, not 2"));
        }
        if stderr.contains("panicked") {
            why.push("panicked".into());
        }
        if stderr.trim().lines().count() != 1 {
            why.push(format!("{} lines on stderr", stderr.trim().lines().count()));
        }
        for n in &c.names {
            let n = fill(n);
            if !stderr.contains(&n) {
                why.push(format!("message lacks {n:?}"));
            }
        }
        if snapshot(&results) != before {
            why.push("changed the existing results directory".into());
            // Restore it for the next cases.
            let _ = std::fs::remove_dir_all(&results);
            let o = cmd()
                .args(["run", "studies/analytic/quadratic.toml", "--out", results.to_str().unwrap(), "--quiet"])
                .output()
                .unwrap();
            assert!(o.status.success());
        }
        if fresh.exists() {
            why.push(format!("created {}", fresh.display()));
        }
        if let Some(cb) = copy_before {
            if snapshot(&copy) != cb {
                why.push("changed the copied results directory".into());
            }
        }
        if !why.is_empty() {
            failures.push(format!("{}: {}\n    stderr: {}", c.name, why.join("; "), stderr.trim()));
        }
    }
    let _ = std::fs::remove_dir_all(&tmp);
    assert!(failures.is_empty(), "{} of {} cases failed:\n{}", failures.len(), cases.case.len(), failures.join("\n"));
}
