//! The per-study start of the shift-invert Lanczos (`modal::WarmStart`, built from the nominal
//! design's modes): the frequencies agree with the cold start to 1e-10 relative over random
//! designs of a +-10 % study, nothing is missed (Sturm count), and a study model's results are
//! bit-identical whatever the thread, the evaluation order or what was evaluated before.

use paquad::mechanism::{evaluate_with, evaluate_with_start, reduced_system, warm_start, EvalOptions, Mechanism, Pose};
use paquad::modal::lanczos::ShiftInvert;
use paquad::modal::Method;
use paquad::models::paquad::{PaquadConfig, PaquadModel};
use paquad::models::Model;

fn poses() -> [Pose; 2] {
    [Pose::new(1.0, 0.0, 0.0, 0.0), Pose::new(0.85, 0.3, -0.2, 1.0)]
}

#[test]
fn warm_start_agrees_with_the_cold_start_and_misses_nothing() {
    let mech = Mechanism::default();
    let opts = EvalOptions { n_modes: 6, want_shapes: false, method: Method::ShiftInvert };
    for pose in poses() {
        let warm = warm_start(&mech, pose, 6).unwrap();
        let mut si = ShiftInvert::new();
        for d in paquad::workbench::bench::random_designs(&mech, 40, 7, 0.1) {
            let names: Vec<(&str, f64)> =
                paquad::mechanism::params::TABLE3.iter().zip(&d).map(|(p, &v)| (p.name, v)).collect();
            let cold = evaluate_with(&mech, &names, pose, opts).unwrap().frequencies_hz;
            let fast = evaluate_with_start(&mech, &names, pose, opts, Some(&warm)).unwrap().frequencies_hz;
            for (a, b) in cold.iter().zip(&fast) {
                assert!(((a - b) / a).abs() <= 1e-10, "{pose:?}: {a} vs {b}");
            }
            // Sylvester: exactly 6 eigenvalues below just above the sixth found
            let m = mech.with_design(&names).unwrap();
            let sys = reduced_system(&m, pose).unwrap();
            let l6 = (2.0 * std::f64::consts::PI * fast[5]).powi(2);
            assert_eq!(si.count_below(&sys.k, &sys.m, l6 * (1.0 + 1e-6)).unwrap(), 6);
        }
    }
}

#[test]
fn warm_start_of_the_wrong_size_is_ignored() {
    let mech = Mechanism::default();
    let pose = poses()[0];
    let sys = reduced_system(&mech, pose).unwrap();
    let bad = paquad::modal::WarmStart {
        vector: vec![1.0; sys.n() + 3],
        block: vec![1.0; 8 * (sys.n() + 3)],
        shift: 1.0,
        gap_shift: 1.0,
        gap_nev: 6,
    };
    let mut si = ShiftInvert::new();
    let a = si.eigen(&sys.k, &sys.m, 6, false, 6).unwrap().values;
    let b = si.eigen_from(&sys.k, &sys.m, 6, false, 6, Some(&bad)).unwrap().values;
    assert_eq!(a, b);
}

#[test]
fn study_model_results_are_bit_identical_across_threads_and_order() {
    let cfg = PaquadConfig {
        poses: poses().to_vec(),
        frequencies: vec![1, 2, 3, 4, 5, 6],
        varied: (0..20).collect(),
        base: std::array::from_fn(|i| paquad::mechanism::params::TABLE3[i].mean),
        mechanism: Mechanism::default(),
    };
    let model = PaquadModel::new(cfg);
    let designs = paquad::workbench::bench::random_designs(&Mechanism::default(), 12, 3, 0.1);
    let bits = |order: Vec<usize>| -> Vec<(usize, Vec<u64>)> {
        let mut out: Vec<(usize, Vec<u64>)> = order
            .into_iter()
            .map(|i| (i, model.evaluate(&designs[i]).unwrap().iter().map(|f| f.to_bits()).collect()))
            .collect();
        out.sort();
        out
    };
    let forward = bits((0..12).collect());
    let backward = bits((0..12).rev().collect());
    assert_eq!(forward, backward);
    // two threads, interleaved halves
    let (a, b) = std::thread::scope(|s| {
        let h1 = s.spawn(|| bits((0..12).filter(|i| i % 2 == 0).collect()));
        let h2 = s.spawn(|| bits((0..12).filter(|i| i % 2 == 1).collect()));
        (h1.join().unwrap(), h2.join().unwrap())
    });
    let mut both: Vec<_> = a.into_iter().chain(b).collect();
    both.sort();
    assert_eq!(forward, both);
}
