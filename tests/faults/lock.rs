//! One writer per results directory (as it happens: real processes at the same time). A second
//! `run` on a directory in use (`--resume`, `--force`, or the same shard) is refused at once with
//! exit 2 and a one-line message naming the holder, and writes nothing; the first ends complete
//! and identical to a clean run. Two different shards run side by side and `analyze` after them
//! gives the unsharded tables. A run killed with SIGKILL leaves no lock behind. A full disk (a
//! small tmpfs, root only) is a clear error, and after space is freed `--resume` ends identical
//! to a clean run. A full or missing scratch directory (`$TMPDIR`) leaves a spilled study in memory.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};
use std::time::{Duration, Instant};

use sha2::{Digest, Sha256};

use crate::common;

/// A PaQuad study of a few seconds on one thread (900 samples at two poses).
const STUDY: &str = "studies/faults/kill.toml";

fn fresh(tag: &str) -> PathBuf {
    common::fresh(&format!("lock-{tag}"))
}

fn cmd(args: &[&str]) -> Command {
    let mut c = common::cmd();
    c.args(args);
    c
}

fn run(out: &Path, extra: &[&str]) -> Output {
    cmd(&["run", STUDY, "--out", out.to_str().unwrap(), "--quiet"]).args(extra).output().unwrap()
}

fn spawn(out: &Path, extra: &[&str]) -> Child {
    cmd(&["run", STUDY, "--out", out.to_str().unwrap(), "--quiet", "--threads", "1"])
        .args(extra)
        .stderr(Stdio::piped())
        .spawn()
        .unwrap()
}

/// Relative path -> SHA-256 of every file under `dir`, the records files by their sorted lines
/// (their line order is the completion order), `manifest.json` left out (it holds timings).
fn tables(dir: &Path) -> BTreeMap<String, String> {
    fn walk(base: &Path, dir: &Path, out: &mut BTreeMap<String, String>) {
        for e in std::fs::read_dir(dir).unwrap().flatten() {
            let p = e.path();
            let rel = p.strip_prefix(base).unwrap().display().to_string();
            if p.is_dir() {
                walk(base, &p, out);
            } else if rel != "manifest.json" && !rel.starts_with("records/manifest-") && !is_scratch(&p) {
                let mut bytes = crate::common::comparable(&rel, std::fs::read(&p).unwrap());
                if rel.ends_with(".jsonl") {
                    let text = String::from_utf8(bytes).unwrap();
                    let mut lines: Vec<&str> = text.lines().collect();
                    lines.sort_unstable();
                    bytes = lines.join("\n").into_bytes();
                }
                out.insert(rel, Sha256::digest(&bytes).iter().map(|b| format!("{b:02x}")).collect());
            }
        }
    }
    let mut out = BTreeMap::new();
    walk(dir, dir, &mut out);
    out
}

/// A lock file, or the temporary file of an atomic write (a killed run may leave one).
fn is_scratch(p: &Path) -> bool {
    p.file_name().is_some_and(|n| n.to_string_lossy().starts_with('.'))
}

/// Every file and directory under `dir` with its size (what "writes nothing" compares).
fn listing(dir: &Path) -> BTreeMap<String, u64> {
    fn walk(base: &Path, dir: &Path, out: &mut BTreeMap<String, u64>) {
        let Ok(rd) = std::fs::read_dir(dir) else { return };
        for e in rd.flatten() {
            let p = e.path();
            let rel = p.strip_prefix(base).unwrap().display().to_string();
            if rel.contains(".tmp-") {
                continue; // the first run's atomic writes come and go
            }
            out.insert(rel, e.metadata().map(|m| if m.is_dir() { 0 } else { m.len() }).unwrap_or(0));
            if p.is_dir() {
                walk(base, &p, out);
            }
        }
    }
    let mut out = BTreeMap::new();
    walk(dir, dir, &mut out);
    out
}

/// Wait until `path` (a lock file) names its holder: the process has the lock.
fn wait_for_holder(path: &Path, child: &mut Child) {
    let t0 = Instant::now();
    loop {
        if std::fs::read_to_string(path).is_ok_and(|t| t.starts_with("pid ")) {
            return;
        }
        assert!(child.try_wait().unwrap().is_none(), "the first run ended before it was seen holding {path:?}");
        assert!(t0.elapsed() < Duration::from_secs(60), "no holder in {path:?}");
        std::thread::sleep(Duration::from_millis(5));
    }
}

fn clean_run(tag: &str) -> BTreeMap<String, String> {
    let dir = fresh(tag);
    let o = run(&dir, &["--threads", "2"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    tables(&dir)
}

fn refused(o: &Output, dir: &Path) -> String {
    let err = String::from_utf8_lossy(&o.stderr).to_string();
    assert_eq!(o.status.code(), Some(2), "not refused with exit 2: {err}");
    assert_eq!(err.trim_end().lines().count(), 1, "not one line: {err}");
    assert!(err.contains(&dir.display().to_string()) && err.contains("in use by") && err.contains("pid "), "{err}");
    err
}

#[test]
fn a_second_writer_on_a_directory_in_use_is_refused_and_the_first_completes() {
    let clean = clean_run("clean");
    for (i, second) in [vec!["--resume"], vec!["--force"], vec![]].into_iter().enumerate() {
        let dir = fresh(&format!("busy{i}"));
        let mut first = spawn(&dir, &[]);
        wait_for_holder(&dir.join(".paquad.lock"), &mut first);
        let before = listing(&dir);
        let mut args = vec!["--threads", "1"];
        args.extend(second.iter().copied());
        let o = run(&dir, &args);
        let err = refused(&o, &dir);
        assert!(err.contains(&format!("pid {}", first.id())), "the holder is not named: {err}");
        // The refused process wrote nothing: every entry of the directory it saw is still there
        // with at least its size (the first run only appends and adds).
        let after = listing(&dir);
        for (k, n) in &before {
            assert!(after.get(k).is_some_and(|m| m >= n), "{k} shrank or vanished after the refused {second:?}");
        }
        // analyze, too, is refused while the run writes.
        let a = cmd(&["analyze", dir.to_str().unwrap(), "--quiet"]).output().unwrap();
        refused(&a, &dir);
        let status = first.wait().unwrap();
        assert!(status.success(), "the first run failed beside the refused {second:?}");
        assert_eq!(tables(&dir), clean, "the first run's tables differ from a clean run ({second:?})");
        assert!(!dir.join(".paquad.lock").exists(), "the lock file is left behind");
    }
}

#[test]
fn shards_run_side_by_side_but_not_twice() {
    let clean = clean_run("clean-sh");
    let dir = fresh("shards");
    let mut s0 = spawn(&dir, &["--shard", "0/2"]);
    wait_for_holder(&dir.join("records/.part-0-of-2.lock"), &mut s0);
    // The same shard twice is refused; a whole-directory run and analyze too, naming the shard.
    let o = run(&dir, &["--shard", "0/2", "--resume"]);
    let err = refused(&o, &dir);
    assert!(err.contains("part-0-of-2"), "{err}");
    let o = run(&dir, &["--force"]);
    let err = refused(&o, &dir);
    assert!(err.contains("part-0-of-2"), "{err}");
    let a = cmd(&["analyze", dir.to_str().unwrap(), "--quiet"]).output().unwrap();
    let err = refused(&a, &dir);
    assert!(err.contains("part-0-of-2") && err.contains("shard"), "analyze does not name the shard: {err}");
    // The other shard runs beside it.
    let o = run(&dir, &["--shard", "1/2", "--threads", "1"]);
    assert!(o.status.success(), "shard 1/2 beside 0/2: {}", String::from_utf8_lossy(&o.stderr));
    assert!(s0.wait().unwrap().success());
    let a = cmd(&["analyze", dir.to_str().unwrap(), "--quiet"]).output().unwrap();
    assert!(a.status.success(), "{}", String::from_utf8_lossy(&a.stderr));
    // The analysis of the two shards equals the unsharded run (records aside: they are split).
    let strip = |t: BTreeMap<String, String>| -> BTreeMap<String, String> {
        t.into_iter().filter(|(k, _)| !k.starts_with("records/")).collect()
    };
    assert_eq!(strip(tables(&dir)), strip(clean));
}

#[test]
fn a_killed_run_leaves_no_lock_behind() {
    let clean = clean_run("clean-kill");
    let dir = fresh("killed");
    let mut first = spawn(&dir, &[]);
    wait_for_holder(&dir.join(".paquad.lock"), &mut first);
    first.kill().unwrap(); // SIGKILL
    first.wait().unwrap();
    // Its lock file may still be there, but the kernel released the lock with the process.
    let o = run(&dir, &["--resume", "--threads", "2"]);
    assert!(o.status.success(), "resume after SIGKILL: {}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(tables(&dir), clean);
}

/// Mount a tmpfs of `size` on `dir` (root only); false where it cannot (then the test says so).
fn mount_tmpfs(dir: &Path, size: &str) -> bool {
    std::fs::create_dir_all(dir).unwrap();
    Command::new("mount")
        .args(["-t", "tmpfs", "-o", &format!("size={size}"), "tmpfs", dir.to_str().unwrap()])
        .stderr(Stdio::null())
        .status()
        .is_ok_and(|s| s.success())
}

#[test]
fn a_full_disk_is_a_clear_error_and_resume_after_freeing_space_completes() {
    let mnt = fresh("tmpfs");
    if !mount_tmpfs(&mnt, "96k") {
        eprintln!("SKIPPED: cannot mount a tmpfs here (not root?)");
        return;
    }
    let clean = clean_run("clean-full");
    let dir = mnt.join("r");
    let o = run(&dir, &["--threads", "2"]);
    let err = String::from_utf8_lossy(&o.stderr).to_string();
    let remount = |size: &str| {
        Command::new("mount")
            .args(["-o", &format!("remount,size={size}"), mnt.to_str().unwrap()])
            .status()
            .unwrap()
            .success()
    };
    let grown = remount("64m");
    let result = || {
        assert_eq!(o.status.code(), Some(1), "a full disk is a failure (exit 1): {err}");
        assert_eq!(err.trim_end().lines().count(), 1, "{err}");
        assert!(err.contains("No space left on device"), "{err}");
        assert!(grown, "remount failed");
        let o = run(&dir, &["--resume", "--threads", "2"]);
        assert!(o.status.success(), "resume after freeing space: {}", String::from_utf8_lossy(&o.stderr));
        assert_eq!(tables(&dir), clean);
    };
    let r = std::panic::catch_unwind(std::panic::AssertUnwindSafe(result));
    let _ = Command::new("umount").arg(&mnt).status();
    if let Err(e) = r {
        std::panic::resume_unwind(e);
    }
}

/// The scratch files of a spilled study (`--spill-above 0`: every array) in a temporary
/// directory that is full (an 8 KiB tmpfs as `$TMPDIR`, root only: the first arrays fit, the
/// others meet ENOSPC while their file is filled) or missing: each array that cannot have its
/// file falls back to memory, the run succeeds, and its tables are those of a clean run, byte for byte;
/// nothing is left in the scratch directory (the files are unlinked when created), not even by
/// a SIGKILL in the middle of the run, which `--resume` then completes.
#[test]
fn a_full_or_missing_scratch_directory_falls_back_to_memory() {
    let clean = clean_run("clean-scratch");
    let spilled = |tmpdir: &Path, tag: &str| {
        let dir = fresh(tag);
        let o = cmd(&["run", STUDY, "--out", dir.to_str().unwrap(), "--quiet", "--threads", "2", "--spill-above", "0"])
            .env("TMPDIR", tmpdir)
            .output()
            .unwrap();
        assert!(o.status.success(), "TMPDIR={}: {}", tmpdir.display(), String::from_utf8_lossy(&o.stderr));
        tables(&dir)
    };
    // A scratch directory with room: spilled, the same tables, and nothing left behind.
    let roomy = fresh("scratch-roomy");
    std::fs::create_dir_all(&roomy).unwrap();
    assert_eq!(spilled(&roomy, "spilled-roomy"), clean);
    assert_eq!(std::fs::read_dir(&roomy).unwrap().count(), 0, "scratch files left in {}", roomy.display());
    assert_eq!(spilled(&fresh("scratch-missing").join("nowhere"), "spilled-missing"), clean);
    // SIGKILL in the middle of a spilled run (its records file growing): no scratch file is
    // left, and --resume ends with the clean tables.
    let (scratch, dir) = (fresh("scratch-killed"), fresh("spilled-killed"));
    std::fs::create_dir_all(&scratch).unwrap();
    let mut child =
        cmd(&["run", STUDY, "--out", dir.to_str().unwrap(), "--quiet", "--threads", "1", "--spill-above", "0"])
            .env("TMPDIR", &scratch)
            .stderr(Stdio::null())
            .spawn()
            .unwrap();
    let part = dir.join("records/part-0-of-1.jsonl");
    let t0 = Instant::now();
    while !std::fs::metadata(&part).is_ok_and(|m| m.len() > 0) {
        assert!(child.try_wait().unwrap().is_none(), "the run ended before it was seen evaluating");
        assert!(t0.elapsed() < Duration::from_secs(60), "no records in {part:?}");
        std::thread::sleep(Duration::from_millis(5));
    }
    child.kill().unwrap(); // SIGKILL
    child.wait().unwrap();
    assert_eq!(std::fs::read_dir(&scratch).unwrap().count(), 0, "scratch files left after SIGKILL");
    let o = cmd(&[
        "run",
        STUDY,
        "--out",
        dir.to_str().unwrap(),
        "--quiet",
        "--threads",
        "2",
        "--spill-above",
        "0",
        "--resume",
    ])
    .env("TMPDIR", &scratch)
    .output()
    .unwrap();
    assert!(o.status.success(), "resume: {}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(tables(&dir), clean);
    let mnt = fresh("scratch-tmpfs");
    if !mount_tmpfs(&mnt, "8k") {
        eprintln!("SKIPPED (full scratch directory): cannot mount a tmpfs here (not root?)");
        return;
    }
    let r = std::panic::catch_unwind(|| assert_eq!(spilled(&mnt, "spilled-full"), clean));
    let _ = Command::new("umount").arg(&mnt).status();
    if let Err(e) = r {
        std::panic::resume_unwind(e);
    }
}
