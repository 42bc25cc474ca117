//! Integration tests of the study engine (`paquad::study`, `paquad run/analyze/compare/export`):
//! study files, records files, and end-to-end runs of the analytic studies.

#[path = "../common/mod.rs"]
mod common;

mod cli;
mod config;
mod external;
mod external_interrupt;
mod figures;
mod html;
mod mechanism_file;
mod plan;
mod rankings;
mod readback;
mod records;
mod report;
mod streamed;
mod tracking;
mod warnings;
