//! `paquad bench --json`: the shape of the report (never a time).

use crate::common::paquad;

#[test]
fn bench_json_has_the_documented_keys() {
    let out = paquad(&["bench", "--evaluations", "6", "--threads", "2", "--seed", "7", "--json"]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let j: serde_json::Value = serde_json::from_slice(&out.stdout).expect("JSON on stdout");
    for k in [
        "seconds_per_evaluation",
        "wall_seconds",
        "evaluations_per_second",
        "median_seconds_per_evaluation",
        "mean_f1_hz",
    ] {
        let v = j[k].as_f64().unwrap_or_else(|| panic!("{k} missing or not a number"));
        assert!(v.is_finite() && v > 0.0, "{k} = {v}");
    }
    assert_eq!(j["evaluations"], 6);
    assert_eq!(j["threads"], 2);
    assert_eq!(j["failed"], 0);
    assert_eq!(j["seed"], 7);
    assert!(j["n_free_dofs"].as_u64().unwrap() > 100);
}

#[test]
fn bench_parameter_sets_depend_on_the_seed_only() {
    let run = |seed: &str, threads: &str| {
        let out = paquad(&["bench", "--evaluations", "4", "--threads", threads, "--seed", seed, "--json"]);
        assert!(out.status.success());
        let j: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
        j["mean_f1_hz"].as_f64().unwrap()
    };
    let a = run("3", "1");
    assert_eq!(a, run("3", "2"), "same seed, other thread count: other parameter sets");
    assert_ne!(a, run("4", "1"), "another seed gave the same parameter sets");
}

#[test]
fn bench_bad_input_exits_2() {
    for args in [
        vec!["bench", "--evaluations", "0"],
        vec!["bench", "--threads", "0"],
        vec!["bench", "--spread", "1.5"],
        vec!["bench", "--pose", "1,0"],
    ] {
        let out = paquad(&args);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {}", String::from_utf8_lossy(&out.stderr));
    }
}
