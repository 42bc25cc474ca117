//! Helpers shared by the integration test binaries (`tests/<layer>/main.rs`, each of which
//! declares `#[path = "../common/mod.rs"] mod common;`): the paquad binary run from the repository root, fresh temporary
//! directories, paths to `tests/data/`, directory snapshots, CSV reading.
//!
//! Not every binary uses every helper, hence the `dead_code` allowance.

#![allow(dead_code)]

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use sha2::{Digest, Sha256};

/// The paquad binary that cargo built for these tests.
pub const BIN: &str = env!("CARGO_BIN_EXE_paquad");

/// The repository root (where `studies/`, `mechanisms/` and `tests/data/` are).
pub fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// `tests/data/<name>`.
pub fn data(name: &str) -> PathBuf {
    root().join("tests/data").join(name)
}

/// The paquad binary as a command, run from the repository root (so that study files can be
/// named relative to it).
pub fn cmd() -> Command {
    let mut c = Command::new(BIN);
    c.current_dir(root());
    c
}

/// Run paquad with `args` from the repository root and collect its output.
pub fn paquad(args: &[&str]) -> Output {
    cmd().args(args).output().expect("run paquad")
}

/// Assert that a run succeeded, showing its exit code and stderr if not.
pub fn ok(o: &Output) {
    assert!(o.status.success(), "exit {:?}, stderr: {}", o.status.code(), String::from_utf8_lossy(&o.stderr));
}

/// A path in the system temporary directory, `paquad-<tag>-<pid>`, unique to this test
/// process. `tag` must be unique across the tests of one binary (they run concurrently, in one
/// process): prefix it with the test module's name. Nothing is created or removed.
pub fn temp(tag: &str) -> PathBuf {
    std::env::temp_dir().join(format!("paquad-{tag}-{}", std::process::id()))
}

/// [`temp`], with whatever an earlier run left there removed.
pub fn fresh(tag: &str) -> PathBuf {
    let d = temp(tag);
    let _ = std::fs::remove_dir_all(&d);
    d
}

/// Relative path -> SHA-256 (hex) of the contents of every file under `dir`, and
/// `"<relative path>/"` -> `""` for every directory under it. Empty if `dir` does not exist.
pub fn snapshot(dir: &Path) -> BTreeMap<String, String> {
    fn walk(base: &Path, dir: &Path, out: &mut BTreeMap<String, String>) {
        let mut entries: Vec<_> = std::fs::read_dir(dir).unwrap().flatten().collect();
        entries.sort_by_key(|e| e.file_name());
        for e in entries {
            let p = e.path();
            let rel = p.strip_prefix(base).unwrap().display().to_string();
            if p.is_dir() {
                out.insert(format!("{rel}/"), String::new());
                walk(base, &p, out);
            } else {
                let bytes = std::fs::read(&p).unwrap();
                out.insert(rel, Sha256::digest(&bytes).iter().map(|b| format!("{b:02x}")).collect());
            }
        }
    }
    let mut out = BTreeMap::new();
    if dir.exists() {
        walk(dir, dir, &mut out);
    }
    out
}

/// [`snapshot`] of the files only (no directory entries).
pub fn file_hashes(dir: &Path) -> BTreeMap<String, String> {
    snapshot(dir).into_iter().filter(|(k, _)| !k.ends_with('/')).collect()
}

/// The bytes of a results directory's file `rel` as the comparisons of runs see them:
/// `report.html` without its provenance section (it holds the manifest's timings and thread
/// count), which must be there; any other file as it is.
pub fn comparable(rel: &str, bytes: Vec<u8>) -> Vec<u8> {
    if !rel.ends_with("report.html") {
        return bytes;
    }
    let html = String::from_utf8(bytes).expect("report.html is UTF-8");
    let a = html.find("<!-- provenance -->").expect("report.html marks its provenance");
    let b = html.find("<!-- /provenance -->").expect("report.html ends its provenance");
    assert!(a < b && html[a..b].contains("manifest.json"), "report.html: its provenance section");
    format!("{}{}", &html[..a], &html[b..]).into_bytes()
}

/// [`file_hashes`] with each file's bytes taken through [`comparable`].
pub fn output_hashes(dir: &Path) -> BTreeMap<String, String> {
    file_hashes(dir)
        .into_keys()
        .map(|k| {
            let bytes = comparable(&k, std::fs::read(dir.join(&k)).unwrap());
            (k, Sha256::digest(&bytes).iter().map(|b| format!("{b:02x}")).collect())
        })
        .collect()
}

/// [`output_hashes`] of the files a study's analysis writes: every file under `dir` but
/// manifest.json (timings, thread count) and records/ (completion order).
pub fn analysis_outputs(dir: &Path) -> BTreeMap<String, String> {
    output_hashes(dir).into_iter().filter(|(k, _)| k != "manifest.json" && !k.starts_with("records/")).collect()
}

/// A fresh directory for `tag` ([`fresh`], created) holding the study file `name` with
/// `text`: (the directory, the study file's path).
pub fn study_in(tag: &str, name: &str, text: &str) -> (PathBuf, PathBuf) {
    let dir = fresh(tag);
    std::fs::create_dir_all(&dir).unwrap();
    let study = dir.join(name);
    std::fs::write(&study, text).unwrap();
    (dir, study)
}

/// Copy the directory tree `from` to `to` (created).
pub fn copy_dir(from: &Path, to: &Path) {
    std::fs::create_dir_all(to).unwrap();
    for e in std::fs::read_dir(from).unwrap().flatten() {
        let t = to.join(e.file_name());
        if e.path().is_dir() {
            copy_dir(&e.path(), &t);
        } else {
            std::fs::copy(e.path(), t).unwrap();
        }
    }
}

/// A CSV file as its header and its rows (header -> cell). Cells in double quotes may hold
/// commas; the quotes are dropped.
pub fn csv(path: &Path) -> (Vec<String>, Vec<BTreeMap<String, String>>) {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let mut lines = text.lines();
    let head: Vec<String> = lines.next().unwrap().split(',').map(String::from).collect();
    let rows = lines
        .map(|l| {
            let mut cells: Vec<String> = Vec::new();
            let mut cur = String::new();
            let mut quoted = false;
            for ch in l.chars() {
                match ch {
                    '"' => quoted = !quoted,
                    ',' if !quoted => cells.push(std::mem::take(&mut cur)),
                    c => cur.push(c),
                }
            }
            cells.push(cur);
            head.iter().cloned().zip(cells).collect()
        })
        .collect();
    (head, rows)
}

/// The cell `k` of a CSV row as a number.
pub fn num(r: &BTreeMap<String, String>, k: &str) -> f64 {
    r[k].parse().unwrap_or_else(|_| panic!("{k} = {:?}", r[k]))
}

/// The rotation matrix of `angle` (rad) about the axis `axis` (any length but zero).
pub fn rotation(axis: [f64; 3], angle: f64) -> [[f64; 3]; 3] {
    let r = nalgebra::Rotation3::from_axis_angle(&nalgebra::Unit::new_normalize(nalgebra::Vector3::from(axis)), angle);
    let m = r.matrix();
    std::array::from_fn(|i| std::array::from_fn(|j| m[(i, j)]))
}
