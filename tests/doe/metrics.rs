//! Accuracy metrics (eqs. (40)-(42)), Table 4 thresholds and the order selection rule.

use paquad::doe::metrics::{nrmse, raae, rmae, rmse, rmse_as_printed, rs};
use paquad::doe::{accuracy, select_order, Accuracy, SelectionRule, Thresholds};

const Y: [f64; 4] = [1.0, 2.0, 3.0, 4.0];
const YHAT: [f64; 4] = [1.1, 1.9, 3.2, 3.8];

#[test]
fn hand_computed_case() {
    // Errors -0.1, 0.1, -0.2, 0.2; ybar = 2.5; SST = 5; sum |y - ybar| = 4; SSE = 0.1.
    assert!((rs(&Y, &YHAT) - 0.98).abs() < 1e-14);
    assert!((raae(&Y, &YHAT) - 0.15).abs() < 1e-14);
    assert!((rmae(&Y, &YHAT) - 0.2).abs() < 1e-14);
    assert!((rmse(&Y, &YHAT) - (0.1f64 / 4.0).sqrt()).abs() < 1e-14);
    // Eq. (42) as printed is the spread of y: sqrt(5 / 4), whatever the predictions.
    assert!((rmse_as_printed(&Y) - 1.25f64.sqrt()).abs() < 1e-14);
    let a = accuracy(&Y, &YHAT);
    // Normalized RMSE: RMSE / sd = sqrt(0.1 / 4) / sqrt(5 / 4) = sqrt(0.02) = sqrt(1 - RS).
    assert!((nrmse(&Y, &YHAT) - 0.02f64.sqrt()).abs() < 1e-14);
    assert_eq!(
        a,
        Accuracy {
            rs: rs(&Y, &YHAT),
            raae: raae(&Y, &YHAT),
            rmae: rmae(&Y, &YHAT),
            rmse: rmse(&Y, &YHAT),
            nrmse: nrmse(&Y, &YHAT)
        }
    );
    let f = a.flags(&Thresholds::default());
    assert!(f.all(), "{f:?}");
    let strict = Thresholds { rmae_max: 0.15, rs_min: 0.99, ..Thresholds::default() };
    let f = a.flags(&strict);
    assert!(!f.rs && f.raae && !f.rmae && f.rmse && !f.all(), "{f:?}");
}

#[test]
fn perfect_prediction() {
    let a = accuracy(&Y, &Y);
    assert_eq!((a.rs, a.raae, a.rmae, a.rmse), (1.0, 0.0, 0.0, 0.0));
    assert!(a.flags(&Thresholds::default()).all());
}

/// Metrics of one validation set: NRMSE^2 = 1 - RS holds for any set, so NRMSE follows from RS.
fn acc(rs: f64, raae: f64, rmae: f64, rmse: f64) -> Accuracy {
    Accuracy { rs, raae, rmae, rmse, nrmse: (1.0 - rs).sqrt() }
}

#[test]
fn the_rmse_threshold_is_unit_free() {
    // The same fit in another unit (x 1000, e.g. mm instead of m) and shifted (g = f - f_allow):
    // RS, RAAE, RMAE and NRMSE do not move, the conventional RMSE scales, and the Table 4 flags
    // (RMSE < 0.2 applied to NRMSE) do not change.
    let big: Vec<f64> = Y.iter().map(|y| 1000.0 * y + 72.0).collect();
    let big_hat: Vec<f64> = YHAT.iter().map(|y| 1000.0 * y + 72.0).collect();
    let (a, b) = (accuracy(&Y, &YHAT), accuracy(&big, &big_hat));
    assert!((b.rmse / a.rmse - 1000.0).abs() < 1e-9);
    assert!((b.nrmse - a.nrmse).abs() < 1e-12 && (b.rs - a.rs).abs() < 1e-12);
    assert!(b.rmse > 0.2, "the conventional RMSE alone would fail: {}", b.rmse);
    assert_eq!(a.flags(&Thresholds::default()), b.flags(&Thresholds::default()));
    assert!(b.flags(&Thresholds::default()).all());
    // NRMSE^2 = 1 - RS on any set.
    let y: Vec<f64> = (0..50).map(|i| ((i * 37) % 11) as f64 + 0.3 * i as f64).collect();
    let yh: Vec<f64> = y.iter().enumerate().map(|(i, v)| v + 0.2 * (i as f64).sin()).collect();
    assert!((nrmse(&y, &yh).powi(2) - (1.0 - rs(&y, &yh))).abs() < 1e-12);
}

#[test]
fn paper_rule_picks_quadratic_on_table4() {
    let table4 = [
        (1u8, acc(0.98898, 0.01807, 0.05898, 0.02401)),
        (2, acc(0.99985, 0.00157, 0.00789, 0.00201)),
        (3, acc(0.99985, 0.00175, 0.00676, 0.00232)),
        (4, acc(0.99984, 0.0022, 0.0107, 0.00284)),
    ];
    assert_eq!(select_order(&table4, SelectionRule::default()), Some(2));
    assert_eq!(select_order(&table4, SelectionRule::Fixed { order: 3 }), Some(3));
    assert_eq!(select_order(&table4, SelectionRule::Fixed { order: 5 }), None);
    // Unacceptable orders are skipped even if their overall accuracy is best.
    let mut t = table4;
    t[1].1.rmae = 0.5;
    assert_eq!(select_order(&t, SelectionRule::default()), Some(3));
    // Nothing acceptable.
    let bad = [(1u8, acc(0.5, 0.5, 0.9, 1.0))];
    assert_eq!(select_order(&bad, SelectionRule::default()), None);
    // Strictly best quartic.
    let q = [(1u8, acc(0.95, 0.1, 0.2, 0.1)), (4, acc(0.999, 0.01, 0.05, 0.01))];
    assert_eq!(select_order(&q, SelectionRule::default()), Some(4));
}

/// The streamed sums (`Mean`, then `AccuracySums`, one point at a time, what a study of any
/// size scores its validation set with) give the bits of each metric's own function on the
/// slices, for sets of 2 to 5000 points with responses of very different scales.
#[test]
fn streamed_sums_give_the_bits_of_each_metric() {
    use paquad::doe::{AccuracySums, Mean};
    let mut s = 0x2545_F491_4F6C_DD1Du64;
    let mut u = move || {
        s ^= s << 13;
        s ^= s >> 7;
        s ^= s << 17;
        (s >> 11) as f64 / (1u64 << 53) as f64
    };
    for (n, scale) in [(2, 1.0), (3, 1e-6), (17, 40.0), (1000, 1e5), (5000, 0.3)] {
        let y: Vec<f64> = (0..n).map(|_| scale * (1.0 + u())).collect();
        let yhat: Vec<f64> = y.iter().map(|v| v * (1.0 + 0.01 * (u() - 0.5))).collect();
        let mut mean = Mean::default();
        y.iter().for_each(|v| mean.push(*v));
        let mut sums = AccuracySums::new(mean.mean());
        y.iter().zip(&yhat).for_each(|(a, b)| sums.push(*a, *b));
        assert_eq!(sums.len(), n);
        let (got, whole) = (sums.accuracy(), accuracy(&y, &yhat));
        for (name, g, w, f) in [
            ("RS", got.rs, whole.rs, rs(&y, &yhat)),
            ("RAAE", got.raae, whole.raae, raae(&y, &yhat)),
            ("RMAE", got.rmae, whole.rmae, rmae(&y, &yhat)),
            ("RMSE", got.rmse, whole.rmse, rmse(&y, &yhat)),
            ("NRMSE", got.nrmse, whole.nrmse, nrmse(&y, &yhat)),
        ] {
            assert_eq!(g.to_bits(), f.to_bits(), "{name}, n = {n}: streamed {g} vs {f}");
            assert_eq!(w.to_bits(), f.to_bits(), "{name}, n = {n}: accuracy() {w} vs {f}");
        }
    }
}
