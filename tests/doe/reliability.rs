//! Reliability and sensitivities (eqs. (43)-(46)): the OpenTURNS FORM oracle, exact moments
//! against closed forms, Monte Carlo and finite differences.

use paquad::doe::reliability::{exact_moments, sample_responses, sampled_responses, MonteCarlo};
use paquad::doe::{
    fit, monte_carlo, rank, reliability, sample, select, DesignSpace, Distribution, InputMoments, MomentMethod,
    Parameter, PolynomialBasis, RankBy, ResponseSurface, Sampler, Selection,
};
use statrs::distribution::{ContinuousCDF, Normal};

fn param(name: &str, d: Distribution) -> Parameter {
    Parameter { name: name.into(), unit: "m".into(), nominal: d.mean(), distribution: d }
}

/// Fits `f` (physical units) on an LHS of the space with a surface of `order`.
fn surface_of(space: &DesignSpace, order: u8, f: impl Fn(&[f64]) -> f64, seed: u64) -> ResponseSurface {
    let basis = PolynomialBasis::new(order, space.dim()).unwrap();
    let n = 2 * basis.n_terms() + 4;
    let des = sample(&Sampler::Lhs, n, space.dim(), seed).unwrap();
    let xs: Vec<Vec<f64>> = des.points.iter().map(|u| space.map_unit(u)).collect();
    let y: Vec<f64> = xs.iter().map(|x| f(x)).collect();
    let coded: Vec<Vec<f64>> = xs.iter().map(|x| space.code(x)).collect();
    fit(basis, &coded, &y).unwrap()
}

#[test]
fn openturns_form_oracle_linear_normal() {
    // g = x1 - x2, X1 ~ N(10, 1), X2 ~ N(5, 0.5): FORM = FOSM = exact.
    let space = DesignSpace::new(vec![
        param("x1", Distribution::Normal { mean: 10.0, std_dev: 1.0 }),
        param("x2", Distribution::Normal { mean: 5.0, std_dev: 0.5 }),
    ])
    .unwrap();
    let s = surface_of(&space, 1, |x| x[0] - x[1], 3);
    let m = space.moments();
    for method in [MomentMethod::Fosm, MomentMethod::Exact] {
        let r = reliability(&s, &space, 0.0, &m, method).unwrap();
        let tol = 1e-6;
        // The oracle's beta carries OpenTURNS' FORM optimizer tolerance (4.472127 against the
        // closed form 5 / sqrt(1.25) = 2 sqrt(5) = 4.4721360): compare it to 1e-5, and the
        // closed form to rounding.
        assert!((r.beta - 4.472127).abs() < 1e-5, "{method:?} beta {}", r.beta);
        assert!((r.beta - 2.0 * 5f64.sqrt()).abs() < 1e-12, "{method:?} beta {}", r.beta);
        assert!((r.dbeta_dmu[0] - 0.894427).abs() < tol);
        assert!((r.dbeta_dmu[1] + 0.894427).abs() < tol);
        assert!((r.dbeta_dsigma[0] + 3.577709).abs() < tol, "{:?}", r.dbeta_dsigma);
        assert!((r.dbeta_dsigma[1] + 1.788854).abs() < tol);
        assert!((r.dbeta_dvar[1] - (-1.788854 / (2.0 * 0.5))).abs() < tol);
        let std = Normal::standard();
        assert!((r.rp - std.cdf(r.beta)).abs() < 1e-15);
        let phi = (-0.5 * r.beta * r.beta).exp() / (2.0 * std::f64::consts::PI).sqrt();
        assert!((r.kappa[0] - phi * r.dbeta_dmu[0]).abs() < 1e-18);
        assert!((r.sigma[1] - phi * r.dbeta_dvar[1]).abs() < 1e-18);
        assert!((r.mu_g - 5.0).abs() < 1e-12 && (r.sigma_g - 1.25f64.sqrt()).abs() < 1e-12);
        // Eq. (46): |kappa| equal, sigma_1 larger (variance 1 vs 0.25 weights the same gradient).
        assert!((r.epsilon_mean[0] - 1.0).abs() < 1e-12 && (r.epsilon_mean[1] - 1.0).abs() < 1e-12);
        assert!((r.epsilon_variance[0] - 1.0).abs() < 1e-12 && (r.epsilon_variance[1] - 1.0).abs() < 1e-12);
        assert!((r.epsilon[0] - 2f64.sqrt()).abs() < 1e-12);
    }
}

#[test]
fn exact_moments_of_a_square_under_a_uniform() {
    // f = x^2, X ~ U(0, 2): E = 4/3, E[X^4] = 16/5, Var = 16/5 - 16/9.
    let space = DesignSpace::new(vec![param("a", Distribution::Uniform { lower: 0.0, upper: 2.0 })]).unwrap();
    let s = surface_of(&space, 2, |x| x[0] * x[0], 1);
    let (m, v) = exact_moments(&s, &space, &space.moments()).unwrap();
    assert!((m - 4.0 / 3.0).abs() < 1e-12, "{m}");
    assert!((v - (16.0 / 5.0 - 16.0 / 9.0)).abs() < 1e-12, "{v}");
    // The exact mean shifts with the variance (dE/dv = 1, the x^2 coefficient), FOSM does not.
    let ex = reliability(&s, &space, 0.0, &space.moments(), MomentMethod::Exact).unwrap();
    let fo = reliability(&s, &space, 0.0, &space.moments(), MomentMethod::Fosm).unwrap();
    assert!((ex.mu_g - 4.0 / 3.0).abs() < 1e-12 && (fo.mu_g - 1.0).abs() < 1e-12);
    // FOSM: sigma_g^2 = (2 mu)^2 var = 4/3.
    assert!((fo.sigma_g - (4.0f64 / 3.0).sqrt()).abs() < 1e-12);
}

#[test]
fn exact_moments_of_a_quartic_under_a_normal() {
    // f = x^4 with X ~ N(1, 0.5^2): E[X^4] = m^4 + 6 m^2 s^2 + 3 s^4, E[X^8] from the normal moments.
    let space = DesignSpace::new(vec![param("a", Distribution::Normal { mean: 1.0, std_dev: 0.5 })]).unwrap();
    let s = surface_of(&space, 4, |x| x[0].powi(4), 2);
    let (m, v) = exact_moments(&s, &space, &space.moments()).unwrap();
    let (mu, s2) = (1.0f64, 0.25f64);
    let e4 = mu.powi(4) + 6.0 * mu * mu * s2 + 3.0 * s2 * s2;
    // E[X^8] = sum_k C(8,2k) mu^(8-2k) s^(2k) (2k-1)!!
    let e8 = mu.powi(8)
        + 28.0 * mu.powi(6) * s2
        + 70.0 * 3.0 * mu.powi(4) * s2.powi(2)
        + 28.0 * 15.0 * mu * mu * s2.powi(3)
        + 105.0 * s2.powi(4);
    assert!((m - e4).abs() < 1e-10, "{m} vs {e4}");
    assert!((v - (e8 - e4 * e4)).abs() < 1e-9, "{v} vs {}", e8 - e4 * e4);
}

fn mixed_space() -> DesignSpace {
    DesignSpace::new(vec![
        param("a", Distribution::Uniform { lower: 0.9, upper: 1.1 }),
        param("b", Distribution::Normal { mean: 2.0, std_dev: 0.1 }),
        param("c", Distribution::Uniform { lower: -0.5, upper: 1.5 }),
    ])
    .unwrap()
}

fn cubic_quartic(x: &[f64]) -> f64 {
    3.0 + 2.0 * x[0] - x[1] * x[1] + 0.5 * x[0] * x[2] + x[2].powi(3) - 0.3 * x[2].powi(4) + x[1] * x[2]
}

#[test]
fn exact_moments_agree_with_monte_carlo() {
    let space = mixed_space();
    let s = surface_of(&space, 4, cubic_quartic, 4);
    let m = space.moments();
    let (mean, var) = exact_moments(&s, &space, &m).unwrap();
    let n = 400_000;
    let mut ys = Vec::with_capacity(n);
    sample_responses(&s, &space, &m, n, 99, |f| ys.push(f));
    let nf = n as f64;
    let mc_mean = ys.iter().sum::<f64>() / nf;
    let c2 = ys.iter().map(|y| (y - mc_mean).powi(2)).sum::<f64>() / nf;
    let c4 = ys.iter().map(|y| (y - mc_mean).powi(4)).sum::<f64>() / nf;
    // 4.5 standard errors: the test fails for a wrong formula, almost never by chance.
    let se_mean = (c2 / nf).sqrt();
    let se_var = ((c4 - c2 * c2) / nf).sqrt();
    assert!((mc_mean - mean).abs() < 4.5 * se_mean, "mean {mean} vs MC {mc_mean} +- {se_mean}");
    assert!((c2 - var).abs() < 4.5 * se_var, "var {var} vs MC {c2} +- {se_var}");
}

#[test]
fn exact_derivatives_match_finite_differences() {
    let space = mixed_space();
    let s = surface_of(&space, 4, cubic_quartic, 6);
    let m0 = space.moments();
    let allow = 2.5;
    let r = reliability(&s, &space, allow, &m0, MomentMethod::Exact).unwrap();
    let beta = |m: &InputMoments| {
        let (mu, v) = exact_moments(&s, &space, m).unwrap();
        (mu - allow) / v.sqrt()
    };
    assert!((beta(&m0) - r.beta).abs() < 1e-12);
    for j in 0..3 {
        let h = 1e-5 * m0.mean[j].abs().max(1.0);
        let mut a = m0.clone();
        let mut b = m0.clone();
        a.mean[j] += h;
        b.mean[j] -= h;
        let fd = (beta(&a) - beta(&b)) / (2.0 * h);
        assert!((r.dbeta_dmu[j] - fd).abs() < 1e-6 * (1.0 + fd.abs()), "mu_{j}: {} vs {fd}", r.dbeta_dmu[j]);
        let hv = 1e-4 * m0.variance[j];
        let mut a = m0.clone();
        let mut b = m0.clone();
        a.variance[j] += hv;
        b.variance[j] -= hv;
        let fd = (beta(&a) - beta(&b)) / (2.0 * hv);
        assert!((r.dbeta_dvar[j] - fd).abs() < 1e-5 * (1.0 + fd.abs()), "var_{j}: {} vs {fd}", r.dbeta_dvar[j]);
    }
}

#[test]
fn monte_carlo_brackets_the_normal_reliability() {
    // Linear g with normal inputs is exactly normal, so R_p = Phi(beta) exactly.
    let space = DesignSpace::new(vec![
        param("x1", Distribution::Normal { mean: 10.0, std_dev: 1.0 }),
        param("x2", Distribution::Normal { mean: 5.0, std_dev: 0.5 }),
    ])
    .unwrap();
    let s = surface_of(&space, 1, |x| x[0] - x[1], 3);
    let m = space.moments();
    let r = reliability(&s, &space, 4.0, &m, MomentMethod::Exact).unwrap();
    let mc = monte_carlo(&s, &space, 4.0, &m, 200_000, 17);
    assert_eq!(mc.n, 200_000);
    assert!(mc.ci_low < r.rp && r.rp < mc.ci_high, "{mc:?} vs {}", r.rp);
    assert!(mc.ci_high - mc.ci_low < 0.01);
    assert_eq!(mc, monte_carlo(&s, &space, 4.0, &m, 200_000, 17));
}

#[test]
fn zero_variance_is_an_error() {
    let space = DesignSpace::new(vec![param("a", Distribution::Uniform { lower: 0.0, upper: 1.0 })]).unwrap();
    let s = surface_of(&space, 1, |x| 2.0 * x[0], 1);
    let m = InputMoments { mean: vec![0.5], variance: vec![0.0] };
    assert_eq!(reliability(&s, &space, 0.0, &m, MomentMethod::Fosm), Err(paquad::doe::DoeError::ZeroVariance));
    let bad = InputMoments { mean: vec![0.5], variance: vec![-1.0] };
    assert!(reliability(&s, &space, 0.0, &bad, MomentMethod::Exact).is_err());
}

#[test]
fn ranking_orders_by_the_chosen_index() {
    // f = 5 a + b + 0.1 c^2 ...: a dominates the mean sensitivities.
    let space = mixed_space();
    let s = surface_of(&space, 2, |x| 5.0 * x[0] + x[1] + 0.1 * x[2] * x[2], 2);
    let r = reliability(&s, &space, 5.0, &space.moments(), MomentMethod::Exact).unwrap();
    let by_mean = rank(&space, &r, RankBy::Mean);
    assert_eq!(by_mean[0].name, "a");
    assert_eq!(by_mean[0].rank, 1);
    assert!((by_mean[0].index - 1.0).abs() < 1e-12);
    for w in by_mean.windows(2) {
        assert!(w[0].index >= w[1].index);
    }
    let global = rank(&space, &r, RankBy::Global);
    for v in &global {
        let j = space.names().iter().position(|n| *n == v.name).unwrap();
        assert!((v.index - r.epsilon[j]).abs() < 1e-15);
        assert!((v.epsilon - r.epsilon[j]).abs() < 1e-15);
        assert_eq!(v.kappa, r.kappa[j]);
    }
    assert_eq!(select(&by_mean, Selection::Top(2)).len(), 2);
    assert_eq!(select(&by_mean, Selection::MinIndex(0.99)).len(), 1);
    assert_eq!(by_mean[0].lower, 0.9);
    assert_eq!(by_mean[0].upper, 1.1);
}

#[test]
fn fosm_equals_exact_for_a_linear_surface_in_20_variables() {
    // Table 3-like space: 20 uniform parameters on +-10 %; a linear surface has exact first and
    // second moments equal to the FOSM ones, whatever the input distributions.
    let space = DesignSpace::new(
        (0..20)
            .map(|j| {
                let mu = 0.05 + 0.01 * j as f64;
                param(&format!("p{j}"), Distribution::Uniform { lower: 0.9 * mu, upper: 1.1 * mu })
            })
            .collect(),
    )
    .unwrap();
    let w: Vec<f64> = (0..20).map(|j| ((j as f64) * 1.7).sin() * 100.0).collect();
    let s = surface_of(&space, 1, |x| 50.0 + x.iter().zip(&w).map(|(a, b)| a * b).sum::<f64>(), 8);
    let m = space.moments();
    let allow = s.predict(&vec![0.0; 20]) - 0.2;
    let a = reliability(&s, &space, allow, &m, MomentMethod::Fosm).unwrap();
    let b = reliability(&s, &space, allow, &m, MomentMethod::Exact).unwrap();
    assert!((a.beta - b.beta).abs() < 1e-9 * a.beta.abs());
    for j in 0..20 {
        assert!((a.kappa[j] - b.kappa[j]).abs() < 1e-8 * a.kappa[j].abs().max(1e-12), "kappa {j}");
        assert!((a.sigma[j] - b.sigma[j]).abs() < 1e-8 * a.sigma[j].abs().max(1e-12), "sigma {j}");
        // dg/dx_j = w_j recovered in physical units.
        assert!((a.dbeta_dmu[j] * a.sigma_g - w[j]).abs() < 1e-6 * w[j].abs().max(1.0));
    }
}

#[test]
fn exact_variance_sensitivities_can_take_either_sign() {
    // PAPER-NOTES item 4: f = 10 + x0 + x1 + 3 x0^2 - 3 x1^2, x ~ U(-1, 1). E[f] = 10 + 3 v0 - 3 v1,
    // Var f = v0 + v1 + 9 * 0.8 (v0^2 + v1^2); with f_allow = 9.5 (mu_g = 0.5):
    // dbeta/dv0 = 3/sigma - mu/(2 sigma^3) (1 + 14.4 v0) > 0 and dbeta/dv1 < 0.
    let space = DesignSpace::new(vec![
        param("a", Distribution::Uniform { lower: -1.0, upper: 1.0 }),
        param("b", Distribution::Uniform { lower: -1.0, upper: 1.0 }),
    ])
    .unwrap();
    let s = surface_of(&space, 2, |x| 10.0 + x[0] + x[1] + 3.0 * x[0] * x[0] - 3.0 * x[1] * x[1], 5);
    let m = space.moments();
    let ex = reliability(&s, &space, 9.5, &m, MomentMethod::Exact).unwrap();
    let v: f64 = 1.0 / 3.0;
    let var = 2.0 * v + 14.4 * v * v;
    let sg = var.sqrt();
    assert!((ex.mu_g - 0.5).abs() < 1e-10 && (ex.sigma_g - sg).abs() < 1e-10);
    let expect0 = 3.0 / sg - 0.5 / (2.0 * sg.powi(3)) * (1.0 + 14.4 * v);
    let expect1 = -3.0 / sg - 0.5 / (2.0 * sg.powi(3)) * (1.0 + 14.4 * v);
    assert!((ex.dbeta_dvar[0] - expect0).abs() < 1e-9, "{} vs {expect0}", ex.dbeta_dvar[0]);
    assert!((ex.dbeta_dvar[1] - expect1).abs() < 1e-9, "{} vs {expect1}", ex.dbeta_dvar[1]);
    assert!(ex.sigma[0] > 0.0 && ex.sigma[1] < 0.0);
    // FOSM: every variance sensitivity has the sign of -mu_g.
    let fo = reliability(&s, &space, 9.5, &m, MomentMethod::Fosm).unwrap();
    assert!(fo.mu_g > 0.0 && fo.sigma.iter().all(|&x| x < 0.0));
}

#[test]
fn indices_survive_a_vanishing_density_at_large_beta() {
    // g = x1 - 2 x2 - 40, X1 ~ N(100, 1), X2 ~ N(5, 0.5): beta = 50 / sqrt(2) = 35.36, where
    // phi(beta) = 1e-272 ... and R_p rounds to 1. The normalized indices are ratios in which
    // phi(beta) cancels: they must still rank x2 (|dbeta/dmu| = 2/sqrt(2)) above x1 (1/sqrt(2)).
    let space = DesignSpace::new(vec![
        param("x1", Distribution::Normal { mean: 100.0, std_dev: 1.0 }),
        param("x2", Distribution::Normal { mean: 5.0, std_dev: 0.5 }),
    ])
    .unwrap();
    let s = surface_of(&space, 1, |x| x[0] - 2.0 * x[1], 5);
    let m = space.moments();
    for allowable in [40.0, 0.0] {
        let r = reliability(&s, &space, allowable, &m, MomentMethod::Exact).unwrap();
        assert!(r.beta > 30.0, "beta {}", r.beta);
        assert!((r.epsilon_mean[1] - 1.0).abs() < 1e-9, "{:?}", r.epsilon_mean);
        assert!((r.epsilon_mean[0] - 0.5).abs() < 1e-9, "{:?}", r.epsilon_mean);
        let ranked = rank(&space, &r, RankBy::Mean);
        assert_eq!(ranked.iter().find(|v| v.rank == 1).unwrap().name, "x2");
    }
}

#[test]
fn parallel_sampled_responses_equal_the_sequential_draws_for_any_thread_count() {
    // A mixed uniform/normal space (the normal draws take a variable count of random numbers):
    // the block-parallel responses are those of the sequential stream, bit for bit, and the
    // Monte Carlo estimate from them is monte_carlo's.
    let space = mixed_space();
    let s = surface_of(&space, 4, cubic_quartic, 21);
    let m = space.moments();
    let n = 40_000;
    let mut seq = Vec::new();
    sample_responses(&s, &space, &m, n, 77, |f| seq.push(f));
    for threads in [1, 2, 3] {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        let par = pool.install(|| sampled_responses(&s, &space, &m, n, 77));
        assert_eq!(par, seq, "{threads} threads");
    }
    let mean = seq.iter().sum::<f64>() / n as f64;
    assert_eq!(MonteCarlo::of_responses(&seq, mean), monte_carlo(&s, &space, mean, &m, n, 77));
}
