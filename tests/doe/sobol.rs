//! Sobol' indices of a surface in closed form (`doe::sobol`): hand-derived indices of a
//! quadratic under uniform and normal inputs, the exact change of basis (monomials ->
//! orthonormal Legendre / Hermite products), the mean and variance against the exact raw-moment
//! computation of `doe::reliability`, the Sobol' inequalities, and Saltelli (2010) / Jansen
//! Monte Carlo estimators on the same surface.

use paquad::doe::reliability::exact_moments;
use paquad::doe::sampling::DoeRng;
use paquad::doe::sobol::{sobol_of_expansion, Expansion, Family};
use paquad::doe::{sobol_indices, DesignSpace, Distribution, Parameter, PolynomialBasis, ResponseSurface};
use proptest::prelude::*;
use rand::{RngExt, SeedableRng};

fn param(name: &str, d: Distribution) -> Parameter {
    Parameter { name: name.into(), unit: "m".into(), nominal: d.mean(), distribution: d }
}

fn surface(order: u8, dim: usize, coefficients: Vec<f64>) -> ResponseSurface {
    let basis = PolynomialBasis::new(order, dim).unwrap();
    assert_eq!(basis.n_terms(), coefficients.len());
    ResponseSurface { basis, coefficients, condition_number: 1.0, n_train: 0, press: 0.0, q2: 1.0, train_rmse: 0.0 }
}

/// g = a1 c1 + a2 c2 + a3 c3 + b c1 c2 + c c3^2 (+ 5) in coded variables, order-2 term order:
/// 1, c1, c2, c3, c1^2, c2^2, c3^2, c1c2, c1c3, c2c3.
fn quadratic(a: [f64; 3], b: f64, c: f64) -> ResponseSurface {
    surface(2, 3, vec![5.0, a[0], a[1], a[2], 0.0, 0.0, c, b, 0.0, 0.0])
}

/// Hand-derived indices of [`quadratic`] with Var(c_i) = v1, Var(c^2) = v2, Var(c1 c2) = v1^2.
fn expected(a: [f64; 3], b: f64, c: f64, v1: f64, v2: f64) -> ([f64; 3], [f64; 3], f64) {
    let d = (a[0] * a[0] + a[1] * a[1] + a[2] * a[2]) * v1 + b * b * v1 * v1 + c * c * v2;
    let s = [a[0] * a[0] * v1 / d, a[1] * a[1] * v1 / d, (a[2] * a[2] * v1 + c * c * v2) / d];
    let st = [s[0] + b * b * v1 * v1 / d, s[1] + b * b * v1 * v1 / d, s[2]];
    (s, st, d)
}

fn check(space: &DesignSpace, a: [f64; 3], b: f64, c: f64, v1: f64, v2: f64) {
    let got = sobol_indices(&quadratic(a, b, c), space);
    let (s, st, d) = expected(a, b, c, v1, v2);
    assert!((got.variance - d).abs() < 1e-12 * d, "variance {} vs {d}", got.variance);
    for i in 0..3 {
        assert!((got.first_order[i].unwrap() - s[i]).abs() < 1e-12, "S_{i}: {:?} vs {s:?}", got.first_order);
        assert!((got.total[i].unwrap() - st[i]).abs() < 1e-12, "ST_{i}: {:?} vs {st:?}", got.total);
    }
}

#[test]
fn hand_derived_indices_uniform_inputs() {
    // Uniform parameters code to c ~ U(-1, 1): Var c = 1/3, Var c^2 = 1/5 - 1/9 = 4/45,
    // Var c1 c2 = 1/9. The physical ranges do not matter (the surface is in coded variables).
    let space = DesignSpace::new(vec![
        param("x1", Distribution::Uniform { lower: 0.0, upper: 2.0 }),
        param("x2", Distribution::Uniform { lower: 0.02, upper: 0.03 }),
        param("x3", Distribution::Uniform { lower: -5.0, upper: 100.0 }),
    ])
    .unwrap();
    check(&space, [1.0, -2.0, 0.5], 1.5, 3.0, 1.0 / 3.0, 4.0 / 45.0);
    // Linear and additive: S = ST, sum S = 1.
    let got = sobol_indices(&quadratic([1.0, 1.0, 2.0], 0.0, 0.0), &space);
    assert!((got.first_order.iter().flatten().sum::<f64>() - 1.0).abs() < 1e-14);
    assert!((got.first_order[2].unwrap() - 4.0 / 6.0).abs() < 1e-14);
    assert!((got.mean - 5.0).abs() < 1e-14);
}

#[test]
fn hand_derived_indices_normal_inputs() {
    // Normal parameters code to c = Z / 3 (mean +- 3 sd): Var c = 1/9, Var c^2 = 3/81 - 1/81 = 2/81.
    let space = DesignSpace::new(vec![
        param("x1", Distribution::Normal { mean: 10.0, std_dev: 1.0 }),
        param("x2", Distribution::Normal { mean: 0.0, std_dev: 0.1 }),
        param("x3", Distribution::Normal { mean: -3.0, std_dev: 7.0 }),
    ])
    .unwrap();
    check(&space, [1.0, -2.0, 0.5], 1.5, 3.0, 1.0 / 9.0, 2.0 / 81.0);
    // The mean of c3^2 is 1/9.
    let got = sobol_indices(&quadratic([0.0; 3], 0.0, 9.0), &space);
    assert!((got.mean - 6.0).abs() < 1e-13, "{}", got.mean);
}

#[test]
fn a_constant_surface_has_no_indices() {
    let space = DesignSpace::new(vec![param("x", Distribution::Uniform { lower: 0.0, upper: 1.0 })]).unwrap();
    let got = sobol_indices(&surface(2, 1, vec![3.0, 0.0, 0.0]), &space);
    assert_eq!(got.variance, 0.0);
    assert_eq!(got.first_order, vec![None]);
    assert_eq!(got.total, vec![None]);
}

#[test]
fn legendre_and_hermite_monomials() {
    // c^2 = 1/3 + (2/3) P_2 with P_2 = psi_2 / sqrt(5); c^4 = 1/5 + (4/7) P_2 + (8/35) P_4.
    let m = Family::Legendre.monomial(2);
    assert!((m[0] - 1.0 / 3.0).abs() < 1e-15 && m[1].abs() < 1e-15 && (m[2] - 2.0 / 3.0 / 5f64.sqrt()).abs() < 1e-15);
    let m = Family::Legendre.monomial(4);
    assert!((m[0] - 0.2).abs() < 1e-15 && (m[2] - 4.0 / 7.0 / 5f64.sqrt()).abs() < 1e-15);
    assert!((m[4] - 8.0 / 35.0 / 3.0).abs() < 1e-15, "{m:?}");
    // Z^2 = He_0 + He_2 = 1 + sqrt(2) psi_2, so (Z/3)^2 = (1 + sqrt 2 psi_2) / 9.
    let m = Family::Hermite.monomial(2);
    assert!((m[0] - 1.0 / 9.0).abs() < 1e-15 && (m[2] - 2f64.sqrt() / 9.0).abs() < 1e-15, "{m:?}");
}

/// A random surface of `order` in `dim` variables, with random families.
fn random_case(order: u8, dim: usize, seed: u64) -> (ResponseSurface, DesignSpace) {
    let mut rng = DoeRng::seed_from_u64(seed);
    let n = PolynomialBasis::n_terms_for(order, dim);
    let coefficients: Vec<f64> = (0..n).map(|_| rng.random::<f64>() * 4.0 - 2.0).collect();
    let params = (0..dim)
        .map(|j| {
            let lo = rng.random::<f64>() * 3.0;
            if rng.random::<bool>() {
                param(&format!("x{j}"), Distribution::Uniform { lower: lo, upper: lo + 0.5 + rng.random::<f64>() })
            } else {
                param(&format!("x{j}"), Distribution::Normal { mean: lo, std_dev: 0.1 + rng.random::<f64>() })
            }
        })
        .collect();
    (surface(order, dim, coefficients), DesignSpace::new(params).unwrap())
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    /// The orthonormal expansion is the same polynomial: equal values at any point; its mean and
    /// variance equal the exact raw-moment ones of `doe::reliability`; the Sobol' inequalities.
    #[test]
    fn change_of_basis_is_exact(order in 1u8..=4, dim in 1usize..=5, seed in 0u64..1_000_000) {
        let (s, space) = random_case(order, dim, seed);
        let families: Vec<Family> = space.parameters.iter().map(|p| Family::of(&p.distribution)).collect();
        let e = Expansion::of_surface(&s, &families);
        let mut rng = DoeRng::seed_from_u64(seed ^ 0x5eed);
        for _ in 0..10 {
            let x: Vec<f64> = (0..dim).map(|_| rng.random::<f64>() * 3.0 - 1.5).collect();
            let (a, b) = (s.predict(&x), e.eval(&x));
            prop_assert!((a - b).abs() <= 1e-11 * (1.0 + a.abs()), "{a} vs {b}");
        }
        let (mean, var) = exact_moments(&s, &space, &space.moments()).unwrap();
        prop_assert!((e.mean() - mean).abs() <= 1e-11 * (1.0 + mean.abs()), "mean {} vs {mean}", e.mean());
        prop_assert!((e.variance() - var).abs() <= 1e-10 * (1.0 + var), "variance {} vs {var}", e.variance());
        let idx = sobol_of_expansion(&e, dim);
        let (sum_s, sum_t): (f64, f64) =
            (idx.first_order.iter().flatten().sum(), idx.total.iter().flatten().sum());
        prop_assert!(sum_s <= 1.0 + 1e-12 && sum_t >= 1.0 - 1e-12, "sum S {sum_s}, sum ST {sum_t}");
        for i in 0..dim {
            let (si, ti) = (idx.first_order[i].unwrap(), idx.total[i].unwrap());
            prop_assert!((-1e-15..=ti + 1e-12).contains(&si) && ti <= 1.0 + 1e-12, "S {si} ST {ti}");
        }
    }
}

/// Saltelli et al. (2010): first order V_i = mean f(B) (f(A_B^i) - f(A)); Jansen (1999): total
/// VT_i = mean (f(A) - f(A_B^i))^2 / 2; A_B^i is A with column i from B. Returns per variable
/// (S_i, its standard error, ST_i, its standard error), the errors from the sample variance of
/// the summands (delta method, V held fixed).
fn saltelli_jansen(s: &ResponseSurface, families: &[Family], n: usize, seed: u64) -> Vec<(f64, f64, f64, f64)> {
    let mut rng = DoeRng::seed_from_u64(seed);
    let d = families.len();
    let draw = |rng: &mut DoeRng| -> Vec<f64> {
        families
            .iter()
            .map(|f| match f {
                Family::Legendre => rng.random::<f64>() * 2.0 - 1.0,
                Family::Hermite => rng.sample::<f64, _>(rand_distr::StandardNormal) / 3.0,
            })
            .collect()
    };
    let a: Vec<Vec<f64>> = (0..n).map(|_| draw(&mut rng)).collect();
    let b: Vec<Vec<f64>> = (0..n).map(|_| draw(&mut rng)).collect();
    let fa: Vec<f64> = a.iter().map(|x| s.predict(x)).collect();
    let fb: Vec<f64> = b.iter().map(|x| s.predict(x)).collect();
    let all: Vec<f64> = fa.iter().chain(&fb).copied().collect();
    let m = all.iter().sum::<f64>() / all.len() as f64;
    let v = all.iter().map(|y| (y - m) * (y - m)).sum::<f64>() / (all.len() - 1) as f64;
    let stats = |t: &[f64]| {
        let mu = t.iter().sum::<f64>() / n as f64;
        let var = t.iter().map(|x| (x - mu) * (x - mu)).sum::<f64>() / (n - 1) as f64;
        (mu / v, (var / n as f64).sqrt() / v)
    };
    (0..d)
        .map(|i| {
            let fab: Vec<f64> = (0..n)
                .map(|k| {
                    let mut x = a[k].clone();
                    x[i] = b[k][i];
                    s.predict(&x)
                })
                .collect();
            let first: Vec<f64> = (0..n).map(|k| fb[k] * (fab[k] - fa[k])).collect();
            let total: Vec<f64> = (0..n).map(|k| 0.5 * (fa[k] - fab[k]).powi(2)).collect();
            let (si, se_s) = stats(&first);
            let (ti, se_t) = stats(&total);
            (si, se_s, ti, se_t)
        })
        .collect()
}

#[test]
fn monte_carlo_estimators_agree_within_their_standard_errors() {
    for (k, seed) in [(0usize, 17u64), (1, 23)] {
        // Order 4 in 4 variables with interactions; mixed uniform and normal inputs in the second.
        let (mut s, mut space) = random_case(4, 4, seed);
        if k == 0 {
            let p = (0..4)
                .map(|j| param(&format!("x{j}"), Distribution::Uniform { lower: 0.0, upper: 1.0 + j as f64 }))
                .collect();
            space = DesignSpace::new(p).unwrap();
            // A dominant interaction x0 x1 and a quartic x3^4 make S and ST differ.
            let names = ["x0", "x1", "x2", "x3"];
            let terms = s.basis.term_names(&names);
            for (t, c) in terms.iter().zip(s.coefficients.iter_mut()) {
                if t == "x0*x1" {
                    *c = 6.0;
                }
                if t == "x3^4" {
                    *c = 5.0;
                }
            }
        }
        let exact = sobol_indices(&s, &space);
        let families: Vec<Family> = space.parameters.iter().map(|p| Family::of(&p.distribution)).collect();
        let mc = saltelli_jansen(&s, &families, 40_000, 1000 + seed);
        for (i, (si, se_s, ti, se_t)) in mc.into_iter().enumerate() {
            let (es, et) = (exact.first_order[i].unwrap(), exact.total[i].unwrap());
            assert!((si - es).abs() < 4.0 * se_s + 2e-3, "case {k} S_{i}: MC {si} +- {se_s}, exact {es}");
            assert!((ti - et).abs() < 4.0 * se_t + 2e-3, "case {k} ST_{i}: MC {ti} +- {se_t}, exact {et}");
        }
        if k == 0 {
            assert!(exact.total[0].unwrap() - exact.first_order[0].unwrap() > 0.05, "{exact:?}");
        }
    }
}
