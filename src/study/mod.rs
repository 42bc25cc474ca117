//! Orchestration of a study: the study file ([`config`]), the design sets ([`design`]), the
//! parallel evaluation streamed to records files ([`records`], [`evaluate`]), the analysis
//! ([`analysis`]), and the results directory ([`results`], [`report`]).

pub mod analysis;
pub mod compare;
pub mod config;
pub mod design;
pub mod error;
pub mod evaluate;
pub mod lock;
pub mod plan;
pub mod records;
pub mod report;
pub mod results;
pub mod store;
pub mod tracking;
pub mod warnings;
