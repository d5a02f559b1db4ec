//! Polar decomposition `T = R S` of a 3x3 matrix (Sec. 3.1), with `R` a proper
//! rotation (det +1) and `S` symmetric, also when `det T < 0` (a reflection:
//! `S` then has one negative eigenvalue).

use glam::{DMat3, DVec3};

/// `T = rotation * stretch`.
#[derive(Clone, Copy, Debug)]
pub struct Polar {
    pub rotation: DMat3,
    pub stretch: DMat3,
}

/// Eigen-decomposition of a symmetric 3x3 matrix by cyclic Jacobi rotations.
/// Returns eigenvalues sorted in descending order and the matching unit
/// eigenvectors as the columns of a proper rotation matrix.
#[allow(clippy::needless_range_loop)] // index form mirrors the textbook Jacobi update
pub fn symmetric_eigen(a: DMat3) -> (DVec3, DMat3) {
    let mut m = a.to_cols_array_2d(); // m[col][row]; symmetric so m[i][j] = a_ij
    let mut v = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
    for _sweep in 0..32 {
        let off = m[0][1] * m[0][1] + m[0][2] * m[0][2] + m[1][2] * m[1][2];
        let scale = m[0][0] * m[0][0] + m[1][1] * m[1][1] + m[2][2] * m[2][2] + off;
        if off <= 1e-30 * scale || off == 0.0 {
            break;
        }
        for (p, q) in [(0usize, 1usize), (0, 2), (1, 2)] {
            let apq = m[p][q];
            if apq == 0.0 {
                continue;
            }
            let theta = (m[q][q] - m[p][p]) / (2.0 * apq);
            let sign = if theta >= 0.0 { 1.0 } else { -1.0 };
            let t = sign / (theta.abs() + (theta * theta + 1.0).sqrt());
            let c = 1.0 / (t * t + 1.0).sqrt();
            let s = t * c;
            for k in 0..3 {
                let mkp = m[k][p];
                let mkq = m[k][q];
                m[k][p] = c * mkp - s * mkq;
                m[k][q] = s * mkp + c * mkq;
            }
            for k in 0..3 {
                let mpk = m[p][k];
                let mqk = m[q][k];
                m[p][k] = c * mpk - s * mqk;
                m[q][k] = s * mpk + c * mqk;
            }
            for row in &mut v {
                let vp = row[p];
                let vq = row[q];
                row[p] = c * vp - s * vq;
                row[q] = s * vp + c * vq;
            }
        }
    }
    // v[row][col]: column `col` is an eigenvector.
    let mut pairs: Vec<(f64, DVec3)> = (0..3)
        .map(|c| (m[c][c], DVec3::new(v[0][c], v[1][c], v[2][c])))
        .collect();
    pairs.sort_by(|a, b| b.0.total_cmp(&a.0));
    let mut vecs = DMat3::from_cols(pairs[0].1, pairs[1].1, pairs[2].1);
    if vecs.determinant() < 0.0 {
        vecs.z_axis = -vecs.z_axis;
    }
    (DVec3::new(pairs[0].0, pairs[1].0, pairs[2].0), vecs)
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
