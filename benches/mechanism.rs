//! Criterion benchmark of one full PaQuad evaluation (kinematics, build, assembly, constraint
//! elimination, lowest 6 modes) at pose I, by eigen route, and with the per-study warm start
//! (what a study's evaluations do).

use criterion::{criterion_group, criterion_main, Criterion};
use paquad::mechanism::{
    build, evaluate, evaluate_with, evaluate_with_start, warm_start, EvalOptions, Mechanism, Pose,
};
use paquad::modal::Method;

fn bench(c: &mut Criterion) {
    faer::set_global_parallelism(faer::Par::Seq);
    let m = Mechanism::default();
    let pose = Pose::new(1.0, 0.0, 0.0, 0.0);
    c.bench_function("build_only", |b| b.iter(|| build(&m, pose).unwrap()));
    c.bench_function("evaluate_shift_invert", |b| b.iter(|| evaluate(&m, &[], pose, 6).unwrap()));
    let warm = warm_start(&m, pose, 6).unwrap();
    let opts = EvalOptions { n_modes: 6, want_shapes: false, method: Method::ShiftInvert };
    c.bench_function("evaluate_shift_invert_warm_start", |b| {
        b.iter(|| evaluate_with_start(&m, &[], pose, opts, Some(&warm)).unwrap())
    });
    c.bench_function("evaluate_dense", |b| {
        b.iter(|| {
            evaluate_with(&m, &[], pose, EvalOptions { n_modes: 6, want_shapes: false, method: Method::Dense }).unwrap()
        })
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);
