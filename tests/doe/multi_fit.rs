//! One streamed QR of [A | Y] for all responses of a training set (`doe::fit_responses`): equal
//! to the per-response fits, exact on known polynomials of orders 1-4, the same streamed in
//! several chunks as in one, and bit-identical for any thread count.

use crate::surrogate::coded_design;
use paquad::doe::surrogate::fit::fit_with;
use paquad::doe::surrogate::multi::{chunks, CHUNK_ROWS};
use paquad::doe::{fit_responses, DoeError, PolynomialBasis, ResponseSurface, SliceRows};
use rand::{RngExt, SeedableRng};

/// Three smooth non-polynomial responses (the fits have residuals, PRESS and Q^2 are not trivial).
fn responses(x: &[Vec<f64>]) -> Vec<Vec<f64>> {
    let f: [fn(&[f64]) -> f64; 3] = [
        |v| (1.3 * v[0]).sin() + v.iter().sum::<f64>() * 0.2 + 47.0,
        |v| (v[v.len() - 1] * v[0]).exp() + 0.1 * v[0].powi(5),
        |v| 1.0 / (2.0 + v.iter().map(|a| a * a).sum::<f64>()),
    ];
    f.iter().map(|g| x.iter().map(|v| g(v)).collect()).collect()
}

fn rel(a: f64, b: f64, scale: f64) -> f64 {
    (a - b).abs() / scale.max(f64::MIN_POSITIVE)
}

/// Every field of `s` against the single-response fit `t`, relative to the largest coefficient.
fn assert_close(s: &ResponseSurface, t: &ResponseSurface, tol: f64, what: &str) {
    let scale = t.coefficients.iter().fold(0.0f64, |m, c| m.max(c.abs()));
    for (k, (a, b)) in s.coefficients.iter().zip(&t.coefficients).enumerate() {
        assert!(rel(*a, *b, scale) < tol, "{what}: coefficient {k}: {a} vs {b}");
    }
    assert_eq!(s.n_train, t.n_train);
    assert!(rel(s.condition_number, t.condition_number, t.condition_number) < 1e-6, "{what}: condition");
    assert!(rel(s.train_rmse, t.train_rmse, t.train_rmse) < 1e-6, "{what}: rmse {} vs {}", s.train_rmse, t.train_rmse);
    assert!(rel(s.press, t.press, t.press) < 1e-6, "{what}: press {} vs {}", s.press, t.press);
    assert!(rel(s.q2, t.q2, 1.0) < 1e-9, "{what}: q2");
}

#[test]
fn one_qr_for_all_responses_equals_the_per_response_fits() {
    // One chunk (n < CHUNK_ROWS) and several chunks (the tall-skinny tree).
    for (order, d, n) in
        [(1u8, 20usize, 42usize), (2, 20, 462), (3, 20, 502), (4, 20, 542), (2, 4, 3 * CHUNK_ROWS + 17)]
    {
        let b = PolynomialBasis::new(order, d).unwrap();
        let x = coded_design(n, d, 11 + order as u64);
        let ys = responses(&x);
        let many = fit_responses(&b, &SliceRows { x: &x, ys: &ys });
        assert_eq!(many.len(), ys.len());
        for (j, (s, y)) in many.iter().zip(&ys).enumerate() {
            let one = fit_with(b.clone(), &x, y, faer::Par::Seq).unwrap();
            assert_close(s.as_ref().unwrap(), &one, 1e-10, &format!("order {order} d {d} n {n} response {j}"));
        }
    }
}

#[test]
fn exact_recovery_of_known_polynomials_of_orders_1_to_4() {
    let mut rng = rand::rngs::Xoshiro256PlusPlus::seed_from_u64(9);
    for (d, n_factor) in [(3usize, 2usize), (20, 2), (2, 4000)] {
        for order in 1..=4u8 {
            let b = PolynomialBasis::new(order, d).unwrap();
            let p = b.n_terms();
            let n = (n_factor * p).max(p + 3);
            let x = coded_design(n, d, 200 + d as u64 + order as u64);
            let truths: Vec<Vec<f64>> = (0..3).map(|_| (0..p).map(|_| rng.random_range(-2.0..2.0)).collect()).collect();
            let mut row = vec![0.0; p];
            let ys: Vec<Vec<f64>> = truths
                .iter()
                .map(|t| {
                    x.iter()
                        .map(|xi| {
                            b.eval(xi, &mut row);
                            row.iter().zip(t).map(|(a, c)| a * c).sum()
                        })
                        .collect()
                })
                .collect();
            for (s, t) in fit_responses(&b, &SliceRows { x: &x, ys: &ys }).iter().zip(&truths) {
                let s = s.as_ref().unwrap();
                let err = s.coefficients.iter().zip(t).map(|(a, c)| (a - c).abs()).fold(0.0, f64::max);
                assert!(err < 1e-9, "d {d} order {order} n {n}: coefficient error {err:e}");
                assert!(s.train_rmse < 1e-9, "d {d} order {order}: rmse {}", s.train_rmse);
                assert!((s.q2 - 1.0).abs() < 1e-9, "q2 {}", s.q2);
            }
        }
    }
}

#[test]
fn streamed_in_chunks_equals_in_memory() {
    // Several chunks against the dense single-chunk QR of the same rows (fit_with).
    let (d, n) = (5usize, 5 * CHUNK_ROWS + 999);
    assert_eq!(chunks(n).len(), 5);
    assert_eq!(chunks(n).iter().map(|r| r.len()).sum::<usize>(), n);
    assert!(chunks(n).iter().all(|r| r.len() >= CHUNK_ROWS));
    let b = PolynomialBasis::new(4, d).unwrap();
    let x = coded_design(n, d, 5);
    let ys = responses(&x);
    for (j, s) in fit_responses(&b, &SliceRows { x: &x, ys: &ys }).iter().enumerate() {
        let one = fit_with(b.clone(), &x, &ys[j], faer::Par::Seq).unwrap();
        assert_close(s.as_ref().unwrap(), &one, 1e-10, &format!("streamed response {j}"));
    }
}

#[test]
fn bit_identical_for_any_thread_count() {
    let (d, n) = (6usize, 4 * CHUNK_ROWS + 3);
    let b = PolynomialBasis::new(2, d).unwrap();
    let x = coded_design(n, d, 6);
    let ys = responses(&x);
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        pool.install(|| fit_responses(&b, &SliceRows { x: &x, ys: &ys }))
    };
    let one = run(1);
    for t in [2, 3, 4] {
        assert_eq!(run(t), one, "{t} threads");
    }
}

#[test]
fn a_non_finite_response_fails_only_itself() {
    let b = PolynomialBasis::new(2, 3).unwrap();
    let x = coded_design(40, 3, 2);
    let mut ys = responses(&x);
    ys[1][7] = f64::NAN;
    let r = fit_responses(&b, &SliceRows { x: &x, ys: &ys });
    assert_eq!(r[1], Err(DoeError::NonFinite { what: "responses", index: 7 }));
    for j in [0, 2] {
        let one = fit_with(b.clone(), &x, &ys[j], faer::Par::Seq).unwrap();
        assert_close(r[j].as_ref().unwrap(), &one, 1e-10, "finite response");
    }
    // Too few points and identical points fail every response as the single fit does.
    let few = fit_responses(&b, &SliceRows { x: &x[..5], ys: &[ys[0][..5].to_vec(), ys[2][..5].to_vec()] });
    assert!(few.iter().all(|e| *e == Err(DoeError::TooFewPoints { points: 5, terms: 10 })));
    let same = vec![vec![0.1, 0.2, 0.3]; 20];
    let r = fit_responses(&b, &SliceRows { x: &same, ys: &[vec![1.0; 20]] });
    assert!(matches!(r[0], Err(DoeError::RankDeficient { .. })));
}
