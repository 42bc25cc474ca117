//! Orchestration of a study: the study file ([`config`]), the design sets ([`design`]), the
//! parallel evaluation streamed to records files ([`records`], [`evaluate`]), and the analysis
//! and results directory ([`results`]).

pub mod config;
pub mod design;
pub mod evaluate;
pub mod records;
