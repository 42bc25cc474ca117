//! The generic frame finite-element model (not PaQuad-specific).
//!
//! A [`FrameModel`] holds nodes (each with an optional local DoF frame), 3D Euler-Bernoulli beams
//! (12 DoF, consistent mass), lumped masses with a full 3x3 rotary inertia and an optional
//! offset, 6x6 springs between two nodes, fixed DoFs, and linear multi-point constraints
//! `u_slave = sum coef * u_master` that express every joint (R, H, cylindrical, rigid links).
//! Constraints are eliminated by a transformation `u = T u_r`, so `M_r = T^T M T` and
//! `K_r = T^T K T`: the generalization of the paper's B, D and A matrices (eqs. (17), (30),
//! (34)), which nobody writes by hand.
//!
//! Units are SI throughout: m, kg, s, N, Pa, rad.
//!
//! * [`beam`]: the element (eqs. (7)-(12)).
//! * [`assemble`]: DoF numbering and global K, M, F.
//! * [`constraints`]: the transformation T and the reduced system.
//! * [`joints`]: helpers that emit the constraints of R, H, cylindrical joints and rigid links.

pub mod assemble;
pub mod beam;
pub mod constraints;
pub mod error;
pub mod joints;
pub mod model;

pub use assemble::{assemble, Assembled, DofMap};
pub use constraints::Reduction;
pub use error::FeError;
pub use model::*;
