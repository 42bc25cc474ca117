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

pub mod model;

pub use model::*;
