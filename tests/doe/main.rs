//! Integration tests of the design-of-experiments layer (`paquad::doe`): design spaces,
//! samplers, response surfaces, accuracy metrics, reliability and ranking.

#[path = "../common/mod.rs"]
mod common;

mod metrics;
mod multi_fit;
mod reliability;
mod sampling;
mod scaled;
mod series;
mod sobol;
mod space;
mod surrogate;
