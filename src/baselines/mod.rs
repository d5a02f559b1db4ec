//! The paper's comparison methods (Sec. 5.2), built from the same ICT data:
//! linear morphable-model fits and ARAP deformation of their results.

pub mod arap;
pub mod linear_model;
