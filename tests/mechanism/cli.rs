//! `paquad ik` and `paquad freq` through the real binary: output keys, bad input -> exit 2.

use crate::common::temp;

/// Exit code, stdout and stderr of paquad run with `args`.
fn paquad(args: &[&str]) -> (i32, String, String) {
    let o = crate::common::paquad(args);
    (
        o.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&o.stdout).into(),
        String::from_utf8_lossy(&o.stderr).into(),
    )
}

#[test]
fn ik_prints_actuators_matching_the_library() {
    let (code, out, err) = paquad(&["ik", "--pose", "1,0,pi/12,0"]);
    assert_eq!(code, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    let q: Vec<f64> = v["actuators_m"].as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect();
    let lib = paquad::mechanism::Mechanism::default()
        .kinematics()
        .solve(paquad::kinematics::Pose::new(1.0, 0.0, std::f64::consts::PI / 12.0, 0.0))
        .unwrap();
    for i in 0..4 {
        assert_eq!(q[i], lib.q[i]);
    }
    assert!(v["d_points"].as_array().unwrap().len() == 4);
}

#[test]
fn ik_bad_input_exits_2_with_one_line() {
    for args in [
        vec!["ik", "--pose", "1,0,0"],
        vec!["ik", "--pose", "1,x,0,0"],
        vec!["ik", "--pose", "3,0,0,0"],
        vec!["ik", "--pose", "1,0,0,0", "--mechanism", "/nonexistent.toml"],
    ] {
        let (code, _, err) = paquad(&args);
        assert_eq!(code, 2, "{args:?}: {err}");
        assert_eq!(err.trim().lines().count(), 1, "{err}");
    }
    let (_, _, err) = paquad(&["ik", "--pose", "3,0,0,0"]);
    assert!(err.contains("limb"), "{err}");
}

#[test]
fn freq_prints_frequencies_and_set_changes_them() {
    let (code, out, err) = paquad(&["freq", "--pose", "1,0,0,0", "--modes", "4", "--json"]);
    assert_eq!(code, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    let f: Vec<f64> = v["frequencies_hz"].as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect();
    assert_eq!(f.len(), 4);
    assert!(f.windows(2).all(|w| w[0] <= w[1]) && f[0] > 1.0);
    assert_eq!(v["actuators_m"].as_array().unwrap().len(), 4);
    let (code, out2, _) = paquad(&["freq", "--pose", "1,0,0,0", "--modes", "4", "--set", "h_ip2=0.40"]);
    assert_eq!(code, 0);
    let v2: serde_json::Value = serde_json::from_str(&out2).unwrap();
    assert_ne!(v["frequencies_hz"], v2["frequencies_hz"]);
}

#[test]
fn freq_bad_input_exits_2_naming_it() {
    let (code, _, err) = paquad(&["freq", "--pose", "1,0,0,0", "--set", "h_ipX=0.4"]);
    assert_eq!(code, 2);
    assert!(err.contains("h_ipX"), "{err}");
    let (code, _, err) = paquad(&["freq", "--pose", "1,0,0,0", "--set", "h_ip2=-1"]);
    assert_eq!(code, 2);
    assert!(err.contains("h_ip2"), "{err}");
    let dir = temp("mech");
    std::fs::create_dir_all(&dir).unwrap();
    let bad = dir.join("bad.toml");
    let text = paquad::mechanism::file::DEFAULT_TOML.replace("[stiffness]", "[stiffness]\nbogus_key = 1.0");
    std::fs::write(&bad, text).unwrap();
    let (code, _, err) = paquad(&["freq", "--pose", "1,0,0,0", "--mechanism", bad.to_str().unwrap()]);
    assert_eq!(code, 2);
    assert!(err.contains("bogus_key"), "{err}");
    let text = paquad::mechanism::file::DEFAULT_TOML.replace("mesh = 1 ", "mesh = 0 ");
    std::fs::write(&bad, text).unwrap();
    let (code, _, err) = paquad(&["freq", "--pose", "1,0,0,0", "--mechanism", bad.to_str().unwrap()]);
    assert_eq!(code, 2);
    assert!(err.contains("options.mesh"), "{err}");
    // --export writes symmetric Matrix Market files.
    let (code, _, err) = paquad(&["freq", "--pose", "1,0,0,0", "--export", dir.to_str().unwrap(), "--quiet"]);
    assert_eq!(code, 0, "{err}");
    let k = std::fs::read_to_string(dir.join("K.mtx")).unwrap();
    assert!(k.starts_with("%%MatrixMarket"));
    std::fs::remove_dir_all(&dir).ok();
}
