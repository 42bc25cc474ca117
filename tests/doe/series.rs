//! Series-system reliability on response surfaces (`paquad::doe::series`): the first-order
//! bounds hold, independent components give 1 - prod (1 - P_fi), and one component reproduces
//! the single-surface Monte Carlo check sample for sample.

use paquad::doe::series::{first_order_bounds, series_monte_carlo};
use paquad::doe::{
    fit, monte_carlo, sample, DesignSpace, Distribution, Parameter, PolynomialBasis, ResponseSurface, Sampler,
};

fn param(name: &str, d: Distribution) -> Parameter {
    Parameter { name: name.into(), unit: "m".into(), nominal: d.mean(), distribution: d }
}

fn surface_of(space: &DesignSpace, order: u8, f: impl Fn(&[f64]) -> f64) -> ResponseSurface {
    let basis = PolynomialBasis::new(order, space.dim()).unwrap();
    let n = 2 * basis.n_terms() + 4;
    let des = sample(&Sampler::Lhs, n, space.dim(), 5).unwrap();
    let xs: Vec<Vec<f64>> = des.points.iter().map(|u| space.map_unit(u)).collect();
    let y: Vec<f64> = xs.iter().map(|x| f(x)).collect();
    let coded: Vec<Vec<f64>> = xs.iter().map(|x| space.code(x)).collect();
    fit(basis, &coded, &y).unwrap()
}

fn space3() -> DesignSpace {
    DesignSpace::new(vec![
        param("a", Distribution::Uniform { lower: 0.0, upper: 1.0 }),
        param("b", Distribution::Uniform { lower: 0.0, upper: 1.0 }),
        param("c", Distribution::Normal { mean: 0.0, std_dev: 1.0 }),
    ])
    .unwrap()
}

#[test]
fn independent_components_and_the_bounds() {
    // f1 = 10 a, f2 = 10 b with a, b independent uniform on [0, 1] and f_allow = 2:
    // P_f1 = P_f2 = 0.2, P_f = 1 - 0.8^2 = 0.36, bounds [0.2, 0.4].
    let space = space3();
    let s1 = surface_of(&space, 1, |x| 10.0 * x[0]);
    let s2 = surface_of(&space, 1, |x| 10.0 * x[1]);
    let m = space.moments();
    let n = 200_000;
    let r = series_monte_carlo(&[&s1, &s2], &space, 2.0, &m, n, 17).unwrap();
    let tol = 4.0 * (0.36f64 * 0.64 / n as f64).sqrt();
    assert!((r.pf - 0.36).abs() < tol, "{}", r.pf);
    assert!(r.pf_low < 0.36 && 0.36 < r.pf_high);
    for p in &r.component_pf {
        assert!((p - 0.2).abs() < tol, "{p}");
    }
    let (lo, hi) = first_order_bounds(&r.component_pf);
    // On the same samples the system fraction always lies within the bounds of the components'.
    assert!(lo <= r.pf && r.pf <= hi, "{lo} <= {} <= {hi}", r.pf);
    assert!((first_order_bounds(&[0.2, 0.2]).0 - 0.2).abs() < 1e-15);
    assert!((first_order_bounds(&[0.2, 0.2]).1 - 0.4).abs() < 1e-15);
    assert_eq!(first_order_bounds(&[0.7, 0.6]).1, 1.0);
    // Fully dependent components (the same surface twice): P_f is the lower bound.
    let d = series_monte_carlo(&[&s1, &s1], &space, 2.0, &m, 50_000, 3).unwrap();
    assert_eq!(d.pf, d.component_pf[0]);
}

#[test]
fn bounds_hold_for_correlated_nonlinear_components() {
    let space = space3();
    let s1 = surface_of(&space, 2, |x| 3.0 + x[0] + 0.5 * x[2] - x[1] * x[1]);
    let s2 = surface_of(&space, 2, |x| 2.5 + x[1] - 0.3 * x[2] + x[0] * x[2]);
    let s3 = surface_of(&space, 2, |x| 2.8 - x[0] * x[1] + 0.4 * x[2] * x[2]);
    let m = space.moments();
    for (allow, seed) in [(2.0, 1u64), (2.5, 2), (3.0, 3)] {
        let r = series_monte_carlo(&[&s1, &s2, &s3], &space, allow, &m, 20_000, seed).unwrap();
        let (lo, hi) = first_order_bounds(&r.component_pf);
        assert!(lo <= r.pf && r.pf <= hi, "allow {allow}: {lo} <= {} <= {hi}", r.pf);
        assert!(r.pf > 0.0 && r.pf < 1.0);
    }
}

#[test]
fn one_component_is_the_single_surface_check() {
    let space = space3();
    let s = surface_of(&space, 2, |x| 5.0 + x[0] - x[1] * x[2]);
    let m = space.moments();
    let r = series_monte_carlo(&[&s], &space, 5.2, &m, 30_000, 99).unwrap();
    let single = monte_carlo(&s, &space, 5.2, &m, 30_000, 99);
    // the same input samples: R_p of the check is exactly 1 - P_f
    assert!((r.pf + single.rp - 1.0).abs() < 1e-12, "{} {}", r.pf, single.rp);
}
