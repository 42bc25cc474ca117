//! The design of a study: its design space and its sets of points.
//!
//! Per order o of the study there are two sets, `train_o` and `val_o`, each its own Latin
//! hypercube drawn from an independent seed stream of the study seed
//! ([`doe::stream_seed`](crate::doe::stream_seed)(seed, 2 o) for training, (seed, 2 o + 1) for
//! validation, so a set does not change when other orders are added or removed), mapped through
//! the parameters' distributions. Every design point has a global index: the sets are laid end
//! to end in the order `train_1, val_1, train_2, val_2, ...` (increasing order).

use crate::doe::{sample_flat, stream_seed, Criterion, DesignSpace, DoeError, Parameter, Sampler};

use super::config::{SetSpec, StudyConfig};

/// One set of design points.
#[derive(Debug, Clone)]
pub struct DesignSet {
    /// Name, order, kind and size.
    pub spec: SetSpec,
    /// Global index of its first point.
    pub first_index: usize,
    /// Seed of its design.
    pub seed: u64,
    /// The points in physical units, `spec.size` rows of `dim` values laid end to end (row `k`
    /// at `k * dim..(k + 1) * dim`; [`DesignSet::point`]): one allocation per set, not per point.
    pub points: Vec<f64>,
    /// Values per point (the design space's dimension).
    pub dim: usize,
    /// The optimized samplers' criterion (before/after).
    pub criterion: Option<Criterion>,
}

impl DesignSet {
    /// Point `k` of the set (0-based within the set).
    pub fn point(&self, k: usize) -> &[f64] {
        &self.points[k * self.dim..(k + 1) * self.dim]
    }

    /// The points, one row at a time.
    pub fn rows(&self) -> std::slice::Chunks<'_, f64> {
        self.points.chunks(self.dim.max(1))
    }
}

/// The design space and all the sets of a study.
#[derive(Debug, Clone)]
pub struct StudyDesign {
    /// The design space.
    pub space: DesignSpace,
    /// The sets, in global index order.
    pub sets: Vec<DesignSet>,
}

/// The design space of a study's parameters.
pub fn design_space(cfg: &StudyConfig) -> Result<DesignSpace, DoeError> {
    DesignSpace::new(
        cfg.parameters
            .iter()
            .map(|p| Parameter {
                name: p.name.clone(),
                unit: p.unit.clone(),
                nominal: p.nominal,
                distribution: p.distribution,
            })
            .collect(),
    )
}

/// The DoE sampler of a study.
pub fn sampler(cfg: &StudyConfig) -> Sampler {
    cfg.design.sampler.with_iterations(cfg.design.iterations)
}

/// Stream number of a set (see the module docs).
pub(crate) fn set_stream(spec: &SetSpec) -> u64 {
    2 * spec.order as u64 + if spec.training { 0 } else { 1 }
}

impl StudyDesign {
    /// Draw every set of the study (deterministic in the study file and seed).
    pub fn build(cfg: &StudyConfig) -> Result<Self, DoeError> {
        let space = design_space(cfg)?;
        let sampler = sampler(cfg);
        let mut sets = Vec::new();
        let mut first = 0;
        for spec in &cfg.design.sets {
            let seed = stream_seed(cfg.seed, set_stream(spec));
            let dim = space.dim();
            let (mut points, criterion) = sample_flat(&sampler, spec.size, dim, seed)?;
            // Mapped in place, coordinate by coordinate as `DesignSpace::map_unit` maps a row.
            for row in points.chunks_mut(dim) {
                for (p, u) in space.parameters.iter().zip(row.iter_mut()) {
                    *u = p.distribution.quantile(*u);
                }
            }
            sets.push(DesignSet { spec: spec.clone(), first_index: first, seed, points, dim, criterion });
            first += spec.size;
        }
        Ok(StudyDesign { space, sets })
    }

    /// Total number of points.
    pub fn len(&self) -> usize {
        self.sets.iter().map(|s| s.spec.size).sum()
    }

    /// True when there are no points.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The set and the point of a global index.
    pub fn point(&self, index: usize) -> Option<(&DesignSet, &[f64])> {
        let s = self.sets.iter().find(|s| index >= s.first_index && index < s.first_index + s.spec.size)?;
        Some((s, s.point(index - s.first_index)))
    }

    /// The set with this name.
    pub fn set(&self, name: &str) -> Option<&DesignSet> {
        self.sets.iter().find(|s| s.spec.name == name)
    }
}
