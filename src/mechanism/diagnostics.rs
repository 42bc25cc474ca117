//! Mode diagnostics: where a mode's strain energy sits (by part) and where its kinetic energy
//! sits (by lumped mass), to explain a frequency physically (e.g. which parts resist the
//! out-part rotation of [`super::HJointMode`]). Pure functions of a built model and a mode
//! shape; no I/O.

use super::assembly::BuiltMechanism;
use crate::fe::assemble::{beam_blocks, DofMap};
use crate::fe::{FeError, FrameModel};
use nalgebra::{Matrix3, Vector3};
use std::collections::BTreeMap;

/// Strain energy of one mode shape split by part.
#[derive(Debug, Clone, PartialEq)]
pub struct EnergyShares {
    /// Strain energy of the beams, summed by section name ("in-part 1", "central screw", ...), J
    /// per unit modal amplitude.
    pub beams: BTreeMap<String, f64>,
    /// Strain energy of each spring (S joints, guide blocks, H-joint spring), in the order of
    /// `model.springs`, J.
    pub springs: Vec<f64>,
    /// Total strain energy `phi^T K phi / 2` (beams plus springs), J. For an M-orthonormal
    /// shape it equals `omega^2 / 2`.
    pub total: f64,
}

fn to_global(model: &FrameModel, p: usize, u: &[f64]) -> [Vector3<f64>; 2] {
    let t = Vector3::new(u[0], u[1], u[2]);
    let r = Vector3::new(u[3], u[4], u[5]);
    match model.nodes[p].frame {
        // frame rows are the local axes in global coordinates: u_global = F^T u_local.
        Some(f) => {
            let fm = Matrix3::from_fn(|i, j| f[i][j]).transpose();
            [fm * t, fm * r]
        }
        None => [t, r],
    }
}

/// `u^T A u / 2`.
fn half_quad<const N: usize>(u: &nalgebra::SVector<f64, N>, a: &nalgebra::SMatrix<f64, N, N>) -> f64 {
    0.5 * u.dot(&(a * u))
}

/// `u^T A u / 2` of a beam's 12 node DoFs taken from a whole-model shape.
fn beam_energy(nodes: &[usize; 2], a: &nalgebra::SMatrix<f64, 12, 12>, shape: &[f64]) -> f64 {
    half_quad(&nalgebra::SVector::<f64, 12>::from_fn(|r, _| shape[6 * nodes[r / 6] + r % 6]), a)
}

/// A node's 6 DoFs of a shape in global axes.
fn global6(model: &FrameModel, p: usize, shape: &[f64]) -> nalgebra::SVector<f64, 6> {
    let g = to_global(model, p, &shape[6 * p..6 * p + 6]);
    nalgebra::SVector::<f64, 6>::from_fn(|k, _| g[k / 3][k % 3])
}

/// Strain energy of a shape (all node DoFs, node order, node DoF axes, as returned by
/// [`crate::modal::solve`]) by beam section and by spring.
pub fn strain_energy(model: &FrameModel, shape: &[f64]) -> Result<EnergyShares, FeError> {
    let map = DofMap::new(model)?;
    let mut beams = BTreeMap::new();
    let mut total = 0.0;
    for e in 0..model.beams.len() {
        let (nodes, ke, _, _) = beam_blocks(model, &map, e)?;
        let en = beam_energy(&nodes, &ke, shape);
        *beams.entry(model.sections[model.beams[e].section].name.clone()).or_insert(0.0) += en;
        total += en;
    }
    let mut springs = Vec::with_capacity(model.springs.len());
    for s in &model.springs {
        let pa = map.node_or(s.nodes[0], "spring")?;
        let pb = map.node_or(s.nodes[1], "spring")?;
        let d = global6(model, pb, shape) - global6(model, pa, shape);
        let en = half_quad(&d, &nalgebra::SMatrix::<f64, 6, 6>::from_fn(|r, c| s.k[r][c]));
        springs.push(en);
        total += en;
    }
    Ok(EnergyShares { beams, springs, total })
}

/// Kinetic energy of one mode shape split by part: beam sections (consistent mass) and lumped
/// masses, each labelled by its substructure ("limb 2 carriage", "ATP in-part 1", ...).
/// With an M-orthonormal shape the shares add up to 1/2 (unit modal mass).
pub fn kinetic_energy(built: &BuiltMechanism, shape: &[f64]) -> Result<BTreeMap<String, f64>, FeError> {
    let model = &built.model;
    let map = DofMap::new(model)?;
    let limb_of = limb_of_beams(built);
    let mut out = BTreeMap::new();
    for e in 0..model.beams.len() {
        let (nodes, _, me, _) = beam_blocks(model, &map, e)?;
        let en = beam_energy(&nodes, &me, shape);
        let sec = &model.sections[model.beams[e].section].name;
        let label = match limb_of[e] {
            Some(k) => format!("limb {} {sec}", k + 1),
            None => format!("ATP {sec}"),
        };
        *out.entry(label).or_insert(0.0) += en;
    }
    for nm in &model.masses {
        let p = map.node_or(nm.node, "nodal mass")?;
        let label = if nm.node == built.atp.r7[2] {
            "ATP out-part (R8)"
        } else if nm.node == built.atp.r5 {
            "ATP in-part 2 (R5)"
        } else if nm.node == built.atp.r6 {
            "ATP in-part 1 (R6)"
        } else {
            "other lumped mass"
        };
        let en = half_quad(&global6(model, p, shape), &crate::fe::assemble::lumped_mass_matrix(nm));
        *out.entry(label.to_string()).or_insert(0.0) += en;
    }
    Ok(out)
}

/// Strain energy of one mode shape split by part, labelled like [`kinetic_energy`]: beam
/// sections by substructure ("limb 2 ball screw", "ATP in-part 2", ...) and springs by the
/// joint they model ("limb 1 S joint", "limb 3 guide blocks", "ATP H-joint spring"). The
/// strain energy of a beam is `u_e^T k_e u_e / 2` with k_e of eqs. (8), (12), that of a
/// spring `d^T k d / 2` with d the relative motion of its nodes (the S joints of eqs.
/// (32)-(33)). With an M-orthonormal shape the parts add up to `omega^2 / 2` (J per unit
/// modal amplitude, omega in rad/s).
pub fn strain_energy_by_part(built: &BuiltMechanism, shape: &[f64]) -> Result<BTreeMap<String, f64>, FeError> {
    let model = &built.model;
    let map = DofMap::new(model)?;
    let limb_of = limb_of_beams(built);
    let mut out = BTreeMap::new();
    for e in 0..model.beams.len() {
        let (nodes, ke, _, _) = beam_blocks(model, &map, e)?;
        let en = beam_energy(&nodes, &ke, shape);
        let sec = &model.sections[model.beams[e].section].name;
        let label = match limb_of[e] {
            Some(k) => format!("limb {} {sec}", k + 1),
            None => format!("ATP {sec}"),
        };
        *out.entry(label).or_insert(0.0) += en;
    }
    for s in &model.springs {
        let pa = map.node_or(s.nodes[0], "spring")?;
        let pb = map.node_or(s.nodes[1], "spring")?;
        let d = global6(model, pb, shape) - global6(model, pa, shape);
        let en = half_quad(&d, &nalgebra::SMatrix::<f64, 6, 6>::from_fn(|r, c| s.k[r][c]));
        *out.entry(spring_label(built, s.nodes)).or_insert(0.0) += en;
    }
    Ok(out)
}

/// The joint a spring of a built mechanism models (see [`strain_energy_by_part`]).
fn spring_label(built: &BuiltMechanism, nodes: [usize; 2]) -> String {
    let has = |n: usize| nodes.contains(&n);
    for k in 0..4 {
        if has(built.bars[k].n[1]) && has(built.atp.d[k]) {
            return format!("limb {} S joint", k + 1);
        }
        let t = &built.translation[k].n;
        if has(t[3]) || has(t[5]) {
            return format!("limb {} guide blocks", k + 1);
        }
    }
    if has(built.atp.r5) || has(built.atp.r7[2]) {
        return "ATP H-joint spring".to_string();
    }
    "other spring".to_string()
}

/// Strain and kinetic energy shares of one mode by part, side by side: `(part, strain share,
/// kinetic share)` for every part holding at least `min_share` of either, sorted by decreasing
/// strain share. A part's strain share says how much a stiffer part raises the frequency, its
/// kinetic share how much a heavier part lowers it (Rayleigh: d ln f = (dK-share - dM-share)/2).
pub fn energy_by_part(
    built: &BuiltMechanism,
    shape: &[f64],
    min_share: f64,
) -> Result<Vec<(String, f64, f64)>, FeError> {
    let se = strain_energy_by_part(built, shape)?;
    let ke = kinetic_energy(built, shape)?;
    let st: f64 = se.values().sum();
    let kt: f64 = ke.values().sum();
    let st = if st > 0.0 { st } else { 1.0 };
    let kt = if kt > 0.0 { kt } else { 1.0 };
    let mut names: Vec<&String> = se.keys().chain(ke.keys()).collect();
    names.sort();
    names.dedup();
    let mut out: Vec<(String, f64, f64)> = names
        .into_iter()
        .map(|n| (n.clone(), se.get(n).copied().unwrap_or(0.0) / st, ke.get(n).copied().unwrap_or(0.0) / kt))
        .filter(|(_, s, k)| *s >= min_share || *k >= min_share)
        .collect();
    out.sort_by(|a, b| b.1.total_cmp(&a.1).then(b.2.total_cmp(&a.2)));
    Ok(out)
}

/// Limb (0..4) of each beam of a built mechanism, `None` for the ATP's beams. Beams split by
/// the mesh option inherit the limb of a neighbour sharing a node.
fn limb_of_beams(built: &BuiltMechanism) -> Vec<Option<usize>> {
    let model = &built.model;
    let mut node_limb: BTreeMap<usize, Option<usize>> = BTreeMap::new();
    for k in 0..4 {
        for &n in built.translation[k].n.iter().chain(built.bars[k].n.iter()) {
            node_limb.insert(n, Some(k));
        }
        node_limb.insert(built.atp.d[k], None);
        node_limb.insert(built.atp.hub[k], None);
    }
    for n in [built.atp.r5, built.atp.r6, built.atp.r7[0], built.atp.r7[1], built.atp.r7[2]] {
        node_limb.insert(n, None);
    }
    let mut out: Vec<Option<Option<usize>>> = vec![None; model.beams.len()];
    loop {
        let mut changed = false;
        for (e, b) in model.beams.iter().enumerate() {
            if out[e].is_some() {
                continue;
            }
            // an S-joint end D_i belongs to the ATP but the bar's own nodes decide first
            let found = b.nodes.iter().filter_map(|n| node_limb.get(n).copied()).find(|l| l.is_some());
            let found = found.or_else(|| b.nodes.iter().filter_map(|n| node_limb.get(n).copied()).next());
            if let Some(l) = found {
                out[e] = Some(l);
                for n in b.nodes {
                    node_limb.entry(n).or_insert(l);
                }
                changed = true;
            }
        }
        if !changed {
            break;
        }
    }
    out.into_iter().map(|l| l.flatten()).collect()
}

/// What a mode looks like, in the terms of the paper's Section 4.2 (which limbs move, along
/// which axis, and what the ATP does).
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct ModeDescription {
    /// Share of the kinetic energy in each limb (translation plus bar substructure), limbs 1..4.
    pub limb_share: [f64; 4],
    /// Share of the kinetic energy in the ATP (in-parts, out-part, central screw).
    pub atp_share: f64,
    /// Kinetic energy shares by part ("limb 2 carriage", "ATP out-part (R8)", ...), sorted
    /// by decreasing share, those above 1 %.
    pub parts: Vec<(String, f64)>,
    /// Strain energy shares by part and joint ("limb 1 S joint", "ATP in-part 2", ...), sorted
    /// by decreasing share, those above 1 % ([`strain_energy_by_part`]), beside `parts`.
    pub strain_parts: Vec<(String, f64)>,
    /// Motion of each slider's R-joint centre iN7 in the limb's (radial, tangential,
    /// vertical) axes, m per unit modal amplitude.
    pub slider_rtz: [[f64; 3]; 4],
    /// Rigid motion of in-part 2 (node R5) in global axes: translation x, y, z (m) and
    /// rotation about x, y, z (rad), per unit modal amplitude.
    pub atp_motion: [f64; 6],
    /// Rotation of the out-part relative to in-part 2 about the central screw axis w, rad.
    pub out_part_spin: f64,
    /// The mode's family (Section 4.2's terms) and the shares of the S-joint centres' motion
    /// in the lateral, torsion, vertical and other patterns ([`classify_mode`]).
    pub family: ModeFamily,
    /// Shares (lateral, torsion, vertical, other), summing to 1.
    pub family_shares: [f64; 4],
    /// The ATP is nearly at rest (less than [`LIMB_MODE_ATP_SHARE`] of the kinetic energy):
    /// a local mode of the limbs.
    pub limb_local: bool,
    /// A short description built from the numbers above, e.g. "limbs 1, 3 radial; ATP x".
    pub summary: String,
}

/// Describe a mode shape of a built mechanism (see [`ModeDescription`]).
pub fn describe_mode(built: &BuiltMechanism, shape: &[f64]) -> Result<ModeDescription, FeError> {
    let model = &built.model;
    let map = DofMap::new(model)?;
    let ke = kinetic_energy(built, shape)?;
    let total: f64 = ke.values().sum();
    let total = if total > 0.0 { total } else { 1.0 };
    let mut limb_share = [0.0; 4];
    let mut atp_share = 0.0;
    for (label, v) in &ke {
        if let Some(rest) = label.strip_prefix("limb ") {
            let k: usize = rest[..1].parse().unwrap_or(1);
            limb_share[k - 1] += v / total;
        } else {
            atp_share += v / total;
        }
    }
    let mut parts: Vec<(String, f64)> =
        ke.iter().map(|(k, v)| (k.clone(), v / total)).filter(|(_, s)| *s >= 0.01).collect();
    parts.sort_by(|a, b| b.1.total_cmp(&a.1));
    let se = strain_energy_by_part(built, shape)?;
    let se_total: f64 = se.values().sum();
    let se_total = if se_total > 0.0 { se_total } else { 1.0 };
    let mut strain_parts: Vec<(String, f64)> =
        se.iter().map(|(k, v)| (k.clone(), v / se_total)).filter(|(_, s)| *s >= 0.01).collect();
    strain_parts.sort_by(|a, b| b.1.total_cmp(&a.1));
    let mut slider_rtz = [[0.0; 3]; 4];
    for k in 0..4 {
        let p = map.node_or(built.translation[k].n[6], "slider")?;
        let g = to_global(model, p, &shape[6 * p..6 * p + 6])[0];
        let (r, t) = (crate::kinematics::radial(k), crate::kinematics::r_axis(k));
        slider_rtz[k] = [g.dot(&r), g.dot(&t), g.z];
    }
    let p5 = map.node_or(built.atp.r5, "R5")?;
    let g5 = to_global(model, p5, &shape[6 * p5..6 * p5 + 6]);
    let atp_motion = [g5[0].x, g5[0].y, g5[0].z, g5[1].x, g5[1].y, g5[1].z];
    let p8 = map.node_or(built.atp.r7[2], "R8")?;
    // node DoF 3 of R5 and R8 is the rotation about w (their frames are (w, u, v))
    let out_part_spin = shape[6 * p8 + 3] - shape[6 * p5 + 3];
    let summary = summarize(&limb_share, atp_share, &slider_rtz, &atp_motion, out_part_spin, built);
    let (family, family_shares) = classify_mode(built, shape)?;
    Ok(ModeDescription {
        limb_share,
        atp_share,
        parts,
        strain_parts,
        slider_rtz,
        atp_motion,
        out_part_spin,
        family,
        family_shares,
        limb_local: atp_share < LIMB_MODE_ATP_SHARE,
        summary,
    })
}

fn summarize(
    limb_share: &[f64; 4],
    atp_share: f64,
    slider: &[[f64; 3]; 4],
    atp: &[f64; 6],
    spin: f64,
    built: &BuiltMechanism,
) -> String {
    let axes = ["radial", "tangential", "vertical"];
    let mut limbs = Vec::new();
    let max_share = limb_share.iter().cloned().fold(0.0, f64::max);
    for k in 0..4 {
        if limb_share[k] >= 0.3 * max_share && limb_share[k] >= 0.05 {
            let s = slider[k];
            let i = (0..3).max_by(|&a, &b| s[a].abs().total_cmp(&s[b].abs())).unwrap_or(0);
            limbs.push(format!("{} {}", k + 1, axes[i]));
        }
    }
    // ATP: the larger of its translation (scaled by the in-part half length) and rotation
    let half = (built.ik.d[0] - built.ik.d[2]).norm() / 2.0;
    let names = ["x", "y", "z", "rot x", "rot y", "rot z"];
    let scaled: Vec<f64> = (0..6).map(|i| if i < 3 { atp[i].abs() } else { atp[i].abs() * half }).collect();
    let i = (0..6).max_by(|&a, &b| scaled[a].total_cmp(&scaled[b])).unwrap_or(0);
    let mut s = String::new();
    if !limbs.is_empty() {
        s += &format!("limbs {}", limbs.join(", "));
    }
    let spin_dominates = (spin.abs() * half) > scaled[i];
    if atp_share >= 0.1 {
        if !s.is_empty() {
            s += "; ";
        }
        if spin_dominates {
            s += "out-part turns about w";
        } else {
            s += &format!("ATP {}", names[i]);
        }
    }
    s += &format!(" (ATP {:.0} % of kinetic energy)", 100.0 * atp_share);
    s
}

/// The kind of a mode, in the terms of the paper's Section 4.2 ("the first two modes are the
/// motions of opposite PRS limbs along x and y, the third and fourth the torsion of opposite
/// limbs with the in-parts, the fifth and sixth along z").
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum ModeFamily {
    /// The S-joint centres D_i move along x or y, or rock about x or y (opposite limbs along
    /// x and y).
    Lateral,
    /// The D_i move tangentially: the in-parts turn about the vertical (torsion of opposite
    /// limbs with the in-parts).
    Torsion,
    /// The D_i move vertically: together, or in-part 1 against in-part 2 (along z).
    Vertical,
    /// The out-part turns about the central screw while the D_i hardly move.
    Spin,
    /// None of the above dominates (radial breathing or shear of the four D_i).
    Other,
}

/// A mode with less than this share of its kinetic energy in the ATP is flagged
/// [`ModeDescription::limb_local`]: the limbs vibrate with the ATP nearly at rest. Such modes
/// keep the family of their D_i motion: excluding them from the pairing with the paper's
/// columns leaves no second vertical mode below 200 Hz, whereas the paper's sixth column is
/// at 140-158 Hz (the paper's model has the same limbs, and Section 4.2 describes its modes
/// by the limbs' motion).
pub const LIMB_MODE_ATP_SHARE: f64 = 0.02;

impl ModeFamily {
    /// `lateral`, `torsion`, `vertical`, `spin` or `other` (as serialized).
    pub fn name(self) -> &'static str {
        match self {
            ModeFamily::Lateral => "lateral",
            ModeFamily::Torsion => "torsion",
            ModeFamily::Vertical => "vertical",
            ModeFamily::Spin => "spin",
            ModeFamily::Other => "other",
        }
    }
}

/// Shares of a mode's S-joint-centre motion in each [`ModeFamily`]'s patterns.
///
/// The displacements of the four in-part ends D_1..D_4 (12 numbers) are projected on
/// orthonormal patterns of a square of four points: lateral (all along x, all along y, rocking
/// about x, rocking about y), torsion (all four tangential, the two pairs counter-rotating),
/// vertical (all up, the pairs opposite); the rest (radial breathing, shears) is "other".
/// Returns the family and the four shares (lateral, torsion, vertical, other), summing to 1.
/// A mode whose out-part turns about w while the D_i hardly move is [`ModeFamily::Spin`].
pub fn classify_mode(built: &BuiltMechanism, shape: &[f64]) -> Result<(ModeFamily, [f64; 4]), FeError> {
    let f = DField::new(built, &DofMap::new(&built.model)?, shape)?;
    let basis = family_basis(&f.pos);
    let shares = family_shares(&f.d, &basis);
    Ok((f.special().unwrap_or_else(|| family_of(&shares)), shares))
}

/// [`classify_mode`] for a set of modes (frequencies ascending), robust to near-degenerate
/// modes: a cluster is a run of consecutive non-spin modes within `cluster_tol` (relative) of
/// its lowest frequency. Inside a cluster the solver's eigenvectors are an arbitrary basis of
/// the cluster's space (and small asymmetries mix the modes of a symmetric structure), so the
/// modes' S-joint motions are replaced by the cluster's combinations that separate the
/// families best (the generalized eigenvectors of the family-weighted projector over the
/// cluster's D_i motions), and each mode is given the one it overlaps most (within a cluster
/// a frequency is only loosely tied to a family: the pairing error this allows is at most
/// `cluster_tol`).
pub fn classify_modes(
    built: &BuiltMechanism,
    frequencies_hz: &[f64],
    shapes: &[Vec<f64>],
    cluster_tol: f64,
) -> Result<Vec<(ModeFamily, [f64; 4])>, FeError> {
    let map = DofMap::new(&built.model)?;
    let fields: Vec<DField> = shapes.iter().map(|s| DField::new(built, &map, s)).collect::<Result<_, _>>()?;
    let mut out: Vec<(ModeFamily, [f64; 4])> = Vec::with_capacity(fields.len());
    let mut i = 0;
    while i < fields.len() {
        let basis = family_basis(&fields[i].pos);
        if let Some(fam) = fields[i].special() {
            out.push((fam, family_shares(&fields[i].d, &basis)));
            i += 1;
            continue;
        }
        let mut j = i + 1;
        while j < fields.len()
            && fields[j].special().is_none()
            && (frequencies_hz[j] - frequencies_hz[i]).abs() <= cluster_tol * frequencies_hz[i].abs()
        {
            j += 1;
        }
        if j - i == 1 {
            let sh = family_shares(&fields[i].d, &basis);
            out.push((family_of(&sh), sh));
        } else {
            // give each original mode the purified motion it overlaps most (greedy, largest
            // |cosine| first), so that a mode keeps its family when the cluster was pure
            let pure = purify(&fields[i..j], &basis);
            let n = j - i;
            let cos = |a: &Pattern, b: &Pattern| pdot(a, b).abs() / (pdot(a, a) * pdot(b, b)).sqrt().max(1e-300);
            let mut pairs: Vec<(f64, usize, usize)> = (0..n)
                .flat_map(|m| (0..n).map(move |p| (m, p)))
                .map(|(m, p)| (cos(&fields[i + m].d, &pure[p]), m, p))
                .collect();
            pairs.sort_by(|a, b| b.0.total_cmp(&a.0));
            let mut given: Vec<Option<usize>> = vec![None; n];
            let mut used = vec![false; n];
            for (_, m, p) in pairs {
                if given[m].is_none() && !used[p] {
                    given[m] = Some(p);
                    used[p] = true;
                }
            }
            for g in given {
                let sh = family_shares(&pure[g.unwrap_or(0)], &basis);
                out.push((family_of(&sh), sh));
            }
        }
        i = j;
    }
    Ok(out)
}

/// The D_i motions of a mode (global axes) and the D_i positions, with the spin test.
struct DField {
    d: [Vector3<f64>; 4],
    pos: [Vector3<f64>; 4],
    spin_motion: f64,
}

impl DField {
    fn new(built: &BuiltMechanism, map: &DofMap, shape: &[f64]) -> Result<Self, FeError> {
        let model = &built.model;
        let mut d = [Vector3::zeros(); 4];
        let mut pos = [Vector3::zeros(); 4];
        for k in 0..4 {
            let p = map.node_or(built.atp.d[k], "D_i")?;
            d[k] = to_global(model, p, &shape[6 * p..6 * p + 6])[0];
            pos[k] = Vector3::from(model.nodes[p].xyz);
        }
        // node DoF 3 of R5 and R8 is the rotation about w (their frames are (w, u, v))
        let p5 = map.node_or(built.atp.r5, "R5")?;
        let p8 = map.node_or(built.atp.r7[2], "R8")?;
        let spin = (shape[6 * p8 + 3] - shape[6 * p5 + 3]).abs();
        let half = (pos[0] - pos[2]).norm() / 2.0;
        Ok(DField { d, pos, spin_motion: spin * half })
    }

    /// A spin mode, classified before the D_i patterns.
    fn special(&self) -> Option<ModeFamily> {
        self.is_spin().then_some(ModeFamily::Spin)
    }

    /// The out-part's spin (times the in-part half length) exceeds three times the largest
    /// D_i motion.
    fn is_spin(&self) -> bool {
        let dmax = self.d.iter().map(|v| v.norm()).fold(0.0, f64::max);
        self.spin_motion > 3.0 * dmax
    }
}

type Pattern = [Vector3<f64>; 4];

/// Orthonormal patterns (Gram-Schmidt, in the order lateral, torsion, vertical) with their
/// family index 0..3; exact for a square of D_i, kept orthonormal for a distorted one.
fn family_basis(pos: &[Vector3<f64>; 4]) -> Vec<(Pattern, usize)> {
    let c = (pos[0] + pos[1] + pos[2] + pos[3]) / 4.0;
    let rho: [Vector3<f64>; 4] = std::array::from_fn(|k| {
        let h = Vector3::new(pos[k].x - c.x, pos[k].y - c.y, 0.0);
        if h.norm() > 0.0 {
            h.normalize()
        } else {
            crate::kinematics::radial(k)
        }
    });
    let ez = Vector3::z();
    let tau: [Vector3<f64>; 4] = std::array::from_fn(|k| ez.cross(&rho[k]));
    let sign = |k: usize| if k % 2 == 0 { 1.0 } else { -1.0 };
    let raw: Vec<(Pattern, usize)> = vec![
        ([Vector3::x(); 4], 0),
        ([Vector3::y(); 4], 0),
        (std::array::from_fn(|k| ez * rho[k].x), 0),
        (std::array::from_fn(|k| ez * rho[k].y), 0),
        (tau, 1),
        (std::array::from_fn(|k| tau[k] * sign(k)), 1),
        ([ez; 4], 2),
        (std::array::from_fn(|k| ez * sign(k)), 2),
    ];
    let mut basis: Vec<(Pattern, usize)> = Vec::new();
    for (p, fi) in raw {
        let mut v = p;
        for (b, _) in &basis {
            let s = pdot(&v, b);
            for k in 0..4 {
                v[k] -= b[k] * s;
            }
        }
        let n = pdot(&v, &v).sqrt();
        if n < 1e-9 {
            continue;
        }
        for k in 0..4 {
            v[k] /= n;
        }
        basis.push((v, fi));
    }
    basis
}

fn pdot(a: &Pattern, b: &Pattern) -> f64 {
    (0..4).map(|k| a[k].dot(&b[k])).sum()
}

fn family_shares(d: &Pattern, basis: &[(Pattern, usize)]) -> [f64; 4] {
    let total = pdot(d, d);
    let mut shares = [0.0; 4];
    if total > 0.0 {
        for (b, fi) in basis {
            shares[*fi] += pdot(b, d).powi(2) / total;
        }
        shares[3] = (1.0 - shares[0] - shares[1] - shares[2]).max(0.0);
    }
    shares
}

fn family_of(shares: &[f64; 4]) -> ModeFamily {
    let i = (0..4).max_by(|&a, &b| shares[a].total_cmp(&shares[b])).unwrap_or(3);
    [ModeFamily::Lateral, ModeFamily::Torsion, ModeFamily::Vertical, ModeFamily::Other][i]
}

/// Combinations of a cluster's D_i motions that separate the families: with D the 12 x n
/// matrix of the motions and W = sum_f w_f P_f the projector onto each family's patterns
/// weighted w = 1, 2, 3, 4 (lateral, torsion, vertical, other), the generalized eigenvectors
/// of (D^T W D) q = lambda (D^T D) q. A cluster spanned by pure-family motions gives them back
/// exactly. Returned in ascending lambda (no frequency order exists inside a cluster).
fn purify(fields: &[DField], basis: &[(Pattern, usize)]) -> Vec<Pattern> {
    use nalgebra::DMatrix;
    let n = fields.len();
    let flat = |p: &Pattern| -> Vec<f64> { p.iter().flat_map(|v| [v.x, v.y, v.z]).collect() };
    let dm = DMatrix::from_fn(12, n, |r, c| flat(&fields[c].d)[r]);
    // W = sum_f w_f b b^T over the family patterns, plus 4 (I - sum b b^T) for "other"
    let mut w = DMatrix::<f64>::identity(12, 12) * 4.0;
    for (b, fi) in basis {
        let v = nalgebra::DVector::from_vec(flat(b));
        w += (v.clone() * v.transpose()) * ((*fi as f64 + 1.0) - 4.0);
    }
    let a = dm.transpose() * &w * &dm;
    let bm = dm.transpose() * &dm;
    let Some(chol) = bm.clone().cholesky() else {
        return fields.iter().map(|f| f.d).collect();
    };
    let l = chol.l();
    let Some(linv) = l.clone().try_inverse() else {
        return fields.iter().map(|f| f.d).collect();
    };
    let c = &linv * a * linv.transpose();
    let c = (&c + c.transpose()) * 0.5;
    let eig = c.symmetric_eigen();
    let mut order: Vec<usize> = (0..n).collect();
    order.sort_by(|&x, &y| eig.eigenvalues[x].total_cmp(&eig.eigenvalues[y]));
    order
        .into_iter()
        .map(|k| {
            let q = linv.transpose() * eig.eigenvectors.column(k);
            let v = &dm * q;
            std::array::from_fn(|p| Vector3::new(v[3 * p], v[3 * p + 1], v[3 * p + 2]))
        })
        .collect()
}
