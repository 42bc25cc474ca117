//! The PaQuad PM as a study model: the natural frequencies f1..fN (Hz) at one or more poses as
//! a function of design parameters of the paper's Table 3.
//!
//! The study's parameter vector holds a subset of the 20 Table 3 parameters (in the study's
//! order); the adapter fills the other ones with their nominal values
//! ([`crate::mechanism::params::TABLE3`] means, or values given in the study file) and hands
//! the full set of 20 named values to the mechanism builder.
//!
//! Each evaluation builds the mechanism's frame model at every pose
//! ([`crate::mechanism::evaluate`]: inverse kinematics, assembly, constraint elimination, the
//! lowest modes) and returns the requested frequencies. An unreachable pose or a failed eigen
//! solve is an [`EvalError::Model`] with the mechanism's message, recorded with the sample.

use crate::mechanism::file::{Design, Mechanism};
use crate::mechanism::params::TABLE3;

use super::{EvalError, Model};

/// A pose of the moving platform (z in m; alpha, beta, gamma in rad): the kinematics' own type.
pub use crate::kinematics::Pose;

/// Configuration of the PaQuad model of a study.
#[derive(Debug, Clone, PartialEq)]
pub struct PaquadConfig {
    /// The poses at which the frequencies are computed.
    pub poses: Vec<Pose>,
    /// Frequency indices (1-based: 1 is the lowest natural frequency) reported at every pose.
    pub frequencies: Vec<usize>,
    /// For each position of the study's parameter vector, the index into [`TABLE3`].
    pub varied: Vec<usize>,
    /// Values of all 20 Table 3 parameters (m) used for those not varied.
    pub base: [f64; 20],
    /// The mechanism file (geometry, stiffnesses, options) the design parameters apply to.
    pub mechanism: Mechanism,
}

impl PaquadConfig {
    /// Nominal values of all 20 parameters: the Table 3 means.
    pub fn table3_means() -> [f64; 20] {
        let mut v = [0.0; 20];
        for (i, p) in TABLE3.iter().enumerate() {
            v[i] = p.mean;
        }
        v
    }

    /// The full vector of 20 named design parameters for a study parameter vector `x`.
    pub fn full_parameters(&self, x: &[f64]) -> Result<[f64; 20], EvalError> {
        if x.len() != self.varied.len() {
            return Err(EvalError::Dimension { expected: self.varied.len(), got: x.len() });
        }
        let mut full = self.base;
        for (&j, &v) in self.varied.iter().zip(x) {
            full[j] = v;
        }
        Ok(full)
    }
}

/// The PaQuad PM model: responses `f{k}` for one pose, `f{k}@{p}` (p = 1-based pose number)
/// for several poses.
#[derive(Debug, Clone)]
pub struct PaquadModel {
    config: PaquadConfig,
    /// Per pose, the eigen-solver's start built from the nominal design (`base`) at model
    /// construction ([`crate::mechanism::warm_start`]); `None` if the nominal design cannot be
    /// evaluated there (the samples then start from the solver's default vector).
    warm: Vec<Option<crate::modal::WarmStart>>,
}

impl PaquadModel {
    /// A model for this configuration; computes the per-study start of the eigen-solver at
    /// every pose from the nominal design (one eigen-solve per pose).
    pub fn new(config: PaquadConfig) -> Self {
        let mut nominal = config.mechanism.clone();
        nominal.design = Design::from_array(config.base);
        let n_modes = config.frequencies.iter().copied().max().unwrap_or(1);
        let warm = config.poses.iter().map(|&p| crate::mechanism::warm_start(&nominal, p, n_modes).ok()).collect();
        PaquadModel { config, warm }
    }

    /// The configuration.
    pub fn config(&self) -> &PaquadConfig {
        &self.config
    }
}

/// Response names of a PaQuad model with `n_poses` poses and these frequency indices.
pub fn response_names(n_poses: usize, frequencies: &[usize]) -> Vec<String> {
    let mut out = Vec::new();
    for p in 0..n_poses {
        for f in frequencies {
            if n_poses == 1 {
                out.push(format!("f{f}"));
            } else {
                out.push(format!("f{f}@{}", p + 1));
            }
        }
    }
    out
}

impl Model for PaquadModel {
    fn response_names(&self) -> Vec<String> {
        response_names(self.config.poses.len(), &self.config.frequencies)
    }

    fn evaluate(&self, x: &[f64]) -> Result<Vec<f64>, EvalError> {
        let full = self.config.full_parameters(x)?;
        let mut mech = self.config.mechanism.clone();
        mech.design = Design::from_array(full);
        let n_modes = self.config.frequencies.iter().copied().max().unwrap_or(1);
        let mut out = Vec::with_capacity(self.config.poses.len() * self.config.frequencies.len());
        let opts =
            crate::mechanism::EvalOptions { n_modes, want_shapes: false, method: crate::modal::Method::ShiftInvert };
        for (pose, warm) in self.config.poses.iter().zip(&self.warm) {
            let ev = crate::mechanism::evaluate_with_start(&mech, &[], *pose, opts, warm.as_ref())
                .map_err(|e| EvalError::Model(e.to_string()))?;
            for &f in &self.config.frequencies {
                out.push(ev.frequencies_hz[f - 1]);
            }
        }
        Ok(out)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_and_parameter_mapping() {
        assert_eq!(response_names(1, &[1, 2]), vec!["f1", "f2"]);
        assert_eq!(response_names(2, &[1]), vec!["f1@1", "f1@2"]);
        let cfg = PaquadConfig {
            poses: vec![Pose { z: 1.0, alpha: 0.0, beta: 0.0, gamma: 0.0 }],
            frequencies: vec![1],
            varied: vec![16, 0],
            base: PaquadConfig::table3_means(),
            mechanism: Mechanism::default(),
        };
        let full = cfg.full_parameters(&[0.5, 0.03]).unwrap();
        assert_eq!(full[16], 0.5);
        assert_eq!(full[0], 0.03);
        assert_eq!(full[1], TABLE3[1].mean);
        let m = PaquadModel::new(cfg);
        // The nominal design evaluates to positive, ascending-mode frequencies.
        let nominal = [TABLE3[16].mean, TABLE3[0].mean];
        let f = m.evaluate(&nominal).unwrap();
        assert_eq!(f.len(), 1);
        assert!(f[0] > 1.0 && f[0].is_finite());
        // A thicker in-part 2 changes the answer.
        let f2 = m.evaluate(&[TABLE3[16].mean * 1.1, TABLE3[0].mean]).unwrap();
        assert_ne!(f[0], f2[0]);
    }
}
