//! Mode diagnostics: where a mode's strain energy sits (by part) and where its kinetic energy
//! sits (by lumped mass), to explain a frequency physically (e.g. which parts resist the
//! out-part rotation of [`super::HJointMode`]). Pure functions of a built model and a mode
//! shape; no I/O.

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

/// Strain energy of a shape (all node DoFs, node order, node DoF axes, as returned by
/// [`crate::modal::solve`]) by beam section and by spring.
pub fn strain_energy(model: &FrameModel, shape: &[f64]) -> Result<EnergyShares, FeError> {
    let map = DofMap::new(model)?;
    let mut beams = BTreeMap::new();
    let mut total = 0.0;
    for e in 0..model.beams.len() {
        let (nodes, ke, _, _) = beam_blocks(model, &map, e)?;
        let u: Vec<f64> = (0..12).map(|r| shape[6 * nodes[r / 6] + r % 6]).collect();
        let mut en = 0.0;
        for r in 0..12 {
            for c in 0..12 {
                en += 0.5 * u[r] * ke[(r, c)] * u[c];
            }
        }
        *beams.entry(model.sections[model.beams[e].section].name.clone()).or_insert(0.0) += en;
        total += en;
    }
    let mut springs = Vec::with_capacity(model.springs.len());
    for s in &model.springs {
        let pa = map.node_or(s.nodes[0], "spring")?;
        let pb = map.node_or(s.nodes[1], "spring")?;
        let ga = to_global(model, pa, &shape[6 * pa..6 * pa + 6]);
        let gb = to_global(model, pb, &shape[6 * pb..6 * pb + 6]);
        let d: Vec<f64> = (0..6).map(|k| gb[k / 3][k % 3] - ga[k / 3][k % 3]).collect();
        let mut en = 0.0;
        for r in 0..6 {
            for c in 0..6 {
                en += 0.5 * d[r] * s.k[r][c] * d[c];
            }
        }
        springs.push(en);
        total += en;
    }
    Ok(EnergyShares { beams, springs, total })
}
