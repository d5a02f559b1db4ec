//! The intrinsic deformation representation (Sec. 3): deformation gradients,
//! the rotation logarithms of each example (with [`crate::geometry`]), blending, reconstruction and
//! weight extraction, and the on-disk cache of the built space.

pub mod blend;
pub mod cache;
mod cache_payload;
pub mod cholesky_factor;
pub mod compact_basis;
pub mod cotangent_weights;
pub mod deformation_gradient;
pub mod extract_weights;
pub mod reconstruct;
pub mod shared_array;
pub mod space;
pub mod weight_hessian;

pub use blend::Weights;
pub use space::{BasisSpec, DeformationSpace, SpaceError};
