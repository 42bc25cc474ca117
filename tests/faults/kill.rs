//! Kill/resume: the PaQuad study `studies/faults/kill.toml` (900 samples, two poses, a few
//! seconds) is killed with SIGKILL at seeded random moments, once before its first sample was
//! written, and resumed each time with `--resume`; the final tables must be bit-identical to
//! those of an uninterrupted run. On the partial directory, a resume with another study file or
//! another seed and a plain `run` without `--force` are refused (exit 2) and change nothing.

use std::path::Path;
use std::time::Duration;

use crate::common::{analysis_outputs, cmd, file_hashes, fresh, root};

const STUDY: &str = "studies/faults/kill.toml";

/// Complete records (lines ending in a newline) written so far.
fn n_records(dir: &Path) -> usize {
    std::fs::read_to_string(dir.join("records/part-0-of-1.jsonl")).map(|t| t.matches('\n').count()).unwrap_or(0)
}

/// splitmix64: the test's own seeded stream of kill moments.
fn splitmix(state: &mut u64) -> u64 {
    *state = state.wrapping_add(0x9E37_79B9_7F4A_7C15);
    let mut z = *state;
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

fn run(out: &Path, extra: &[&str]) -> std::process::Output {
    cmd().args(["run", STUDY, "--out", out.to_str().unwrap(), "--quiet"]).args(extra).output().unwrap()
}

#[test]
fn sigkill_at_random_moments_then_resume_gives_the_uninterrupted_tables() {
    let tmp = fresh("fault-kill");
    std::fs::create_dir_all(&tmp).unwrap();
    let full = tmp.join("full");
    let o = run(&full, &["--threads", "2"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let total = n_records(&full);
    assert_eq!(total, 900);

    let out = tmp.join("out");
    let mut rng = 20261214u64;
    // Delays in ms: 0 (before the first sample), then seeded random moments in the run.
    let mut delays = vec![0u64];
    delays.extend((0..5).map(|_| 30 + splitmix(&mut rng) % 1200));
    let mut counts = Vec::new();
    for (i, &ms) in delays.iter().enumerate() {
        let threads = if i % 2 == 0 { "2" } else { "1" };
        let mut child = cmd()
            .args(["run", STUDY, "--out", out.to_str().unwrap(), "--quiet", "--resume", "--threads", threads])
            .spawn()
            .unwrap();
        std::thread::sleep(Duration::from_millis(ms));
        child.kill().unwrap(); // SIGKILL
        let st = child.wait().unwrap();
        counts.push((ms, n_records(&out), st.code()));
        if i == 2 {
            // The partial directory refuses another study, another seed, and a plain run.
            let before = file_hashes(&out);
            let other_seed = tmp.join("other-seed.toml");
            std::fs::write(
                &other_seed,
                std::fs::read_to_string(root().join(STUDY)).unwrap().replace("seed = 5", "seed = 6"),
            )
            .unwrap();
            for (study, flag) in [
                ("studies/analytic/quadratic.toml", "--resume"),
                (other_seed.to_str().unwrap(), "--resume"),
                (STUDY, "--threads"),
            ] {
                let mut args = vec!["run", study, "--out", out.to_str().unwrap(), flag];
                if flag == "--threads" {
                    args.push("1");
                }
                let o = cmd().args(&args).output().unwrap();
                assert_eq!(o.status.code(), Some(2), "{study} {flag}: {}", String::from_utf8_lossy(&o.stderr));
                assert_eq!(file_hashes(&out), before, "{study} {flag} changed the directory");
            }
        }
    }
    eprintln!("kills (delay ms, complete records after the kill, exit code): {counts:?}");
    // The first kill came before any sample was written; at least two landed mid-run.
    assert_eq!(counts[0].1, 0, "{counts:?}");
    assert!(counts.iter().filter(|c| c.1 > 0 && c.1 < total && c.2.is_none()).count() >= 2, "{counts:?}");
    // The records never lose what an earlier kill had left.
    for w in counts.windows(2) {
        assert!(w[1].1 >= w[0].1, "{counts:?}");
    }
    let o = run(&out, &["--resume", "--threads", "2"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let (a, b) = (analysis_outputs(&full), analysis_outputs(&out));
    let tables: Vec<&String> = a.keys().collect();
    assert!(tables.len() >= 12, "{tables:?}");
    for k in tables {
        assert_eq!(a.get(k), b.get(k), "{k} differs after the kills and resumes");
    }
    let m: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("manifest.json")).unwrap()).unwrap();
    assert_eq!(m["n_missing"], 0);
    assert_eq!(m["n_points"], 900);
    assert_eq!(m["complete"], true);
    let _ = std::fs::remove_dir_all(&tmp);
}
