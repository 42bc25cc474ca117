//! Integration tests of the PaQuad workbench commands: workspace maps (`paquad map`), the
//! sensitivity preview (`paquad sensitivity-preview`) and `paquad bench`.

#[path = "../common/mod.rs"]
mod common;

mod bench_cli;
mod map;
mod map_cli;
mod preview;
