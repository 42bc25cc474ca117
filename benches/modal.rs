//! Modal solver timings: dense vs shift-invert Lanczos on the 40-element cantilever
//! (240 free DoFs), the 160-element NAFEMS FV2 double cross (467 free DoFs) and a random
//! 3D frame of ~256 free DoFs; per case also the fast route of `modal::solve_from`
//! (`modal::evaluator`, structure cached per topology) beside the general one
//! (`modal::solve_general`). `cargo bench --bench modal`.

use std::path::PathBuf;

use criterion::{criterion_group, criterion_main, Criterion};
use paquad::fe::{Beam, FrameModel, Material, Node, Section};
use paquad::io::frame_json::read_frame;
use paquad::modal::evaluator::Evaluator;
use paquad::modal::{eigen_reduced, lanczos::ShiftInvert, solve, solve_general, Method, ModalOptions, ReducedSystem};

fn data(name: &str) -> FrameModel {
    read_frame(&PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/data").join(name)).unwrap()
}

/// A deterministic random space frame: a 4 x 4 grid of columns on a fixed base, joined by
/// beams at 3 levels, with jittered nodes; 16 * 3 free nodes, 288 free DoFs.
fn random_frame() -> FrameModel {
    let mut s = 12345u64;
    let mut rnd = move || {
        s ^= s << 13;
        s ^= s >> 7;
        s ^= s << 17;
        (s >> 11) as f64 / (1u64 << 53) as f64 - 0.5
    };
    let mut m = FrameModel {
        materials: vec![Material { name: "s".into(), e: 2.1e11, g: 8.1e10, rho: 7800.0 }],
        sections: vec![Section::solid_rectangle("a", 0.05, 0.04)],
        ..Default::default()
    };
    let id = |i: usize, j: usize, l: usize| 100 * l + 10 * i + j;
    for l in 0..4 {
        for i in 0..4 {
            for j in 0..4 {
                m.nodes.push(Node {
                    id: id(i, j, l),
                    xyz: [i as f64 + 0.1 * rnd(), j as f64 + 0.1 * rnd(), l as f64 + 0.1 * rnd()],
                    frame: None,
                });
                if l == 0 {
                    m.fixed.extend((0..6).map(|d| (id(i, j, l), d)));
                }
            }
        }
    }
    let mut e = 0;
    let mut beam = |m: &mut FrameModel, a: usize, b: usize, v: [f64; 3]| {
        e += 1;
        m.beams.push(Beam { id: e, nodes: [a, b], section: 0, material: 0, vecxz: v });
    };
    for l in 1..4 {
        for i in 0..4 {
            for j in 0..4 {
                beam(&mut m, id(i, j, l - 1), id(i, j, l), [1.0, 0.0, 0.0]);
                if i + 1 < 4 {
                    beam(&mut m, id(i, j, l), id(i + 1, j, l), [0.0, 0.0, 1.0]);
                }
                if j + 1 < 4 {
                    beam(&mut m, id(i, j, l), id(i, j + 1, l), [0.0, 0.0, 1.0]);
                }
            }
        }
    }
    // 12 diagonal braces
    for k in 0..12 {
        let (i, j) = (k % 3, (k / 3) % 3);
        beam(&mut m, id(i, j, 1), id(i + 1, j + 1, 2), [0.0, 0.0, 1.0]);
    }
    m
}

fn bench(c: &mut Criterion) {
    let cases = [
        ("cantilever_40el", data("a_cantilever_40el.json")),
        ("nafems_fv2", data("f_nafems_fv2_double_cross_20el.json")),
        ("random_frame", random_frame()),
    ];
    for (name, model) in &cases {
        let sys = ReducedSystem::new(model).unwrap();
        let n = sys.n();
        let mut g = c.benchmark_group(format!("{name}_n{n}"));
        g.sample_size(20).measurement_time(std::time::Duration::from_secs(3));
        for (mname, method) in [("dense", Method::Dense), ("shift_invert", Method::ShiftInvert)] {
            g.bench_function(format!("{mname}_eigen6"), |b| {
                b.iter(|| eigen_reduced(&sys.k, &sys.m, 6, false, method, 0).unwrap())
            });
        }
        let mut si = ShiftInvert::new();
        g.bench_function("shift_invert_eigen6_reused_solver", |b| {
            b.iter(|| si.eigen(&sys.k, &sys.m, 6, false, 0).unwrap())
        });
        g.bench_function("full_solve_auto_6", |b| b.iter(|| solve(model, &ModalOptions::default()).unwrap()));
        let si6 = ModalOptions { method: Method::ShiftInvert, ..Default::default() };
        g.bench_function("full_solve_shift_invert_6_general_route", |b| {
            b.iter(|| solve_general(model, &si6, None).unwrap())
        });
        let mut ev = Evaluator::new();
        g.bench_function("full_solve_shift_invert_6_fast_route", |b| b.iter(|| ev.solve(model, &si6, None).unwrap()));
        g.bench_function("assemble_reduce", |b| b.iter(|| ReducedSystem::new(model).unwrap()));
        g.finish();
    }
}

criterion_group!(benches, bench);
criterion_main!(benches);
