//! Latin hypercube samplers: stratification, reproducibility, stream independence, optimization.

use paquad::doe::sampling::{correlation, is_latin_hypercube, maximin};
use paquad::doe::{sample, stream_seed, DoeError, Sampler};
use proptest::prelude::*;

#[test]
fn lhs_hits_every_stratum_once() {
    for &(n, d) in &[(1, 1), (2, 3), (42, 20), (462, 20), (7, 1)] {
        let des = sample(&Sampler::Lhs, n, d, 7).unwrap();
        assert_eq!(des.points.len(), n);
        assert!(des.points.iter().all(|p| p.len() == d));
        assert!(is_latin_hypercube(&des.points), "n={n} d={d}");
        assert!(des.criterion.is_none());
    }
}

#[test]
fn checker_detects_non_lhs() {
    // Two points in the same stratum of column 0.
    assert!(!is_latin_hypercube(&[vec![0.1, 0.2], vec![0.2, 0.7]]));
    assert!(is_latin_hypercube(&[vec![0.1, 0.7], vec![0.6, 0.2]]));
}

#[test]
fn seeded_and_reproducible() {
    for s in [Sampler::Lhs, Sampler::MaximinLhs { iterations: 500 }, Sampler::CorrelationReducedLhs { iterations: 500 }]
    {
        let a = sample(&s, 30, 5, 42).unwrap();
        let b = sample(&s, 30, 5, 42).unwrap();
        let c = sample(&s, 30, 5, 43).unwrap();
        assert_eq!(a, b);
        assert_ne!(a.points, c.points);
    }
}

#[test]
fn streams_are_distinct_and_uncorrelated() {
    let seeds: Vec<u64> = (0..6).map(|k| stream_seed(2024, k)).collect();
    for i in 0..seeds.len() {
        for j in i + 1..seeds.len() {
            assert_ne!(seeds[i], seeds[j]);
        }
    }
    assert_eq!(stream_seed(2024, 3), stream_seed(2024, 3));
    assert_ne!(stream_seed(2024, 3), stream_seed(2025, 3));
    // Designs of two streams: the correlation of matching coordinates is that of independent
    // samples, |r| < 4 / sqrt(N) with N = 500 * 4 pooled values.
    let a = sample(&Sampler::Lhs, 500, 4, seeds[0]).unwrap();
    let b = sample(&Sampler::Lhs, 500, 4, seeds[1]).unwrap();
    let xs: Vec<f64> = a.points.iter().flatten().copied().collect();
    let ys: Vec<f64> = b.points.iter().flatten().copied().collect();
    let n = xs.len() as f64;
    let (mx, my) = (xs.iter().sum::<f64>() / n, ys.iter().sum::<f64>() / n);
    let cov: f64 = xs.iter().zip(&ys).map(|(x, y)| (x - mx) * (y - my)).sum();
    let vx: f64 = xs.iter().map(|x| (x - mx).powi(2)).sum();
    let vy: f64 = ys.iter().map(|y| (y - my).powi(2)).sum();
    let r = cov / (vx * vy).sqrt();
    assert!(r.abs() < 4.0 / n.sqrt(), "r = {r}");
}

#[test]
fn maximin_increases_min_distance_and_keeps_lhs() {
    let plain = sample(&Sampler::Lhs, 40, 4, 9).unwrap();
    let opt = sample(&Sampler::MaximinLhs { iterations: 20_000 }, 40, 4, 9).unwrap();
    assert!(is_latin_hypercube(&opt.points));
    let c = opt.criterion.clone().unwrap();
    assert_eq!(c.name, "min_distance");
    assert!((c.initial - maximin::min_distance(&plain.points)).abs() < 1e-15);
    assert!((c.value - maximin::min_distance(&opt.points)).abs() < 1e-15);
    assert!(c.value > 1.3 * c.initial, "{c:?}");
    assert!(maximin::phi_p(&opt.points) < maximin::phi_p(&plain.points));
}

#[test]
fn correlation_reduced_lowers_max_correlation_and_keeps_lhs() {
    let plain = sample(&Sampler::Lhs, 50, 6, 11).unwrap();
    let opt = sample(&Sampler::CorrelationReducedLhs { iterations: 20_000 }, 50, 6, 11).unwrap();
    assert!(is_latin_hypercube(&opt.points));
    let c = opt.criterion.clone().unwrap();
    assert_eq!(c.name, "max_abs_correlation");
    assert!((c.initial - correlation::max_abs_correlation(&plain.points)).abs() < 1e-12);
    assert!((c.value - correlation::max_abs_correlation(&opt.points)).abs() < 1e-12);
    assert!(c.value < 0.5 * c.initial, "{c:?}");
    assert!(c.value < 0.05, "{c:?}");
    // Swaps only permute columns: each column keeps its multiset of values.
    for k in 0..6 {
        let mut a: Vec<f64> = plain.points.iter().map(|p| p[k]).collect();
        let mut b: Vec<f64> = opt.points.iter().map(|p| p[k]).collect();
        a.sort_by(f64::total_cmp);
        b.sort_by(f64::total_cmp);
        assert_eq!(a, b);
    }
}

#[test]
fn rejects_empty_designs() {
    assert_eq!(sample(&Sampler::Lhs, 0, 3, 1), Err(DoeError::InvalidDesignSize { points: 0, dim: 3 }));
    assert!(sample(&Sampler::Lhs, 3, 0, 1).is_err());
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]
    #[test]
    fn lhs_property_for_random_sizes(n in 1usize..200, d in 1usize..12, seed in any::<u64>(), kind in 0u8..3) {
        let s = match kind { 0 => Sampler::Lhs, 1 => Sampler::MaximinLhs { iterations: 200 }, _ => Sampler::CorrelationReducedLhs { iterations: 200 } };
        let des = sample(&s, n, d, seed).unwrap();
        prop_assert!(is_latin_hypercube(&des.points));
    }
}
