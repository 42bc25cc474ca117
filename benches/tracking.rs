//! Criterion benchmarks of mode tracking (issue #12, section 1) on the PaQuad at pose I, the 20
//! Table 3 parameters at a design point 5 % off the nominal one:
//!
//! * `paper evaluation`: what `studies/paper.toml` evaluates per sample (6 modes, no shapes);
//! * `10 modes, no shapes`: the same with the 10 modes `studies/paper-tracked.toml` computes;
//! * `10 modes with shapes`: [`Model::modes`] (eigenvectors in reduced coordinates);
//! * `tracked evaluation`: the whole tracked evaluation (modes, MAC, assignment, responses);
//! * `tracking alone`: the pairing of precomputed modes with the reference (M0 products,
//!   MAC, Kuhn-Munkres, the cluster's subspace MAC).
//!
//! Run: `cargo bench --bench tracking`.

use criterion::{criterion_group, criterion_main, Criterion};
use paquad::mechanism::params::TABLE3;
use paquad::mechanism::Mechanism;
use paquad::models::paquad::{PaquadConfig, PaquadModel, Pose};
use paquad::models::tracking::{ModalResponse, TrackedModel, TrackingSpec};
use paquad::models::Model;
use std::hint::black_box;

fn config(mech: &Mechanism) -> PaquadConfig {
    PaquadConfig {
        poses: vec![Pose::new(1.0, 0.0, 0.0, 0.0)],
        frequencies: (1..=6).collect(),
        varied: (0..20).collect(),
        base: mech.design.to_array(),
        mechanism: mech.clone(),
    }
}

fn tracking(c: &mut Criterion) {
    faer::set_global_parallelism(faer::Par::Seq);
    let mech = Mechanism::default();
    let nominal: Vec<f64> = mech.design.to_array().to_vec();
    // 5 % off nominal, alternating signs: a design point with the lateral pair swapped or not
    let x: Vec<f64> = nominal.iter().enumerate().map(|(i, v)| v * if i % 2 == 0 { 1.05 } else { 0.95 }).collect();
    assert_eq!(x.len(), TABLE3.len());
    let paper = PaquadModel::new(config(&mech));
    let ten = PaquadModel::with_modes(config(&mech), 10);
    let names = [
        "f1",
        "f2",
        "f3",
        "f4",
        "f5",
        "f6",
        "mode1",
        "mode2",
        "mode3",
        "mode4",
        "mode5",
        "mode6",
        "cluster1_mean",
        "cluster1_spread",
        "lateral1",
        "lateral2",
    ];
    let responses = names.iter().map(|n| (n.to_string(), 0, ModalResponse::parse(n).unwrap())).collect();
    let spec = TrackingSpec { modes: 10, cluster_gap: 0.02, min_mac: 0.8, reference: Vec::new() };
    let tracked =
        TrackedModel::new(Box::new(PaquadModel::with_modes(config(&mech), 10)), spec, responses, &nominal).unwrap();
    c.bench_function("paper evaluation (6 modes, no shapes)", |b| b.iter(|| paper.evaluate(black_box(&x)).unwrap()));
    c.bench_function("10 modes, no shapes", |b| b.iter(|| ten.evaluate(black_box(&x)).unwrap()));
    c.bench_function("10 modes with shapes (Model::modes)", |b| b.iter(|| ten.modes(black_box(&x), false).unwrap()));
    c.bench_function("tracked evaluation (16 responses)", |b| b.iter(|| tracked.evaluate(black_box(&x)).unwrap()));
    let modes = ten.modes(&x, false).unwrap();
    c.bench_function("tracking alone (pairing 10 modes)", |b| b.iter(|| tracked.pair(black_box(&modes)).unwrap()));
}

criterion_group!(benches, tracking);
criterion_main!(benches);
