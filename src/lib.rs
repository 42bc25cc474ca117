//! # paquad
//!
//! Elastodynamic design studies of parallel manipulators, first of all the PaQuad PM
//! (four PRS limbs carrying an articulated traveling plate).
//!
//! The modules follow the pipeline, and dependencies point one way (down this list):
//!
//! * [`kinematics`]: inverse kinematics of the PaQuad PM (paper Section 2, eqs. (1)-(6)).
//! * [`mechanism`]: the PaQuad builder: parameters, substructures (translation, bar, ATP) and
//!   the mechanism assembly (paper Section 3, eqs. (13)-(35)), producing a generic frame model.
//! * [`fe`]: the generic frame finite-element model: nodes, Euler-Bernoulli beams, lumped
//!   masses, springs, fixed DoFs and linear multi-point constraints eliminated by a
//!   transformation (paper eq. (12) and the B, D, A matrices of the appendix).
//! * [`modal`]: the generalized symmetric eigenproblem K phi = w^2 M phi (paper eq. (35)).
//! * [`doe`]: design space, samplers, surrogate fit, metrics, reliability and sensitivity
//!   (paper Section 5, eqs. (36)-(46)). Numeric kernels, no I/O.
//! * [`models`]: the "parameter vector in, response vector out" models a study evaluates.
//! * [`study`]: orchestration of a study file: design, parallel evaluation, fits, ranking.
//! * [`io`]: files at the edges: frame JSON, tables (Parquet/CSV), plots (SVG), progress.
//! * [`cli`]: command-line front end used by `main.rs`.

pub mod cli;
pub mod doe;
pub mod fe;
pub mod io;
pub mod kinematics;
pub mod mechanism;
pub mod modal;
pub mod models;
pub mod study;
