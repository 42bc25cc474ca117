//! The design of a study: its design space and its sets of points.
//!
//! Per order o of the study there are two sets, `train_o` and `val_o`, each its own Latin
//! hypercube drawn from an independent seed stream of the study seed
//! ([`doe::stream_seed`](crate::doe::stream_seed)(seed, 2 o) for training, (seed, 2 o + 1) for
//! validation, so a set does not change when other orders are added or removed), mapped through
//! the parameters' distributions. Every design point has a global index: the sets are laid end
//! to end in the order `train_1, val_1, train_2, val_2, ...` (increasing order).

use crate::doe::{sample_columns, stream_seed, Criterion, DesignSpace, DoeError, Parameter, Sampler};

use super::config::{SetSpec, StudyConfig};
use super::store::{Rows, Spill};

/// One set of design points.
#[derive(Debug)]
pub struct DesignSet {
    /// Name, order, kind and size.
    pub spec: SetSpec,
    /// Global index of its first point.
    pub first_index: usize,
    /// Seed of its design.
    pub seed: u64,
    /// The points in physical units, `spec.size` rows of `dim` values ([`DesignSet::read_point`]):
    /// one array per set, in memory or, for a large set, in a scratch file ([`Rows`]).
    pub points: Rows,
    /// Values per point (the design space's dimension).
    pub dim: usize,
    /// The optimized samplers' criterion (before/after).
    pub criterion: Option<Criterion>,
}

impl DesignSet {
    /// Copies point `k` of the set (0-based within the set) into `x` (`dim` values).
    pub fn read_point(&self, k: usize, x: &mut [f64]) {
        self.points.read(k, x);
    }

    /// Point `k` of the set as a new vector.
    pub fn point_vec(&self, k: usize) -> Vec<f64> {
        let mut x = vec![0.0; self.dim];
        self.read_point(k, &mut x);
        x
    }

    /// Copies points `k..k + out.len() / dim` into `out` (row-major).
    pub fn read_points(&self, k: usize, out: &mut [f64]) {
        self.points.read(k, out);
    }

    /// All the points of the set (row-major), read into one new vector (tests, small sets).
    pub fn to_vec(&self) -> Vec<f64> {
        let mut v = vec![0.0; self.spec.size * self.dim];
        self.read_points(0, &mut v);
        v
    }

    /// Global indices of the set's points.
    pub fn indices(&self) -> std::ops::Range<usize> {
        self.first_index..self.first_index + self.spec.size
    }
}

/// The design space and all the sets of a study.
#[derive(Debug)]
pub struct StudyDesign {
    /// The design space.
    pub space: DesignSpace,
    /// The sets, in global index order.
    pub sets: Vec<DesignSet>,
    /// Where large arrays of this design's study go (its sets and its records' responses).
    pub spill: Spill,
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
    /// Draw every set of the study (deterministic in the study file and seed), large sets in
    /// scratch files ([`Spill::default`]).
    pub fn build(cfg: &StudyConfig) -> Result<Self, DoeError> {
        Self::build_with(cfg, Spill::default())
    }

    /// [`StudyDesign::build`] with sets above `spill` in scratch files: the same points, bit for
    /// bit, wherever they are held. A set is drawn one dimension at a time
    /// ([`sample_columns`]); a spilled set's columns wait in a scratch file and are laid out
    /// as rows block by block, so that no whole set is ever in memory.
    pub fn build_with(cfg: &StudyConfig, spill: Spill) -> Result<Self, DoeError> {
        let space = design_space(cfg)?;
        let sampler = sampler(cfg);
        let dim = space.dim();
        let mut sets = Vec::new();
        let mut first = 0;
        for spec in &cfg.design.sets {
            let seed = stream_seed(cfg.seed, set_stream(spec));
            let n = spec.size;
            // Mapped coordinate by coordinate, as `DesignSpace::map_unit` maps a row.
            let map = |j: usize, column: &[f64], out: &mut [f64]| {
                let p = &space.parameters[j];
                for (o, u) in out.iter_mut().zip(column) {
                    *o = p.distribution.quantile(*u);
                }
            };
            // The columns wait in a scratch file of their own when the set is spilled.
            let mut columns = if spill.wants(n * dim) { Some(Rows::new(dim, n, 0.0, spill)) } else { None };
            let (points, criterion) = if let Some(columns) = columns.as_mut().filter(|c| c.is_spilled()) {
                let mut mapped = vec![0.0; n];
                let criterion = sample_columns(&sampler, n, dim, seed, |j, column| {
                    map(j, column, &mut mapped);
                    columns.write(j, &mapped);
                })?;
                drop(mapped);
                let mut points = Rows::new(n, dim, 0.0, spill);
                const BLOCK: usize = 4096;
                let (mut col, mut block) = (vec![0.0; BLOCK], vec![0.0; BLOCK * dim]);
                for start in (0..n).step_by(BLOCK) {
                    let k = BLOCK.min(n - start);
                    for j in 0..dim {
                        columns.read_values(j * n + start, &mut col[..k]);
                        for (i, v) in col[..k].iter().enumerate() {
                            block[i * dim + j] = *v;
                        }
                    }
                    points.write(start, &block[..k * dim]);
                }
                (points, criterion)
            } else {
                drop(columns);
                let mut flat = vec![0.0; n * dim];
                let mut mapped = vec![0.0; n];
                let criterion = sample_columns(&sampler, n, dim, seed, |j, column| {
                    map(j, column, &mut mapped);
                    for (i, v) in mapped.iter().enumerate() {
                        flat[i * dim + j] = *v;
                    }
                })?;
                (Rows::from_vec(flat, dim), criterion)
            };
            sets.push(DesignSet { spec: spec.clone(), first_index: first, seed, points, dim, criterion });
            first += n;
        }
        Ok(StudyDesign { space, sets, spill })
    }

    /// Total number of points.
    pub fn len(&self) -> usize {
        self.sets.iter().map(|s| s.spec.size).sum()
    }

    /// True when there are no points.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The set of global index `index`.
    pub fn set_of(&self, index: usize) -> Option<&DesignSet> {
        self.sets.iter().find(|s| index >= s.first_index && index < s.first_index + s.spec.size)
    }

    /// Copies design point `index` (global) into `x` and returns its set (None: not in the
    /// design, `x` untouched).
    pub fn read_point(&self, index: usize, x: &mut [f64]) -> Option<&DesignSet> {
        let s = self.set_of(index)?;
        s.read_point(index - s.first_index, x);
        Some(s)
    }

    /// The set and the point of a global index, the point as a new vector.
    pub fn point(&self, index: usize) -> Option<(&DesignSet, Vec<f64>)> {
        let s = self.set_of(index)?;
        Some((s, s.point_vec(index - s.first_index)))
    }

    /// Copies design points `start..start + out.len() / dim` (global, possibly across sets) into
    /// `out` (row-major), a block read per set.
    pub fn read_points(&self, start: usize, out: &mut [f64]) {
        let dim = self.space.dim().max(1);
        let end = start + out.len() / dim;
        for s in &self.sets {
            let (a, b) = (start.max(s.first_index), end.min(s.first_index + s.spec.size));
            if a < b {
                s.read_points(a - s.first_index, &mut out[(a - start) * dim..(b - start) * dim]);
            }
        }
    }

    /// The set with this name.
    pub fn set(&self, name: &str) -> Option<&DesignSet> {
        self.sets.iter().find(|s| s.spec.name == name)
    }
}
