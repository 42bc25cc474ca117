//! Calibration of the constants the paper does not give, by least squares on the paper's
//! ANALYTICAL frequencies of Table 2 at the calibration poses I, III, V, VII only.
//!
//! Objective: the mean of `ln(f_ours / f_paper)^2` over the 6 modes of the 4 poses (relative
//! errors, symmetric in over/under-estimation). Parameters are searched in log space within
//! stated bounds by a bounded Nelder-Mead simplex (hand-written, ~60 lines: the problem has
//! 5-8 parameters, a non-smooth objective where modes cross, and costs ~10 ms per objective
//! value, so a derivative-free simplex with restarts is adequate and avoids finite-difference
//! Jacobians of crossing eigenvalues; no well-kept Rust crate in the dependency set provides one).

use super::file::{HJointMode, Mechanism};
use super::paper::{matched_frequencies, Matching, CALIBRATION_POSES, TABLE2};

/// One calibrated constant: its mechanism-file key and bounds.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CalParam {
    /// `section.key` in the mechanism file.
    pub key: &'static str,
    /// Lower bound (SI unit of the key).
    pub lo: f64,
    /// Upper bound.
    pub hi: f64,
    /// Why the bounds are physically plausible.
    pub why: &'static str,
}

/// The calibrated constants and their bounds for an H-joint treatment.
pub fn default_params(mode: HJointMode) -> Vec<CalParam> {
    let mut v = vec![
        CalParam { key: "stiffness.s_joint", lo: 1e7, hi: 5e9, why: "spherical bearings of 50-100 mm balls: 1e7-5e9 N/m" },
        CalParam { key: "stiffness.guide_lateral", lo: 1e7, hi: 5e9, why: "a pair of profile-rail blocks: 1e8-2e9 N/m each; wide margin" },
        CalParam { key: "stiffness.guide_rotation", lo: 1e3, hi: 1e8, why: "block tilt stiffness: from none to a double-block carriage" },
        CalParam { key: "stiffness.column_width", lo: 0.05, hi: 0.5, why: "solid-equivalent side of the rail column, tangential" },
        CalParam { key: "stiffness.column_depth", lo: 0.05, hi: 0.5, why: "solid-equivalent side of the rail column, radial" },
        CalParam { key: "geometry.base_radius", lo: 0.27, hi: 0.33, why: "within b -+ 0.5 l_b for every design within +-10 % of Table 3 (bars within 30 deg of vertical at pose I, far from the reach singularity), and the whole +-40 deg (alpha, beta) grid reachable at z = 1 and 0.85 m with d0 in its bounds" },
        CalParam { key: "geometry.p_h", lo: 0.004, hi: 0.04, why: "ball screw leads 4-40 mm" },
        CalParam { key: "geometry.d0", lo: 0.47, hi: 0.5125, why: "O' above in-part 2: sets the actuator travels; with a in its bounds the +-40 deg (alpha, beta) grids at z = 1 m (q <= 0.818) and z = 0.85 m (q >= 0) stay within the stroke" },
    ];
    match mode {
        HJointMode::Faithful => v.push(CalParam { key: "geometry.p_hc", lo: 0.02, hi: 0.15, why: "central screw lead 20-150 mm (gamma = pi moves in-part 1 by p_hc/2; the screw length l_hj must keep reaching it)" }),
        HJointMode::Stiffened => v.push(CalParam { key: "stiffness.h_joint_rotation", lo: 1e3, hi: 1e9, why: "a brake or preloaded nut on the central screw" }),
        _ => {}
    }
    v
}

/// Heights z of O' (m) at which the calibration keeps the whole (alpha, beta) grid reachable
/// (gamma = 0): the two heights of Table 2 and of the paper's workspace maps (Fig. 6).
pub const WORKSPACE_GRIDS: [f64; 2] = [1.0, 0.85];
/// Half-range of alpha and beta of the workspace grid, degrees (the paper's Fig. 6: +-40 deg).
pub const WORKSPACE_LIMIT_DEG: i32 = 40;
/// Step of the workspace grid, degrees (as `paquad map`'s default).
pub const WORKSPACE_STEP_DEG: i32 = 5;

/// Relative half-width of the design box on the kinematic lengths l_b, l_ip1, l_ip2 that the
/// calibration keeps feasible (the paper's Section 5 study varies every parameter by +-10 %).
pub const DESIGN_BOX: f64 = 0.1;

/// Every corner of +-[`DESIGN_BOX`] on l_b, l_ip1, l_ip2 around `m`'s design reaches all eight
/// Table 2 poses, with every bar within 30 deg of vertical at pose I (far from the reach
/// singularity of eq. (6)). Kinematics only.
pub fn design_box_reaches_table2(m: &Mechanism) -> bool {
    (0..8).all(|s| {
        let f = |bit: usize| if s >> bit & 1 == 1 { 1.0 + DESIGN_BOX } else { 1.0 - DESIGN_BOX };
        let mut c = m.clone();
        c.design.l_b *= f(0);
        c.design.l_ip1 *= f(1);
        c.design.l_ip2 *= f(2);
        let k = c.kinematics();
        let bars_ok = match k.solve(TABLE2[0].pose) {
            Ok(sol) => sol.s3.iter().all(|s3| s3.z >= 30f64.to_radians().cos() - 1e-12),
            Err(_) => false,
        };
        bars_ok && TABLE2.iter().all(|r| k.solve(r.pose).is_ok())
    })
}

/// Number of points of the square (alpha, beta) grid -limit..=limit by step (degrees).
pub fn workspace_points(limit_deg: i32, step_deg: i32) -> usize {
    let n = (2 * limit_deg / step_deg + 1) as usize;
    n * n
}

/// Inverse kinematics (eqs. (1)-(6)) over the (alpha, beta) grid -limit..=limit by step
/// (degrees) at height `z` (m), gamma = 0: (points reached within reach and stroke, largest
/// horizontal distance of an S joint from its limb's vertical line over the reached points, m).
pub fn workspace_reached(
    k: &crate::kinematics::KinematicParams,
    z: f64,
    limit_deg: i32,
    step_deg: i32,
) -> (usize, f64) {
    let mut n = 0;
    let mut off: f64 = 0.0;
    for ia in (-limit_deg..=limit_deg).step_by(step_deg as usize) {
        for ib in (-limit_deg..=limit_deg).step_by(step_deg as usize) {
            let pose = crate::kinematics::Pose::new(z, (ia as f64).to_radians(), (ib as f64).to_radians(), 0.0);
            if let Ok(s) = k.solve(pose) {
                n += 1;
                for j in 0..4 {
                    let d = s.d[j] - s.a_pts[j];
                    off = off.max(d.x.hypot(d.y));
                }
            }
        }
    }
    (n, off)
}

/// The calibration keys: each `section.key` with its canonical (static) name and the value it
/// addresses (`stiffness.s_joint`: the first axis; [`set`] sets all three).
fn slot<'a>(m: &'a mut Mechanism, key: &str) -> Option<(&'static str, &'a mut f64)> {
    Some(match key {
        "stiffness.s_joint" => ("stiffness.s_joint", &mut m.stiffness.s_joint[0]),
        "stiffness.guide_lateral" => ("stiffness.guide_lateral", &mut m.stiffness.guide_lateral),
        "stiffness.guide_rotation" => ("stiffness.guide_rotation", &mut m.stiffness.guide_rotation),
        "stiffness.column_width" => ("stiffness.column_width", &mut m.stiffness.column_width),
        "stiffness.column_depth" => ("stiffness.column_depth", &mut m.stiffness.column_depth),
        "stiffness.h_joint_rotation" => ("stiffness.h_joint_rotation", &mut m.stiffness.h_joint_rotation),
        "geometry.base_radius" => ("geometry.base_radius", &mut m.geometry.base_radius),
        "geometry.p_h" => ("geometry.p_h", &mut m.geometry.p_h),
        "geometry.p_hc" => ("geometry.p_hc", &mut m.geometry.p_hc),
        "geometry.d0" => ("geometry.d0", &mut m.geometry.d0),
        "geometry.column_height" => ("geometry.column_height", &mut m.geometry.column_height),
        "geometry.out_part_height" => ("geometry.out_part_height", &mut m.geometry.out_part_height),
        "geometry.e0" => ("geometry.e0", &mut m.geometry.e0),
        _ => return None,
    })
}

/// The canonical name of a calibration key, `None` if `key` is not one.
pub fn key_name(key: &str) -> Option<&'static str> {
    slot(&mut Mechanism::default(), key).map(|(k, _)| k)
}

/// Value of a calibration key.
pub fn get(m: &Mechanism, key: &str) -> Option<f64> {
    slot(&mut m.clone(), key).map(|(_, v)| *v)
}

/// Set a calibration key (`stiffness.s_joint` sets all three axes).
pub fn set(m: &mut Mechanism, key: &str, v: f64) -> bool {
    if key == "stiffness.s_joint" {
        m.stiffness.s_joint = [v; 3];
        return true;
    }
    match slot(m, key) {
        Some((_, x)) => {
            *x = v;
            true
        }
        None => false,
    }
}

/// Mean squared log-ratio of our first six frequencies to the analytical column of Table 2
/// over `poses` (indices into [`TABLE2`]); an unreachable pose or a failed solve costs 10.
pub fn objective(m: &Mechanism, poses: &[usize]) -> f64 {
    objective_with(m, poses, Matching::Order)
}

/// [`objective`] with the pairing of our modes with the paper's columns selectable.
pub fn objective_with(m: &Mechanism, poses: &[usize], matching: Matching) -> f64 {
    let mut s = 0.0;
    for &p in poses {
        match matched_frequencies(m, TABLE2[p].pose, matching) {
            Ok(f) => {
                for k in 0..6 {
                    let r = (f[k] / TABLE2[p].analytical[k]).ln();
                    s += r * r;
                }
            }
            _ => s += 10.0 * 6.0,
        }
    }
    s / (6 * poses.len()) as f64
}

/// Issue 11's targets as terms of the calibration objective, all measured on the calibration
/// poses I and V only (the held-out poses stay held out): the split of the two lateral
/// columns at pose I, f2 / f1 within [`SPLIT_RANGE`], and the rise of columns 2-5 from pose I
/// to pose V (z = 1.0 -> 0.85 m) within [`RISE_RANGE`]; each a squared log-distance outside
/// its range (zero inside), times `weight`. `weight = 0` is the plain Table 2 fit.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct TargetTerms {
    /// Weight of the split and rise terms against the mean squared log-error of Table 2.
    pub weight: f64,
}

/// Issue 11, target 1: f2 / f1 at pose I (paper 44.17 / 41.93 = 1.053).
pub const SPLIT_RANGE: (f64, f64) = (1.03, 1.08);
/// Issue 11, target 4: f(V) / f(I) of columns 2-5 (paper 1.32-1.36).
pub const RISE_RANGE: (f64, f64) = (1.2, 1.5);

fn outside(x: f64, range: (f64, f64)) -> f64 {
    if x < range.0 {
        (x / range.0).ln().powi(2)
    } else if x > range.1 {
        (x / range.1).ln().powi(2)
    } else {
        0.0
    }
}

/// The target terms of [`TargetTerms`] from the paired frequencies at pose I and pose V.
pub fn target_penalty(f_i: &[f64; 6], f_v: &[f64; 6]) -> f64 {
    let mut s = outside(f_i[1] / f_i[0], SPLIT_RANGE);
    for k in 1..5 {
        s += outside(f_v[k] / f_i[k], RISE_RANGE);
    }
    s
}

/// [`objective_with`] plus the [`TargetTerms`] (pose I and V frequencies taken from the same
/// solves; poses I and V must be among `poses` for the terms to count).
pub fn objective_with_targets(m: &Mechanism, poses: &[usize], matching: Matching, targets: TargetTerms) -> f64 {
    let mut s = 0.0;
    let mut at: [Option<[f64; 6]>; 8] = [None; 8];
    for &p in poses {
        match matched_frequencies(m, TABLE2[p].pose, matching) {
            Ok(f) => {
                for k in 0..6 {
                    let r = (f[k] / TABLE2[p].analytical[k]).ln();
                    s += r * r;
                }
                at[p] = Some(f);
            }
            _ => s += 10.0 * 6.0,
        }
    }
    let mut s = s / (6 * poses.len()) as f64;
    if targets.weight > 0.0 {
        if let (Some(fi), Some(fv)) = (at[0], at[4]) {
            s += targets.weight * target_penalty(&fi, &fv);
        }
    }
    s
}

/// Bounded Nelder-Mead minimisation of `f` over the box [lo, hi] (points are projected onto
/// the box). Standard coefficients (1, 2, 0.5, 0.5); returns (x, f(x), evaluations).
pub fn nelder_mead(
    f: &mut dyn FnMut(&[f64]) -> f64,
    x0: &[f64],
    lo: &[f64],
    hi: &[f64],
    step: f64,
    max_evals: usize,
) -> (Vec<f64>, f64, usize) {
    let n = x0.len();
    let clamp = |x: &mut Vec<f64>| {
        for i in 0..n {
            x[i] = x[i].clamp(lo[i], hi[i]);
        }
    };
    let mut simplex: Vec<(Vec<f64>, f64)> = Vec::with_capacity(n + 1);
    let mut evals = 0;
    let mut eval = |x: &Vec<f64>, evals: &mut usize| {
        *evals += 1;
        f(x)
    };
    let mut p0 = x0.to_vec();
    clamp(&mut p0);
    let f0 = eval(&p0, &mut evals);
    simplex.push((p0.clone(), f0));
    for i in 0..n {
        let mut p = p0.clone();
        let span = (hi[i] - lo[i]) * step;
        p[i] = if p[i] + span <= hi[i] { p[i] + span } else { p[i] - span };
        clamp(&mut p);
        let fp = eval(&p, &mut evals);
        simplex.push((p, fp));
    }
    while evals < max_evals {
        simplex.sort_by(|a, b| a.1.total_cmp(&b.1));
        let spread = simplex[n].1 - simplex[0].1;
        if spread.abs() < 1e-10 * (1.0 + simplex[0].1.abs()) {
            break;
        }
        let mut c = vec![0.0; n];
        for (p, _) in &simplex[..n] {
            for i in 0..n {
                c[i] += p[i] / n as f64;
            }
        }
        let worst = simplex[n].clone();
        let along = |t: f64| -> Vec<f64> { (0..n).map(|i| c[i] + t * (worst.0[i] - c[i])).collect() };
        let mut xr = along(-1.0);
        clamp(&mut xr);
        let fr = eval(&xr, &mut evals);
        if fr < simplex[0].1 {
            let mut xe = along(-2.0);
            clamp(&mut xe);
            let fe = eval(&xe, &mut evals);
            simplex[n] = if fe < fr { (xe, fe) } else { (xr, fr) };
        } else if fr < simplex[n - 1].1 {
            simplex[n] = (xr, fr);
        } else {
            let t = if fr < worst.1 { -0.5 } else { 0.5 };
            let mut xc = along(t);
            clamp(&mut xc);
            let fc = eval(&xc, &mut evals);
            if fc < worst.1.min(fr) {
                simplex[n] = (xc, fc);
            } else {
                let best = simplex[0].0.clone();
                for j in 1..=n {
                    let mut p: Vec<f64> = (0..n).map(|i| best[i] + 0.5 * (simplex[j].0[i] - best[i])).collect();
                    clamp(&mut p);
                    let fp = eval(&p, &mut evals);
                    simplex[j] = (p, fp);
                }
            }
        }
    }
    simplex.sort_by(|a, b| a.1.total_cmp(&b.1));
    (simplex[0].0.clone(), simplex[0].1, evals)
}

/// Result of [`calibrate`].
#[derive(Debug, Clone, PartialEq)]
pub struct Calibration {
    /// The calibrated mechanism.
    pub mechanism: Mechanism,
    /// (key, start value, calibrated value, lo, hi).
    pub values: Vec<(&'static str, f64, f64, f64, f64)>,
    /// Objective at the start and at the end.
    pub objective_start: f64,
    /// Objective at the end.
    pub objective_end: f64,
    /// Objective evaluations used.
    pub evaluations: usize,
}

/// Fit `params` of `base` (log-space, bounded Nelder-Mead with `restarts` restarts from the
/// best point) to the analytical frequencies at poses I, III, V, VII, keeping all eight Table 2
/// poses and the [`WORKSPACE_GRIDS`] reachable, also for the designs of
/// [`design_box_reaches_table2`].
pub fn calibrate(base: &Mechanism, params: &[CalParam], max_evals: usize, restarts: usize) -> Calibration {
    calibrate_with(base, params, max_evals, restarts, Matching::Order)
}

/// [`calibrate`] with the pairing of modes ([`Matching`]) selectable.
pub fn calibrate_with(
    base: &Mechanism,
    params: &[CalParam],
    max_evals: usize,
    restarts: usize,
    matching: Matching,
) -> Calibration {
    calibrate_targets(base, params, max_evals, restarts, matching, TargetTerms::default())
}

/// [`calibrate_with`] with the [`TargetTerms`] of issue 11 in the objective.
pub fn calibrate_targets(
    base: &Mechanism,
    params: &[CalParam],
    max_evals: usize,
    restarts: usize,
    matching: Matching,
    targets: TargetTerms,
) -> Calibration {
    let lo: Vec<f64> = params.iter().map(|p| p.lo.ln()).collect();
    let hi: Vec<f64> = params.iter().map(|p| p.hi.ln()).collect();
    let x0: Vec<f64> = params.iter().map(|p| get(base, p.key).unwrap_or(p.lo).clamp(p.lo, p.hi).ln()).collect();
    let apply = |x: &[f64]| {
        let mut m = base.clone();
        for (p, v) in params.iter().zip(x) {
            set(&mut m, p.key, v.exp());
        }
        m
    };
    let mut f = |x: &[f64]| {
        let m = apply(x);
        if m.validate("calibration").is_err() {
            return 1e3;
        }
        // Every Table 2 pose must stay reachable (kinematics only: the held-out poses'
        // frequencies are not used), and so must the workspace grids of `WORKSPACE_GRIDS`.
        let k = m.kinematics();
        if TABLE2.iter().any(|r| k.solve(r.pose).is_err()) {
            return 1e2;
        }
        if !design_box_reaches_table2(&m) {
            return 1e2;
        }
        if WORKSPACE_GRIDS.iter().any(|&z| {
            workspace_reached(&k, z, WORKSPACE_LIMIT_DEG, WORKSPACE_STEP_DEG).0
                < workspace_points(WORKSPACE_LIMIT_DEG, WORKSPACE_STEP_DEG)
        }) {
            return 1e2;
        }
        objective_with_targets(&m, &CALIBRATION_POSES, matching, targets)
    };
    let objective_start = f(&x0);
    let mut x = x0.clone();
    let mut fx = objective_start;
    let mut evals = 1;
    let mut step = 0.25;
    for _ in 0..=restarts {
        let (xn, fnew, e) = nelder_mead(&mut f, &x, &lo, &hi, step, max_evals / (restarts + 1));
        evals += e;
        if fnew <= fx {
            x = xn;
            fx = fnew;
        }
        step *= 0.5;
    }
    let mechanism = apply(&x);
    let values =
        params.iter().zip(x0.iter().zip(&x)).map(|(p, (a, b))| (p.key, a.exp(), b.exp(), p.lo, p.hi)).collect();
    Calibration { mechanism, values, objective_start, objective_end: fx, evaluations: evals }
}

/// [`calibrate_with`] repeated `rounds` times, each round from the previous one's result with
/// the simplex step reset; the start values and objective are those of the first round.
pub fn calibrate_rounds(
    base: &Mechanism,
    params: &[CalParam],
    max_evals: usize,
    restarts: usize,
    rounds: usize,
    matching: Matching,
) -> Calibration {
    calibrate_rounds_targets(base, params, max_evals, restarts, rounds, matching, TargetTerms::default())
}

/// [`calibrate_rounds`] with the [`TargetTerms`] of issue 11 in the objective.
pub fn calibrate_rounds_targets(
    base: &Mechanism,
    params: &[CalParam],
    max_evals: usize,
    restarts: usize,
    rounds: usize,
    matching: Matching,
    targets: TargetTerms,
) -> Calibration {
    let mut cal = calibrate_targets(base, params, max_evals, restarts, matching, targets);
    for _ in 1..rounds {
        let next = calibrate_targets(&cal.mechanism, params, max_evals, restarts, matching, targets);
        cal = Calibration {
            values: cal.values.iter().zip(&next.values).map(|(a, b)| (a.0, a.1, b.2, a.3, a.4)).collect(),
            objective_start: cal.objective_start,
            evaluations: cal.evaluations + next.evaluations,
            objective_end: next.objective_end,
            mechanism: next.mechanism,
        };
    }
    cal
}

/// Rewrite a mechanism file's text with new values for `section.key` entries, keeping the
/// layout and comments and marking each rewritten line `# calibrated`.
pub fn rewrite_toml(text: &str, values: &[(&str, f64)]) -> String {
    let mut section = String::new();
    let mut out = String::with_capacity(text.len());
    for line in text.lines() {
        let trimmed = line.trim_start();
        if trimmed.starts_with('[') {
            section = trimmed.trim_start_matches('[').split(']').next().unwrap_or("").to_string();
        }
        let mut new_line = line.to_string();
        if let Some((k, rest)) = line.split_once('=') {
            let key = format!("{}.{}", section, k.trim());
            if let Some((_, v)) = values.iter().find(|(kk, _)| *kk == key) {
                let comment = rest.split_once('#').map(|(_, c)| c.trim().to_string()).unwrap_or_default();
                let comment = comment
                    .replace("# assumed", "")
                    .replace(" assumed", "")
                    .replace("  # calibrated", "")
                    .replace(" # calibrated", "");
                // Shortest round-trip representation: the written file reproduces the fit exactly.
                let val = if key == "stiffness.s_joint" {
                    format!("[{v:e}, {v:e}, {v:e}]")
                } else if v.abs() >= 1e3 {
                    format!("{v:e}")
                } else {
                    format!("{v}")
                };
                let comment = comment.trim_end_matches("# calibrated").trim().trim_end_matches('#').trim().to_string();
                new_line = format!("{} = {}  # {}  # calibrated", k.trim_end(), val, comment);
            }
        }
        out.push_str(&new_line);
        out.push('\n');
    }
    out
}
