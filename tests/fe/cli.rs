//! `paquad frame` run as a binary: output on a reference case, Matrix Market export, and bad
//! inputs -> exit code 2 with a one-line message naming the problem (never a panic).

use crate::common::{cmd, data, temp};

#[test]
fn frame_prints_reference_frequencies() {
    let path = data("c_portal_pinned_column_spring_base.json");
    let out = cmd().args(["frame", path.to_str().unwrap(), "--modes", "8"]).output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let f: Vec<f64> = v["frequencies_hz"].as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect();
    let r: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap();
    let fref = r["reference"]["frequencies_hz"].as_array().unwrap();
    assert_eq!(f.len(), 8);
    for (a, b) in f.iter().zip(fref) {
        let b = b.as_f64().unwrap();
        assert!(((a - b) / b).abs() < 1e-6, "{a} vs {b}");
    }
    assert_eq!(v["n_free_dofs"], r["n_free_dofs"]);
    // default: 6 modes, ascending
    let out = cmd()
        .args(["frame", data("a_cantilever_4el.json").to_str().unwrap(), "--method", "shift-invert"])
        .output()
        .unwrap();
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let f: Vec<f64> = v["frequencies_hz"].as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect();
    assert_eq!(f.len(), 6);
    assert!(f.windows(2).all(|w| w[0] <= w[1]));
}

#[test]
fn export_writes_reduced_matrices() {
    let dir = temp("fe-export");
    let out = cmd()
        .args(["frame", data("a_cantilever_1el.json").to_str().unwrap(), "--export", dir.to_str().unwrap(), "--quiet"])
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    assert!(out.stdout.is_empty());
    for name in ["M_r.mtx", "K_r.mtx"] {
        let text = std::fs::read_to_string(dir.join(name)).unwrap();
        let (r, c, a) = paquad::io::matrix_market::read_dense(&text).unwrap();
        assert_eq!((r, c), (6, 6));
        // the 1-element cantilever tip: axial stiffness EA/L and mass rho A L/3 on dof 1
        let expect = if name == "K_r.mtx" { 2.1e11 * 0.0025 } else { 7800.0 * 0.0025 / 3.0 };
        assert!(((a[0] - expect) / expect).abs() < 1e-12, "{name}: {}", a[0]);
    }
    std::fs::remove_dir_all(&dir).ok();
}

fn bad(name: &str, text: &str, needle: &str) {
    let dir = temp("fe-bad");
    std::fs::create_dir_all(&dir).unwrap();
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    let out = cmd().args(["frame", p.to_str().unwrap()]).output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{name}: {err}");
    assert_eq!(err.trim_end().lines().count(), 1, "{name}: {err}");
    assert!(err.contains(name), "{name}: message does not name the file: {err}");
    assert!(err.contains(needle), "{name}: expected {needle:?} in {err}");
}

fn base_with(edit: impl Fn(&mut serde_json::Value)) -> String {
    let mut v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(data("a_cantilever_4el.json")).unwrap()).unwrap();
    edit(&mut v);
    v.to_string()
}

#[test]
fn bad_inputs_exit_2_with_one_line() {
    bad("malformed.json", "{\n \"nodes\": [\n  {\"id\": 1,,}\n", "line 3");
    bad("missing_node.json", &base_with(|v| v["elements"][0]["nodes"][1] = 77.into()), "missing node 77");
    bad("zero_length.json", &base_with(|v| v["nodes"][2]["xyz"] = serde_json::json!([0.0, 0.0, 0.0])), "zero-length");
    bad("neg_area.json", &base_with(|v| v["sections"]["sq50"]["A"] = (-1.0).into()), "A must be positive");
    bad("zero_iy.json", &base_with(|v| v["sections"]["sq50"]["Iy"] = 0.0.into()), "Iy must be positive");
    bad("vecxz.json", &base_with(|v| v["elements"][0]["vecxz"] = serde_json::json!([2.0, 0.0, 0.0])), "parallel");
    bad("unknown_mat.json", &base_with(|v| v["elements"][0]["material"] = "wood".into()), "unknown material");
    bad("unknown_sec.json", &base_with(|v| v["elements"][0]["section"] = "xx".into()), "unknown section");
    bad("neg_e.json", &base_with(|v| v["materials"]["steel"]["E"] = (-2.0).into()), "E must be positive");
    bad("zero_g.json", &base_with(|v| v["materials"]["steel"]["G"] = 0.0.into()), "G must be positive");
    bad("zero_rho.json", &base_with(|v| v["materials"]["steel"]["rho"] = 0.0.into()), "zero density");
    bad("dup.json", &base_with(|v| v["nodes"][1]["id"] = 1.into()), "duplicate node id 1");
    bad("bad_dof.json", &base_with(|v| v["fixed"][0]["dofs"] = serde_json::json!([7])), "dof 7");
    bad("wrong_type.json", &base_with(|v| v["nodes"][0]["xyz"] = "here".into()), "malformed JSON");
    bad(
        "slave_twice.json",
        &base_with(|v| {
            v["constraints"] = serde_json::json!([
            {"slave": 1001, "linear_form": [{"slave_dof": 1, "terms": [[1002, 1, 1.0]]}]},
            {"slave": 1001, "linear_form": [{"slave_dof": 1, "terms": [[1003, 1, 1.0]]}]}])
        }),
        "more than one constraint",
    );
    let out = cmd().args(["frame", "/nonexistent/frame.json"]).output().unwrap();
    assert_eq!(out.status.code(), Some(2));
}

#[test]
fn mechanism_is_a_numerical_failure_not_a_panic() {
    // free-free cantilever: 6 zero modes not allowed -> exit 1; allowed -> success
    let text = base_with(|v| v["fixed"] = serde_json::json!([]));
    let p = temp("fe-free").with_extension("json");
    std::fs::write(&p, text).unwrap();
    let out = cmd().args(["frame", p.to_str().unwrap()]).output().unwrap();
    assert_eq!(out.status.code(), Some(1), "{}", String::from_utf8_lossy(&out.stderr));
    assert!(String::from_utf8_lossy(&out.stderr).contains("zero-stiffness"));
    let out = cmd().args(["frame", p.to_str().unwrap(), "--rigid-modes", "6", "--modes", "7"]).output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    std::fs::remove_file(&p).ok();
}
