//! Ctrl-C (SIGINT) during a run of slow external commands: the run stops at once with exit code
//! 130, the commands' process groups are killed (no process left), the interrupted samples are
//! not recorded as failed (a `--resume` evaluates them again).

use std::path::Path;
use std::process::Command;
use std::time::{Duration, Instant};

use crate::common::{root, BIN};

/// The processes of group `pgid` that are not zombies (from /proc/PID/stat).
fn live_in_group(pgid: i32) -> Vec<i32> {
    let mut out = Vec::new();
    for e in std::fs::read_dir("/proc").unwrap().flatten() {
        let Ok(pid) = e.file_name().to_string_lossy().parse::<i32>() else { continue };
        let Ok(stat) = std::fs::read_to_string(e.path().join("stat")) else { continue };
        let Some((_, rest)) = stat.rsplit_once(')') else { continue };
        let f: Vec<&str> = rest.split_whitespace().collect();
        if f.len() > 2 && f[2].parse::<i32>().ok() == Some(pgid) && f[0] != "Z" {
            out.push(pid);
        }
    }
    out
}

fn pgids(work: &Path) -> Vec<i32> {
    let mut v = Vec::new();
    if let Ok(rd) = std::fs::read_dir(work) {
        for e in rd.flatten() {
            if let Ok(t) = std::fs::read_to_string(e.path().join("pgid.txt")) {
                if let Ok(p) = t.trim().parse() {
                    v.push(p);
                }
            }
        }
    }
    v
}

#[test]
fn ctrl_c_kills_the_commands_and_records_no_failure() {
    let base = std::env::temp_dir().join(format!("paquad-study-external-interrupt-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&base);
    std::fs::create_dir_all(&base).unwrap();
    let script = root().join("tests/data/command/slow.sh");
    let text = format!(
        "[study]\nname = \"slow\"\nseed = 1\n\n[model]\nkind = \"command\"\ncommand = [{:?}]\nresponses = [\"y\"]\n\n[parameters.overrides.a]\nlower = 0.0\nupper = 1.0\n\n[design]\ntrain_size = [3]\nvalidation_size = [1]\n\n[surrogate]\norders = [1]\n",
        script.display().to_string()
    );
    let study = base.join("study.toml");
    std::fs::write(&study, text).unwrap();
    let out = base.join("out");
    let mut child = Command::new(BIN)
        .args(["run", study.to_str().unwrap(), "--out", out.to_str().unwrap(), "--quiet", "--threads", "2"])
        .spawn()
        .unwrap();
    // Wait until both threads' commands run.
    let t = Instant::now();
    while pgids(&out.join("work")).len() < 2 {
        assert!(t.elapsed() < Duration::from_secs(60), "the commands did not start");
        std::thread::sleep(Duration::from_millis(50));
    }
    let groups = pgids(&out.join("work"));
    // SAFETY: sending SIGINT to our own child.
    unsafe {
        libc::kill(child.id() as i32, libc::SIGINT);
    }
    let t = Instant::now();
    let status = loop {
        if let Some(s) = child.try_wait().unwrap() {
            break s;
        }
        assert!(t.elapsed() < Duration::from_secs(20), "the run did not stop after Ctrl-C");
        std::thread::sleep(Duration::from_millis(50));
    };
    assert_eq!(status.code(), Some(130));
    for g in &groups {
        let t = Instant::now();
        while !live_in_group(*g).is_empty() {
            assert!(t.elapsed() < Duration::from_secs(5), "process group {g} left: {:?}", live_in_group(*g));
            std::thread::sleep(Duration::from_millis(50));
        }
    }
    // Nothing recorded as failed: the interrupted samples are simply missing.
    let records = std::fs::read_to_string(out.join("records/part-0-of-1.jsonl")).unwrap_or_default();
    assert!(!records.contains("\"failed\""), "{records}");
    let _ = std::fs::remove_dir_all(&base);
}
