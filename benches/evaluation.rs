//! Criterion benchmarks of one full PaQuad PM evaluation at pose I and of its stages:
//! build (inverse kinematics + frame model), reduce (assembly + constraint elimination) and
//! solve (lowest 6 eigenvalues of the reduced system, default route; and with shapes).

use criterion::{criterion_group, criterion_main, Criterion};
use paquad::mechanism::{build, evaluate, Mechanism, Pose};
use paquad::modal::{solve_system, Method, ModalOptions, ReducedSystem};
use std::hint::black_box;

fn evaluation(c: &mut Criterion) {
    let mech = Mechanism::default();
    let pose = Pose::new(1.0, 0.0, 0.0, 0.0);
    c.bench_function("evaluate (pose I, 6 modes)", |b| b.iter(|| evaluate(black_box(&mech), &[], pose, 6).unwrap()));
    c.bench_function("evaluate with h_ip2 override", |b| {
        b.iter(|| evaluate(black_box(&mech), &[("h_ip2", 0.38)], pose, 6).unwrap())
    });
    c.bench_function("stage: build (IK + frame model)", |b| b.iter(|| build(black_box(&mech), pose).unwrap()));
    let built = build(&mech, pose).unwrap();
    c.bench_function("stage: reduce (assemble + constraints)", |b| {
        b.iter(|| ReducedSystem::new(black_box(&built.model)).unwrap())
    });
    let sys = ReducedSystem::new(&built.model).unwrap();
    for (name, method, shapes) in [
        ("stage: solve auto, values", Method::Auto, false),
        ("stage: solve dense, values", Method::Dense, false),
        ("stage: solve shift-invert, values", Method::ShiftInvert, false),
        ("stage: solve auto, pairs", Method::Auto, true),
    ] {
        let opts = ModalOptions { n_modes: 6, want_shapes: shapes, method, max_rigid_modes: 0 };
        c.bench_function(name, |b| b.iter(|| solve_system(black_box(&sys), &opts).unwrap()));
    }
}

criterion_group!(benches, evaluation);
criterion_main!(benches);
