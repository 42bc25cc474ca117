//! The PaQuad PM mechanism builder (paper Section 3): parameters, substructures and the
//! mechanism assembly, producing a generic [`crate::fe::FrameModel`].

pub mod params;
