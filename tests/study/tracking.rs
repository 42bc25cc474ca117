//! Responses that follow the modes (issue #12, section 1), end to end: an analytic system whose
//! two lowest modes cross exactly inside the design box (tracked responses are fitted exactly
//! by the order that generated them, the sorted ones are not, the report flags the swap, the
//! series system lies within its bounds), a PaQuad study through the binary, and the
//! expression model refusing to track.

use std::sync::atomic::AtomicBool;
use std::sync::Arc;

use faer::sparse::{SparseColMat, Triplet};
use faer::Mat;
use paquad::models::tracking::{ModalResponse, Modes, TrackedModel, TrackingSpec};
use paquad::models::{
    BuildContext, EvalError, KnownParameters, Model, ModelConfigError, ModelSetup, ParameterInfo, TrackingPlan,
};
use paquad::study::config::{StudyConfig, StudyModel};
use paquad::study::results::{run, RunOptions};

use crate::common::{csv, fresh, num, paquad};

/// Three DoFs, M = diag(2, 1, 1): mode a (10 + a Hz, shape e1 turned towards e3 by 0.1 a),
/// mode b (10 + b Hz, shape e2), mode c (30 Hz, the spare). At a = b they cross exactly; no
/// coupling, so each tracked frequency is exactly linear in (a, b).
struct Crossing;

impl Model for Crossing {
    fn response_names(&self) -> Vec<String> {
        Vec::new()
    }
    fn evaluate(&self, _x: &[f64]) -> Result<Vec<f64>, EvalError> {
        Ok(Vec::new())
    }
    fn modes(&self, x: &[f64], reference: bool) -> Result<Vec<Modes>, EvalError> {
        let (a, b) = (x[0], x[1]);
        let t = 0.1 * a;
        let s2 = std::f64::consts::FRAC_1_SQRT_2;
        // M-orthonormal shapes of the three modes (columns of the 3 x 3 matrix)
        let shape = |k: usize| -> [f64; 3] {
            match k {
                0 => [t.cos() * s2, 0.0, t.sin()],
                1 => [0.0, 1.0, 0.0],
                _ => [-t.sin() * s2, 0.0, t.cos()],
            }
        };
        let f = [10.0 + a, 10.0 + b, 30.0];
        let mut idx = vec![0usize, 1, 2];
        idx.sort_by(|&i, &j| f[i].total_cmp(&f[j]));
        let vectors = Mat::from_fn(3, 3, |r, c| shape(idx[c])[r]);
        let mass = reference.then(|| {
            let t = [Triplet::new(0, 0, 2.0), Triplet::new(1, 1, 1.0), Triplet::new(2, 2, 1.0)];
            SparseColMat::try_new_from_triplets(3, 3, &t).unwrap()
        });
        Ok(vec![Modes { frequencies_hz: idx.iter().map(|&i| f[i]).collect(), vectors, mass, families: None }])
    }
}

const NAMES: [&str; 6] = ["f1", "f2", "mode1", "mode2", "cluster1_mean", "cluster1_spread"];

#[derive(Debug)]
struct CrossingSetup;

impl CrossingSetup {
    fn tracked(&self, parameters: &[(String, f64)]) -> Result<TrackedModel, ModelConfigError> {
        let spec = TrackingSpec { modes: 3, cluster_gap: 0.15, min_mac: 0.8, reference: Vec::new() };
        let responses = NAMES.iter().map(|n| (n.to_string(), 0, ModalResponse::parse(n).unwrap())).collect();
        let x0: Vec<f64> = parameters.iter().map(|p| p.1).collect();
        TrackedModel::new(Box::new(Crossing), spec, responses, &x0).map_err(|e| ModelConfigError::model("responses", e))
    }
}

impl ModelSetup for CrossingSetup {
    fn kind(&self) -> &'static str {
        "crossing"
    }
    fn response_names(&self) -> Vec<String> {
        NAMES.iter().map(|s| s.to_string()).collect()
    }
    fn known_parameters(&self) -> Option<KnownParameters> {
        None
    }
    fn parameter_info(&self, _name: &str) -> ParameterInfo {
        ParameterInfo::default()
    }
    fn check(&self, _p: &[(String, f64)]) -> Result<(), ModelConfigError> {
        Ok(())
    }
    fn build(&self, p: &[(String, f64)], _ctx: &BuildContext) -> Result<Box<dyn Model>, ModelConfigError> {
        Ok(Box::new(self.tracked(p)?))
    }
    fn tracking(&self, p: &[(String, f64)]) -> Result<Option<TrackingPlan>, ModelConfigError> {
        Ok(Some(self.tracked(p)?.plan().clone()))
    }
}

/// The study: a, b uniform on [-1, 1], nominal (0.5, -0.5), so reference mode 1 is mode b
/// (9.5 Hz) and mode 2 is mode a (10.5 Hz); f_allow 9.2 Hz.
const STUDY: &str = r#"
[study]
name = "crossing"
seed = 5
[model]
kind = "expression"
responses = { f1 = "a + b" }
[parameters.overrides.a]
lower = -1.0
upper = 1.0
nominal = 0.5
[parameters.overrides.b]
lower = -1.0
upper = 1.0
nominal = -0.5
[design]
train_size = [40, 60]
validation_size = [40, 40]
[surrogate]
orders = [1, 2]
[reliability]
response = "f1"
allowable = 9.2
monte_carlo = 100000
"#;

#[test]
fn tracked_responses_are_exact_sorted_ones_kinked_and_the_series_system_bounded() {
    let mut cfg = StudyConfig::parse(std::path::Path::new("crossing.toml"), STUDY).unwrap();
    cfg.model = StudyModel(Arc::new(CrossingSetup));
    cfg.responses = NAMES.iter().map(|s| s.to_string()).collect();
    let dir = fresh("tracking-crossing");
    let opts = RunOptions {
        out: dir.clone(),
        threads: 2,
        force: false,
        resume: false,
        shard: (0, 1),
        spill: Default::default(),
    };
    run(&cfg, &opts, &paquad::io::progress::Silent, &AtomicBool::new(false)).unwrap();

    let (_, acc) = csv(&dir.join("accuracy.csv"));
    let rs = |resp: &str, order: u8| {
        acc.iter().find(|r| r["response"] == resp && r["order"] == order.to_string()).map(|r| num(r, "RS")).unwrap()
    };
    // Tracked: exactly linear, so order 1 fits to rounding; the cluster mean 10 + (a + b)/2 too.
    for r in ["mode1", "mode2", "cluster1_mean"] {
        assert!(rs(r, 1) > 1.0 - 1e-12, "{r}: RS {}", rs(r, 1));
    }
    // Sorted: min and max of the two lines, kinked on a = b: no order fits them exactly.
    for r in ["f1", "f2"] {
        assert!(rs(r, 1) < 0.99 && rs(r, 2) < 0.999, "{r}: RS {} {}", rs(r, 1), rs(r, 2));
    }
    // mode1 follows mode b: 10 + b (coded variables are the physical ones on [-1, 1]).
    let (_, co) = csv(&dir.join("coefficients.csv"));
    let c = |term: &str| {
        co.iter()
            .find(|r| r["response"] == "mode1" && r["order"] == "1" && r["term"] == term)
            .map(|r| num(r, "coefficient"))
            .unwrap()
    };
    assert!((c("1") - 10.0).abs() < 1e-9 && c("a").abs() < 1e-9 && (c("b") - 1.0).abs() < 1e-9);

    // The swap: f1 and f2 exchange their modes where a < b... f1 is mode b at the reference,
    // and mode a wherever a < b.
    let (_, samples) = csv(&dir.join("samples.csv"));
    let swapped = samples.iter().filter(|r| num(r, "a") < num(r, "b")).count();
    assert!(swapped > 0);
    let (_, tr) = csv(&dir.join("tracking.csv"));
    let f1 = tr.iter().find(|r| r["response"] == "f1").unwrap();
    assert_eq!(num(f1, "swaps_upper") as usize, swapped);
    assert_eq!(f1["kinked"], "true");
    let gap = samples.iter().map(|r| (num(r, "a") - num(r, "b")).abs()).fold(f64::INFINITY, f64::min);
    assert!((num(f1, "min_gap_upper_hz") - gap).abs() < 1e-9);
    // The MAC of each assignment: cos^2 of the shape's turn (0.1 (a - a0)), and the column.
    for r in &samples {
        let m = num(r, "mac_min");
        assert!(m > 0.97 && m <= 1.0, "{m}");
    }
    let report = std::fs::read_to_string(dir.join("report.md")).unwrap();
    assert!(report.contains("**Warning: f1 is kinked**"), "{report}");
    assert!(report.contains("## Series system"), "{report}");
    // ... and among the analysis' typed warnings (report.md's "## Warnings", the terminal).
    let warnings = report.split("## Warnings").nth(1).unwrap_or("").split("\n## ").next().unwrap_or("");
    assert!(
        warnings.contains(&format!("f1 is kinked: it swapped order with a neighbouring mode in {swapped} of")),
        "{report}"
    );

    // Series system: P_f = 1 - (1 - 0.1)^2 = 0.19 on the exact surfaces, within the bounds.
    let (_, se) = csv(&dir.join("series_reliability.csv"));
    let row = |item: &str| se.iter().find(|r| r["item"] == item).unwrap();
    let sys = num(row("system_monte_carlo"), "pf_monte_carlo");
    assert!((sys - 0.19).abs() < 4.0 * (0.19f64 * 0.81 / 1e5).sqrt(), "{sys}");
    let b = row("bounds_monte_carlo");
    assert!(num(b, "pf_low") <= sys && sys <= num(b, "pf_high"));
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn the_expression_model_refuses_to_track() {
    let dir = fresh("tracking-expression");
    std::fs::create_dir_all(&dir).unwrap();
    let study = dir.join("s.toml");
    let text = "[study]\nname = \"e\"\nseed = 1\n[model]\nkind = \"expression\"\nresponses = { y = \"a\" }\n\
                [model.tracking]\nmodes = 4\n[parameters.overrides.a]\nlower = 0\nupper = 1\n";
    std::fs::write(&study, text).unwrap();
    let o = paquad(&["run", study.to_str().unwrap(), "--out", dir.join("out").to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(err.trim().lines().count(), 1, "{err}");
    assert!(err.contains("s.toml:7: [model.tracking] the expression model gives no mode shapes"), "{err}");
    assert!(!dir.join("out").exists());
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_paquad_study_tracks_the_lateral_pair_and_flags_the_swap() {
    let dir = fresh("tracking-paquad");
    std::fs::create_dir_all(&dir).unwrap();
    let smoke = std::fs::read_to_string(crate::common::root().join("studies/smoke.toml")).unwrap();
    let text = smoke.replace(
        "responses = [\"f1\", \"f2\"]",
        "responses = [\"f1\", \"f2\", \"mode1\", \"mode2\", \"cluster1_mean\", \"lateral2\"]",
    );
    assert_ne!(text, smoke);
    let study = dir.join("smoke-tracked.toml");
    std::fs::write(&study, text).unwrap();
    let out = dir.join("out");
    let o = paquad(&["run", study.to_str().unwrap(), "--out", out.to_str().unwrap(), "--quiet"]);
    crate::common::ok(&o);
    let report = std::fs::read_to_string(out.join("report.md")).unwrap();
    assert!(report.contains("| 1 | 47.6446 | lateral | cluster1 | yes |"), "{report}");
    assert!(report.contains("**Warning: f1 is kinked**"), "{report}");
    let (_, tr) = csv(&out.join("tracking.csv"));
    assert!(num(&tr[0], "swaps_upper") > 0.0);
    // lateral2 is mode2 (the nominal design's second mode is lateral)
    let (head, samples) = csv(&out.join("samples.csv"));
    assert!(head.contains(&"mac_min".to_string()) && head.contains(&"mac_mode2".to_string()));
    for r in &samples {
        assert_eq!(r["lateral2"], r["mode2"]);
        // the cluster mean is the mean of the two lowest modes, whichever is which
        let mean = 0.5 * (num(r, "f1") + num(r, "f2"));
        assert!((num(r, "cluster1_mean") - mean).abs() < 1e-9 * mean);
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_reference_away_from_the_nominal_design_renames_the_modes() {
    let nominal = [("a".to_string(), 0.5), ("b".to_string(), -0.5)];
    let spec = TrackingSpec {
        modes: 3,
        cluster_gap: 0.0,
        min_mac: 0.8,
        reference: vec![("a".into(), -0.5), ("b".into(), 0.5)],
    };
    assert_eq!(spec.reference_point(&nominal).unwrap(), vec![-0.5, 0.5]);
    let bad = TrackingSpec { reference: vec![("c".into(), 1.0)], ..spec.clone() };
    assert!(bad.reference_point(&nominal).unwrap_err().contains("\"c\" is not a varied parameter"));
    let x0 = spec.reference_point(&nominal).unwrap();
    let responses =
        ["f1", "mode1", "mode2"].iter().map(|n| (n.to_string(), 0, ModalResponse::parse(n).unwrap())).collect();
    let m = TrackedModel::new(Box::new(Crossing), spec, responses, &x0).unwrap();
    // At (-0.5, 0.5) mode a (9.5 Hz) is the lowest: mode1 follows a, mode2 follows b.
    let y = m.evaluate(&[0.2, 0.7]).unwrap();
    assert_eq!(y, vec![10.2, 10.2, 10.7]);
    let y = m.evaluate(&[0.9, -0.3]).unwrap();
    assert_eq!(y, vec![9.7, 10.9, 9.7]);
}
