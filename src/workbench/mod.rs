//! The PaQuad workbench: tools that look at the mechanism model directly, beside the study
//! pipeline (which knows the PaQuad only as a model kind): workspace maps of the frequencies
//! ([`map`], the paper's Fig. 6), elasticities with energy shares ([`preview`]), and timed
//! evaluations ([`bench`]). The Table 2 comparison and the calibration live with the mechanism
//! (`mechanism::paper`, `mechanism::calibrate`), as they fit the model's own constants.

pub mod bench;
pub mod map;
pub mod preview;
