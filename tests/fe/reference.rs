//! Every reference frame in tests/data reproduces all of its `reference.frequencies_hz`
//! (OpenSees + an independent implementation, torsional inertia rho*Ip) to 1e-6 relative,
//! by both eigen routes.

use std::path::PathBuf;

use paquad::io::frame_json::read_frame;
use paquad::modal::{solve, Method, ModalOptions};

use crate::common::root;

fn cases() -> Vec<PathBuf> {
    let dir = root().join("tests/data");
    let mut v: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| {
            p.extension().is_some_and(|e| e == "json")
                && !p.file_name().unwrap().to_string_lossy().starts_with("CONVENTIONS")
        })
        .collect();
    v.sort();
    assert!(v.len() >= 6, "reference cases missing in {}", dir.display());
    v
}

fn reference(path: &PathBuf) -> (Vec<f64>, usize) {
    let v: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap();
    let f = v["reference"]["frequencies_hz"].as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect();
    (f, v["n_free_dofs"].as_u64().unwrap() as usize)
}

#[test]
fn reference_frames_match_to_1e_6() {
    let mut report = Vec::new();
    for path in cases() {
        let model = read_frame(&path).unwrap();
        let (fref, nfree) = reference(&path);
        for method in [Method::Dense, Method::ShiftInvert] {
            let opts = ModalOptions { n_modes: fref.len(), method, ..Default::default() };
            let r = solve(&model, &opts).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
            assert_eq!(r.n_free_dofs, nfree, "{}", path.display());
            assert_eq!(r.frequencies_hz.len(), fref.len());
            let worst = r.frequencies_hz.iter().zip(&fref).map(|(a, b)| ((a - b) / b).abs()).fold(0.0, f64::max);
            report.push(format!(
                "{:45} {:12?} n_free={:4} worst rel err {:.2e}",
                path.file_name().unwrap().to_string_lossy(),
                method,
                nfree,
                worst
            ));
            assert!(
                worst < 1e-6,
                "{} {method:?}: worst relative error {worst:e}\n got {:?}\n ref {:?}",
                path.display(),
                r.frequencies_hz,
                fref
            );
        }
    }
    println!("{}", report.join("\n"));
}
