//! Polar decomposition `T = R S` of a 3x3 matrix (Sec. 3.1), with `R` a proper
//! rotation (det +1) and `S` symmetric, also when `det T < 0` (a reflection:
//! `S` then has one negative eigenvalue).

use glam::{DMat3, DVec3};

use super::symmetric_eigen::symmetric_eigen;

/// `T = rotation * stretch`.
#[derive(Clone, Copy, Debug)]
pub struct Polar {
    pub rotation: DMat3,
    pub stretch: DMat3,
}

/// Polar decomposition `t = R S`: `R^T R = I`, `det R = +1`, `S = S^T`.
///
/// From the eigen-decomposition `T^T T = V diag(sigma^2) V^T`: `S = V diag(sigma') V^T`
/// with `sigma'_3 = -sigma_3` when `det T < 0` (the reflection goes to the
/// weakest direction of `S`), and `R = T S^-1`, re-orthonormalised. Degenerate
/// `T` (rank < 3) get the nearest rotation from the remaining directions.
pub fn polar_decomposition(t: DMat3) -> Polar {
    let (lambda, v) = symmetric_eigen(t.transpose() * t);
    let mut sigma = DVec3::new(
        lambda.x.max(0.0).sqrt(),
        lambda.y.max(0.0).sqrt(),
        lambda.z.max(0.0).sqrt(),
    );
    let det = t.determinant();
    if det < 0.0 {
        sigma.z = -sigma.z;
    }
    let scale = sigma.x.abs().max(1e-300);
    let rotation = if sigma.z.abs() > 1e-10 * scale && sigma.y > 1e-10 * scale {
        // R = T V diag(1/sigma') V^T
        let inv = DMat3::from_diagonal(DVec3::new(1.0 / sigma.x, 1.0 / sigma.y, 1.0 / sigma.z));
        orthonormalize(t * v * inv * v.transpose())
    } else {
        // Rank-deficient: build R from the two strongest directions.
        let u1 = (t * v.x_axis).normalize_or(DVec3::X);
        let mut u2 = t * v.y_axis;
        u2 -= u1 * u1.dot(u2);
        let u2 = u2.normalize_or(u1.any_orthonormal_vector());
        let u3 = u1.cross(u2);
        DMat3::from_cols(u1, u2, u3) * v.transpose()
    };
    let s = rotation.transpose() * t;
    let stretch = (s + s.transpose()) * 0.5;
    Polar { rotation, stretch }
}

/// Nearest rotation to an almost-orthogonal matrix (a few Newton steps
/// `R <- (R + R^-T) / 2`, then Gram-Schmidt for the last ulps).
fn orthonormalize(mut r: DMat3) -> DMat3 {
    for _ in 0..3 {
        let inv_t = r.inverse().transpose();
        r = (r + inv_t) * 0.5;
    }
    let x = r.x_axis.normalize();
    let y = (r.y_axis - x * x.dot(r.y_axis)).normalize();
    let z = x.cross(y);
    DMat3::from_cols(x, y, z)
}
