//! Small 3x3 geometry shared by the mesh, the deformation space, the fit and
//! the parts: a leaf module (it names no other module of the crate).
//!
//! [`polar`] (T = R S, Sec. 3.1), [`symmetric_eigen`] (cyclic Jacobi),
//! [`rotation`] (the rotation logarithm and exponential of Eq. 2, the cross
//! product matrix, the right Jacobian of the exponential); [`polygon`] (plane
//! polygons: inside, scaled).

pub mod polar;
pub mod polygon;
pub mod rotation;
pub mod symmetric_eigen;
