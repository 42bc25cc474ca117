//! Design space: validation, quantiles, coding.

use paquad::doe::{DesignSpace, Distribution, DoeError, Parameter};
use proptest::prelude::*;

fn uni(name: &str, lo: f64, hi: f64) -> Parameter {
    Parameter {
        name: name.into(),
        unit: "m".into(),
        nominal: 0.5 * (lo + hi),
        distribution: Distribution::Uniform { lower: lo, upper: hi },
    }
}

#[test]
fn rejects_bad_spaces() {
    assert_eq!(DesignSpace::new(vec![]), Err(DoeError::EmptySpace));
    assert_eq!(
        DesignSpace::new(vec![uni("a", 0.0, 1.0), uni("a", 0.0, 2.0)]),
        Err(DoeError::DuplicateName("a".into()))
    );
    assert!(matches!(DesignSpace::new(vec![uni("a", 1.0, 1.0)]), Err(DoeError::InvalidParameter { .. })));
    assert!(matches!(DesignSpace::new(vec![uni("a", 0.0, f64::NAN)]), Err(DoeError::InvalidParameter { .. })));
    let n = Parameter {
        name: "n".into(),
        unit: "m".into(),
        nominal: 1.0,
        distribution: Distribution::Normal { mean: 1.0, std_dev: 0.0 },
    };
    let e = DesignSpace::new(vec![n]).unwrap_err();
    assert!(e.to_string().contains("`n`") && e.to_string().contains("std_dev"), "{e}");
}

#[test]
fn distribution_moments_and_quantiles() {
    let u = Distribution::Uniform { lower: 0.9, upper: 1.1 };
    assert!((u.mean() - 1.0).abs() < 1e-15);
    // Table 3 (PAPER-NOTES item 2): +-10 % uniform has variance mu^2 / 300.
    assert!((u.variance() - 1.0 / 300.0).abs() < 1e-15);
    assert!((u.quantile(0.25) - 0.95).abs() < 1e-15);
    let n = Distribution::Normal { mean: 2.0, std_dev: 0.5 };
    assert!((n.quantile(0.5) - 2.0).abs() < 1e-12);
    // Phi^-1(0.975) = 1.959964
    assert!((n.quantile(0.975) - (2.0 + 0.5 * 1.959_963_985)).abs() < 1e-8);
    assert_eq!(n.coding_bounds(), (0.5, 3.5));
    assert_eq!(u.coding_bounds(), (0.9, 1.1));
    let w = u.with_moments(2.0, 3.0);
    assert!((w.mean() - 2.0).abs() < 1e-14 && (w.variance() - 3.0).abs() < 1e-12);
}

#[test]
fn coding_maps_bounds_to_unit_interval() {
    let s = DesignSpace::new(vec![uni("a", 2.0, 4.0), uni("b", -1.0, 0.0)]).unwrap();
    assert_eq!(s.code(&[2.0, 0.0]), vec![-1.0, 1.0]);
    assert_eq!(s.code(&[3.0, -0.5]), vec![0.0, 0.0]);
    assert_eq!(s.map_unit(&[0.5, 0.25]), vec![3.0, -0.75]);
    assert_eq!(s.names(), vec!["a", "b"]);
}

proptest! {
    #[test]
    fn coding_round_trip(lo in -1e3f64..1e3, w in 1e-6f64..1e3, mean in -10f64..10.0, sd in 1e-3f64..10.0, u in 0.001f64..0.999, v in 0.001f64..0.999) {
        let s = DesignSpace::new(vec![
            uni("a", lo, lo + w),
            Parameter { name: "b".into(), unit: "kg".into(), nominal: mean, distribution: Distribution::Normal { mean, std_dev: sd } },
        ]).unwrap();
        let x = s.map_unit(&[u, v]);
        let c = s.code(&x);
        prop_assert!(c[0] >= -1.0 - 1e-12 && c[0] <= 1.0 + 1e-12);
        let back = s.decode(&c);
        prop_assert!((back[0] - x[0]).abs() <= 1e-9 * (1.0 + x[0].abs()));
        prop_assert!((back[1] - x[1]).abs() <= 1e-9 * (1.0 + x[1].abs()));
    }
}
