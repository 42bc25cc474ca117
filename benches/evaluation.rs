//! Criterion benchmarks of one full PaQuad PM evaluation at pose I and of its stages:
//! build (inverse kinematics + frame model), reduce (assembly + constraint elimination),
//! solve (lowest 6 eigenvalues of the reduced system, by route; and with shapes), and the
//! parts of the shift-invert route: AMD ordering, `L D L^T` analysis and factorization, one
//! solve with the factor, one product with M, a Sturm count, the Lanczos iteration.
//!
//! Run: `cargo bench --bench evaluation` (add `-- stage` for the stages only).

use criterion::{criterion_group, criterion_main, Criterion};
use paquad::mechanism::{build, evaluate, evaluate_with_start, warm_start, EvalOptions, Mechanism, Pose};
use paquad::modal::evaluator::Evaluator;
use paquad::modal::lanczos::{matvec_symmetric, ShiftInvert};
use paquad::modal::ldl::{amd, Ldl};
use paquad::modal::{solve_system, Method, ModalOptions, ReducedSystem};
use std::hint::black_box;

fn evaluation(c: &mut Criterion) {
    faer::set_global_parallelism(faer::Par::Seq);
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
    // the parts of the shift-invert route, as `mechanism::evaluate` calls it (6 modes, 6 zero
    // modes allowed, so the shift -1e-8 max K_ii/M_ii)
    let (k, m) = (&sys.k, &sys.m);
    let mut si = ShiftInvert::new();
    si.eigen(k, m, 6, false, 6).unwrap();
    let steps = si.last_steps;
    c.bench_function(&format!("stage: shift-invert eigen (6 pairs, {steps} steps, cached ordering)"), |b| {
        b.iter(|| si.eigen(black_box(k), m, 6, false, 6).unwrap())
    });
    c.bench_function("stage: AMD ordering (uncached)", |b| b.iter(|| amd(black_box(k.symbolic()))));
    let perm = amd(k.symbolic());
    let mut ldl = Ldl::new();
    ldl.set_perm(&perm);
    c.bench_function("stage: LDL^T analysis", |b| b.iter(|| ldl.analyze(black_box(k), m)));
    ldl.analyze(k, m);
    c.bench_function("stage: LDL^T numeric (K + tau M)", |b| {
        b.iter(|| assert!(ldl.factor_combination(black_box(k), m, 1.0, 1e-3)))
    });
    let n = sys.n();
    let mut x: Vec<f64> = (0..n).map(|i| (i as f64).sin()).collect();
    let mut work = Vec::new();
    c.bench_function("stage: one LDL^T solve", |b| b.iter(|| ldl.solve_in_place(black_box(&mut x), &mut work)));
    let m_nz = paquad::modal::lanczos::drop_zeros(m);
    let mut y = vec![0.0; n];
    c.bench_function("stage: one product with M", |b| {
        b.iter(|| {
            matvec_symmetric(black_box(&m_nz), black_box(&x), &mut y);
            black_box(&y);
        })
    });
    let mu = 1.1 * si.eigen(k, m, 6, false, 6).unwrap().values[5];
    c.bench_function("stage: Sturm count", |b| b.iter(|| si.count_below(black_box(k), m, mu).unwrap()));
    fast_route(c, &mech, pose, &built.model);
}

/// The stages of the fast route.
fn fast_route(c: &mut Criterion, mech: &Mechanism, pose: Pose, model: &paquad::fe::FrameModel) {
    let warm = warm_start(mech, pose, 6).unwrap();
    let opts = EvalOptions { n_modes: 6, want_shapes: false, method: Method::ShiftInvert };
    c.bench_function("fast: evaluate with the warm start (pose I, 6 modes)", |b| {
        b.iter(|| evaluate_with_start(black_box(mech), &[], pose, opts, Some(&warm)).unwrap())
    });
    c.bench_function("fast: evaluate with h_ip2 override, warm start", |b| {
        b.iter(|| evaluate_with_start(black_box(mech), &[("h_ip2", 0.38)], pose, opts, Some(&warm)).unwrap())
    });
    let mo = ModalOptions { n_modes: 6, want_shapes: false, method: Method::ShiftInvert, max_rigid_modes: 6 };
    let mut ev = Evaluator::new();
    c.bench_function("fast: modal solve (reduce + eigen, warm start)", |b| {
        b.iter(|| ev.solve(black_box(model), &mo, Some(&warm)).unwrap())
    });
    let mo_shapes = ModalOptions { want_shapes: true, ..mo };
    c.bench_function("fast: modal solve with shapes", |b| {
        b.iter(|| ev.solve(black_box(model), &mo_shapes, Some(&warm)).unwrap())
    });
    let steps = {
        ev.solve(model, &mo, Some(&warm)).unwrap();
        ev.last_steps
    };
    c.bench_function("fast: reduce stage (T, plan cached, K_r and M_r)", |b| {
        b.iter(|| ev.reduce_stage(black_box(model)).unwrap())
    });
    // the reduce stage's parts: validation, T, the element blocks' upper triangles
    let map = paquad::fe::DofMap::new(model).unwrap();
    c.bench_function("fast: reduce sub-stage: validate", |b| b.iter(|| black_box(model).validate().unwrap()));
    c.bench_function("fast: reduce sub-stage: T (Reduction::new)", |b| {
        b.iter(|| paquad::fe::Reduction::new(black_box(model), &map).unwrap())
    });
    let (mut f, mut ek, mut em) = (vec![0.0; map.n_dofs()], Vec::new(), Vec::new());
    c.bench_function("fast: reduce sub-stage: element blocks (assemble_upper)", |b| {
        b.iter(|| {
            ek.clear();
            em.clear();
            paquad::fe::assemble::assemble_upper(black_box(model), &map, &mut f, &mut ek, &mut em).unwrap();
        })
    });
    c.bench_function("fast: reduce stage, plan built (new evaluator)", |b| {
        b.iter(|| Evaluator::new().reduce_stage(black_box(model)).unwrap())
    });
    let n = ev.reduce_stage(model).unwrap();
    let (nnz_a, nnz_l, pushes) = ev.nnz();
    eprintln!("fast route: {pushes} additions into K_r, M_r per evaluation");
    c.bench_function(&format!("fast: one LDL^T factorization (n {n}, nnz(A) {nnz_a}, nnz(L) {nnz_l})"), |b| {
        b.iter(|| assert!(ev.factor_stage(black_box(1e-3))))
    });
    let mut x: Vec<f64> = (0..n).map(|i| (i as f64).sin()).collect();
    c.bench_function("fast: one LDL^T solve", |b| b.iter(|| ev.solve_stage(black_box(&mut x))));
    let mut y = vec![0.0; n];
    c.bench_function("fast: one product with M", |b| b.iter(|| ev.matvec_stage(black_box(&x), &mut y)));
    eprintln!("fast route: {steps} Lanczos steps at pose I with the warm start");
}

criterion_group!(benches, evaluation);
criterion_main!(benches);
