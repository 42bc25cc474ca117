//! Sensitivity preview: the elasticities `e_kj = d ln f_k / d ln p_j` of the lowest natural
//! frequencies (eq. (35)) to each of the 20 Table 3 parameters at one pose, by central
//! differences in `ln p`:
//!
//! `e_kj ~ (ln f_k(p_j (1 + h)) - ln f_k(p_j (1 - h))) / (ln(1 + h) - ln(1 - h))`,
//!
//! with the relative step `h` (default [`DEFAULT_REL_STEP`] = 1e-3; error O(h^2) for a smooth
//! `f_k`). The one-sided (forward) estimate `(ln f_k(p_j (1 + h)) - ln f_k(p)) / ln(1 + h)` is kept
//! beside it as a check (error O(h)). Frequencies are taken in ascending order, so where two
//! modes nearly cross (f5 and f6 at pose I are 0.1 % apart) the elasticity of the sorted
//! frequency is that of whichever mode is lower, and the two estimates may differ more.
//!
//! The absolute derivative `d f_k / d p_j` (Hz/m) is also returned: the paper's Table 5 index
//! `kappa_j` (eq. (44)) is proportional to `d g / d mu_j` of the fitted f1 surface, an absolute
//! derivative, not an elasticity, so its ranking is compared with `|d f1 / d p_j|` as well.

use crate::mechanism::params::TABLE3;
use crate::mechanism::{evaluate, Mechanism, MechanismError, Pose};

/// Default relative step of the central differences.
pub const DEFAULT_REL_STEP: f64 = 1e-3;

/// The paper's Table 5 global index `epsilon_j` of f1 (eq. (46)), in Table 3 order.
pub const TABLE5_EPSILON_F1: [f64; 20] = [
    0.0017, 0.0004, 0.0004, 0.0005, 0.0058, 0.0029, 0.0105, 0.0013, 0.0052, 0.0318, 0.0483, 0.0008, 0.0013, 0.0076,
    0.0087, 0.0625, 1.0, 0.0752, 0.2474, 0.0005,
];

/// The elasticities at one pose.
#[derive(Debug, Clone, PartialEq)]
pub struct Elasticities {
    /// Pose.
    pub pose: Pose,
    /// Relative step h.
    pub rel_step: f64,
    /// Nominal parameter values (Table 3 order), m.
    pub nominal: [f64; 20],
    /// Nominal frequencies f1..fN, Hz.
    pub f0: Vec<f64>,
    /// Central elasticities, `[parameter][mode]`.
    pub central: Vec<Vec<f64>>,
    /// Forward (one-sided) elasticities, `[parameter][mode]`.
    pub forward: Vec<Vec<f64>>,
    /// Absolute derivatives d f_k / d p_j, Hz/m, `[parameter][mode]` (central).
    pub derivative: Vec<Vec<f64>>,
}

impl Elasticities {
    /// Parameter indices ranked by `|central elasticity|` of mode `k` (0-based), largest first.
    pub fn ranking(&self, k: usize) -> Vec<usize> {
        rank_by(&self.central.iter().map(|r| r[k]).collect::<Vec<_>>())
    }

    /// Parameter indices ranked by `|d f_k / d p_j|`, largest first.
    pub fn ranking_derivative(&self, k: usize) -> Vec<usize> {
        rank_by(&self.derivative.iter().map(|r| r[k]).collect::<Vec<_>>())
    }
}

/// Indices sorted by decreasing `|v|` (ties by index, so the order is deterministic).
pub fn rank_by(v: &[f64]) -> Vec<usize> {
    let mut idx: Vec<usize> = (0..v.len()).collect();
    idx.sort_by(|&a, &b| v[b].abs().total_cmp(&v[a].abs()).then(a.cmp(&b)));
    idx
}

fn freqs(mech: &Mechanism, j: usize, value: f64, pose: Pose, n_modes: usize) -> Result<Vec<f64>, MechanismError> {
    Ok(evaluate(mech, &[(TABLE3[j].name, value)], pose, n_modes)?.frequencies_hz)
}

/// Elasticities of f1..f`n_modes` to the 20 parameters of `mech` at `pose` (3 x 20 + 1
/// evaluations, sequential).
pub fn elasticities(
    mech: &Mechanism,
    pose: Pose,
    n_modes: usize,
    rel_step: f64,
) -> Result<Elasticities, MechanismError> {
    let nominal = mech.design.to_array();
    let f0 = evaluate(mech, &[], pose, n_modes)?.frequencies_hz;
    let h = rel_step;
    let (lp, lm) = ((1.0 + h).ln(), (1.0 - h).ln());
    let mut central = Vec::with_capacity(20);
    let mut forward = Vec::with_capacity(20);
    let mut derivative = Vec::with_capacity(20);
    for (j, &p) in nominal.iter().enumerate() {
        let fp = freqs(mech, j, p * (1.0 + h), pose, n_modes)?;
        let fm = freqs(mech, j, p * (1.0 - h), pose, n_modes)?;
        let n = f0.len().min(fp.len()).min(fm.len());
        central.push((0..n).map(|k| (fp[k].ln() - fm[k].ln()) / (lp - lm)).collect());
        forward.push((0..n).map(|k| (fp[k].ln() - f0[k].ln()) / lp).collect());
        derivative.push((0..n).map(|k| (fp[k] - fm[k]) / (2.0 * h * p)).collect());
    }
    Ok(Elasticities { pose, rel_step, nominal, f0, central, forward, derivative })
}

/// Share of each part group in the strain and kinetic energy of each mode: the physical
/// reading of the elasticities (a parameter of a part that stores much strain energy in mode k
/// stiffens it, one of a part that carries much kinetic energy lowers it).
#[derive(Debug, Clone, PartialEq)]
pub struct EnergyShares {
    /// Group names (part and joint kinds).
    pub groups: Vec<String>,
    /// Frequencies, Hz.
    pub frequencies_hz: Vec<f64>,
    /// Strain energy share `phi^T K_g phi / phi^T K phi`, `[group][mode]`.
    pub strain: Vec<Vec<f64>>,
    /// Kinetic energy share `phi^T M_g phi / phi^T M phi`, `[group][mode]`.
    pub kinetic: Vec<Vec<f64>>,
    /// `sum_g phi^T K_g phi / lambda - 1` and `sum_g phi^T M_g phi - 1` per mode (M-orthonormal
    /// shapes: both zero up to rounding; a check of the decomposition).
    pub closure: Vec<(f64, f64)>,
}

fn quad(t: &[(usize, usize, f64)], phi: &[f64]) -> f64 {
    t.iter().map(|&(i, j, v)| phi[i] * v * phi[j]).sum()
}

/// Strain and kinetic energy shares of the lowest `n_modes` modes of `mech` at `pose`, by part
/// group: each group's beams, springs and lumped masses assembled alone (the FE core's
/// [`crate::fe::assemble`]) and contracted with the expanded, M-orthonormal mode shapes.
pub fn energy_shares(mech: &Mechanism, pose: Pose, n_modes: usize) -> Result<EnergyShares, MechanismError> {
    use crate::fe::{assemble, FeError};
    use crate::modal::{self, Method, ModalOptions};
    let built = crate::mechanism::build(mech, pose)?;
    let model = &built.model;
    let res =
        modal::solve(model, &ModalOptions { n_modes, want_shapes: true, method: Method::Auto, max_rigid_modes: 0 })?;
    let shapes = res.shapes.clone().unwrap_or_default();
    let s_joint: Vec<[usize; 2]> = (0..4).map(|k| [built.bars[k].n[1], built.atp.d[k]]).collect();
    let mass_group = |node: usize| {
        if node == built.atp.r5 {
            "in-part 2 (lumped)".to_string()
        } else if node == built.atp.r6 {
            "in-part 1 (lumped)".to_string()
        } else if node == built.atp.r7[2] {
            "out-part (lumped)".to_string()
        } else {
            "other lumped masses".to_string()
        }
    };
    let spring_group = |nodes: [usize; 2]| {
        if s_joint.iter().any(|s| *s == nodes || *s == [nodes[1], nodes[0]]) {
            "S-joint springs".to_string()
        } else {
            "guides, bearings and other springs".to_string()
        }
    };
    let mut groups: Vec<String> = Vec::new();
    let mut add = |g: String| {
        if !groups.contains(&g) {
            groups.push(g);
        }
    };
    for b in &model.beams {
        add(format!("{} (beams)", model.sections[b.section].name));
    }
    for s in &model.springs {
        add(spring_group(s.nodes));
    }
    for m in &model.masses {
        add(mass_group(m.node));
    }
    let fe_err = |e: FeError| MechanismError::Modal(e.into());
    let mut strain = Vec::new();
    let mut kinetic = Vec::new();
    let mut sum_k = vec![0.0; shapes.len()];
    let mut sum_m = vec![0.0; shapes.len()];
    for g in &groups {
        let mut sub = model.clone();
        sub.beams.retain(|b| &format!("{} (beams)", model.sections[b.section].name) == g);
        sub.springs.retain(|s| &spring_group(s.nodes) == g);
        sub.masses.retain(|m| &mass_group(m.node) == g);
        sub.gravity = None;
        let asm = assemble(&sub).map_err(fe_err)?;
        let (mut gs, mut gk) = (Vec::new(), Vec::new());
        for (k, phi) in shapes.iter().enumerate() {
            let (ek, em) = (quad(&asm.k, phi), quad(&asm.m, phi));
            sum_k[k] += ek;
            sum_m[k] += em;
            gs.push(ek);
            gk.push(em);
        }
        strain.push(gs);
        kinetic.push(gk);
    }
    for g in 0..groups.len() {
        for k in 0..shapes.len() {
            strain[g][k] /= sum_k[k];
            kinetic[g][k] /= sum_m[k];
        }
    }
    let closure = (0..shapes.len()).map(|k| (sum_k[k] / res.eigenvalues[k] - 1.0, sum_m[k] - 1.0)).collect();
    Ok(EnergyShares { groups, frequencies_hz: res.frequencies_hz, strain, kinetic, closure })
}
