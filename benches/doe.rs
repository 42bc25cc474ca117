//! Benchmarks of the DoE kernels at the paper's sizes (20 variables):
//! fits of the four orders on 2p points (42x21, 462x231, 502x251, 542x271), LHS designs,
//! the optimized samplers, and the reliability computations on a quadratic surface.
//!
//! Run: `cargo bench --bench doe`.

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion};
use paquad::doe::{
    fit, reliability, sample, DesignSpace, Distribution, MomentMethod, Parameter, PolynomialBasis, Sampler,
};
use std::hint::black_box;

fn data(order: u8, d: usize) -> (PolynomialBasis, Vec<Vec<f64>>, Vec<f64>) {
    let basis = PolynomialBasis::new(order, d).unwrap();
    let n = 2 * basis.n_terms();
    let x: Vec<Vec<f64>> = sample(&Sampler::Lhs, n, d, 1)
        .unwrap()
        .points
        .into_iter()
        .map(|p| p.into_iter().map(|u| 2.0 * u - 1.0).collect())
        .collect();
    let y: Vec<f64> = x
        .iter()
        .enumerate()
        .map(|(i, v)| v.iter().map(|a| a.sin() + a * a).sum::<f64>() + (i as f64 * 0.37).sin() * 1e-3)
        .collect();
    (basis, x, y)
}

fn bench_fit(c: &mut Criterion) {
    let mut g = c.benchmark_group("fit_20vars");
    for order in 1..=4u8 {
        let (basis, x, y) = data(order, 20);
        let label = format!("order{}_{}x{}", order, x.len(), basis.n_terms());
        g.bench_function(BenchmarkId::from_parameter(label), |b| {
            b.iter(|| fit(black_box(basis.clone()), black_box(&x), black_box(&y)).unwrap())
        });
    }
    g.finish();
}

fn bench_sampling(c: &mut Criterion) {
    let mut g = c.benchmark_group("sampling_20vars");
    g.bench_function("lhs_542", |b| b.iter(|| sample(&Sampler::Lhs, black_box(542), 20, 3).unwrap()));
    g.bench_function("maximin_462_10k", |b| {
        b.iter(|| sample(&Sampler::MaximinLhs { iterations: 10_000 }, 462, 20, 3).unwrap())
    });
    g.bench_function("correlation_462_10k", |b| {
        b.iter(|| sample(&Sampler::CorrelationReducedLhs { iterations: 10_000 }, 462, 20, 3).unwrap())
    });
    g.finish();
}

fn bench_reliability(c: &mut Criterion) {
    let space = DesignSpace::new(
        (0..20)
            .map(|j| {
                let mu = 1.0 + j as f64 * 0.1;
                Parameter {
                    name: format!("p{j}"),
                    unit: "m".into(),
                    nominal: mu,
                    distribution: Distribution::Uniform { lower: 0.9 * mu, upper: 1.1 * mu },
                }
            })
            .collect(),
    )
    .unwrap();
    let mut g = c.benchmark_group("reliability_20vars");
    for order in [2u8, 4] {
        let (basis, x, y) = data(order, 20);
        let s = fit(basis, &x, &y).unwrap();
        let m = space.moments();
        let allow = s.predict(&[0.0; 20]) - 0.5;
        g.bench_function(format!("fosm_order{order}"), |b| {
            b.iter(|| reliability(&s, &space, allow, &m, MomentMethod::Fosm).unwrap())
        });
        g.bench_function(format!("exact_order{order}"), |b| {
            b.iter(|| reliability(&s, &space, allow, &m, MomentMethod::Exact).unwrap())
        });
    }
    g.finish();
}

criterion_group!(benches, bench_fit, bench_sampling, bench_reliability);
criterion_main!(benches);
