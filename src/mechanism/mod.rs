//! The PaQuad PM mechanism builder (paper Section 3), one module per level: [`translation`]
//! (Fig. 3), [`bar`] (Fig. 4), [`atp`] (Fig. 5) and the [`assembly`] of the whole mechanism
//! (eqs. (31)-(35)), producing a generic [`crate::fe::FrameModel`] that [`crate::modal`] solves.
//! [`file`] reads the mechanism parameter file; [`params`] holds Table 3.

pub mod assembly;
pub mod atp;
pub mod bar;
pub mod builder;
pub mod calibrate;
pub mod diagnostics;
pub mod file;
pub mod modes;
pub mod paper;
pub mod params;
pub mod translation;

pub use crate::kinematics::Pose;
pub use assembly::{
    build, evaluate, evaluate_with, evaluate_with_start, reduced_system, warm_start, BuiltMechanism, EvalOptions,
    Evaluation, MechanismError,
};
pub use file::{ColumnTop, Design, FileError, HJointMode, Mechanism, OutPartSupport, SliderSupport};
