//! Integration tests of the PaQuad PM (`paquad::kinematics`, `paquad::mechanism`, `paquad ik`,
//! `paquad freq`, `paquad calibrate`): inverse kinematics, the assembled model, mode families,
//! the H joint, the workspace, the calibration, and the fast evaluation path.

#[path = "../common/mod.rs"]
mod common;

mod calibration;
mod cli;
mod dense_route;
mod factor;
mod fastpath;
mod fidelity;
mod hjoint;
mod ik;
mod model;
mod modes;
mod speed;
mod warmstart;
mod workspace;
