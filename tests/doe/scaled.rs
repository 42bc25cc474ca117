//! Unit-free sensitivities (`doe::scaled`): kappa and sigma scaled by each parameter's standard
//! deviation or mean; invariance under a change of unit, and the link to the Sobol' indices of a
//! linear surface.

use paquad::doe::{
    fit, rank, reliability, sample, sobol_indices, DesignSpace, Distribution, MomentMethod, Parameter, PolynomialBasis,
    RankBy, ResponseSurface, Sampler,
};

fn param(name: &str, d: Distribution) -> Parameter {
    Parameter { name: name.into(), unit: "m".into(), nominal: d.mean(), distribution: d }
}

fn surface_of(space: &DesignSpace, order: u8, f: impl Fn(&[f64]) -> f64, seed: u64) -> ResponseSurface {
    let basis = PolynomialBasis::new(order, space.dim()).unwrap();
    let n = 2 * basis.n_terms() + 4;
    let des = sample(&Sampler::Lhs, n, space.dim(), seed).unwrap();
    let xs: Vec<Vec<f64>> = des.points.iter().map(|u| space.map_unit(u)).collect();
    let y: Vec<f64> = xs.iter().map(|x| f(x)).collect();
    let coded: Vec<Vec<f64>> = xs.iter().map(|x| space.code(x)).collect();
    fit(basis, &coded, &y).unwrap()
}

/// A screw diameter of 25 mm +- 10 % with a steep slope and a plate length of 630 mm +- 10 % with
/// a gentle one, like d_sc and l_ip2 (physical units: m).
fn screw_and_plate(unit: f64) -> DesignSpace {
    DesignSpace::new(vec![
        param("d", Distribution::Uniform { lower: 0.0225 * unit, upper: 0.0275 * unit }),
        param("l", Distribution::Uniform { lower: 0.567 * unit, upper: 0.693 * unit }),
    ])
    .unwrap()
}

#[test]
fn scaled_indices_rank_by_what_a_parameter_moves_not_by_its_unit() {
    // f = 40 + 100 d + 10 l: per metre d moves f ten times more, but over its range (sd 1.44 mm
    // against 36.4 mm) l moves it 2.5 times more.
    for (method, unit) in [(MomentMethod::Exact, 1.0), (MomentMethod::Fosm, 1.0), (MomentMethod::Exact, 1000.0)] {
        let space = screw_and_plate(unit);
        let s = surface_of(&space, 1, |x| 40.0 + 100.0 * x[0] / unit + 10.0 * x[1] / unit, 3);
        let m = space.moments();
        let r = reliability(&s, &space, 46.7, &m, method).unwrap();
        let sd: Vec<f64> = m.variance.iter().map(|v| v.sqrt()).collect();
        // The paper's mean index ranks d first; the sd-scaled one ranks l first.
        assert_eq!(rank(&space, &r, RankBy::Mean)[0].name, "d");
        let by_sd = rank(&space, &r, RankBy::MeanScaledSd);
        assert_eq!(by_sd[0].name, "l");
        // kappa sd = 100 sd_d phi / sigma_g etc.: ratio 100 sd_d / (10 sd_l) = 0.0025 / 0.063 * 10.
        let expect = (100.0 * sd[0]) / (10.0 * sd[1]);
        assert!((r.scaled.by_sd.mean[0] - expect).abs() < 1e-9, "{:?} vs {expect}", r.scaled.by_sd.mean);
        assert!((r.scaled.by_sd.mean[1] - 1.0).abs() < 1e-12);
        for j in 0..2 {
            assert!((r.scaled.by_sd.kappa[j] - r.kappa[j] * sd[j]).abs() <= 1e-15 * r.kappa[j].abs() * sd[j] + 1e-300);
            let var = m.variance[j];
            assert!((r.scaled.by_sd.sigma[j] - r.sigma[j] * var).abs() <= 1e-12 * (r.sigma[j] * var).abs() + 1e-300);
            assert!(
                (r.scaled.by_mean.kappa[j] - r.kappa[j] * m.mean[j]).abs() <= 1e-12 * (r.kappa[j] * m.mean[j]).abs()
            );
            assert!(
                (by_sd.iter().find(|v| v.name == space.parameters[j].name).unwrap().kappa_scaled_sd
                    - r.scaled.by_sd.kappa[j])
                    .abs()
                    <= 1e-15 * r.scaled.by_sd.kappa[j].abs()
            );
        }
        // Mean-scaled: 100 * 0.025 = 2.5 against 10 * 0.63 = 6.3.
        assert!((r.scaled.by_mean.mean[0] - 2.5 / 6.3).abs() < 1e-9, "{:?}", r.scaled.by_mean.mean);
    }
}

#[test]
fn scaled_indices_do_not_depend_on_the_unit() {
    // The same model in m and in mm: the paper's kappa changes by 1000, the scaled ones not at all.
    let m_space = screw_and_plate(1.0);
    let mm_space = screw_and_plate(1000.0);
    let f_m = |x: &[f64]| 40.0 + 100.0 * x[0] + 10.0 * x[1] + 300.0 * x[0] * x[1];
    let f_mm = |x: &[f64]| f_m(&[x[0] / 1000.0, x[1] / 1000.0]);
    let a =
        reliability(&surface_of(&m_space, 2, f_m, 4), &m_space, 47.0, &m_space.moments(), MomentMethod::Exact).unwrap();
    let b = reliability(&surface_of(&mm_space, 2, f_mm, 4), &mm_space, 47.0, &mm_space.moments(), MomentMethod::Exact)
        .unwrap();
    for j in 0..2 {
        assert!((a.kappa[j] / b.kappa[j] - 1000.0).abs() < 1e-6, "{} {}", a.kappa[j], b.kappa[j]);
        for (x, y) in [
            (a.scaled.by_sd.kappa[j], b.scaled.by_sd.kappa[j]),
            (a.scaled.by_sd.sigma[j], b.scaled.by_sd.sigma[j]),
            (a.scaled.by_mean.kappa[j], b.scaled.by_mean.kappa[j]),
            (a.scaled.by_sd.global[j], b.scaled.by_sd.global[j]),
        ] {
            assert!((x - y).abs() < 1e-9 * x.abs().max(1e-12), "{x} vs {y}");
        }
    }
}

#[test]
fn sd_scaled_mean_index_of_a_linear_surface_is_the_root_of_its_sobol_ratio() {
    // For a linear f under independent inputs, kappa_j sd_j ~ w_j sd_j and S_j = w_j^2 sd_j^2 / D:
    // (mean_scaled_sd_j)^2 = S_j / max S.
    let space = DesignSpace::new(
        (0..6)
            .map(|j| {
                let mu = 0.02 + 0.1 * j as f64;
                param(&format!("p{j}"), Distribution::Uniform { lower: 0.9 * mu, upper: 1.1 * mu })
            })
            .collect(),
    )
    .unwrap();
    let w = [300.0, -20.0, 15.0, 4.0, -9.0, 1.0];
    let s = surface_of(&space, 1, |x| 50.0 + x.iter().zip(&w).map(|(a, b)| a * b).sum::<f64>(), 9);
    let r = reliability(&s, &space, 54.5, &space.moments(), MomentMethod::Exact).unwrap();
    let sob = sobol_indices(&s, &space);
    let smax = sob.first_order.iter().flatten().fold(0.0_f64, |a, &b| a.max(b));
    for j in 0..6 {
        let sj = sob.first_order[j].unwrap();
        assert!((r.scaled.by_sd.mean[j].powi(2) - sj / smax).abs() < 1e-9, "{j}");
    }
}
