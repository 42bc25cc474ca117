//! Integration tests of the generic frame FE model and the modal solvers (`paquad::fe`,
//! `paquad::modal`, `paquad frame`): analytic solutions, joints, proptest properties, and the
//! independent reference frames of `tests/data/`.

#[path = "../common/mod.rs"]
mod common;

mod analytic;
mod blocks;
mod cli;
mod joints;
mod ldl;
mod mac;
mod properties;
mod reference;
