//! The paper's Table 2: eight poses and the first six natural frequencies (Hz) of the
//! analytical model, the SAMCEF simulation and the experiment.

use crate::kinematics::Pose;
use std::f64::consts::PI;

/// One pose row of Table 2.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Table2Row {
    /// Roman numeral of the pose.
    pub name: &'static str,
    /// (z, alpha, beta, gamma), m and rad.
    pub pose: Pose,
    /// Analytical model, Hz.
    pub analytical: [f64; 6],
    /// FE simulation, Hz.
    pub simulation: [f64; 6],
    /// Experiment, Hz.
    pub experiment: [f64; 6],
}

const fn row(
    name: &'static str,
    z: f64,
    a: f64,
    b: f64,
    g: f64,
    an: [f64; 6],
    si: [f64; 6],
    ex: [f64; 6],
) -> Table2Row {
    Table2Row { name, pose: Pose { z, alpha: a, beta: b, gamma: g }, analytical: an, simulation: si, experiment: ex }
}

/// Table 2 of the paper, poses I..VIII.
pub const TABLE2: [Table2Row; 8] = [
    row(
        "I",
        1.0,
        0.0,
        0.0,
        0.0,
        [41.9304, 44.1657, 82.4025, 94.6113, 92.7057, 143.2316],
        [35.5523, 36.1542, 64.9501, 81.9512, 87.3907, 129.2675],
        [32.4898, 34.2315, 60.6773, 72.7372, 71.3741, 108.8969],
    ),
    row(
        "II",
        1.0,
        0.0,
        0.0,
        PI,
        [41.4272, 44.3282, 83.1551, 94.6537, 93.8977, 142.4961],
        [35.3664, 37.7455, 71.5466, 80.0202, 78.9961, 115.8921],
        [32.6736, 33.6141, 65.0023, 73.2241, 71.5970, 104.9939],
    ),
    row(
        "III",
        1.0,
        0.0,
        PI / 12.0,
        0.0,
        [40.3680, 43.5945, 82.3984, 93.9079, 96.2659, 150.3307],
        [35.4754, 37.3910, 68.9345, 80.0847, 82.1822, 127.9465],
        [30.0822, 34.1650, 60.3733, 69.8487, 71.1116, 112.1317],
    ),
    row(
        "IV",
        1.0,
        PI / 12.0,
        0.0,
        0.0,
        [40.9937, 43.2746, 81.9762, 93.9391, 96.3282, 140.0827],
        [35.0209, 37.7225, 69.9667, 81.2197, 83.2854, 119.3925],
        [32.7171, 33.6979, 63.0069, 70.2946, 72.5737, 106.6450],
    ),
    row(
        "V",
        0.85,
        0.0,
        0.0,
        0.0,
        [42.1163, 58.0972, 108.4610, 128.3735, 125.8064, 152.1344],
        [36.1695, 49.3942, 93.1355, 108.5654, 110.0303, 129.8467],
        [31.8357, 43.7879, 84.8382, 98.7064, 95.1600, 114.4203],
    ),
    row(
        "VI",
        0.85,
        0.0,
        0.0,
        PI,
        [41.6071, 58.0864, 112.5567, 128.4408, 132.8896, 151.5208],
        [34.8418, 51.7550, 95.0654, 111.1527, 113.2618, 128.4896],
        [32.3661, 46.0683, 88.1770, 97.4737, 104.1190, 115.6255],
    ),
    row(
        "VII",
        0.85,
        0.0,
        PI / 12.0,
        0.0,
        [40.5888, 52.7093, 105.8559, 124.5424, 138.7063, 158.1596],
        [34.8171, 45.8676, 90.7503, 107.7790, 119.9393, 135.6851],
        [30.9002, 41.3979, 81.7419, 93.8178, 105.2365, 116.5478],
    ),
    row(
        "VIII",
        0.85,
        PI / 12.0,
        0.0,
        0.0,
        [41.1648, 51.9080, 105.5830, 124.5799, 135.0210, 152.9583],
        [35.1259, 44.2516, 93.4832, 107.4254, 115.0919, 130.8864],
        [31.5693, 40.9191, 81.3306, 94.2945, 105.6809, 118.6038],
    ),
];

/// Indices of the calibration poses (I, III, V, VII) in [`TABLE2`].
pub const CALIBRATION_POSES: [usize; 4] = [0, 2, 4, 6];
/// Indices of the held-out poses (II, IV, VI, VIII).
pub const HELD_OUT_POSES: [usize; 4] = [1, 3, 5, 7];

/// Our frequencies at the Table 2 poses beside the paper's, with summary metrics.
#[derive(Debug, Clone, PartialEq)]
pub struct Table2Comparison {
    /// Our first six frequencies per pose (Hz), `None` where the evaluation failed.
    pub ours: Vec<Result<[f64; 6], String>>,
    /// Per pose, our modes below the highest paired one that were paired with no column
    /// (frequency in Hz, family), empty when paired by order.
    pub unmatched: Vec<Vec<(f64, String)>>,
    /// Mean absolute relative error against the analytical column, poses I, III, V, VII.
    pub mean_err_calibration: f64,
    /// Mean absolute relative error against the analytical column, poses II, IV, VI, VIII.
    pub mean_err_held_out: f64,
    /// Largest absolute relative error of one mode on the held-out poses.
    pub max_err_held_out: f64,
    /// Largest absolute relative error of one mode over all eight poses.
    pub max_err_all: f64,
    /// Ratio f(V)/f(I) for modes 1..6 (the paper's: 1.00, 1.32, 1.32, 1.36, 1.36, 1.06).
    pub ratio_v_over_i: [f64; 6],
    /// Spread of mode 1 over the eight poses, (max - min) / mean (the paper's: 4 %).
    pub mode1_spread: f64,
}

/// Relative error (ours - reference) / reference.
pub fn rel_err(ours: f64, reference: f64) -> f64 {
    (ours - reference) / reference
}

/// How our modes are paired with the paper's six Table 2 columns.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Matching {
    /// Our lowest six frequencies in ascending order against the columns in their order.
    Order,
    /// By mode family (Section 4.2): columns 1-2 against our two lowest lateral modes, 3-4
    /// against the two lowest torsion modes, 5-6 against the two lowest vertical modes
    /// ([`super::diagnostics::classify_mode`]). The paper's columns are evidently ordered by
    /// mode, not by frequency: column 4 exceeds column 5 at poses I, II, V (94.6 > 92.7 Hz).
    /// The default: the embedded mechanism file is calibrated with it.
    #[default]
    Family,
}

impl Matching {
    /// Parse `order` or `family`.
    pub fn from_name(s: &str) -> Option<Self> {
        match s {
            "order" => Some(Matching::Order),
            "family" => Some(Matching::Family),
            _ => None,
        }
    }

    /// `order` or `family`.
    pub fn name(self) -> &'static str {
        match self {
            Matching::Order => "order",
            Matching::Family => "family",
        }
    }
}

/// Modes within this (relative) of a cluster's lowest frequency are classified as one cluster
/// ([`super::diagnostics::classify_modes`]).
pub const CLUSTER_TOL: f64 = 0.02;

/// How many modes are searched for the two of each family in [`Matching::Family`] (twice as
/// many in [`family_frequencies_widening`]).
pub const FAMILY_SEARCH_MODES: usize = 16;

/// Our frequencies paired with the paper's six columns at one pose.
pub fn matched_frequencies(mech: &super::Mechanism, pose: Pose, matching: Matching) -> Result<[f64; 6], String> {
    matched_with_unmatched(mech, pose, matching).map(|(f, _)| f)
}

/// [`matched_frequencies`] and, for [`Matching::Family`], our modes below the highest matched
/// one that no column was paired with (frequency, family name): e.g. the out-part's spin
/// mode of the faithful treatment, or a third lateral mode below the second vertical one.
pub fn matched_with_unmatched(
    mech: &super::Mechanism,
    pose: Pose,
    matching: Matching,
) -> Result<([f64; 6], Vec<(f64, String)>), String> {
    match matching {
        Matching::Order => super::evaluate(mech, &[], pose, 6).map_err(|e| e.to_string()).and_then(|ev| {
            if ev.frequencies_hz.len() < 6 {
                Err("fewer than 6 modes".to_string())
            } else {
                Ok((std::array::from_fn(|i| ev.frequencies_hz[i]), Vec::new()))
            }
        }),
        Matching::Family => {
            let built = super::build(mech, pose).map_err(|e| e.to_string())?;
            pair_by_family(&built, FAMILY_SEARCH_MODES)?
        }
    }
}

/// [`matched_frequencies`] by family, searching the lowest [`FAMILY_SEARCH_MODES`] modes and,
/// when a family has fewer than two among them, twice as many (tilted corners of the
/// workspace can push the second vertical mode higher). Used by the family maps; the
/// calibration and `paquad table2` search the lowest [`FAMILY_SEARCH_MODES`] only (the shipped
/// files were calibrated so, and a wider search would change which trial points of the
/// calibration count as failed, and so its path). Where the narrow search succeeds, both give
/// the same numbers.
pub fn family_frequencies_widening(mech: &super::Mechanism, pose: Pose) -> Result<[f64; 6], String> {
    let built = super::build(mech, pose).map_err(|e| e.to_string())?;
    let mut last = String::new();
    for n in [FAMILY_SEARCH_MODES, 2 * FAMILY_SEARCH_MODES] {
        match pair_by_family(&built, n)? {
            Ok((f, _)) => return Ok(f),
            Err(why) => last = why,
        }
    }
    Err(last)
}

/// The family pairing among the lowest `n` modes of a built mechanism: outer `Err` for a
/// failed solve, inner `Err` when a family has fewer than two modes among them.
#[allow(clippy::type_complexity)]
fn pair_by_family(
    built: &super::BuiltMechanism,
    n: usize,
) -> Result<Result<([f64; 6], Vec<(f64, String)>), String>, String> {
    use super::diagnostics::ModeFamily;
    let res = crate::modal::solve(
        &built.model,
        &crate::modal::ModalOptions {
            n_modes: n,
            want_shapes: true,
            method: crate::modal::Method::ShiftInvert,
            max_rigid_modes: n,
        },
    )
    .map_err(|e| e.to_string())?;
    if res.frequencies_hz.iter().any(|f| *f < super::assembly::ZERO_MODE_HZ) {
        return Err("the model has a zero-frequency (mechanism) mode".into());
    }
    let shapes = res.shapes.unwrap_or_default();
    let families = super::diagnostics::classify_modes(built, &res.frequencies_hz, &shapes, CLUSTER_TOL)
        .map_err(|e| e.to_string())?;
    let mut found: [Vec<f64>; 3] = [Vec::new(), Vec::new(), Vec::new()];
    let mut skipped = Vec::new();
    for (f, (fam, _)) in res.frequencies_hz.iter().zip(&families) {
        let fam = *fam;
        let slot = match fam {
            ModeFamily::Lateral => Some(0),
            ModeFamily::Torsion => Some(1),
            ModeFamily::Vertical => Some(2),
            _ => None,
        };
        match slot {
            Some(i) if found[i].len() < 2 => found[i].push(*f),
            _ => skipped.push((*f, fam)),
        }
        if found.iter().all(|v| v.len() == 2) {
            break;
        }
    }
    let names = ["lateral", "torsion", "vertical"];
    for (i, v) in found.iter().enumerate() {
        if v.len() < 2 {
            return Ok(Err(format!("fewer than 2 {} modes among the lowest {n}", names[i])));
        }
    }
    let unmatched = skipped.into_iter().map(|(f, fam)| (f, fam.name().to_string())).collect();
    Ok(Ok(([found[0][0], found[0][1], found[1][0], found[1][1], found[2][0], found[2][1]], unmatched)))
}

/// Evaluate a mechanism at the eight Table 2 poses and compare with the analytical column,
/// modes paired by order.
pub fn compare(mech: &super::Mechanism) -> Table2Comparison {
    compare_with(mech, Matching::Order)
}

/// [`compare`] with the pairing of modes selectable.
pub fn compare_with(mech: &super::Mechanism, matching: Matching) -> Table2Comparison {
    let both: Vec<Result<([f64; 6], Vec<(f64, String)>), String>> =
        TABLE2.iter().map(|r| matched_with_unmatched(mech, r.pose, matching)).collect();
    let unmatched = both.iter().map(|r| r.as_ref().map(|x| x.1.clone()).unwrap_or_default()).collect();
    let ours: Vec<Result<[f64; 6], String>> = both.into_iter().map(|r| r.map(|x| x.0)).collect();
    let errs = |idx: &[usize]| -> (f64, f64) {
        let mut s = 0.0;
        let mut n = 0usize;
        let mut mx: f64 = 0.0;
        for &p in idx {
            match &ours[p] {
                Ok(f) => {
                    for m in 0..6 {
                        let e = rel_err(f[m], TABLE2[p].analytical[m]).abs();
                        s += e;
                        n += 1;
                        mx = mx.max(e);
                    }
                }
                Err(_) => return (f64::INFINITY, f64::INFINITY),
            }
        }
        (s / n as f64, mx)
    };
    let (mc, _) = errs(&CALIBRATION_POSES);
    let (mh, xh) = errs(&HELD_OUT_POSES);
    let (_, xa) = errs(&[0, 1, 2, 3, 4, 5, 6, 7]);
    let ratio_v_over_i = match (&ours[4], &ours[0]) {
        (Ok(v), Ok(i)) => std::array::from_fn(|m| v[m] / i[m]),
        _ => [f64::NAN; 6],
    };
    let m1: Vec<f64> = ours.iter().filter_map(|r| r.as_ref().ok().map(|f| f[0])).collect();
    let mode1_spread = if m1.len() == 8 {
        let mx = m1.iter().cloned().fold(f64::MIN, f64::max);
        let mn = m1.iter().cloned().fold(f64::MAX, f64::min);
        (mx - mn) / (m1.iter().sum::<f64>() / 8.0)
    } else {
        f64::NAN
    };
    Table2Comparison {
        ours,
        unmatched,
        mean_err_calibration: mc,
        mean_err_held_out: mh,
        max_err_held_out: xh,
        max_err_all: xa,
        ratio_v_over_i,
        mode1_spread,
    }
}

/// Elasticities d ln f_m / d ln x_j of the first six frequencies to each Table 3 parameter
/// at a pose, by central differences of +-1 % (row j in Table 3 order, column m = mode).
/// Frequencies are matched by order, so an elasticity near a mode crossing mixes two modes.
/// A parameter whose perturbed design is invalid or fails gets NaN.
pub fn elasticities(mech: &super::Mechanism, pose: Pose) -> [[f64; 6]; 20] {
    let mut out = [[f64::NAN; 6]; 20];
    for (j, p) in super::params::TABLE3.iter().enumerate() {
        let x = mech.design.to_array()[j];
        let h = 0.01;
        let (Ok(up), Ok(dn)) = (
            super::evaluate(mech, &[(p.name, x * (1.0 + h))], pose, 6),
            super::evaluate(mech, &[(p.name, x * (1.0 - h))], pose, 6),
        ) else {
            continue;
        };
        let (up, dn) = (up.frequencies_hz, dn.frequencies_hz);
        for m in 0..6 {
            out[j][m] = (up[m].ln() - dn[m].ln()) / ((1.0 + h).ln() - (1.0 - h).ln());
        }
    }
    out
}
