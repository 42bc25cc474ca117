//! Files at the edges: frame JSON input, Matrix Market export, result tables (Parquet, CSV),
//! the HTML report page,
//! plots (SVG) and progress reporting. Numeric kernels never call into this module.

pub mod frame_json;
pub mod html;
pub mod matrix_market;
pub mod plots;
pub mod progress;
pub mod tables;
