//! `paquad map` and `paquad sensitivity-preview` end to end (the real binary): files, columns,
//! determinism over thread counts, recorded unreachable points, bad input exit codes.

use std::path::{Path, PathBuf};
use std::process::Output;

use polars::prelude::*;

use crate::common::{fresh, paquad};

fn tmp(name: &str) -> PathBuf {
    fresh(&format!("map-cli-{name}"))
}

fn map(out: &Path, threads: &str, extra: &[&str]) -> Output {
    let o = out.to_str().unwrap();
    // z = 1.36 m: the default geometry reaches the whole +-40 deg grid at z = 1 m; here
    // alpha = +-30 deg needs q > 0.818 m.
    let mut a = vec![
        "map",
        "--z",
        "1.36",
        "--alpha-range",
        "-30,30",
        "--beta-range",
        "-10,10",
        "--step",
        "10",
        "--modes",
        "4",
        "--threads",
        threads,
        "--out",
        o,
    ];
    a.extend_from_slice(extra);
    paquad(&a)
}

#[test]
fn map_writes_tables_and_one_svg_per_mode_identically_for_any_thread_count() {
    let (d1, d2) = (tmp("t1"), tmp("t2"));
    let o1 = map(&d1, "1", &["--quiet"]);
    assert!(o1.status.success(), "{}", String::from_utf8_lossy(&o1.stderr));
    assert!(o1.stdout.is_empty(), "--quiet printed something");
    let o2 = map(&d2, "2", &[]);
    assert!(o2.status.success(), "{}", String::from_utf8_lossy(&o2.stderr));
    let csv1 = std::fs::read(d1.join("map.csv")).unwrap();
    assert_eq!(csv1, std::fs::read(d2.join("map.csv")).unwrap(), "CSV differs between 1 and 2 threads");

    // Parquet: the columns, grid order, radians = degrees, statuses.
    let df = ParquetReader::new(std::fs::File::open(d2.join("map.parquet")).unwrap()).finish().unwrap();
    let names: Vec<String> = df.get_column_names().iter().map(|s| s.to_string()).collect();
    let want = [
        "alpha_rad",
        "beta_rad",
        "alpha_deg",
        "beta_deg",
        "q_1",
        "q_2",
        "q_3",
        "q_4",
        "f1",
        "f2",
        "f3",
        "f4",
        "status",
        "error",
    ];
    assert_eq!(names, want);
    assert_eq!(df.height(), 7 * 3);
    let col = |n: &str| {
        let c = df.column(n).unwrap().f64().unwrap();
        (0..c.len()).map(|i| c.get(i)).collect::<Vec<_>>()
    };
    let (ad, bd, ar) = (col("alpha_deg"), col("beta_deg"), col("alpha_rad"));
    for i in 0..21 {
        assert_eq!(ad[i], Some(-30.0 + 10.0 * (i / 3) as f64));
        assert_eq!(bd[i], Some(-10.0 + 10.0 * (i % 3) as f64));
        assert!((ar[i].unwrap() - ad[i].unwrap().to_radians()).abs() < 1e-15);
    }
    let status: Vec<String> = {
        let c = df.column("status").unwrap().str().unwrap();
        (0..c.len()).map(|i| c.get(i).unwrap().to_string()).collect()
    };
    let f1 = col("f1");
    for i in 0..21 {
        // |alpha| = 30 deg is beyond the stroke at z = 1.36 m with the default geometry.
        let reachable = ad[i].unwrap().abs() < 25.0;
        assert_eq!(status[i], if reachable { "ok" } else { "unreachable" }, "row {i}");
        assert_eq!(f1[i].is_some(), reachable);
        if let Some(f) = f1[i] {
            assert!(f > 1.0 && f < 1e3);
        }
    }
    for k in 1..=4 {
        let svg = std::fs::read_to_string(d2.join(format!("f{k}.svg"))).unwrap();
        assert!(svg.starts_with("<svg") && svg.contains(&format!("f{k} (Hz)")) && svg.contains("alpha (deg)"));
    }
    assert!(!d2.join("f5.svg").exists());

    // The JSON summary counts the statuses.
    let j: serde_json::Value = serde_json::from_slice(&o2.stdout).unwrap();
    assert_eq!(j["points"], 21);
    assert_eq!(j["ok"], 15);
    assert_eq!(j["unreachable"], 6);
    assert_eq!(j["modes"].as_array().unwrap().len(), 4);
    let _ = std::fs::remove_dir_all(&d1);
    let _ = std::fs::remove_dir_all(&d2);
}

#[test]
fn map_set_changes_the_frequencies() {
    let (d0, d1) = (tmp("nominal"), tmp("set"));
    assert!(map(&d0, "2", &["--quiet"]).status.success());
    assert!(map(&d1, "2", &["--quiet", "--set", "h_ip2=0.40"]).status.success());
    assert_ne!(std::fs::read(d0.join("map.csv")).unwrap(), std::fs::read(d1.join("map.csv")).unwrap());
    let _ = std::fs::remove_dir_all(&d0);
    let _ = std::fs::remove_dir_all(&d1);
}

#[test]
fn map_bad_input_exits_2_with_a_message() {
    let d = tmp("bad");
    let o = d.to_str().unwrap();
    for args in [
        vec!["map", "--step", "0", "--out", o],
        vec!["map", "--step", "7", "--out", o],
        vec!["map", "--alpha-range", "10,-10", "--out", o],
        vec!["map", "--alpha-range", "abc", "--out", o],
        vec!["map", "--set", "bogus=1", "--out", o],
        vec!["map", "--modes", "0", "--out", o],
        vec!["map", "--threads", "0", "--out", o],
    ] {
        let out = paquad(&args);
        assert_eq!(out.status.code(), Some(2), "{args:?}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(err.trim().lines().count(), 1, "{args:?}: {err}");
    }
    let _ = std::fs::remove_dir_all(&d);
}
