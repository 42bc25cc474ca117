//! Polynomial response surfaces: term counts, exact recovery of known polynomials, PRESS.

use paquad::doe::{fit, sample, DoeError, PolynomialBasis, Sampler};
use rand::{RngExt, SeedableRng};

/// `n` Latin hypercube points in `[-1, 1]^d` (coded variables).
pub(crate) fn coded_design(n: usize, d: usize, seed: u64) -> Vec<Vec<f64>> {
    sample(&Sampler::Lhs, n, d, seed)
        .unwrap()
        .points
        .into_iter()
        .map(|p| p.into_iter().map(|u| 2.0 * u - 1.0).collect())
        .collect()
}

#[test]
fn term_counts_match_the_paper() {
    assert_eq!(PolynomialBasis::n_terms_for(1, 20), 21);
    assert_eq!(PolynomialBasis::n_terms_for(2, 20), 231);
    assert_eq!(PolynomialBasis::n_terms_for(3, 20), 251);
    assert_eq!(PolynomialBasis::n_terms_for(4, 20), 271);
    for o in 1..=4 {
        for d in [1, 2, 5, 20] {
            let b = PolynomialBasis::new(o, d).unwrap();
            assert_eq!(b.n_terms(), PolynomialBasis::n_terms_for(o, d));
            assert_eq!(b.exponents().len(), b.n_terms());
            assert_eq!(b.order(), o);
        }
    }
    assert_eq!(PolynomialBasis::new(0, 3), Err(DoeError::InvalidOrder(0)));
    assert_eq!(PolynomialBasis::new(5, 3), Err(DoeError::InvalidOrder(5)));
}

#[test]
fn term_names_and_eval() {
    let b = PolynomialBasis::new(4, 3).unwrap();
    let names = b.term_names(&["a", "b", "c"]);
    assert_eq!(
        names,
        vec!["1", "a", "b", "c", "a^2", "b^2", "c^2", "a*b", "a*c", "b*c", "a^3", "b^3", "c^3", "a^4", "b^4", "c^4"]
    );
    let mut out = vec![0.0; b.n_terms()];
    let x = [2.0, -3.0, 0.5];
    b.eval(&x, &mut out);
    // Cross-check eval against the exponent lists.
    for (k, t) in b.exponents().iter().enumerate() {
        let v: f64 = t.iter().map(|&(i, e)| x[i].powi(e as i32)).product();
        assert_eq!(out[k], v, "term {}", names[k]);
    }
}

#[test]
fn exact_recovery_of_known_polynomials() {
    let mut rng = rand::rngs::Xoshiro256PlusPlus::seed_from_u64(5);
    for d in [1usize, 3, 7, 20] {
        for order in 1..=4u8 {
            let basis = PolynomialBasis::new(order, d).unwrap();
            let p = basis.n_terms();
            let truth: Vec<f64> = (0..p).map(|_| rng.random_range(-2.0..2.0)).collect();
            let x = coded_design(2 * p.max(3), d, 100 + d as u64 * 10 + order as u64);
            let mut row = vec![0.0; p];
            let y: Vec<f64> = x
                .iter()
                .map(|xi| {
                    basis.eval(xi, &mut row);
                    row.iter().zip(&truth).map(|(a, b)| a * b).sum()
                })
                .collect();
            let s = fit(basis, &x, &y).unwrap();
            let err = s.coefficients.iter().zip(&truth).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
            assert!(err < 1e-9, "d={d} order={order} max coefficient error {err:e}");
            assert!(s.train_rmse < 1e-9);
            assert!(s.condition_number >= 1.0 && s.condition_number < 1e4, "cond {}", s.condition_number);
            assert_eq!(s.n_train, x.len());
            assert!(s.press < 1e-15 && (s.q2 - 1.0).abs() < 1e-9, "press {} q2 {}", s.press, s.q2);
        }
    }
}

#[test]
fn lower_order_fit_of_higher_order_data_is_not_exact() {
    // A quadratic surface cannot represent x^3: the fit must show residuals (the test can fail).
    let x = coded_design(40, 2, 3);
    let y: Vec<f64> = x.iter().map(|v| v[0].powi(3) + v[1]).collect();
    let s = fit(PolynomialBasis::new(2, 2).unwrap(), &x, &y).unwrap();
    assert!(s.train_rmse > 1e-3);
    let s3 = fit(PolynomialBasis::new(3, 2).unwrap(), &x, &y).unwrap();
    assert!(s3.train_rmse < 1e-12);
}

#[test]
fn press_equals_explicit_leave_one_out() {
    let x = coded_design(15, 2, 77);
    let y: Vec<f64> = x.iter().map(|v| (2.0 * v[0]).sin() + v[1] * v[1] * v[0] + 0.3).collect();
    let b = PolynomialBasis::new(2, 2).unwrap();
    let s = fit(b.clone(), &x, &y).unwrap();
    let mut press = 0.0;
    for i in 0..x.len() {
        let xs: Vec<Vec<f64>> = x.iter().enumerate().filter(|(j, _)| *j != i).map(|(_, v)| v.clone()).collect();
        let ys: Vec<f64> = y.iter().enumerate().filter(|(j, _)| *j != i).map(|(_, v)| *v).collect();
        let si = fit(b.clone(), &xs, &ys).unwrap();
        press += (y[i] - si.predict(&x[i])).powi(2);
    }
    assert!((s.press - press).abs() < 1e-10 * press, "{} vs {}", s.press, press);
    let ybar = y.iter().sum::<f64>() / y.len() as f64;
    let sst: f64 = y.iter().map(|v| (v - ybar).powi(2)).sum();
    assert!((s.q2 - (1.0 - press / sst)).abs() < 1e-10);
}

#[test]
fn gradient_matches_central_differences() {
    let b = PolynomialBasis::new(4, 3).unwrap();
    let p = b.n_terms();
    let x = coded_design(2 * p, 3, 8);
    let y: Vec<f64> =
        x.iter().map(|v| v[0].powi(4) - 2.0 * v[1] * v[2] + v[2].powi(3) + v[0] * v[1] + 0.5 * v[1] * v[1]).collect();
    let s = fit(b, &x, &y).unwrap();
    let at = [0.3, -0.7, 0.45];
    let g = s.gradient(&at);
    for j in 0..3 {
        let h = 1e-5;
        let mut a = at;
        let mut c = at;
        a[j] += h;
        c[j] -= h;
        let fd = (s.predict(&a) - s.predict(&c)) / (2.0 * h);
        assert!((g[j] - fd).abs() < 1e-7, "j={j}: {} vs {fd}", g[j]);
    }
    // Analytic gradient of the generating function.
    let exact = [4.0 * 0.3f64.powi(3) - 0.7, -2.0 * 0.45 + 0.3 + 0.5 * 2.0 * -0.7, -2.0 * -0.7 + 3.0 * 0.45 * 0.45];
    for j in 0..3 {
        assert!((g[j] - exact[j]).abs() < 1e-9);
    }
}

#[test]
fn refuses_too_few_points_and_bad_data() {
    let b = PolynomialBasis::new(2, 20).unwrap();
    let x = coded_design(230, 20, 1);
    let y = vec![1.0; 230];
    let e = fit(b.clone(), &x, &y).unwrap_err();
    assert_eq!(e, DoeError::TooFewPoints { points: 230, terms: 231 });
    assert_eq!(e.to_string(), "too few points for the response surface: 230 points for 231 terms");
    let x3 = coded_design(10, 2, 1);
    let mut y3 = vec![1.0; 10];
    y3[4] = f64::NAN;
    assert_eq!(
        fit(PolynomialBasis::new(1, 2).unwrap(), &x3, &y3).unwrap_err(),
        DoeError::NonFinite { what: "responses", index: 4 }
    );
    // Identical points: rank deficient.
    let same = vec![vec![0.1, 0.2]; 10];
    assert!(matches!(fit(PolynomialBasis::new(1, 2).unwrap(), &same, &[1.0; 10]), Err(DoeError::RankDeficient { .. })));
}

#[test]
fn condition_estimate_agrees_with_the_svd() {
    for (order, d, n, seed) in [(2u8, 5usize, 60usize, 1u64), (4, 3, 40, 2), (3, 8, 120, 3), (1, 20, 42, 4)] {
        let b = PolynomialBasis::new(order, d).unwrap();
        let x = coded_design(n, d, seed);
        let y: Vec<f64> = x.iter().map(|v| v.iter().sum::<f64>()).collect();
        let s = fit(b.clone(), &x, &y).unwrap();
        let p = b.n_terms();
        let mut row = vec![0.0; p];
        let a = faer::Mat::<f64>::from_fn(n, p, |i, k| {
            b.eval(&x[i], &mut row);
            row[k]
        });
        let sv = a.singular_values().unwrap();
        let exact = sv[0] / sv[p - 1];
        let rel = (s.condition_number - exact).abs() / exact;
        assert!(
            rel < 0.05 && s.condition_number <= exact * (1.0 + 1e-9),
            "order {order} d {d}: {} vs {exact}",
            s.condition_number
        );
    }
}
