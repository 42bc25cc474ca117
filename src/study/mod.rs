//! Orchestration of a study: the study file ([`config`]), the design sets ([`design`]), the
//! parallel evaluation streamed to records files ([`records`], [`evaluate`]), the analysis
//! ([`analysis`]), and the results directory ([`results`], [`report`]).

pub mod analysis;
pub mod bench;
pub mod config;
pub mod design;
pub mod evaluate;
pub mod map;
pub mod preview;
pub mod records;
pub mod report;
pub mod results;
