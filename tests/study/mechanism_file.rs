//! A study names its mechanism file (`[model] mechanism`, relative to the study file): the file
//! is read, hashed into the manifest and copied into `inputs/`; `analyze` of the directory finds
//! the copy; a `--resume` after the mechanism file was edited is refused (exit 2).

use std::path::{Path, PathBuf};

use crate::common::{ok, paquad, root};

fn tmp(name: &str) -> PathBuf {
    crate::common::fresh(&format!("study-mechanism-{name}"))
}

fn sha256(p: &Path) -> String {
    use sha2::Digest;
    sha2::Sha256::digest(std::fs::read(p).unwrap()).iter().map(|b| format!("{b:02x}")).collect()
}

/// A small study (2 parameters, order 1, 4 + 2 evaluations) in `dir`, on `mechanism` (None: the
/// embedded file).
fn write_study(dir: &Path, mechanism: Option<&str>) -> PathBuf {
    std::fs::create_dir_all(dir).unwrap();
    let mech = mechanism.map(|m| format!("mechanism = {m:?}\n")).unwrap_or_default();
    let text = format!(
        "[study]\nname = \"mech\"\nseed = 3\n\n[model]\nkind = \"paquad\"\n{mech}\n[parameters]\ninclude = [\"h_ip2\", \"d_hj\"]\n\n[design]\ntrain_size = [4]\nvalidation_size = [2]\n\n[surrogate]\norders = [1]\n"
    );
    let p = dir.join("study.toml");
    std::fs::write(&p, text).unwrap();
    p
}

fn f1_column(dir: &Path) -> Vec<String> {
    let text = std::fs::read_to_string(dir.join("samples.csv")).unwrap();
    let mut lines = text.lines();
    let head: Vec<&str> = lines.next().unwrap().split(',').collect();
    let i = head.iter().position(|h| *h == "f1").expect("f1 column");
    lines.map(|l| l.split(',').nth(i).unwrap().to_string()).collect()
}

#[test]
fn mechanism_file_is_used_hashed_copied_and_checked_on_resume() {
    let base = tmp("run");
    let mech_dir = base.join("mech");
    std::fs::create_dir_all(&mech_dir).unwrap();
    let mech = mech_dir.join("faithful.toml");
    std::fs::copy(root().join("mechanisms/paquad-faithful.toml"), &mech).unwrap();
    let study = write_study(&base.join("studies"), Some("../mech/faithful.toml"));
    let default_study = write_study(&base.join("default"), None);

    let out = base.join("out");
    ok(&paquad(&["run", study.to_str().unwrap(), "--out", out.to_str().unwrap(), "--quiet", "--threads", "2"]));
    let manifest: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("manifest.json")).unwrap()).unwrap();
    let inputs = manifest["model_inputs"].as_array().expect("model_inputs");
    assert_eq!(inputs.len(), 1, "{inputs:?}");
    assert_eq!(inputs[0]["field"], "mechanism");
    assert_eq!(inputs[0]["path"], "../mech/faithful.toml");
    assert_eq!(inputs[0]["sha256"], sha256(&mech));
    assert_eq!(sha256(&out.join("inputs/faithful.toml")), sha256(&mech));

    // The mechanism file changes the answer.
    let out_default = base.join("out-default");
    ok(&paquad(&["run", default_study.to_str().unwrap(), "--out", out_default.to_str().unwrap(), "--quiet"]));
    let default_manifest = std::fs::read_to_string(out_default.join("manifest.json")).unwrap();
    assert!(default_manifest.contains("\"model_inputs\": []"), "{default_manifest}");
    assert_ne!(f1_column(&out), f1_column(&out_default));

    // analyze reads DIR/study.toml, whose relative path is found in DIR/inputs/.
    let before = std::fs::read_to_string(out.join("accuracy.csv")).unwrap();
    ok(&paquad(&["analyze", out.to_str().unwrap(), "--quiet"]));
    assert_eq!(std::fs::read_to_string(out.join("accuracy.csv")).unwrap(), before);

    // The same mechanism: resume is accepted (nothing to do).
    ok(&paquad(&["run", study.to_str().unwrap(), "--out", out.to_str().unwrap(), "--quiet", "--resume"]));
    // An edited mechanism file: refused, exit 2, naming the field and the file; nothing changes.
    let mut text = std::fs::read_to_string(&mech).unwrap();
    text.push_str("\n# edited\n");
    std::fs::write(&mech, text).unwrap();
    let manifest_before = std::fs::read_to_string(out.join("manifest.json")).unwrap();
    let o = paquad(&["run", study.to_str().unwrap(), "--out", out.to_str().unwrap(), "--quiet", "--resume"]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains("[model] mechanism") && err.contains("../mech/faithful.toml"), "{err}");
    assert!(err.contains("not resuming"), "{err}");
    assert_eq!(std::fs::read_to_string(out.join("manifest.json")).unwrap(), manifest_before);
    let _ = std::fs::remove_dir_all(&base);
}

#[test]
fn shipped_faithful_study_is_valid() {
    // The shipped example names ../mechanisms/paquad-faithful.toml relative to studies/.
    let cfg = paquad::study::config::StudyConfig::load(&root().join("studies/faithful.toml"))
        .unwrap_or_else(|e| panic!("{e}"));
    let inputs = cfg.model.inputs();
    assert_eq!(inputs.len(), 1);
    assert_eq!(inputs[0].sha256, sha256(&root().join("mechanisms/paquad-faithful.toml")));
}
